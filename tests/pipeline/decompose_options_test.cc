// The decompose option tables (both forms): defaults valid, the integer
// ranges the library's own (each end passes IsValid, one past it fails it
// alone), numbers below their minimum refused by the library too, every
// option's default text setting nothing new, the report's options block the
// table's, and the user guide listing both tables as they are.
#include "pipeline/decompose_options.h"

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>

#include "tests/pipeline/option_table_checks.h"

namespace skinfit {
namespace {

std::string UserGuide() {
  std::ifstream in(std::string(SKINFIT_SOURCE_DIR) + "/docs/user_guide.md");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The text between <!-- NAME:begin --> and <!-- NAME:end -->.
std::string Between(const std::string& doc, const std::string& name) {
  const std::string begin = "<!-- " + name + ":begin -->\n", end = "<!-- " + name + ":end -->";
  const size_t b = doc.find(begin), e = doc.find(end);
  if (b == std::string::npos || e == std::string::npos) return "(markers " + name + " not found)";
  return doc.substr(b + begin.size(), e - b - begin.size());
}

TEST(DecomposeOptions, IntegerRangesAreTheLibrarys) {
  // seed is an unsigned: its table range is the type's, which IsValid cannot see.
  // bones, max_bones, max_influences, max_iterations, sample_vertices, restarts, max_vertex_frames, threads
  EXPECT_EQ(testing::CheckIntegerRanges(DecomposeOptionTable(), {"seed"}), 2 * 8);
  // bones (free helpers), max_influences, max_vertex_frames, threads
  EXPECT_EQ(testing::CheckIntegerRanges(DecomposeRigOptionTable(), {}), 2 * 4);
}

TEST(DecomposeOptions, NumbersBelowTheirMinimumAreRefusedByTheLibraryToo) {
  const auto& table = DecomposeOptionTable();
  for (const char* name : {"tolerance", "smoothness", "anchor"}) {
    const auto& o = *table.Find(name);
    DecomposeJobOptions opts;
    EXPECT_NE(table.Set(o, OptionValue::Number(-1e-9), name, &opts), "") << name;
    o.set(OptionValue::Number(-1e-9), &opts);
    EXPECT_FALSE(opts.IsValid(nullptr)) << name;
  }
}

TEST(DecomposeOptions, DefaultsAreValidAndRoundTrip) {
  testing::CheckDefaultsRoundTrip(DecomposeOptionTable());
  testing::CheckDefaultsRoundTrip(DecomposeRigOptionTable());
  EXPECT_EQ(DecomposeOptionTable().Find("bones")->Default(), "16");
  EXPECT_EQ(DecomposeRigOptionTable().Find("bones")->Default(), "0");
  EXPECT_EQ(DecomposeOptionTable().Find("k")->Default(), "4");
  EXPECT_EQ(DecomposeOptionTable().Find("max-iterations")->Default(), "200");
  EXPECT_EQ(DecomposeOptionTable().Find("start")->Default(), "split");
}

TEST(DecomposeOptions, BonesAutoAndMaxBonesSetTheChoice) {
  DecomposeJobOptions o;
  const auto& table = DecomposeOptionTable();
  ASSERT_EQ(table.Apply({{"bones", OptionValue::CommandLine("auto")}, {"max-bones", OptionValue::CommandLine("20")}},
                        [](const std::string& k) { return k; }, &o),
            "");
  EXPECT_TRUE(o.choose_bones);
  EXPECT_EQ(o.bone_grid, (std::vector<int>{1, 2, 4, 8, 16, 20}));
  EXPECT_EQ(table.Apply({{"bones", OptionValue::Text("many")}}, [](const std::string& k) { return k; }, &o),
            "bones must be auto or a count from 1 to 256, got 'many'");
  // From JSON or Python a count is an integer; "4" as text is taken as the word it is not.
  DecomposeJobOptions p;
  EXPECT_EQ(table.Apply({{"bones", OptionValue::Integer(4)}}, [](const std::string& k) { return k; }, &p), "");
  EXPECT_EQ(p.solve.bones, 4);
  EXPECT_FALSE(p.choose_bones);
}

// The report lists the options that shape the result, as set; threads,
// max_bones (the grid is listed with bones auto) and the read limit do not.
TEST(DecomposeOptions, TheReportBlockIsTheTables) {
  DecomposeJobOptions o;
  o.solve.restarts = 3;
  const nlohmann::json j = DecomposeOptionTable().ReportJson(o);
  std::set<std::string> keys;
  for (const auto& item : j.items()) keys.insert(item.key());
  EXPECT_EQ(keys, (std::set<std::string>{"bones", "max_influences", "weights_format", "max_iterations", "tolerance",
                                         "sample_vertices", "restarts", "smoothness", "anchor", "start", "seed"}));
  EXPECT_EQ(j["restarts"], 3);
  EXPECT_EQ(j["bones"], 16);
}

TEST(DecomposeOptions, TheUserGuideListsBothTables) {
  const std::string doc = UserGuide();
  EXPECT_EQ(Between(doc, "decompose-options"), DecomposeOptionTable().Markdown())
      << "docs/user_guide.md's decompose option table is out of date; between the markers it should read:\n"
      << DecomposeOptionTable().Markdown();
  EXPECT_EQ(Between(doc, "decompose-rig-options"), DecomposeRigOptionTable().Markdown())
      << "docs/user_guide.md's decompose --rig option table is out of date; between the markers it should read:\n"
      << DecomposeRigOptionTable().Markdown();
}

}  // namespace
}  // namespace skinfit
