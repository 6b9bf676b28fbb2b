// The SLAM core: analytic Jacobians of the bundle-adjustment costs against numeric
// differentiation, pose refinement on known geometry, and the whole run on a rendered
// sequence (tracked ratio, ATE against the ground truth, repeatability).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>
#include <set>

#include <ceres/ceres.h>
#include <ceres/sphere_manifold.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/aruco.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "eval/pose_error.h"
#include "eval/run_metrics.h"
#include "slam/ba_costs.h"
#include "slam/map.h"
#include "slam/marker_detector.h"
#include "slam/optimizer.h"
#include "slam/run.h"
#include "slam/se3.h"
#include "tests/testing.h"
#include "tests/testing_sources.h"
#include "tests/testing_ba.h"
#include "tests/testing_synth.h"
#include "synth/scene_io.h"
#include "synth/sequence_writer.h"

namespace mhslam::slam {
namespace {

using testing::IsNearMatrix;

Pose3 SomePose(double a, double b, double c) {
  Pose3 T = Pose3::Identity();
  T.linear() = ExpSO3(Eigen::Vector3d(a, -b, 0.5 * c));
  T.translation() = Eigen::Vector3d(0.3 * b, -0.2 * a, 0.1 * c);
  return T;
}

TEST(BaCosts, PointReprojectionJacobiansMatchNumeric) {
  double pose[7], X[3] = {0.4, -0.3, 3.0};
  PoseToParams(SomePose(0.1, 0.2, 0.3), pose);
  const PointReprojectionCost cost(Eigen::Vector2d(300, 250), 1.2, 612.41, 610.65, 314.25, 237.78);
  std::vector<double*> blocks{pose, X};
  EXPECT_THAT(AnalyticTangent(cost, blocks, 0, true), IsNearMatrix(NumericJacobian(cost, blocks, 0, true), 1e-4));
  EXPECT_THAT(AnalyticTangent(cost, blocks, 1, false), IsNearMatrix(NumericJacobian(cost, blocks, 1, false), 1e-4));
}

TEST(BaCosts, MarkerReprojectionJacobiansMatchNumeric) {
  double pose[7], marker[7];
  PoseToParams(SomePose(0.05, -0.1, 0.2), pose);
  Pose3 T_w_m = SomePose(0.2, 0.1, -0.3);
  T_w_m.translation() += Eigen::Vector3d(0.1, 0.0, 2.0);
  PoseToParams(T_w_m, marker);
  std::array<Eigen::Vector2d, 4> obs{Eigen::Vector2d(300, 200), Eigen::Vector2d(340, 202), Eigen::Vector2d(338, 240),
                                     Eigen::Vector2d(299, 238)};
  const MarkerReprojectionCost cost(obs, 0.17, 0.7, 612.41, 610.65, 314.25, 237.78);
  std::vector<double*> blocks{pose, marker};
  EXPECT_THAT(AnalyticTangent(cost, blocks, 0, true), IsNearMatrix(NumericJacobian(cost, blocks, 0, true), 1e-4));
  EXPECT_THAT(AnalyticTangent(cost, blocks, 1, true), IsNearMatrix(NumericJacobian(cost, blocks, 1, true), 1e-4));
}

TEST(BaCosts, MarkerCentreJacobiansMatchNumeric) {
  double pose[7], X[3] = {0.5, -0.2, 3.5};
  PoseToParams(SomePose(0.1, -0.2, 0.3), pose);
  const MarkerCentreCost cost(Eigen::Vector3d(0.3, -0.1, 3.2), 0.004, 0.2);
  std::vector<double*> blocks{pose, X};
  EXPECT_THAT(AnalyticTangent(cost, blocks, 0, true), IsNearMatrix(NumericJacobian(cost, blocks, 0, true), 1e-4));
  EXPECT_THAT(AnalyticTangent(cost, blocks, 1, false), IsNearMatrix(NumericJacobian(cost, blocks, 1, false), 1e-4));
}

// Monocular keyframes walking towards a wall, their window shrunk to a tenth of the
// true scale around the first (fixed) keyframe, points with it: the points' reprojections
// alone leave the scale where it is; the centre of a marker straight ahead, measured from
// each keyframe at its true distance (as an ambiguous view's IPPE gives it, 5 % range
// noise), brings the walked distance back.
TEST(BaCosts, AMarkerCentreRestoresTheScaleOfAShrunkenWindow) {
  std::mt19937 noise(11);
  std::normal_distribution<double> px(0.0, 0.5), unit(0.0, 1.0);
  std::uniform_real_distribution<double> spread(-2.0, 2.0), depth(4.0, 8.0);
  const PinholeCamera cam(CameraCalibration{});
  std::vector<Pose3> cams;  // T_c_w, camera z along world +z, walking 0.4 m a keyframe
  for (int k = 0; k < 5; ++k) {
    Pose3 T_w_c = Pose3::Identity();
    T_w_c.translation() = Eigen::Vector3d(0.02 * k, 0.0, 0.4 * k);
    cams.push_back(T_w_c.inverse());
  }
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 60; ++i) points.emplace_back(spread(noise), 0.5 * spread(noise), depth(noise) + 2.0);
  const Eigen::Vector3d centre(0.1, -0.2, 6.0);
  auto walked = [&](bool centres) {
    ceres::Problem::Options popts;
    popts.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(popts);
    PoseManifold manifold;
    const double shrink = 0.1;
    std::vector<std::array<double, 7>> cam_p(cams.size());
    for (size_t k = 0; k < cams.size(); ++k) {
      Pose3 T_w_c = cams[k].inverse();
      T_w_c.translation() *= shrink;
      PoseToParams(T_w_c.inverse(), cam_p[k].data());
      problem.AddParameterBlock(cam_p[k].data(), 7, &manifold);
    }
    problem.SetParameterBlockConstant(cam_p[0].data());
    std::vector<std::array<double, 3>> pt_p(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      const Eigen::Vector3d start = shrink * points[i];  // triangulated at the shrunken scale
      pt_p[i] = {start.x(), start.y(), start.z()};
      for (size_t k = 0; k < cams.size(); ++k) {
        const Eigen::Vector2d uv = cam.Project(cams[k] * points[i]) + Eigen::Vector2d(px(noise), px(noise));
        problem.AddResidualBlock(new PointReprojectionCost(uv, 0.5, cam.fx, cam.fy, cam.cx, cam.cy), nullptr,
                                 cam_p[k].data(), pt_p[i].data());
      }
    }
    double X[3] = {shrink * centre.x(), shrink * centre.y(), shrink * centre.z()};
    if (centres) {
      for (const Pose3& T : cams) {
        const Eigen::Vector3d t = T * centre;
        const double range = t.norm();
        problem.AddResidualBlock(new MarkerCentreCost(t * (1.0 + 0.05 * unit(noise)), range * 0.5 / cam.fx, 0.05 * range),
                                 nullptr, cam_p[&T - &cams[0]].data(), X);
      }
    }
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::DENSE_SCHUR;
    o.max_num_iterations = 100;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    return (ParamsToPose(cam_p.back().data()).inverse().translation() - ParamsToPose(cam_p[0].data()).inverse().translation()).norm();
  };
  const double truth = (cams.back().inverse().translation() - cams.front().inverse().translation()).norm();
  const double without = walked(false), with = walked(true);
  RecordProperty("walked_without_m", std::to_string(without));
  RecordProperty("walked_with_m", std::to_string(with));
  EXPECT_LT(without, 0.2 * truth);              // nothing metric: the shrunken scale stays
  EXPECT_NEAR(with, truth, 0.1 * truth) << without;  // the marker's distance brings it back
}

TEST(BaCosts, MarkerOnWallJacobiansMatchNumeric) {
  double marker[7], normal[3], d[1] = {-2.1};
  Pose3 T_w_m = SomePose(0.3, -0.2, 0.4);
  T_w_m.translation() = Eigen::Vector3d(1.0, -0.5, 2.2);
  PoseToParams(T_w_m, marker);
  const Eigen::Vector3d n = Eigen::Vector3d(0.1, -0.2, 0.97).normalized();
  std::copy(n.data(), n.data() + 3, normal);
  const MarkerOnWallCost cost(0.02, 0.01);
  std::vector<double*> blocks{marker, normal, d};
  for (size_t b = 0; b < 3; ++b) {
    EXPECT_THAT(AnalyticTangent(cost, blocks, b, b == 0), IsNearMatrix(NumericJacobian(cost, blocks, b, b == 0), 1e-4)) << b;
  }
  // a marker on its wall has zero residual
  Pose3 on = Pose3::Identity();
  on.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n).toRotationMatrix();
  on.translation() = -d[0] * n + Eigen::Vector3d(0.3, 0.1, 0.0).cross(n);
  PoseToParams(on, marker);
  double r[3];
  cost.Evaluate(blocks.data(), r, nullptr);
  EXPECT_LT(Eigen::Vector3d(r[0], r[1], r[2]).norm(), 1e-9);
}

// Five markers on one wall seen by three fixed cameras with noisy corners: with the
// marker-to-wall factors their planes agree (as one wall) far better than without.
TEST(BaCosts, NoisyMarkersOnOneWallBecomeCoplanar) {
  std::normal_distribution<double> px(0.0, 0.6);
  const Eigen::Vector3d n_true(0.0, -1.0, 0.0);  // wall y = 3, normal towards the cameras
  const double d_true = 3.0;
  std::vector<Pose3> markers_true;
  for (int i = 0; i < 5; ++i) {
    Pose3 T = Pose3::Identity();
    T.linear() << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // z = -y (out of the wall), x along it
    T.translation() = Eigen::Vector3d(-1.0 + 0.5 * i, 3.0, 1.2 + 0.05 * i);
    markers_true.push_back(T);
  }
  std::vector<Pose3> cams;
  for (double x : {-0.6, 0.0, 0.6}) {
    Pose3 T_w_c = Pose3::Identity();
    T_w_c.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // camera z along world +y
    T_w_c.translation() = Eigen::Vector3d(x, 0.8, 1.3);
    cams.push_back(T_w_c.inverse());
  }
  const PinholeCamera cam(CameraCalibration{});
  auto solve = [&](bool walls) {
    std::mt19937 noise(5);
    ceres::Problem::Options popts;
    popts.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(popts);
    PoseManifold manifold;
    ceres::SphereManifold<3> sphere;
    std::vector<std::array<double, 7>> cam_p(cams.size()), mk_p(markers_true.size());
    for (size_t c = 0; c < cams.size(); ++c) {
      PoseToParams(cams[c], cam_p[c].data());
      problem.AddParameterBlock(cam_p[c].data(), 7, &manifold);
      problem.SetParameterBlockConstant(cam_p[c].data());
    }
    double wall[4] = {0.05, -1.0, 0.03, 2.9};
    Eigen::Map<Eigen::Vector3d>(wall).normalize();
    for (size_t m = 0; m < markers_true.size(); ++m) {
      Pose3 start = markers_true[m];
      start.translation() += Eigen::Vector3d(0.0, 0.03, 0.0);
      PoseToParams(start, mk_p[m].data());
      problem.AddParameterBlock(mk_p[m].data(), 7, &manifold);
      for (size_t c = 0; c < cams.size(); ++c) {
        std::array<Eigen::Vector2d, 4> obs;
        const auto corners = MarkerCorners(0.17);
        for (size_t k = 0; k < 4; ++k) {
          obs[k] = cam.Project(cams[c] * (markers_true[m] * corners[k])) + Eigen::Vector2d(px(noise), px(noise));
        }
        problem.AddResidualBlock(new MarkerReprojectionCost(obs, 0.17, 0.6, cam.fx, cam.fy, cam.cx, cam.cy), nullptr,
                                 cam_p[c].data(), mk_p[m].data());
      }
      if (walls) {
        problem.AddResidualBlock(new MarkerOnWallCost(M_PI / 180.0, 0.01), nullptr, mk_p[m].data(), wall, wall + 3);
      }
    }
    if (walls) problem.SetManifold(wall, &sphere);
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::DENSE_QR;
    o.max_num_iterations = 50;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    // spread of the markers' normals and of their centres' offsets from the true wall
    double angle = 0.0, offset = 0.0;
    for (const auto& p : mk_p) {
      const Pose3 T = ParamsToPose(p.data());
      angle = std::max(angle, std::acos(std::clamp(T.linear().col(2).dot(n_true), -1.0, 1.0)) * 180.0 / M_PI);
      offset = std::max(offset, std::abs(n_true.dot(T.translation()) + d_true));
    }
    return std::make_pair(angle, offset);
  };
  const auto [angle0, offset0] = solve(false);
  const auto [angle1, offset1] = solve(true);
  RecordProperty("max_normal_deg_without", std::to_string(angle0));
  RecordProperty("max_normal_deg_with", std::to_string(angle1));
  EXPECT_GT(angle0, 0.5);              // the corners' noise tilts single markers
  EXPECT_LT(angle1, 0.5 * angle0);     // one wall: their normals agree
  EXPECT_LT(offset1, offset0 + 1e-3);  // and their centres are no farther off the wall
}

TEST(Se3, ExpLogRoundTripAndManifoldMinusInvertsPlus) {
  Vector6d d;
  d << 0.3, -0.2, 0.5, 0.4, -0.7, 0.2;
  EXPECT_THAT(LogSE3(ExpSE3(d)), IsNearMatrix(d, 1e-12));
  double x[7], y[7], back[6];
  PoseToParams(SomePose(0.3, 0.1, -0.2), x);
  PoseManifold m;
  m.Plus(x, d.data(), y);
  m.Minus(y, x, back);
  EXPECT_THAT(Eigen::Map<Vector6d>(back), IsNearMatrix(d, 1e-12));
}

// The nearest rotation to R0 (I + eps S), S symmetric, is R0 (polar decomposition).
TEST(Se3, OrthonormalisedIsTheNearestRotation) {
  const Pose3 T0 = SomePose(0.3, -0.7, 1.1);
  Eigen::Matrix3d S;
  S << 0.5, 0.2, -0.1, 0.2, -0.3, 0.4, -0.1, 0.4, 0.8;
  Pose3 bent = T0;
  bent.linear() = T0.linear() * (Eigen::Matrix3d::Identity() + 0.05 * S);
  const Pose3 T = Orthonormalised(bent);
  EXPECT_THAT(T.linear(), IsNearMatrix(T0.linear(), 1e-12));
  EXPECT_THAT(T.translation(), IsNearMatrix(T0.translation(), 0.0));
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
}

// The motion model feeds its output back: velocity V = T_k T_{k-1}^-1 and prediction
// V T_k, each inverse a transpose. Off SO(3) by rounding alone (here a float cast a
// frame), the poses leave it at 1 + sqrt(2) a frame unless they are projected back.
TEST(Se3, MotionModelStaysOnSo3WhenOrthonormalised) {
  for (const bool project : {false, true}) {
    const Pose3 step = ExpSE3((Vector6d() << 0.02, 0.0, 0.05, 0.004, 0.01, -0.002).finished());
    Pose3 prev = SomePose(0.1, 0.2, 0.3), cur = step * prev;
    double off = 0.0;
    int frames = 0;  // until 1e-3 off (unprojected, the growth is unbounded: stop there)
    for (; frames < 60 && !(off > 1e-3); ++frames) {
      Pose3 V = cur * prev.inverse();
      if (project) V = Orthonormalised(V);
      Pose3 next = V * cur;
      next.linear() = next.linear().cast<float>().cast<double>();  // rounding, as a tracker's would
      if (project) next = Orthonormalised(next);
      prev = cur;
      cur = next;
      off = (cur.linear().transpose() * cur.linear() - Eigen::Matrix3d::Identity()).norm();
    }
    RecordProperty(project ? "frames_projected" : "frames_to_1e-3_unprojected", std::to_string(frames));
    if (project) {
      EXPECT_EQ(frames, 60);
      EXPECT_LT(off, 1e-12);
    } else {
      EXPECT_LT(frames, 40);  // what the projection is there for
    }
  }
}

TEST(OptimizePose, RecoversAKnownPoseWithOutliers) {
  const CameraCalibration calib;
  const PinholeCamera cam(calib);
  const Pose3 truth = SomePose(0.05, 0.1, -0.1);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.5);
  std::vector<PoseObservation> obs;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d p_c(2.0 * u(rng), 1.5 * u(rng), 3.0 + 2.0 * u(rng));
    PoseObservation o;
    o.X_w = truth.inverse() * p_c;
    o.uv = cam.Project(p_c) + Eigen::Vector2d(noise(rng), noise(rng));
    if (i % 5 == 0) o.uv += Eigen::Vector2d(40.0 * u(rng), 40.0 * u(rng));  // 20 % gross outliers
    obs.push_back(o);
  }
  Pose3 T = ExpSE3((Vector6d() << 0.1, -0.05, 0.1, 0.03, -0.02, 0.04).finished()) * truth;
  const int inliers = OptimizePose(cam, &obs, &T);
  EXPECT_GE(inliers, 225);
  EXPECT_LE(inliers, 250);
  EXPECT_LT((T.translation() - truth.translation()).norm(), 0.01);
  EXPECT_LT(RotationAngle(T.linear() * truth.linear().transpose()), 0.002);
}

// A solve left with fewer than three observations in front of the camera has failed:
// the pose is the one it came with and nothing counts as an inlier. The case is seq06
// seed 3's frame at 181.2 s, tracking's last attempt after a loss: from the reference
// keyframe's pose, 9.7 m from the one marker in view, which there spans a pixel or two
// and sits 0.8 m off axis, Gauss-Newton on its four corners throws the camera 150 m
// away, behind them. With the flags of before the step, Refine counted the marker as
// used, and the frame was tracked 12 km away (the refinement that followed).
TEST(OptimizePose, AFailedSolveKeepsThePoseAndMarksEveryObservationAnOutlier) {
  const CameraCalibration calib;
  const PinholeCamera cam(calib);
  Eigen::Matrix4d M;
  M << -0.99837921575962185, 0.018128181918102192, 0.053947294274571095, -0.60575838183976727,  //
      0.0032302937104349847, 0.9644345156393358, -0.2643021570968806, 1.799159460289762,        //
      -0.056819950208947756, -0.26369951472056979, -0.9629299347275424, 13.74603887517639,     //
      0, 0, 0, 1;
  const Pose3 start(M);
  const double X[4][3] = {{-1.2114903868852145, 0.096912746590105792, 4.0864653670063396},
                          {-1.1942637479839739, 0.11657149422982516, 4.2544438672776659},
                          {-1.1955716575654733, 0.28542956610634707, 4.2348163117836668},
                          {-1.2127982964667139, 0.2657708184666277, 4.0668378115123405}};
  const double uv[4][2] = {{430.48287963867188, 141.14665222167969},
                           {480.40005493164062, 122.39720916748047},
                           {485.16326904296875, 197.56439208984375},
                           {434.37655639648438, 209.75044250488281}};
  std::vector<PoseObservation> obs;
  for (int k = 0; k < 4; ++k) {
    PoseObservation o;
    o.X_w = Eigen::Vector3d(X[k][0], X[k][1], X[k][2]);
    o.uv = Eigen::Vector2d(uv[k][0], uv[k][1]);
    obs.push_back(o);
  }
  Pose3 T = start;
  EXPECT_EQ(OptimizePose(cam, &obs, &T), 0);
  for (const auto& o : obs) EXPECT_TRUE(o.outlier);
  EXPECT_TRUE(T.isApprox(start, 0.0)) << "centre " << T.inverse().translation().transpose();
}

// Frame-to-frame tracking's case: the points of a small textured patch placed at a
// guessed depth (up to twice off) along the previous view's bearings, the camera turning
// 3 degrees while it steps 1 cm sideways (on the arc a mounted camera turns on). On the points alone the pose
// takes a wrong step to fit the wrong depths; with the centre prior where the camera's
// motion takes it, the turn and the step are both recovered.
TEST(OptimizePose, ACentrePriorHoldsTheStepThatGuessedDepthsLeaveFree) {
  const CameraCalibration calib;
  const PinholeCamera cam(calib);
  const Pose3 prev = Pose3::Identity();
  Pose3 truth = Pose3::Identity();
  truth.linear() = Eigen::AngleAxisd(3.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d centre(0.01, 0.0, 0.0);
  truth.translation() = -truth.linear() * centre;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.5);
  std::vector<PoseObservation> obs;
  for (int i = 0; i < 40; ++i) {
    // true, in the previous camera: a textured patch 20 degrees across, 1-3 m deep
    const Eigen::Vector3d X(0.35 * u(rng), 0.35 * u(rng), 2.0 + 1.0 * u(rng));
    PoseObservation o;
    o.X_w = prev.inverse() * (X / X.z() * 2.0);  // guessed at depth 2
    o.uv = cam.Project(truth * X) + Eigen::Vector2d(noise(rng), noise(rng));
    o.inv_sigma2 = 0.25;  // a guessed depth: twice the pixel sigma
    obs.push_back(o);
  }
  auto solve = [&](bool prior) {
    std::vector<PoseObservation> o = obs;
    Pose3 T = prev;
    PoseOptimizationOptions po;
    if (prior) po.centre_prior = centre;
    OptimizePose(cam, &o, &T, po);
    return T;
  };
  const Pose3 free = solve(false), held = solve(true);
  const double free_step = (free.inverse().translation() - centre).norm();
  const double held_step = (held.inverse().translation() - centre).norm();
  RecordProperty("centre_error_free_m", std::to_string(free_step));
  RecordProperty("centre_error_held_m", std::to_string(held_step));
  EXPECT_LT(held_step, 0.008);
  EXPECT_LT(RotationAngle(held.linear() * truth.linear().transpose()), 0.3 * M_PI / 180.0);
  EXPECT_GT(free_step, 4.0 * held_step);  // 6.6 cm against 5 mm when this was written
}

// SlamOptions::pose_floor_accel's case, from a rendered room turning at 37 deg/s: the
// matched points crowd a sliver at the trailing edge of the image (x 544-605 px of 640),
// where a turn and a sideways step look alike, and they carry a young map's depth errors
// (here 5 +- 2 % too far along the rays of the keyframe 0.3 m back that triangulated
// them). On the points alone the pose slides along that direction; with the information
// floor at the motion model's prediction (itself 0.2 deg and 5 mm off) it holds.
TEST(OptimizePose, AnInformationFloorHoldsWhatASliverOfPointsLeavesFree) {
  const CameraCalibration calib;
  const PinholeCamera cam(calib);
  Pose3 truth = Pose3::Identity();  // a turn of 1.3 deg and a step of 1 cm aside, 1.2 cm ahead
  truth.linear() = Eigen::AngleAxisd(-1.3 * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d centre(-0.01, 0.0, 0.012);
  truth.translation() = -truth.linear() * centre;
  const Eigen::Vector3d kf_centre(0.3, 0.0, -0.1);  // the keyframe that triangulated the points
  const Pose3 prediction = ExpSE3((Vector6d() << 0.003, -0.002, 0.003, 0.0, 0.0035, 0.0).finished()) * truth;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.7), depth_error(0.05, 0.02);
  std::vector<PoseObservation> obs;
  std::vector<double> depths;
  for (int i = 0; i < 70; ++i) {
    const Eigen::Vector2d px(544.0 + 61.0 * u(rng), 40.0 + 400.0 * u(rng));
    const double depth = 2.0 + 0.6 * u(rng);
    const Eigen::Vector3d X_c = depth * Eigen::Vector3d((px.x() - calib.cx) / calib.fx, (px.y() - calib.cy) / calib.fy, 1.0);
    const Eigen::Vector3d X_w = truth.inverse() * X_c;
    PoseObservation o;
    o.X_w = kf_centre + (X_w - kf_centre) * (1.0 + depth_error(rng));
    o.uv = px + Eigen::Vector2d(noise(rng), noise(rng));
    obs.push_back(o);
    depths.push_back(depth);
  }
  auto solve = [&](bool floor) {
    std::vector<PoseObservation> o = obs;
    Pose3 T = prediction;
    PoseOptimizationOptions po;
    if (floor) {  // pose_floor_accel 0.67 rad/s^2 at 30 frames/s
      const double sigma = 0.5 * 0.67 / (30.0 * 30.0);
      po.floor_prior = prediction;
      po.information_floor = 1.0 / (sigma * sigma);
      std::nth_element(depths.begin(), depths.begin() + 35, depths.end());
      po.floor_depth_m = depths[35];
    }
    OptimizePose(cam, &o, &T, po);
    return T;
  };
  const Pose3 free = solve(false), held = solve(true);
  auto turn_error_deg = [&](const Pose3& T) { return RotationAngle(T.linear() * truth.linear().transpose()) * 180.0 / M_PI; };
  auto centre_error_m = [&](const Pose3& T) { return (T.inverse().translation() - centre).norm(); };
  RecordProperty("turn_error_free_deg", std::to_string(turn_error_deg(free)));
  RecordProperty("turn_error_held_deg", std::to_string(turn_error_deg(held)));
  RecordProperty("centre_error_free_m", std::to_string(centre_error_m(free)));
  RecordProperty("centre_error_held_m", std::to_string(centre_error_m(held)));
  // when written: 0.81 deg / 19.9 mm on the points alone, 0.29 deg / 6.2 mm held (the
  // prediction's own error is 0.2 deg / 5 mm)
  EXPECT_LT(turn_error_deg(held), 0.4);
  EXPECT_LT(centre_error_m(held), 0.01);
  EXPECT_GT(turn_error_deg(free), 2.0 * turn_error_deg(held));
  EXPECT_GT(centre_error_m(free), 2.0 * centre_error_m(held));
}

// The floor only fills what the points lack: a room's worth of points over the whole
// image (1.5-5 m deep) carry more information in every direction than the floor asks at
// 15 frames/s (at 30 frames/s, the test above, their weakest direction is about at the
// floor), and the pose is the same to the bit with the floor or without.
TEST(OptimizePose, AnInformationFloorLeavesAWellSeenPoseAlone) {
  const CameraCalibration calib;
  const PinholeCamera cam(calib);
  const Pose3 truth = SomePose(0.05, 0.1, -0.1);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.7);
  std::vector<PoseObservation> obs;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector2d px(640.0 * u(rng), 480.0 * u(rng));
    const double depth = 1.5 + 3.5 * u(rng);
    const Eigen::Vector3d X_c = depth * Eigen::Vector3d((px.x() - calib.cx) / calib.fx, (px.y() - calib.cy) / calib.fy, 1.0);
    PoseObservation o;
    o.X_w = truth.inverse() * X_c;
    o.uv = px + Eigen::Vector2d(noise(rng), noise(rng));
    obs.push_back(o);
  }
  const Pose3 start = ExpSE3((Vector6d() << 0.01, -0.01, 0.02, 0.004, -0.003, 0.002).finished()) * truth;
  auto solve = [&](bool floor) {
    std::vector<PoseObservation> o = obs;
    Pose3 T = start;
    PoseOptimizationOptions po;
    if (floor) {
      const double sigma = 0.5 * 0.67 / (15.0 * 15.0);
      po.floor_prior = start;
      po.information_floor = 1.0 / (sigma * sigma);
      po.floor_depth_m = 3.2;
    }
    OptimizePose(cam, &o, &T, po);
    return T;
  };
  const Pose3 free = solve(false), held = solve(true);
  EXPECT_TRUE(free.matrix() == held.matrix());
  EXPECT_LT((free.translation() - truth.translation()).norm(), 0.01);
  SlamOptions bad;
  bad.pose_floor_accel = -1.0;  // 0 is off
  EXPECT_THROW(bad.Check(), mhslam::InputError);
  SlamOptions both;
  both.rolling_shutter = both.rolling_shutter_flow = true;  // two compensations of the same shear
  EXPECT_THROW(both.Check(), mhslam::InputError);
}

// The whole run on the rendered marker wall (frontal and oblique markers at 1-2 m).
class SlamRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new testing::TempDir;
    // All 22 s of the marker wall at 1 sample a pixel, cached across test processes
    // (the renderer reuses a folder whose scene, seed and options match).
    const std::string scene_path = mhslam::testing::SourcePath("scenes/marker_wall_small.yaml");
    const std::string text = ReadFile(scene_path);
    synth::RenderSequenceOptions o;
    o.out_dir = mhslam::testing::TestCacheDir() + "/marker_wall_small_1spp";
    o.spp = 1;
    o.quiet = true;
    synth::RenderSequence(synth::ParseScene(text, scene_path), text, o);
    seq_ = o.out_dir;
  }
  static void TearDownTestSuite() { delete tmp_; }
  static RunSummary Run(const std::string& out, size_t frames = 0) {
    RunOptions o;
    o.out_dir = out;
    o.max_frames = frames;
    o.quiet = true;
    auto source = OpenSequenceFolder(seq_);
    return RunSlam(source.get(), o);
  }
  static testing::TempDir* tmp_;
  static std::string seq_;
};
testing::TempDir* SlamRun::tmp_ = nullptr;
std::string SlamRun::seq_;

TEST_F(SlamRun, TracksInMetricScaleAndIsRepeatable) {
  const std::string out = tmp_->File("out1");
  const RunSummary s = Run(out);
  EXPECT_GE(s.frames, 600u);
  EXPECT_GE(s.TrackedRatio(), 0.95);
  EXPECT_GE(s.markers, 4u);
  const Trajectory gt = ReadTrajectory(seq_ + "/groundtruth.txt");
  const Trajectory est = ReadTrajectory(out + "/trajectory.txt");
  eval::AteOptions ao;
  const eval::AteResult se3 = eval::ComputeAte(gt, est, ao);
  ao.alignment = eval::AlignmentMode::kSim3;
  const eval::AteResult sim3 = eval::ComputeAte(gt, est, ao);
  const double path = gt.PathLength();
  RecordProperty("ate_se3_rmse", std::to_string(se3.stats.rmse));
  EXPECT_LE(se3.stats.rmse, 0.01 * path) << "path " << path;
  EXPECT_LE(sim3.stats.rmse, se3.stats.rmse + 1e-9);
  EXPECT_NEAR(sim3.alignment.scale, 1.0, 0.05);  // metric from the markers
  for (const char* f : {"keyframes.txt", "map.yaml", "map.ply", "stats.json", "trajectory_tracking.txt"}) {
    EXPECT_TRUE(std::filesystem::exists(out + "/" + f)) << f;
  }
}

// Eight markers on a blank wall (hardly a keypoint in view), the camera strafing along
// it 2.3 m away and facing it, so that each marker is seen nearly head-on and its IPPE
// pose stays ambiguous (noise seed 3, 15 frames/s); returns the sequence folder.
std::string BlankMarkerWall() {
  const char* const text = R"(name: blank_marker_wall
materials:
  - {name: blank, family: plaster, color: [0.70, 0.70, 0.67], contrast: 0.3, seed: 7}
spaces:
  - {id: hall, kind: room, min: [0, 0], max: [8, 5], height: 2.7, materials: {walls: blank}}
markers:
  list:
    - {id: 11, wall: hall/north, along: 1.0, height: 1.10}
    - {id: 12, wall: hall/north, along: 1.9, height: 1.30}
    - {id: 13, wall: hall/north, along: 2.8, height: 1.00}
    - {id: 14, wall: hall/north, along: 3.7, height: 1.25}
    - {id: 15, wall: hall/north, along: 4.6, height: 1.05}
    - {id: 16, wall: hall/north, along: 5.5, height: 1.20}
    - {id: 17, wall: hall/north, along: 6.4, height: 1.10}
    - {id: 18, wall: hall/north, along: 7.3, height: 1.30}
camera: {exposure_s: 0.008, readout_s: 0.02}
trajectory:
  heading: hold
  hold_heading_deg: 90
  speed: 0.6
  mount_height: 0.75
  mount_pitch_deg: 10
  mount_forward: 0.3
  waypoints: [[1.0, 2.4], [7.0, 2.4]]
)";
  synth::RenderSequenceOptions ro;
  ro.out_dir = mhslam::testing::TestCacheDir() + "/blank_marker_wall_15fps_1spp_s3";
  ro.fps = 15;
  ro.spp = 1;
  ro.seed = 3;
  ro.quiet = true;
  synth::RenderSequence(synth::ParseScene(text, "blank_marker_wall"), text, ro);
  return ro.out_dir;
}

// BlankMarkerWall's scene. Only the markers can carry the track. Started late (an
// unambiguous marker at 1.8 s: without marker_views_init) it is lost once the first
// marker leaves the view; with the ambiguous markers taken on their better solution where
// keypoints are missing (ambiguous_marker_max_points, off by default) it goes on from
// marker to marker.
TEST_F(SlamRun, MarkersCarryTheTrackAlongABlankWall) {
  const std::string seq = BlankMarkerWall();
  const Trajectory gt = ReadTrajectory(seq + "/groundtruth.txt");
  auto run = [&](const std::string& name, int max_points) {
    RunOptions o;
    o.out_dir = tmp_->File(name);
    o.quiet = true;
    o.slam.marker_views_init = false;
    o.slam.ambiguous_marker_max_points = max_points;
    auto source = OpenSequenceFolder(seq);
    return RunSlam(source.get(), o);
  };
  const RunSummary off = run("blank_off", 0);
  const RunSummary on = run("blank_on", 50);  // --ambiguous-markers
  RecordProperty("tracked_off", std::to_string(off.TrackedRatio()));
  RecordProperty("tracked_on", std::to_string(on.TrackedRatio()));
  EXPECT_LT(off.TrackedRatio(), 0.5);  // the scene needs it
  EXPECT_GE(on.TrackedRatio(), 0.85);
  const Trajectory est = ReadTrajectory(tmp_->File("blank_on") + "/trajectory.txt");
  const eval::AteResult se3 = eval::ComputeAte(gt, est, eval::AteOptions());
  RecordProperty("ate_se3_rmse", std::to_string(se3.stats.rmse));
  EXPECT_LE(se3.stats.rmse, 0.04 * gt.PathLength());
}

// On the same wall no marker is unambiguous in one view until 1.8 s, and there are no
// keypoints for two views of them. With marker_views_init (the default) the map starts
// from the first two views of the ambiguous markers whose motion they agree on, in
// metric scale, and the track holds along the wall from the first frames on, the
// ambiguous markers resolved by the keyframes' spreading views.
TEST_F(SlamRun, StartsFromTwoViewsOfAmbiguousMarkers) {
  const std::string seq = BlankMarkerWall();
  const Trajectory gt = ReadTrajectory(seq + "/groundtruth.txt");
  auto run = [&](const std::string& name, bool marker_views) {
    RunOptions o;
    o.out_dir = tmp_->File(name);
    o.quiet = true;
    o.slam.marker_views_init = marker_views;
    auto source = OpenSequenceFolder(seq);
    const RunSummary s = RunSlam(source.get(), o);
    const Trajectory kfs = ReadTrajectory(o.out_dir + "/keyframes.txt");
    return std::make_pair(s, kfs.empty() ? 1e9 : kfs.stamps.front() - gt.stamps.front());
  };
  const auto [off, off_start_s] = run("views_off", false);
  const auto [on, on_start_s] = run("views_on", true);
  RecordProperty("first_keyframe_off_s", std::to_string(off_start_s));
  RecordProperty("first_keyframe_on_s", std::to_string(on_start_s));
  RecordProperty("tracked_on", std::to_string(on.TrackedRatio()));
  EXPECT_GT(off_start_s, 1.5);
  EXPECT_LT(on_start_s, 0.5);
  EXPECT_GE(on.TrackedRatio(), 0.95);
  const Trajectory est = ReadTrajectory(tmp_->File("views_on") + "/trajectory.txt");
  eval::AteOptions ao;
  const eval::AteResult se3 = eval::ComputeAte(gt, est, ao);
  ao.alignment = eval::AlignmentMode::kSim3;
  const eval::AteResult sim3 = eval::ComputeAte(gt, est, ao);
  RecordProperty("ate_se3_rmse", std::to_string(se3.stats.rmse));
  RecordProperty("sim3_scale", std::to_string(sim3.alignment.scale));
  EXPECT_LE(se3.stats.rmse, 0.04 * gt.PathLength());
  EXPECT_NEAR(sim3.alignment.scale, 1.0, 0.1);  // metric from the markers
}

// The corridor scene at 1 sample a pixel: all of it, or the first `end_s` seconds; at the
// scene's 30 frames/s, or at `fps`.
std::string Corridor(double end_s = 0.0, int fps = 0) {
  const std::string scene_path = mhslam::testing::SourcePath("scenes/corridor_small.yaml");
  const std::string text = ReadFile(scene_path);
  synth::RenderSequenceOptions o;
  o.out_dir = mhslam::testing::TestCacheDir() + "/corridor_small_" + (fps > 0 ? std::to_string(fps) + "fps_" : "") +
              "1spp" + (end_s > 0 ? "_cut" : "");
  o.spp = 1;
  if (end_s > 0) o.end_s = end_s;
  if (fps > 0) o.fps = fps;
  o.quiet = true;
  synth::RenderSequence(synth::ParseScene(text, scene_path), text, o);
  return o.out_dir;
}

struct CutResult {
  RunSummary summary;
  eval::AteResult se3, sim3;
  double path = 0.0;
};

CutResult RunCut(const std::string& seq, const std::string& out, bool markers, SlamMode mode = SlamMode::kBaseline) {
  RunOptions o;
  o.out_dir = out;
  o.quiet = true;
  o.use_markers = markers;
  o.mode = mode;
  auto source = OpenSequenceFolder(seq);
  CutResult r;
  r.summary = RunSlam(source.get(), o);
  const Trajectory gt = ReadTrajectory(seq + "/groundtruth.txt");
  const Trajectory est = ReadTrajectory(out + "/trajectory.txt");
  eval::AteOptions ao;
  r.se3 = eval::ComputeAte(gt, est, ao);
  ao.alignment = eval::AlignmentMode::kSim3;
  r.sim3 = eval::ComputeAte(gt, est, ao);
  r.path = gt.PathLength();
  return r;
}

// The whole corridor walk (47 s, 17.8 m, blank walls in the turns: tracking is lost
// there and resumes from markers or keypoints).
TEST_F(SlamRun, CorridorWithMarkersIsMetric) {
  const std::string seq = Corridor();
  const CutResult r = RunCut(seq, tmp_->File("corridor"), true);
  RecordProperty("tracked_ratio", std::to_string(r.summary.TrackedRatio()));
  RecordProperty("ate_se3_rmse", std::to_string(r.se3.stats.rmse));
  EXPECT_GE(r.summary.TrackedRatio(), 0.8);
  EXPECT_LE(r.se3.stats.rmse, 0.01 * r.path) << "path " << r.path;
  EXPECT_NEAR(r.sim3.alignment.scale, 1.0, 0.05);
  // the final optimisation of the whole map lowers the error of the local adjustments'
  const eval::AteResult before = eval::ComputeAte(ReadTrajectory(seq + "/groundtruth.txt"),
                                                  ReadTrajectory(tmp_->File("corridor") + "/trajectory_before_global.txt"),
                                                  eval::AteOptions{});
  RecordProperty("ate_se3_rmse_before_global", std::to_string(before.stats.rmse));

  EXPECT_LT(r.se3.stats.rmse, before.stats.rmse);
  EXPECT_GT(r.summary.global_ba.local_keyframes, 50);
  EXPECT_GT(r.summary.global_ba.points, 1000);
}

// The corridor's turns on the spot (90 and 180 degrees at up to 40 deg/s, to face the
// side walls 1.1 m away) sweep walls the map does not reach yet, and a camera that only
// turns cannot triangulate them. Frame-to-frame tracking carries the pose through them on
// the previous frames' keypoints until the keyframes it makes have triangulated the new
// view (the camera is mounted 0.3 m ahead of the turning axis, so it moves on an arc);
// off, more of the same turns lose the track. At 15 frames/s (the suite's ci form: twice
// the turn a frame) 77.8 -> 85.6 % tracked when this was written; at 30 frames/s the
// two are within two points of each other either way. Both held to the accuracy bound.
TEST_F(SlamRun, TurnsOnTheSpotAreTrackedFrameToFrame) {
  const std::string seq = Corridor(0.0, 15);
  const Trajectory gt = ReadTrajectory(seq + "/groundtruth.txt");
  struct Outcome {
    RunSummary summary;
    int frame_to_frame = 0;
    double rmse = 0.0;
  };
  auto run = [&](bool frame_to_frame, const std::string& name) {
    RunOptions o;
    o.out_dir = tmp_->File(name);
    o.quiet = true;
    o.slam.frame_to_frame = frame_to_frame;
    auto source = OpenSequenceFolder(seq);
    Outcome r;
    r.summary = RunSlam(source.get(), o);
    const nlohmann::json stats = nlohmann::json::parse(ReadFile(o.out_dir + "/stats.json"));
    for (const auto& f : stats["frames"]) r.frame_to_frame += f["frame_to_frame"].get<bool>() ? 1 : 0;
    r.rmse = eval::ComputeAte(gt, ReadTrajectory(o.out_dir + "/trajectory.txt"), eval::AteOptions{}).stats.rmse;
    return r;
  };
  const Outcome on = run(true, "f2f_on"), off = run(false, "f2f_off");
  RecordProperty("tracked_on", std::to_string(on.summary.TrackedRatio()));
  RecordProperty("tracked_off", std::to_string(off.summary.TrackedRatio()));
  RecordProperty("frame_to_frame_frames", std::to_string(on.frame_to_frame));
  RecordProperty("ate_se3_rmse_on", std::to_string(on.rmse));
  EXPECT_EQ(off.frame_to_frame, 0);
  EXPECT_GE(on.frame_to_frame, 10);
  EXPECT_GE(on.summary.TrackedRatio(), off.summary.TrackedRatio() + 0.03);
  EXPECT_LE(on.rmse, 0.01 * gt.PathLength());
  EXPECT_LE(off.rmse, 0.01 * gt.PathLength());
}

// Coasting (SlamOptions::coast), on the case it is for: seq03 (seed 1, 30 frames/s,
// 4 samples a pixel, the first 24 s). At 21.9 s one marker alone tracks the camera, 0.6 m
// from a blank wall, as it turns into the corridor; the frame after the marker has left
// the view sees the corridor's lights and floor (354 keypoints), the frame before had 45
// and frame-to-frame tracking found nothing to match. Coasted at the prediction, that
// frame gives the next one its keypoints: the track goes on into the corridor (every
// frame to 24 s when this was written); without, it is lost there for good. The frames
// it adds are held to the ground truth.
TEST_F(SlamRun, ACoastedFrameCarriesTheTrackPastABlankWall) {
  const std::string scene_path = mhslam::testing::SourcePath("scenes/seq03.yaml");
  const std::string text = ReadFile(scene_path);
  synth::Scene scene = synth::ParseScene(text, scene_path);
  scene.sensor.grey = true;  // as the suite renders it (mhslam render --grey)
  synth::RenderSequenceOptions ro;
  ro.out_dir = mhslam::testing::TestCacheDir() + "/seq03_0-24s_4spp_s1_grey";
  ro.seed = 1;
  ro.spp = 4;
  ro.end_s = 24.0;
  ro.quiet = true;
  synth::RenderSequence(scene, text, ro);
  const Trajectory gt = ReadTrajectory(ro.out_dir + "/groundtruth.txt");
  struct Outcome {
    int coasted = 0, after = 0, after_tracked = 0;
    Trajectory est;
  };
  auto run = [&](bool coast, const std::string& name) {
    RunOptions o;
    o.out_dir = tmp_->File(name);
    o.quiet = true;
    o.slam.coast = coast;
    auto source = OpenSequenceFolder(ro.out_dir);
    RunSlam(source.get(), o);
    Outcome r;
    const nlohmann::json stats = nlohmann::json::parse(ReadFile(o.out_dir + "/stats.json"));
    const double t0 = stats["frames"][0]["stamp"].get<double>();
    for (const auto& f : stats["frames"]) {
      r.coasted += f["coasted"].get<bool>() ? 1 : 0;
      const double t = f["stamp"].get<double>() - t0;
      if (t < 21.95) continue;
      ++r.after;
      r.after_tracked += f["state"] == "tracking" ? 1 : 0;
    }
    r.est = ReadTrajectory(o.out_dir + "/trajectory.txt");
    return r;
  };
  const Outcome on = run(true, "coast_on"), off = run(false, "coast_off");
  RecordProperty("after_tracked_on", std::to_string(on.after_tracked));
  RecordProperty("after_tracked_off", std::to_string(off.after_tracked));
  ASSERT_GT(on.after, 50);
  EXPECT_EQ(off.coasted, 0);
  EXPECT_GE(on.coasted, 1);
  EXPECT_LE(off.after_tracked, on.after / 10) << "the case needs coasting";
  EXPECT_GE(on.after_tracked, on.after * 8 / 10);
  // The frames it tracks past the wall, held to the ground truth: the run's error no
  // more than half again the run's without them (0.280 against 0.267 m when this was
  // written, 2 % of the 14 m walked: seq03's corridors are worse than 1 % either way),
  // and none of them far off.
  const eval::AteResult ate = eval::ComputeAte(gt, on.est, eval::AteOptions{});
  const eval::AteResult ate_off = eval::ComputeAte(gt, off.est, eval::AteOptions{});
  RecordProperty("ate_se3_rmse_on", std::to_string(ate.stats.rmse));
  RecordProperty("ate_se3_rmse_off", std::to_string(ate_off.stats.rmse));
  EXPECT_LE(ate.stats.rmse, 1.5 * ate_off.stats.rmse);
  const double t0 = gt.stamps.front();
  double worst = 0.0;
  for (size_t k = 0; k < ate.association.size(); ++k) {
    if (on.est.stamps[ate.association.est_indices[k]] - t0 >= 21.95) worst = std::max(worst, ate.errors[k]);
  }
  RecordProperty("worst_after_m", std::to_string(worst));
  EXPECT_LT(worst, 1.0);
}

// Tracking backwards (SlamOptions::backtrack): the frames before the map starts (the
// walk up to a marker big enough to start on) and before each resumption are tracked
// again, in reverse, against the map the resumption grew. The forward run is the same
// with it or without (every frame it tracked has the same pose); the frames added are
// held to the accuracy bound. At 15 frames/s when this was written: 85.6 -> 89.5 %
// tracked, 28 frames added, 23 of them before the start.
TEST_F(SlamRun, FramesBeforeAResumptionAreTrackedBackwards) {
  const std::string seq = Corridor(0.0, 15);
  const Trajectory gt = ReadTrajectory(seq + "/groundtruth.txt");
  auto run = [&](bool backtrack, const std::string& name) {
    RunOptions o;
    o.out_dir = tmp_->File(name);
    o.quiet = true;
    o.slam.backtrack = backtrack;
    auto source = OpenSequenceFolder(seq);
    const RunSummary s = RunSlam(source.get(), o);
    return std::make_pair(s, nlohmann::json::parse(ReadFile(o.out_dir + "/stats.json")));
  };
  const auto [on, on_stats] = run(true, "backtrack_on");
  const auto [off, off_stats] = run(false, "backtrack_off");
  RecordProperty("tracked_on", std::to_string(on.TrackedRatio()));
  RecordProperty("tracked_off", std::to_string(off.TrackedRatio()));
  RecordProperty("backtracked", std::to_string(on.backtracked));
  EXPECT_EQ(off.backtracked, 0u);
  EXPECT_GE(on.backtracked, 15u);
  EXPECT_EQ(on.tracked, off.tracked + on.backtracked);
  // the first frame tracked is earlier than the one the map started at
  auto first_tracked = [](const nlohmann::json& stats) {
    for (const auto& f : stats["frames"]) {
      if (f["state"] == "tracking") return f["index"].get<int>();
    }
    return -1;
  };
  EXPECT_LT(first_tracked(on_stats), first_tracked(off_stats) - 10);

  // the forward run unchanged: the same poses for every frame both tracked
  const Trajectory t_on = ReadTrajectory(tmp_->File("backtrack_on") + "/trajectory.txt");
  const Trajectory t_off = ReadTrajectory(tmp_->File("backtrack_off") + "/trajectory.txt");
  size_t same = 0;
  for (size_t i = 0, j = 0; i < t_off.size(); ++i) {
    while (j < t_on.size() && t_on.stamps[j] < t_off.stamps[i]) ++j;
    ASSERT_LT(j, t_on.size());
    ASSERT_EQ(t_on.stamps[j], t_off.stamps[i]);
    same += (t_on.positions[j] - t_off.positions[i]).norm() < 1e-9 ? 1 : 0;
  }
  EXPECT_EQ(same, t_off.size());

  // the frames added, within the bound, and none far off
  const eval::AteResult ate = eval::ComputeAte(gt, t_on, eval::AteOptions{});
  RecordProperty("ate_se3_rmse_on", std::to_string(ate.stats.rmse));
  EXPECT_LE(ate.stats.rmse, 0.01 * gt.PathLength());
  std::set<double> added;
  for (const auto& f : on_stats["frames"]) {
    if (f["backtracked"].get<bool>()) added.insert(f["stamp"].get<double>());
  }
  double worst = 0.0;
  size_t checked = 0;
  for (size_t k = 0; k < ate.association.size(); ++k) {
    const double stamp = t_on.stamps[ate.association.est_indices[k]];
    const auto it = added.lower_bound(stamp - 1e-4);
    if (it == added.end() || *it > stamp + 1e-4) continue;
    worst = std::max(worst, ate.errors[k]);
    ++checked;
  }
  EXPECT_EQ(checked, on.backtracked);
  RecordProperty("backtracked_max_error_m", std::to_string(worst));
  EXPECT_LE(worst, 0.25);
}

// Marker loop closure on (SlamOptions::loop_closing): the corridor walked out and back
// re-observes its markers on the way back; loops are found there and nowhere else, each
// logged with what it did.
TEST_F(SlamRun, CorridorMarkerLoopsAreFoundAtTheRevisits) {
  const std::string seq = Corridor();
  const std::string out = tmp_->File("corridor_loops");
  RunOptions o;
  o.out_dir = out;
  o.quiet = true;
  o.slam.loop_closing = true;
  o.slam.keypoint_loops = false;  // KeypointLoopsAreVerifiedOnlyAtRevisits has those
  auto source = OpenSequenceFolder(seq);
  const RunSummary s = RunSlam(source.get(), o);
  RecordProperty("loops", std::to_string(s.loops));
  RecordProperty("loops_applied", std::to_string(s.loops_applied));
  EXPECT_GE(s.TrackedRatio(), 0.75);
  // Loops only where places are revisited: after the turn at the corridor's far end.
  const Trajectory gt = ReadTrajectory(seq + "/groundtruth.txt");
  size_t far = 0;
  for (size_t i = 0; i < gt.size(); ++i) far = gt.positions[i].x() > gt.positions[far].x() ? i : far;
  const nlohmann::json stats = nlohmann::json::parse(ReadFile(out + "/stats.json"));
  size_t accepted = 0;
  for (const auto& loop : stats["loops"]) {
    EXPECT_EQ(loop["kind"], "marker");
    EXPECT_GT(loop["stamp"].get<double>(), gt.stamps[far]) << loop.dump();
    const std::string verdict = loop["verdict"];
    if (verdict.rfind("rejected", 0) == 0) continue;
    ++accepted;
    EXPECT_GT(loop["path_m"].get<double>(), 2.0) << loop.dump();  // an old marker, not one just seen
    if (loop["applied"].get<bool>()) {
      EXPECT_GT(loop["pose_graph"]["keyframes"].get<int>(), 10);
    }
  }
  EXPECT_EQ(accepted, s.loops);
  EXPECT_GE(s.loops, 1u);
}

// room_small in its own form (30 frames/s, 4 samples a pixel), rendered once into the
// test cache; its folder.
std::string RoomSmall() {
  const std::string scene_path = mhslam::testing::SourcePath("scenes/room_small.yaml");
  const std::string text = ReadFile(scene_path);
  synth::RenderSequenceOptions ro;
  ro.out_dir = mhslam::testing::TestCacheDir() + "/room_small";
  ro.quiet = true;
  synth::RenderSequence(synth::ParseScene(text, scene_path), text, ro);
  return ro.out_dir;
}

// The office of room_small walked once round, in the scene's own form (30 frames/s, 4
// samples a pixel): coming back to the start the camera sees the first markers again,
// 35 px and ambiguous, after 6 m of drift. With loop closing the old part of the map is
// kept out of tracking, so the revisit is a marker loop; the IPPE solution is the one
// the old map's points support (they lead both solutions to one pose here), and the loop
// is applied there, after the last corner, and nowhere else. Against the run without
// loops the ATE falls from 2.7 % of the path to under 1 %.
TEST_F(SlamRun, RoomRevisitClosesAPointVerifiedMarkerLoop) {
  const std::string room = RoomSmall();
  const Trajectory gt = ReadTrajectory(room + "/groundtruth.txt");
  const auto run = [&](const std::string& name, bool loops) {
    RunOptions o;
    o.out_dir = tmp_->File(name);
    o.quiet = true;
    o.slam.loop_closing = loops;
    auto source = OpenSequenceFolder(room);
    const RunSummary s = RunSlam(source.get(), o);
    const eval::AteResult ate = eval::ComputeAte(gt, ReadTrajectory(o.out_dir + "/trajectory.txt"), eval::AteOptions());
    return std::make_pair(s, ate.stats.rmse);
  };
  const auto [off, ate_off] = run("room_no_loops", false);
  const auto [on, ate_on] = run("room_loops", true);
  const double path = gt.PathLength();
  RecordProperty("ate_no_loops_m", std::to_string(ate_off));
  RecordProperty("ate_loops_m", std::to_string(ate_on));
  EXPECT_GE(on.TrackedRatio(), 0.95);
  EXPECT_EQ(on.loops_applied, 1u);
  EXPECT_LE(ate_on, 0.01 * path) << "path " << path;
  EXPECT_LT(ate_on, 0.5 * ate_off);
  // The loop: in the second half of the walk, back within a metre of where it began, by
  // the first markers, verified by the old map's points.
  const nlohmann::json stats = nlohmann::json::parse(ReadFile(tmp_->File("room_loops") + "/stats.json"));
  for (const auto& loop : stats["loops"]) {
    if (!loop["applied"].get<bool>()) continue;
    EXPECT_EQ(loop["kind"], "marker") << loop.dump();
    const double stamp = loop["stamp"].get<double>();
    EXPECT_GT(stamp, 0.5 * (gt.stamps.front() + gt.stamps.back())) << loop.dump();
    size_t at = 0;
    for (size_t i = 0; i < gt.size(); ++i) at = std::abs(gt.stamps[i] - stamp) < std::abs(gt.stamps[at] - stamp) ? i : at;
    EXPECT_LT((gt.positions[at] - gt.positions.front()).norm(), 1.0) << loop.dump();
    EXPECT_GE(loop["inliers"].get<int>(), 50) << loop.dump();
    EXPECT_GT(loop["path_m"].get<double>(), 4.0) << loop.dump();
    for (const auto& id : loop["markers"]) EXPECT_TRUE(id == 34 || id == 35 || id == 36) << loop.dump();  // the east wall
  }
}

// Keypoint loops (bag of words, slam/place_recognition.h) on a corridor walked east, back
// west and east again, marker loops off: the places the second eastward walk revisits
// are found, and every candidate that passes verification (enough PnP inliers, markers
// not contradicting it) is such a revisit by the ground truth: within 2 m of one of the
// old keyframes it matched, looking the same way within 45 deg. Whether a verified loop
// is applied is the correction bound's call (the corridor's 180 deg turns on the spot
// leave more drift than it allows), so it is not asserted here.
TEST_F(SlamRun, KeypointLoopsAreVerifiedOnlyAtRevisits) {
  const std::string text = testing::kRevisitCorridorScene;
  synth::RenderSequenceOptions ro;
  ro.out_dir = mhslam::testing::TestCacheDir() + "/revisit_corridor_15fps_1spp";
  ro.fps = 15;
  ro.spp = 1;
  ro.quiet = true;
  synth::RenderSequence(synth::ParseScene(text, "revisit_corridor"), text, ro);
  const std::string out = tmp_->File("keypoint_loops");
  RunOptions o;
  o.out_dir = out;
  o.quiet = true;
  o.slam.loop_closing = true;
  o.slam.marker_loops = false;
  auto source = OpenSequenceFolder(ro.out_dir);
  const RunSummary s = RunSlam(source.get(), o);
  EXPECT_GE(s.TrackedRatio(), 0.9);
  const Trajectory gt = ReadTrajectory(ro.out_dir + "/groundtruth.txt");
  const auto gt_pose = [&](double stamp) {
    size_t best = 0;
    for (size_t i = 0; i < gt.size(); ++i) best = std::abs(gt.stamps[i] - stamp) < std::abs(gt.stamps[best] - stamp) ? i : best;
    return std::make_pair(gt.positions[best], Eigen::Vector3d(gt.orientations[best] * Eigen::Vector3d::UnitZ()));
  };
  const nlohmann::json stats = nlohmann::json::parse(ReadFile(out + "/stats.json"));
  int verified = 0, candidates = 0;
  for (const auto& loop : stats["loops"]) {
    EXPECT_EQ(loop["kind"], "keypoints");
    ++candidates;
    const std::string verdict = loop["verdict"];
    if (verdict.find("keypoint inliers") != std::string::npos || verdict.rfind("rejected: marker", 0) == 0) continue;
    ++verified;
    EXPECT_GE(loop["inliers"].get<int>(), o.slam.loop_keypoint_min_inliers);
    const auto [p, forward] = gt_pose(loop["stamp"].get<double>());
    double nearest = 1e9, angle = 180.0;
    for (const auto& st : loop["old_stamps"]) {
      const auto [q, f] = gt_pose(st.get<double>());
      if ((q - p).norm() < nearest) {
        nearest = (q - p).norm();
        angle = std::acos(std::clamp(f.dot(forward), -1.0, 1.0)) * 180.0 / M_PI;
      }
    }
    EXPECT_LT(nearest, 2.0) << loop.dump();
    EXPECT_LT(angle, 45.0) << loop.dump();
  }
  RecordProperty("candidates", std::to_string(candidates));
  RecordProperty("verified", std::to_string(verified));
  EXPECT_GE(verified, 1);
}

// Keypoints only, on the first 4 s (walking down the corridor): a two-view start.
// Semantic mode against baseline on the same frames: walls found from the markers and
// the room dictionary, none invented, close to the true walls; the trajectory no worse
// than the baseline's by more than `margin` (fraction) + 5 mm.
struct SemanticBounds {
  size_t min_walls = 1;
  double margin = 0.02;           // semantic ATE <= (1 + margin) baseline ATE + 5 mm
  double max_angle_deg = 1.5;     // median wall normal error (at 1 sample a pixel)
  double max_offset_m = 0.03;     // median wall offset
  size_t rooms = 0;               // rooms the dictionary lets the run find
  double max_room_centre_m = 0.10;
  size_t min_semantic_loops = 0;  // re-visited walls or rooms that optimised the whole map
};

// The semantic loops of a run's stats.json (SlamOptions::semantic_loops).
size_t SemanticLoops(const std::string& run) {
  const nlohmann::json stats = nlohmann::json::parse(ReadFile(run + "/stats.json"));
  size_t n = 0;
  for (const auto& l : stats["loops"]) n += l.value("kind", "") == "semantic" ? 1 : 0;
  return n;
}

// The points of a run's map.ply on a wall (its `wall` property >= 0).
size_t PointsOnWalls(const std::string& run) {
  const std::string ply = ReadFile(run + "/map.ply");
  const size_t header_end = ply.find("end_header\n");
  EXPECT_NE(ply.find("property int wall"), std::string::npos);
  const size_t vertices = std::stoul(ply.substr(ply.find("element vertex ") + 15));
  constexpr size_t kStride = 3 * sizeof(float) + 3 + sizeof(int32_t);
  const char* data = ply.data() + header_end + 11;
  EXPECT_EQ(ply.size() - header_end - 11, vertices * kStride);
  size_t on = 0;
  for (size_t i = 0; i < vertices; ++i) {
    int32_t wall;
    std::memcpy(&wall, data + i * kStride + 3 * sizeof(float) + 3, sizeof wall);
    on += wall >= 0 ? 1 : 0;
  }
  return on;
}

void ExpectSemanticHelps(const std::string& seq, const std::string& base_out, const std::string& sem_out,
                         const SemanticBounds& b) {
  const CutResult base = RunCut(seq, base_out, true, SlamMode::kBaseline);
  const CutResult sem = RunCut(seq, sem_out, true, SlamMode::kSemantic);
  ::testing::Test::RecordProperty("ate_baseline", std::to_string(base.se3.stats.rmse));
  ::testing::Test::RecordProperty("ate_semantic", std::to_string(sem.se3.stats.rmse));
  EXPECT_LE(sem.se3.stats.rmse, (1.0 + b.margin) * base.se3.stats.rmse + 0.005) << "baseline " << base.se3.stats.rmse;
  EXPECT_GE(sem.summary.walls, b.min_walls);
  EXPECT_EQ(base.summary.walls, 0u);  // the same code path with the semantic layer off
  const eval::RunMetrics m = eval::EvaluateRun(seq, sem_out);
  ASSERT_TRUE(m.walls_truth.has_value());
  ::testing::Test::RecordProperty("wall_median_angle_deg", std::to_string(*m.walls_truth->median_angle_deg));
  ::testing::Test::RecordProperty("wall_median_offset_m", std::to_string(*m.walls_truth->median_offset_m));
  EXPECT_DOUBLE_EQ(*m.walls_truth->precision, 1.0);  // every wall of the map is a true wall
  EXPECT_LE(*m.walls_truth->median_angle_deg, b.max_angle_deg);
  EXPECT_LE(*m.walls_truth->median_offset_m, b.max_offset_m);
  ASSERT_TRUE(m.walls_lidar.has_value());
  EXPECT_EQ(m.walls_lidar->matched.size(), m.walls_truth->matched.size());
  // map points on the walls (the posters and plaster around the markers)
  EXPECT_GT(PointsOnWalls(sem_out), 20u);
  EXPECT_EQ(PointsOnWalls(base_out), 0u);
  EXPECT_EQ(sem.summary.rooms, b.rooms);
  EXPECT_EQ(base.summary.rooms, 0u);
  EXPECT_GE(SemanticLoops(sem_out), b.min_semantic_loops);
  EXPECT_EQ(SemanticLoops(base_out), 0u);
  if (b.rooms == 0) return;
  ASSERT_TRUE(m.rooms_truth.has_value());
  ::testing::Test::RecordProperty("room_median_centre_m", std::to_string(*m.rooms_truth->median_centre_m));
  EXPECT_DOUBLE_EQ(*m.rooms_truth->precision, 1.0);
  EXPECT_EQ(m.rooms_truth->matched.size(), b.rooms);
  EXPECT_LE(*m.rooms_truth->median_centre_m, b.max_room_centre_m);
}

// All eight markers of the marker wall on one wall: coplanar, the camera steadier.
TEST_F(SlamRun, SemanticMarkerWallFindsItsWall) {
  ExpectSemanticHelps(seq_, tmp_->File("mw_base"), tmp_->File("mw_sem"), SemanticBounds{});
}

// The corridor's two labelled walls (and the end wall) and its two-wall room. Its
// single runs are dominated by where tracking is lost and how it resumes (one wrong
// relocalisation costs more than the walls gain), so the margin here is wide: that
// semantic mode does better on the mean over seeds is the suite's claim, not this test's.
TEST_F(SlamRun, SemanticCorridorFindsItsWalls) {
  SemanticBounds b;
  b.min_walls = 2;
  b.margin = 1.0;
  // 0.69 deg, 3.7 cm measured (1 spp, at the true walls' centres, 12 m long): one plane
  // for each 12 m wall of a map that bends a little along it. (Through the ATE's
  // positions-only alignment the same map measured 2.8 deg on one machine and 7.3 deg
  // on another: the roll about the corridor was the noise's; the map now comes in by
  // the poses, eval::PoseAlignment.)
  b.max_angle_deg = 1.5;
  b.max_offset_m = 0.05;
  b.rooms = 1;  // the corridor (two-wall); the office has one labelled wall
  // walking back, the corridor's walls are re-visited through markers mapped on the way
  // (seeds 1-3 at 15 frames/s: one semantic loop each, at 17.7, 20.5 and 36.3 s)
  b.min_semantic_loops = 1;
  ExpectSemanticHelps(Corridor(), tmp_->File("cor_base"), tmp_->File("cor_sem"), b);
}

TEST_F(SlamRun, CorridorKeypointsOnlyTracksUpToScale) {
  const std::string seq = Corridor(4.0);
  const CutResult r = RunCut(seq, tmp_->File("corridor_kp"), false);
  RecordProperty("tracked_ratio", std::to_string(r.summary.TrackedRatio()));
  RecordProperty("ate_sim3_rmse", std::to_string(r.sim3.stats.rmse));
  EXPECT_EQ(r.summary.markers, 0u);
  EXPECT_GE(r.summary.TrackedRatio(), 0.6);
  // A sanity bound (forward motion down a corridor is monocular SLAM's weakest case;
  // measured 0.12 m on the 2.0 m walk): a wrong two-view hypothesis is far above it.
  EXPECT_LE(r.sim3.stats.rmse, 0.1 * r.path) << "path " << r.path;
}

// A recording that goes dark: frames in [from_s, to_s) after the first come black.
class BlackoutSource : public testing::WrappedSource {
 public:
  BlackoutSource(std::unique_ptr<FrameSource> inner, double from_s, double to_s)
      : WrappedSource(std::move(inner)), from_(from_s), to_(to_s) {}
  bool Next(InputFrame* frame) override {
    if (!WrappedSource::Next(frame)) return false;
    if (!first_) first_ = frame->stamp;
    const double t = frame->stamp - *first_;
    if (t >= from_ && t < to_) frame->grey = cv::Mat::zeros(frame->grey.size(), frame->grey.type());
    return true;
  }

 private:
  double from_, to_;
  std::optional<double> first_;
};

// Two seconds of black frames mid-run (the camera moving on meanwhile): tracking is
// lost, then resumes in the same map (no reset, from a marker or keypoints) within a
// second, and the frames after it are as accurate as the rest.
TEST_F(SlamRun, RelocalisesIntoTheSameMapAfterATwoSecondBlackout) {
  const double from = 9.0, to = 11.0;
  const std::string out = tmp_->File("blackout");
  BlackoutSource source(OpenSequenceFolder(seq_), from, to);
  RunOptions o;
  o.out_dir = out;
  o.quiet = true;
  const RunSummary s = RunSlam(&source, o);
  EXPECT_EQ(s.resets, 0u);
  const nlohmann::json stats = nlohmann::json::parse(ReadFile(out + "/stats.json"));
  const double t0 = stats["frames"][0]["stamp"].get<double>();
  std::optional<double> back;  // first tracked frame after the blackout
  bool relocalised = false;
  for (const auto& f : stats["frames"]) {
    const double t = f["stamp"].get<double>() - t0;
    if (t >= from && t < to) {
      EXPECT_NE(f["state"], "tracking") << "a black frame at " << t << " s tracked";
    }
    if (t >= to && !back && f["state"] == "tracking") {
      back = t;
      relocalised = f["relocalised"].get<bool>() || f["markers_used"].get<int>() > 0;
    }
  }
  ASSERT_TRUE(back.has_value()) << "tracking never resumed";
  RecordProperty("resumed_after_s", std::to_string(*back - to));
  EXPECT_LE(*back - to, 1.0);
  EXPECT_TRUE(relocalised);
  const Trajectory gt = ReadTrajectory(seq_ + "/groundtruth.txt");
  const eval::AteResult ate = eval::ComputeAte(gt, ReadTrajectory(out + "/trajectory.txt"), eval::AteOptions{});
  double sq_before = 0.0, sq_after = 0.0;
  size_t before = 0, after = 0;
  for (size_t k = 0; k < ate.errors.size(); ++k) {
    const double e2 = ate.errors[k] * ate.errors[k];
    if (ate.est_aligned.stamps[k] - t0 < to) {
      sq_before += e2, ++before;
    } else {
      sq_after += e2, ++after;
    }
  }
  ASSERT_GT(before, 0u);
  ASSERT_GT(after, 0u);
  const double rmse_before = std::sqrt(sq_before / before), rmse_after = std::sqrt(sq_after / after);
  RecordProperty("ate_se3_rmse", std::to_string(ate.stats.rmse));
  RecordProperty("rmse_before_m", std::to_string(rmse_before));
  RecordProperty("rmse_after_m", std::to_string(rmse_after));
  EXPECT_LE(ate.stats.rmse, 0.01 * gt.PathLength());
  EXPECT_GE(after, static_cast<size_t>(0.9 * (22.0 - to - 1.0) * 30.0));
  // in the same map: as accurate after the gap as before it (a new map, placed by
  // guess, would be off by the walk through the dark)
  EXPECT_LE(rmse_after, 1.5 * rmse_before + 0.01);
}

// One recording after another with a gap of black between: the first's frames up to
// `until_s`, `dark_s` of black frames, then the second's from its start, the stamps
// running on (the second's shifted by `offset()`), its markers covered over (painted
// out, margin and all) for its first `hide_s`. Both from the same camera.
class SpliceSource : public slam::FrameSource {
 public:
  SpliceSource(std::unique_ptr<FrameSource> first, std::unique_ptr<FrameSource> second, double until_s, double dark_s,
               double hide_s)
      : first_(std::move(first)), second_(std::move(second)), detector_(MarkerDetectorOptions{}, first_->calibration()),
        until_(until_s), dark_(dark_s), hide_(hide_s) {}
  size_t size() const override { return 0; }
  bool Next(InputFrame* frame) override {
    if (!in_second_) {
      if (!first_->Next(frame)) return false;
      if (!t0_) t0_ = frame->stamp;
      const double t = frame->stamp - *t0_;
      if (t < until_ + dark_) {
        if (t >= until_) frame->grey = cv::Mat::zeros(frame->grey.size(), frame->grey.type());
        return true;
      }
      in_second_ = true;
    }
    if (!second_->Next(frame)) return false;
    if (!offset_) offset_ = *t0_ + until_ + dark_ - frame->stamp;
    frame->stamp += *offset_;
    if (frame->stamp - *t0_ < until_ + dark_ + hide_) {
      for (const MarkerObservation& m : detector_.Detect(frame->grey)) {
        Eigen::Vector2d c = Eigen::Vector2d::Zero();
        for (const Eigen::Vector2d& p : m.corners_px) c += 0.25 * p;
        std::vector<cv::Point> poly;
        for (const Eigen::Vector2d& p : m.corners_px) {
          const Eigen::Vector2d q = c + 1.8 * (p - c);  // the white margin too
          poly.emplace_back(cvRound(q.x()), cvRound(q.y()));
        }
        cv::fillConvexPoly(frame->grey, poly, cv::Scalar(150));
      }
    }
    return true;
  }
  const CameraCalibration& calibration() const override { return first_->calibration(); }
  const std::optional<slam::RoomDictionary>& rooms() const override { return first_->rooms(); }
  std::string name() const override { return "splice"; }
  std::string kind() const override { return first_->kind(); }
  std::string stopped() const override { return {}; }
  double offset() const { return *offset_; }

 private:
  std::unique_ptr<FrameSource> first_, second_;
  MarkerDetector detector_;
  double until_, dark_, hide_;
  bool in_second_ = false;
  std::optional<double> t0_, offset_;
};

// A bridged segment (SlamOptions::bridge) takes its scale from its first marker seen
// with parallax (SlamOptions::bridge_marker_scale). The map starts on the marker wall;
// after 4 s of black the camera is in another place altogether (room_small's office),
// which nothing in the map matches, and its markers are covered for the first 3 s:
// tracking re-starts there from two views, scaled by the speed the camera had on the
// wall, which is not the speed it walks the office at. The office's frames, aligned
// alone on its ground truth, must come out at the true scale (their Sim(3) alignment's
// scale within 10 %: 1.02 when this was written), and closer to it than without the
// marker's scale (0.62).
TEST_F(SlamRun, ABridgedSegmentTakesItsScaleFromAMarker) {
  const std::string room = RoomSmall();
  const Trajectory room_gt = ReadTrajectory(room + "/groundtruth.txt");
  struct Outcome {
    int segments = 0;
    double scale = 0.0, rmse = 0.0;
    size_t room_frames = 0;
  };
  const double until = 6.0, dark = 4.0, hide = 3.0;
  auto run = [&](bool marker_scale, const std::string& name) {
    SpliceSource source(OpenSequenceFolder(seq_), OpenSequenceFolder(room), until, dark, hide);
    RunOptions o;
    o.out_dir = tmp_->File(name);
    o.quiet = true;
    o.slam.bridge = true;
    o.slam.bridge_marker_scale = marker_scale;
    RunSlam(&source, o);
    Outcome r;
    const nlohmann::json stats = nlohmann::json::parse(ReadFile(o.out_dir + "/stats.json"));
    for (const auto& f : stats["frames"]) r.segments += f["segment_start"].get<bool>() ? 1 : 0;
    const Trajectory est = ReadTrajectory(o.out_dir + "/trajectory.txt");
    Trajectory office;  // the office's frames, on the office's clock
    for (size_t k = 0; k < est.size(); ++k) {
      const double t = est.stamps[k] - source.offset();
      if (t < room_gt.stamps.front()) continue;
      office.stamps.push_back(t);
      office.positions.push_back(est.positions[k]);
      office.orientations.push_back(est.orientations[k]);
    }
    r.room_frames = office.size();
    if (office.size() < 30) return r;
    eval::AteOptions ao;
    ao.alignment = eval::AlignmentMode::kSim3;
    const eval::AteResult ate = eval::ComputeAte(room_gt, office, ao);
    r.scale = ate.alignment.scale;
    r.rmse = ate.stats.rmse;
    return r;
  };
  const Outcome on = run(true, "bridge_marker_scale"), off = run(false, "bridge_speed_scale");
  RecordProperty("room_frames", std::to_string(on.room_frames));
  RecordProperty("scale_marker", std::to_string(on.scale));
  RecordProperty("scale_speed", std::to_string(off.scale));
  RecordProperty("sim3_rmse_marker", std::to_string(on.rmse));
  RecordProperty("sim3_rmse_speed", std::to_string(off.rmse));
  EXPECT_GE(on.segments, 1);
  EXPECT_GE(on.room_frames, static_cast<size_t>(0.5 * room_gt.size()));
  EXPECT_NEAR(on.scale, 1.0, 0.1);
  EXPECT_LT(std::abs(std::log(on.scale)), std::abs(std::log(off.scale)));
}

// A look-alike place: after a second of black frames, the camera shows the wall it
// walked along at the start again (frames replayed), but with other markers (every
// detected one repainted as id + 100), as a second, identical room would. The keypoints
// match the map there, the markers cannot: the map holds other ids where these stand.
class LookAlikeSource : public testing::WrappedSource {
 public:
  LookAlikeSource(std::unique_ptr<FrameSource> inner, double dark_from_s, double replay_from_s, double replay_to_s,
                  double replay_of_s)
      : WrappedSource(std::move(inner)),
        detector_(MarkerDetectorOptions{}, calibration()),
        dark_from_(dark_from_s), replay_from_(replay_from_s), replay_to_(replay_to_s), offset_(replay_from_s - replay_of_s) {}
  bool Next(InputFrame* frame) override {
    if (!WrappedSource::Next(frame)) return false;
    if (!first_) first_ = frame->stamp;
    const double t = frame->stamp - *first_;
    if (t >= replay_to_) return false;  // the run ends with the replay
    if (t >= replay_from_ - offset_ && t < replay_to_ - offset_) kept_.push_back(frame->grey.clone());
    if (t >= dark_from_ && t < replay_from_) frame->grey = cv::Mat::zeros(frame->grey.size(), frame->grey.type());
    if (t >= replay_from_ && t < replay_to_ && next_ < kept_.size()) {
      frame->grey = Repainted(kept_[next_++]);
      ++replayed_;
    }
    return true;
  }
  size_t replayed() const { return replayed_; }
  size_t repainted() const { return repainted_; }

 private:
  cv::Mat Repainted(const cv::Mat& grey) {
    cv::Mat out = grey.clone();
    const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
    for (const MarkerObservation& m : detector_.Detect(grey)) {
      cv::Mat tag;
      dict->drawMarker(m.id + 100, 160, tag, 1);
      const std::vector<cv::Point2f> from{{0.f, 0.f}, {160.f, 0.f}, {160.f, 160.f}, {0.f, 160.f}};
      std::vector<cv::Point2f> to;
      std::vector<cv::Point> poly;
      for (const Eigen::Vector2d& c : m.corners_px) {
        to.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
        poly.emplace_back(cvRound(c.x()), cvRound(c.y()));
      }
      cv::Mat warped, mask = cv::Mat::zeros(grey.size(), CV_8UC1);
      cv::warpPerspective(tag, warped, cv::getPerspectiveTransform(from, to), grey.size(), cv::INTER_AREA);
      cv::fillConvexPoly(mask, poly, 255);
      warped.copyTo(out, mask);
      ++repainted_;
    }
    return out;
  }

  MarkerDetector detector_;
  double dark_from_, replay_from_, replay_to_, offset_;
  std::optional<double> first_;
  std::vector<cv::Mat> kept_;
  size_t next_ = 0, replayed_ = 0, repainted_ = 0;
};

// Tracking is not resumed in the look-alike place (without the markers' check it is: the
// same run with reloc_probation_s = 0 tracks most of the replay at the mapped wall).
TEST_F(SlamRun, ALookAlikePlaceWithOtherMarkersIsNotTakenForTheMappedOne) {
  const double dark = 14.0, from = 15.0, to = 21.0, of = 8.0;
  const std::string seq = Corridor();  // posters: keypoints enough to relocalise on
  const auto replay_tracked = [&](double probation_s, size_t* undone) {
    LookAlikeSource source(OpenSequenceFolder(seq), dark, from, to, of);
    RunOptions o;
    o.out_dir = tmp_->File("lookalike_" + std::to_string(probation_s));
    o.quiet = true;
    o.slam.reloc_probation_s = probation_s;
    RunSlam(&source, o);
    EXPECT_GE(source.replayed(), 170u);
    EXPECT_GE(source.repainted(), 30u);  // a marker in a sixth of them
    const nlohmann::json stats = nlohmann::json::parse(ReadFile(o.out_dir + "/stats.json"));
    const double t0 = stats["frames"][0]["stamp"].get<double>();
    size_t tracked = 0;
    *undone = 0;
    for (const auto& f : stats["frames"]) {
      const double t = f["stamp"].get<double>() - t0;
      if (t >= from && t < to && f["state"] == "tracking") ++tracked;
      if (f["relocalisation_undone"].get<bool>()) ++*undone;
    }
    return tracked;
  };
  size_t undone_off = 0, undone_on = 0;
  const size_t off = replay_tracked(0.0, &undone_off);
  const size_t on = replay_tracked(SlamOptions{}.reloc_probation_s, &undone_on);
  RecordProperty("replay_tracked_without_check", std::to_string(off));
  RecordProperty("replay_tracked", std::to_string(on));
  RecordProperty("relocalisations_undone", std::to_string(undone_on));
  EXPECT_GE(off, 90u) << "the trap: keypoints alone take the replay for the mapped wall";
  EXPECT_EQ(undone_off, 0u);
  EXPECT_LE(on, 6u) << "tracked in the look-alike place";
}

TEST_F(SlamRun, OfflineRunsAreBitIdentical) {
  const std::string a = tmp_->File("a"), b = tmp_->File("b");
  Run(a, 200);
  Run(b, 200);
  EXPECT_EQ(ReadFile(a + "/trajectory.txt"), ReadFile(b + "/trajectory.txt"));
  EXPECT_EQ(ReadFile(a + "/map.ply"), ReadFile(b + "/map.ply"));
}

TEST_F(SlamRun, CalibrationOfAnotherImageSizeIsAnErrorBeforeAnyWork) {
  const std::string seq = tmp_->File("bad_calib");
  std::filesystem::create_directories(seq);
  for (const char* f : {"images.txt"}) std::filesystem::copy_file(seq_ + "/" + f, seq + "/" + f);
  std::filesystem::create_symlink(seq_ + "/images", seq + "/images");
  std::string calib = ReadFile(seq_ + "/camera.yaml");
  const size_t pos = calib.find("image_width: 640");
  ASSERT_NE(pos, std::string::npos);
  calib.replace(pos, 16, "image_width: 800");
  WriteFileAtomic(seq + "/camera.yaml", calib);
  try {
    OpenSequenceFolder(seq);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("640x480"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("800x480"));
  }
}

}  // namespace
}  // namespace mhslam::slam

namespace mhslam::slam {
namespace {

TEST_F(SlamRun, CliRunWritesOutputsAndRejectsBadInput) {
  const std::string out = tmp_->File("cli");
  std::string err;
  EXPECT_EQ(testing::RunCli("run " + seq_ + " -o " + out + " --frames 30 -q", nullptr, &err), 0) << err;
  EXPECT_THAT(err, ::testing::HasSubstr("30 frames"));
  EXPECT_TRUE(std::filesystem::exists(out + "/trajectory.txt"));
  EXPECT_EQ(testing::RunCli("run " + tmp_->File("nothing_here") + " -o " + out, nullptr, &err), 2);
  EXPECT_THAT(err, ::testing::HasSubstr("does not exist"));
  // an output path that is a file: an error naming it, not a crash
  WriteFileAtomic(tmp_->File("a_file"), "x");
  EXPECT_EQ(testing::RunCli("run " + seq_ + " -o " + tmp_->File("a_file") + " --frames 5", nullptr, &err), 2);
  EXPECT_THAT(err, ::testing::HasSubstr("cannot create the output folder"));
  EXPECT_THAT(err, ::testing::HasSubstr("a_file"));
  EXPECT_EQ(testing::RunCli("run " + seq_ + " -o " + out + " --mode fancy", nullptr, &err), 2);
  EXPECT_THAT(err, ::testing::HasSubstr("unknown mode 'fancy'"));
  EXPECT_EQ(testing::RunCli("run " + seq_ + " -o " + out + " --marker-size -1", nullptr, &err), 2);
  EXPECT_THAT(err, ::testing::HasSubstr("marker size"));
  EXPECT_EQ(testing::RunCli("run " + seq_ + " -o " + out + " --dictionary DICT_NOPE", nullptr, &err), 2);
  EXPECT_THAT(err, ::testing::HasSubstr("DICT_NOPE"));
}

}  // namespace
}  // namespace mhslam::slam
