// Rolling-shutter compensation of a frame's observations. A rolling-shutter camera
// (the D435's colour sensor) exposes row v at t + (v - (H - 1) / 2) * line_s, so in a
// turn each row sees the world from a slightly different orientation: at 40 deg/s and
// a 20 ms readout the image is sheared by ~8 px top to bottom. A global-shutter model
// explains the shear with a wrong pose and wrong point depths: seq04 with its room in
// panelling (15 frames/s, one seed) kept a median scale of 0.88 of the truth along the
// path rendered without the rolling shutter, 0.14 with it (README).
//
// The compensation moves every observation to where the centre row's instant (the
// frame's stamp) would have seen it, by the rotation the camera turns through between
// the two instants at the motion model's angular rate:
//   b(t) = Exp(-dt(v) * w) * b(t + dt(v)),   w = Log(R_vel) / dt_frame,
// with R_vel the rotation of T_c_w(k) * T_c_w(k-1)^-1 (w rotates camera coordinates:
// x_c(t + dt) = Exp(dt * w) x_c(t)). The translation within a readout (8 mm at 0.8 m/s
// over half of 20 ms) is ignored; its pixel shift depends on each point's depth. The
// row of a keypoint is taken from its undistorted position (the same as the sensor's
// row without distortion, within a pixel or two with the D435's).
#pragma once

#include <Eigen/Core>

#include <vector>

#include "slam/frame.h"

namespace mhslam::slam {

// Angular rate (rad/s, rotating camera coordinates as above) of the motion
// T_c_w(k) * T_c_w(k-1)^-1 that took dt seconds; zero for dt <= 0.
Eigen::Vector3d CameraAngularRate(const Eigen::Matrix3d& R_vel, double dt);

// The rate to compensate with, from the rates of the last two frame steps: per axis the
// one nearer zero when both have the same sign, else zero (a minmod limiter). A turn holds
// its rate over frames and is compensated (a little late as it speeds up); what changes
// sign from one frame to the next is not a rate the next frame will have: the scatter of
// a pose tracked on marker corners alone (degrees a frame, tens of degrees a second at
// 15 frames/s) and a trot's pitch at 4.4 Hz (aliased at 15 frames/s). Compensated with the
// last step's rate as it is, marker_wall_small (three seeds, ci form) got 0.10 -> 0.17 m
// ATE and seq06 0.58 -> 1.12 m. Same-signed scatter still passes half the time, and at
// 30 frames/s a step's rate error doubles: there the compensation made runs worse.
Eigen::Vector3d TurnRate(const Eigen::Vector3d& previous, const Eigen::Vector3d& last);

// The time of image row `row` from the frame's stamp (the centre row's instant).
double RowTime(const PinholeCamera& cam, double line_s, double row);

// The rotation that takes an observation at image row `row` to the frame's centre-row
// instant.
Eigen::Matrix3d RollingShutterRotation(const PinholeCamera& cam, double line_s, const Eigen::Vector3d& w,
                                       double row);

// Moves a pixel (undistorted, same K) observed at its own row to the centre row's instant.
Eigen::Vector2d CompensateRollingShutter(const PinholeCamera& cam, double line_s, const Eigen::Vector3d& w,
                                         const Eigen::Vector2d& px);

// All keypoints, marker corners (undistorted) and marker poses (IPPE solutions, rotated
// by the correction at the marker's centre row) of a frame.
void CompensateRollingShutter(const PinholeCamera& cam, double line_s, const Eigen::Vector3d& w,
                              FrameFeatures* features);

}  // namespace mhslam::slam

namespace mhslam::slam {

// Rolling-shutter compensation from the image motion itself (SlamOptions::
// rolling_shutter_flow), after a frame is tracked: a keypoint read out dt(v) after the
// stamp moved by its image velocity times dt(v) meanwhile, so
//   x(stamp) = x(v) - dt(v) * xdot,
// with xdot the keypoint's own displacement from the previous frame over the frame
// interval (each row is read a frame interval after the same row of the previous
// frame). It needs no angular rate from the motion model, whose one-step rate is mostly
// the tracked rotation's own error at 30 frames/s, and it carries the translation
// within the readout at each point's own depth. Keypoints with no partner in the
// previous frame take the flow of the instantaneous motion field (Longuet-Higgins and
// Prazdny) fitted to those that have one: a rotation rate and one translation over a
// common depth, six parameters, in normalised coordinates (x, y):
//   xdot = wx x y - wy (1 + x^2) + wz y - tx + tz x
//   ydot = wx (1 + y^2) - wy x y - wz x - ty + tz y
using MotionField = Eigen::Matrix<double, 6, 1>;  // (wx, wy, wz, tx, ty, tz), per second

// Least squares over point flows (pixels and pixels a second, undistorted), Huber-
// reweighted at huber_px_s; false with fewer than 8 flows or a degenerate fit.
bool FitMotionField(const PinholeCamera& cam, const std::vector<Eigen::Vector2d>& px,
                    const std::vector<Eigen::Vector2d>& flow_px_s, double huber_px_s, MotionField* field);

// The field's image velocity at a pixel, pixels a second.
Eigen::Vector2d MotionFieldFlow(const PinholeCamera& cam, const MotionField& field, const Eigen::Vector2d& px);

// A pixel read out at its own row, moved to the centre row's instant by its image velocity.
Eigen::Vector2d CompensateByFlow(const PinholeCamera& cam, double line_s, const Eigen::Vector2d& px,
                                 const Eigen::Vector2d& flow_px_s);

}  // namespace mhslam::slam
