// SLAM front end per 640x480 frame: ORB extraction (2000 features, 8 levels) and
// marker detection with IPPE (with and without the side fits of the corners), on
// rendered frames.
#include <benchmark/benchmark.h>

#include <opencv2/imgproc.hpp>

#include "slam/marker_detector.h"
#include "slam/orb_extractor.h"
#include "synth/motion.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"

namespace {

const cv::Mat& Frame() {
  static const cv::Mat grey = [] {
    using namespace mhslam::synth;
    const Scene scene = LoadScene(std::string(MHSLAM_SOURCE_DIR) + "/scenes/marker_wall_small.yaml");
    const SceneGeometry g = BuildGeometry(scene);
    const Motion motion(scene.trajectory);
    cv::Mat out;
    cv::cvtColor(Renderer(scene, g).RenderFrame(motion, 4.0, 0), out, cv::COLOR_BGR2GRAY);
    return out;
  }();
  return grey;
}

void BM_OrbExtract(benchmark::State& state) {
  const mhslam::slam::OrbExtractor orb;
  size_t n = 0;
  for (auto _ : state) n = orb.Extract(Frame()).keypoints.size();
  state.counters["keypoints"] = static_cast<double>(n);
}
BENCHMARK(BM_OrbExtract)->Unit(benchmark::kMillisecond);

// Argument: 0 with cornerSubPix alone (the default), 1 with the side fits.
void BM_MarkerDetect(benchmark::State& state) {
  mhslam::slam::MarkerDetectorOptions options;
  options.edge_refinement = state.range(0) != 0;
  const mhslam::slam::MarkerDetector detector(options, mhslam::CameraCalibration{});
  size_t n = 0;
  for (auto _ : state) n = detector.Detect(Frame()).size();
  state.counters["markers"] = static_cast<double>(n);
}
BENCHMARK(BM_MarkerDetect)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
