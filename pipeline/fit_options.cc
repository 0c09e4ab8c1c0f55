#include "pipeline/fit_options.h"

#include <cmath>
#include <sstream>

#include "io/gltf_writer.h"
#include "io/text_util.h"
#include "model/work_limits.h"
#include "solver/stage_summary.h"

namespace skinfit {

OptionValue OptionValue::CommandLine(const std::string& text) {
  OptionValue v = Text(text);
  v.command_line = true;
  return v;
}
OptionValue OptionValue::Text(const std::string& text) {
  OptionValue v;
  v.text = text;
  return v;
}
OptionValue OptionValue::Integer(long long value) {
  OptionValue v;
  v.kind = Kind::kInteger;
  v.integer = value;
  v.number = static_cast<double>(value);
  return v;
}
OptionValue OptionValue::Number(double value) {
  OptionValue v;
  v.kind = Kind::kNumber;
  v.number = value;
  return v;
}
OptionValue OptionValue::Bool(bool value) {
  OptionValue v;
  v.kind = Kind::kBool;
  v.flag = value;
  return v;
}
OptionValue OptionValue::List(std::vector<OptionValue> items) {
  OptionValue v;
  v.kind = Kind::kList;
  v.list = std::move(items);
  return v;
}

OptionValue OptionValue::Other(const std::string& written) {
  OptionValue v;
  v.kind = Kind::kOther;
  v.text = written;
  return v;
}

std::string OptionValue::Display() const {
  switch (kind) {
    case Kind::kText:
    case Kind::kOther:
      return text;
    case Kind::kInteger:
      return std::to_string(integer);
    case Kind::kNumber:
      // 4.0 stays 4.0: an integer option refuses it, and the message says why.
      return NumberText(number) + (std::isfinite(number) && number == std::floor(number) &&
                                           NumberText(number).find_first_of(".e") == std::string::npos
                                       ? ".0"
                                       : "");
    case Kind::kBool:
      return flag ? "true" : "false";
    case Kind::kList: {
      std::string s = "[";
      for (size_t i = 0; i < list.size(); ++i) s += (i ? ", " : "") + list[i].Display();
      return s + "]";
    }
  }
  return "";
}

namespace {

std::string Joined(const std::vector<std::string>& items, const char* sep) {
  std::string s;
  for (size_t i = 0; i < items.size(); ++i) s += (i ? sep : "") + items[i];
  return s;
}

std::string ChoiceText(const std::vector<std::string>& choices) {
  std::string s;
  for (size_t i = 0; i < choices.size(); ++i) {
    s += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + choices[i];
  }
  return s;
}

// The value as one number, when it is one (command-line text is parsed).
bool AsNumber(const OptionValue& v, double* out) {
  if (v.kind == OptionValue::Kind::kInteger || v.kind == OptionValue::Kind::kNumber) {
    *out = v.number;
    return true;
  }
  if (v.kind != OptionValue::Kind::kText || !v.command_line) return false;
  const std::vector<std::string_view> tok = SplitWhitespace(v.text);
  return tok.size() == 1 && ParseDouble(tok[0], out);
}

// The value as an integer, when it is one (4.0 from JSON is not; "4" on a
// command line is).
bool AsInteger(const OptionValue& v, long long* out) {
  if (v.kind == OptionValue::Kind::kInteger) {
    *out = v.integer;
    return true;
  }
  if (v.kind != OptionValue::Kind::kText || !v.command_line) return false;
  int i = 0;
  if (!ParseInt(v.text, &i)) return false;
  *out = i;
  return true;
}

// The items of a list option: a comma-separated text, or a list (or one
// item) of text or integers.
bool AsItems(const OptionValue& v, bool integers, std::vector<OptionValue>* out) {
  out->clear();
  if (v.kind == OptionValue::Kind::kText) {
    for (const std::string& item : SplitCommas(v.text)) out->push_back(OptionValue::CommandLine(item));
    return true;
  }
  if (integers && v.kind == OptionValue::Kind::kInteger) {
    out->push_back(v);
    return true;
  }
  if (v.kind != OptionValue::Kind::kList) return false;
  for (const OptionValue& item : v.list) {
    if (item.kind != (integers ? OptionValue::Kind::kInteger : OptionValue::Kind::kText)) return false;
    if (!integers && item.text.find(',') != std::string::npos) return false;
    out->push_back(item);
  }
  return true;
}

// Options that take a word or a number take the number spelled as text too
// ("0.01" in a job line, as on the command line).
OptionValue Spelled(const OptionValue& v) {
  OptionValue t = v;
  if (t.kind == OptionValue::Kind::kText) t.command_line = true;
  return t;
}

// Whether `v` fits `o`'s type and range; *detail says why not.
bool Check(const FitOption& o, const OptionValue& v, std::string* detail) {
  double x = 0;
  long long i = 0;
  switch (o.type) {
    case OptionType::kInteger:
      return AsInteger(v, &i) && i >= o.min && i <= o.max;
    case OptionType::kHelperCount:
      if (v.kind == OptionValue::Kind::kText && (v.text == "none" || v.text == "auto")) return true;
      return AsInteger(Spelled(v), &i) && i >= o.min && i <= o.max;
    case OptionType::kNumber:
      return AsNumber(v, &x) && std::isfinite(x) && x >= o.min && x <= o.max;
    case OptionType::kNumberOrAuto:
      if (v.kind == OptionValue::Kind::kText && v.text == "auto") return true;
      return AsNumber(Spelled(v), &x) && std::isfinite(x) && x >= o.min && x <= o.max;
    case OptionType::kChoice:
      for (const std::string& c : o.choices)
        if (v.kind == OptionValue::Kind::kText && v.text == c) return true;
      return false;
    case OptionType::kFlag:
      return v.kind == OptionValue::Kind::kBool;
    case OptionType::kNames:
    case OptionType::kIndices: {
      std::vector<OptionValue> items;
      if (!AsItems(v, o.type == OptionType::kIndices, &items)) return false;
      if (o.type == OptionType::kNames) return true;
      for (const OptionValue& item : items) {
        if (!AsInteger(item, &i) || i < 0 || i > o.max) {
          *detail = ", got '" + item.Display() + "'";
          return false;
        }
      }
      return true;
    }
  }
  return false;
}

long long IntegerOf(const OptionValue& v) {
  long long i = 0;
  AsInteger(v, &i);
  return i;
}

double NumberOf(const OptionValue& v) {
  double x = 0;
  AsNumber(v, &x);
  return x;
}

std::vector<FitOption> MakeTable() {
  using T = OptionType;
  std::vector<FitOption> t;
  auto add = [&](FitOption o) { t.push_back(std::move(o)); };
  add({"max_influences", "k", T::kInteger, 1, 8, {}, "K, the most influences per vertex",
       [](const FitJobOptions& o) { return std::to_string(o.weights.max_influences); },
       [](const OptionValue& v, FitJobOptions* o) { o->weights.max_influences = static_cast<int>(IntegerOf(v)); }});
  add({"smooth", "", T::kNumberOrAuto, 0, 1e30, {},
       "lambda_s, the smoothness weight, or auto: chosen from the smoothness grid (0, 1e-6 ... 1e-2) by the error "
       "on every 4th training example",
       [](const FitJobOptions& o) { return o.choose_smoothness ? std::string("auto") : NumberText(o.weights.smoothness); },
       [](const OptionValue& v, FitJobOptions* o) {
         o->choose_smoothness = v.kind == OptionValue::Kind::kText && v.text == "auto";
         if (!o->choose_smoothness) o->weights.smoothness = NumberOf(Spelled(v));
       }});
  add({"smoothing_passes", "", T::kInteger, 0, kMaxSmoothingPasses, {}, "Smoothing passes after the unsmoothed one",
       [](const FitJobOptions& o) { return std::to_string(o.weights.smoothing_passes); },
       [](const OptionValue& v, FitJobOptions* o) { o->weights.smoothing_passes = static_cast<int>(IntegerOf(v)); }});
  add({"candidates", "", T::kInteger, 0, 64, {},
       "Candidate joints per vertex: 0 = max(8, 2K), else at least K",
       [](const FitJobOptions& o) { return std::to_string(o.weights.candidates); },
       [](const OptionValue& v, FitJobOptions* o) { o->weights.candidates = static_cast<int>(IntegerOf(v)); }});
  add({"refine_rest", "", T::kInteger, 0, kMaxRestRefinementIterations, {},
       "Rest-position refinement iterations (alternated with the weight fit)",
       [](const FitJobOptions& o) { return std::to_string(o.weights.rest_refinement_iterations); },
       [](const OptionValue& v, FitJobOptions* o) {
         o->weights.rest_refinement_iterations = static_cast<int>(IntegerOf(v));
       }});
  add({"prior_strength", "", T::kNumberOrAuto, 0, 1e30, {},
       "mu, how hard the prior (input or bound weights) pulls where the examples leave the weights undetermined, "
       "or auto: chosen by validation on contiguous blocks of the training examples; 0 = the examples decide "
       "everything",
       [](const FitJobOptions& o) {
         return o.choose_prior_strength ? std::string("auto") : NumberText(o.weights.prior_strength);
       },
       [](const OptionValue& v, FitJobOptions* o) {
         o->choose_prior_strength = v.kind == OptionValue::Kind::kText && v.text == "auto";
         if (!o->choose_prior_strength) o->weights.prior_strength = NumberOf(Spelled(v));
       }});
  add({"choice_sample", "", T::kInteger, -1, kMaxChoiceSampleOption, {},
       "Vertices the smoothness and prior-strength choices fit their trials on: 0 = automatic (V / 8, from 512 to "
       "4096), -1 = every vertex",
       [](const FitJobOptions& o) { return std::to_string(o.choice_sample); },
       [](const OptionValue& v, FitJobOptions* o) { o->choice_sample = static_cast<int>(IntegerOf(v)); }});
  add({"prior_strength_rule", "", T::kChoice, 0, 0, {"rom", "validation"},
       "How an automatic prior strength is decided: rom = the weakest the validation allows whose fit no joint "
       "flags in the range-of-motion check (stronger ones if needed), validation = the validation's own choice",
       [](const FitJobOptions& o) { return std::string(o.vouch_prior_strength ? "rom" : "validation"); },
       [](const OptionValue& v, FitJobOptions* o) { o->vouch_prior_strength = v.text == "rom"; }});
  add({"prior_threshold", "", T::kNumber, 0, 1e30, {},
       "Directions of a vertex's weights that the examples move at least this fraction as much as turning the "
       "joints +-45 degrees does are fitted free of the prior; 0 turns the prior rule off",
       [](const FitJobOptions& o) { return NumberText(o.weights.prior_threshold); },
       [](const OptionValue& v, FitJobOptions* o) { o->weights.prior_threshold = NumberOf(v); }});
  add({"lock_joints", "", T::kNames, 0, 0, {}, "Joints that may not receive weight (names)",
       [](const FitJobOptions& o) { return Joined(o.weights.locked_joints, ","); },
       [](const OptionValue& v, FitJobOptions* o) {
         std::vector<OptionValue> items;
         AsItems(v, false, &items);
         o->weights.locked_joints.clear();
         for (const OptionValue& item : items) o->weights.locked_joints.push_back(item.text);
       }});
  add({"lock_vertices", "", T::kIndices, 0, 2147483647.0, {}, "Vertices that keep their input weights (indices)",
       [](const FitJobOptions& o) {
         std::vector<std::string> s;
         for (int v : o.weights.locked_vertices) s.push_back(std::to_string(v));
         return Joined(s, ",");
       },
       [](const OptionValue& v, FitJobOptions* o) {
         std::vector<OptionValue> items;
         AsItems(v, true, &items);
         o->weights.locked_vertices.clear();
         for (const OptionValue& item : items) o->weights.locked_vertices.push_back(static_cast<int>(IntegerOf(item)));
       }});
  add({"threads", "", T::kInteger, 0, kMaxThreads, {},
       "Worker threads, 0 = all cores; results do not depend on it",
       [](const FitJobOptions& o) { return std::to_string(o.threads); },
       [](const OptionValue& v, FitJobOptions* o) { o->threads = static_cast<int>(IntegerOf(v)); }});
  add({"weights_format", "", T::kChoice, 0, 0, {"float", "u16", "u8"}, "How the glTF stores WEIGHTS_n",
       [](const FitJobOptions& o) { return std::string(WeightsFormatName(o.write.weights_format)); },
       [](const OptionValue& v, FitJobOptions* o) { ParseWeightsFormat(v.text, &o->write.weights_format); }});
  add({"helpers", "", T::kHelperCount, 0, kMaxHelpers, {},
       "none, auto (up to " + std::to_string(kAutoHelperCount) +
           ") or N: place up to N helper bones where the residual is largest, each kept only if the validation "
           "error drops; the manifest's own helpers are always fitted",
       [](const FitJobOptions& o) {
         return o.auto_helpers == 0 ? std::string("none") : std::to_string(o.auto_helpers);
       },
       [](const OptionValue& v, FitJobOptions* o) {
         if (v.kind == OptionValue::Kind::kText && (v.text == "none" || v.text == "auto")) {
           o->auto_helpers = v.text == "auto" ? kAutoHelperCount : 0;
         } else {
           o->auto_helpers = static_cast<int>(IntegerOf(Spelled(v)));
         }
       }});
  add({"mode", "", T::kChoice, 0, 0, {"lbs", "mwe"},
       "lbs, or mwe: also fit multi-weight enveloping, regularized toward the LBS fit by a ridge chosen on a "
       "validation split (JOINTS_0/WEIGHTS_0 keep the LBS skin)",
       [](const FitJobOptions& o) { return std::string(o.mwe ? "mwe" : "lbs"); },
       [](const OptionValue& v, FitJobOptions* o) { o->mwe = v.text == "mwe"; }});
  add({"rom", "", T::kFlag, 0, 0, {},
       "Range-of-motion check: compare with the input weights with each joint turned +-45 degrees alone and in "
       "random poses (a guard, no ground truth)",
       [](const FitJobOptions& o) { return std::string(o.check_range_of_motion ? "true" : "false"); },
       [](const OptionValue& v, FitJobOptions* o) { o->check_range_of_motion = v.flag; }});
  add({"max_joints", "", T::kInteger, 1, kMaxJointsCeiling, {},
       "The most joints (helpers included) the fit takes: its memory grows with the square of the joint count",
       [](const FitJobOptions& o) { return std::to_string(o.max_joints); },
       [](const OptionValue& v, FitJobOptions* o) { o->max_joints = static_cast<int>(IntegerOf(v)); }});
  return t;
}

}  // namespace

std::string FitOption::LongFlag() const {
  std::string flag = "--" + name;
  for (char& c : flag)
    if (c == '_') c = '-';
  return flag;
}

std::string FitOption::Flag() const { return alias.size() == 1 ? LongFlag() + ", -" + alias : LongFlag(); }

std::string CommandLineSpelling(const std::string& key) {
  const FitOption* o = FindFitOption(key);
  return o ? o->LongFlag() : "--" + key;
}

std::string GivenText(const std::vector<std::pair<std::string, OptionValue>>& values, const std::string& name,
                      const std::string& fallback) {
  std::string text = fallback;
  for (const auto& [key, value] : values) {
    const FitOption* o = FindFitOption(key);
    if (o && o->name == name) text = value.Display();
  }
  return text;
}

std::string FitOption::Default() const { return get(FitJobOptions()); }

std::string FitOption::Accepts() const {
  auto range = [&](const char* what) {
    const std::string hi = max >= 1e30 ? "" : " to " + NumberText(max);
    return std::string(what) + (hi.empty() ? " >= " + NumberText(min) : " from " + NumberText(min) + hi);
  };
  switch (type) {
    case OptionType::kInteger:
      return range("an integer");
    case OptionType::kNumber:
      return range("a number");
    case OptionType::kNumberOrAuto:
      return "auto or " + range("a number");
    case OptionType::kChoice:
      return ChoiceText(choices);
    case OptionType::kFlag:
      return "true or false";
    case OptionType::kNames:
      return "names (comma-separated, or a list)";
    case OptionType::kIndices:
      return "vertex indices (comma-separated, or a list)";
    case OptionType::kHelperCount:
      return "none, auto or " + range("a count");
  }
  return "";
}

const std::vector<FitOption>& FitOptionTable() {
  static const std::vector<FitOption> table = MakeTable();
  return table;
}

const FitOption* FindFitOption(const std::string& key) {
  std::string name = key;
  for (char& c : name)
    if (c == '-') c = '_';
  for (const FitOption& o : FitOptionTable()) {
    if (o.name == name || (!o.alias.empty() && o.alias == key)) return &o;
  }
  return nullptr;
}

std::vector<std::string> FitOptionNames() {
  std::vector<std::string> names;
  for (const FitOption& o : FitOptionTable()) names.push_back(o.name);
  return names;
}

std::string SetFitOption(const FitOption& option, const OptionValue& value, const std::string& shown,
                         FitJobOptions* options) {
  std::string detail;
  if (!Check(option, value, &detail)) {
    // Words are quoted; a number written as text (a command line) is not.
    double number = 0;
    const bool word = value.kind == OptionValue::Kind::kText && !ParseDouble(value.text, &number);
    if (detail.empty()) detail = ", got " + (word ? "'" + value.text + "'" : value.Display());
    return shown + " must be " + option.Accepts() + detail;
  }
  option.set(value, options);
  return "";
}

std::string ApplyFitOptions(const std::vector<std::pair<std::string, OptionValue>>& values,
                            const std::function<std::string(const std::string& key)>& shown,
                            FitJobOptions* options) {
  for (const auto& [key, value] : values) {
    const FitOption* option = FindFitOption(key);
    if (option == nullptr) {
      return "unknown option '" + key + "'" + NearestKnown(key, FitOptionNames()) + " (" +
             Joined(FitOptionNames(), ", ") + ")";
    }
    const std::string error = SetFitOption(*option, value, shown(key), options);
    if (!error.empty()) return error;
  }
  std::string error;
  if (!options->IsValid(&error)) return error;
  return "";
}

std::string FitOptionsMarkdown() {
  std::string md = "| option | flag | accepts | default | what it does |\n|---|---|---|---|---|\n";
  for (const FitOption& o : FitOptionTable()) {
    const std::string name = o.alias.empty() ? "`" + o.name + "`" : "`" + o.name + "` (`" + o.alias + "`)";
    const std::string def = o.Default().empty() ? "none" : "`" + o.Default() + "`";
    md += "| " + name + " | `" + o.Flag() + "` | " + o.Accepts() + " | " + def + " | " + o.help + " |\n";
  }
  return md;
}

}  // namespace skinfit
