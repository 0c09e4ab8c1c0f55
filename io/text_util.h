// Locale-independent text helpers shared by the text format readers.
#ifndef SKINFIT_IO_TEXT_UTIL_H_
#define SKINFIT_IO_TEXT_UTIL_H_

#include <cstdint>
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

// "a,b,,c" -> {"a", "b", "c"}: the comma-separated items, empty ones dropped.
std::vector<std::string> SplitCommas(const std::string& text);

// A line of a text file: its 1-based number and its text without the line
// ending (LF, CRLF or a lone CR).
struct TextLine {
  int number;
  std::string_view text;
};

// Splits text into lines (the last line need not end with a newline).
std::vector<TextLine> SplitLines(std::string_view text);

// The largest input file read (process-wide; `--max-input-mb` sets it):
// text inputs (OBJ, BVH, manifests, job lists, .gltf) and binary ones
// (.glb, .npy). A file over its limit is refused before it is read, with
// its size, the limit and the flag that raises it.
struct InputLimits {
  uint64_t text_bytes = uint64_t(512) << 20;    // 512 MiB
  uint64_t binary_bytes = uint64_t(4096) << 20;  // 4 GiB (no glTF is larger)
};
void SetInputLimits(const InputLimits& limits);
InputLimits GetInputLimits();

enum class InputKind { kText, kBinary };

// Reads a whole file (a regular file within its kind's limit). The error
// names the file.
Status ReadFileToString(const std::string& path, std::string* contents, InputKind kind = InputKind::kText);

// The folder of `path` ("." for a bare file name, "/" for a file in the
// root): where the files it references are looked up.
std::string FolderOf(const std::string& path);

// Reads at most `count` bytes from the start of a regular file within the
// binary limit (a header to check before reading the rest), and its size.
Status ReadFilePrefix(const std::string& path, size_t count, std::string* prefix, uint64_t* file_size);

// Ok unless `path` exists and is not a regular file: inputs are read from
// regular files only, since a folder reads as nothing and a FIFO or a device
// (/dev/zero) could block or never end. A missing path is left to the opener.
Status RequireRegularFile(const std::string& path);

// " (did you mean 'X'?)" for the known word nearest to `word` when it is
// near enough to be a typo (an edit distance of at most a third of its
// length, at least 1; or the known word with something appended), else "".
// For unknown keys and options.
std::string NearestKnown(const std::string& word, const std::vector<std::string>& known);

// Text read from a file as a message may show it: bytes outside printable
// ASCII as \xNN, at most `max` bytes of it ("..." after).
std::string PrintableText(std::string_view text, size_t max = 200);

// "file:line: message" for reader errors.
std::string AtLine(const std::string& file, int line, const std::string& message);

}  // namespace skinfit

#endif  // SKINFIT_IO_TEXT_UTIL_H_
