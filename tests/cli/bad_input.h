// The bad-input catalogue's row type and fixture (docs/bad_inputs.md): the
// rows of every command are instances of one test (tests/cli/bad_input_test.cc),
// whichever file lists them.
#ifndef SKINFIT_TESTS_CLI_BAD_INPUT_H_
#define SKINFIT_TESTS_CLI_BAD_INPUT_H_

#include <gtest/gtest.h>

#include <functional>
#include <ostream>
#include <string>

#include "io/input_files.h"
#include "tests/cli/cli_fixture.h"

namespace skinfit {

inline std::string Read(const std::string& path) {
  std::string s;
  EXPECT_TRUE(ReadFileToString(path, &s).ok()) << path;
  return s;
}

inline std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

struct Row {
  const char* name;
  // Writes the bad files into the folder (Path) and returns the command line
  // (after `skinfit`); outputs go to Path("out.*").
  std::function<std::string(CliTest*, const std::function<std::string(const std::string&)>&)> setup;
  int exit_code;
  std::string message;  // a regular expression the stderr must match
};

inline std::ostream& operator<<(std::ostream& os, const Row& r) { return os << r.name; }

class BadInputTest : public CliTest, public ::testing::WithParamInterface<Row> {};

}  // namespace skinfit

#endif  // SKINFIT_TESTS_CLI_BAD_INPUT_H_
