// A job's options in one table: every front end (the command's flags, a
// batch job's "options", the Python keywords), the help text with its
// defaults, the user guide's option list and the report's options block are
// made from it. Each job has its table (pipeline/fit_options.h,
// pipeline/job_option_tables.h); this is the type they share.
//
// An option has one name (max_influences), perhaps an alias (k), a type, a
// range, a default (read off the job's options struct as default-constructed,
// so the struct's initializers are the only defaults) and a help text. Front
// ends spell the name their own way: `--max-influences` on the command line,
// "max_influences" or "max-influences" in a job line, max_influences in
// Python; a message names the option as its caller wrote it.
#ifndef SKINFIT_PIPELINE_OPTION_TABLE_H_
#define SKINFIT_PIPELINE_OPTION_TABLE_H_

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "io/gltf_writer.h"
#include "io/text_util.h"
#include "model/work_limits.h"

namespace skinfit {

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
  // A JSON value (a batch job line's): strings, booleans, integers (exact
  // up to 2^62; larger ones are numbers, refused by integer options),
  // numbers, arrays; anything else is Other.
  static OptionValue FromJson(const nlohmann::json& v);
  // As the caller wrote it, for messages and the report ("auto", "4", "[1, 2]").
  std::string Display() const;
  // Whether this is the word `w` (text, from any front end).
  bool IsWord(const char* w) const { return kind == Kind::kText && text == w; }
};

// Options by key, in the caller's order, as given.
using OptionValues = std::vector<std::pair<std::string, OptionValue>>;

enum class OptionType {
  kInteger,       // an integer in [min, max]
  kText,          // any text (a name, a path, a range)
  kNumber,        // a finite number in [min, max]
  kNumberAbove,   // a finite number in (min, max]
  kNumberOrAuto,  // "auto" or a finite number in [min, max]
  kCountOrAuto,   // "auto" or an integer in [min, max]
  kChoice,        // one of `choices`
  kFlag,          // true / false (on a command line: present or not)
  kNames,         // names: "a,b" or a list of strings
  kIndices,       // indices >= 0: "1,2" or a list of integers
  kHelperCount,   // "none", "auto" or an integer in [min, max]
};

// What an option is, whatever job it sets.
struct OptionSpec {
  std::string name;   // snake_case: the Python keyword and the job line's key
  std::string alias;  // "" or a short name (k)
  OptionType type = OptionType::kInteger;
  double min = 0, max = 0;           // kInteger, kNumber(Above), kNumberOrAuto, kCountOrAuto, kHelperCount
  std::vector<std::string> choices;  // kChoice
  std::string help;                  // one sentence or two, without the default

  // "--max-influences" (and ", -k" when there is an alias of one letter).
  std::string Flag() const;
  // "--max-influences".
  std::string LongFlag() const;
  // What the value may be: "an integer from 1 to 8", "lbs or mwe", ...
  std::string Accepts() const;
  // Whether `key` names this option: its name, its alias, or its name with
  // '-' for '_' ("max-influences").
  bool Named(const std::string& key) const;
  // "" when `value` fits the type and range, else "SHOWN must be ACCEPTS, got X".
  std::string Check(const OptionValue& value, const std::string& shown) const;
};

// Reading a value that Check accepted, in a table's setters.
long long OptionInteger(const OptionValue& v);
double OptionNumber(const OptionValue& v);
// The items of a kNames / kIndices value.
std::vector<OptionValue> OptionItems(const OptionValue& v, bool integers);

// "unknown option 'KEY'", the nearest known name and the list.
std::string UnknownOptionMessage(const std::string& key, const std::vector<std::string>& names);

// The Markdown table (option, flag, accepts, default, help) of the given
// options and their defaults: the user guide holds it between markers.
std::string OptionsMarkdown(const std::vector<std::pair<const OptionSpec*, std::string>>& rows);

// One option of the job whose options struct is O.
template <typename O>
struct JobOption : OptionSpec {
  // The value `options` holds, as text ("4", "auto", "float", "false").
  std::function<std::string(const O& options)> get;
  // Stores a value already checked against the type and range.
  std::function<void(const OptionValue& value, O* options)> set;
  // Its entry in the report's options block (unset: the report does not
  // list it, e.g. threads, which change no result).
  std::function<nlohmann::json(const O& options)> report = nullptr;

  // The default, as get() reads it off O().
  std::string Default() const { return get(O()); }
  // The help with what it accepts and its default, for `--help` and Python.
  std::string HelpWithDefault() const {
    if (type == OptionType::kFlag) return help;
    const std::string d = Default();
    if (type == OptionType::kText) return help + (d.empty() ? "" : " (default " + d + ")");
    return help + "; " + Accepts() + (d.empty() ? "" : " (default " + d + ")");
  }
};

// Options several jobs have, on the field `field(o)` gives (a generic
// lambda, called with const and mutable O: [](auto& o) -> auto& {...}).
template <typename O, typename F>
JobOption<O> MaxInfluencesOption(F field, const char* help = "K, the most influences per vertex") {
  return {{"max_influences", "k", OptionType::kInteger, 1, 8, {}, help},
          [field](const O& o) { return std::to_string(field(o)); },
          [field](const OptionValue& v, O* o) { field(*o) = static_cast<int>(OptionInteger(v)); },
          [field](const O& o) { return nlohmann::json(field(o)); }};
}
// Names (a kNames option) into the std::vector<std::string> `field(o)` gives.
template <typename O, typename F>
JobOption<O> NamesOption(const char* name, const char* help, F field) {
  return {{name, "", OptionType::kNames, 0, 0, {}, help},
          [field](const O& o) { return JoinText(field(o), ","); },
          [field](const OptionValue& v, O* o) {
            field(*o).clear();
            for (const OptionValue& item : OptionItems(v, false)) field(*o).push_back(item.text);
          }};
}
template <typename O, typename F>
JobOption<O> WeightsFormatOption(F field) {
  return {{"weights_format", "", OptionType::kChoice, 0, 0, {"float", "u16", "u8"}, "How the glTF stores WEIGHTS_n"},
          [field](const O& o) { return std::string(WeightsFormatName(field(o))); },
          [field](const OptionValue& v, O* o) { ParseWeightsFormat(v.text, &field(*o)); }};
}
template <typename O, typename F>
JobOption<O> ThreadsOption(F field) {
  return {{"threads", "", OptionType::kInteger, 0, kMaxThreads, {},
           "Worker threads, 0 = all cores; results do not depend on it"},
          [field](const O& o) { return std::to_string(field(o)); },
          [field](const OptionValue& v, O* o) { field(*o) = static_cast<int>(OptionInteger(v)); }};
}

// A job's options: O is its options struct, with bool IsValid(std::string*).
template <typename O>
class OptionTable {
 public:
  using Option = JobOption<O>;
  explicit OptionTable(std::vector<Option> options) : options_(std::move(options)) {}

  const std::vector<Option>& options() const { return options_; }

  // The option `key` names (OptionSpec::Named); nullptr if none.
  const Option* Find(const std::string& key) const {
    for (const Option& o : options_)
      if (o.Named(key)) return &o;
    return nullptr;
  }

  std::vector<std::string> Names() const {
    std::vector<std::string> names;
    for (const Option& o : options_) names.push_back(o.name);
    return names;
  }

  // Checks and stores one value; "" or the message naming it as `shown`.
  std::string Set(const Option& option, const OptionValue& value, const std::string& shown, O* options) const {
    const std::string error = option.Check(value, shown);
    if (error.empty()) option.set(value, options);
    return error;
  }

  // Options given by key, in the caller's order: each found in the table
  // (else UnknownOptionMessage) and set. `shown` makes the name a message
  // uses from the key as written. "" or the first error.
  std::string SetAll(const OptionValues& values, const std::function<std::string(const std::string& key)>& shown,
                     O* options) const {
    for (const auto& [key, value] : values) {
      const Option* option = Find(key);
      if (option == nullptr) return UnknownOptionMessage(key, Names());
      const std::string error = Set(*option, value, shown(key), options);
      if (!error.empty()) return error;
    }
    return "";
  }

  // SetAll, then the whole checked with O::IsValid.
  std::string Apply(const OptionValues& values, const std::function<std::string(const std::string& key)>& shown,
                    O* options) const {
    if (std::string e = SetAll(values, shown, options); !e.empty()) return e;
    std::string error;
    if (!options->IsValid(&error)) return error;
    return "";
  }

  // How the command line names the option of `key`: its long flag
  // ("--max-influences" for "k"), or "--KEY".
  std::string Spelling(const std::string& key) const {
    const Option* o = Find(key);
    return o ? o->LongFlag() : "--" + key;
  }

  // The value given for the option named `name` (any spelling of its key),
  // as the caller wrote it, or `fallback` when none was given.
  std::string GivenText(const OptionValues& values, const std::string& name, const std::string& fallback) const {
    std::string text = fallback;
    for (const auto& [key, value] : values) {
      const Option* o = Find(key);
      if (o && o->name == name) text = value.Display();
    }
    return text;
  }

  std::string Markdown() const {
    std::vector<std::pair<const OptionSpec*, std::string>> rows;
    for (const Option& o : options_) rows.emplace_back(&o, o.Default());
    return OptionsMarkdown(rows);
  }

  // The report's options block: every option with a report entry.
  nlohmann::json ReportJson(const O& options) const {
    nlohmann::json j = nlohmann::json::object();
    for (const Option& o : options_)
      if (o.report) j[o.name] = o.report(options);
    return j;
  }

 private:
  std::vector<Option> options_;
};

}  // namespace skinfit

#endif  // SKINFIT_PIPELINE_OPTION_TABLE_H_
