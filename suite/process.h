// Child processes of the suite: each job is `mhslam suite job ...` in its own process
// (a crash or an abort in one run cannot take the suite down, and jobs run in
// parallel), and a job runs `mhslam render` and `mhslam run` the same way.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace mhslam::suite {

// The running mhslam binary (/proc/self/exe).
std::string SelfExecutable();

// Starts argv[0] with argv, stdout and stderr appended to `log_path` (inherited when
// empty). Throws InputError when the log cannot be opened or the program not started.
pid_t StartProcess(const std::vector<std::string>& argv, const std::string& log_path);

// Waits for `pid`: its exit status, or 128 + the signal that ended it.
int WaitProcess(pid_t pid);
// Waits for any child; returns its pid and sets *status as WaitProcess does; -1 when
// interrupted by a signal (EINTR). LogicError when there is no child to wait for.
pid_t WaitAnyProcess(int* status);

// StartProcess + WaitProcess.
int RunProcess(const std::vector<std::string>& argv, const std::string& log_path);

// A shell word: 'quoted' unless it is made of safe characters only.
std::string ShellQuote(const std::string& word);
std::string ShellCommand(const std::vector<std::string>& argv);

// An exclusive advisory lock (flock) on `path` (created), held while the object lives.
class FileLock {
 public:
  explicit FileLock(const std::string& path);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

// The current time, UTC, ISO 8601 ("2026-12-16T10:06:52Z").
std::string UtcNow();

// The output of a command (popen), trailing newline removed; empty on failure.
std::string CommandOutput(const std::string& command);

}  // namespace mhslam::suite
