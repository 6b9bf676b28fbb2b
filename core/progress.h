// A progress line on stderr for long runs: "what: done/total, rate/s, ETA". Quiet when
// stderr is not a terminal or when asked; throttled to a few updates a second.
#pragma once

#include <chrono>
#include <string>

namespace mhslam {

class Progress {
 public:
  Progress(std::string what, size_t total, bool quiet = false);
  ~Progress();
  void Update(size_t done);
  void Finish();  // ends the line

 private:
  std::string what_;
  size_t total_;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace mhslam
