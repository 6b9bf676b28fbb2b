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

// Ctrl-C in the middle of a render leaves no folder under the output's name: what is
// left is the temporary one (OUT.tmp.PID, no render.json), and the next render is whole.
TEST(CliRender, AnInterruptedRenderLeavesNoFolderThatLooksComplete) {
  TempDir tmp;
  const std::string scene = Quoted(mhslam::testing::SourcePath("scenes/marker_wall_small.yaml"));
  const std::string out = tmp.File("seq");
  const std::string cmd = "timeout -s INT 2 '" + mhslam::testing::CliBinary() + "' render " + scene + " -o " + Quoted(out) +
                          " --spp 1 -q >/dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 124);  // timeout's: interrupted, not finished within 2 s
  EXPECT_FALSE(std::filesystem::exists(out));
  int partial = 0;
  for (const auto& e : std::filesystem::directory_iterator(tmp.path())) {
    const std::string name = e.path().filename().string();
    if (name.rfind("seq", 0) != 0) continue;
    EXPECT_THAT(name, HasSubstr(".tmp."));
    EXPECT_FALSE(std::filesystem::exists(e.path() / "render.json"));
    ++partial;
  }
  EXPECT_EQ(partial, 1);
  std::string stdout_text, err;
  ASSERT_EQ(RunCli("render " + scene + " -o " + Quoted(out) + " --frames 3 --spp 1 -q", &stdout_text, &err), 0) << err;
  EXPECT_TRUE(std::filesystem::exists(out + "/render.json"));
}

// --start/--end/--fps/--seed pick the frames and the noise; impossible values are errors
// that name the flag, not silently the scene's defaults.
TEST(CliRender, FlagsPickTheFramesAndImpossibleValuesAreErrors) {
  TempDir tmp;
  const std::string scene = Quoted(mhslam::testing::SourcePath("scenes/marker_wall_small.yaml"));
  const std::string out = tmp.File("seq");
  std::string stdout_text, err;
  ASSERT_EQ(RunCli("render " + scene + " -o " + Quoted(out) + " --start 1 --end 1.2 --fps 10 --seed 7 --spp 1 -q", &stdout_text, &err), 0)
      << err;
  const Trajectory gt = ReadTrajectory(out + "/groundtruth.txt");
  ASSERT_EQ(gt.size(), 3u);  // 1.0, 1.1, 1.2 s
  EXPECT_NEAR(gt.stamps[0], 1700000001.0, 1e-6);
  EXPECT_NEAR(gt.stamps[2] - gt.stamps[0], 0.2, 1e-6);
  nlohmann::json render;
  std::ifstream(out + "/render.json") >> render;
  EXPECT_EQ(render.value("seed", -1), 7);
  // the rolling shutter's rows (20 ms readout): the first, centre and last rows' truth
  const Trajectory rows = ReadTrajectory(out + "/groundtruth_rows.txt");
  ASSERT_EQ(rows.size(), 9u);
  for (size_t f = 0; f < 3; ++f) {
    EXPECT_NEAR(rows.stamps[3 * f] - gt.stamps[f], -0.01, 1e-6);  // a stamp of 1.7e9 s is good to ~1e-7 s
    EXPECT_NEAR(rows.stamps[3 * f + 1], gt.stamps[f], 1e-6);
    EXPECT_NEAR(rows.stamps[3 * f + 2] - gt.stamps[f], 0.01, 1e-6);
    EXPECT_NEAR((rows.positions[3 * f + 1] - gt.positions[f]).norm(), 0.0, 1e-6);
    EXPECT_GT((rows.positions[3 * f + 2] - rows.positions[3 * f]).norm(), 1e-4);  // it moves
  }
  for (const char* flags : {"--fps 0", "--frames 0", "--spp 0", "--spp 65", "--seed -5", "--start -1", "--png-level 12"}) {
    SCOPED_TRACE(flags);
    const std::string flag = std::string(flags).substr(0, std::string(flags).find(' '));
    EXPECT_EQ(RunCli("render " + scene + " -o " + Quoted(tmp.File("bad")) + " " + flags + " -q", &stdout_text, &err), 2);
    EXPECT_THAT(err, HasSubstr(flag));
    EXPECT_FALSE(std::filesystem::exists(tmp.File("bad")));
  }
  EXPECT_EQ(RunCli("render " + scene + " -o " + Quoted(tmp.File("bad")) + " --start 1 --end 0.5 -q", &stdout_text, &err), 2);
  EXPECT_THAT(err, HasSubstr("--start/--end"));
}

}  // namespace
}  // namespace mhslam
