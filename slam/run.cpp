#include "slam/run.h"

#include "slam/map_io.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <csignal>
#include <limits>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <future>
#include <iostream>
#include <memory>

#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/progress.h"
#include "core/trajectory_io.h"
#include "slam/frontend.h"
#include "slam/sequence.h"

namespace mhslam::slam {
namespace {

using Clock = std::chrono::steady_clock;

// matches.txt (RunOptions::record_matches), written as the run goes to a temporary name
// and renamed when the run ends, however it ends.
class MatchLog {
 public:
  explicit MatchLog(const std::string& path) : path_(path), tmp_(path + ".tmp." + std::to_string(::getpid())) {
    file_ = std::fopen(tmp_.c_str(), "w");
    if (!file_) throw InputError(tmp_, 0, "cannot write the match log");
    std::fprintf(file_, "%s",
                 "# mhslam tracked matches v1: per frame tracked on map points\n"
                 "# F stamp tx ty tz qx qy qz qw   (T_w_c as tracked)\n"
                 "# M u v octave point X Y Z first_stamp first_u first_v ftx fty ftz fqx fqy fqz fqw\n"
                 "#   (undistorted keypoint, the map point and the keyframe that first saw it, with its pose)\n");
  }
  ~MatchLog() {  // never closed: the run failed before its first frame
    if (!file_) return;
    std::fclose(file_);
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
  }
  MatchLog(const MatchLog&) = delete;
  MatchLog& operator=(const MatchLog&) = delete;

  void Add(double stamp, const Pose3& T_w_c, const std::vector<TrackedMatch>& matches) {
    if (matches.empty()) return;
    std::fprintf(file_, "F %.6f ", stamp);
    PrintPose(T_w_c);
    for (const TrackedMatch& m : matches) {
      std::fprintf(file_, "M %.3f %.3f %d %d %.5f %.5f %.5f %.6f %.3f %.3f ", m.pixel.x(), m.pixel.y(), m.octave, m.point,
                   m.point_w.x(), m.point_w.y(), m.point_w.z(), m.first_stamp, m.first_pixel.x(), m.first_pixel.y());
      PrintPose(m.first_T_w_c);
    }
  }
  // Renames the log onto its name (once).
  void Close() {
    if (!file_) return;
    const bool ok = !std::ferror(file_) && std::fclose(file_) == 0;
    file_ = nullptr;
    std::error_code ec;
    if (ok) std::filesystem::rename(tmp_, path_, ec);
    if (!ok || ec) {
      std::filesystem::remove(tmp_, ec);
      throw InputError(path_, 0, "cannot write the match log");
    }
  }

 private:
  void PrintPose(const Pose3& T) {
    const Eigen::Quaterniond q(T.linear());
    std::fprintf(file_, "%.5f %.5f %.5f %.7f %.7f %.7f %.7f\n", T.translation().x(), T.translation().y(),
                 T.translation().z(), q.x(), q.y(), q.z(), q.w());
  }
  std::string path_, tmp_;
  std::FILE* file_ = nullptr;
};

// A distinct colour per wall id (golden-angle hues).
std::array<unsigned char, 3> WallColour(int wall) {
  const double h = std::fmod(wall * 137.508, 360.0) / 60.0;
  const double x = 1.0 - std::abs(std::fmod(h, 2.0) - 1.0);
  const int sector = static_cast<int>(h);
  double r = 0, g = 0, b = 0;
  switch (sector) {
    case 0: r = 1, g = x; break;
    case 1: r = x, g = 1; break;
    case 2: g = 1, b = x; break;
    case 3: g = x, b = 1; break;
    case 4: r = x, b = 1; break;
    default: r = 1, b = x; break;
  }
  auto c = [](double v) { return static_cast<unsigned char>(40 + 215 * v); };
  return {c(r), c(g), c(b)};
}

void AppendVec3(std::string* y, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) {
    AppendDouble(y, v[i]);
    *y += i < 2 ? ", " : "";
  }
}

// A YAML double-quoted scalar.
std::string QuotedYaml(const std::string& text) {
  std::string q = "\"";
  for (char ch : text) {
    if (ch == '"' || ch == '\\') q += '\\';
    q += ch;
  }
  return q + "\"";
}

// SIGINT/SIGTERM during a run ask it to stop at the next frame (and write its outputs);
// the previous handlers come back afterwards.
std::atomic<bool> g_interrupt{false};
extern "C" void OnInterrupt(int) { g_interrupt.store(true); }

class InterruptGuard {
 public:
  InterruptGuard() {
    g_interrupt.store(false);
    old_int_ = std::signal(SIGINT, OnInterrupt);
    old_term_ = std::signal(SIGTERM, OnInterrupt);
  }
  ~InterruptGuard() {
    std::signal(SIGINT, old_int_);
    std::signal(SIGTERM, old_term_);
  }
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;
  static bool Requested() { return g_interrupt.load(); }

 private:
  void (*old_int_)(int) = SIG_DFL;
  void (*old_term_)(int) = SIG_DFL;
};

struct Processed {
  bool end = false;
  InputFrame input;
  FrameFeatures features;
  FrontendTimes times;
  double load_s = 0.0;
};

void AppendPoseTum(std::string* out, double stamp, const Pose3& T_w_c) {
  const Eigen::Quaterniond q(T_w_c.linear());
  AppendDouble(out, stamp);
  for (double v : {T_w_c.translation().x(), T_w_c.translation().y(), T_w_c.translation().z(), q.x(), q.y(), q.z(),
                   q.w()}) {
    *out += ' ';
    AppendDouble(out, v);
  }
  *out += '\n';
}

std::string FormatPoseYaml(const Pose3& T) {
  const Eigen::Quaterniond q(T.linear());
  std::string s = "{position: [";
  for (int i = 0; i < 3; ++i) {
    if (i) s += ", ";
    AppendDouble(&s, T.translation()[i]);
  }
  s += "], quaternion_xyzw: [";
  const double qv[4] = {q.x(), q.y(), q.z(), q.w()};
  for (int i = 0; i < 4; ++i) {
    if (i) s += ", ";
    AppendDouble(&s, qv[i]);
  }
  return s + "]}";
}

struct PerFrameTimes {
  double load_s = 0, orb_s = 0, markers_s = 0;
};

// Every tracked frame, re-expressed through its reference keyframe (TUM lines).
std::string TrajectoryTum(const System& system) {
  std::string traj;
  for (const FrameResult& r : system.results()) {
    if (r.state == TrackState::kTracking) AppendPoseTum(&traj, r.stamp, system.FramePose(r));
  }
  return traj;
}

nlohmann::json BaJson(const LocalBaStats& b) {
  return {{"local_keyframes", b.local_keyframes}, {"fixed_keyframes", b.fixed_keyframes},
          {"carried_keyframes", b.carried_keyframes}, {"points", b.points},
          {"markers", b.markers}, {"observations", b.observations}, {"outliers_removed", b.outliers_removed},
          {"point_factors", b.point_factors}, {"marker_factors", b.marker_factors},
          {"marker_centre_factors", b.marker_centre_factors},
          {"walls", b.walls}, {"wall_factors", b.wall_factors},
          {"point_wall_factors", b.point_wall_factors}, {"rooms", b.rooms}, {"room_factors", b.room_factors},
          {"structure_factors", b.structure_factors}, {"rejected", b.rejected}, {"markers_held", b.markers_held},
          {"ms", b.seconds * 1e3}};
}

void WriteOutputs(const RunOptions& opt, const FrameSource& source, const System& system,
                  const std::vector<PerFrameTimes>& times, const RunSummary& summary, bool complete) {
  namespace fs = std::filesystem;
  const fs::path dir(opt.out_dir);
  const Map& map = system.map();
  std::string kfs, tracking;
  const std::string traj = TrajectoryTum(system);
  for (const FrameResult& r : system.results()) {
    if (r.state == TrackState::kTracking) AppendPoseTum(&tracking, r.stamp, r.T_w_c);
  }
  // this run's keyframes (a loaded map's are of another recording)
  for (int k = system.loaded_keyframes(); k < map.num_keyframes(); ++k) {
    const KeyFrame& kf = map.keyframe(k);
    if (!kf.bad) AppendPoseTum(&kfs, kf.stamp, kf.T_c_w.inverse());
  }
  WriteFileAtomic((dir / "trajectory.txt").string(), traj);
  WriteFileAtomic((dir / "keyframes.txt").string(), kfs);
  WriteFileAtomic((dir / "trajectory_tracking.txt").string(), tracking);

  // The points on each wall (none in baseline mode: no walls).
  const std::vector<int> point_wall = AssignPointsToWalls(map);
  std::map<int, int> wall_points;
  for (int w : point_wall) {
    if (w >= 0) ++wall_points[w];
  }

  // map.yaml
  std::string y = "# mhslam map (" + std::string(SlamModeName(opt.mode)) + " mode); poses T_w_x, world = first keyframe's camera\n";
  y += "version: 1\nsource: \"" + source.name() + "\"\nmode: " + SlamModeName(opt.mode) + "\n";
  y += "counts: {keyframes: " + std::to_string(summary.keyframes) + ", points: " + std::to_string(summary.points) +
       ", markers: " + std::to_string(summary.markers) + ", walls: " + std::to_string(summary.walls) + ", rooms: " + std::to_string(summary.rooms) + "}\n";
  y += "keyframes:\n";
  for (int k = 0; k < map.num_keyframes(); ++k) {
    const KeyFrame& kf = map.keyframe(k);
    if (kf.bad) continue;
    y += "  - {id: " + std::to_string(kf.id) + ", frame: " + std::to_string(kf.frame_index) + ", stamp: ";
    AppendDouble(&y, kf.stamp);
    y += ", T_w_c: " + FormatPoseYaml(kf.T_c_w.inverse()) + "}\n";
  }
  y += summary.markers ? "markers:\n" : "markers: []\n";
  for (const auto& [id, m] : map.markers()) {
    if (!m.valid) continue;
    y += "  - {id: " + std::to_string(id) + ", size: ";
    AppendDouble(&y, m.size);
    y += ", observations: " + std::to_string(m.observations.size()) + ", T_w_m: " + FormatPoseYaml(m.T_w_m) + "}\n";
  }
  y += summary.walls ? "walls:\n" : "walls: []\n";
  for (const MapWall& w : map.walls()) {
    if (w.markers.empty()) continue;
    // centre: the mean of its markers' centres, on the plane
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int id : w.markers) c += map.FindMarker(id)->T_w_m.translation();
    c /= static_cast<double>(w.markers.size());
    c -= (w.normal.dot(c) + w.d) * w.normal;
    y += "  - {id: " + std::to_string(w.id) + ", plane: [";
    for (int i = 0; i < 3; ++i) {
      AppendDouble(&y, w.normal[i]);
      y += ", ";
    }
    AppendDouble(&y, w.d);
    y += "], centre: [";
    AppendVec3(&y, c);
    y += "], room: " + std::to_string(w.room) + ", points: " + std::to_string(wall_points[w.id]) + ", markers: [";
    for (size_t i = 0; i < w.markers.size(); ++i) y += (i ? ", " : "") + std::to_string(w.markers[i]);
    y += "]}\n";
  }
  y += map.rooms().empty() ? "rooms: []\n" : "rooms:\n";
  for (const MapRoom& r : map.rooms()) {
    y += "  - {id: " + std::to_string(r.id) + ", name: " + QuotedYaml(r.name) + ", kind: " +
         (r.shape == RoomShape::kTwoWall ? "two-wall" : "four-wall") + ", centre: [";
    AppendVec3(&y, r.centre);
    y += "], anchor: [";
    AppendVec3(&y, r.anchor);
    y += "], sides: [";
    const int sides = r.shape == RoomShape::kTwoWall ? 2 : 4;
    for (int s = 0; s < sides; ++s) {
      y += s ? ", [" : "[";
      const auto& side = r.sides[static_cast<size_t>(s)];
      for (size_t i = 0; i < side.size(); ++i) y += (i ? ", " : "") + std::to_string(side[i]);
      y += "]";
    }
    y += "]}\n";
  }
  y += "edges:\n  covisibility:\n";
  for (int k = 0; k < map.num_keyframes(); ++k) {
    for (const auto& [other, w] : map.keyframe(k).covisible) {
      if (other > k) y += "    - [" + std::to_string(k) + ", " + std::to_string(other) + ", " + std::to_string(w) + "]\n";
    }
  }
  y += "  marker_observations:\n";
  for (const auto& [id, m] : map.markers()) {
    if (!m.valid) continue;
    for (const auto& o : m.observations) y += "    - [" + std::to_string(o.keyframe) + ", " + std::to_string(id) + "]\n";
  }
  WriteFileAtomic((dir / "map.yaml").string(), y);

  // map.ply: binary little-endian points, grey; in semantic mode the points on a wall
  // in its wall's colour (and the wall id as a property).
  std::string body;
  int n = 0;
  for (int p = 0; p < map.num_points(); ++p) {
    const MapPoint& mp = map.point(p);
    if (mp.bad) continue;
    const float xyz[3] = {static_cast<float>(mp.position.x()), static_cast<float>(mp.position.y()),
                          static_cast<float>(mp.position.z())};
    body.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
    const int wall = point_wall[static_cast<size_t>(p)];
    const std::array<unsigned char, 3> rgb = wall < 0 ? std::array<unsigned char, 3>{160, 160, 160} : WallColour(wall);
    body.append(reinterpret_cast<const char*>(rgb.data()), rgb.size());
    const int32_t wall_id = wall;
    body.append(reinterpret_cast<const char*>(&wall_id), sizeof wall_id);
    ++n;
  }
  std::string ply = "ply\nformat binary_little_endian 1.0\ncomment mhslam map points, world frame\nelement vertex " +
                    std::to_string(n) +
                    "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar "
                    "green\nproperty uchar blue\nproperty int wall\nend_header\n";
  WriteFileAtomic((dir / "map.ply").string(), ply + body);

  // stats.json
  nlohmann::json j;
  j["version"] = 1;
  j["source"] = source.name();
  j["input_kind"] = source.kind();
  if (!summary.stopped.empty()) j["stopped"] = summary.stopped;
  if (summary.interrupted) j["interrupted"] = true;
  j["mode"] = SlamModeName(opt.mode);
  j["complete"] = complete;
  j["markers_used"] = opt.use_markers;
  j["totals"] = {{"frames", summary.frames},   {"skipped", summary.skipped},     {"tracked", summary.tracked},
                 {"lost", summary.lost},       {"backtracked", summary.backtracked}, {"tracked_ratio", summary.TrackedRatio()},
                 {"keyframes", summary.keyframes}, {"points", summary.points}, {"markers", summary.markers}, {"walls", summary.walls}, {"rooms", summary.rooms},
                 {"loops", summary.loops}, {"loops_applied", summary.loops_applied}, {"resets", summary.resets},
                 {"seconds", summary.seconds}, {"fps", summary.fps}};
  // the final optimisation over the whole map (trajectory_before_global.txt: before it)
  j["global_ba"] = summary.global_ba.observations ? BaJson(summary.global_ba) : nlohmann::json(nullptr);
  nlohmann::json loops = nlohmann::json::array();
  for (const LoopEvent& l : system.loops()) {
    loops.push_back({{"frame", l.frame},
                     {"stamp", l.stamp},
                     {"kind", l.kind},
                     {"verdict", l.verdict},
                     {"applied", l.applied},
                     {"keyframe", l.keyframe},
                     {"markers", l.markers},
                     {"old_keyframes", l.old_keyframes},
                     {"old_stamps", l.old_stamps},
                     {"path_m", l.path_m},
                     {"correction_m", l.correction_m},
                     {"correction_deg", l.correction_deg},
                     {"fused_points", l.fused_points},
                     {"inliers", l.inliers},
                     {"score", l.score},
                     {"verify_s", l.verify_s},
                     {"pose_graph", {{"keyframes", l.pose_graph.keyframes},
                                     {"fixed", l.pose_graph.fixed},
                                     {"edges", l.pose_graph.edges},
                                     {"ms", l.pose_graph.seconds * 1e3}}},
                     {"global_ba", l.global_ba.observations ? BaJson(l.global_ba) : nlohmann::json(nullptr)}});
  }
  for (const FrameResult& r : system.results()) {
    if (!r.semantic_loop) continue;
    loops.push_back({{"frame", r.index}, {"stamp", r.stamp}, {"kind", "semantic"}, {"reason", r.loop_reason},
                     {"keyframes", r.global_ba.local_keyframes + r.global_ba.fixed_keyframes +
                                       r.global_ba.carried_keyframes},
                     {"ms", r.global_ba.seconds * 1e3}});
  }
  j["loops"] = loops;
  nlohmann::json frames = nlohmann::json::array();
  std::vector<double> per_stage[6];
  const auto& res = system.results();
  for (size_t i = 0; i < res.size(); ++i) {
    const FrameResult& r = res[i];
    const PerFrameTimes& t = times[i];
    frames.push_back({{"index", r.index},
                      {"stamp", r.stamp},
                      {"state", TrackStateName(r.state)},
                      {"keyframe", r.keyframe},
                      {"relocalised", r.relocalised},
                      {"relocalisation_undone", r.relocalisation_undone},
                      {"frame_to_frame", r.frame_to_frame},
                      {"coasted", r.coasted},
                      {"segment_start", r.segment_start},
                      {"backtracked", r.backtracked},
                      {"keypoints", r.keypoints},
                      {"markers", r.markers_detected},
                      {"markers_used", r.markers_used},
                      {"matches", r.matches},
                      {"inliers", r.inliers},
                      {"reference_keyframe", r.reference_keyframe},
                      {"local_ba", r.keyframe ? BaJson(r.ba) : nlohmann::json()},
                      {"semantic_loop", r.semantic_loop ? nlohmann::json{{"reason", r.loop_reason},
                                                                         {"global_ba", BaJson(r.global_ba)}}
                                                        : nlohmann::json()},
                      {"ms", {{"load", t.load_s * 1e3},
                              {"orb", t.orb_s * 1e3},
                              {"markers", t.markers_s * 1e3},
                              {"track", r.t_track_s * 1e3},
                              {"mapping", r.t_mapping_s * 1e3}}}});
    per_stage[0].push_back(t.load_s * 1e3);
    per_stage[1].push_back(t.orb_s * 1e3);
    per_stage[2].push_back(t.markers_s * 1e3);
    per_stage[3].push_back(r.t_track_s * 1e3);
    per_stage[4].push_back(r.t_mapping_s * 1e3);
    per_stage[5].push_back((t.orb_s + t.markers_s + r.t_track_s) * 1e3);
  }
  const char* names[6] = {"load", "orb", "markers", "track", "mapping", "frontend_plus_track"};
  nlohmann::json timing;
  for (int s = 0; s < 6; ++s) {
    auto v = per_stage[s];
    if (v.empty()) continue;
    std::sort(v.begin(), v.end());
    double sum = 0;
    for (double x : v) sum += x;
    timing[names[s]] = {{"median_ms", v[v.size() / 2]},
                        {"p95_ms", v[std::min(v.size() - 1, static_cast<size_t>(0.95 * static_cast<double>(v.size())))]},
                        {"mean_ms", sum / static_cast<double>(v.size())},
                        {"total_s", sum / 1e3}};
  }
  j["timing"] = timing;
  j["frames"] = frames;
  WriteFileAtomic((dir / "stats.json").string(), j.dump(1) + "\n");
}

}  // namespace

SlamMode ParseSlamMode(const std::string& name) {
  if (name == "baseline") return SlamMode::kBaseline;
  if (name == "semantic") return SlamMode::kSemantic;
  throw InputError("--mode: unknown mode '" + name + "' (expected baseline or semantic)");
}

const char* SlamModeName(SlamMode mode) { return mode == SlamMode::kBaseline ? "baseline" : "semantic"; }

RunSummary RunSlam(FrameSource* source, const RunOptions& options) {
  SlamOptions slam_options = options.slam;
  if (options.mode == SlamMode::kSemantic) {
    slam_options.semantic = true;
    slam_options.rooms = source->rooms();
  }
  slam_options.Check();
  const CameraCalibration& calib = source->calibration();
  calib.Check(source->name());
  std::error_code ec;
  std::filesystem::create_directories(options.out_dir, ec);
  if (ec || !std::filesystem::is_directory(options.out_dir)) {
    throw InputError(options.out_dir, 0, "cannot create the output folder" + (ec ? ": " + ec.message() : std::string()));
  }

  slam_options.record_matches = slam_options.record_matches || options.record_matches;
  Frontend frontend(calib, slam_options.orb, slam_options.markers, options.use_markers);
  System system(calib, slam_options);
  std::unique_ptr<MatchLog> match_log;
  if (options.record_matches) {
    match_log = std::make_unique<MatchLog>((std::filesystem::path(options.out_dir) / "matches.txt").string());
  }
  if (!options.load_map.empty()) {
    Map saved = LoadMap(options.load_map, calib);
    try {
      system.LoadMap(std::move(saved));
    } catch (const InputError& e) {
      throw InputError(options.load_map, 0, e.what());
    }
  }
  const size_t total = options.max_frames ? std::min(options.max_frames, source->size()) : source->size();
  Progress progress("run", total, options.quiet);
  RunSummary summary;
  std::vector<PerFrameTimes> times;
  const auto start = Clock::now();

  size_t requested = 0;
  auto produce = [&]() -> Processed {
    Processed p;
    if ((options.max_frames && requested >= options.max_frames)) {
      p.end = true;
      return p;
    }
    const auto t0 = Clock::now();
    if (!source->Next(&p.input)) {
      p.end = true;
      return p;
    }
    ++requested;
    p.load_s = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!p.input.grey.empty()) p.features = frontend.Process(p.input.grey, &p.times);
    return p;
  };
  auto finish = [&](bool complete) {
    summary.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    summary.fps = summary.seconds > 0 ? static_cast<double>(summary.frames) / summary.seconds : 0.0;
    // Recounted from the results: a reset turns the frames of the dropped map into lost ones.
    summary.tracked = summary.lost = summary.backtracked = 0;
    for (const FrameResult& r : system.results()) {
      summary.tracked += r.state == TrackState::kTracking ? 1 : 0;
      summary.backtracked += r.state == TrackState::kTracking && r.backtracked ? 1 : 0;
      summary.lost += r.state == TrackState::kLost ? 1 : 0;
    }
    summary.keyframes = static_cast<size_t>(system.map().num_keyframes());
    summary.points = static_cast<size_t>(system.map().CountGoodPoints());
    summary.markers = 0;
    for (const auto& [id, m] : system.map().markers()) summary.markers += m.valid ? 1 : 0;
    summary.walls = 0;
    for (const MapWall& w : system.map().walls()) summary.walls += w.markers.empty() ? 0 : 1;
    summary.rooms = system.map().rooms().size();
    summary.resets = static_cast<size_t>(system.resets());
    summary.loops = summary.loops_applied = 0;
    for (const LoopEvent& l : system.loops()) {
      summary.loops += l.rejected ? 0 : 1;
      summary.loops_applied += l.applied ? 1 : 0;
    }
    WriteOutputs(options, *source, system, times, summary, complete);
    if (match_log) match_log->Close();
    if (!options.save_map.empty()) SaveMap(system.map(), calib, options.save_map);
  };

  InterruptGuard interrupt;
  try {
    std::future<Processed> next = std::async(std::launch::async, produce);
    int index = 0;
    double last_stamp = -std::numeric_limits<double>::infinity();
    while (true) {
      Processed cur = next.get();
      if (cur.end) break;
      if (InterruptGuard::Requested()) {  // SIGINT/SIGTERM: write what was tracked, marked incomplete
        summary.interrupted = true;
        std::cerr << "\nrun: interrupted after " << summary.frames << " frames; writing what was tracked\n";
        break;
      }
      next = std::async(std::launch::async, produce);
      ++summary.frames;
      if (!cur.input.grey.empty() && !(cur.input.stamp > last_stamp)) {
        cur.input.warning = source->name() + ": frame " + std::to_string(index) + " stamp " +
                            std::to_string(cur.input.stamp) + " s is not after the previous frame's (" +
                            std::to_string(last_stamp) + " s), skipped";
        cur.input.grey.release();
      }
      if (cur.input.grey.empty()) {
        ++summary.skipped;
        std::cerr << "run: warning: " << cur.input.warning << "\n";
        ++index;
        continue;
      }
      last_stamp = cur.input.stamp;
      const FrameResult& tracked = system.Track(index, cur.input.stamp, std::move(cur.features));
      if (match_log) match_log->Add(tracked.stamp, tracked.T_w_c, system.last_matches());
      times.push_back({cur.load_s, cur.times.orb_s, cur.times.markers_s});
      ++index;
      progress.Update(summary.frames);
    }
    progress.Finish();
    summary.stopped = source->stopped();
    if (!summary.stopped.empty()) std::cerr << "run: warning: " << summary.stopped << "\n";
  } catch (...) {
    progress.Finish();
    try {
      finish(false);
    } catch (...) {
    }
    throw;
  }
  if (!summary.interrupted) system.Finish();
  if (!summary.interrupted && slam_options.global_ba) {
    // the final optimisation; the trajectory before it is kept for comparison
    WriteFileAtomic((std::filesystem::path(options.out_dir) / "trajectory_before_global.txt").string(),
                    TrajectoryTum(system));
    summary.global_ba = system.GlobalOptimise();
  }
  finish(!summary.interrupted);
  return summary;
}

}  // namespace mhslam::slam
