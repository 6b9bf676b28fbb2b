#include "tests/testing.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace mhslam::testing {

std::string TestdataPath(const std::string& relative) {
  return std::string(MHSLAM_TESTDATA_DIR) + "/" + relative;
}

std::string SourceDir() { return MHSLAM_SOURCE_DIR; }

std::string SourcePath(const std::string& relative) { return SourceDir() + "/" + relative; }

bool RequireTestdata(const std::string& relative) {
  const std::string path = TestdataPath(relative);
  if (std::filesystem::exists(path)) return true;
  ADD_FAILURE() << "shared test data missing: " << path
                << " (expected ../shared/testdata beside the checkout, or configure with "
                   "-DMHSLAM_TESTDATA_DIR=...)";
  return false;
}

std::string TestCacheDir() {
  const char* dir = std::getenv("MHSLAM_TEST_CACHE");
  return dir && *dir ? std::string(dir) : std::string(MHSLAM_TEST_CACHE_DEFAULT);
}

TempDir::TempDir() {
  std::string templ = (std::filesystem::temp_directory_path() / "mhslam-test-XXXXXX").string();
  char* made = ::mkdtemp(templ.data());
  if (!made) throw std::runtime_error("mkdtemp failed");
  path_ = made;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string TempDir::Write(const std::string& name, const std::string& content) const {
  const std::string path = File(name);
  std::ofstream(path, std::ios::binary) << content;
  return path;
}

Trajectory MakeTrajectory(size_t n, double t0, double rate_hz, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * M_PI);
  const double px = phase(rng), py = phase(rng), pz = phase(rng), pr = phase(rng);
  Trajectory traj;
  traj.Reserve(n, true);
  for (size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / rate_hz;
    const Eigen::Vector3d p(3.0 * std::sin(0.21 * t + px), 2.0 * std::sin(0.37 * t + py),
                            0.5 * std::sin(0.13 * t + pz) + 1.2);
    const Eigen::Quaterniond q = Eigen::AngleAxisd(0.3 * t + pr, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(0.2 * std::sin(0.5 * t), Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(0.1 * std::cos(0.3 * t), Eigen::Vector3d::UnitY());
    Pose3 T = Pose3::Identity();
    T.linear() = q.toRotationMatrix();
    T.translation() = p;
    traj.Append(t0 + t, T);
  }
  return traj;
}

std::string CliBinary() { return MHSLAM_CLI; }

int RunCli(const std::string& args, std::string* out, std::string* err) {
  TempDir tmp;
  const std::string out_path = tmp.File("stdout"), err_path = tmp.File("stderr");
  const std::string cmd = std::string("'") + MHSLAM_CLI + "' " + args + " >'" + out_path + "' 2>'" + err_path + "'";
  const int status = std::system(cmd.c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  if (out) *out = slurp(out_path);
  if (err) *err = slurp(err_path);
  if (status == -1) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace mhslam::testing
