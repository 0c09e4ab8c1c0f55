// Locale-independent text helpers shared by the text format readers.
#ifndef SKINFIT_IO_TEXT_UTIL_H_
#define SKINFIT_IO_TEXT_UTIL_H_

#include <string>
#include <string_view>
#include <vector>

#include "model/status.h"

namespace skinfit {

// Parses a whole token as a finite double ("1", "-2.5e-3", "+4"), whatever the
// C locale. Returns false for anything else (including "nan" and "inf").
bool ParseDouble(std::string_view token, double* value);

// Parses a whole token as an int (optional sign, decimal digits).
bool ParseInt(std::string_view token, int* value);

// Splits a line on blanks and tabs (no empty tokens).
std::vector<std::string_view> SplitWhitespace(std::string_view line);

// A line of a text file: its 1-based number and its text without the line
// ending (LF, CRLF or a lone CR).
struct TextLine {
  int number;
  std::string_view text;
};

// Splits text into lines (the last line need not end with a newline).
std::vector<TextLine> SplitLines(std::string_view text);

// Reads a whole file. The error names the file.
Status ReadFileToString(const std::string& path, std::string* contents);

// Ok unless `path` exists and is not a regular file: inputs are read from
// regular files only, since a folder reads as nothing and a FIFO or a device
// (/dev/zero) could block or never end. A missing path is left to the opener.
Status RequireRegularFile(const std::string& path);

// "file:line: message" for reader errors.
std::string AtLine(const std::string& file, int line, const std::string& message);

}  // namespace skinfit

#endif  // SKINFIT_IO_TEXT_UTIL_H_
