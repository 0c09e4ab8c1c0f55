// The fit option table: its ranges are FitJobOptions::IsValid's, its
// defaults FitJobOptions()'s, every spelling reaches the same field, and the
// user guide lists it as it is.
#include "pipeline/fit_options.h"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "model/work_limits.h"

namespace skinfit {
namespace {

using Values = std::vector<std::pair<std::string, OptionValue>>;

std::string CommandLine(const std::string& key) { return FitOptionTable().Spelling(key); }

TEST(FitOptions, NamesAreUniqueAndEverySpellingFindsTheOption) {
  std::set<std::string> seen;
  for (const FitOption& o : FitOptionTable().options()) {
    EXPECT_TRUE(seen.insert(o.name).second) << o.name;
    if (!o.alias.empty()) {
      EXPECT_TRUE(seen.insert(o.alias).second) << o.alias;
    }
    EXPECT_EQ(FitOptionTable().Find(o.name), &o);
    std::string dashed = o.name;
    for (char& c : dashed)
      if (c == '_') c = '-';
    EXPECT_EQ(FitOptionTable().Find(dashed), &o) << dashed;
    if (!o.alias.empty()) {
      EXPECT_EQ(FitOptionTable().Find(o.alias), &o);
    }
    EXPECT_FALSE(o.help.empty()) << o.name;
  }
  EXPECT_EQ(FitOptionTable().Find("max-influences")->name, "max_influences");
  EXPECT_EQ(FitOptionTable().Find("k")->name, "max_influences");
  EXPECT_EQ(FitOptionTable().Find("smoooth"), nullptr);
}

// The table's integer ranges are what the library accepts: the ends pass
// IsValid, one past them does not (set past the table's own check).
TEST(FitOptions, IntegerRangesAreTheLibrarys) {
  int checked = 0;
  for (const FitOption& o : FitOptionTable().options()) {
    if (o.type != OptionType::kInteger && o.type != OptionType::kHelperCount) continue;
    for (double end : {o.min, o.max}) {
      FitJobOptions opts;
      // candidates must be at least K: take K = 1 so the whole range is open.
      opts.weights.max_influences = o.name == "candidates" ? 1 : opts.weights.max_influences;
      ASSERT_EQ(FitOptionTable().Set(o, OptionValue::Integer(static_cast<long long>(end)), o.name, &opts), "") << o.name;
      std::string error;
      EXPECT_TRUE(opts.IsValid(&error)) << o.name << " = " << end << ": " << error;
      const long long past = static_cast<long long>(end == o.min ? end - 1 : end + 1);
      FitJobOptions bad;
      bad.weights.max_influences = o.name == "candidates" ? 1 : bad.weights.max_influences;
      EXPECT_NE(FitOptionTable().Set(o, OptionValue::Integer(past), o.name, &bad), "") << o.name << " = " << past;
      o.set(OptionValue::Integer(past), &bad);
      // candidates 0 is "automatic": below it is -1, which IsValid refuses too.
      EXPECT_FALSE(bad.IsValid(&error)) << o.name << " = " << past << " passed IsValid";
      ++checked;
    }
  }
  // max_influences, smoothing_passes, candidates, refine_rest, choice_sample, threads, helpers, max_joints
  EXPECT_EQ(checked, 2 * 8);
}

TEST(FitOptions, NumbersBelowTheirMinimumAreRefusedByTheLibraryToo) {
  for (const char* name : {"smooth", "prior_strength", "prior_threshold"}) {
    const FitOption& o = *FitOptionTable().Find(name);
    FitJobOptions opts;
    EXPECT_NE(FitOptionTable().Set(o, OptionValue::Number(-1e-9), name, &opts), "") << name;
    o.set(OptionValue::Number(-1e-9), &opts);
    std::string error;
    EXPECT_FALSE(opts.IsValid(&error)) << name;
  }
}

// Defaults are read off FitJobOptions(); setting each one as its default
// text (from a command line) leaves FitJobOptions() as it was.
TEST(FitOptions, DefaultsRoundTrip) {
  const FitJobOptions defaults;
  EXPECT_EQ(FitOptionTable().Find("max_influences")->Default(), "4");
  EXPECT_EQ(FitOptionTable().Find("smooth")->Default(), "auto");
  EXPECT_EQ(FitOptionTable().Find("helpers")->Default(), "none");
  EXPECT_EQ(FitOptionTable().Find("max_joints")->Default(), std::to_string(kDefaultMaxJoints));
  for (const FitOption& o : FitOptionTable().options()) {
    if (o.type == OptionType::kFlag || o.Default().empty()) continue;
    FitJobOptions opts;
    ASSERT_EQ(FitOptionTable().Set(o, OptionValue::CommandLine(o.Default()), o.LongFlag(), &opts), "") << o.name;
    for (const FitOption& other : FitOptionTable().options()) EXPECT_EQ(other.get(opts), other.get(defaults)) << o.name;
  }
}

// The same value by the command line, a job line and Python's spellings
// gives the same options.
TEST(FitOptions, EverySpellingSetsTheSameFields) {
  auto apply = [](const Values& values) {
    FitJobOptions o;
    EXPECT_EQ(FitOptionTable().Apply(values, CommandLine, &o), "");
    return o;
  };
  const FitJobOptions cli = apply({{"max-influences", OptionValue::CommandLine("3")},
                                   {"smooth", OptionValue::CommandLine("0.01")},
                                   {"helpers", OptionValue::CommandLine("auto")},
                                   {"lock-joints", OptionValue::CommandLine("a,b")},
                                   {"lock-vertices", OptionValue::CommandLine("4,7")},
                                   {"rom", OptionValue::Bool(true)}});
  const FitJobOptions job = apply({{"k", OptionValue::Integer(3)},
                                   {"smooth", OptionValue::Text("0.01")},
                                   {"helpers", OptionValue::Text("auto")},
                                   {"lock_joints", OptionValue::List({OptionValue::Text("a"), OptionValue::Text("b")})},
                                   {"lock_vertices", OptionValue::Text("4,7")},
                                   {"rom", OptionValue::Bool(true)}});
  const FitJobOptions py = apply({{"max_influences", OptionValue::Integer(3)},
                                  {"smooth", OptionValue::Number(0.01)},
                                  {"helpers", OptionValue::Integer(kAutoHelperCount)},
                                  {"lock_joints", OptionValue::Text("a,b")},
                                  {"lock_vertices", OptionValue::List({OptionValue::Integer(4), OptionValue::Integer(7)})},
                                  {"rom", OptionValue::Bool(true)}});
  for (const FitOption& o : FitOptionTable().options()) {
    EXPECT_EQ(o.get(cli), o.get(job)) << o.name;
    EXPECT_EQ(o.get(cli), o.get(py)) << o.name;
  }
  EXPECT_EQ(cli.weights.max_influences, 3);
  EXPECT_FALSE(cli.choose_smoothness);
  EXPECT_EQ(cli.weights.smoothness, 0.01);
  EXPECT_EQ(cli.auto_helpers, kAutoHelperCount);
  EXPECT_EQ(cli.weights.locked_joints, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(cli.weights.locked_vertices, (std::vector<int>{4, 7}));
  EXPECT_TRUE(cli.check_range_of_motion);
}

// A message names the option as its caller wrote it, and what it takes.
TEST(FitOptions, MessagesNameTheOptionAsWritten) {
  auto error = [](const Values& values, std::function<std::string(const std::string&)> shown) {
    FitJobOptions o;
    return FitOptionTable().Apply(values, shown, &o);
  };
  auto job = [](const std::string& key) { return "option '" + key + "'"; };
  auto python = [](const std::string& key) { return key; };
  EXPECT_EQ(error({{"k", OptionValue::Integer(9)}}, job), "option 'k' must be an integer from 1 to 8, got 9");
  EXPECT_EQ(error({{"max-influences", OptionValue::Integer(4294967300LL)}}, job),
            "option 'max-influences' must be an integer from 1 to 8, got 4294967300");
  EXPECT_EQ(error({{"k", OptionValue::CommandLine("9")}}, CommandLine),
            "--max-influences must be an integer from 1 to 8, got 9");
  EXPECT_EQ(error({{"smooth", OptionValue::Text("lots")}}, python), "smooth must be auto or a number >= 0, got 'lots'");
  EXPECT_EQ(error({{"mode", OptionValue::CommandLine("dqs")}}, CommandLine), "--mode must be lbs or mwe, got 'dqs'");
  EXPECT_EQ(error({{"lock_vertices", OptionValue::CommandLine("1,x")}}, CommandLine),
            "--lock-vertices must be vertex indices (comma-separated, or a list), got 'x'");
  EXPECT_EQ(error({{"helpers", OptionValue::Integer(300)}}, python),
            "helpers must be none, auto or a count from 0 to 256, got 300");
  // Types: an integer option takes no fraction, no string, no flag from JSON.
  EXPECT_NE(error({{"k", OptionValue::Number(4.0)}}, job), "");
  EXPECT_NE(error({{"k", OptionValue::Text("4")}}, job), "");
  EXPECT_NE(error({{"smooth", OptionValue::Bool(true)}}, job), "");
  EXPECT_NE(error({{"rom", OptionValue::Text("yes")}}, job), "");
  EXPECT_NE(error({{"lock_joints", OptionValue::List({OptionValue::Text("a,b")})}}, job), "");
  EXPECT_NE(error({{"smooth", OptionValue::Other("null")}}, job), "");
  // Unknown: the nearest name and the list.
  const std::string unknown = error({{"smoooth", OptionValue::Integer(1)}}, job);
  EXPECT_EQ(unknown.rfind("unknown option 'smoooth' (did you mean 'smooth'?) (max_influences, smooth,", 0), 0u)
      << unknown;
  // Cross-field rules are the library's (IsValid), named by field.
  EXPECT_NE(error({{"k", OptionValue::Integer(4)}, {"candidates", OptionValue::Integer(2)}}, job).find("candidates"),
            std::string::npos);
}

TEST(FitOptions, TheGivenTextIsWhatTheCallerWrote) {
  const Values values = {{"helpers", OptionValue::Text("auto")}, {"k", OptionValue::Integer(2)}};
  EXPECT_EQ(FitOptionTable().GivenText(values, "helpers", "none"), "auto");
  EXPECT_EQ(FitOptionTable().GivenText(values, "max_influences", "4"), "2");
  EXPECT_EQ(FitOptionTable().GivenText(values, "smooth", "auto"), "auto");
}

// docs/user_guide.md holds FitOptionTable().Markdown() between its markers.
TEST(FitOptions, TheUserGuideListsTheTable) {
  std::ifstream in(std::string(SKINFIT_SOURCE_DIR) + "/docs/user_guide.md");
  ASSERT_TRUE(in) << "docs/user_guide.md";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  const std::string begin = "<!-- fit-options:begin -->\n", end = "<!-- fit-options:end -->";
  const size_t b = doc.find(begin), e = doc.find(end);
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(e, std::string::npos);
  EXPECT_EQ(doc.substr(b + begin.size(), e - b - begin.size()), FitOptionTable().Markdown())
      << "docs/user_guide.md's option table is out of date; between the markers it should read:\n"
      << FitOptionTable().Markdown();
}

}  // namespace
}  // namespace skinfit
