#include "core/error.h"

namespace mhslam {
namespace {
std::string Compose(const std::string& file, int line, const std::string& message) {
  std::string out;
  if (!file.empty()) {
    out += file;
    if (line > 0) out += ":" + std::to_string(line);
    out += ": ";
  }
  return out + message;
}
}  // namespace

InputError::InputError(const std::string& file, int line, const std::string& message)
    : std::runtime_error(Compose(file, line, message)), file_(file), line_(line), message_(message) {}

namespace internal {
void CheckFailed(const char* expr, const char* file, int line, const std::string& msg) {
  throw LogicError(std::string("internal check failed: ") + expr + " at " + file + ":" +
                   std::to_string(line) + (msg.empty() ? "" : ": " + msg));
}
}  // namespace internal
}  // namespace mhslam
