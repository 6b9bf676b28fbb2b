// The Embree 3 ray tracer of a scene: walls, floors, ceilings and markers as one quad
// mesh, built once; frames traced with stratified supersampling, one sample time per
// ray (so antialiasing, motion blur and the rolling shutter come from the same
// samples), Lambert shading from the ceiling fixtures and an ambient term, then the
// sensor model (vignetting, shot and read noise, gain, tone curve, 8-bit).
//
// Timing of a frame with stamp t (seconds): row r is exposed around
//   t_r = t + (r - (H - 1) / 2) * line_s        (line_s = readout_s / (H - 1); 0 if off)
// over [t_r - exposure/2, t_r + exposure/2] (a single instant t_r without motion blur).
// So the stamp is the exposure midpoint of the centre row, and groundtruth.txt's pose
// at the stamp is the pose of that instant; rows' poses are the trajectory's at t_r.
//
// Deterministic: every random number (jitter, noise) is a hash of (seed, frame, pixel,
// sample), so the same scene and seed give byte-identical frames with any thread count,
// and on any machine whose CPU gives Embree the same kernels (TraceIsa()).
#pragma once

#include <memory>
#include <optional>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "synth/motion.h"
#include "synth/scene.h"

namespace mhslam::synth {

struct FrameTimings {
  double trace_s = 0.0;   // ray generation + Embree intersection (summed over threads)
  double shade_s = 0.0;   // texture lookup + lighting (summed over threads)
  double sensor_s = 0.0;  // sensor model + quantisation (summed over threads)
  double wall_s = 0.0;    // elapsed
  uint64_t rays = 0;
};

// The Embree kernels every ray is traced with. Embree picks its widest ISA at run time,
// and its kernels do not round alike: on one camera path the AVX2 kernels (which fuse
// multiply-adds) and the AVX-512 ones each give frames of their own, while the SSE2,
// SSE4.2 and AVX kernels agree. So Embree is held at AVX2 ("avx2") on any CPU that has
// it, AVX-512 ones included (it costs them ~15 % of their frame rate), and runs its
// SSE/AVX kernels ("sse-avx") on the rest. The name is part of the render cache's key.
const char* TraceIsa();

class Renderer {
 public:
  Renderer(const Scene& scene, const SceneGeometry& geometry);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders the frame with stamp `t` (seconds on the motion's clock) as 8-bit BGR
  // (CV_8UC3) or grey (CV_8UC1, when sensor.grey).
  cv::Mat RenderFrame(const Motion& motion, double t, uint64_t frame_index, FrameTimings* timings = nullptr) const;

  // Distance (metres) to the first surface along a ray, for the LiDAR.
  std::optional<double> Cast(const Eigen::Vector3d& origin_w, const Eigen::Vector3d& direction_w,
                             double max_range) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mhslam::synth
