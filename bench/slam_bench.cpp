// SLAM back-end kernels: the Gauss-Newton pose refinement of tracking, the Ceres local
// bundle adjustment, and the loop correction's pose graph and global bundle adjustment
// against map size, on synthetic maps of realistic size. Whole-run throughput
// (frames/s, per-stage medians and 95th percentiles) is what `mhslam run` writes into
// stats.json ("totals", "timing"); scripts/slam_bench.sh prints it for the small scenes.
#include <random>

#include <benchmark/benchmark.h>

#include "slam/map.h"
#include "slam/optimizer.h"
#include "slam/place_recognition.h"
#include "slam/pose_graph.h"
#include "slam/rolling_shutter.h"
#include "slam/se3.h"

namespace {

using namespace mhslam;
using namespace mhslam::slam;

const CameraCalibration kCalib;

void BM_OptimizePose(benchmark::State& state) {
  const PinholeCamera cam(kCalib);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<PoseObservation> obs;
  for (int i = 0; i < state.range(0); ++i) {
    const Eigen::Vector3d p(2.0 * u(rng), 1.5 * u(rng), 4.0 + 2.0 * u(rng));
    obs.push_back({p, cam.Project(p) + Eigen::Vector2d(0.5 * u(rng), 0.5 * u(rng)), 1.0, 1.0, i % 10 == 0});
  }
  int inliers = 0;
  for (auto _ : state) {
    auto o = obs;
    Pose3 T = ExpSE3((Vector6d() << 0.05, 0.02, -0.03, 0.01, 0.02, -0.01).finished());
    inliers = OptimizePose(cam, &o, &T);
  }
  state.counters["inliers"] = inliers;
}
BENCHMARK(BM_OptimizePose)->Arg(300)->Arg(1000)->Unit(benchmark::kMicrosecond);

// A frame's rolling-shutter compensation (--rolling-shutter): 2000 keypoints and four
// markers, in a 40 deg/s turn.
void BM_CompensateRollingShutter(benchmark::State& state) {
  const PinholeCamera cam(kCalib);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> x(0.0, kCalib.image_width - 1.0), y(0.0, kCalib.image_height - 1.0);
  FrameFeatures f;
  for (int i = 0; i < state.range(0); ++i) f.points.emplace_back(x(rng), y(rng));
  for (int m = 0; m < 4; ++m) {
    MarkerObservation o;
    for (auto& c : o.corners_undistorted) c = Eigen::Vector2d(x(rng), y(rng));
    f.markers.push_back(o);
  }
  const Eigen::Vector3d w(0.02, -0.70, 0.01);
  for (auto _ : state) {
    FrameFeatures g = f;
    CompensateRollingShutter(cam, 0.02 / (kCalib.image_height - 1), w, &g);
    benchmark::DoNotOptimize(g.points.data());
  }
}
BENCHMARK(BM_CompensateRollingShutter)->Arg(2000)->Unit(benchmark::kMicrosecond);

// --rolling-shutter-flow's arithmetic for a frame: the motion field fitted to the flows
// of 300 tracked keypoints (three Huber rounds), then 2000 keypoints moved by it.
void BM_CompensateByImageMotion(benchmark::State& state) {
  const PinholeCamera cam(kCalib);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> x(0.0, kCalib.image_width - 1.0), y(0.0, kCalib.image_height - 1.0);
  std::normal_distribution<double> noise(0.0, 20.0);  // pixels a second: 0.7 px a frame at 30 frames/s
  MotionField truth;
  truth << 0.02, 0.70, 0.01, 0.05, 0.0, 0.2;
  std::vector<Eigen::Vector2d> px, flow, all;
  for (int i = 0; i < 300; ++i) {
    px.emplace_back(x(rng), y(rng));
    flow.push_back(MotionFieldFlow(cam, truth, px.back()) + Eigen::Vector2d(noise(rng), noise(rng)));
  }
  for (int i = 0; i < state.range(0); ++i) all.emplace_back(x(rng), y(rng));
  const double line_s = 0.02 / (kCalib.image_height - 1);
  for (auto _ : state) {
    MotionField field;
    if (!FitMotionField(cam, px, flow, 60.0, &field)) state.SkipWithError("no field");
    std::vector<Eigen::Vector2d> out(all.size());
    for (size_t i = 0; i < all.size(); ++i) out[i] = CompensateByFlow(cam, line_s, all[i], MotionFieldFlow(cam, field, all[i]));
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_CompensateByImageMotion)->Arg(2000)->Unit(benchmark::kMicrosecond);

// A corridor-like map: keyframes 0.15 m apart looking along z at points 2-8 m away.
struct SyntheticMap {
  Map map;
  ScalePyramid pyramid{8, 1.2};
  PinholeCamera cam{kCalib};
  SyntheticMap(int keyframes, int points) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::normal_distribution<double> noise(0.0, 0.7);
    std::vector<Eigen::Vector3d> X;
    for (int i = 0; i < points; ++i) X.emplace_back(1.5 * u(rng), 0.8 * u(rng), 5.0 + 3.0 * u(rng));
    for (int k = 0; k < keyframes; ++k) {
      KeyFrame& kf = map.AddKeyFrame();
      kf.T_c_w = Pose3::Identity();
      kf.T_c_w.translation() = Eigen::Vector3d(0.01 * k, 0.0, -0.15 * k);
      for (int i = 0; i < points; ++i) {
        const Eigen::Vector3d pc = kf.T_c_w * X[static_cast<size_t>(i)];
        const Eigen::Vector2d uv = cam.Project(pc);
        if (pc.z() < 0.5 || !cam.Inside(uv)) continue;
        kf.features.points.push_back(uv + Eigen::Vector2d(noise(rng), noise(rng)));
        kf.features.octave.push_back(i % 3);
        kf.features.angle.push_back(0.f);
        kf.features.descriptors.push_back({});
      }
      kf.point_of.assign(kf.features.points.size(), -1);
    }
    for (int i = 0; i < points; ++i) {
      MapPoint& mp = map.AddPoint(X[static_cast<size_t>(i)] + Eigen::Vector3d(0.02 * u(rng), 0.02 * u(rng), 0.05 * u(rng)));
      (void)mp;
    }
    // Observations: keypoints were pushed in point order, skipping the invisible ones.
    for (int k = 0; k < keyframes; ++k) {
      KeyFrame& kf = map.keyframe(k);
      size_t idx = 0;
      for (int i = 0; i < points && idx < kf.point_of.size(); ++i) {
        const Eigen::Vector3d pc = kf.T_c_w * X[static_cast<size_t>(i)];
        if (pc.z() < 0.5 || !cam.Inside(cam.Project(pc))) continue;
        map.AddObservation(i, k, static_cast<int>(idx++));
      }
    }
    for (int k = 0; k < keyframes; ++k) map.UpdateCovisibility(k);
    for (int i = 0; i < points; ++i) map.UpdatePoint(i, pyramid);
  }
};

void BM_LocalBundleAdjustment(benchmark::State& state) {
  const int keyframes = static_cast<int>(state.range(0)), points = static_cast<int>(state.range(1));
  LocalBaStats stats;
  for (auto _ : state) {
    state.PauseTiming();
    SyntheticMap m(keyframes, points);
    state.ResumeTiming();
    stats = LocalBundleAdjustment(&m.map, keyframes - 1, m.cam, m.pyramid);
  }
  state.counters["local_kf"] = stats.local_keyframes;
  state.counters["observations"] = stats.observations;
}
BENCHMARK(BM_LocalBundleAdjustment)->Args({12, 1000})->Args({20, 3000})->Unit(benchmark::kMillisecond);

// The loop correction's pose graph: a walk of N keyframes (each linked to the previous
// and to its 5 next neighbours, as covisibility does), drifted, pulled back by a prior
// on the last one with the first tenth fixed.
void MakeDriftedWalk(int n, Map* map) {
  for (int k = 0; k < n; ++k) {
    KeyFrame& kf = map->AddKeyFrame();
    Pose3 T_w_c = Pose3::Identity();
    T_w_c.linear() = ExpSO3(Eigen::Vector3d(0.0, 0.002 * k, 0.0));  // drifting heading
    T_w_c.translation() = Eigen::Vector3d(0.3 * k, 0.0, 0.0);
    kf.T_c_w = T_w_c.inverse();
    for (int d = 2; d <= 5 && k - d >= 0; ++d) {
      kf.covisible[k - d] = 150;
      map->keyframe(k - d).covisible[k] = 150;
    }
  }
}

void BM_PoseGraphLoop(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::set<int> fixed;
  for (int k = 0; k < n / 10; ++k) fixed.insert(k);
  PoseGraphStats stats;
  for (auto _ : state) {
    state.PauseTiming();
    Map map;
    MakeDriftedWalk(n, &map);
    Pose3 target = map.keyframe(n - 1).T_c_w;
    target.translation() += Eigen::Vector3d(0.5, 0.0, 0.3);
    state.ResumeTiming();
    stats = OptimisePoseGraph(&map, EssentialGraph(map), {{n - 1, target, 1e4}}, fixed);
  }
  state.counters["edges"] = stats.edges;
}
BENCHMARK(BM_PoseGraphLoop)->Arg(100)->Arg(300)->Arg(1000)->Unit(benchmark::kMillisecond);

// The global bundle adjustment that follows a loop (and ends a run), against map size.
void BM_GlobalBundleAdjustment(benchmark::State& state) {
  const int keyframes = static_cast<int>(state.range(0)), points = static_cast<int>(state.range(1));
  LocalBaStats stats;
  for (auto _ : state) {
    state.PauseTiming();
    SyntheticMap m(keyframes, points);
    state.ResumeTiming();
    stats = GlobalBundleAdjustment(&m.map, m.cam, m.pyramid);
  }
  state.counters["observations"] = stats.observations;
}
BENCHMARK(BM_GlobalBundleAdjustment)->Args({30, 2000})->Args({60, 4000})->Unit(benchmark::kMillisecond);

// Keypoint loop detection's place recognition (slam/place_recognition.h), on random
// 256-bit descriptors in images of 2000 (an ORB frame's budget): training the 10^4-word
// vocabulary on `images` of them (the default 10^5-descriptor sample), one keyframe's
// bag of words, and a query against a database of `images` keyframes.
std::vector<std::vector<mhslam::slam::Descriptor>> RandomImages(int images) {
  std::mt19937_64 rng(5);
  std::vector<std::vector<mhslam::slam::Descriptor>> out(static_cast<size_t>(images));
  for (auto& im : out) {
    for (int i = 0; i < 2000; ++i) im.push_back({rng(), rng(), rng(), rng()});
  }
  return out;
}

std::vector<const std::vector<mhslam::slam::Descriptor>*> Pointers(const std::vector<std::vector<mhslam::slam::Descriptor>>& images) {
  std::vector<const std::vector<mhslam::slam::Descriptor>*> p;
  for (const auto& im : images) p.push_back(&im);
  return p;
}

void BM_VocabularyTrain(benchmark::State& state) {
  const auto images = RandomImages(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(mhslam::slam::Vocabulary::Train(Pointers(images)));
}
BENCHMARK(BM_VocabularyTrain)->Arg(10)->Arg(80)->Unit(benchmark::kMillisecond);

void BM_VocabularyTransform(benchmark::State& state) {
  const auto images = RandomImages(20);
  const auto v = mhslam::slam::Vocabulary::Train(Pointers(images));
  for (auto _ : state) benchmark::DoNotOptimize(v.Transform(images[3]));
}
BENCHMARK(BM_VocabularyTransform)->Unit(benchmark::kMicrosecond);

void BM_KeyFrameDatabaseQuery(benchmark::State& state) {
  const auto images = RandomImages(static_cast<int>(state.range(0)));
  const auto v = mhslam::slam::Vocabulary::Train(Pointers(images));
  mhslam::slam::KeyFrameDatabase db;
  for (size_t i = 1; i < images.size(); ++i) db.Add(static_cast<int>(i), v.Transform(images[i]));
  const auto bow = v.Transform(images[0]);
  for (auto _ : state) benchmark::DoNotOptimize(db.Query(bow, 0.0, [](int) { return false; }));
}
BENCHMARK(BM_KeyFrameDatabaseQuery)->Arg(100)->Arg(400)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
