// ATE of two 1,000,000-pose TUM files: parse + associate + align + statistics.
// Target (issue 2): under 1.0 s end to end on the 2-core development machine.
//
// The files are generated once into a temporary folder: a 100 Hz reference and an
// estimate sampled at 100 Hz with a 3 ms clock offset, noise and a rigid offset.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <future>
#include <random>

#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "eval/pose_error.h"

namespace {

using namespace mhslam;

constexpr size_t kPoses = 1000000;

struct Files {
  std::string dir, gt, est;
  Files() {
    dir = (std::filesystem::temp_directory_path() / "mhslam-ate-bench").string();
    std::filesystem::create_directories(dir);
    gt = dir + "/gt.txt";
    est = dir + "/est.txt";
    std::mt19937 rng(1);
    std::normal_distribution<double> noise(0.0, 0.01);
    Trajectory ref, e;
    ref.Reserve(kPoses, true);
    e.Reserve(kPoses, true);
    const Eigen::Quaterniond q_off(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
    for (size_t i = 0; i < kPoses; ++i) {
      const double t = 1311868164.0 + 0.01 * static_cast<double>(i);
      const double s = 0.01 * static_cast<double>(i);
      Pose3 T = Pose3::Identity();
      T.translation() = Eigen::Vector3d(20 * std::sin(0.001 * s), 15 * std::cos(0.0013 * s), 1.0 + std::sin(0.01 * s));
      T.linear() = Eigen::AngleAxisd(0.05 * s, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      ref.Append(t, T);
      Pose3 Te = T;
      Te.translation() = q_off * T.translation() + Eigen::Vector3d(1 + noise(rng), 2 + noise(rng), noise(rng));
      e.Append(t + 0.003, Te);
    }
    WriteTrajectory(gt, ref, TrajectoryFormat::kTum);
    WriteTrajectory(est, e, TrajectoryFormat::kTum);
  }
};

const Files& GetFiles() {
  static const Files files;
  return files;
}

void BM_AteEndToEnd(benchmark::State& state) {
  const Files& f = GetFiles();
  for (auto _ : state) {
    // the two files are parsed concurrently, as `mhslam eval ate` does
    auto ref_future = std::async(std::launch::async, [&] { return ReadTrajectory(f.gt); });
    const Trajectory est = ReadTrajectory(f.est);
    const Trajectory ref = ref_future.get();
    eval::AteOptions options;
    options.keep_trajectories = false;  // as the CLI without --save-aligned
    const eval::AteResult r = eval::ComputeAte(ref, est, options);
    benchmark::DoNotOptimize(r.stats.rmse);
    state.counters["pairs"] = static_cast<double>(r.stats.count);
  }
}
BENCHMARK(BM_AteEndToEnd)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ParseTum1M(benchmark::State& state) {
  const std::string text = ReadFile(GetFiles().gt);
  for (auto _ : state) {
    const Trajectory t = ParseTrajectory(text, "gt.txt");
    benchmark::DoNotOptimize(t.positions.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * text.size()));
}
BENCHMARK(BM_ParseTum1M)->Unit(benchmark::kMillisecond);

struct Loaded {
  Trajectory ref, est;
  Loaded() : ref(ReadTrajectory(GetFiles().gt)), est(ReadTrajectory(GetFiles().est)) {}
};
const Loaded& GetLoaded() {
  static const Loaded loaded;
  return loaded;
}

void BM_AssociateNearest1M(benchmark::State& state) {
  const Loaded& l = GetLoaded();
  for (auto _ : state) {
    const eval::Association a = eval::AssociateByTime(l.ref, l.est, {});
    benchmark::DoNotOptimize(a.ref_indices.data());
  }
}
BENCHMARK(BM_AssociateNearest1M)->Unit(benchmark::kMillisecond);

void BM_AssociateOneToOne1M(benchmark::State& state) {
  const Loaded& l = GetLoaded();
  eval::AssociationOptions o;
  o.method = eval::AssociationMethod::kOneToOne;
  for (auto _ : state) {
    const eval::Association a = eval::AssociateByTime(l.ref, l.est, o);
    benchmark::DoNotOptimize(a.ref_indices.data());
  }
}
BENCHMARK(BM_AssociateOneToOne1M)->Unit(benchmark::kMillisecond);

void BM_Umeyama1M(benchmark::State& state) {
  const Loaded& l = GetLoaded();
  for (auto _ : state) {
    const auto S = eval::Umeyama(l.est.positions, l.ref.positions, true, kPoses);
    benchmark::DoNotOptimize(S->scale);
  }
}
BENCHMARK(BM_Umeyama1M)->Unit(benchmark::kMillisecond);

void BM_Statistics1M(benchmark::State& state) {
  std::mt19937 rng(2);
  std::exponential_distribution<double> d(100.0);
  std::vector<double> e(kPoses);
  for (double& v : e) v = d(rng);
  for (auto _ : state) {
    const eval::ErrorStatistics s = eval::ComputeStatistics(e);
    benchmark::DoNotOptimize(s.median);
  }
}
BENCHMARK(BM_Statistics1M)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
