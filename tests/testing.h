// Test helpers: Eigen/pose matchers, deterministic synthetic trajectories,
// temporary folders, and the paths fixed at configure time.
#pragma once

#include <cstdint>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/pose.h"
#include "core/trajectory.h"

namespace mhslam::testing {

// The shared reference data folder (../shared/testdata), fixed at configure time.
std::string TestdataPath(const std::string& relative);
// A path inside the source tree (scenes/, scripts/, tests/...), fixed at configure time.
// The absolute paths live in testing.cpp alone, so a checkout elsewhere recompiles one
// file, not every test (ccache keys hold the preprocessed text).
std::string SourcePath(const std::string& relative);
// The source tree's root.
std::string SourceDir();
// Fails the current test (with a clear message) when the shared data is absent.
bool RequireTestdata(const std::string& relative);

// The folder of rendered sequences the tests share: $MHSLAM_TEST_CACHE, else the build
// tree's test_cache.
std::string TestCacheDir();

// A fresh, empty folder under the system temp dir, removed at destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }
  // Writes `content` to File(name) and returns its path.
  std::string Write(const std::string& name, const std::string& content) const;

 private:
  std::string path_;
};

// A smooth, non-planar trajectory of `n` poses at `rate_hz`, starting at `t0`,
// from a fixed seed (Lissajous-like path with varying heading).
Trajectory MakeTrajectory(size_t n, double t0 = 1000.0, double rate_hz = 30.0, uint32_t seed = 7);

// Runs the mhslam CLI with `args` (shell-quoted by the caller); returns the exit
// status and fills stdout/stderr.
int RunCli(const std::string& args, std::string* out = nullptr, std::string* err = nullptr);
// The mhslam CLI binary's path (for commands RunCli cannot form).
std::string CliBinary();

MATCHER_P2(IsNearMatrix, expected, tol, "") {
  const double diff = (arg - expected).cwiseAbs().maxCoeff();
  *result_listener << "max abs difference " << diff;
  return diff <= tol;
}

MATCHER_P2(IsNearPose, expected, tol, "") {
  const double diff = (arg.matrix() - expected.matrix()).cwiseAbs().maxCoeff();
  *result_listener << "max abs difference " << diff;
  return diff <= tol;
}

}  // namespace mhslam::testing
