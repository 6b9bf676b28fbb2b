// Map renders (`mhslam view`, OSMesa; target: under 1 s): a seq06-sized map (30,000
// points on walls, 22 markers, 6 rooms, a 5,000-pose trajectory), alone and over a
// 400,000-point reference cloud (what the suite draws), both views at 1600x800.
#include <random>

#include <benchmark/benchmark.h>

#include "eval/map_view.h"

namespace {

using mhslam::eval::MapView;

MapView MakeView(size_t reference_points) {
  MapView v;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (size_t i = 0; i < 30000; ++i) {
    const int wall = static_cast<int>(i % 12);
    const float along = 30.0f * u(rng), z = 2.6f * u(rng);
    MapView::Point p;
    p.position = wall % 2 ? Eigen::Vector3f(along, 2.0f * (wall / 2), z) : Eigen::Vector3f(2.0f * (wall / 2), along, z);
    p.rgb = {static_cast<unsigned char>(40 * wall), 120, static_cast<unsigned char>(255 - 20 * wall)};
    p.wall = wall;
    v.points.push_back(p);
  }
  for (int m = 0; m < 22; ++m) {
    MapView::Marker mk;
    mk.id = m, mk.size = 0.17;
    mk.T_w_m.translation() = Eigen::Vector3d(1.3 * m, 0.0, 1.2);
    v.markers.push_back(mk);
  }
  for (int r = 0; r < 6; ++r) v.rooms.push_back({Eigen::Vector3d(5.0 * r, 3.0, 1.3), {Eigen::Vector3d(5.0 * r, 0, 1.3)}});
  for (int i = 0; i < 5000; ++i) v.trajectory.emplace_back(0.006 * i, 1.0 + 0.2 * std::sin(0.01 * i), 0.75);
  for (size_t i = 0; i < reference_points; ++i) v.reference_cloud.emplace_back(30.0f * u(rng), 12.0f * u(rng), 2.6f * u(rng));
  return v;
}

void BM_RenderMap(benchmark::State& state) {
  const MapView v = MakeView(static_cast<size_t>(state.range(0)));
  mhslam::eval::MapViewOptions o;  // both views, 1600x800, labels
  for (auto _ : state) {
    const auto r = mhslam::eval::RenderMapView(v, o);
    benchmark::DoNotOptimize(r.rgb.data());
  }
  state.counters["reference_points"] = static_cast<double>(v.reference_cloud.size());
}
BENCHMARK(BM_RenderMap)->Arg(0)->Arg(400000)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);

}  // namespace

BENCHMARK_MAIN();
