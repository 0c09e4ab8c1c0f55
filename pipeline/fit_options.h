// The options of a fit, in one table: every front end (the `skinfit fit`
// flags, a batch job's "options", the Python keywords) is made from it, and
// docs/user_guide.md's option list is tested equal to it.
//
// Each option has one name (max_influences), perhaps an alias (k), a type,
// a range, a default (read off FitJobOptions(), so the struct's initializers
// are the only defaults) and a help text. Front ends spell the name their
// own way: `--max-influences` on the command line, "max_influences" or
// "max-influences" in a job line, max_influences in Python; a message names
// the option as its caller wrote it.
#ifndef SKINFIT_PIPELINE_FIT_OPTIONS_H_
#define SKINFIT_PIPELINE_FIT_OPTIONS_H_

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/fit_job.h"

namespace skinfit {

// How many helpers `helpers: auto` places at most.
constexpr int kAutoHelperCount = 4;

// A value as a front end received it: text from a command line (any type
// may be spelled as text there), or a typed value from JSON or Python.
struct OptionValue {
  enum class Kind { kText, kInteger, kNumber, kBool, kList, kOther };
  Kind kind = Kind::kText;
  std::string text;               // kText; kOther: how it was written (a JSON null or object)
  double number = 0;              // kNumber (and kInteger, exactly)
  long long integer = 0;          // kInteger
  bool flag = false;              // kBool
  std::vector<OptionValue> list;  // kList
  // kText values from a command line: numbers and flags are parsed from the
  // text. Text from JSON or Python is a string and only a string.
  bool command_line = false;

  static OptionValue CommandLine(const std::string& text);
  static OptionValue Text(const std::string& text);
  static OptionValue Integer(long long value);
  static OptionValue Number(double value);
  static OptionValue Bool(bool value);
  static OptionValue List(std::vector<OptionValue> items);
  // A value no option takes (it fails every check), kept for the message.
  static OptionValue Other(const std::string& written);
  // As the caller wrote it, for messages and the report ("auto", "4", "[1, 2]").
  std::string Display() const;
};

enum class OptionType {
  kInteger,       // an integer in [min, max]
  kNumber,        // a finite number in [min, max]
  kNumberOrAuto,  // "auto" or a finite number in [min, max]
  kChoice,        // one of `choices`
  kFlag,          // true / false (on a command line: present or not)
  kNames,         // names: "a,b" or a list of strings
  kIndices,       // indices >= 0: "1,2" or a list of integers
  kHelperCount,   // "none", "auto" (kAutoHelperCount) or an integer in [min, max]
};

struct FitOption {
  std::string name;   // snake_case: the Python keyword and the job line's key
  std::string alias;  // "" or a short name (k)
  OptionType type = OptionType::kInteger;
  double min = 0, max = 0;           // kInteger, kNumber, kNumberOrAuto, kHelperCount
  std::vector<std::string> choices;  // kChoice
  std::string help;                  // one sentence or two, without the default
  // The value `options` holds, as text ("4", "auto", "float", "false").
  std::function<std::string(const FitJobOptions& options)> get;
  // Stores a value already checked against the type and range.
  std::function<void(const OptionValue& value, FitJobOptions* options)> set;

  // "--max-influences" (and ", -k" when there is an alias of one letter).
  std::string Flag() const;
  // "--max-influences".
  std::string LongFlag() const;
  // The default, as get() reads it off FitJobOptions().
  std::string Default() const;
  // What the value may be: "an integer from 1 to 8", "lbs or mwe", ...
  std::string Accepts() const;
};

// Every fit option, in the order the help lists them.
const std::vector<FitOption>& FitOptionTable();

// The option `key` names: its name, alias, or name with '-' for '_'
// ("max-influences"); nullptr if none.
const FitOption* FindFitOption(const std::string& key);

// The table's names, for "did you mean" and for the list in a message.
std::vector<std::string> FitOptionNames();

// Checks `value` against the option's type and range and stores it; "" or a
// message that names the option as `shown` ("--max-influences", "option 'k'").
std::string SetFitOption(const FitOption& option, const OptionValue& value, const std::string& shown,
                         FitJobOptions* options);

// Options given by key, in the caller's order: each key found in the table
// (else "unknown option 'KEY'" with the nearest name and the list), set, and
// the whole checked with FitJobOptions::IsValid. `shown` makes the name a
// message uses from the key as written. "" or the first error.
std::string ApplyFitOptions(const std::vector<std::pair<std::string, OptionValue>>& values,
                            const std::function<std::string(const std::string& key)>& shown,
                            FitJobOptions* options);

// How the command line names the option of `key`: its long flag
// ("--max-influences" for "k"), or "--KEY".
std::string CommandLineSpelling(const std::string& key);

// The value given for the option named `name` (any spelling of its key),
// as the caller wrote it, or `fallback` when none was given: the report's
// helpers.mode is the `helpers` option as given ("auto", "3", "none").
std::string GivenText(const std::vector<std::pair<std::string, OptionValue>>& values, const std::string& name,
                      const std::string& fallback);

// The option list as a Markdown table (name, flag, accepts, default, help):
// docs/user_guide.md holds this text between its markers.
std::string FitOptionsMarkdown();

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_FIT_OPTIONS_H_
