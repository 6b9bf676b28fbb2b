// Whole-file reads and crash-safe writes.
#pragma once

#include <string>
#include <string_view>

namespace mhslam {

// Reads a whole file; throws InputError naming the file when it cannot be read.
std::string ReadFile(const std::string& path);

// Writes `content` to "<path>.tmp.<pid>" and renames it onto `path`, so a reader
// never sees a half-written file and an interrupted run leaves the previous one.
// Throws InputError naming the file on failure (the temporary is removed).
void WriteFileAtomic(const std::string& path, std::string_view content);

// Appends the shortest text that reads back to exactly `value` (std::to_chars).
void AppendDouble(std::string* out, double value);

}  // namespace mhslam
