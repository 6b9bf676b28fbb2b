#include "synth/lidar.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "core/error.h"
#include "synth/random.h"

namespace mhslam::synth {

std::vector<Eigen::Vector3f> SimulateLidar(const Scene& scene, const Renderer& renderer, const Motion& motion,
                                           double t0, double t1, size_t max_points, LidarStats* stats) {
  const LidarOptions& o = scene.lidar;
  MHSLAM_CHECK(o.channels >= 1 && o.rate_hz > 0 && o.azimuth_step_deg > 0, "lidar options");
  const auto start = std::chrono::steady_clock::now();
  const int n_az = static_cast<int>(std::lround(360.0 / o.azimuth_step_deg));
  const int n_sweeps = std::max(1, static_cast<int>(std::floor((t1 - t0) * o.rate_hz)) + 1);
  const int threads = std::max(1u, std::thread::hardware_concurrency());
  const double rays = static_cast<double>(n_sweeps) * n_az * o.channels;
  const double keep = std::min(1.0, static_cast<double>(max_points) / std::max(1.0, rays * (1.0 - o.dropout)));
  std::vector<std::vector<Eigen::Vector3f>> per_sweep(n_sweeps);
  std::vector<size_t> returns(threads, 0);
  auto work = [&](int tid) {
    for (int s = tid; s < n_sweeps; s += threads) {
      std::vector<Eigen::Vector3f>& pts = per_sweep[s];
      for (int a = 0; a < n_az; ++a) {
        const double t = std::min(t1, t0 + (s + static_cast<double>(a) / n_az) / o.rate_hz);
        const Pose3 T_w_b = motion.T_w_body(t);
        const Eigen::Vector3d origin = T_w_b * Eigen::Vector3d(0, 0, o.height);
        const double az = a * o.azimuth_step_deg * M_PI / 180.0;
        for (int c = 0; c < o.channels; ++c) {
          HashRng rng(scene.render.seed ^ 0x11da4ULL, static_cast<uint64_t>(s), static_cast<uint64_t>(a), static_cast<uint64_t>(c));
          const double el = o.channels == 1 ? 0.0 : (-0.5 + static_cast<double>(c) / (o.channels - 1)) * o.fov_deg * M_PI / 180.0;
          const Eigen::Vector3d d_b(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
          const Eigen::Vector3d d_w = T_w_b.linear() * d_b;
          const auto hit = renderer.Cast(origin, d_w, o.max_range);
          if (!hit) continue;
          if (rng.UniformDouble() < o.dropout) continue;
          if (keep < 1.0 && rng.UniformDouble() >= keep) continue;
          ++returns[tid];
          double noise = rng.Gaussian();
          while (std::abs(noise) > 3.5) noise = rng.Gaussian();  // truncated at 3.5 sigma
          const double range = *hit + o.range_noise * noise;
          pts.push_back((origin + range * d_w).cast<float>());
        }
      }
    }
  };
  std::vector<std::thread> pool;
  for (int i = 0; i < threads; ++i) pool.emplace_back(work, i);
  for (auto& th : pool) th.join();

  std::vector<Eigen::Vector3f> out;
  size_t total = 0;
  for (const auto& pts : per_sweep) total += pts.size();
  out.reserve(total);
  for (const auto& pts : per_sweep) out.insert(out.end(), pts.begin(), pts.end());
  if (stats) {
    stats->rays = static_cast<size_t>(n_sweeps) * n_az * o.channels;
    stats->returns = 0;
    for (size_t r : returns) stats->returns += r;
    stats->kept = out.size();
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return out;
}

}  // namespace mhslam::synth
