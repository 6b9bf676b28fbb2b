// Failure channels of mhslam (see STYLE.md "three kinds of failure"):
//  - bad input (a file, a flag): throw InputError, naming the file, the line and
//    what was expected; the CLI turns it into exit status 2;
//  - broken invariants: MHSLAM_CHECK, which throws LogicError (a bug, exit status 1);
//  - expected outcomes (no marker seen, tracking lost): std::optional / status values.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace mhslam {

// Bad input. `file` may be empty (a flag), `line` is 1-based, 0 when not applicable.
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& file, int line, const std::string& message);
  explicit InputError(const std::string& message) : InputError("", 0, message) {}

  const std::string& file() const { return file_; }
  int line() const { return line_; }
  // The message without the "file:line: " prefix.
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  int line_ = 0;
  std::string message_;
};

// A broken invariant: a bug in mhslam, not in the input.
class LogicError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

namespace internal {
[[noreturn]] void CheckFailed(const char* expr, const char* file, int line, const std::string& msg);
}  // namespace internal

}  // namespace mhslam

#define MHSLAM_CHECK(cond, msg)                                                     \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::ostringstream mhslam_check_os_;                                          \
      mhslam_check_os_ << msg;                                                      \
      ::mhslam::internal::CheckFailed(#cond, __FILE__, __LINE__, mhslam_check_os_.str()); \
    }                                                                               \
  } while (false)
