// Status: the success / error channel of every fallible library call.
//
// The library never throws across its public API and never prints. A call that
// can fail returns a Status; warnings go to a separate std::vector<std::string>
// so that success, errors and warnings stay three distinct channels.
#ifndef SKINFIT_MODEL_STATUS_H_
#define SKINFIT_MODEL_STATUS_H_

#include <string>
#include <utility>
#include <vector>

namespace skinfit {

// What kind of failure a Status carries. The CLI maps these to exit codes
// (kBadInput -> 2, kFitFailed -> 3, kWriteFailed -> 4).
enum class StatusCode {
  kOk = 0,
  kBadInput,     // a file or an argument is malformed or inconsistent
  kFitFailed,    // the solver could not produce a result
  kWriteFailed,  // an output could not be written
  kCancelled,    // the progress callback asked to stop
};

class Status {
 public:
  Status() = default;
  static Status Ok() { return Status(); }
  static Status BadInput(std::string message) { return Status(StatusCode::kBadInput, std::move(message)); }
  static Status FitFailed(std::string message) { return Status(StatusCode::kFitFailed, std::move(message)); }
  static Status WriteFailed(std::string message) { return Status(StatusCode::kWriteFailed, std::move(message)); }
  static Status Cancelled(std::string message) { return Status(StatusCode::kCancelled, std::move(message)); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

  // A copy whose message is "prefix: message" (to add a file name, say).
  Status WithPrefix(const std::string& prefix) const {
    if (ok()) return *this;
    return Status(code_, prefix + ": " + message_);
  }

 private:
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

// Warnings are collected, never printed, by the library.
using Warnings = std::vector<std::string>;

}  // namespace skinfit

#endif  // SKINFIT_MODEL_STATUS_H_
