#include "apps/eval_cli.h"

#include <algorithm>
#include <future>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/file_util.h"
#include "core/calibration.h"
#include "core/trajectory_io.h"
#include "eval/gt_map.h"
#include "eval/match_truth.h"
#include "eval/pose_error.h"
#include "eval/reference_walls.h"
#include "eval/wall_metrics.h"
#include "eval/report.h"
#include "eval/run_metrics.h"
#include "eval/tables.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"
#include "synth/sequence_writer.h"

namespace mhslam::apps {
namespace {

// Flags shared by `eval ate` and `eval rpe`.
struct CommonArgs {
  std::string ref_path, est_path;
  std::string ref_format = "auto", est_format = "auto";
  std::string associate = "nearest";
  double t_max_diff = -1.0;  // < 0: the method's default
  double t_offset = 0.0;
  std::string align;
  long n_to_align = -1;
  std::string json_path, csv_path;
  bool quiet = false;
  bool strict_stamps = false;
};

void AddCommonFlags(CLI::App* cmd, CommonArgs* a, const std::string& default_align) {
  a->align = default_align;
  const std::vector<std::string> formats = {"auto", "tum", "euroc", "kitti"};
  cmd->add_option("GT", a->ref_path, "reference (ground-truth) trajectory file")->required();
  cmd->add_option("EST", a->est_path, "estimated trajectory file")->required();
  cmd->add_option("--gt-format", a->ref_format, "format of GT")->check(CLI::IsMember(formats))->capture_default_str();
  cmd->add_option("--est-format", a->est_format, "format of EST")->check(CLI::IsMember(formats))->capture_default_str();
  cmd->add_option("--associate", a->associate,
                  "nearest: evo's nearest-stamp matching; one-to-one: the TUM tools' greedy matching")
      ->check(CLI::IsMember({"nearest", "one-to-one"}))
      ->capture_default_str();
  cmd->add_option("--t-max-diff", a->t_max_diff,
                  "max stamp difference in seconds (default 0.01 nearest, 0.02 one-to-one)");
  cmd->add_option("--t-offset", a->t_offset, "seconds added to EST's stamps")->capture_default_str();
  cmd->add_option("--align", a->align, "alignment of EST onto GT")
      ->check(CLI::IsMember({"none", "se3", "sim3", "scale", "origin"}))
      ->capture_default_str();
  cmd->add_option("--n-to-align", a->n_to_align, "align with the first N pairs only (default all)");
  cmd->add_option("--json", a->json_path, "write the result as JSON");
  cmd->add_option("--csv", a->csv_path, "write the result as CSV");
  cmd->add_flag("--quiet,-q", a->quiet, "do not print the table");
  cmd->add_flag("--strict-stamps", a->strict_stamps,
                "reject repeated stamps (default: keep the first pose of a repeated stamp, with a warning)");
}

eval::AssociationOptions AssociationFrom(const CommonArgs& a) {
  eval::AssociationOptions o;
  o.method = a.associate == "nearest" ? eval::AssociationMethod::kNearest : eval::AssociationMethod::kOneToOne;
  if (a.t_max_diff >= 0.0) o.t_max_diff = a.t_max_diff;
  o.t_offset = a.t_offset;
  return o;
}

struct Inputs {
  Trajectory ref, est;
};

Trajectory ReadInput(const std::string& path, const std::string& format, const CommonArgs& a) {
  TrajectoryReadOptions options;
  options.format = *ParseTrajectoryFormat(format);
  options.duplicates = a.strict_stamps ? DuplicateStamps::kError : DuplicateStamps::kKeepFirst;
  std::vector<std::string> warnings;
  Trajectory traj = ReadTrajectory(path, options, &warnings);
  static std::mutex stderr_mutex;  // the two inputs are read on two threads
  const std::lock_guard<std::mutex> lock(stderr_mutex);
  for (const std::string& w : warnings) std::cerr << "mhslam: warning: " << w << "\n";
  return traj;
}

// The two files are read and parsed concurrently (the machine has two cores).
Inputs ReadInputs(const CommonArgs& a) {
  auto ref = std::async(std::launch::async, [&a] { return ReadInput(a.ref_path, a.ref_format, a); });
  Trajectory est = ReadInput(a.est_path, a.est_format, a);
  return {ref.get(), std::move(est)};
}

void WriteOutputs(const CommonArgs& a, const std::string& text, const std::string& json, const std::string& csv) {
  if (!a.json_path.empty()) WriteFileAtomic(a.json_path, json);
  if (!a.csv_path.empty()) WriteFileAtomic(a.csv_path, csv);
  if (!a.quiet) std::cout << text << std::flush;
}

std::string PlanesJson(const std::vector<eval::ExtractedPlane>& planes, const std::string& cloud) {
  std::string out = "{\n  \"cloud\": \"" + cloud + "\",\n  \"planes\": [";
  for (size_t i = 0; i < planes.size(); ++i) {
    const eval::ExtractedPlane& p = planes[i];
    char buf[512];
    std::snprintf(buf, sizeof(buf),
                  "%s\n    {\"kind\": \"%s\", \"plane\": [%.9g, %.9g, %.9g, %.9g], \"centroid\": [%.6g, %.6g, %.6g], "
                  "\"inliers\": %zu, \"rms_m\": %.6g, \"axis\": [%.6g, %.6g, %.6g], \"extent\": [%.6g, %.6g, %.6g, %.6g]}",
                  i ? "," : "", eval::PlaneKindName(p.kind), p.normal.x(), p.normal.y(), p.normal.z(), p.d, p.centroid.x(),
                  p.centroid.y(), p.centroid.z(), p.inliers, p.rms, p.axis.x(), p.axis.y(), p.axis.z(), p.s_min, p.s_max,
                  p.z_min, p.z_max);
    out += buf;
  }
  return out + "\n  ]\n}\n";
}

}  // namespace

void AddEvalCommands(CLI::App& app) {
  CLI::App* eval_cmd = app.add_subcommand(
      "eval", "evaluate a run (eval SEQ OUT: trajectory and map -> OUT/metrics.json), or trajectories, tables, planes");
  eval_cmd->require_subcommand(0, 1);

  // --- eval SEQ OUT ---
  struct RunEvalArgs {
    std::string seq, run, json;
    eval::RunMetricsOptions options;
    bool quiet = false;
  };
  auto run_eval = std::make_shared<RunEvalArgs>();
  eval_cmd->add_option("SEQ", run_eval->seq, "sequence folder with groundtruth.txt (and gt_map.yaml, lidar.pcd)");
  eval_cmd->add_option("OUT", run_eval->run, "output folder of mhslam run");
  eval_cmd->add_option("--reference-trajectory", run_eval->options.reference_trajectory,
                       "real recordings: the reference trajectory (TUM, EuRoC, KITTI) instead of SEQ/groundtruth.txt; "
                       "then `eval OUT` alone will do");
  eval_cmd->add_option("--reference-cloud", run_eval->options.reference_cloud,
                       "real recordings: the reference point cloud (PCD/PLY, the reference trajectory's frame) instead of "
                       "SEQ/lidar.pcd");
  eval_cmd->add_option("--name", run_eval->options.sequence_name, "the sequence's name in the tables (default: SEQ's folder)");
  eval_cmd->add_option("--t-max-diff", run_eval->options.t_max_diff, "pose association, seconds")->capture_default_str();
  eval_cmd->add_option("--json", run_eval->json, "where metrics.json goes (default OUT/metrics.json)");
  eval_cmd->add_option("--rpe-delta", run_eval->options.rpe_delta_m, "RPE pair distance along the path, metres")
      ->capture_default_str();
  eval_cmd->add_flag("--quiet,-q", run_eval->quiet, "no printed summary");
  eval_cmd->callback([eval_cmd, run_eval] {
    if (!eval_cmd->get_subcommands().empty()) return;
    if (run_eval->run.empty() && !run_eval->seq.empty() && !run_eval->options.reference_trajectory.empty()) {
      std::swap(run_eval->seq, run_eval->run);  // `eval OUT --reference-trajectory REF`
    }
    if (run_eval->run.empty()) {
      throw InputError("eval: give SEQ OUT (a sequence folder and a run's output folder), OUT --reference-trajectory REF, "
                       "or a subcommand: ate, rpe, table, planes, reference-walls");
    }
    const eval::RunMetrics m = eval::EvaluateRun(run_eval->seq, run_eval->run, run_eval->options);
    const std::string json = run_eval->json.empty() ? run_eval->run + "/metrics.json" : run_eval->json;
    WriteFileAtomic(json, eval::FormatRunMetricsJson(m));
    if (m.aligned_trajectory.size() > 0) {
      WriteTrajectory(run_eval->run + "/trajectory_aligned.txt", m.aligned_trajectory, TrajectoryFormat::kTum);
    }
    if (!run_eval->quiet) std::cout << eval::FormatRunMetricsText(m) << "  -> " << json << "\n" << std::flush;
  });

  // --- eval table ---
  struct TableArgs {
    std::vector<std::string> runs;
    std::string format = "md", out, kind = "ate";
  };
  auto table = std::make_shared<TableArgs>();
  CLI::App* table_cmd = eval_cmd->add_subcommand(
      "table", "Table II (ATE RMSE/STD per sequence and mode), or the wall or room table, from metrics.json files");
  table_cmd->add_option("--kind", table->kind, "ate (Table II), walls or rooms")
      ->check(CLI::IsMember({"ate", "walls", "rooms"}))
      ->capture_default_str();
  table_cmd->add_option("RUN", table->runs, "metrics.json files or run folders holding one")->required();
  table_cmd->add_option("--format", table->format, "md, csv or tex")->check(CLI::IsMember({"md", "csv", "tex"}))->capture_default_str();
  table_cmd->add_option("-o,--output", table->out, "write the table here (default: print it)");
  table_cmd->callback([table] {
    const eval::TableFormat format = *eval::ParseTableFormat(table->format);
    std::string text;
    if (table->kind == "ate") {
      std::vector<eval::RunRow> rows;
      for (const std::string& r : table->runs) rows.push_back(eval::ReadRunRow(r));
      text = eval::FormatAteTable(rows, format);
    } else {
      std::vector<eval::MapRow> rows;
      for (const std::string& r : table->runs) rows.push_back(eval::ReadMapRow(r));
      text = table->kind == "walls" ? eval::FormatWallTable(rows, format) : eval::FormatRoomTable(rows, format);
    }
    if (table->out.empty()) {
      std::cout << text << std::flush;
    } else {
      WriteFileAtomic(table->out, text);
    }
  });

  // --- eval ate ---
  auto ate = std::make_shared<CommonArgs>();
  auto relation = std::make_shared<std::string>("trans_part");
  auto save_aligned = std::make_shared<std::string>();
  CLI::App* ate_cmd = eval_cmd->add_subcommand("ate", "absolute trajectory error (evo_ape)");
  AddCommonFlags(ate_cmd, ate.get(), "se3");
  ate_cmd->add_option("--pose-relation,-r", *relation, "error of a pose pair")
      ->check(CLI::IsMember({"trans_part", "angle_deg", "angle_rad", "rot_part", "full"}))
      ->capture_default_str();
  ate_cmd->add_option("--save-aligned", *save_aligned, "write the associated, aligned EST as TUM");
  ate_cmd->callback([ate, relation, save_aligned] {
    const Inputs in = ReadInputs(*ate);
    eval::AteReport report;
    report.ref_name = ate->ref_path;
    report.est_name = ate->est_path;
    report.options.association = AssociationFrom(*ate);
    report.options.alignment = *eval::ParseAlignmentMode(ate->align);
    report.options.n_to_align = ate->n_to_align;
    report.options.relation = *eval::ParsePoseRelation(*relation);
    report.options.keep_trajectories = !save_aligned->empty();
    const eval::AteResult result = eval::ComputeAte(in.ref, in.est, report.options, ate->ref_path, ate->est_path);
    report.result = &result;
    if (!save_aligned->empty()) {
      if (!result.est_aligned.has_stamps()) {
        throw InputError("--save-aligned writes TUM and needs stamps; " + ate->est_path + " has none");
      }
      WriteTrajectory(*save_aligned, result.est_aligned, TrajectoryFormat::kTum);
    }
    WriteOutputs(*ate, FormatAteText(report), FormatAteJson(report), FormatAteCsv(report));
  });

  // --- eval planes ---
  struct PlanesArgs {
    std::string cloud, json;
    eval::PlaneExtractionOptions options;
    bool quiet = false;
  };
  auto planes = std::make_shared<PlanesArgs>();
  CLI::App* planes_cmd = eval_cmd->add_subcommand("planes", "reference walls, floor and ceiling from a point cloud (PCD/PLY)");
  planes_cmd->add_option("CLOUD", planes->cloud, "point cloud, world frame, z up")->required();
  planes_cmd->add_option("--voxel", planes->options.voxel, "voxel filter leaf, metres")->capture_default_str();
  planes_cmd->add_option("--threshold", planes->options.distance_threshold, "RANSAC inlier distance, metres")
      ->capture_default_str();
  planes_cmd->add_option("--min-inliers", planes->options.min_inliers, "points a plane piece needs (after the voxel filter)")
      ->capture_default_str();
  planes_cmd->add_option("--cluster-tolerance", planes->options.cluster_tolerance, "gap splitting a plane into pieces, metres")
      ->capture_default_str();
  planes_cmd->add_option("--json", planes->json, "write the planes as JSON");
  planes_cmd->add_flag("--quiet,-q", planes->quiet, "do not print the table");
  planes_cmd->callback([planes] {
    const auto points = eval::ReadPointCloud(planes->cloud);
    const auto found = eval::ExtractPlanes(points, planes->options);
    if (!planes->json.empty()) WriteFileAtomic(planes->json, PlanesJson(found, planes->cloud));
    if (planes->quiet) return;
    std::printf("%zu points, %zu planes\n%-10s %8s %8s %8s %9s %8s %7s  %s\n", points.size(), found.size(), "kind", "nx",
                "ny", "nz", "d (m)", "inliers", "rms", "extent (m)");
    for (const auto& p : found) {
      std::printf("%-10s %8.4f %8.4f %8.4f %9.4f %8zu %7.4f  [%.2f, %.2f] x [%.2f, %.2f]\n", eval::PlaneKindName(p.kind),
                  p.normal.x(), p.normal.y(), p.normal.z(), p.d, p.inliers, p.rms, p.s_min, p.s_max, p.z_min, p.z_max);
    }
  });

  // --- eval matches ---
  struct MatchesArgs {
    std::string seq, out, scene, csv;
    eval::MatchTruthOptions options;
    bool quiet = false;
  };
  auto matches = std::make_shared<MatchesArgs>();
  CLI::App* matches_cmd = eval_cmd->add_subcommand(
      "matches", "tracked matches of a run made with --record-matches, checked against the rendered scene's truth");
  matches_cmd->add_option("SEQ", matches->seq, "rendered sequence folder")->required();
  matches_cmd->add_option("OUT", matches->out, "output folder of mhslam run --record-matches (its matches.txt)")->required();
  matches_cmd->add_option("--scene", matches->scene, "the scene file (default: render.json's, checked against its hash)");
  matches_cmd->add_option("--csv", matches->csv, "per-frame table (default OUT/match_truth.csv)");
  matches_cmd->add_option("--right-px", matches->options.right_px,
                          "a match is right within this many pixels of the truth at its pyramid level")
      ->capture_default_str();
  matches_cmd->add_option("--octave-scale", matches->options.octave_scale, "the pyramid's scale step")->capture_default_str();
  matches_cmd->add_flag("--quiet,-q", matches->quiet, "no printed summary");
  matches_cmd->callback([matches] {
    const MatchesArgs& a = *matches;
    const synth::Scene scene = a.scene.empty() ? synth::LoadRenderedScene(a.seq) : synth::LoadScene(a.scene);
    const synth::SceneGeometry geometry = synth::BuildGeometry(scene);
    const synth::Renderer renderer(scene, geometry);
    const CameraCalibration calib = ReadCalibration(a.seq + "/camera.yaml");
    const Trajectory truth = ReadTrajectory(a.seq + "/groundtruth.txt");
    const eval::MatchTruth t = eval::CheckMatches(
        a.out + "/matches.txt", truth, calib,
        [&renderer](const Eigen::Vector3d& o, const Eigen::Vector3d& d) { return renderer.Cast(o, d, 100.0); }, a.options,
        [&scene, &geometry](const Eigen::Vector3d& p) { return synth::SurfaceAt(scene, geometry, p); });
    WriteFileAtomic(a.csv.empty() ? a.out + "/match_truth.csv" : a.csv, eval::MatchTruthCsv(t));
    WriteFileAtomic(a.out + "/match_truth_keyframes.csv", eval::KeyFrameBirthCsv(t));
    if (a.quiet) return;
    std::printf("%zu frames, %ld matches (%ld cast): %.1f %% right (within %.1f px at their level of where the truth puts "
                "the map point's first view)\n",
                t.frames.size(), t.matches, t.cast, 100.0 * t.RightShare(), a.options.right_px);
    std::printf("map point depth / true depth over those: median %.3f, 10-90 %% %.3f-%.3f\n", t.depth_ratio_median,
                t.depth_ratio_p10, t.depth_ratio_p90);
    // by surface, the most matched first
    std::vector<std::pair<std::string, eval::SurfaceTally>> by(t.surfaces.begin(), t.surfaces.end());
    std::sort(by.begin(), by.end(), [](const auto& x, const auto& y) { return x.second.cast > y.second.cast; });
    std::printf("right by the surface the map point is on:");
    for (const auto& [name, tally] : by) {
      std::printf(" %s %.1f %% of %ld;", name.empty() ? "(other)" : name.c_str(),
                  100.0 * static_cast<double>(tally.right) / static_cast<double>(std::max(1L, tally.cast)), tally.cast);
    }
    std::printf("\n");
    // the frames where tracking went wrongest
    const eval::FrameMatchTruth* worst_share = nullptr;
    const eval::FrameMatchTruth* worst_ratio = nullptr;
    for (const eval::FrameMatchTruth& f : t.frames) {
      if (f.cast >= 10 && (!worst_share || f.RightShare() < worst_share->RightShare())) worst_share = &f;
      if (f.right >= 10 && std::isfinite(f.depth_ratio) &&
          (!worst_ratio || std::abs(std::log(f.depth_ratio)) > std::abs(std::log(worst_ratio->depth_ratio)))) {
        worst_ratio = &f;
      }
    }
    if (worst_share) {
      std::printf("fewest right (of frames with 10 or more cast): %.1f %% of %d at %.3f s\n", 100.0 * worst_share->RightShare(),
                  worst_share->cast, worst_share->stamp);
    }
    if (worst_ratio) {
      std::printf("depth ratio farthest from 1 (of frames with 10 or more right): %.3f at %.3f s\n", worst_ratio->depth_ratio,
                  worst_ratio->stamp);
    }
    // keyframes that made their points off in depth by more than 30 % (of those with 10 or more)
    int made = 0, off = 0;
    const eval::KeyFrameBirth* first_off = nullptr;
    for (const eval::KeyFrameBirth& k : t.keyframes) {
      if (k.points < 10) continue;
      ++made;
      if (k.depth_ratio < 0.7 || k.depth_ratio > 1.0 / 0.7) {
        ++off;
        if (!first_off) first_off = &k;
      }
    }
    std::printf("keyframes first to see 10 or more points matched right: %d; of them making their points off in depth "
                "by over 30 %%: %d",
                made, off);
    if (first_off) std::printf(" (the first at %.3f s: %.3f)", first_off->stamp, first_off->depth_ratio);
    std::printf("\n");
  });

  // --- eval reference-walls ---
  auto refwalls = std::make_shared<std::string>();
  CLI::App* refwalls_cmd = eval_cmd->add_subcommand(
      "reference-walls", "error of the LiDAR reference walls (lidar.pcd) against the exact walls (gt_map.yaml) of a rendered sequence");
  refwalls_cmd->add_option("SEQ", *refwalls, "rendered sequence folder")->required();
  refwalls_cmd->callback([refwalls] {
    const eval::GtMap gt = eval::ReadGtMap(*refwalls + "/gt_map.yaml");
    const std::vector<eval::WallPlane> extracted =
        eval::LidarWallPlanes(*refwalls + "/lidar.pcd", eval::PlaneExtractionOptions{}, 0.1);
    const eval::WallMetrics m = eval::MatchWalls(eval::GtWallPlanes(gt), extracted);
    std::printf("%zu true walls, %zu extracted; matched %zu\n%-24s %-10s %9s %9s %9s\n", m.reference_walls,
                m.estimated_walls, m.matched.size(), "true wall", "extracted", "angle(deg)", "offset(m)", "rms(m)");
    for (const auto& e : m.matched) {
      std::printf("%-24s %-10s %9.3f %9.4f %9.4f\n", e.reference_id.c_str(), e.estimate_id.c_str(), e.angle_deg,
                  e.offset_m, e.rms_m);
    }
    auto show = [](const std::optional<double>& v, const char* fmt) {
      char buf[32];
      if (!v) return std::string("n/a");
      std::snprintf(buf, sizeof(buf), fmt, *v);
      return std::string(buf);
    };
    std::printf("recall %s (unscanned walls count as missed), precision %s; median angle %s deg, median offset %s m, "
                "max offset %s m\n",
                show(m.recall, "%.3f").c_str(), show(m.precision, "%.3f").c_str(), show(m.median_angle_deg, "%.3f").c_str(),
                show(m.median_offset_m, "%.4f").c_str(), show(m.max_offset_m, "%.4f").c_str());
  });

  // --- eval rpe ---
  auto rpe = std::make_shared<CommonArgs>();
  auto rpe_opts = std::make_shared<eval::RpeOptions>();
  auto delta_unit = std::make_shared<std::string>("f");
  CLI::App* rpe_cmd = eval_cmd->add_subcommand("rpe", "relative pose error (evo_rpe)");
  AddCommonFlags(rpe_cmd, rpe.get(), "none");
  rpe_cmd->add_option("--delta", rpe_opts->delta, "distance between the poses of a pair")->capture_default_str();
  rpe_cmd->add_option("--delta-unit", *delta_unit, "f frames, m metres of path, s seconds, d degrees, r radians")
      ->check(CLI::IsMember({"f", "m", "s", "d", "r"}))
      ->capture_default_str();
  rpe_cmd->add_flag("--all-pairs", rpe_opts->all_pairs, "every start pose instead of consecutive pairs");
  rpe_cmd->add_option("--delta-tol", rpe_opts->rel_delta_tol, "relative tolerance of --all-pairs matching")
      ->capture_default_str();
  rpe_cmd->callback([rpe, rpe_opts, delta_unit] {
    const Inputs in = ReadInputs(*rpe);
    eval::RpeReport report;
    report.ref_name = rpe->ref_path;
    report.est_name = rpe->est_path;
    report.options = *rpe_opts;
    report.options.association = AssociationFrom(*rpe);
    report.options.alignment = *eval::ParseAlignmentMode(rpe->align);
    report.options.n_to_align = rpe->n_to_align;
    report.options.delta_unit = *eval::ParseDeltaUnit(*delta_unit);
    const eval::RpeResult result = eval::ComputeRpe(in.ref, in.est, report.options, rpe->ref_path, rpe->est_path);
    report.result = &result;
    WriteOutputs(*rpe, FormatRpeText(report), FormatRpeJson(report), FormatRpeCsv(report));
  });
}

}  // namespace mhslam::apps
