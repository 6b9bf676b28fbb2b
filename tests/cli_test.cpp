// End-to-end checks of the `mhslam eval` command line: figures, outputs, exit status.
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/trajectory_io.h"
#include "tests/testing.h"

namespace mhslam {
namespace {

using ::testing::HasSubstr;
using testing::RunCli;
using testing::TempDir;
using testing::TestdataPath;

std::string Quoted(const std::string& s) { return "'" + s + "'"; }

TEST(Cli, AteOnFr2DeskWritesJsonCsvAndAligned) {
  if (!testing::RequireTestdata("trajectories/fr2_desk_ORB.txt")) return;
  TempDir tmp;
  std::string out, err;
  const int rc = RunCli("eval ate " + Quoted(TestdataPath("trajectories/fr2_desk_groundtruth.txt")) + " " +
                            Quoted(TestdataPath("trajectories/fr2_desk_ORB.txt")) + " --json " +
                            Quoted(tmp.File("ate.json")) + " --csv " + Quoted(tmp.File("ate.csv")) +
                            " --save-aligned " + Quoted(tmp.File("aligned.txt")),
                        &out, &err);
  ASSERT_EQ(rc, 0) << err;
  EXPECT_THAT(out, HasSubstr("pairs\t2174"));
  EXPECT_THAT(out, HasSubstr("rmse\t0.008119"));
  EXPECT_THAT(err, HasSubstr("repeats"));  // the duplicated ground-truth stamp is reported
  std::ifstream json_in(tmp.File("ate.json"));
  const nlohmann::json j = nlohmann::json::parse(json_in);
  EXPECT_EQ(j["pairs"], 2174);
  EXPECT_NEAR(j["rmse"].get<double>(), 0.008119, 5e-7);
  EXPECT_EQ(j["alignment"], "se3");
  EXPECT_EQ(ReadTrajectory(tmp.File("aligned.txt")).size(), 2174u);
  std::ifstream csv_in(tmp.File("ate.csv"));
  std::string header, row;
  std::getline(csv_in, header);
  std::getline(csv_in, row);
  EXPECT_THAT(header, HasSubstr("rmse"));
  EXPECT_THAT(row, HasSubstr(",2174,"));
}

TEST(Cli, BagInfoOfARealBag) {
  if (!testing::RequireTestdata("bags/aruco_images.bag")) return;
  std::string out, err;
  ASSERT_EQ(RunCli("bag info " + Quoted(TestdataPath("bags/aruco_images.bag")), &out, &err), 0) << err;
  EXPECT_THAT(out, HasSubstr("/raspicam_node/image/compressed"));
  EXPECT_THAT(out, HasSubstr("sensor_msgs/CameraInfo"));
  EXPECT_THAT(out, HasSubstr("fx 1014.343"));
  TempDir tmp;
  EXPECT_EQ(RunCli("bag info " + Quoted(tmp.Write("x.bag", "nope")), &out, &err), 2);
  EXPECT_THAT(err, HasSubstr("x.bag"));
}

TEST(Cli, RpeRuns) {
  if (!testing::RequireTestdata("trajectories/fr2_desk_ORB.txt")) return;
  std::string out, err;
  const int rc = RunCli("eval rpe " + Quoted(TestdataPath("trajectories/fr2_desk_groundtruth.txt")) + " " +
                            Quoted(TestdataPath("trajectories/fr2_desk_ORB.txt")) + " --delta 1 --delta-unit m",
                        &out, &err);
  ASSERT_EQ(rc, 0) << err;
  EXPECT_THAT(out, HasSubstr("RPE w.r.t. translation part (m)"));
  EXPECT_THAT(out, HasSubstr("rotation angle in degrees"));
}

TEST(Cli, BadInputExitsWithStatus2AndNamesTheProblem) {
  TempDir tmp;
  const std::string good = tmp.Write("good.txt", "1 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n3 1 1 0 0 0 0 1\n4 0 1 1 0 0 0 1\n");
  struct Case {
    std::string args, expect;
  } cases[] = {
      {"eval ate " + Quoted(good) + " " + Quoted(tmp.Write("bad.txt", "1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n")),
       "bad.txt:2: expected 8 values"},
      {"eval ate " + Quoted(good) + " " + Quoted(tmp.Write("nan.txt", "1 0 0 nan 0 0 0 1\n")), "nan.txt:1:"},
      {"eval ate " + Quoted(good) + " " + Quoted(tmp.Write("unsorted.txt", "2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n")),
       "strictly increasing"},
      {"eval ate " + Quoted(good) + " " + Quoted(tmp.Write("empty.txt", "")), "no poses found"},
      {"eval ate " + Quoted(good) + " " + Quoted(tmp.File("missing.txt")), "cannot open"},
      {"eval ate " + Quoted(good) + " " + Quoted(tmp.Write("late.txt", "100 0 0 0 0 0 0 1\n")),
       "no matching timestamps"},
      {"eval ate " + Quoted(good) + " " + Quoted(tmp.Write("two.txt", "1 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n")),
       "needs at least 3 associated pose pairs"},
      {"eval ate " + Quoted(tmp.Write("k1.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n")) + " " +
           Quoted(tmp.Write("k2.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1 0 1 0 0 0 0 1 0\n")) + " --align none",
       "equally many poses"},
      {"eval ate " + Quoted(good) + " " + Quoted(good) + " --align banana", "--align"},
      {"eval ate " + Quoted(good), "EST"},
      {"eval rpe " + Quoted(good) + " " + Quoted(good) + " --delta 0", "--delta"},
  };
  for (const Case& c : cases) {
    std::string out, err;
    EXPECT_EQ(RunCli(c.args, &out, &err), 2) << c.args << "\n" << err;
    EXPECT_THAT(err, HasSubstr(c.expect)) << c.args;
  }
}

}  // namespace
}  // namespace mhslam

namespace mhslam {
namespace {

TEST(CliRender, WritesTheSequenceFolderAndReusesIt) {
  TempDir tmp;
  const std::string scene = mhslam::testing::SourcePath("scenes/marker_wall_small.yaml");
  const std::string out = tmp.File("seq");
  std::string stdout_text, err;
  ASSERT_EQ(RunCli("render " + Quoted(scene) + " -o " + Quoted(out) + " --frames 6 --spp 1 -q", &stdout_text, &err), 0) << err;
  for (const char* f : {"camera.yaml", "rooms.yaml", "images.txt", "groundtruth.txt", "gt_map.yaml", "lidar.pcd",
                        "render.json", "images/000000.png", "images/000005.png"}) {
    EXPECT_TRUE(std::filesystem::exists(out + "/" + f)) << f;
  }
  EXPECT_FALSE(std::filesystem::exists(out + "/images/000006.png"));
  const Trajectory gt = ReadTrajectory(out + "/groundtruth.txt");
  EXPECT_EQ(gt.size(), 6u);
  EXPECT_NEAR(gt.stamps[1] - gt.stamps[0], 1.0 / 30.0, 1e-6);
  EXPECT_NEAR(gt.stamps[0], 1700000000.0, 1e-6);  // the stamp epoch
  // no temporary folder is left behind
  size_t entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(tmp.path())) entries += e.path().filename() != "stdout" && e.path().filename() != "stderr";
  EXPECT_EQ(entries, 1u);
  // the LiDAR reference walls against the exact ones
  ASSERT_EQ(RunCli("eval reference-walls " + Quoted(out), &stdout_text, &err), 0) << err;
  EXPECT_THAT(stdout_text, HasSubstr("true walls"));
  EXPECT_THAT(stdout_text, HasSubstr("gallery/north"));
  // the same scene and flags again: reused
  ASSERT_EQ(RunCli("render " + Quoted(scene) + " -o " + Quoted(out) + " --frames 6 --spp 1 -q", &stdout_text, &err), 0);
  EXPECT_THAT(err, HasSubstr("up to date"));
  // the key names what drew the frames; a folder another renderer build drew (its key
  // differs) is drawn anew, not taken
  nlohmann::json render;
  std::ifstream(out + "/render.json") >> render;
  EXPECT_THAT(render.value("renderer_build", ""), ::testing::MatchesRegex("sources [0-9a-f]{16} embree 3\\..* opencv 4\\..*"));
  render["key"] = "0000000000000000";
  std::ofstream(out + "/render.json") << render.dump();
  ASSERT_EQ(RunCli("render " + Quoted(scene) + " -o " + Quoted(out) + " --frames 6 --spp 1 -q", &stdout_text, &err), 0);
  EXPECT_THAT(err, ::testing::Not(HasSubstr("up to date")));
  std::ifstream(out + "/render.json") >> render;
  EXPECT_NE(render.value("key", ""), "0000000000000000");
  // a bad scene: exit status 2, named
  const std::string bad = tmp.Write("bad.yaml", "name: x\nspaces: []\ntrajectory: {waypoints: [[0, 0]]}\n");
  EXPECT_EQ(RunCli("render " + Quoted(bad) + " -o " + Quoted(tmp.File("bad_out")), &stdout_text, &err), 2);
  EXPECT_THAT(err, HasSubstr("bad.yaml"));
}

}  // namespace
}  // namespace mhslam
