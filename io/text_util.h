// Locale-independent text parsing shared by the text format readers:
// numbers, tokens, comma lists, lines. (Reading files and their size
// limits: io/input_files.h; message helpers: io/messages.h.)
#ifndef SKINFIT_IO_TEXT_UTIL_H_
#define SKINFIT_IO_TEXT_UTIL_H_

#include <string>
#include <string_view>
#include <vector>

namespace skinfit {

// Parses a whole token as a finite double ("1", "-2.5e-3", "+4"), whatever the
// C locale. Returns false for anything else (including "nan" and "inf").
bool ParseDouble(std::string_view token, double* value);

// Parses a whole token as an int (optional sign, decimal digits).
bool ParseInt(std::string_view token, int* value);

// Splits a line on blanks and tabs (no empty tokens).
std::vector<std::string_view> SplitWhitespace(std::string_view line);

// "a,b,,c" -> {"a", "b", "c"}: the comma-separated items, empty ones dropped.
std::vector<std::string> SplitCommas(const std::string& text);

// The items with `separator` between them ({"a", "b"}, ", " -> "a, b").
std::string JoinText(const std::vector<std::string>& items, const char* separator);

// A line of a text file: its 1-based number and its text without the line
// ending (LF, CRLF or a lone CR).
struct TextLine {
  int number;
  std::string_view text;
};

// Splits text into lines (the last line need not end with a newline).
std::vector<TextLine> SplitLines(std::string_view text);

}  // namespace skinfit

#endif  // SKINFIT_IO_TEXT_UTIL_H_
