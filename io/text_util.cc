#include "io/text_util.h"

#include <sys/stat.h>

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

Status RequireRegularFile(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    return Status::BadInput(
        path + (S_ISDIR(st.st_mode) ? ": is a folder, not a file" : ": not a regular file (a pipe or a device)"));
  }
  return Status::Ok();
}

Status ReadFileToString(const std::string& path, std::string* contents) {
  Status regular = RequireRegularFile(path);
  if (!regular.ok()) return regular;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return Status::BadInput(path + ": cannot open (" + std::strerror(errno) + ")");
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return Status::BadInput(path + ": read error");
  *contents = ss.str();
  return Status::Ok();
}

std::string AtLine(const std::string& file, int line, const std::string& message) {
  return file + ":" + std::to_string(line) + ": " + message;
}

}  // namespace skinfit
