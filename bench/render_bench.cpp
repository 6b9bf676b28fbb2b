// Renderer throughput at 640x480, 4 spp, default sensor model, on the small scenes:
// frames/s of rendering alone (frames kept in memory), the Mrays/s it implies and the
// thread-time split between tracing, shading and the sensor model; PNG encoding of a
// noisy frame by zlib level and strategy; and the LiDAR.
//   build/bench/render_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "synth/lidar.h"
#include "synth/motion.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"

namespace {

using namespace mhslam::synth;

struct Fixture {
  Scene scene;
  SceneGeometry geometry;
  Motion motion;
  Renderer renderer;
  explicit Fixture(const std::string& name)
      : scene(LoadScene(std::string(MHSLAM_SOURCE_DIR) + "/scenes/" + name + ".yaml")),
        geometry(BuildGeometry(scene)),
        motion(scene.trajectory),
        renderer(scene, geometry) {}
};

Fixture& Get(const std::string& name) {
  static std::map<std::string, std::unique_ptr<Fixture>> cache;
  auto& f = cache[name];
  if (!f) f = std::make_unique<Fixture>(name);
  return *f;
}

void BM_RenderFrame(benchmark::State& state, const std::string& scene) {
  Fixture& f = Get(scene);
  FrameTimings sum;
  uint64_t frame = 0;
  for (auto _ : state) {
    const double t = std::fmod(0.37 * frame, f.motion.duration());
    FrameTimings tm;
    const cv::Mat image = f.renderer.RenderFrame(f.motion, t, frame++, &tm);
    benchmark::DoNotOptimize(image.data);
    sum.trace_s += tm.trace_s;
    sum.shade_s += tm.shade_s;
    sum.sensor_s += tm.sensor_s;
    sum.rays += tm.rays;
  }
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["Mrays/s"] = benchmark::Counter(sum.rays / 1e6, benchmark::Counter::kIsRate);
  const double total = sum.trace_s + sum.shade_s + sum.sensor_s;
  state.counters["trace%"] = 100.0 * sum.trace_s / total;
  state.counters["shade%"] = 100.0 * sum.shade_s / total;
  state.counters["sensor%"] = 100.0 * sum.sensor_s / total;
}
BENCHMARK_CAPTURE(BM_RenderFrame, corridor_small, std::string("corridor_small"))->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(BM_RenderFrame, marker_wall_small, std::string("marker_wall_small"))->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_PngEncode(benchmark::State& state) {
  Fixture& f = Get("corridor_small");
  const cv::Mat image = f.renderer.RenderFrame(f.motion, 3.0, 1);
  cv::Mat grey;
  if (state.range(2)) cv::extractChannel(image, grey, 1);
  const std::vector<int> params{cv::IMWRITE_PNG_COMPRESSION, static_cast<int>(state.range(0)), cv::IMWRITE_PNG_STRATEGY,
                                static_cast<int>(state.range(1))};
  size_t bytes = 0;
  for (auto _ : state) {
    std::vector<uchar> buf;
    cv::imencode(".png", state.range(2) ? grey : image, buf, params);
    bytes = buf.size();
  }
  state.counters["KB"] = bytes / 1024.0;
}
// level, strategy (0 default, 1 filtered, 2 huffman only, 3 RLE), grey
BENCHMARK(BM_PngEncode)->Args({1, 0, 0})->Args({1, 1, 0})->Args({1, 2, 0})->Args({1, 3, 0})->Args({3, 0, 0})->Args({6, 0, 0})
    ->Args({1, 3, 1})->Args({1, 0, 1})->Unit(benchmark::kMillisecond);

void BM_Lidar10s(benchmark::State& state) {
  Fixture& f = Get("corridor_small");
  for (auto _ : state) {
    LidarStats stats;
    const auto points = SimulateLidar(f.scene, f.renderer, f.motion, 0.0, 10.0, 3000000, &stats);
    benchmark::DoNotOptimize(points.data());
    state.counters["Mrays/s"] = stats.rays / stats.seconds / 1e6;
  }
}
BENCHMARK(BM_Lidar10s)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
