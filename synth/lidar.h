// A spinning multi-channel LiDAR on the robot (VLP-16-like by default), ray traced
// in the scene, accumulated in the world frame along the trajectory: the reference
// cloud that the map evaluation extracts wall planes from (as S-Graphs+ gives the
// paper's). Each firing has its own time within the sweep and is placed with the true
// pose of that instant (a perfectly registered map); ranges carry Gaussian noise (truncated
// at 3.5 sigma, as a real sensor's errors are bounded) and random dropouts. Past
// `max_points` expected returns, each return is kept with the probability that brings
// the cloud to about max_points (seeded, so the same cloud every run): long sequences
// stay small without averaging the noise away.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "synth/motion.h"
#include "synth/renderer.h"
#include "synth/scene.h"

namespace mhslam::synth {

struct LidarStats {
  size_t rays = 0, returns = 0, kept = 0;
  double seconds = 0.0;
};

// Points in the world frame (metres) from sweeps over [t0, t1] seconds.
std::vector<Eigen::Vector3f> SimulateLidar(const Scene& scene, const Renderer& renderer, const Motion& motion,
                                           double t0, double t1, size_t max_points = 3000000,
                                           LidarStats* stats = nullptr);

// Writes a binary-compressed PCD (PCL, x y z float) atomically.
void WritePcd(const std::string& path, const std::vector<Eigen::Vector3f>& points);

}  // namespace mhslam::synth
