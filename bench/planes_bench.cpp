// Reference-plane extraction from a 2,000,000-point LiDAR cloud (target: under 10 s),
// the cloud simulated along scenes/seq06.yaml (three corridors, three rooms).
#include <benchmark/benchmark.h>

#include "eval/reference_walls.h"
#include "synth/lidar.h"
#include "synth/scene_io.h"

namespace {

const std::vector<Eigen::Vector3f>& Cloud() {
  static const std::vector<Eigen::Vector3f> points = [] {
    using namespace mhslam::synth;
    const Scene scene = LoadScene(std::string(MHSLAM_SOURCE_DIR) + "/scenes/seq06.yaml");
    const SceneGeometry g = BuildGeometry(scene);
    const Motion motion(scene.trajectory);
    const Renderer renderer(scene, g);
    return SimulateLidar(scene, renderer, motion, 0.0, motion.duration(), 2000000);
  }();
  return points;
}

void BM_ExtractPlanes2M(benchmark::State& state) {
  const auto& points = Cloud();
  size_t walls = 0;
  for (auto _ : state) {
    const auto planes = mhslam::eval::ExtractPlanes(points);
    walls = 0;
    for (const auto& p : planes) walls += p.kind == mhslam::eval::PlaneKind::kWall;
  }
  state.counters["points"] = static_cast<double>(points.size());
  state.counters["walls"] = static_cast<double>(walls);
}
BENCHMARK(BM_ExtractPlanes2M)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
