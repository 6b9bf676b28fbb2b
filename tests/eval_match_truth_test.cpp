// eval/match_truth.h: tracked matches checked against the scene's truth, on a wall of
// known geometry written by hand, and end to end on a rendered sequence the SLAM tracked.
#include "eval/match_truth.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <tuple>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "slam/run.h"
#include "slam/sequence.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"
#include "synth/sequence_writer.h"
#include "tests/testing.h"
#include "tests/testing_synth.h"

namespace mhslam::eval {
namespace {

using ::testing::HasSubstr;

// A wall at z = 4 m facing a camera that looks along +z and walks along +x.
std::optional<double> CastOnWall(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  if (!(d.z() > 1e-9)) return std::nullopt;
  return (4.0 - o.z()) / d.z();
}

Pose3 At(double x) {
  Pose3 T = Pose3::Identity();
  T.translation() = Eigen::Vector3d(x, 0.0, 0.0);
  return T;
}

Trajectory Walk() {
  Trajectory t;
  for (int i = 0; i <= 10; ++i) t.Append(100.0 + 0.1 * i, At(0.05 * i));  // 0.5 m/s
  return t;
}

Eigen::Vector2d Project(const CameraCalibration& c, const Pose3& T_w_c, const Eigen::Vector3d& X) {
  const Eigen::Vector3d p = T_w_c.inverse() * X;
  return {c.fx * p.x() / p.z() + c.cx, c.fy * p.y() / p.z() + c.cy};
}

std::string PoseText(const Pose3& T) {
  char buf[128];
  std::snprintf(buf, sizeof buf, " %.6f %.6f %.6f 0 0 0 1", T.translation().x(), T.translation().y(), T.translation().z());
  return buf;
}

// A frame at 100.5 s (x = 0.25 m) tracked on wall points first seen at 100.0 s (x = 0):
// `right` of them matched where they are, `wrong` 30 px off; the map, and the frame's
// pose with it, at `scale` of the truth.
std::string Matches(const CameraCalibration& c, int right, int wrong, double scale) {
  std::string text = "# mhslam tracked matches v1: test\nF 100.5" + PoseText(At(0.25 * scale)) + "\n";
  for (int k = 0; k < right + wrong; ++k) {
    const Eigen::Vector3d X(-1.0 + 0.1 * k, -0.5 + 0.04 * k, 4.0);
    Eigen::Vector2d px = Project(c, At(0.25), X);
    if (k >= right) px.x() += 30.0;
    const Eigen::Vector2d first = Project(c, At(0.0), X);
    char buf[256];
    std::snprintf(buf, sizeof buf, "M %.4f %.4f 0 %d %.6f %.6f %.6f 100.0 %.4f %.4f", px.x(), px.y(), k, scale * X.x(),
                  scale * X.y(), scale * X.z(), first.x(), first.y());
    text += buf + PoseText(At(0.0)) + "\n";
  }
  return text;
}

TEST(MatchTruth, TellsRightMatchesFromWrongOnesAndMeasuresTheMapsScale) {
  testing::TempDir tmp;
  const CameraCalibration calib;
  const std::string path = tmp.File("matches.txt");
  WriteFileAtomic(path, Matches(calib, 15, 5, 0.5));
  const MatchTruth t = CheckMatches(path, Walk(), calib, CastOnWall, {},
                                    [](const Eigen::Vector3d& p) { return p.x() < 0.0 ? "left" : "right"; });
  ASSERT_EQ(t.frames.size(), 1u);
  // the points at x < 0 (k < 10) are all matched right; 5 of the other 10 are 30 px off
  ASSERT_EQ(t.surfaces.size(), 2u);
  EXPECT_EQ(t.surfaces.at("left").cast, 10);
  EXPECT_EQ(t.surfaces.at("left").right, 10);
  EXPECT_EQ(t.surfaces.at("right").cast, 10);
  EXPECT_EQ(t.surfaces.at("right").right, 5);
  EXPECT_EQ(t.matches, 20);
  EXPECT_EQ(t.cast, 20);
  EXPECT_EQ(t.right, 15);
  EXPECT_NEAR(t.RightShare(), 0.75, 1e-12);
  // the map at half the truth's scale: every right point at half its depth
  EXPECT_NEAR(t.depth_ratio_median, 0.5, 1e-4);
  EXPECT_NEAR(t.depth_ratio_p10, 0.5, 1e-4);
  EXPECT_NEAR(t.frames[0].depth_true, 4.0, 1e-9);
  EXPECT_NEAR(t.frames[0].depth_est, 2.0, 1e-4);
  EXPECT_THAT(MatchTruthCsv(t), HasSubstr("100.500000,20,20,15,0.7500,"));
  // all first seen by the keyframe at 100 s, which made them at half their depth
  ASSERT_EQ(t.keyframes.size(), 1u);
  EXPECT_EQ(t.keyframes[0].stamp, 100.0);
  EXPECT_EQ(t.keyframes[0].points, 15);
  EXPECT_NEAR(t.keyframes[0].depth_ratio, 0.5, 1e-4);
  EXPECT_THAT(KeyFrameBirthCsv(t), HasSubstr("100.000000,15,0.5000"));

  // the same frame at the truth's scale, all matched where they are
  WriteFileAtomic(path, Matches(calib, 20, 0, 1.0));
  const MatchTruth u = CheckMatches(path, Walk(), calib, CastOnWall);
  EXPECT_EQ(u.right, 20);
  EXPECT_NEAR(u.depth_ratio_median, 1.0, 1e-4);
}

TEST(MatchTruth, AKeyFramesStepIsComparedWithTheTruths) {
  // two keyframes 0.2 s apart (0.1 m of walk along x); tracking had the second 0.05 m
  // along y of the first
  testing::TempDir tmp;
  const CameraCalibration calib;
  std::string text = "# mhslam tracked matches v1\nF 100.5" + PoseText(At(0.25)) + "\n";
  const Eigen::Vector3d A(-0.5, 0.2, 4.0), B(0.4, -0.3, 4.0);
  Pose3 second = Pose3::Identity();
  second.translation() = Eigen::Vector3d(0.0, 0.05, 0.0);
  for (const auto& [X, first_stamp, T_true, T_est] :
       {std::make_tuple(A, 100.0, At(0.0), At(0.0)), std::make_tuple(B, 100.2, At(0.1), second)}) {
    const Eigen::Vector2d px = Project(calib, At(0.25), X), first = Project(calib, T_true, X);
    char buf[256];
    std::snprintf(buf, sizeof buf, "M %.4f %.4f 0 1 %.6f %.6f %.6f %.1f %.4f %.4f", px.x(), px.y(), X.x(), X.y(), X.z(),
                  first_stamp, first.x(), first.y());
    text += buf + PoseText(T_est) + "\n";
  }
  WriteFileAtomic(tmp.File("m.txt"), text);
  const MatchTruth t = CheckMatches(tmp.File("m.txt"), Walk(), calib, CastOnWall);
  ASSERT_EQ(t.keyframes.size(), 2u);
  EXPECT_EQ(t.keyframes[0].step_true_m, 0.0);
  EXPECT_NEAR(t.keyframes[1].step_est_m, 0.05, 1e-6);
  EXPECT_NEAR(t.keyframes[1].step_true_m, 0.1, 1e-6);
  EXPECT_NEAR(t.keyframes[1].step_direction_deg, 90.0, 1e-3);
  EXPECT_THAT(KeyFrameBirthCsv(t), HasSubstr("100.200000,1,1.0000,0.0500,0.1000,90.0"));
}

TEST(MatchTruth, ARollingShutterRowIsCheckedAtItsOwnInstant) {
  // The camera walks down (+y) at 0.5 m/s and reads a row every 2.5 ms: a point's row
  // moves 76 px between the two views, so its two rows are read 0.19 s (9.5 cm of walk)
  // further apart than the two stamps, 14 px at the wall's 4 m.
  testing::TempDir tmp;
  CameraCalibration calib;
  calib.rolling_shutter_line_s = 0.0025;
  auto at = [](double y) {
    Pose3 T = Pose3::Identity();
    T.translation() = Eigen::Vector3d(0.0, y, 0.0);
    return T;
  };
  Trajectory walk;
  for (int i = 0; i <= 100; ++i) walk.Append(100.0 + 0.1 * i, at(0.05 * i));
  const double row_s = *calib.rolling_shutter_line_s;
  const Eigen::Vector3d X(0.3, 0.9, 4.0);
  // the row a point is seen in depends on where the camera is when that row is read
  auto project = [&](double stamp) {
    Eigen::Vector2d px(320, 240);
    for (int i = 0; i < 100; ++i) px = Project(calib, at(0.5 * (stamp - 100.0 + (px.y() - 239.5) * row_s)), X);
    return px;
  };
  const Eigen::Vector2d now = project(102.0), first = project(101.0);
  ASSERT_GT(first.y() - now.y(), 60.0);
  char buf[256];
  std::snprintf(buf, sizeof buf, "M %.4f %.4f 0 1 %.6f %.6f %.6f 101.0 %.4f %.4f", now.x(), now.y(), X.x(), X.y(), X.z(),
                first.x(), first.y());
  WriteFileAtomic(tmp.File("m.txt"), "# mhslam tracked matches v1\nF 102.0" + PoseText(at(1.0)) + "\n" + buf +
                                         PoseText(at(0.5)) + "\n");
  const MatchTruth t = CheckMatches(tmp.File("m.txt"), walk, calib, CastOnWall);
  EXPECT_EQ(t.right, 1);
  calib.rolling_shutter_line_s.reset();
  EXPECT_EQ(CheckMatches(tmp.File("m.txt"), walk, calib, CastOnWall).right, 0);
}

void ExpectError(const std::string& text, const std::string& what) {
  testing::TempDir tmp;
  WriteFileAtomic(tmp.File("m.txt"), text);
  try {
    CheckMatches(tmp.File("m.txt"), Walk(), CameraCalibration{}, CastOnWall);
    ADD_FAILURE() << "no error for: " << text;
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("m.txt")) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(what)) << e.what();
  }
}

TEST(MatchTruth, BadInputNamesTheFileLineAndWhatWasExpected) {
  const std::string h = "# mhslam tracked matches v1\n";
  ExpectError("", "expected the header");
  ExpectError("F 100.5 0 0 0 0 0 0 1\n", "expected the header");
  ExpectError(h + "F 100.5 0 0 0 0 0 1\n", ":2: expected 'F stamp tx ty tz qx qy qz qw'");
  ExpectError(h + "F 100.5 0 0 0 0 0 0 1 7\n", ":2: expected 'F stamp");
  ExpectError(h + "F 250.0 0 0 0 0 0 0 1\n", "outside the truth's");
  ExpectError(h + "M 1 2 0 3 0 0 4 100 1 2 0 0 0 0 0 0 1\n", ":2: a match line 'M ...' before any frame line");
  ExpectError(h + "F 100.5 0 0 0 0 0 0 1\nM 1 2 0 3 0 0 4 100 1 2 0 0 0 0 0 0\n", ":3: expected 'M u v octave");
  ExpectError(h + "X\n", ":2: expected a line starting with 'F'");
  ExpectError(h + "F 100.5 0 0 0 0 0 0 0\n", ":2: expected a unit quaternion");
  ExpectError(h + "F 100.5 0 0 0 0 0 0 1\nM 1 2 0 3 0 0 4 100 1 2 0 0 0 0 0 0 2\n", ":3: expected a unit quaternion");
  ExpectError(h + "F 100.5 0 0 0 0 0 0 1\nM 1 2 -1 3 0 0 4 100 1 2 0 0 0 0 0 0 1\n", ":3: expected a pyramid level");
  ExpectError(h + "F nan 0 0 0 0 0 0 1\n", ":2: expected 'F stamp");
}

TEST(MatchTruth, TheSlamsMatchesOnARenderedSequenceAreRightAndAtTheTruthsScale) {
  // the poster corridor (keypoints enough to track on), its first 10 s
  testing::TempDir tmp;
  const std::string scene_path = tmp.File("corridor.yaml");
  WriteFileAtomic(scene_path, testing::kRevisitCorridorScene);
  synth::RenderSequenceOptions ro;
  ro.out_dir = tmp.File("seq");
  ro.frames = 300;
  ro.spp = 1;
  ro.quiet = true;
  synth::RenderSequence(synth::LoadScene(scene_path), testing::kRevisitCorridorScene, ro);
  const std::string seq = ro.out_dir;
  slam::RunOptions o;
  o.out_dir = tmp.File("run");
  o.quiet = true;
  o.record_matches = true;
  auto source = slam::OpenSequenceFolder(seq);
  const slam::RunSummary s = slam::RunSlam(source.get(), o);
  ASSERT_GT(s.tracked, 250u);
  const synth::Scene scene = synth::LoadRenderedScene(seq);
  const synth::SceneGeometry geometry = synth::BuildGeometry(scene);
  const synth::Renderer renderer(scene, geometry);
  const SurfaceCast cast = [&renderer](const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) {
    return renderer.Cast(origin, dir, 100.0);
  };
  const MatchTruth t = CheckMatches(o.out_dir + "/matches.txt", ReadTrajectory(seq + "/groundtruth.txt"),
                                    source->calibration(), cast);
  EXPECT_GT(t.frames.size(), 100u);
  EXPECT_GT(t.matches, 10000);
  EXPECT_GT(t.RightShare(), 0.9);
  // the markers give the map its metric scale
  EXPECT_NEAR(t.depth_ratio_median, 1.0, 0.1);
  EXPECT_GE(t.keyframes.size(), 5u);

  // each match given its neighbour's first view: the wrong matches are told
  std::istringstream in(ReadFile(o.out_dir + "/matches.txt"));
  std::string line, swapped, previous_first;
  while (std::getline(in, line)) {
    if (line.rfind("M ", 0) == 0) {
      // the fields from first_stamp on (the 9th) are the first view's
      size_t at = 0;
      for (int k = 0; k < 8; ++k) at = line.find(' ', at + 1);
      const std::string first = line.substr(at);
      if (!previous_first.empty()) line = line.substr(0, at) + previous_first;
      previous_first = first;
    }
    swapped += line + "\n";
  }
  WriteFileAtomic(tmp.File("swapped.txt"), swapped);
  const MatchTruth w = CheckMatches(tmp.File("swapped.txt"), ReadTrajectory(seq + "/groundtruth.txt"),
                                    source->calibration(), cast);
  EXPECT_EQ(w.matches, t.matches);
  EXPECT_LT(w.RightShare(), 0.1);
}

TEST(MatchTruth, ARenderedSequencesSceneIsCheckedAgainstItsHash) {
  testing::TempDir tmp;
  const std::string seq = testing::RenderSmallSequence(tmp, 2);
  EXPECT_EQ(synth::LoadRenderedScene(seq).name, "marker_wall_small");
  // a scene file that changed since
  const std::string text = ReadFile(testing::SourcePath("scenes/marker_wall_small.yaml"));
  WriteFileAtomic(tmp.File("scene.yaml"), text + "\n# edited\n");
  std::string json = ReadFile(seq + "/render.json");
  const std::string key = "\"scene_file\": \"";
  const size_t a = json.find(key) + key.size();
  json.replace(a, json.find('"', a) - a, tmp.File("scene.yaml"));
  WriteFileAtomic(seq + "/render.json", json);
  try {
    synth::LoadRenderedScene(seq);
    ADD_FAILURE() << "no error for a changed scene file";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("scene.yaml"));
    EXPECT_THAT(e.what(), HasSubstr("changed since"));
  }
  EXPECT_THROW(synth::LoadRenderedScene(tmp.File("nowhere")), InputError);
}

}  // namespace
}  // namespace mhslam::eval
