#include "eval/run_metrics.h"

#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "core/error.h"
#include "core/file_util.h"
#include "core/room_geometry.h"
#include "core/trajectory_io.h"
#include "eval/gt_map.h"
#include "eval/align.h"
#include "eval/pose_error.h"

namespace mhslam::eval {
namespace fs = std::filesystem;
namespace {

[[noreturn]] void Fail(const std::string& file, const YAML::Node& at, const std::string& what) {
  const YAML::Mark m = at.Mark();
  throw InputError(file, m.line >= 0 ? m.line + 1 : 0, what);
}

Eigen::Vector3d Vec3(const std::string& file, const YAML::Node& n, const char* key) {
  if (!n.IsSequence() || n.size() != 3) Fail(file, n, std::string(key) + ": expected [x, y, z]");
  try {
    return {n[0].as<double>(), n[1].as<double>(), n[2].as<double>()};
  } catch (const YAML::Exception&) {
    Fail(file, n, std::string(key) + ": expected 3 numbers");
  }
}

// Calls f for each item of the list root[key] (absent or null: none).
template <typename F>
void ForEachItem(const YAML::Node& root, const char* key, const std::string& path, F&& f) {
  const YAML::Node list = root[key];
  if (!list || list.IsNull()) return;
  if (!list.IsSequence()) Fail(path, list, std::string(key) + ": expected a list");
  for (const YAML::Node& item : list) f(item);
}

double RotationDeg(const Eigen::Matrix3d& R) {
  return std::acos(std::clamp((R.trace() - 1.0) * 0.5, -1.0, 1.0)) * 180.0 / M_PI;
}

nlohmann::json StatsJson(const ErrorStatistics& s) {
  return {{"count", s.count}, {"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median},
          {"std", s.std},     {"min", s.min},   {"max", s.max}};
}

nlohmann::json OptionalJson(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); }

nlohmann::json WallsJson(const WallMetrics& w) {
  nlohmann::json matched = nlohmann::json::array();
  for (const WallError& e : w.matched) {
    matched.push_back({{"reference", e.reference_id}, {"estimate", e.estimate_id}, {"angle_deg", e.angle_deg},
                       {"offset_m", e.offset_m}, {"rms_m", e.rms_m}});
  }
  nlohmann::json j = {{"reference_walls", w.reference_walls}, {"estimated_walls", w.estimated_walls},
          {"precision", OptionalJson(w.precision)},   {"recall", OptionalJson(w.recall)},
          {"median_angle_deg", OptionalJson(w.median_angle_deg)}, {"max_angle_deg", OptionalJson(w.max_angle_deg)},
          {"median_offset_m", OptionalJson(w.median_offset_m)},   {"max_offset_m", OptionalJson(w.max_offset_m)},
          {"median_rms_m", OptionalJson(w.median_rms_m)},         {"max_rms_m", OptionalJson(w.max_rms_m)},
          {"matched", matched}, {"association", w.by_markers ? "markers" : "geometry"}};
  if (w.by_markers) {
    j["reached_walls"] = w.reached_walls;
    j["recall_labelled"] = OptionalJson(w.recall_labelled);
    j["split_walls"] = w.split_walls;
    j["mixed_walls"] = w.mixed_walls;
    j["unlabelled_walls"] = w.unlabelled_walls;
  }
  return j;
}

std::optional<AteFigures> Ate(const Trajectory& gt, const Trajectory& est, AlignmentMode mode, const std::string& gt_name,
                              const std::string& est_name, double t_max_diff, std::vector<std::string>* notes,
                              Sim3* alignment = nullptr, Association* association = nullptr) {
  AteOptions o;
  o.alignment = mode;
  o.association.t_max_diff = t_max_diff;
  o.keep_trajectories = false;
  try {
    const AteResult r = ComputeAte(gt, est, o, gt_name, est_name);
    if (alignment) *alignment = r.alignment;
    if (association) *association = r.association;
    return AteFigures{r.stats, r.alignment.scale};
  } catch (const InputError& e) {
    notes->push_back(std::string("ATE (") + AlignmentModeName(mode) + ") of " + est_name + ": " + e.message());
    return std::nullopt;
  }
}

nlohmann::json RoomsJson(const RoomMetrics& r) {
  nlohmann::json matched = nlohmann::json::array();
  for (const RoomError& e : r.matched) {
    matched.push_back({{"id", e.id}, {"name", e.name}, {"kind", e.kind}, {"centre_m", e.centre_m}});
  }
  nlohmann::json j = {{"reference_rooms", r.reference_rooms}, {"estimated_rooms", r.estimated_rooms},
          {"precision", OptionalJson(r.precision)}, {"recall", OptionalJson(r.recall)},
          {"median_centre_m", OptionalJson(r.median_centre_m)}, {"max_centre_m", OptionalJson(r.max_centre_m)},
          {"matched", matched}};
  if (r.reached_rooms) {
    j["reached_rooms"] = *r.reached_rooms;
    j["recall_labelled"] = OptionalJson(r.recall_labelled);
  }
  return j;
}

void FinishRoomMetrics(RoomMetrics* r, bool with_recall) {
  std::vector<double> e;
  for (const RoomError& m : r->matched) e.push_back(m.centre_m);
  if (r->estimated_rooms) r->precision = static_cast<double>(r->matched.size()) / r->estimated_rooms;
  if (with_recall && r->reached_rooms && *r->reached_rooms) {
    r->recall = static_cast<double>(r->matched.size()) / static_cast<double>(*r->reached_rooms);
  }
  if (with_recall && r->reference_rooms) r->recall_labelled = static_cast<double>(r->matched.size()) / r->reference_rooms;
  if (!e.empty()) {
    const ErrorStatistics st = ComputeStatistics(e);
    r->median_centre_m = st.median;
    r->max_centre_m = st.max;
  }
}

// The unit normals of a room's mid-planes (one per opposite pair of inward normals),
// orthonormalised: the directions in which its walls define its centre.
std::vector<Eigen::Vector3d> DefinedDirections(const std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>& pairs) {
  std::vector<Eigen::Vector3d> dirs;
  for (const auto& [a, b] : pairs) {
    Eigen::Vector3d m = a - b;
    for (const Eigen::Vector3d& d : dirs) m -= m.dot(d) * d;
    if (m.norm() > 1e-9) dirs.push_back(m.normalized());
  }
  return dirs;
}

double DefinedDistance(const std::vector<Eigen::Vector3d>& dirs, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  double s = 0.0;
  for (const Eigen::Vector3d& d : dirs) s += std::pow(d.dot(a - b), 2);
  return std::sqrt(s);
}

}  // namespace

SlamMap ReadSlamMap(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::Load(ReadFile(path));
  } catch (const YAML::Exception& e) {
    throw InputError(path, e.mark.line >= 0 ? e.mark.line + 1 : 0, "not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) throw InputError(path, 0, "expected mhslam run's map.yaml (a map with markers, walls)");
  SlamMap map;
  ForEachItem(root, "markers", path, [&](const YAML::Node& m) {
    SlamMapMarker mm;
    try {
      mm.id = m["id"].as<int>();
      mm.size = m["size"].as<double>();
      const YAML::Node T = m["T_w_m"];
      if (!T || !T["position"] || !T["quaternion_xyzw"]) Fail(path, m, "markers: T_w_m needs position and quaternion_xyzw");
      const YAML::Node q = T["quaternion_xyzw"];
      if (!q.IsSequence() || q.size() != 4) Fail(path, q, "T_w_m.quaternion_xyzw: expected [x, y, z, w]");
      mm.T_w_m = PoseFromPositionQuatXYZW(Vec3(path, T["position"], "T_w_m.position"), q[0].as<double>(),
                                          q[1].as<double>(), q[2].as<double>(), q[3].as<double>());
    } catch (const YAML::Exception&) {
      Fail(path, m, "markers: expected {id, size, T_w_m: {position, quaternion_xyzw}}");
    }
    map.markers.push_back(mm);
  });
  ForEachItem(root, "walls", path, [&](const YAML::Node& w) {
    WallPlane p;
    try {
      p.id = w["id"].as<std::string>();
      const YAML::Node plane = w["plane"];
      if (!plane || !plane.IsSequence() || plane.size() != 4) Fail(path, w, "walls: plane: expected [nx, ny, nz, d]");
      const Eigen::Vector3d n(plane[0].as<double>(), plane[1].as<double>(), plane[2].as<double>());
      if (!(n.norm() > 1e-9)) Fail(path, plane, "walls: plane normal is zero");
      p.normal = n.normalized();
      p.d = plane[3].as<double>() / n.norm();
      p.centre = w["centre"] ? Vec3(path, w["centre"], "walls: centre") : Eigen::Vector3d(-p.d * p.normal);
      if (const YAML::Node ids = w["markers"]) {
        if (!ids.IsSequence()) Fail(path, ids, "walls: markers: expected a list of marker ids");
        for (const YAML::Node& id : ids) p.markers.push_back(id.as<int>());
      }
    } catch (const YAML::Exception&) {
      Fail(path, w, "walls: expected {id, plane: [nx, ny, nz, d], centre: [x, y, z], markers: [ids]}");
    }
    map.walls.push_back(p);
  });
  ForEachItem(root, "rooms", path, [&](const YAML::Node& r) {
    SlamMapRoom room;
    try {
      room.id = r["id"].as<int>();
      room.name = r["name"] ? r["name"].as<std::string>() : "";
      room.kind = r["kind"].as<std::string>();
      if (room.kind != "two-wall" && room.kind != "four-wall") {
        Fail(path, r["kind"], "rooms: kind must be two-wall or four-wall, got '" + room.kind + "'");
      }
      room.centre = Vec3(path, r["centre"], "rooms: centre");
      room.anchor = r["anchor"] ? Vec3(path, r["anchor"], "rooms: anchor") : room.centre;
      const YAML::Node sides = r["sides"];
      const size_t expected = room.kind == "two-wall" ? 2 : 4;
      if (!sides || !sides.IsSequence() || sides.size() != expected) {
        Fail(path, r, "rooms: sides: expected " + std::to_string(expected) + " lists of wall ids for a " + room.kind + " room");
      }
      for (const YAML::Node& side : sides) {
        if (!side.IsSequence() || side.size() == 0) Fail(path, side, "rooms: sides: expected a non-empty list of wall ids");
        room.sides.emplace_back();
        for (const YAML::Node& w : side) room.sides.back().push_back(w.as<std::string>());
      }
    } catch (const YAML::Exception&) {
      Fail(path, r, "rooms: expected {id, name, kind, centre: [x, y, z], anchor: [x, y, z], sides: [[ids], ...]}");
    }
    map.rooms.push_back(room);
  });
  return map;
}

std::vector<WallPlane> LidarWallPlanes(const std::string& cloud_path, const PlaneExtractionOptions& options, double step) {
  std::vector<WallPlane> walls;
  for (const ExtractedPlane& p : ExtractPlanes(ReadPointCloud(cloud_path), options)) {
    if (p.kind != PlaneKind::kWall) continue;
    WallPlane w;
    w.id = "lidar#" + std::to_string(walls.size());
    w.normal = p.normal;
    w.d = p.d;
    w.centre = p.centroid;
    for (double s = p.s_min; s <= p.s_max + 1e-9; s += step) {
      for (double z = p.z_min; z <= p.z_max + 1e-9; z += step) {
        Eigen::Vector3d q = -p.d * p.normal + s * p.axis + z * options.up;
        q -= (p.normal.dot(q) + p.d) * p.normal;
        w.samples.push_back(q);
      }
    }
    walls.push_back(w);
  }
  return walls;
}

namespace {

const WallPlane* FindWall(const std::vector<WallPlane>& walls, const std::string& id) {
  const auto w = std::find_if(walls.begin(), walls.end(), [&](const WallPlane& p) { return p.id == id; });
  return w == walls.end() ? nullptr : &*w;
}

// Whether a room of the truth has two opposite walls that each hold a mapped marker.
bool RoomReached(const GtRoom& room, const GtMap& truth, const std::vector<int>& mapped) {
  std::vector<Eigen::Vector3d> reached;  // the normals of its walls with a mapped marker
  for (const std::string& wid : room.walls) {
    const auto w = std::find_if(truth.walls.begin(), truth.walls.end(), [&](const GtWall& g) { return g.id == wid; });
    if (w == truth.walls.end()) continue;
    const bool any = std::any_of(w->markers.begin(), w->markers.end(), [&](int id) {
      return std::find(mapped.begin(), mapped.end(), id) != mapped.end();
    });
    if (any) reached.push_back(w->plane.head<3>());
  }
  for (size_t i = 0; i < reached.size(); ++i) {
    for (size_t j = i + 1; j < reached.size(); ++j) {
      if (reached[i].dot(reached[j]) < -0.9) return true;
    }
  }
  return false;
}

// est_walls: the map's walls in the reference frame; mapped: the ids of its markers.
RoomMetrics TruthRoomErrors(const SlamMap& map, const std::vector<WallPlane>& est_walls, const GtMap& truth,
                            const std::vector<int>& mapped, const Sim3& S) {
  RoomMetrics r;
  r.reference_rooms = truth.rooms.size();
  r.estimated_rooms = map.rooms.size();
  r.reached_rooms = static_cast<size_t>(
      std::count_if(truth.rooms.begin(), truth.rooms.end(), [&](const GtRoom& g) { return RoomReached(g, truth, mapped); }));
  for (const SlamMapRoom& e : map.rooms) {
    const auto t = std::find_if(truth.rooms.begin(), truth.rooms.end(), [&](const GtRoom& g) { return g.id == e.id; });
    if (t == truth.rooms.end()) continue;
    std::vector<Eigen::Vector3d> normals;
    for (const std::string& wid : t->walls) {
      const auto w = std::find_if(truth.walls.begin(), truth.walls.end(), [&](const GtWall& g) { return g.id == wid; });
      if (w != truth.walls.end()) normals.push_back(w->plane.head<3>());
    }
    if (normals.size() != t->walls.size()) continue;
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
    if (normals.size() == 2) {
      pairs.emplace_back(normals[0], normals[1]);
    } else if (normals.size() == 4) {
      const auto p = FourWallPairs({normals[0], normals[1], normals[2], normals[3]});
      pairs.emplace_back(normals[static_cast<size_t>(p[0])], normals[static_cast<size_t>(p[1])]);
      pairs.emplace_back(normals[static_cast<size_t>(p[2])], normals[static_cast<size_t>(p[3])]);
    }
    // a four-wall room mapped from one opposite pair so far is a two-wall room: only
    // the true pair its walls face defines its centre
    const WallPlane* side0 = FindWall(est_walls, e.sides[0][0]);
    if (e.kind == "two-wall" && pairs.size() == 2 && side0) {
      const auto facing = [&](const std::pair<Eigen::Vector3d, Eigen::Vector3d>& p) {
        return std::abs((p.first - p.second).normalized().dot(side0->normal));
      };
      pairs = {facing(pairs[0]) >= facing(pairs[1]) ? pairs[0] : pairs[1]};
    }
    r.matched.push_back({e.id, e.name, e.kind, DefinedDistance(DefinedDirections(pairs), S * e.centre, t->centre)});
  }
  FinishRoomMetrics(&r, true);
  return r;
}

// The LiDAR planes matched to the first wall of each side, facing the way the map's
// wall does, give the reference centre for the room's own anchor.
RoomMetrics LidarRoomErrors(const SlamMap& map, const std::vector<WallPlane>& est_walls,
                            const std::vector<WallPlane>& lidar_walls, const WallMetrics& matched, const Sim3& S) {
  RoomMetrics r;
  r.estimated_rooms = map.rooms.size();
  r.reference_rooms = map.rooms.size();
  for (const SlamMapRoom& e : map.rooms) {
    std::vector<WallPlane> ref;
    for (const auto& side : e.sides) {
      const auto m = std::find_if(matched.matched.begin(), matched.matched.end(),
                                  [&](const WallError& we) { return we.estimate_id == side[0]; });
      const WallPlane* est = FindWall(est_walls, side[0]);
      if (m == matched.matched.end() || !est) break;
      WallPlane p = *FindWall(lidar_walls, m->reference_id);
      if (p.normal.dot(est->normal) < 0) p.normal = -p.normal, p.d = -p.d;
      ref.push_back(p);
    }
    if (ref.size() != e.sides.size()) continue;
    const Eigen::Vector3d anchor = S * e.anchor;
    Eigen::Vector3d centre;
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs{{ref[0].normal, ref[1].normal}};
    if (ref.size() == 2) {
      centre = TwoWallRoomCentre(ref[0].normal, ref[0].d, ref[1].normal, ref[1].d, anchor);
    } else {
      centre = FourWallRoomCentre(ref[0].normal, ref[0].d, ref[1].normal, ref[1].d, ref[2].normal, ref[2].d,
                                  ref[3].normal, ref[3].d, anchor);
      pairs.emplace_back(ref[2].normal, ref[3].normal);
    }
    if (!centre.allFinite()) continue;
    r.matched.push_back({e.id, e.name, e.kind, DefinedDistance(DefinedDirections(pairs), S * e.centre, centre)});
  }
  FinishRoomMetrics(&r, false);
  return r;
}

}  // namespace

RunMetrics EvaluateRun(const std::string& seq_dir, const std::string& run_dir, const RunMetricsOptions& options) {
  options.walls.Check();
  options.planes.Check();
  if (!(options.t_max_diff > 0.0)) throw InputError("--t-max-diff: expected seconds > 0");
  RunMetrics m;
  m.run_dir = run_dir;
  auto folder_name = [](const std::string& dir) {
    std::string n = fs::path(dir).lexically_normal().filename().string();
    if (n.empty() || n == ".") n = fs::path(dir).lexically_normal().parent_path().filename().string();
    return n;
  };
  if (seq_dir.empty() && options.reference_trajectory.empty()) {
    throw InputError("eval: give the sequence folder, or a reference trajectory (--reference-trajectory)");
  }
  m.sequence = !options.sequence_name.empty() ? options.sequence_name : !seq_dir.empty() ? folder_name(seq_dir) : folder_name(run_dir);
  const std::string gt_path =
      !options.reference_trajectory.empty() ? options.reference_trajectory : (fs::path(seq_dir) / "groundtruth.txt").string();
  if (!fs::is_regular_file(gt_path)) {
    throw InputError(gt_path, 0, options.reference_trajectory.empty()
                                     ? "missing: the sequence's ground truth (eval needs a rendered sequence, or --reference-trajectory)"
                                     : "missing: the reference trajectory");
  }
  const std::string stats_path = (fs::path(run_dir) / "stats.json").string();
  nlohmann::json stats;
  try {
    stats = nlohmann::json::parse(ReadFile(stats_path));
    m.mode = stats.at("mode").get<std::string>();
    m.complete = stats.value("complete", true);
    m.frames = stats.at("totals").at("frames").get<size_t>();
    m.tracked = stats.at("totals").at("tracked").get<size_t>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(stats_path, 0, std::string("not mhslam run's stats.json: ") + e.what());
  }
  m.tracked_ratio = m.frames ? static_cast<double>(m.tracked) / static_cast<double>(m.frames) : 0.0;
  const Trajectory gt = ReadTrajectory(gt_path);
  m.path_length_m = gt.PathLength();
  const std::string traj_path = (fs::path(run_dir) / "trajectory.txt").string();
  const std::string kf_path = (fs::path(run_dir) / "keyframes.txt").string();
  const Trajectory est = ReadTrajectory(traj_path);
  Sim3 S = Sim3();
  bool aligned = false;
  if (est.size() == 0) {
    m.notes.push_back(traj_path + ": no tracked frame");
  } else {
    Sim3 S_ate;
    Association pairs;
    m.ate_se3 = Ate(gt, est, AlignmentMode::kSE3, gt_path, traj_path, options.t_max_diff, &m.notes, &S_ate, &pairs);
    aligned = m.ate_se3.has_value();
    if (aligned) {
      m.aligned_trajectory = ApplyAlignment(S_ate, est);
      S = PoseAlignment(gt, est, pairs);
      m.map_alignment = S;
    }
    m.ate_sim3 = Ate(gt, est, AlignmentMode::kSim3, gt_path, traj_path, options.t_max_diff, &m.notes);
    RpeOptions ro;
    ro.delta = options.rpe_delta_m;
    ro.delta_unit = DeltaUnit::kMeters;
    ro.association.t_max_diff = options.t_max_diff;
    try {
      const RpeResult r = ComputeRpe(gt, est, ro, gt_path, traj_path);
      m.rpe_translation_m = r.translation;
      m.rpe_rotation_deg = r.rotation_deg;
    } catch (const InputError& e) {
      m.notes.push_back("RPE per " + std::to_string(options.rpe_delta_m) + " m: " + e.message());
    }
    try {
      const ScaleDriftResult d = ComputeScaleDrift(gt, est, options.rpe_delta_m, ro.association, gt_path, traj_path);
      ScaleDriftFigures f;
      f.pairs = d.ratios.size();
      f.median = d.stats.median;
      f.p5 = d.p5;
      f.p95 = d.p95;
      f.min = d.stats.min;
      f.max = d.stats.max;
      f.worst_ratio = d.ratios[d.worst];
      f.worst_time_s = d.stamps[d.worst] - (gt.has_stamps() ? gt.stamps.front() : 0.0);
      m.scale_drift = f;
    } catch (const InputError& e) {
      m.notes.push_back("scale per " + std::to_string(options.rpe_delta_m) + " m: " + e.message());
    }
  }
  if (fs::is_regular_file(kf_path)) {
    const Trajectory kfs = ReadTrajectory(kf_path);
    if (kfs.size() > 0) {
      m.ate_keyframes_se3 = Ate(gt, kfs, AlignmentMode::kSE3, gt_path, kf_path, options.t_max_diff, &m.notes);
      m.ate_keyframes_sim3 = Ate(gt, kfs, AlignmentMode::kSim3, gt_path, kf_path, options.t_max_diff, &m.notes);
    }
  }

  // The map, in the reference frame through the poses' alignment (positions and
  // orientations: PoseAlignment), not the ATE's positions-only one, which leaves the
  // roll about a corridor walk to the noise.
  const std::string map_path = (fs::path(run_dir) / "map.yaml").string();
  const std::string gt_map_path = seq_dir.empty() ? std::string() : (fs::path(seq_dir) / "gt_map.yaml").string();
  const bool have_gt_map = !gt_map_path.empty() && fs::is_regular_file(gt_map_path);
  if (fs::is_regular_file(map_path) && aligned) {
    const SlamMap map = ReadSlamMap(map_path);
    std::optional<GtMap> truth;
    if (have_gt_map) truth = ReadGtMap(gt_map_path);
    std::vector<int> mapped;  // the ids of the markers the map has
    for (const SlamMapMarker& e : map.markers) mapped.push_back(e.id);
    std::vector<double> pos, ang;
    if (truth) {
      m.gt_markers = truth->markers.size();
      for (const SlamMapMarker& e : map.markers) {
        const auto t = std::find_if(truth->markers.begin(), truth->markers.end(), [&](const GtMarker& g) { return g.id == e.id; });
        if (t == truth->markers.end()) {
          m.notes.push_back("marker " + std::to_string(e.id) + " is mapped but not in gt_map.yaml");
          continue;
        }
        const Pose3 T = S.Apply(e.T_w_m);
        MarkerError me;
        me.id = e.id;
        me.position_m = (T.translation() - t->T_w_m.translation()).norm();
        me.angle_deg = RotationDeg(T.linear().transpose() * t->T_w_m.linear());
        me.normal_deg = std::acos(std::clamp(T.linear().col(2).dot(t->T_w_m.linear().col(2)), -1.0, 1.0)) * 180.0 / M_PI;
        m.markers.push_back(me);
        pos.push_back(me.position_m);
        ang.push_back(me.angle_deg);
      }
      if (!pos.empty()) {
        m.marker_position_m = ComputeStatistics(pos);
        m.marker_angle_deg = ComputeStatistics(ang);
      }
    }
    m.map_walls = map.walls.size();
    std::vector<WallPlane> est_walls;
    for (const WallPlane& w : map.walls) {
      WallPlane a = w;
      a.normal = S.rotation * w.normal;
      a.centre = S * w.centre;
      a.d = -a.normal.dot(a.centre);
      est_walls.push_back(a);
    }
    if (!map.walls.empty()) {
      if (truth) m.walls_truth = AssociateWallsByMarkers(GtWallPlanes(*truth), est_walls, mapped);
      const std::string lidar =
          !options.reference_cloud.empty() ? options.reference_cloud
          : seq_dir.empty()                ? std::string()
                                           : (fs::path(seq_dir) / "lidar.pcd").string();
      if (!options.reference_cloud.empty() && !fs::is_regular_file(lidar)) {
        throw InputError(lidar, 0, "missing: the reference cloud");
      }
      if (lidar.empty()) {
        m.notes.push_back("no reference cloud (--reference-cloud): no LiDAR wall comparison");
      } else if (fs::is_regular_file(lidar)) {
        const std::vector<WallPlane> lidar_walls = LidarWallPlanes(lidar, options.planes, options.lidar_wall_sample_step_m);
        m.walls_lidar = MatchWalls(lidar_walls, est_walls, options.walls);
        if (!map.rooms.empty()) m.rooms_lidar = LidarRoomErrors(map, est_walls, lidar_walls, *m.walls_lidar, S);
      } else {
        m.notes.push_back(lidar + ": missing, no LiDAR wall comparison");
      }
    } else {
      m.notes.push_back("the map has no walls (baseline mode): no wall comparison");
    }
    m.map_rooms = map.rooms.size();
    if (truth && !map.rooms.empty()) m.rooms_truth = TruthRoomErrors(map, est_walls, *truth, mapped, S);
  } else if (!aligned) {
    m.notes.push_back("no trajectory alignment: the map is not compared");
  }
  return m;
}

std::string FormatRunMetricsJson(const RunMetrics& m) {
  nlohmann::json j;
  j["version"] = 1;
  j["sequence"] = m.sequence;
  j["mode"] = m.mode;
  j["run"] = m.run_dir;
  j["complete"] = m.complete;
  j["frames"] = m.frames;
  j["tracked"] = m.tracked;
  j["tracked_ratio"] = m.tracked_ratio;
  j["path_length_m"] = m.path_length_m;
  auto ate = [](const std::optional<AteFigures>& a) {
    if (!a) return nlohmann::json(nullptr);
    nlohmann::json o = StatsJson(a->stats);
    o["scale"] = a->scale;
    return o;
  };
  j["ate"] = {{"se3", ate(m.ate_se3)},
              {"sim3", ate(m.ate_sim3)},
              {"keyframes_se3", ate(m.ate_keyframes_se3)},
              {"keyframes_sim3", ate(m.ate_keyframes_sim3)}};
  if (m.ate_se3 && m.path_length_m > 0) j["ate"]["se3_percent_of_path"] = 100.0 * m.ate_se3->stats.rmse / m.path_length_m;
  if (m.map_alignment) {
    const Eigen::Quaterniond q(m.map_alignment->rotation);
    const Eigen::Vector3d& t = m.map_alignment->translation;
    j["map_alignment"] = {{"quaternion_xyzw", {q.x(), q.y(), q.z(), q.w()}}, {"translation", {t.x(), t.y(), t.z()}}};
  }
  j["rpe_per_m"] = {{"translation_m", m.rpe_translation_m ? StatsJson(*m.rpe_translation_m) : nlohmann::json(nullptr)},
                    {"rotation_deg", m.rpe_rotation_deg ? StatsJson(*m.rpe_rotation_deg) : nlohmann::json(nullptr)}};
  if (m.scale_drift) {
    const ScaleDriftFigures& d = *m.scale_drift;
    j["scale_per_m"] = {{"pairs", d.pairs}, {"median", d.median}, {"p5", d.p5}, {"p95", d.p95}, {"min", d.min},
                        {"max", d.max}, {"worst", {{"ratio", d.worst_ratio}, {"time_s", d.worst_time_s}}}};
  } else {
    j["scale_per_m"] = nullptr;
  }
  nlohmann::json markers = nlohmann::json::array();
  for (const MarkerError& e : m.markers) {
    markers.push_back({{"id", e.id}, {"position_m", e.position_m}, {"angle_deg", e.angle_deg}, {"normal_deg", e.normal_deg}});
  }
  j["markers"] = {{"truth", m.gt_markers},
                  {"mapped", m.markers.size()},
                  {"position_m", m.marker_position_m ? StatsJson(*m.marker_position_m) : nlohmann::json(nullptr)},
                  {"angle_deg", m.marker_angle_deg ? StatsJson(*m.marker_angle_deg) : nlohmann::json(nullptr)},
                  {"each", markers}};
  j["walls"] = {{"map", m.map_walls},
                {"truth", m.walls_truth ? WallsJson(*m.walls_truth) : nlohmann::json(nullptr)},
                {"lidar", m.walls_lidar ? WallsJson(*m.walls_lidar) : nlohmann::json(nullptr)}};
  j["rooms"] = {{"map", m.map_rooms},
                {"truth", m.rooms_truth ? RoomsJson(*m.rooms_truth) : nlohmann::json(nullptr)},
                {"lidar", m.rooms_lidar ? RoomsJson(*m.rooms_lidar) : nlohmann::json(nullptr)}};
  j["notes"] = m.notes;
  return j.dump(1) + "\n";
}

std::string FormatRunMetricsText(const RunMetrics& m) {
  char buf[512];
  std::string out;
  std::snprintf(buf, sizeof(buf), "%s (%s)%s: %zu frames, %zu tracked (%.1f %%), path %.2f m\n", m.sequence.c_str(),
                m.mode.c_str(), m.complete ? "" : " [incomplete run]", m.frames, m.tracked, 100.0 * m.tracked_ratio,
                m.path_length_m);
  out += buf;
  auto ate = [&](const char* what, const std::optional<AteFigures>& a, bool scale) {
    if (!a) return;
    std::snprintf(buf, sizeof(buf), "  ATE %-16s rmse %.4f m  std %.4f  median %.4f  max %.4f  (%zu poses)", what,
                  a->stats.rmse, a->stats.std, a->stats.median, a->stats.max, a->stats.count);
    out += buf;
    if (scale) {
      std::snprintf(buf, sizeof(buf), "  scale %.4f", a->scale);
      out += buf;
    }
    if (m.path_length_m > 0) {
      std::snprintf(buf, sizeof(buf), "  = %.2f %% of the path", 100.0 * a->stats.rmse / m.path_length_m);
      out += buf;
    }
    out += "\n";
  };
  ate("SE(3)", m.ate_se3, false);
  ate("Sim(3)", m.ate_sim3, true);
  ate("keyframes SE(3)", m.ate_keyframes_se3, false);
  ate("keyframes Sim(3)", m.ate_keyframes_sim3, true);
  if (m.rpe_translation_m) {
    std::snprintf(buf, sizeof(buf), "  RPE per m         rmse %.4f m  %.3f deg  (%zu pairs)\n", m.rpe_translation_m->rmse,
                  m.rpe_rotation_deg->rmse, m.rpe_translation_m->count);
    out += buf;
  }
  if (m.scale_drift) {
    const ScaleDriftFigures& d = *m.scale_drift;
    std::snprintf(buf, sizeof(buf),
                  "  scale per m       median %.3f  5-95 %% %.3f-%.3f  farthest from 1: %.3f at %.1f s  (%zu pairs)\n",
                  d.median, d.p5, d.p95, d.worst_ratio, d.worst_time_s, d.pairs);
    out += buf;
  }
  if (m.marker_position_m) {
    std::snprintf(buf, sizeof(buf), "  markers %zu of %zu mapped: position median %.4f max %.4f m, angle median %.2f max %.2f deg\n",
                  m.markers.size(), m.gt_markers, m.marker_position_m->median, m.marker_position_m->max,
                  m.marker_angle_deg->median, m.marker_angle_deg->max);
    out += buf;
  }
  auto walls = [&](const char* what, const std::optional<WallMetrics>& w) {
    if (!w) return;
    std::snprintf(buf, sizeof(buf), "  walls vs %-6s %zu matched of %zu (map %zu): median angle %s deg, offset %s m, rms %s m\n",
                  what, w->matched.size(), w->reference_walls, w->estimated_walls,
                  w->median_angle_deg ? std::to_string(*w->median_angle_deg).c_str() : "n/a",
                  w->median_offset_m ? std::to_string(*w->median_offset_m).c_str() : "n/a",
                  w->median_rms_m ? std::to_string(*w->median_rms_m).c_str() : "n/a");
    out += buf;
    if (w->by_markers) {
      std::snprintf(buf, sizeof(buf), "                    by markers: %zu labelled walls reached; %zu split, %zu mixed, %zu unlabelled\n",
                    w->reached_walls, w->split_walls, w->mixed_walls, w->unlabelled_walls);
      out += buf;
    }
  };
  walls("truth", m.walls_truth);
  walls("LiDAR", m.walls_lidar);
  auto rooms = [&](const char* what, const std::optional<RoomMetrics>& r) {
    if (!r) return;
    std::snprintf(buf, sizeof(buf), "  rooms vs %-6s %zu matched of %zu (map %zu): centre median %s m, max %s m\n", what,
                  r->matched.size(), r->reference_rooms, r->estimated_rooms,
                  r->median_centre_m ? std::to_string(*r->median_centre_m).c_str() : "n/a",
                  r->max_centre_m ? std::to_string(*r->max_centre_m).c_str() : "n/a");
    out += buf;
    if (r->reached_rooms) {
      std::snprintf(buf, sizeof(buf), "                    %zu rooms reached (two opposite walls with mapped markers)\n",
                    *r->reached_rooms);
      out += buf;
    }
  };
  rooms("truth", m.rooms_truth);
  rooms("LiDAR", m.rooms_lidar);
  for (const std::string& n : m.notes) out += "  note: " + n + "\n";
  return out;
}

}  // namespace mhslam::eval
