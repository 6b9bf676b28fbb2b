#include "core/trajectory_io.h"

#include <cstring>
#include <filesystem>

#include "core/error.h"
#include "tests/testing.h"

namespace mhslam {
namespace {

using ::testing::HasSubstr;
using testing::MakeTrajectory;
using testing::TempDir;

// Expects ParseTrajectory to throw an InputError whose message names `line` and
// contains `what`.
void ExpectParseError(const std::string& text, TrajectoryFormat format, int line, const std::string& what,
                      DuplicateStamps duplicates = DuplicateStamps::kKeepFirst) {
  TrajectoryReadOptions options;
  options.format = format;
  options.duplicates = duplicates;
  try {
    ParseTrajectory(text, "traj.txt", options);
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "traj.txt");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(what));
    if (line > 0) {
      EXPECT_THAT(e.what(), HasSubstr("traj.txt:" + std::to_string(line) + ":"));
    }
  }
}

bool BitEqual(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

TEST(TrajectoryIo, TumRoundTripIsBitExact) {
  const Trajectory traj = MakeTrajectory(500, 1311868164.363181);
  TempDir tmp;
  WriteTrajectory(tmp.File("t.txt"), traj, TrajectoryFormat::kTum);
  const Trajectory back = ReadTrajectory(tmp.File("t.txt"));
  ASSERT_EQ(back.size(), traj.size());
  for (size_t i = 0; i < traj.size(); ++i) {
    ASSERT_TRUE(BitEqual(back.stamps[i], traj.stamps[i]));
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(BitEqual(back.positions[i][k], traj.positions[i][k]));
    // quaternions are re-normalised on read: equal to the last bit or two
    EXPECT_NEAR(back.orientations[i].angularDistance(traj.orientations[i]), 0.0, 1e-12);
  }
}

TEST(TrajectoryIo, TumReadsCommentsBlankLinesAndNormalisesQuaternions) {
  const std::string text =
      "# timestamp tx ty tz qx qy qz qw\n\n"
      "1.5 1 2 3 0 0 0 2\r\n"
      "   \n"
      "2.5\t4 5 6 0 0 1 1\n";
  const Trajectory traj = ParseTrajectory(text, "traj.txt");
  ASSERT_EQ(traj.size(), 2u);
  EXPECT_DOUBLE_EQ(traj.stamps[1], 2.5);
  EXPECT_EQ(traj.positions[1], Eigen::Vector3d(4, 5, 6));
  EXPECT_NEAR(traj.orientations[0].w(), 1.0, 1e-15);
  // (qx qy qz qw) = (0 0 1 1): 90 degrees about z
  EXPECT_NEAR(traj.orientations[1].angularDistance(
                  Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()))),
              0.0, 1e-12);
}

TEST(TrajectoryIo, EurocNanosecondsAndWxyzOrder) {
  const std::string text =
      "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z [],v_x\n"
      "1403636579758555392,4.688,-1.786,0.783,0.7071067811865476,0,0,0.7071067811865476,0.1\n"
      "1403636579763555584,4.689,-1.786,0.783,1,0,0,0,0.1\n";
  const Trajectory traj = ParseTrajectory(text, "data.csv");
  ASSERT_EQ(traj.size(), 2u);
  EXPECT_DOUBLE_EQ(traj.stamps[0], 1403636579758555392.0 / 1e9);
  EXPECT_NEAR(traj.orientations[0].z(), std::sqrt(0.5), 1e-15);  // w x y z: z component
  EXPECT_NEAR(traj.orientations[0].w(), std::sqrt(0.5), 1e-15);
  // header without '#', and EuRoC detected from content
  const Trajectory t2 = ParseTrajectory("timestamp,x,y,z,qw,qx,qy,qz\n1403636579758555392,1,2,3,1,0,0,0\n", "gt.txt");
  EXPECT_EQ(t2.size(), 1u);
  // write + read back
  TempDir tmp;
  WriteTrajectory(tmp.File("out.csv"), traj, TrajectoryFormat::kEuroc);
  const Trajectory back = ReadTrajectory(tmp.File("out.csv"));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_NEAR(back.stamps[1], traj.stamps[1], 1e-9);
  EXPECT_EQ(back.positions[1], traj.positions[1]);
}

TEST(TrajectoryIo, KittiRoundTripAndDetection) {
  Trajectory traj = MakeTrajectory(50);
  traj.stamps.clear();
  TempDir tmp;
  WriteTrajectory(tmp.File("kitti.txt"), traj, TrajectoryFormat::kKitti);
  const Trajectory back = ReadTrajectory(tmp.File("kitti.txt"));
  ASSERT_EQ(back.size(), 50u);
  EXPECT_FALSE(back.has_stamps());
  for (size_t i = 0; i < 50; ++i) {
    EXPECT_THAT(back.pose(i), testing::IsNearPose(traj.pose(i), 1e-12));
  }
}

TEST(TrajectoryIo, DetectsFormats) {
  EXPECT_EQ(DetectTrajectoryFormat("1 0 0 0 0 0 0 1\n", "a.txt"), TrajectoryFormat::kTum);
  EXPECT_EQ(DetectTrajectoryFormat("1 0 0 0 0 1 0 0 0 0 1 0\n", "a.txt"), TrajectoryFormat::kKitti);
  EXPECT_EQ(DetectTrajectoryFormat("anything", "a.csv"), TrajectoryFormat::kEuroc);
  EXPECT_EQ(DetectTrajectoryFormat("1403636579758555392,1,2,3,1,0,0,0\n", "a.txt"), TrajectoryFormat::kEuroc);
  // comma-separated TUM (float stamps) stays TUM
  EXPECT_EQ(DetectTrajectoryFormat("1.5,0,0,0,0,0,0,1\n", "a.txt"), TrajectoryFormat::kTum);
  EXPECT_THROW(DetectTrajectoryFormat("1 2 3\n", "a.txt"), InputError);
  EXPECT_THROW(DetectTrajectoryFormat("# only a comment\n", "a.txt"), InputError);
}

TEST(TrajectoryIo, BadInputNamesFileLineAndExpectation) {
  const auto tum = TrajectoryFormat::kTum;
  ExpectParseError("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n", tum, 2, "expected 8 values");
  ExpectParseError("1 0 0 0 0 0 0 1\n# c\n2 0 0 x 0 0 0 1\n", tum, 3, "value 4 'x' is not a number");
  ExpectParseError("1 0 0 nan 0 0 0 1\n", tum, 1, "is not finite");
  ExpectParseError("1 0 0 0 0 0 0 inf\n", tum, 1, "is not finite");
  ExpectParseError("1 0 0 0 0 0 0 1e999\n", tum, 1, "out of the range");
  ExpectParseError("1 0 0 0 0 0 0 0\n", tum, 1, "zero norm");
  ExpectParseError("2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", tum, 2, "is before the previous one");
  ExpectParseError("1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", tum, 2, "repeats the previous one",
                   DuplicateStamps::kError);
  ExpectParseError("", tum, 0, "no poses found");
  ExpectParseError("# header only\n", TrajectoryFormat::kAuto, 0, "no poses found");
  ExpectParseError("1 0 0 5 0 1 0 0 0 0 1 0\n2 0 0 0 0 1 0\n", TrajectoryFormat::kKitti, 2, "expected 12 values");
  ExpectParseError("2 0 0 0 0 1 0 0 0 0 1 0\n", TrajectoryFormat::kKitti, 1, "not a rotation");
  ExpectParseError("1403636579.5,1,2,3,1,0,0,0\n", TrajectoryFormat::kEuroc, 1, "integer number of nanoseconds");
  ExpectParseError("1403636579758555392,1,2,3,1,0,0\n", TrajectoryFormat::kEuroc, 1, "expected at least 8 values");
}

TEST(TrajectoryIo, RepeatedStampKeepsFirstPoseWithWarning) {
  std::vector<std::string> warnings;
  const Trajectory traj =
      ParseTrajectory("1 0 0 0 0 0 0 1\n1 5 5 5 0 0 0 1\n2 0 0 0 0 0 0 1\n", "traj.txt", {}, &warnings);
  ASSERT_EQ(traj.size(), 2u);
  EXPECT_EQ(traj.positions[0], Eigen::Vector3d::Zero());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_THAT(warnings[0], HasSubstr("traj.txt:2:"));
}

TEST(TrajectoryIo, StreamedFileAcrossChunksKeepsLineNumbers) {
  // ReadTrajectory streams through a 1 MiB buffer: lines cut at chunk boundaries must
  // parse, and an error far into the file must name its true line.
  const Trajectory traj = MakeTrajectory(40000);
  std::string text = "# a header\n# of two lines\n" + FormatTum(traj);
  TempDir tmp;
  const Trajectory back = ReadTrajectory(tmp.Write("big.txt", text));
  ASSERT_EQ(back.size(), traj.size());
  EXPECT_EQ(back.positions.back(), traj.positions.back());
  // break line 35002 (pose 35000)
  size_t pos = 0;
  for (int line = 1; line < 35002; ++line) pos = text.find('\n', pos) + 1;
  text.insert(text.find(' ', pos), " extra");
  try {
    ReadTrajectory(tmp.Write("bad.txt", text));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 35002) << e.what();
    EXPECT_THAT(e.what(), HasSubstr("found 9"));
  }
}

TEST(TrajectoryIo, MissingFileIsAnInputError) {
  try {
    ReadTrajectory("/nonexistent/dir/traj.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/dir/traj.txt"));
    EXPECT_THAT(e.what(), HasSubstr("cannot open"));
  }
}

TEST(TrajectoryIo, WriteIsAtomicAndLeavesNoTemporary) {
  TempDir tmp;
  const Trajectory traj = MakeTrajectory(10);
  WriteTrajectory(tmp.File("t.txt"), traj, TrajectoryFormat::kTum);
  size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(tmp.path())) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1u);
  EXPECT_THROW(WriteTrajectory(tmp.File("no/such/dir/t.txt"), traj, TrajectoryFormat::kTum), InputError);
}

}  // namespace
}  // namespace mhslam
