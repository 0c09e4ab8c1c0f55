// Helpers for error messages: the nearest known word of a typo, file text
// as a message may show it, "file:line: message".
#ifndef SKINFIT_IO_MESSAGES_H_
#define SKINFIT_IO_MESSAGES_H_

#include <string>
#include <string_view>
#include <vector>

namespace skinfit {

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

#endif  // SKINFIT_IO_MESSAGES_H_
