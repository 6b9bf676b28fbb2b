// `mhslam eval SEQ OUT` on a run made from the exact truth with known perturbations:
// the trajectory and map moved by a known rigid transform (the alignment must take it
// out), one marker moved 2 cm, one wall turned 2 degrees and shifted 5 cm. The metrics
// must recover exactly those errors, against gt_map.yaml and against the walls PCL
// extracts from the rendered LiDAR cloud. Then Table II from two such runs.
#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "eval/gt_map.h"
#include "eval/run_metrics.h"
#include "eval/tables.h"
#include "synth/scene_io.h"
#include "synth/sequence_writer.h"
#include "tests/testing.h"

namespace mhslam::eval {
namespace {
namespace fs = std::filesystem;

std::string Vec(const Eigen::Vector3d& v) {
  char b[128];
  std::snprintf(b, sizeof(b), "[%.12g, %.12g, %.12g]", v.x(), v.y(), v.z());
  return b;
}

class EvalRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::string scene_path = mhslam::testing::SourcePath("scenes/corridor_small.yaml");
    const std::string text = ReadFile(scene_path);
    synth::RenderSequenceOptions o;
    o.out_dir = mhslam::testing::TestCacheDir() + "/corridor_small_eval_30";
    o.frames = 30;
    o.spp = 1;
    o.quiet = true;
    synth::RenderSequence(synth::ParseScene(text, scene_path), text, o);
    seq_ = new std::string(o.out_dir);
  }
  static void TearDownTestSuite() { delete seq_; }

  // A run folder holding the truth moved by A (and the perturbations), mode `mode`,
  // every pose's translation scaled by `stretch` about the first (an ATE to find).
  std::string MakeRun(const std::string& name, const std::string& mode, double stretch) {
    const std::string dir = tmp_.File(name);
    fs::create_directories(dir);
    const Trajectory gt = ReadTrajectory(*seq_ + "/groundtruth.txt");
    Trajectory est, kfs;
    for (size_t i = 0; i < gt.size(); ++i) {
      Pose3 T = gt.pose(i);
      T.translation() = gt.pose(0).translation() + stretch * (T.translation() - gt.pose(0).translation());
      est.Append(gt.stamps[i], A_ * T);
      if (i % 5 == 0) kfs.Append(gt.stamps[i], A_ * T);
    }
    WriteTrajectory(dir + "/trajectory.txt", est, TrajectoryFormat::kTum);
    WriteTrajectory(dir + "/keyframes.txt", kfs, TrajectoryFormat::kTum);
    WriteFileAtomic(dir + "/stats.json", "{\"mode\": \"" + mode + "\", \"complete\": true, \"totals\": {\"frames\": " +
                                             std::to_string(gt.size()) + ", \"tracked\": " + std::to_string(gt.size()) +
                                             "}}\n");
    const GtMap truth = ReadGtMap(*seq_ + "/gt_map.yaml");
    std::string map = "version: 1\nmarkers:\n";
    for (const GtMarker& m : truth.markers) {
      Pose3 T = A_ * m.T_w_m;
      if (m.id == 3) T.translation() += A_.linear() * Eigen::Vector3d(0.0, 0.0, 0.02);  // 2 cm off its wall
      const Eigen::Quaterniond q(T.linear());
      char b[256];
      std::snprintf(b, sizeof(b), "  - {id: %d, size: %.3f, T_w_m: {position: %s, quaternion_xyzw: [%.12g, %.12g, %.12g, %.12g]}}\n",
                    m.id, m.size, Vec(T.translation()).c_str(), q.x(), q.y(), q.z(), q.w());
      map += b;
    }
    map += "walls:\n";
    for (const WallPlane& w : GtWallPlanes(truth)) {
      if (w.id != "corridor/north" && w.id != "corridor/south") continue;
      Eigen::Vector3d n = w.normal, c = w.centre;
      if (w.id == "corridor/north") {  // turned 2 degrees about the vertical, shifted 5 cm along the normal
        n = Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()) * n;
        c += 0.05 * w.normal;
      }
      const Eigen::Vector3d na = A_.linear() * n, ca = A_ * c;
      std::string ids;
      for (int id : w.markers) ids += (ids.empty() ? "" : ", ") + std::to_string(id);
      char b[320];
      std::snprintf(b, sizeof(b), "  - {id: %s, plane: [%.12g, %.12g, %.12g, %.12g], centre: %s, markers: [%s]}\n",
                    w.id.c_str(), na.x(), na.y(), na.z(), -na.dot(ca), Vec(ca).c_str(), ids.c_str());
      map += b;
    }
    // the corridor's room: 4 cm off the centre line across the corridor and 1 m along
    // it (which does not count: the markers place a corridor's centre along it)
    for (const GtRoom& r : truth.rooms) {
      if (r.id != 1) continue;
      const Eigen::Vector3d off = r.centre + Eigen::Vector3d(1.0, 0.04, 0.0);
      map += "rooms:\n  - {id: 1, name: corridor, kind: two-wall, centre: " + Vec(A_ * off) + ", anchor: " +
             Vec(A_ * r.centre) + ", sides: [[corridor/north], [corridor/south]]}\n";
    }
    WriteFileAtomic(dir + "/map.yaml", map);
    return dir;
  }

  static std::string* seq_;
  testing::TempDir tmp_;
  const Pose3 A_ = [] {
    Pose3 A = Pose3::Identity();
    A.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 0.3, 1.0).normalized()).toRotationMatrix();
    A.translation() = Eigen::Vector3d(3.0, -2.0, 0.5);
    return A;
  }();
};
std::string* EvalRun::seq_ = nullptr;

TEST_F(EvalRun, RecoversTheKnownTrajectoryMarkerAndWallErrors) {
  const RunMetrics m = EvaluateRun(*seq_, MakeRun("exact", "semantic", 1.0));
  EXPECT_EQ(m.sequence, "corridor_small_eval_30");
  EXPECT_EQ(m.mode, "semantic");
  EXPECT_DOUBLE_EQ(m.tracked_ratio, 1.0);
  ASSERT_TRUE(m.ate_se3 && m.ate_sim3 && m.ate_keyframes_se3);
  EXPECT_LT(m.ate_se3->stats.rmse, 1e-6);  // the alignment takes the rigid motion out
  EXPECT_NEAR(m.ate_sim3->scale, 1.0, 1e-6);
  EXPECT_LT(m.ate_keyframes_se3->stats.rmse, 1e-6);

  // markers: the one moved 2 cm, the others exact
  ASSERT_EQ(m.markers.size(), m.gt_markers);
  for (const MarkerError& e : m.markers) {
    EXPECT_NEAR(e.position_m, e.id == 3 ? 0.02 : 0.0, 1e-5) << e.id;
    EXPECT_LT(e.angle_deg, 1e-3) << e.id;
  }

  // walls against the truth: both matched; the turned one 2 deg and 5 cm at its centre
  ASSERT_TRUE(m.walls_truth.has_value());
  ASSERT_EQ(m.walls_truth->matched.size(), 2u);
  for (const WallError& e : m.walls_truth->matched) {
    EXPECT_EQ(e.reference_id, e.estimate_id);
    const bool turned = e.reference_id == "corridor/north";
    EXPECT_NEAR(e.angle_deg, turned ? 2.0 : 0.0, 1e-4) << e.reference_id;
    EXPECT_NEAR(e.offset_m, turned ? 0.05 : 0.0, 1e-4) << e.reference_id;
    // rms over the 12 m wall: a 2 deg turn about the centre adds ~ L/sqrt(12) * tan(2 deg)
    if (turned) {
      EXPECT_GT(e.rms_m, 0.05);
    }
  }
  EXPECT_NEAR(*m.walls_truth->precision, 1.0, 1e-12);
  EXPECT_TRUE(m.walls_truth->by_markers);
  // every marker mapped: the four labelled walls reached, two of them written as walls
  EXPECT_EQ(m.walls_truth->reference_walls, 4u);
  EXPECT_EQ(m.walls_truth->reached_walls, 4u);
  EXPECT_NEAR(*m.walls_truth->recall, 0.5, 1e-12);

  // against the LiDAR reference: the same two walls found, within the extraction's error
  ASSERT_TRUE(m.walls_lidar.has_value());
  EXPECT_GE(m.walls_lidar->matched.size(), 2u);
  int found = 0;
  for (const WallError& e : m.walls_lidar->matched) {
    if (e.estimate_id == "corridor/south") {
      ++found;
      EXPECT_LT(e.angle_deg, 0.5);
      EXPECT_LT(e.offset_m, 0.03);
      EXPECT_LT(e.rms_m, 0.03);
    } else if (e.estimate_id == "corridor/north") {
      ++found;
      EXPECT_NEAR(e.angle_deg, 2.0, 0.5);
    }
  }
  EXPECT_EQ(found, 2);

  // the room: 4 cm across the corridor against the truth; against the LiDAR planes
  // matched to its walls (one of them turned 2 deg), about the same
  ASSERT_TRUE(m.rooms_truth.has_value());
  ASSERT_EQ(m.rooms_truth->matched.size(), 1u);
  EXPECT_NEAR(m.rooms_truth->matched[0].centre_m, 0.04, 1e-6);
  EXPECT_DOUBLE_EQ(*m.rooms_truth->precision, 1.0);
  // the corridor's two walls hold mapped markers: reached, and found
  ASSERT_TRUE(m.rooms_truth->reached_rooms.has_value());
  EXPECT_EQ(*m.rooms_truth->reached_rooms, 1u);
  EXPECT_DOUBLE_EQ(*m.rooms_truth->recall, 1.0);
  EXPECT_DOUBLE_EQ(*m.rooms_truth->recall_labelled, 1.0 / static_cast<double>(m.rooms_truth->reference_rooms));
  ASSERT_TRUE(m.rooms_lidar.has_value());
  ASSERT_EQ(m.rooms_lidar->matched.size(), 1u);
  EXPECT_NEAR(m.rooms_lidar->matched[0].centre_m, 0.04, 0.03);

  // metrics.json carries the same figures
  const auto j = nlohmann::json::parse(FormatRunMetricsJson(m));
  EXPECT_EQ(j["markers"]["mapped"], m.markers.size());
  EXPECT_EQ(j["walls"]["truth"]["matched"].size(), 2u);
  EXPECT_LT(j["ate"]["se3"]["rmse"].get<double>(), 1e-6);
}

TEST_F(EvalRun, TableTwoBoldsTheLowerRmsePerSequence) {
  const std::string a = MakeRun("base", "baseline", 1.1), b = MakeRun("sem", "semantic", 1.05);
  for (const std::string& d : {a, b}) {
    const RunMetrics m = EvaluateRun(*seq_, d);
    WriteFileAtomic(d + "/metrics.json", FormatRunMetricsJson(m));
    WriteTrajectory(d + "/trajectory_aligned.txt", m.aligned_trajectory, TrajectoryFormat::kTum);
  }
  // the plots of both runs (scripts/plot.py, Debian's matplotlib)
  const std::string plots = tmp_.File("plots");
  const std::string cmd = "/usr/bin/python3 " + mhslam::testing::SourcePath("scripts/plot.py") + " " + *seq_ + " " + a +
                          " " + b + " -o " + plots + " --dpi 80 > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  // the requested size (inches x dpi), and not blank
  for (const auto& [png, w, h] : std::vector<std::tuple<std::string, int, int>>{
           {"ate_over_time.png", 640, 280}, {"top_down.png", 800, 360}, {"rmse.png", -1, 256}}) {
    const cv::Mat img = cv::imread(plots + "/" + png, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(img.empty()) << png;
    if (w > 0) {
      EXPECT_EQ(img.cols, w) << png;
    }
    EXPECT_EQ(img.rows, h) << png;
    cv::Scalar mean, stddev;
    cv::meanStdDev(img, mean, stddev);
    EXPECT_GT(stddev[0], 10.0) << png << " is blank";
  }
  const RunRow ra = ReadRunRow(a), rb = ReadRunRow(b);
  ASSERT_TRUE(ra.rmse && rb.rmse);
  EXPECT_GT(*ra.rmse, *rb.rmse);  // 10 % stretched vs 5 %
  const std::string md = FormatAteTable({ra, rb}, TableFormat::kMarkdown);
  char bold[64];
  std::snprintf(bold, sizeof(bold), "**%.3f**", *rb.rmse);
  EXPECT_NE(md.find(bold), std::string::npos) << md;
  EXPECT_NE(md.find("UcoSLAM (baseline)"), std::string::npos);
  EXPECT_LT(md.find("UcoSLAM (baseline)"), md.find("Semantic"));  // baseline column first
  const std::string tex = FormatAteTable({rb, ra}, TableFormat::kLatex);
  EXPECT_NE(tex.find("\\textbf{"), std::string::npos);
  const std::string csv = FormatAteTable({ra, rb}, TableFormat::kCsv);
  EXPECT_NE(csv.find("corridor_small_eval_30,semantic,1,"), std::string::npos) << csv;
  // two seeds of one mode: mean +- std over the runs
  const std::string seeds = FormatAteTable({ra, ra, rb}, TableFormat::kMarkdown);
  EXPECT_NE(seeds.find(" ± "), std::string::npos) << seeds;
}

// The wall and room tables: the exact run's one turned (2 deg) and one shifted (5 cm)
// wall give median 1 deg and 2.5 cm; a baseline run (no walls) has no row.
TEST_F(EvalRun, WallAndRoomTablesShowTheKnownErrors) {
  const std::string sem = MakeRun("walls_sem", "semantic", 1.0), base = MakeRun("walls_base", "baseline", 1.0);
  const RunMetrics m = EvaluateRun(*seq_, sem);
  WriteFileAtomic(sem + "/metrics.json", FormatRunMetricsJson(m));
  RunMetrics b = EvaluateRun(*seq_, base);
  b.map_walls = 0, b.walls_truth.reset(), b.walls_lidar.reset(), b.map_rooms = 0, b.rooms_truth.reset(), b.rooms_lidar.reset();
  WriteFileAtomic(base + "/metrics.json", FormatRunMetricsJson(b));
  const std::vector<MapRow> rows = {ReadMapRow(base), ReadMapRow(sem)};
  const std::string walls = FormatWallTable(rows, TableFormat::kMarkdown);
  EXPECT_NE(walls.find("| corridor_small_eval_30 | semantic | 2 | 2 |"), std::string::npos) << walls;
  EXPECT_NE(walls.find("| 1.00 | 2.5 |"), std::string::npos) << walls;
  EXPECT_EQ(walls.find("baseline"), std::string::npos) << walls;
  const std::string rooms = FormatRoomTable(rows, TableFormat::kCsv);
  EXPECT_NE(rooms.find("corridor_small_eval_30,semantic,1,1,1,"), std::string::npos) << rooms;
  // the room is 4 cm off the centre line across the corridor
  EXPECT_NE(rooms.find(",4.0,"), std::string::npos) << rooms;
  EXPECT_NE(FormatWallTable(rows, TableFormat::kLatex).find("\\end{tabular}"), std::string::npos);
  std::string out, err;
  ASSERT_EQ(testing::RunCli("eval table --kind walls " + sem + " " + base, &out, &err), 0) << err;
  EXPECT_EQ(out, walls);
}

TEST_F(EvalRun, BadRoomsInTheMapAreNamed) {
  const std::string path = tmp_.File("bad_map.yaml");
  WriteFileAtomic(path, "version: 1\nrooms:\n  - {id: 1, kind: triangle, centre: [0, 0, 0], sides: [[0], [1]]}\n");
  try {
    ReadSlamMap(path);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad_map.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("two-wall or four-wall"), std::string::npos) << e.what();
  }
  WriteFileAtomic(path, "version: 1\nrooms:\n  - {id: 1, kind: four-wall, centre: [0, 0, 0], sides: [[0], [1]]}\n");
  EXPECT_THROW(ReadSlamMap(path), InputError);
}

// A real recording has no rendered sequence: its reference trajectory and cloud (a
// LiDAR SLAM's, say) come as files. The same references as files give the same figures.
TEST_F(EvalRun, RealRecordingReferencesGiveTheFiguresTheSequenceGives) {
  const std::string run = MakeRun("real", "semantic", 1.0);
  const RunMetrics from_seq = EvaluateRun(*seq_, run);
  const std::string ref = tmp_.Write("reference.txt", ReadFile(*seq_ + "/groundtruth.txt"));
  const std::string cloud = tmp_.Write("scan.pcd", ReadFile(*seq_ + "/lidar.pcd"));
  RunMetricsOptions o;
  o.reference_trajectory = ref;
  o.reference_cloud = cloud;
  const RunMetrics m = EvaluateRun("", run, o);
  EXPECT_EQ(m.sequence, "real");  // the run's folder, without a sequence
  ASSERT_TRUE(m.ate_se3 && from_seq.ate_se3);
  EXPECT_EQ(m.ate_se3->stats.rmse, from_seq.ate_se3->stats.rmse);
  EXPECT_FALSE(m.walls_truth);  // no gt_map.yaml: no exact truth
  ASSERT_TRUE(m.walls_lidar && from_seq.walls_lidar);
  EXPECT_EQ(m.walls_lidar->matched.size(), from_seq.walls_lidar->matched.size());
  EXPECT_EQ(*m.walls_lidar->median_angle_deg, *from_seq.walls_lidar->median_angle_deg);
  ASSERT_TRUE(m.rooms_lidar && from_seq.rooms_lidar);
  EXPECT_EQ(*m.rooms_lidar->median_centre_m, *from_seq.rooms_lidar->median_centre_m);
  // A reference at 10 Hz, its stamps half a camera frame (16.5 ms) off: paired only with
  // a wider window than the default 10 ms.
  Trajectory gt = ReadTrajectory(ref), slow;
  for (size_t i = 0; i < gt.size(); i += 3) slow.Append(gt.stamps[i] + 0.0165, gt.pose(i));
  WriteTrajectory(tmp_.File("slow.txt"), slow, TrajectoryFormat::kTum);
  o.reference_trajectory = tmp_.File("slow.txt");
  o.reference_cloud.clear();
  o.sequence_name = "slow";
  EXPECT_FALSE(EvaluateRun("", run, o).ate_se3);
  o.t_max_diff = 0.05;
  const RunMetrics wide = EvaluateRun("", run, o);
  EXPECT_EQ(wide.sequence, "slow");
  ASSERT_TRUE(wide.ate_se3);
  EXPECT_GE(wide.ate_se3->stats.count + 1, slow.size());
  EXPECT_LT(wide.ate_se3->stats.rmse, 0.02);  // the poses are the truth, 16.5 ms of motion off
  EXPECT_FALSE(wide.walls_lidar);  // no cloud given
  // Through the CLI: `eval OUT --reference-trajectory REF --reference-cloud CLOUD`.
  std::string out, err;
  ASSERT_EQ(testing::RunCli("eval " + run + " --reference-trajectory " + ref + " --reference-cloud " + cloud + " -q", &out, &err), 0) << err;
  EXPECT_EQ(ReadRunRow(run).rmse, from_seq.ate_se3->stats.rmse);
  EXPECT_EQ(testing::RunCli("eval " + run + " --reference-trajectory " + ref + " --reference-cloud " + tmp_.File("none.pcd"), &out, &err), 2);
  EXPECT_NE(err.find("none.pcd: missing: the reference cloud"), std::string::npos) << err;
}

TEST_F(EvalRun, MissingFilesAreNamed) {
  const std::string run = MakeRun("broken", "baseline", 1.0);
  fs::remove(run + "/stats.json");
  try {
    EvaluateRun(*seq_, run);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("stats.json"), std::string::npos) << e.what();
  }
  WriteFileAtomic(run + "/stats.json", "{\"mode\": 3}");
  EXPECT_THROW(EvaluateRun(*seq_, run), InputError);
  WriteFileAtomic(run + "/metrics.json", "{\"sequence\": \"x\"}");
  EXPECT_THROW(ReadRunRow(run), InputError);
}

}  // namespace
}  // namespace mhslam::eval
