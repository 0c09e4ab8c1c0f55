#include "io/text_util.h"

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace skinfit {

bool ParseDouble(std::string_view token, double* value) {
  if (token.empty()) return false;
  // from_chars rejects a leading '+', which some exporters write.
  if (token.front() == '+') {
    token.remove_prefix(1);
    if (token.empty() || token.front() == '+' || token.front() == '-') return false;
  }
  const char* first = token.data();
  const char* last = token.data() + token.size();
  auto result = std::from_chars(first, last, *value, std::chars_format::general);
  if (result.ec != std::errc() || result.ptr != last) return false;
  return std::isfinite(*value);
}

bool ParseInt(std::string_view token, int* value) {
  if (token.empty()) return false;
  if (token.front() == '+') {
    token.remove_prefix(1);
    if (token.empty() || token.front() == '-') return false;
  }
  const char* last = token.data() + token.size();
  auto result = std::from_chars(token.data(), last, *value);
  return result.ec == std::errc() && result.ptr == last;
}

std::vector<std::string> SplitCommas(const std::string& text) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find(',', start);
    if (end == std::string::npos) end = text.size();
    if (end > start) out.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

std::vector<std::string_view> SplitWhitespace(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() &&
           (line[i] == ' ' || line[i] == '\t' || line[i] == '\r' || line[i] == '\f' || line[i] == '\v')) {
      ++i;
    }
    size_t j = i;
    while (j < line.size() &&
           !(line[j] == ' ' || line[j] == '\t' || line[j] == '\r' || line[j] == '\f' || line[j] == '\v')) {
      ++j;
    }
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

std::vector<TextLine> SplitLines(std::string_view text) {
  std::vector<TextLine> lines;
  int number = 1;
  size_t start = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n' || text[i] == '\r') {
      lines.push_back({number++, text.substr(start, i - start)});
      if (text[i] == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      start = i + 1;
    }
  }
  if (start < text.size()) lines.push_back({number, text.substr(start)});
  return lines;
}

std::string FolderOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
}

Status RequireRegularFile(const std::string& path) {
  // The C library would read the path up to its first NUL: another file.
  if (path.find('\0') != std::string::npos) {
    return Status::BadInput(path.substr(0, path.find('\0')) + "...: the path holds a NUL character");
  }
  struct stat st;
  if (stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    return Status::BadInput(
        path + (S_ISDIR(st.st_mode) ? ": is a folder, not a file" : ": not a regular file (a pipe or a device)"));
  }
  return Status::Ok();
}

namespace {

std::atomic<uint64_t> g_text_limit{InputLimits().text_bytes};
std::atomic<uint64_t> g_binary_limit{InputLimits().binary_bytes};

// Opens a regular file and measures it, refusing one over `limit`.
Status OpenInput(const std::string& path, uint64_t limit, const char* kind, std::ifstream* in, uint64_t* size) {
  Status regular = RequireRegularFile(path);
  if (!regular.ok()) return regular;
  in->open(path, std::ios::binary);
  if (!*in) return Status::BadInput(path + ": cannot open (" + std::strerror(errno) + ")");
  in->seekg(0, std::ios::end);
  const std::streamoff end = in->tellg();
  in->seekg(0, std::ios::beg);
  if (end < 0) return Status::BadInput(path + ": cannot tell its size");
  *size = static_cast<uint64_t>(end);
  if (*size > limit) {
    return Status::BadInput(path + ": " + std::to_string(*size) + " bytes, over the " + std::to_string(limit >> 20) +
                            " MiB limit on " + kind + " inputs (--max-input-mb raises it)");
  }
  return Status::Ok();
}

}  // namespace

void SetInputLimits(const InputLimits& limits) {
  g_text_limit = limits.text_bytes;
  g_binary_limit = limits.binary_bytes;
}

InputLimits GetInputLimits() {
  InputLimits l;
  l.text_bytes = g_text_limit;
  l.binary_bytes = g_binary_limit;
  return l;
}

Status ReadFileToString(const std::string& path, std::string* contents, InputKind kind) {
  std::ifstream in;
  uint64_t size = 0;
  const bool text = kind == InputKind::kText;
  Status s = OpenInput(path, text ? g_text_limit.load() : g_binary_limit.load(), text ? "text" : "binary", &in, &size);
  if (!s.ok()) return s;
  std::string data(static_cast<size_t>(size), '\0');
  in.read(data.data(), static_cast<std::streamsize>(size));
  if (in.bad() || in.gcount() != static_cast<std::streamsize>(size)) return Status::BadInput(path + ": read error");
  *contents = std::move(data);
  return Status::Ok();
}

Status ReadFilePrefix(const std::string& path, size_t count, std::string* prefix, uint64_t* file_size) {
  std::ifstream in;
  Status s = OpenInput(path, g_binary_limit.load(), "binary", &in, file_size);
  if (!s.ok()) return s;
  const size_t n = static_cast<size_t>(std::min<uint64_t>(count, *file_size));
  prefix->assign(n, '\0');
  in.read(prefix->data(), static_cast<std::streamsize>(n));
  if (in.bad() || in.gcount() != static_cast<std::streamsize>(n)) return Status::BadInput(path + ": read error");
  return Status::Ok();
}

std::string NearestKnown(const std::string& word, const std::vector<std::string>& known) {
  // Levenshtein distance, two rows; words longer than 64 bytes are no typo.
  if (word.size() > 64) return "";
  auto distance = [](const std::string& a, const std::string& b) {
    std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
      cur[0] = i;
      for (size_t j = 1; j <= b.size(); ++j) {
        const char x = static_cast<char>(std::tolower(static_cast<unsigned char>(a[i - 1])));
        const char y = static_cast<char>(std::tolower(static_cast<unsigned char>(b[j - 1])));
        cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x == y ? 0 : 1)});
      }
      std::swap(prev, cur);
    }
    return prev[b.size()];
  };
  const std::string* best = nullptr;
  size_t best_d = 0;
  for (const std::string& k : known) {
    if (k.size() > 64) continue;
    const size_t d = distance(word, k);
    if (!best || d < best_d) {
      best = &k;
      best_d = d;
    }
  }
  if (best && best_d <= std::max<size_t>(1, word.size() / 3)) return " (did you mean '" + *best + "'?)";
  // A known key with something appended ("holdout_evry" for "holdout").
  for (const std::string& k : known) {
    if (k.size() >= 4 && word.size() > k.size() && word.compare(0, k.size(), k) == 0) {
      return " (did you mean '" + k + "'?)";
    }
  }
  return "";
}

std::string AtLine(const std::string& file, int line, const std::string& message) {
  return file + ":" + std::to_string(line) + ": " + message;
}

std::string PrintableText(std::string_view text, size_t max) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned char c : text.substr(0, max)) {
    if (c >= 32 && c < 127) {
      out.push_back(static_cast<char>(c));
    } else {
      out += "\\x";
      out.push_back(hex[c >> 4]);
      out.push_back(hex[c & 15]);
    }
  }
  if (text.size() > max) out += "...";
  return out;
}

}  // namespace skinfit
