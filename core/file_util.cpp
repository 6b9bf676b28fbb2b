#include "core/file_util.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <memory>

#include "core/error.h"

namespace mhslam {
namespace {
struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;
}  // namespace

std::string ReadFile(const std::string& path) {
  FilePtr f(std::fopen(path.c_str(), "rb"));
  if (!f) throw InputError(path, 0, std::string("cannot open for reading: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(::fileno(f.get()), &st) == 0 && S_ISDIR(st.st_mode)) {
    throw InputError(path, 0, "is a directory, expected a file");
  }
  std::string content;
  // One allocation and one read for regular files; pipes and the like grow as they come.
  if (st.st_size > 0) content.resize(static_cast<size_t>(st.st_size));
  size_t used = std::fread(content.data(), 1, content.size(), f.get());
  char buffer[1 << 16];
  size_t n = 0;
  content.resize(used);
  while ((n = std::fread(buffer, 1, sizeof(buffer), f.get())) > 0) content.append(buffer, n);
  if (std::ferror(f.get())) throw InputError(path, 0, std::string("read failed: ") + std::strerror(errno));
  return content;
}

void WriteFileAtomic(const std::string& path, std::string_view content) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    FilePtr f(std::fopen(tmp.c_str(), "wb"));
    if (!f) throw InputError(path, 0, std::string("cannot open for writing: ") + std::strerror(errno));
    // (an empty view's data() may be null, which fwrite must not get)
    const bool ok = (content.empty() || std::fwrite(content.data(), 1, content.size(), f.get()) == content.size()) &&
                    std::fflush(f.get()) == 0;
    if (!ok) {
      const int err = errno;
      f.reset();
      std::remove(tmp.c_str());
      throw InputError(path, 0, std::string("write failed: ") + std::strerror(err));
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    std::remove(tmp.c_str());
    throw InputError(path, 0, std::string("cannot rename temporary file into place: ") + std::strerror(err));
  }
}

void AppendDouble(std::string* out, double value) {
  char buffer[64];
  // fixed notation where it stays short (stamps like 1700000000.0333333 read as humans
  // and every tool expect), the shortest general form otherwise; both round-trip
  const double a = std::abs(value);
  const bool fixed = a == 0.0 || (a >= 1e-4 && a < 1e16);
  const auto result = fixed ? std::to_chars(buffer, buffer + sizeof(buffer), value, std::chars_format::fixed)
                            : std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->append(buffer, result.ptr);
}

}  // namespace mhslam
