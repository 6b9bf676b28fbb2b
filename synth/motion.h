// The robot's motion: waypoints -> a smooth, time-parameterised trajectory.
//
// Consecutive position waypoints form one walking leg: a polyline whose corners are
// rounded by quadratic Bezier blends (continuous tangent), walked from rest to rest
// at up to `speed` (continuous velocity, acceleration bounded by
// TrajectoryOptions::acceleration); facing along the path, the robot slows down in
// corners so that it turns no faster than yaw_rate_deg (a Spot robot's yaw rate is
// bounded whether it walks or stands). Turns on the spot follow a cosine yaw profile
// whose peak rate is yaw_rate_deg; pauses hold still. With heading "path" the body
// faces along the path, and a turn on the spot is inserted where a leg starts in
// another direction than the body faces. A trot-like oscillation (vertical, roll,
// pitch), scaled by the walking speed, rides on top. The camera is mounted at
// mount_forward ahead of and mount_height above the body centre, pitched by
// mount_pitch_deg.
//
// Frames: body x forward, y left, z up; camera OpenCV (x right, y down, z forward).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/pose.h"
#include "synth/scene.h"

namespace mhslam::synth {

class Motion {
 public:
  explicit Motion(const TrajectoryOptions& options);

  double duration() const { return duration_; }  // seconds
  // Poses at time t (seconds from the start; clamped to [0, duration]).
  Pose3 T_w_body(double t) const;
  Pose3 T_w_c(double t) const;
  // Planar body position (metres) and walking speed (m/s) at t.
  Eigen::Vector2d Position(double t) const;
  double Speed(double t) const;
  // The body path sampled every `step` metres (and at every stop).
  std::vector<Eigen::Vector2d> SamplePath(double step) const;
  double PathLength() const;

 private:
  struct Leg {
    enum Kind { kWalk, kTurn, kPause } kind = kPause;
    double t0 = 0.0, duration = 0.0;
    double yaw0 = 0.0, yaw_delta = 0.0;  // radians (turns; the body yaw during pauses)
    // walks: dense samples of the smoothed path, cumulative arc length, tangent yaw
    std::vector<Eigen::Vector2d> points;
    // and the walking speed and time since the leg's start at each sample
    std::vector<double> s, yaw, v, time;
    double length = 0.0;
    Eigen::Vector2d xy = Eigen::Vector2d::Zero();  // turns and pauses: where the body stands
  };
  struct State {
    Eigen::Vector2d xy;
    double yaw;
    double speed;
  };
  State StateAt(double t) const;
  double WalkDistance(const Leg& leg, double tau, double* speed) const;

  TrajectoryOptions options_;
  std::vector<Leg> legs_;
  double duration_ = 0.0;
  Pose3 T_body_cam_;
};

// How close the camera may come to a wall, floor or ceiling surface: at least the
// walls' half thickness, so that a camera inside a wall is caught.
inline constexpr double kCameraClearance = 0.05;  // metres

// Throws InputError (naming `scene.source`) when the camera path leaves the union
// of the spaces, crosses a solid wall (it may pass through door openings), or comes
// closer than kCameraClearance to a solid wall part, the floor or the ceiling (a
// camera inside geometry).
void CheckTrajectoryInFreeSpace(const Scene& scene, const SceneGeometry& geometry, const Motion& motion);

}  // namespace mhslam::synth
