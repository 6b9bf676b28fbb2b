// End-to-end checks of the `mhslam eval` command line: figures, outputs, exit status.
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
