// The SLAM core: analytic Jacobians of the bundle-adjustment costs against numeric
// differentiation, pose refinement on known geometry, and the whole run on a rendered
// sequence (tracked ratio, ATE against the ground truth, repeatability).
#include <filesystem>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "eval/pose_error.h"
#include "slam/ba_costs.h"
#include "slam/map.h"
#include "slam/optimizer.h"
#include "slam/run.h"
#include "slam/se3.h"
#include "tests/testing.h"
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

// Numeric Jacobian of a cost with respect to the tangent of one pose block (through
// PoseManifold::Plus) or a Euclidean block.
Eigen::MatrixXd NumericJacobian(const ceres::CostFunction& cost, std::vector<double*> blocks, size_t which,
                                bool pose) {
  const int nr = cost.num_residuals();
  const int dim = pose ? 6 : cost.parameter_block_sizes()[which];
  Eigen::MatrixXd J(nr, dim);
  PoseManifold manifold;
  const int size = cost.parameter_block_sizes()[which];
  std::vector<double> original(blocks[which], blocks[which] + size), moved(static_cast<size_t>(size));
  for (int d = 0; d < dim; ++d) {
    Eigen::VectorXd rp(nr), rm(nr);
    for (int sign : {1, -1}) {
      const double h = 1e-6 * sign;
      if (pose) {
        double delta[6] = {0, 0, 0, 0, 0, 0};
        delta[d] = h;
        manifold.Plus(original.data(), delta, moved.data());
      } else {
        moved = original;
        moved[static_cast<size_t>(d)] += h;
      }
      std::copy(moved.begin(), moved.end(), blocks[which]);
      cost.Evaluate(blocks.data(), sign > 0 ? rp.data() : rm.data(), nullptr);
    }
    std::copy(original.begin(), original.end(), blocks[which]);
    J.col(d) = (rp - rm) / 2e-6;
  }
  return J;
}

// The tangent Jacobian Ceres forms: ambient Jacobian times PlusJacobian.
Eigen::MatrixXd AnalyticTangent(const ceres::CostFunction& cost, std::vector<double*> blocks, size_t which,
                                bool pose) {
  const int nr = cost.num_residuals();
  std::vector<std::vector<double>> storage;
  std::vector<double*> jac;
  for (int size : cost.parameter_block_sizes()) {
    storage.emplace_back(static_cast<size_t>(nr * size));
    jac.push_back(storage.back().data());
  }
  std::vector<double> r(static_cast<size_t>(nr));
  cost.Evaluate(blocks.data(), r.data(), jac.data());
  const int size = cost.parameter_block_sizes()[which];
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> A(jac[which], nr, size);
  if (!pose) return A;
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
  PoseManifold().PlusJacobian(blocks[which], P.data());
  return A * P;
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

// The whole run on the rendered marker wall (frontal and oblique markers at 1-2 m).
class SlamRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new testing::TempDir;
    // All 22 s of the marker wall at 1 sample a pixel, cached across test processes
    // (the renderer reuses a folder whose scene, seed and options match).
    const std::string scene_path = std::string(MHSLAM_SOURCE_DIR) + "/scenes/marker_wall_small.yaml";
    const std::string text = ReadFile(scene_path);
    synth::RenderSequenceOptions o;
    o.out_dir = std::string(MHSLAM_TEST_CACHE) + "/marker_wall_small_1spp";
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

// The corridor scene at 1 sample a pixel: all of it, or the first `end_s` seconds.
std::string Corridor(double end_s = 0.0) {
  const std::string scene_path = std::string(MHSLAM_SOURCE_DIR) + "/scenes/corridor_small.yaml";
  const std::string text = ReadFile(scene_path);
  synth::RenderSequenceOptions o;
  o.out_dir = std::string(MHSLAM_TEST_CACHE) + "/corridor_small_1spp" + (end_s > 0 ? "_cut" : "");
  o.spp = 1;
  if (end_s > 0) o.end_s = end_s;
  o.quiet = true;
  synth::RenderSequence(synth::ParseScene(text, scene_path), text, o);
  return o.out_dir;
}

struct CutResult {
  RunSummary summary;
  eval::AteResult se3, sim3;
  double path = 0.0;
};

CutResult RunCut(const std::string& seq, const std::string& out, bool markers) {
  RunOptions o;
  o.out_dir = out;
  o.quiet = true;
  o.use_markers = markers;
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
}

// Keypoints only, on the first 4 s (walking down the corridor): a two-view start.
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
  EXPECT_EQ(testing::RunCli("run " + seq_ + " -o " + out + " --mode fancy", nullptr, &err), 2);
  EXPECT_THAT(err, ::testing::HasSubstr("unknown mode 'fancy'"));
  EXPECT_EQ(testing::RunCli("run " + seq_ + " -o " + out + " --marker-size -1", nullptr, &err), 2);
  EXPECT_THAT(err, ::testing::HasSubstr("marker size"));
  EXPECT_EQ(testing::RunCli("run " + seq_ + " -o " + out + " --dictionary DICT_NOPE", nullptr, &err), 2);
  EXPECT_THAT(err, ::testing::HasSubstr("DICT_NOPE"));
}

}  // namespace
}  // namespace mhslam::slam
