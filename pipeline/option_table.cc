#include "pipeline/option_table.h"

#include <charconv>
#include <cmath>
#include <string_view>

#include "io/messages.h"
#include "io/text_util.h"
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

OptionValue OptionValue::FromJson(const nlohmann::json& v) {
  if (v.is_string()) return OptionValue::Text(v.get<std::string>());
  if (v.is_boolean()) return OptionValue::Bool(v.get<bool>());
  if (v.is_number_integer() && !(v.is_number_unsigned() && v.get<uint64_t>() > uint64_t{1} << 62)) {
    return OptionValue::Integer(v.get<long long>());
  }
  if (v.is_number()) return OptionValue::Number(v.get<double>());
  if (v.is_array()) {
    std::vector<OptionValue> items;
    for (const nlohmann::json& item : v) items.push_back(FromJson(item));
    return OptionValue::List(std::move(items));
  }
  return OptionValue::Other(v.dump());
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
  std::string_view t = v.text;
  if (!t.empty() && t.front() == '+') {
    t.remove_prefix(1);
    if (t.empty() || t.front() == '-') return false;
  }
  const char* last = t.data() + t.size();
  const auto r = std::from_chars(t.data(), last, *out);
  return r.ec == std::errc() && r.ptr == last;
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
bool Fits(const OptionSpec& o, const OptionValue& v, std::string* detail) {
  double x = 0;
  long long i = 0;
  switch (o.type) {
    case OptionType::kInteger:
      return AsInteger(v, &i) && i >= o.min && i <= o.max;
    case OptionType::kHelperCount:
      if (v.IsWord("none") || v.IsWord("auto")) return true;
      return AsInteger(Spelled(v), &i) && i >= o.min && i <= o.max;
    case OptionType::kCountOrAuto:
      if (v.IsWord("auto")) return true;
      return AsInteger(Spelled(v), &i) && i >= o.min && i <= o.max;
    case OptionType::kText:
      return v.kind == OptionValue::Kind::kText;
    case OptionType::kNumber:
      return AsNumber(v, &x) && std::isfinite(x) && x >= o.min && x <= o.max;
    case OptionType::kNumberAbove:
      return AsNumber(v, &x) && std::isfinite(x) && x > o.min && x <= o.max;
    case OptionType::kNumberOrAuto:
      if (v.IsWord("auto")) return true;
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

}  // namespace

long long OptionInteger(const OptionValue& v) {
  long long i = 0;
  AsInteger(Spelled(v), &i);
  return i;
}

double OptionNumber(const OptionValue& v) {
  double x = 0;
  AsNumber(Spelled(v), &x);
  return x;
}

std::vector<OptionValue> OptionItems(const OptionValue& v, bool integers) {
  std::vector<OptionValue> items;
  AsItems(v, integers, &items);
  return items;
}

std::string OptionSpec::LongFlag() const {
  std::string flag = "--" + name;
  for (char& c : flag)
    if (c == '_') c = '-';
  return flag;
}

std::string OptionSpec::Flag() const { return alias.size() == 1 ? LongFlag() + ", -" + alias : LongFlag(); }

std::string OptionSpec::Accepts() const {
  // Integer bounds are written whole (4000000000, not 4e+09).
  const bool whole = type == OptionType::kInteger || type == OptionType::kCountOrAuto ||
                     type == OptionType::kHelperCount || type == OptionType::kIndices;
  auto bound = [&](double x) { return whole ? std::to_string(static_cast<long long>(x)) : NumberText(x); };
  auto range = [&](const char* what) {
    const std::string hi = max >= 1e30 ? "" : " to " + bound(max);
    return std::string(what) + (hi.empty() ? " >= " + bound(min) : " from " + bound(min) + hi);
  };
  switch (type) {
    case OptionType::kInteger:
      return range("an integer");
    case OptionType::kText:
      return "text";
    case OptionType::kNumber:
      return range("a number");
    case OptionType::kNumberAbove:
      return "a number > " + bound(min) + (max >= 1e30 ? "" : ", at most " + bound(max));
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
    case OptionType::kCountOrAuto:
      return "auto or " + range("a count");
  }
  return "";
}

bool OptionSpec::Named(const std::string& key) const {
  std::string n = key;
  for (char& c : n)
    if (c == '-') c = '_';
  return n == name || (!alias.empty() && alias == key);
}

std::string OptionSpec::Check(const OptionValue& value, const std::string& shown) const {
  std::string detail;
  if (Fits(*this, value, &detail)) return "";
  // Words are quoted; a number written as text (a command line) is not.
  double number = 0;
  const bool word = value.kind == OptionValue::Kind::kText && !ParseDouble(value.text, &number);
  if (detail.empty()) detail = ", got " + (word ? "'" + value.text + "'" : value.Display());
  return shown + " must be " + Accepts() + detail;
}

std::string UnknownOptionMessage(const std::string& key, const std::vector<std::string>& names) {
  return "unknown option '" + key + "'" + NearestKnown(key, names) + " (" + JoinText(names, ", ") + ")";
}

std::string OptionsMarkdown(const std::vector<std::pair<const OptionSpec*, std::string>>& rows) {
  std::string md = "| option | flag | accepts | default | what it does |\n|---|---|---|---|---|\n";
  for (const auto& [o, d] : rows) {
    const std::string name = o->alias.empty() ? "`" + o->name + "`" : "`" + o->name + "` (`" + o->alias + "`)";
    const std::string def = d.empty() ? "none" : "`" + d + "`";
    md += "| " + name + " | `" + o->Flag() + "` | " + o->Accepts() + " | " + def + " | " + o->help + " |\n";
  }
  return md;
}

}  // namespace skinfit
