// The regression suite: profiles, job lists, the merge of job outputs into tables and
// gates (on job outputs with known figures), and end to end on small scenes: the
// suite run directly and as an emitted job list merged afterwards give the same table,
// and disabling the room factor trips seq04's gate.
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "suite/process.h"
#include "suite/profile.h"
#include "suite/suite.h"
#include "testing.h"

namespace mhslam::suite {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::RunCli;
using testing::TempDir;
using Json = nlohmann::json;

std::string SceneFile(const std::string& name) { return mhslam::testing::SourcePath("scenes/" + name + ".yaml"); }

// A profile with two scenes (the small ones) and gates on each kind of figure.
std::string TwoSceneProfile() {
  return "profile: test\n"
         "seeds: 2\n"
         "variants:\n"
         "  baseline: {run: [--mode, baseline]}\n"
         "  semantic: {run: [--mode, semantic]}\n"
         "  walls: {run: [--mode, semantic, --no-rooms], about: walls only}\n"
         "default_variants: [baseline, semantic]\n"
         "scenes:\n"
         "  - name: wall\n"
         "    scene: " + SceneFile("marker_wall_small") + "\n"
         "    fps: 10\n"
         "    end: 8\n"
         "    gates:\n"
         "      baseline: {ate_rmse_m: 0.2, tracked_min: 0.9}\n"
         "      semantic: {vs_baseline: -0.1, wall_angle_median_deg: 1.0}\n"
         "  - name: corridor\n"
         "    scene: " + SceneFile("corridor_small") + "\n"
         "    variants: [baseline, semantic, walls]\n"
         "    gates:\n"
         "      semantic: {vs_baseline: 0.02, room_recall_min: 1.0}\n"
         "overall_gates:\n"
         "  semantic: {vs_baseline: -0.05}\n";
}

TEST(SuiteProfile, ParsesScenesVariantsAndGates) {
  TempDir tmp;
  const Profile p = ParseProfile(TwoSceneProfile(), tmp.File("test.yaml"));
  EXPECT_EQ(p.name, "test");
  EXPECT_EQ(p.seeds, 2);
  ASSERT_EQ(p.variants.size(), 3u);
  EXPECT_EQ(p.variants[2].run_args, (std::vector<std::string>{"--mode", "semantic", "--no-rooms"}));
  ASSERT_EQ(p.scenes.size(), 2u);
  EXPECT_EQ(p.scenes[0].variants, (std::vector<std::string>{"baseline", "semantic"}));
  EXPECT_EQ(*p.scenes[0].fps, 10.0);
  EXPECT_EQ(*p.scenes[0].end_s, 8.0);
  EXPECT_FALSE(p.scenes[1].fps);
  EXPECT_EQ(p.scenes[1].variants.size(), 3u);
  ASSERT_EQ(p.scenes[0].gates.at("semantic").size(), 2u);
  EXPECT_EQ(p.scenes[0].gates.at("semantic")[0].figure, "vs_baseline");
  EXPECT_EQ(p.scenes[0].gates.at("semantic")[0].bound, -0.1);
}

TEST(SuiteProfile, TheShippedProfilesParse) {
  for (const char* name : {"ci", "full"}) {
    const Profile p = ReadProfile(ResolveProfilePath(name, mhslam::testing::SourceDir()));
    EXPECT_EQ(p.name, name);
    // the six paper-analog scenes are in both
    for (const char* s : {"seq01", "seq02", "seq03", "seq04", "seq05", "seq06"}) EXPECT_TRUE(p.FindScene(s)) << name << " " << s;
  }
}

void ExpectProfileError(const std::string& text, const std::string& what, int line) {
  try {
    ParseProfile(text, "/tmp/p.yaml");
    ADD_FAILURE() << "no error for " << what;
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(what));
    EXPECT_EQ(e.file(), "/tmp/p.yaml");
    EXPECT_EQ(e.line(), line) << e.what();
  }
}

TEST(SuiteProfile, BadProfilesNameTheLineAndKey) {
  const std::string head = "profile: t\nvariants:\n  baseline: {run: [--mode, baseline]}\nscenes:\n";
  const std::string scene = "  - name: w\n    scene: " + SceneFile("marker_wall_small") + "\n";
  ExpectProfileError(head + scene + "    fsp: 10\n", "unknown key (did you mean 'fps'?)", 7);
  ExpectProfileError(head + scene + "    variants: [baseline, semantc]\n", "'semantc' is not a variant", 7);
  ExpectProfileError(head + scene + "    gates: {baseline: {ate_rmse: 0.1}}\n", "did you mean 'ate_rmse_m'", 7);
  ExpectProfileError(head + scene + "    gates: {baseline: {ate_rmse_m: fast}}\n", "expected a number", 7);
  ExpectProfileError(head + scene + "    fps: -1\n", "expected a frame rate > 0", 7);
  ExpectProfileError(head + "  - name: w\n    scene: /nonexistent/x.yaml\n", "no scene file /nonexistent/x.yaml", 6);
  ExpectProfileError(head + scene + scene, "'w' is listed twice", 7);
  ExpectProfileError("profile: t\nvariants:\n  baseline: {run: [--mode, baseline, -o, x]}\nscenes: []\n",
                     "'-o' is the suite's to set", 3);
  ExpectProfileError("profile: t\nvariants:\n  baseline: {run: [--mode, baseline]}\nscenes: [\n", "not valid YAML", 5);
  ExpectProfileError(head + scene + "overall_gates: {semantic: {vs_baseline: 0}}\n", "overall_gates.semantic: not a variant of the profile", 7);
}

TEST(SuiteJobs, ListsEveryVariantOfEverySeedAndFilters) {
  TempDir tmp;
  const Profile p = ParseProfile(TwoSceneProfile(), tmp.File("test.yaml"));
  SuiteOptions o;
  o.out_dir = tmp.File("out");
  std::vector<Job> jobs = ListJobs(p, o);
  ASSERT_EQ(jobs.size(), 2u * 2 + 2u * 3);
  EXPECT_EQ(jobs[0].Label(), "wall baseline s1");
  EXPECT_EQ(jobs[3].Label(), "wall semantic s2");
  EXPECT_EQ(jobs[9].Label(), "corridor walls s2");
  o.scenes = {"corridor"};
  o.variants = {"walls"};
  o.seeds = 1;
  jobs = ListJobs(p, o);
  ASSERT_EQ(jobs.size(), 1u);
  EXPECT_EQ(jobs[0].Label(), "corridor walls s1");
  // A job's command names everything it needs (absolute paths): it runs anywhere.
  o.extra_run_args["walls"] = {"--features", "1000"};
  const std::string cmd = ShellCommand(JobCommand(jobs[0], p, o));
  EXPECT_THAT(cmd, HasSubstr(" suite job --profile " + fs::absolute(tmp.File("test.yaml")).lexically_normal().string()));
  EXPECT_THAT(cmd, HasSubstr("--scene corridor --variant walls --seed 1"));
  EXPECT_THAT(cmd, HasSubstr("--variant-flags 'walls=--features 1000'"));
  // --every-scene: the variant also on the scene that does not list it, and its
  // command says so (the job checks the variant against the scene otherwise)
  o.scenes.clear();
  o.extra_run_args.clear();
  o.every_scene = true;
  jobs = ListJobs(p, o);
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[0].Label(), "wall walls s1");
  EXPECT_EQ(jobs[1].Label(), "corridor walls s1");
  EXPECT_THAT(ShellCommand(JobCommand(jobs[0], p, o)), HasSubstr(" --every-scene"));
  o.variants.clear();
  EXPECT_EQ(ListJobs(p, o).size(), 2u * 3);  // every variant on both scenes
  o.every_scene = false;
  o.scenes = {"nowhere"};
  EXPECT_THROW(ListJobs(p, o), InputError);
  o.scenes.clear();
  o.extra_run_args["semantics"] = {"--no-rooms"};
  EXPECT_THROW(ListJobs(p, o), InputError);
}

// A finished job's outputs, with the figures given.
struct FakeRun {
  std::string scene, variant;
  int seed = 1;
  double rmse = 0.1, tracked = 1.0;
  std::optional<double> wall_angle, room_recall;
  std::optional<std::pair<double, double>> scale;  // 5th and 95th percentiles of eval's scale_per_m
  bool failed = false;
  // the frames tracked (of 24, 0.1 s apart) and their position errors; empty: all 24 at `rmse`
  std::vector<std::pair<int, double>> poses;
};

// A zigzag walk in the x-z plane, a frame every 0.1 s; an estimate frame i off by err
// along y, in the sign pattern + - - + (no net shift or turn, so the SE(3) alignment over
// any run of whole groups of four leaves every error at err).
std::string LineTum(const std::vector<std::pair<int, double>>& poses) {
  std::string s;
  for (const auto& [i, err] : poses) {
    const double sign = (i % 4 == 0 || i % 4 == 3) ? 1.0 : -1.0;
    char line[128];
    std::snprintf(line, sizeof(line), "%.3f %.3f %.6f %.3f 0 0 0 1\n", 0.1 * i, 0.5 * i, sign * err, 0.3 * (i % 2));
    s += line;
  }
  return s;
}

FakeRun Fake(const std::string& scene, const std::string& variant, int seed, double rmse, double tracked = 1.0,
             std::optional<double> wall_angle = std::nullopt, std::optional<double> room_recall = std::nullopt,
             bool failed = false) {
  FakeRun r;
  r.scene = scene, r.variant = variant, r.seed = seed, r.rmse = rmse, r.tracked = tracked;
  r.wall_angle = wall_angle, r.room_recall = room_recall, r.failed = failed;
  return r;
}

void WriteFakeRun(const std::string& dir, const FakeRun& r) {
  const fs::path run = fs::path(dir) / "runs" / r.scene / ("s" + std::to_string(r.seed)) / r.variant;
  fs::create_directories(run);
  Json job = {{"scene", r.scene}, {"variant", r.variant}, {"seed", r.seed}, {"status", r.failed ? "failed" : "ok"}};
  if (r.failed) job["error"] = "run exited with status 1";
  WriteFileAtomic((run / "job.json").string(), job.dump());
  if (r.failed) return;
  std::vector<std::pair<int, double>> truth, poses = r.poses;
  for (int i = 0; i < 24; ++i) truth.emplace_back(i, 0.0);
  if (poses.empty()) {
    for (int i = 0; i < 24; ++i) poses.emplace_back(i, r.rmse);
  }
  WriteFileAtomic((run.parent_path() / "groundtruth.txt").string(), LineTum(truth));
  WriteFileAtomic((run / "trajectory.txt").string(), LineTum(poses));
  Json m = {{"sequence", r.scene}, {"mode", r.variant}, {"tracked_ratio", r.tracked}, {"path_length_m", 10.0}};
  m["ate"] = {{"se3", {{"rmse", r.rmse}, {"std", r.rmse / 2}}}, {"se3_percent_of_path", 10.0 * r.rmse}};
  m["walls"] = {{"map", r.wall_angle ? 2 : 0}, {"truth", nullptr}, {"lidar", nullptr}};
  if (r.wall_angle) {
    m["walls"]["truth"] = {{"median_angle_deg", *r.wall_angle}, {"median_offset_m", 0.01}, {"precision", 1.0},
                           {"recall", 1.0}, {"reference_walls", 2}, {"matched", Json::array({1, 2})}};
  }
  m["rooms"] = {{"map", r.room_recall ? 1 : 0}, {"truth", nullptr}, {"lidar", nullptr}};
  if (r.room_recall) {
    m["rooms"]["truth"] = {{"recall", *r.room_recall}, {"precision", 1.0}, {"median_centre_m", 0.02},
                           {"reference_rooms", 1}, {"matched", Json::array({1})}};
  }
  if (r.scale) m["scale_per_m"] = {{"p5", r.scale->first}, {"p95", r.scale->second}, {"median", 1.0}};
  WriteFileAtomic((run / "metrics.json").string(), m.dump());
}

TEST(SuiteMerge, GatesAreMeansOverSeedsAndNameEveryFigureThatCrossedItsBound) {
  TempDir tmp;
  const Profile p = ParseProfile(TwoSceneProfile(), tmp.File("test.yaml"));
  const std::string dir = tmp.File("a");
  // wall: baseline 0.10/0.14 (mean 0.12), semantic 0.09/0.11 (mean 0.10: -16.7 %, passes -10 %)
  WriteFakeRun(dir, Fake("wall", "baseline", 1, 0.10, 0.95));
  WriteFakeRun(dir, Fake("wall", "baseline", 2, 0.14, 0.93));
  WriteFakeRun(dir, Fake("wall", "semantic", 1, 0.09, 1.0, 0.5));
  WriteFakeRun(dir, Fake("wall", "semantic", 2, 0.11, 1.0, 1.6));  // mean angle 1.05 > 1.0: fails
  // corridor: baseline 0.2, semantic 0.21 (+5 % > +2 %: fails), room recall 0.5 < 1
  WriteFakeRun(dir, Fake("corridor", "baseline", 1, 0.2));
  WriteFakeRun(dir, Fake("corridor", "semantic", 1, 0.21, 1.0, 0.8, 0.5));
  WriteFakeRun(dir, Fake("corridor", "walls", 1, 0.19, 1.0, 0.8));
  MergeOptions mo;
  mo.plots = false;
  mo.quiet = true;
  const MergeOutcome outcome = MergeSuite({dir}, tmp.File("out"), &p, mo);
  EXPECT_EQ(outcome.runs, 7u);
  EXPECT_EQ(outcome.failed, 0u);
  EXPECT_FALSE(outcome.Passed());
  ASSERT_EQ(outcome.gate_failures.size(), 4u) << ::testing::PrintToString(outcome.gate_failures);
  EXPECT_THAT(outcome.gate_failures[0], HasSubstr("wall semantic wall_angle_median_deg = 1.05 deg > 1.00 deg"));
  EXPECT_THAT(outcome.gate_failures[1], HasSubstr("corridor semantic vs_baseline = +5.0 % > +2.0 %"));
  EXPECT_THAT(outcome.gate_failures[2], HasSubstr("corridor semantic room_recall_min = 50.0 % < 100.0 %"));
  // over both scenes: mean RMSE 0.155 against the baseline's 0.16, -3.1 %, not the -5 % asked
  EXPECT_THAT(outcome.gate_failures[3], HasSubstr("mean of 2 scenes semantic vs_baseline = -3.1 % > -5.0 %"));

  const Json summary = Json::parse(ReadFile(tmp.File("out/summary.json")));
  EXPECT_FALSE(summary["passed"].get<bool>());
  bool found = false;
  for (const Json& c : summary["cells"]) {
    if (c["scene"] == "wall" && c["variant"] == "baseline") {
      found = true;
      EXPECT_NEAR(c["figures"]["ate_rmse_m"]["mean"].get<double>(), 0.12, 1e-12);
      EXPECT_NEAR(c["figures"]["ate_rmse_m"]["std"].get<double>(), std::sqrt(0.0008), 1e-12);
    }
  }
  EXPECT_TRUE(found);
  // Table II: mean ± std over the seeds, the better mode in bold; the ablation against the baseline.
  const std::string ate = ReadFile(tmp.File("out/ate.md"));
  EXPECT_THAT(ate, HasSubstr("| wall | 0.120 ± 0.028 | 0.060 | **0.100 ± 0.014** | 0.050 |"));
  EXPECT_THAT(ReadFile(tmp.File("out/ablation.md")), HasSubstr("| corridor | 0.200 | 0.210 | +5.0 % (100 %) | 0.190 | -5.0 % (100 %) |"));
  // and seed by seed, where a scene has more than one: both seeds better, by 10 and 21 %
  EXPECT_THAT(ReadFile(tmp.File("out/ablation.md")), HasSubstr("| wall | semantic | s1 -10.0 %, s2 -21.4 % | 2 of 2 | -15.7 % |"));
  for (const Json& c : summary["cells"]) {
    if (c["scene"] != "wall" || c["variant"] != "semantic") continue;
    const Json& per_seed = c["figures"]["vs_baseline"]["per_seed"];
    ASSERT_EQ(per_seed.size(), 2u);
    EXPECT_EQ(per_seed[1]["seed"].get<int>(), 2);
    EXPECT_NEAR(per_seed[1]["change"].get<double>(), 0.11 / 0.14 - 1.0, 1e-9);
  }
  EXPECT_THAT(ReadFile(tmp.File("out/gates.md")), HasSubstr("| wall | baseline | tracked_min | 94.0 % | ≥ 90.0 % | pass |"));
  EXPECT_THAT(ReadFile(tmp.File("out/index.md")), HasSubstr("Gates: 4 of 7 failed."));
  // what was run, beside the profile's description of what it asks for
  EXPECT_THAT(ReadFile(tmp.File("out/index.md")), HasSubstr("7 runs (seeds 1-2; variants baseline, semantic, walls)."));
}

// A map that shrank somewhere fails its scale gate even where its ATE passes; one run
// without the figure (an older metrics.json) is "not measured", never a pass.
TEST(SuiteMerge, ScaleGatesBoundTheMapsScaleAlongThePath) {
  TempDir tmp;
  const std::string profile = "profile: test\n"
                              "variants:\n"
                              "  baseline: {run: [--mode, baseline]}\n"
                              "default_variants: [baseline]\n"
                              "scenes:\n"
                              "  - name: wall\n"
                              "    scene: " + SceneFile("marker_wall_small") + "\n"
                              "    gates:\n"
                              "      baseline: {ate_rmse_m: 0.2, scale_p5_min: 0.8, scale_p95_max: 1.2}\n"
                              "  - name: corridor\n"
                              "    scene: " + SceneFile("corridor_small") + "\n"
                              "    gates:\n"
                              "      baseline: {scale_p5_min: 0.8}\n"
                              "  - name: room\n"
                              "    scene: " + SceneFile("corridor_small") + "\n"
                              "    gates:\n"
                              "      baseline: {scale_p95_max: 1.2}\n";
  const Profile p = ParseProfile(profile, tmp.File("test.yaml"));
  const std::string dir = tmp.File("a");
  FakeRun shrank = Fake("wall", "baseline", 1, 0.1);
  shrank.scale = std::make_pair(0.3, 1.05);
  WriteFakeRun(dir, shrank);
  FakeRun metric = Fake("corridor", "baseline", 1, 0.1);
  metric.scale = std::make_pair(0.95, 1.04);
  WriteFakeRun(dir, metric);
  WriteFakeRun(dir, Fake("room", "baseline", 1, 0.1));  // no scale_per_m
  MergeOptions mo;
  mo.plots = false;
  mo.quiet = true;
  const MergeOutcome outcome = MergeSuite({dir}, tmp.File("out"), &p, mo);
  ASSERT_EQ(outcome.gate_failures.size(), 2u) << ::testing::PrintToString(outcome.gate_failures);
  EXPECT_THAT(outcome.gate_failures[0], HasSubstr("wall baseline scale_p5_min = 0.300 < 0.800"));
  EXPECT_THAT(outcome.gate_failures[1], HasSubstr("room baseline scale_p95_max: not measured"));
  const Json summary = Json::parse(ReadFile(tmp.File("out/summary.json")));
  bool found = false;
  for (const Json& r : summary["runs"]) {
    if (r["scene"] != "corridor") continue;
    found = true;
    EXPECT_NEAR(r["figures"]["scale_p5_min"].get<double>(), 0.95, 1e-12);
    EXPECT_NEAR(r["figures"]["scale_median"].get<double>(), 1.0, 1e-12);
  }
  EXPECT_TRUE(found);
}

TEST(SuiteMerge, ModesAreComparedOverTheFramesBothTracked) {
  TempDir tmp;
  const Profile p = ParseProfile(TwoSceneProfile(), tmp.File("test.yaml"));
  const std::string dir = tmp.File("a");
  // wall: the baseline tracks all 24 frames, 2 cm off on the first 12 and 30 cm on the
  // rest; the semantic run is lost after frame 11 and 1 cm off before. Their own RMSEs
  // (0.150 against 0.010) would call the semantic run 93 % better; over the 12 frames
  // both tracked it is 50 % better.
  FakeRun base = Fake("wall", "baseline", 1, 0.150), sem = Fake("wall", "semantic", 1, 0.010, 0.5, 0.5);
  for (int i = 0; i < 24; ++i) base.poses.emplace_back(i, i < 12 ? 0.02 : 0.30);
  for (int i = 0; i < 12; ++i) sem.poses.emplace_back(i, 0.01);
  WriteFakeRun(dir, base);
  WriteFakeRun(dir, sem);
  // corridor: the semantic run tracks frames 4..23 at 5 cm, the baseline 0..15 at 4 cm:
  // over frames 4..15, +25 %.
  FakeRun cb = Fake("corridor", "baseline", 1, 0.04), cs = Fake("corridor", "semantic", 1, 0.05, 0.8, 0.8, 1.0);
  for (int i = 0; i < 16; ++i) cb.poses.emplace_back(i, 0.04);
  for (int i = 4; i < 24; ++i) cs.poses.emplace_back(i, 0.05);
  WriteFakeRun(dir, cb);
  WriteFakeRun(dir, cs);
  MergeOptions mo;
  mo.plots = false;
  mo.quiet = true;
  const MergeOutcome outcome = MergeSuite({dir}, tmp.File("out"), &p, mo);
  const std::string ablation = ReadFile(tmp.File("out/ablation.md"));
  EXPECT_THAT(ablation, HasSubstr("| wall | 0.150 | 0.010 | -50.0 % (100 %) |"));
  EXPECT_THAT(ablation, HasSubstr("| corridor | 0.040 | 0.050 | +25.0 % (60 %) |"));
  EXPECT_THAT(::testing::PrintToString(outcome.gate_failures), HasSubstr("corridor semantic vs_baseline = +25.0 % > +2.0 %"));
  // over both scenes: (0.01 + 0.05) against (0.02 + 0.04), each over its common frames
  EXPECT_THAT(::testing::PrintToString(outcome.gate_failures), HasSubstr("mean of 2 scenes semantic vs_baseline = +0.0 % > -5.0 %"));
  const Json summary = Json::parse(ReadFile(tmp.File("out/summary.json")));
  for (const Json& c : summary["cells"]) {
    if (c["scene"] == "corridor" && c["variant"] == "semantic") {
      EXPECT_NEAR(c["figures"]["vs_baseline"]["common_share"].get<double>(), 0.6, 1e-12);
      EXPECT_NEAR(c["figures"]["vs_baseline"]["baseline_rmse_common_m"].get<double>(), 0.04, 1e-9);
    }
  }
}

TEST(SuiteMerge, FailedAndMissingRunsFailTheirGatesAndPiecesMergeAcrossFolders) {
  TempDir tmp;
  const Profile p = ParseProfile(TwoSceneProfile(), tmp.File("test.yaml"));
  SuiteOptions o;
  o.out_dir = tmp.File("a");
  o.scenes = {"wall"};
  o.seeds = 1;
  WriteSuiteJson(p, o, ListJobs(p, o));  // asks for wall baseline s1 and wall semantic s1
  WriteFakeRun(tmp.File("a"), Fake("wall", "baseline", 1, 0.10, 0.95));
  MergeOptions mo;
  mo.plots = false;
  mo.quiet = true;
  MergeOutcome outcome = MergeSuite({tmp.File("a")}, tmp.File("out"), nullptr, mo);  // the profile of suite.json
  EXPECT_EQ(outcome.missing, 1u);
  EXPECT_FALSE(outcome.Passed());
  ASSERT_EQ(outcome.gate_failures.size(), 3u);
  EXPECT_THAT(outcome.gate_failures[0], HasSubstr("wall semantic vs_baseline: not measured (no run)"));
  EXPECT_THAT(outcome.gate_failures[2], HasSubstr("mean of 1 scenes semantic vs_baseline: not measured (wall semantic: no run)"));

  // The semantic run from another machine, failed: its gates fail, naming why.
  WriteFakeRun(tmp.File("b"), Fake("wall", "semantic", 1, 0, 0, std::nullopt, std::nullopt, true));
  outcome = MergeSuite({tmp.File("a"), tmp.File("b")}, tmp.File("out"), nullptr, mo);
  EXPECT_EQ(outcome.missing, 0u);
  EXPECT_EQ(outcome.failed, 1u);
  EXPECT_THAT(outcome.gate_failures[0], HasSubstr("not measured (seed 1 failed: run exited with status 1)"));

  // ... re-run and fine: all gates pass.
  fs::remove_all(tmp.File("b"));
  WriteFakeRun(tmp.File("b"), Fake("wall", "semantic", 1, 0.08, 1.0, 0.5));
  outcome = MergeSuite({tmp.File("a"), tmp.File("b")}, tmp.File("out"), nullptr, mo);
  EXPECT_TRUE(outcome.Passed()) << ::testing::PrintToString(outcome.gate_failures);

  // The same job in two folders is an error naming both.
  WriteFakeRun(tmp.File("c"), Fake("wall", "semantic", 1, 0.08, 1.0, 0.5));
  try {
    MergeSuite({tmp.File("a"), tmp.File("b"), tmp.File("c")}, tmp.File("out"), nullptr, mo);
    ADD_FAILURE() << "no error for a job merged twice";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("is also in"));
  }
  // A folder without suite.json needs the profile.
  EXPECT_THROW(MergeSuite({tmp.File("b")}, tmp.File("out"), nullptr, mo), InputError);
}

std::string Quoted(const std::string& s) { return ShellQuote(s); }

// A tiny profile: the small wall scene, 8 s at 10 frames/s, both modes.
std::string TinyProfile(const std::string& gate) {
  return "profile: tiny\nvariants:\n  baseline: {run: [--mode, baseline]}\n  semantic: {run: [--mode, semantic]}\n"
         "scenes:\n  - name: wall\n    scene: " + SceneFile("marker_wall_small") + "\n    fps: 10\n    end: 8\n"
         "    gates:\n      baseline: {" + gate + "}\n";
}

// The commit a suite's index names is "with local changes" only for changes to the
// code: not for the suite's own output folder inside the tree (results/full is tracked,
// and a suite writing there changes its suite.json as it starts), nor for a folder it
// merges from; a folder outside the tree is no pathspec at all.
TEST(SuiteMerge, LocalChangesAreThoseOutsideTheSuitesOwnFolders) {
  const TempDir tmp;
  const std::string repo = tmp.File("repo");
  fs::create_directories(repo + "/results/full");
  fs::create_directories(repo + "/runs");
  std::ofstream(repo + "/code.cpp") << "int main() {}\n";
  std::ofstream(repo + "/results/full/suite.json") << "{}\n";
  std::ofstream(repo + "/runs/job.json") << "{}\n";
  const std::string git = "git -C '" + repo + "' -c user.name=t -c user.email=t@t ";
  ASSERT_EQ(std::system((git + "init -q && " + git + "add -A && " + git + "commit -q -m x").c_str()), 0);
  const std::string out = repo + "/results/full", runs = repo + "/runs", outside = tmp.File("elsewhere");
  fs::create_directories(outside);
  EXPECT_FALSE(SourceDirty(repo, {runs}, out));
  std::ofstream(out + "/suite.json") << "{\"jobs\": []}\n";
  std::ofstream(runs + "/job.json") << "{\"status\": \"ok\"}\n";
  EXPECT_FALSE(SourceDirty(repo, {runs}, out));
  EXPECT_FALSE(SourceDirty(repo, {runs, outside}, out));
  EXPECT_TRUE(SourceDirty(repo, {outside}, out)) << "the runs folder was not merged from: a change";
  std::ofstream(repo + "/code.cpp") << "int main() { return 1; }\n";
  EXPECT_TRUE(SourceDirty(repo, {runs}, out));
  EXPECT_TRUE(SourceDirty(repo, {outside}, outside));
  EXPECT_FALSE(SourceDirty(tmp.File("elsewhere"), {outside}, outside)) << "not a git tree";
}

TEST(SuiteEndToEnd, DirectRunAndEmittedJobsMergedGiveTheSameTable) {
  TempDir tmp;
  const std::string profile = tmp.Write("tiny.yaml", TinyProfile("tracked_min: 0.5, ate_rmse_m: 1.0"));
  std::string out, err;
  ASSERT_EQ(RunCli("suite --profile " + Quoted(profile) + " -o " + Quoted(tmp.File("direct")) + " --jobs 2 --no-plots",
                   &out, &err), 0) << err;
  EXPECT_THAT(err, HasSubstr("all gates passed"));
  for (const char* f : {"ate.md", "ate.csv", "ate.tex", "walls.md", "gates.md", "summary.json", "index.md"}) {
    EXPECT_TRUE(fs::is_regular_file(tmp.File(std::string("direct/") + f))) << f;
  }
  // The job list, run by a shell (as GNU parallel or a Slurm array would), then merged.
  ASSERT_EQ(RunCli("suite --profile " + Quoted(profile) + " -o " + Quoted(tmp.File("emitted")) + " --emit-jobs " +
                   Quoted(tmp.File("jobs.txt")) + " --cache " + Quoted(tmp.File("direct/sequences")), &out, &err), 0) << err;
  const std::string jobs = ReadFile(tmp.File("jobs.txt"));
  EXPECT_EQ(std::count(jobs.begin(), jobs.end(), '\n'), 2);
  ASSERT_EQ(std::system(("bash -e " + Quoted(tmp.File("jobs.txt")) + " > /dev/null 2>&1").c_str()), 0);
  ASSERT_EQ(RunCli("suite --merge " + Quoted(tmp.File("emitted")) + " -o " + Quoted(tmp.File("merged")) + " --no-plots -q",
                   &out, &err), 0) << err;
  EXPECT_EQ(ReadFile(tmp.File("merged/ate.csv")), ReadFile(tmp.File("direct/ate.csv")));
  // --resume keeps finished jobs.
  ASSERT_EQ(RunCli("suite --profile " + Quoted(profile) + " -o " + Quoted(tmp.File("direct")) + " --resume --no-plots",
                   &out, &err), 0) << err;
  EXPECT_THAT(err, HasSubstr("0 to run, 2 kept from before"));

  // A bound the run cannot meet: exit status 3, the figure named.
  const std::string strict = tmp.Write("strict.yaml", TinyProfile("ate_rmse_m: 0.0001"));
  EXPECT_EQ(RunCli("suite --merge " + Quoted(tmp.File("direct")) + " --profile " + Quoted(strict) + " -o " +
                   Quoted(tmp.File("strict")) + " --no-plots -q", &out, &err), 3);
  EXPECT_THAT(err, HasSubstr("suite: gate failed: wall baseline ate_rmse_m = "));
}

// The deliberately worsened factor: seq04 of the ci profile with the room layer off.
TEST(SuiteEndToEnd, DisablingTheRoomFactorTripsTheSeq04Gate) {
  TempDir tmp;
  std::string out, err;
  const std::string cache = mhslam::testing::TestCacheDir() + "/suite_sequences";
  const int rc = RunCli("suite --profile ci --scenes seq04 --variants baseline semantic --variant-flags semantic=--no-rooms -o " +
                            Quoted(tmp.File("worse")) + " --cache " + Quoted(cache) + " --jobs 2 --no-plots -q",
                        &out, &err);
  EXPECT_EQ(rc, 3) << err;
  EXPECT_THAT(err, HasSubstr("suite: gate failed: seq04 semantic room_recall_min: not measured"));
  EXPECT_THAT(err, HasSubstr("suite: gate failed: seq04 semantic room_centre_median_m: not measured"));
  EXPECT_THAT(err, ::testing::Not(HasSubstr("seq04 baseline")));
  // The ATE that goes with it is not asserted: on this single-seed 15 fps cut the room
  // layer's effect on seq04 is within the run-to-run chaos of where tracking is lost
  // (without rooms +69 % against the baseline on the machine that wrote this test, +4 %
  // on another; with them -7 % and +28 %). The full profile's 3-seed means carry it.
}

}  // namespace
}  // namespace mhslam::suite
