#include "io/messages.h"

#include <algorithm>
#include <cctype>
#include <cstdio>

namespace skinfit {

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
