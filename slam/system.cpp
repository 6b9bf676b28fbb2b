#include "slam/system.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <functional>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <unordered_map>

#include <opencv2/calib3d.hpp>

#include "core/error.h"
#include "slam/marker_consistency.h"
#include "slam/rolling_shutter.h"
#include "slam/se3.h"

namespace mhslam::slam {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// T_c_w from OpenCV's PnP output (Rodrigues vector, translation).
Pose3 PoseFromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Pose3 T = Pose3::Identity();
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) T.linear()(a, b) = R(a, b);
    T.translation()[a] = tvec.at<double>(a);
  }
  return T;
}

// The best and second-best descriptor distances seen, for the ratio test.
struct BestTwo {
  int best = 256, second = 256, index = -1;
  void Add(int d, int i) {
    if (d < best) {
      second = best;
      best = d;
      index = i;
    } else if (d < second) {
      second = d;
    }
  }
  bool Passes(int threshold, double ratio) const { return index >= 0 && best <= threshold && best <= ratio * second; }
};

// Linear (DLT) triangulation of bearings b1, b2 (z = 1) seen by cameras T1, T2 (T_c_w).
bool TriangulateDlt(const Pose3& T1, const Eigen::Vector3d& b1, const Pose3& T2, const Eigen::Vector3d& b2,
                    Eigen::Vector3d* X) {
  const Eigen::Matrix<double, 3, 4> P1 = T1.matrix().topRows<3>(), P2 = T2.matrix().topRows<3>();
  Eigen::Matrix4d A;
  A.row(0) = b1.x() * P1.row(2) - P1.row(0);
  A.row(1) = b1.y() * P1.row(2) - P1.row(1);
  A.row(2) = b2.x() * P2.row(2) - P2.row(0);
  A.row(3) = b2.y() * P2.row(2) - P2.row(1);
  const Eigen::JacobiSVD<Eigen::Matrix4d> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (std::abs(h(3)) < 1e-12) return false;
  *X = h.head<3>() / h(3);
  return (T1 * *X).z() > 0 && (T2 * *X).z() > 0;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

const char* TrackStateName(TrackState s) {
  switch (s) {
    case TrackState::kNotInitialised: return "not_initialised";
    case TrackState::kTracking: return "tracking";
    case TrackState::kLost: return "lost";
  }
  return "?";
}

void SlamOptions::Check() const {
  orb.Check();
  markers.Check();
  if (!(keyframe_ratio > 0.0 && keyframe_ratio < 1.0)) throw InputError("keyframe_ratio must be in (0, 1)");
  if (!(max_keyframe_gap_s > 0.0)) throw InputError("max_keyframe_gap_s must be > 0");
  if (min_inliers < 6) throw InputError("min_inliers must be >= 6");
  if (!(max_speed_mps > 0.0) || !(max_turn_dps > 0.0)) throw InputError("max_speed_mps and max_turn_dps must be > 0");
  if (!(short_loss_s >= 0.0)) throw InputError("short_loss_s must be >= 0");
  if (!(scale_min_parallax_deg > 0.0)) throw InputError("scale_min_parallax_deg must be > 0");
  if (!(single_view_min_side_px >= 0.0)) throw InputError("single_view_min_side_px must be >= 0");
  if (!(marker_views_max_error_px > 0.0)) throw InputError("marker_views_max_error_px must be > 0");
  if (ambiguous_marker_views < 2 || ambiguous_marker_max_points < 0) {
    throw InputError("ambiguous_marker_views must be >= 2, ambiguous_marker_max_points >= 0");
  }
  if (!(init_fallback_marker_side_px <= init_min_marker_side_px) || !(init_max_wait_s >= 0.0)) {
    throw InputError("init_fallback_marker_side_px must be <= init_min_marker_side_px, init_max_wait_s >= 0");
  }
  walls.Check();
  room_layer.Check();
  if (!(new_point_min_depth_ratio >= 0.0 && new_point_min_depth_ratio < 1.0)) {
    throw InputError("new_point_min_depth_ratio must be in [0, 1)");
  }
  if (rolling_shutter && rolling_shutter_flow) {
    throw InputError("slam options rolling_shutter and rolling_shutter_flow are two ways to the same compensation: "
                     "choose one");
  }
  if (!(pose_floor_accel >= 0.0)) {
    throw InputError("slam option pose_floor_accel must be >= 0 (0: off), got " + std::to_string(pose_floor_accel));
  }
  if (!(keyframe_marker_max_turn_deg >= 0.0)) {
    throw InputError("slam option keyframe_marker_max_turn_deg must be >= 0 (0: off), got " +
                     std::to_string(keyframe_marker_max_turn_deg));
  }
  if (ba.marker_hold_min_points < 0) {
    throw InputError("slam option ba.marker_hold_min_points must be >= 0 (0: off), got " +
                     std::to_string(ba.marker_hold_min_points));
  }
  if (!(max_track_deviation_m > 0.0) || !(max_track_deviation_deg > 0.0)) {
    throw InputError("max_track_deviation_m and _deg must be > 0");
  }
  if (loop_min_keyframes < 1 || !(loop_min_side_px >= 0.0)) {
    throw InputError("loop_min_keyframes must be >= 1 and loop_min_side_px >= 0");
  }
  if (!(loop_max_correction_m > 0.0) || !(loop_max_correction_ratio >= 0.0) || !(loop_max_correction_deg > 0.0) ||
      !(loop_supported_correction_factor >= 1.0)) {
    throw InputError(
        "loop_max_correction_m and _deg must be > 0, loop_max_correction_ratio >= 0, loop_supported_correction_factor >= 1");
  }
  if (vocabulary_keyframes < 2 || loop_keypoint_consistency < 1 || loop_keypoint_min_inliers < 6 || loop_keypoint_verify < 1) {
    throw InputError("vocabulary_keyframes must be >= 2, loop_keypoint_consistency, _verify >= 1, loop_keypoint_min_inliers >= 6");
  }
  vocabulary.Check();
  if (!(frame_to_frame_max_s >= 0.0) || frame_to_frame_min_inliers < 6 || !(frame_to_frame_radius_px > 0.0) ||
      !(frame_to_frame_keyframe_s >= 0.0) || !(frame_to_frame_centre_sigma_m > 0.0)) {
    throw InputError("frame_to_frame_max_s and _keyframe_s must be >= 0, _min_inliers >= 6, _radius_px and _centre_sigma_m > 0");
  }
  if (!(reloc_probation_s >= 0.0) || !(reloc_alias_radius_m >= 0.0)) {
    throw InputError("reloc_probation_s and reloc_alias_radius_m must be >= 0");
  }
  if (!(backtrack_max_s >= 0.0) || !(backtrack_delay_s >= 0.0) || backtrack_min_inliers < 6) {
    throw InputError("backtrack_max_s and _delay_s must be >= 0, backtrack_min_inliers >= 6");
  }
}

struct System::Impl {
  CameraCalibration calib;
  SlamOptions opt;
  PinholeCamera cam;
  ScalePyramid pyramid;
  Map map;
  std::vector<FrameResult> results;
  std::vector<TrackedMatch> recorded_matches;  // SlamOptions::record_matches
  TrackState state = TrackState::kNotInitialised;

  Pose3 last_T_c_w = Pose3::Identity();
  std::optional<Pose3> velocity;   // T_c_w(k) * T_c_w(k-1)^-1
  // The angular rates (rolling_shutter.h) of velocity and of the frame step before it
  // (zero if velocity is the first step after a start); valid while velocity is.
  Eigen::Vector3d angular_rate = Eigen::Vector3d::Zero(), previous_angular_rate = Eigen::Vector3d::Zero();
  std::vector<int> last_matches;   // map point ids matched in the last tracked frame
  int ref_kf = -1, last_kf = -1;
  double last_kf_stamp = 0.0;
  int last_kf_index = -1;
  std::vector<int> recent_points;
  std::vector<int> local_kfs, local_points;
  std::set<int> local_kf_set;
  std::vector<int> point_tag;      // per map point: frame index it was last put in a list
  struct InitReference {
    int index;
    double stamp;
    FrameFeatures features;
  };
  std::optional<InitReference> init_ref;  // two-view initialisation's first view
  std::optional<InitReference> marker_init_ref;  // InitialiseFromMarkerViews' first view
  bool metric = true;                     // false after a two-view start until a marker fixes the scale
  int resets = 0;
  int loaded_keyframes = 0;  // System::LoadMap
  double last_tracked_stamp = 0.0;
  std::optional<double> first_marker_stamp;  // first marker seen while initialising (since the last reset)
  std::optional<double> first_candidate_stamp;  // first marker that could start the map (since the last reset)
  int tag = 0;

  Impl(const CameraCalibration& c, const SlamOptions& o)
      : calib(c), opt(o), cam(c), pyramid(o.orb.levels, o.orb.scale), ba_options(o.ba) {
    ba_options.walls = o.semantic;
    ba_options.wall_sigma_angle_deg = o.walls.sigma_angle_deg;
    ba_options.wall_sigma_offset_m = o.walls.sigma_offset_m;
    ba_options.wall_full_weight_side_px = o.walls.full_weight_side_px;
    ba_options.point_on_wall = o.semantic && o.walls.point_on_wall;
    ba_options.point_wall_sigma_m = o.walls.point_sigma_m;
    ba_options.point_wall_max_distance_m = o.walls.point_max_distance_m;
    ba_options.point_wall_reach_m = o.walls.point_max_reach_m;
    ba_options.rooms = o.semantic && o.rooms && o.room_layer.enabled;
    ba_options.room_sigma_centre_m = o.room_layer.sigma_centre_m;
    ba_options.room_centre_chi2 = o.room_layer.centre_chi2;
    ba_options.room_structure = o.room_layer.structure;
    ba_options.room_sigma_structure_deg = o.room_layer.sigma_structure_deg;
  }
  LocalBaOptions ba_options;  // opt.ba with the semantic layer's walls on or off
  std::optional<std::pair<Pose3, double>> floor_prior;  // TrackFrameWith -> Refine (SlamOptions::pose_floor_accel)

  // ------------------------------------------------------------------ helpers
  int NextTag() { return ++tag; }
  bool Tagged(int p, int t) {
    if (static_cast<size_t>(p) >= point_tag.size()) point_tag.resize(static_cast<size_t>(map.num_points()) + 1024, 0);
    if (point_tag[static_cast<size_t>(p)] == t) return true;
    point_tag[static_cast<size_t>(p)] = t;
    return false;
  }

  int PredictLevel(double dist, double max_dist) const {
    const int level = static_cast<int>(std::ceil(std::log(max_dist / dist) / std::log(opt.orb.scale)));
    return std::clamp(level, 0, pyramid.levels() - 1);
  }

  // A mapped marker in the old part of the map: seen again, it closes a loop.
  // Old means: its last observation is at least loop_min_keyframes keyframes back, and
  // none of the keyframes that saw it is covisible with the tracking reference keyframe
  // (by points or markers) or in the local map (its spatial neighbours: a revisit with
  // drift small enough for tracking to take it up is left to tracking).
  bool LoopPending(const MapMarker& mm) const {
    if (!opt.loop_closing || !opt.marker_loops || !metric || !mm.valid || mm.observations.empty() || last_kf < 0 || ref_kf < 0) return false;
    if (loop_released.count(mm.id)) return false;
    if (mm.observations.back().keyframe < segment_start_kf) return true;  // seen before a re-start only
    if (last_kf - mm.observations.back().keyframe < opt.loop_min_keyframes) return false;
    const KeyFrame& ref = map.keyframe(ref_kf);
    return std::none_of(mm.observations.begin(), mm.observations.end(), [&](const MarkerObservationRef& o) {
      return o.keyframe == ref_kf || ref.covisible.count(o.keyframe) > 0 || local_kf_set.count(o.keyframe) > 0;
    });
  }
  // Whether tracking may use a marker: mapped, and not held out in this frame.
  bool Usable(const MapMarker* mm) const { return mm && mm->valid && !held_markers.count(mm->id); }
  std::set<int> held_markers;  // old markers tracking does not use in this frame

  // The old markers in view to hold out of tracking: all of them after a loss, else
  // those whose poses (either IPPE solution) are farther from the prediction than a
  // camera moves in a frame: tracking takes up a small drift, a loop closes a large one.
  void HoldOldMarkers(const FrameFeatures& f, const Pose3& pred, bool continuous) {
    held_markers.clear();
    for (const auto& m : f.markers) {
      const MapMarker* mm = map.FindMarker(m.id);
      if (!mm || !LoopPending(*mm)) continue;
      const Pose3 T_m_w = mm->T_w_m.inverse();
      if (!continuous || (Jumps(m.T_c_m[0] * T_m_w, pred, 1.0) && Jumps(m.T_c_m[1] * T_m_w, pred, 1.0))) {
        held_markers.insert(m.id);
      }
    }
  }
  int segment_start_kf = -1;                                // the latest re-started segment's first keyframe
  // A segment re-started from two views (SlamOptions::bridge) takes its scale from the
  // speed the camera had; the first marker its keyframes see with parallax gives the
  // true one (FixSegmentScale). True until then, or until tracking is lost and resumes.
  bool segment_unscaled = false;
  Eigen::Vector3d world_velocity = Eigen::Vector3d::Zero();  // camera centre, m/s, smoothed over tracked frames

  // Where the camera is guessed to be at `stamp` after a loss: the last tracked pose,
  // moved on at the velocity it had (for at most bridge_max_extrapolation_s).
  Pose3 BridgePose(double stamp) const {
    Pose3 T_w_c = last_T_c_w.inverse();
    T_w_c.translation() += world_velocity * std::clamp(stamp - last_tracked_stamp, 0.0, opt.bridge_max_extrapolation_s);
    return T_w_c.inverse();
  }

  // SlamOptions::bridge: a new segment of the map from this frame, or false.
  bool Bridge(const FrameFeatures& f, int index, double stamp, FrameResult* r) {
    int best = -1;  // an unambiguous marker not mapped yet
    for (size_t j = 0; j < f.markers.size(); ++j) {
      const auto& m = f.markers[j];
      const MapMarker* mm = map.FindMarker(m.id);
      if ((mm && mm->valid) || m.Ratio() < opt.markers.min_ratio || m.side_px < opt.init_fallback_marker_side_px) continue;
      if (best < 0 || m.side_px > f.markers[static_cast<size_t>(best)].side_px) best = static_cast<int>(j);
    }
    if (best >= 0) {
      segment_start_kf = map.num_keyframes();
      segment_unscaled = false;  // the marker's pose is metric
      CreateKeyFrame(f, index, stamp, BridgePose(stamp), std::vector<int>(f.size(), -1));
      map.keyframe(last_kf).segment_start = true;
      r->keyframe = true;
      init_ref.reset();
      return true;
    }
    if (world_velocity.norm() < 0.05) return false;  // no speed to scale two views by
    return InitialiseTwoView(f, index, stamp, r, true);
  }

  // Marker corners of the mapped markers in view; `point_weight` is the sum of the
  // point observations' inverse variances (for the UcoSLAM marker weighting).
  void MarkerObservations(const FrameFeatures& f, std::vector<PoseObservation>* obs, double point_weight = 0.0) {
    int n = 0;
    for (const auto& m : f.markers) {
      const MapMarker* mm = map.FindMarker(m.id);
      n += Usable(mm) ? 1 : 0;
    }
    const double base = 1.0 / (opt.ba.marker_sigma_px * opt.ba.marker_sigma_px);
    const double weight = MarkerCornerWeight(opt.ba, point_weight, n) / base;
    for (size_t j = 0; j < f.markers.size(); ++j) {
      const MapMarker* m = map.FindMarker(f.markers[j].id);
      if (!Usable(m)) continue;
      const auto corners = m->CornersWorld();
      for (int k = 0; k < 4; ++k) {
        obs->push_back({corners[static_cast<size_t>(k)], f.markers[j].corners_undistorted[static_cast<size_t>(k)],
                        base, weight, false});
      }
    }
  }

  // Whether pose T is farther from the prediction than a camera moves in a frame
  // (max_marker_jump_m / _deg, times `factor`).
  bool Jumps(const Pose3& T, const Pose3& pred, double factor) const {
    const Pose3 d = T * pred.inverse();
    return d.translation().norm() > factor * opt.max_marker_jump_m ||
           RotationAngle(d.linear()) > factor * opt.max_marker_jump_deg * M_PI / 180.0;
  }

  // Sum of capped marker-corner chi-square errors of a pose.
  double MarkerScore(const std::vector<PoseObservation>& obs, const Pose3& T) const {
    double s = 0.0;
    for (const auto& o : obs) {
      const Eigen::Vector3d p = T * o.X_w;
      s += p.z() <= 1e-3 ? 100.0 : std::min(100.0, (o.uv - cam.Project(p)).squaredNorm() * o.inv_sigma2);
    }
    return s;
  }

  // The best of the prediction and the poses each mapped marker's IPPE solutions imply.
  // Without a trusted prediction (after a loss) only unambiguous marker views count,
  // and *trusted is set when one was found.
  // Whether the camera can have moved from the last tracked pose to T by `stamp`.
  bool Reachable(const Pose3& T, double stamp) const {
    const double dt = std::max(0.0, stamp - last_tracked_stamp);
    const Pose3 d = T * last_T_c_w.inverse();
    return (T.inverse().translation() - last_T_c_w.inverse().translation()).norm() <= opt.max_speed_mps * dt + 0.1 &&
           RotationAngle(d.linear()) <= (opt.max_turn_dps * dt + 5.0) * M_PI / 180.0;
  }

  Pose3 BestMarkerPose(const FrameFeatures& f, const std::vector<PoseObservation>& mobs, const Pose3& pred,
                       bool have_prediction, double stamp, bool* trusted) const {
    Pose3 best = pred;
    double best_score = have_prediction ? MarkerScore(mobs, pred) : 1e300;
    *trusted = have_prediction;
    const bool short_loss = !have_prediction && metric && stamp - last_tracked_stamp <= opt.short_loss_s;
    for (const auto& m : f.markers) {
      const MapMarker* mm = map.FindMarker(m.id);
      if (!Usable(mm)) continue;
      const bool unambiguous = m.Ratio() >= opt.markers.min_ratio;
      int only = -1;  // lost briefly: the one solution the camera can have reached, if one
      if (!have_prediction && !unambiguous) {
        if (!short_loss) continue;
        const bool r0 = Reachable(m.T_c_m[0] * mm->T_w_m.inverse(), stamp);
        const bool r1 = Reachable(m.T_c_m[1] * mm->T_w_m.inverse(), stamp);
        if (r0 == r1) continue;
        only = r0 ? 0 : 1;
      }
      for (int s = 0; s < 2; ++s) {
        if (!have_prediction && s != (only >= 0 ? only : 0)) continue;
        const Pose3 T = m.T_c_m[static_cast<size_t>(s)] * mm->T_w_m.inverse();
        if (have_prediction) {
          // A camera does not jump: far from the prediction is the flipped solution.
          if (Jumps(T, pred, 1.0)) continue;
        }
        const double score = MarkerScore(mobs, T);
        if (score < best_score) {
          best_score = score;
          best = T;
          *trusted = true;
        }
      }
    }
    return best;
  }

  // With loop closing, a keyframe of the old part of the map (loop_min_keyframes back, not
  // covisible with the tracking reference): a revisit there is left to loop closure, which
  // corrects the drift, rather than taken up by tracking's spatial neighbours, which would
  // join the drifted part to the old one where the camera is and nowhere else.
  bool OldPlace(int k) const {
    if (!opt.loop_closing || ref_kf < 0 || k == ref_kf || last_kf - k < opt.loop_min_keyframes) return false;
    return map.keyframe(ref_kf).covisible.count(k) == 0;
  }

  // Local keyframes (those sharing the seed points, and their neighbours) and their points.
  void UpdateLocalMap(const std::vector<int>& seeds, const FrameFeatures& f, const Pose3& T_c_w) {
    std::map<int, int> count;
    for (int p : seeds) {
      if (p < 0 || map.point(p).bad) continue;
      for (const auto& [k, idx] : map.point(p).observations) ++count[k];
    }
    if (count.empty()) {
      // No point in common: the keyframes that saw the markers in view, and the last one.
      for (const auto& m : f.markers) {
        const MapMarker* mm = map.FindMarker(m.id);
        if (!mm || !mm->valid) continue;
        for (const auto& o : mm->observations) count[o.keyframe] += 1;
      }
      if (last_kf >= 0) count[last_kf] += 1000;
    }
    std::vector<std::pair<int, int>> order;
    for (const auto& [k, c] : count) {
      if (!map.keyframe(k).bad) order.emplace_back(-c, k);
    }
    std::sort(order.begin(), order.end());
    local_kfs.clear();
    for (const auto& [c, k] : order) {
      if (local_kfs.size() >= 40) break;
      local_kfs.push_back(k);
    }
    if (!local_kfs.empty()) ref_kf = local_kfs.front();
    const size_t direct = local_kfs.size();
    for (size_t i = 0; i < direct && local_kfs.size() < 60; ++i) {
      for (int n : map.keyframe(local_kfs[i]).BestCovisible(10)) {
        if (std::find(local_kfs.begin(), local_kfs.end(), n) == local_kfs.end()) local_kfs.push_back(n);
      }
    }
    // Spatial neighbours: keyframes near the pose looking the same way, even when the
    // covisibility graph does not link them (after a turn or a relocalisation).
    const Pose3 T_w_c = T_c_w.inverse();
    const Eigen::Vector3d axis = T_w_c.linear().col(2);
    std::vector<std::pair<double, int>> near;
    for (int k = 0; k < map.num_keyframes(); ++k) {
      const KeyFrame& kf = map.keyframe(k);
      if (kf.bad) continue;
      const Pose3 T = kf.T_c_w.inverse();
      const double d = (T.translation() - T_w_c.translation()).norm();
      if (d < opt.spatial_neighbour_m && T.linear().col(2).dot(axis) > 0.7) near.emplace_back(d, k);
    }
    std::sort(near.begin(), near.end());
    int added = 0;
    for (const auto& [d, k] : near) {
      if (added >= opt.spatial_neighbours) break;
      if (std::find(local_kfs.begin(), local_kfs.end(), k) != local_kfs.end()) continue;
      if (OldPlace(k)) continue;
      local_kfs.push_back(k);
      ++added;
    }
    if (opt.loop_closing) local_kf_set = std::set<int>(local_kfs.begin(), local_kfs.end());  // for LoopPending
    local_points = PointsOf(local_kfs);
  }

  // The good map points of the keyframes `kfs`, each once, in their order.
  template <typename KeyFrameIds>
  std::vector<int> PointsOf(const KeyFrameIds& kfs) {
    std::vector<int> points;
    const int t = NextTag();
    for (int k : kfs) {
      for (int p : map.keyframe(k).point_of) {
        if (p >= 0 && !map.point(p).bad && !Tagged(p, t)) points.push_back(p);
      }
    }
    return points;
  }

  // Matches map points to keypoints by projection; returns the points predicted in view.
  int SearchByProjection(const FrameFeatures& f, const FeatureGrid& grid, const std::vector<int>& points,
                         const Pose3& T_c_w, double radius, std::vector<int>* matches, bool count_visible) {
    const Eigen::Vector3d Ow = T_c_w.inverse().translation();
    const int t = NextTag();
    for (int p : *matches) {
      if (p >= 0) Tagged(p, t);
    }
    std::vector<int> cand;
    int in_view = 0;
    for (int p : points) {
      MapPoint& mp = map.point(p);
      if (mp.bad || Tagged(p, t)) continue;
      const Eigen::Vector3d pc = T_c_w * mp.position;
      if (pc.z() < 0.05) continue;
      const Eigen::Vector2d uv = cam.Project(pc);
      if (!cam.Inside(uv)) continue;
      const Eigen::Vector3d po = mp.position - Ow;
      const double dist = po.norm();
      if (dist < 0.8 * mp.min_distance || dist > 1.2 * mp.max_distance) continue;
      if (po.dot(mp.normal) < 0.5 * dist) continue;
      ++in_view;
      if (count_visible) ++mp.visible;
      const int level = PredictLevel(dist, mp.max_distance);
      grid.Query(f.points, uv.x(), uv.y(), radius * pyramid.scale[static_cast<size_t>(level)], &cand);
      int best = 256, best2 = 256, best_i = -1, best_level = -1, best_level2 = -1;
      for (int i : cand) {
        if ((*matches)[static_cast<size_t>(i)] >= 0) continue;
        const int oct = f.octave[static_cast<size_t>(i)];
        if (oct < level - 1 || oct > level + 1) continue;
        const int d = HammingDistance(mp.descriptor, f.descriptors[static_cast<size_t>(i)]);
        if (d < best) {
          best2 = best;
          best_level2 = best_level;
          best = d;
          best_i = i;
          best_level = oct;
        } else if (d < best2) {
          best2 = d;
          best_level2 = oct;
        }
      }
      if (best_i < 0 || best > opt.match_threshold) continue;
      if (best_level == best_level2 && best > 0.8 * best2) continue;
      (*matches)[static_cast<size_t>(best_i)] = p;
    }
    return in_view;
  }

  // Pose refinement over the matched points and the mapped markers; drops outlier
  // matches. Returns point inliers; *markers_used counts markers with all corners in.
  int Refine(const FrameFeatures& f, std::vector<int>* matches, Pose3* T, int* markers_used) {
    std::vector<PoseObservation> obs;
    std::vector<int> kp_of;  // keypoint index of each point observation
    for (size_t i = 0; i < matches->size(); ++i) {
      const int p = (*matches)[i];
      if (p < 0) continue;
      obs.push_back({map.point(p).position, f.points[i], pyramid.inv_sigma2[static_cast<size_t>(f.octave[i])], 1.0,
                     false});
      kp_of.push_back(static_cast<int>(i));
    }
    const size_t n_points = obs.size();
    double point_weight = 0.0;
    for (const auto& o : obs) point_weight += o.inv_sigma2;
    MarkerObservations(f, &obs, point_weight);
    PoseOptimizationOptions po;
    if (floor_prior && n_points > 0) {
      std::vector<double> z;
      for (size_t k = 0; k < n_points; ++k) z.push_back((*T * obs[k].X_w).z());
      po.floor_prior = floor_prior->first;
      po.floor_depth_m = std::max(1e-6, Median(z));
      const double sigma = 0.5 * opt.pose_floor_accel * floor_prior->second * floor_prior->second;
      po.information_floor = 1.0 / (sigma * sigma);
    }
    OptimizePose(cam, &obs, T, po);
    int inliers = 0;
    for (size_t k = 0; k < n_points; ++k) {
      if (obs[k].outlier) {
        (*matches)[static_cast<size_t>(kp_of[k])] = -1;
      } else {
        ++inliers;
      }
    }
    *markers_used = 0;
    for (size_t k = n_points; k + 3 < obs.size(); k += 4) {
      bool all = true;
      for (size_t c = 0; c < 4; ++c) all = all && !obs[k + c].outlier;
      *markers_used += all ? 1 : 0;
    }
    return inliers;
  }

  // SlamOptions::reloc_probation_s: a relocalisation from keypoints not yet confirmed,
  // and the pose tracking was lost from (restored if it is undone).
  struct Probation {
    size_t first_result;
    double stamp;
    Pose3 lost_T_c_w;
    double lost_stamp;
    std::vector<std::pair<int, int>> new_markers;  // (keyframe, marker index) of markers not mapped yet
    std::vector<size_t> backtracked;               // results tracked backwards from it
  };
  std::optional<Probation> probation;
  std::vector<Eigen::Vector3d> aliased_places;  // camera centres of relocalisations undone

  bool Aliased(const Pose3& T_c_w) const {
    const Eigen::Vector3d c = T_c_w.inverse().translation();
    return std::any_of(aliased_places.begin(), aliased_places.end(),
                       [&](const Eigen::Vector3d& a) { return (a - c).norm() < opt.reloc_alias_radius_m; });
  }

  // A frame tracked on probation at T_c_w: ends the probation when a mapped marker was
  // tracked or the time is up, and returns true when the frame's markers contradict the
  // pose (the relocalisation is then undone: its frames are reported lost).
  bool ProbationFails(const FrameFeatures& f, const Pose3& T_c_w, int markers_used, double stamp) {
    if (markers_used > 0) {
      EndProbation();
      return false;
    }
    if (!ProbationContradicted(f, T_c_w)) {
      if (stamp - probation->stamp >= opt.reloc_probation_s) EndProbation();
      return false;
    }
    UndoRelocalisation(T_c_w);
    return true;
  }

  // Whether a frame seen on probation (tracked on, or backwards before it) at T_c_w has
  // a marker where the map holds another. A mapped marker in view and not detected is not
  // taken as a contradiction: a relocalisation a few decimetres and degrees off puts one in
  // view that is not (revisit_corridor: undone, it lost 14 s of a right relocalisation).
  bool ProbationContradicted(const FrameFeatures& f, const Pose3& T_c_w) const {
    return !CheckMarkers(map, cam, f.markers, T_c_w).foreign.empty();
  }

  // The relocalisation on probation was wrong (a frame at T_c_w contradicts it): its
  // frames are reported lost and tracking goes back to where it was lost.
  void UndoRelocalisation(const Pose3& T_c_w) {
    aliased_places.push_back(T_c_w.inverse().translation());
    for (size_t i = probation->first_result; i < results.size(); ++i) {
      results[i].state = TrackState::kLost;
      results[i].reference_keyframe = -1;
    }
    for (size_t i : probation->backtracked) {
      results[i].state = TrackState::kLost;
      results[i].backtracked = false;
      results[i].reference_keyframe = -1;
    }
    last_T_c_w = probation->lost_T_c_w;
    last_tracked_stamp = probation->lost_stamp;
    probation.reset();
    pending_backtrack.reset();  // it would track backwards from the undone pose
    velocity.reset();
    state = TrackState::kLost;
  }

  // The relocalisation stands: the markers first seen on probation are mapped.
  void EndProbation() {
    for (const auto& [k, j] : probation->new_markers) ObserveMarker(k, j);
    probation.reset();
  }

  // Relocalisation from keypoints: the map points of the keyframes nearest the last
  // known position, matched by descriptor (ratio test), then PnP RANSAC and a
  // refinement. Returns the pose and the inlying points.
  bool Relocalise(const FrameFeatures& f, double stamp, Pose3* T_out, std::vector<int>* seeds) {
    const Eigen::Vector3d last_pos = last_T_c_w.inverse().translation();
    // The camera cannot have gone farther than this since it was last tracked (keeps
    // a look-alike place, such as a repeated poster, from capturing the pose).
    const double reach = opt.max_speed_mps * std::max(0.0, stamp - last_tracked_stamp) + 0.5;
    std::vector<std::pair<double, int>> cands;
    for (int k = 0; k < map.num_keyframes(); ++k) {
      if (!map.keyframe(k).bad) cands.emplace_back((map.keyframe(k).Centre() - last_pos).norm(), k);
    }
    std::sort(cands.begin(), cands.end());
    if (static_cast<int>(cands.size()) > opt.relocalisation_candidates) cands.resize(static_cast<size_t>(opt.relocalisation_candidates));
    const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
    int best_inliers = 0;
    // A point's best two keypoints, found once: the candidates are neighbours and share
    // most of their points.
    std::unordered_map<int, BestTwo> best_of;
    for (const auto& [dist, k] : cands) {
      std::vector<cv::Point3f> obj;
      std::vector<cv::Point2f> img;
      std::vector<int> pid, kp;
      std::vector<int> taken(f.size(), 0);
      for (int p : map.keyframe(k).point_of) {
        if (p < 0 || map.point(p).bad) continue;
        const MapPoint& mp = map.point(p);
        const auto [it, fresh] = best_of.try_emplace(p);
        BestTwo& b = it->second;
        if (fresh) {
          for (size_t i = 0; i < f.size(); ++i) b.Add(HammingDistance(mp.descriptor, f.descriptors[i]), static_cast<int>(i));
        }
        if (!b.Passes(50, 0.8) || taken[static_cast<size_t>(b.index)]) continue;
        const int best_i = b.index;
        taken[static_cast<size_t>(best_i)] = 1;
        obj.emplace_back(static_cast<float>(mp.position.x()), static_cast<float>(mp.position.y()),
                         static_cast<float>(mp.position.z()));
        img.emplace_back(static_cast<float>(f.points[static_cast<size_t>(best_i)].x()),
                         static_cast<float>(f.points[static_cast<size_t>(best_i)].y()));
        pid.push_back(p);
        kp.push_back(best_i);
      }
      if (static_cast<int>(obj.size()) < opt.min_inliers) continue;
      cv::Mat rvec, tvec;
      std::vector<int> inl;
      cv::setRNGSeed(static_cast<int>(results.size()));  // repeatable RANSAC
      if (!cv::solvePnPRansac(obj, img, K, cv::noArray(), rvec, tvec, false, 200, 4.0f, 0.99, inl, cv::SOLVEPNP_EPNP) ||
          static_cast<int>(inl.size()) < opt.min_inliers) {
        continue;
      }
      Pose3 T = PoseFromRvecTvec(rvec, tvec);
      std::vector<PoseObservation> obs;
      for (int i : inl) {
        obs.push_back({map.point(pid[static_cast<size_t>(i)]).position, f.points[static_cast<size_t>(kp[static_cast<size_t>(i)])],
                       pyramid.inv_sigma2[static_cast<size_t>(f.octave[static_cast<size_t>(kp[static_cast<size_t>(i)])])], 1.0, false});
      }
      const int n = OptimizePose(cam, &obs, &T);
      if (metric && (T.inverse().translation() - last_pos).norm() > reach) continue;
      if (opt.reloc_probation_s > 0.0 && (Aliased(T) || !CheckMarkers(map, cam, f.markers, T).foreign.empty())) continue;
      if (n > best_inliers && n >= opt.min_inliers) {
        best_inliers = n;
        *T_out = T;
        seeds->clear();
        for (size_t j = 0; j < obs.size(); ++j) {
          if (!obs[j].outlier) seeds->push_back(pid[static_cast<size_t>(inl[j])]);
        }
      }
    }
    return best_inliers > 0;
  }

  // The last tracked frame, for frame-to-frame tracking: its keypoints and the world
  // points they were tracked on (map points, or the depth guesses of frame-to-frame
  // tracking), if any.
  using RawCorners = std::vector<std::pair<int, std::array<Eigen::Vector2d, 4>>>;  // marker id, corners
  struct PreviousFrame {
    int index = -1;
    FrameFeatures features;
    Pose3 T_c_w;
    std::vector<std::optional<Eigen::Vector3d>> X_w;
    std::vector<int> point_of;  // the map point each keypoint was tracked on, or -1
    // SlamOptions::rolling_shutter_flow: the stamp, and the keypoints and marker corners
    // as read out (before the compensation)
    double stamp = 0.0;
    std::vector<Eigen::Vector2d> raw_points;
    RawCorners raw_corners;
  };
  std::optional<PreviousFrame> prev_frame;
  double frame_to_frame_since = -1.0;  // stamp of the first frame of the current run, or < 0
  // The previous frame's keypoint each keypoint of a frame tracked frame to frame was
  // matched to (an inlier), or -1: its partner for SlamOptions::rolling_shutter_flow.
  std::vector<int> frame_to_frame_partner;
  // SlamOptions::coast: the frame kept at the motion model's prediction, its pose and stamp
  struct Coasted {
    Pose3 T_c_w;
    double stamp = 0.0;
    Pose3 velocity;  // the motion model (reset meanwhile, as after a loss)
  };
  std::optional<Coasted> coasted;

  // SlamOptions::coast: frame f, not tracked, kept at the motion model's prediction for the
  // next frame to be tracked against frame to frame; false if it may not be.
  bool Coast(const FrameFeatures& f, int index, double stamp, const FrameResult& r) {
    if (!opt.coast || !opt.frame_to_frame || !velocity || !prev_frame || prev_frame->index != index - 1 ||
        static_cast<int>(f.size()) < 2 * opt.frame_to_frame_min_inliers) {
      return false;
    }
    // only where the map has nothing in view: a pose that tracking rejected (it jumped
    // from the prediction) puts the prediction in doubt
    if (r.matches > 0) return false;
    for (const auto& m : f.markers) {
      const MapMarker* mm = map.FindMarker(m.id);
      if (mm && mm->valid) return false;
    }
    const FrameResult& before = results.back();  // carried by markers, next to no points
    if (before.markers_used == 0 || before.inliers >= opt.min_inliers) return false;
    const Pose3 pred = Orthonormalised(*velocity * last_T_c_w);
    KeepPreviousFrame(index, f, pred, {}, {}, -1);
    coasted = Coasted{pred, stamp, *velocity};
    velocity.reset();
    return true;
  }

  // Frame-to-frame tracking of the frame after a coasted one, from the coasted pose; the
  // state of the last tracked frame is put back if it fails.
  bool TrackFromCoasted(const FrameFeatures& f, const FeatureGrid& grid, int index, double stamp, Pose3* T_out,
                        std::vector<std::optional<Eigen::Vector3d>>* X_of, FrameResult* r) {
    const Pose3 T_last = last_T_c_w;
    const double stamp_last = last_tracked_stamp;
    last_T_c_w = coasted->T_c_w;
    last_tracked_stamp = coasted->stamp;
    velocity = coasted->velocity;
    if (TrackFrameToFrame(f, grid, index, stamp, T_out, X_of, r)) return true;
    last_T_c_w = T_last;
    last_tracked_stamp = stamp_last;
    velocity.reset();
    return false;
  }

  // SlamOptions::frame_to_frame. On success *X_of holds, for each keypoint of f, the
  // world point it was tracked on (for the next frame).
  bool TrackFrameToFrame(const FrameFeatures& f, const FeatureGrid& grid, int index, double stamp, Pose3* T_out,
                         std::vector<std::optional<Eigen::Vector3d>>* X_of, FrameResult* r) {
    if (!opt.frame_to_frame || !prev_frame || !velocity || prev_frame->index != index - 1) return false;
    if (frame_to_frame_since >= 0.0 && stamp - frame_to_frame_since > opt.frame_to_frame_max_s) return false;
    const PreviousFrame& pf = *prev_frame;
    const Pose3 pred = *velocity * last_T_c_w;
    std::vector<double> depths;
    for (const auto& X : pf.X_w) {
      if (X) depths.push_back((pf.T_c_w * *X).z());
    }
    const double guess_depth = depths.empty() ? MedianDepth(map.keyframe(last_kf)) : Median(depths);
    const Pose3 T_w_prev = pf.T_c_w.inverse();
    // the previous frame's keypoints projected by the prediction, matched by descriptor;
    // each keypoint of this frame keeps its best match
    std::vector<int> prev_of(f.size(), -1), dist_of(f.size(), 256);
    std::vector<Eigen::Vector3d> X_prev(pf.features.size());
    std::vector<int> cand;
    for (size_t j = 0; j < pf.features.size(); ++j) {
      X_prev[j] = pf.X_w[j] ? *pf.X_w[j] : T_w_prev * (cam.Bearing(pf.features.points[j]) * guess_depth);
      const Eigen::Vector3d pc = pred * X_prev[j];
      if (pc.z() < 0.05) continue;
      const Eigen::Vector2d uv = cam.Project(pc);
      if (!cam.Inside(uv)) continue;
      const int oct = pf.features.octave[j];
      grid.Query(f.points, uv.x(), uv.y(), opt.frame_to_frame_radius_px * pyramid.scale[static_cast<size_t>(oct)], &cand);
      BestTwo b;
      for (int i : cand) {
        if (std::abs(f.octave[static_cast<size_t>(i)] - oct) > 1) continue;
        b.Add(HammingDistance(pf.features.descriptors[j], f.descriptors[static_cast<size_t>(i)]), i);
      }
      if (!b.Passes(50, 0.8) || b.best >= dist_of[static_cast<size_t>(b.index)]) continue;
      dist_of[static_cast<size_t>(b.index)] = b.best;
      prev_of[static_cast<size_t>(b.index)] = static_cast<int>(j);
    }
    std::vector<PoseObservation> obs;
    std::vector<int> kp_of;
    for (size_t i = 0; i < f.size(); ++i) {
      const int j = prev_of[i];
      if (j < 0) continue;
      const double w = pf.X_w[static_cast<size_t>(j)] ? 1.0 : 0.25;  // a guessed depth: sigma x 2
      obs.push_back({X_prev[static_cast<size_t>(j)], f.points[i], w * pyramid.inv_sigma2[static_cast<size_t>(f.octave[i])],
                     1.0, false});
      kp_of.push_back(static_cast<int>(i));
    }
    if (static_cast<int>(obs.size()) < opt.frame_to_frame_min_inliers) return false;
    Pose3 T = pred;
    // The camera centre held near where the smoothed velocity takes it: the points at
    // guessed depths cannot tell a sideways step from a turn.
    PoseOptimizationOptions po;
    po.centre_prior = last_T_c_w.inverse().translation() + world_velocity * std::max(0.0, stamp - last_tracked_stamp);
    po.centre_prior_sigma_m = opt.frame_to_frame_centre_sigma_m;
    OptimizePose(cam, &obs, &T, po);
    int inliers = 0;
    X_of->assign(f.size(), std::nullopt);
    frame_to_frame_partner.assign(f.size(), -1);
    for (size_t k = 0; k < obs.size(); ++k) {
      if (obs[k].outlier) continue;
      ++inliers;
      (*X_of)[static_cast<size_t>(kp_of[k])] = obs[k].X_w;
      frame_to_frame_partner[static_cast<size_t>(kp_of[k])] = prev_of[static_cast<size_t>(kp_of[k])];
    }
    const Pose3 d = T * pred.inverse();
    if (inliers < opt.frame_to_frame_min_inliers || d.translation().norm() > opt.max_track_deviation_m ||
        RotationAngle(d.linear()) > opt.max_track_deviation_deg * M_PI / 180.0) {
      return false;
    }
    r->frame_to_frame = true;
    r->matches = static_cast<int>(obs.size());
    r->inliers = inliers;
    r->markers_used = 0;
    *T_out = T;
    return true;
  }

  static RawCorners CornersOf(const FrameFeatures& f) {
    RawCorners c;
    for (const auto& m : f.markers) c.emplace_back(m.id, m.corners_undistorted);
    return c;
  }

  // SlamOptions::rolling_shutter_flow: the tracked frame's keypoints and marker corners
  // moved to the stamp's instant by their image velocity from the previous frame
  // (rolling_shutter.h), and the pose refined again on them (kept if it keeps most of
  // the inliers). `raw` and `raw_corners` are the frame's as read out.
  void CompensateByImageMotion(int index, double stamp, const std::vector<Eigen::Vector2d>& raw,
                               const RawCorners& raw_corners, FrameFeatures* f, std::vector<int>* matches, Pose3* T,
                               FrameResult* r) {
    if (!calib.rolling_shutter_line_s || !prev_frame || prev_frame->index != index - 1 ||
        prev_frame->raw_points.empty()) {
      return;
    }
    const PreviousFrame& pf = *prev_frame;
    const double dt = stamp - pf.stamp, line_s = *calib.rolling_shutter_line_s;
    if (!(dt > 0.0) || !(line_s > 0.0)) return;
    std::unordered_map<int, int> prev_of_point;
    for (size_t j = 0; j < pf.point_of.size(); ++j) {
      if (pf.point_of[j] >= 0) prev_of_point[pf.point_of[j]] = static_cast<int>(j);
    }
    // partners through the map points both frames were tracked on, or frame to frame
    std::vector<int> partner(f->size(), -1);
    std::vector<Eigen::Vector2d> px, flow;
    const auto partner_flow = [&](size_t i) -> Eigen::Vector2d {
      return (raw[i] - pf.raw_points[static_cast<size_t>(partner[i])]) / dt;
    };
    for (size_t i = 0; i < f->size(); ++i) {
      if (r->frame_to_frame) {
        if (i < frame_to_frame_partner.size()) partner[i] = frame_to_frame_partner[i];
      } else if (const int p = i < matches->size() ? (*matches)[i] : -1; p >= 0) {
        const auto it = prev_of_point.find(p);
        if (it != prev_of_point.end()) partner[i] = it->second;
      }
      if (partner[i] < 0) continue;
      px.push_back(raw[i]);
      flow.push_back(partner_flow(i));
    }
    std::vector<const std::array<Eigen::Vector2d, 4>*> prev_corners(raw_corners.size(), nullptr);
    for (size_t m = 0; m < raw_corners.size(); ++m) {
      for (const auto& [id, c] : pf.raw_corners) {
        if (id == raw_corners[m].first) prev_corners[m] = &c;
      }
      if (!prev_corners[m]) continue;
      for (size_t c = 0; c < 4; ++c) {
        px.push_back(raw_corners[m].second[c]);
        flow.push_back((raw_corners[m].second[c] - (*prev_corners[m])[c]) / dt);
      }
    }
    MotionField field;
    if (!FitMotionField(cam, px, flow, 2.0 / dt, &field)) return;
    // partners of the other keypoints, near where the field says they were
    const FeatureGrid prev_grid(pf.raw_points, calib.image_width, calib.image_height);
    std::vector<int> cand;
    for (size_t i = 0; i < f->size(); ++i) {
      if (partner[i] >= 0) continue;
      const Eigen::Vector2d field_flow = MotionFieldFlow(cam, field, raw[i]);
      const Eigen::Vector2d pred = raw[i] - dt * field_flow;
      const int oct = f->octave[i];
      prev_grid.Query(pf.raw_points, pred.x(), pred.y(), 4.0 * pyramid.scale[static_cast<size_t>(oct)], &cand);
      BestTwo b;
      for (int j : cand) {
        if (std::abs(pf.features.octave[static_cast<size_t>(j)] - oct) > 1) continue;
        b.Add(HammingDistance(f->descriptors[i], pf.features.descriptors[static_cast<size_t>(j)]), j);
      }
      if (b.Passes(50, 0.8)) partner[i] = b.index;
    }
    for (size_t i = 0; i < f->size(); ++i) {
      const Eigen::Vector2d v = partner[i] >= 0 ? partner_flow(i) : MotionFieldFlow(cam, field, raw[i]);
      f->points[i] = CompensateByFlow(cam, line_s, raw[i], v);
    }
    const Eigen::Vector3d w = -field.head<3>();  // rotating camera coordinates (rolling_shutter.h)
    for (size_t m = 0; m < f->markers.size() && m < raw_corners.size(); ++m) {
      MarkerObservation& mo = f->markers[m];
      double row = 0.0;
      for (size_t c = 0; c < 4; ++c) {
        const Eigen::Vector2d& x = raw_corners[m].second[c];
        const Eigen::Vector2d v = prev_corners[m] ? Eigen::Vector2d((x - (*prev_corners[m])[c]) / dt)
                                                  : MotionFieldFlow(cam, field, x);
        mo.corners_undistorted[c] = CompensateByFlow(cam, line_s, x, v);
        row += 0.25 * x.y();
      }
      Pose3 R = Pose3::Identity();
      R.linear() = RollingShutterRotation(cam, line_s, w, row);
      for (Pose3& Tm : mo.T_c_m) Tm = R * Tm;
    }
    if (r->frame_to_frame) return;
    std::vector<int> m2 = *matches;
    Pose3 T2 = *T;
    int markers_used = 0;
    const int inliers = Refine(*f, &m2, &T2, &markers_used);
    if (inliers < 0.8 * r->inliers || markers_used < r->markers_used) return;
    *matches = std::move(m2);
    *T = Orthonormalised(T2);
    r->inliers = inliers;
    r->markers_used = markers_used;
  }

  // After a tracked frame: what frame-to-frame tracking of the next one starts from.
  void KeepPreviousFrame(int index, const FrameFeatures& f, const Pose3& T_c_w, const std::vector<int>& matches,
                         const std::vector<std::optional<Eigen::Vector3d>>& frame_to_frame_X, int keyframe) {
    if (!opt.frame_to_frame) return;
    PreviousFrame pf;
    pf.index = index;
    pf.features = f;
    pf.T_c_w = T_c_w;
    pf.X_w.assign(f.size(), std::nullopt);
    pf.point_of.assign(f.size(), -1);
    for (size_t i = 0; i < f.size(); ++i) {
      int p = i < matches.size() ? matches[i] : -1;
      if (keyframe >= 0 && p < 0) p = map.keyframe(keyframe).point_of[i];  // triangulated by the mapping
      if (p >= 0 && !map.point(p).bad) {
        pf.X_w[i] = map.point(p).position;
        pf.point_of[i] = p;
      } else if (i < frame_to_frame_X.size()) {
        pf.X_w[i] = frame_to_frame_X[i];
      }
    }
    prev_frame = std::move(pf);
  }

  // SlamOptions::record_matches: the frame's matches with each map point's first view.
  void RecordMatches(const FrameFeatures& f, const std::vector<int>& matches) {  // Track cleared them
    for (size_t i = 0; i < matches.size(); ++i) {
      if (matches[i] < 0) continue;
      const MapPoint& mp = map.point(matches[i]);
      if (mp.observations.empty()) continue;
      const auto& [kf_id, kp] = *mp.observations.begin();
      const KeyFrame& kf = map.keyframe(kf_id);
      recorded_matches.push_back({f.points[i], f.octave[i], matches[i], mp.position, kf.stamp,
                              kf.features.points[static_cast<size_t>(kp)], kf.T_c_w.inverse()});
    }
  }

  // T_c_w of a tracked frame through its reference keyframe's current pose.
  Pose3 CameraPose(const FrameResult& r) const { return r.T_c_ref * map.keyframe(r.reference_keyframe).T_c_w; }

  // ------------------------------------------------------------ tracking backwards
  struct UntrackedFrame {
    size_t result;  // into results
    int index;
    double stamp;
    FrameFeatures features;
  };
  std::deque<UntrackedFrame> untracked;  // the latest frames not tracked (SlamOptions::backtrack)
  struct Backtrack {
    std::vector<UntrackedFrame> frames;  // in time order, up to the resumption
    size_t resume_result;                // the frame tracking resumed at
    double resume_stamp;
  };
  std::optional<Backtrack> pending_backtrack;
  bool backtracking = false;  // in RunBacktrack: the map's visibility counts are left alone

  // A frame was not tracked: kept for tracking backwards later.
  void KeepUntracked(size_t result, int index, double stamp, FrameFeatures&& f) {
    if (!opt.backtrack) return;
    if (!untracked.empty() && untracked.back().index != index - 1) untracked.clear();  // only an unbroken run
    untracked.push_back({result, index, stamp, std::move(f)});
    while (!untracked.empty() && stamp - untracked.front().stamp > opt.backtrack_max_s) untracked.pop_front();
  }

  // Tracking resumed at results[result] after the frames kept in `untracked`.
  void Resumed(size_t result, double stamp) {
    if (pending_backtrack) RunBacktrack();
    if (!opt.backtrack || untracked.empty() || untracked.back().index != results[result].index - 1) {
      untracked.clear();
      return;
    }
    Backtrack b;
    b.frames.assign(std::make_move_iterator(untracked.begin()), std::make_move_iterator(untracked.end()));
    untracked.clear();
    b.resume_result = result;
    b.resume_stamp = stamp;
    pending_backtrack = std::move(b);
  }

  // The frames before a resumption, tracked in reverse order from the resumed pose
  // (its current estimate, through its reference keyframe) against the map as it is
  // now, until one fails (on map points and markers only: frame-to-frame tracking,
  // moving away from the map with nothing triangulated behind it, drifts by decimetres
  // in a second). Time runs backwards for the motion model, so the frames are given
  // mirrored stamps; the tracking state of the forward run is saved and put back.
  void RunBacktrack() {
    Backtrack b = std::move(*pending_backtrack);
    pending_backtrack.reset();
    const FrameResult& resume = results[b.resume_result];
    if (resume.state != TrackState::kTracking || resume.reference_keyframe < 0 || b.frames.empty()) return;
    const auto saved = std::make_tuple(last_T_c_w, velocity, last_matches, last_tracked_stamp, ref_kf, local_kfs,
                                       local_points, local_kf_set, held_markers);
    last_T_c_w = CameraPose(resume);
    velocity.reset();
    if (b.resume_result + 1 < results.size()) {
      const FrameResult& next = results[b.resume_result + 1];
      if (next.state == TrackState::kTracking && next.reference_keyframe >= 0 && next.index == resume.index + 1) {
        velocity = Orthonormalised(last_T_c_w * CameraPose(next).inverse());  // the motion from next to resume
      }
    }
    last_tracked_stamp = b.resume_stamp;
    ref_kf = resume.reference_keyframe;
    last_matches.clear();
    for (int p : map.keyframe(ref_kf).point_of) {
      if (p >= 0 && !map.point(p).bad) last_matches.push_back(p);
    }
    // The frames before a relocalisation on probation show the same place: their markers
    // may contradict it too.
    const bool checked = probation && probation->first_result == b.resume_result;
    std::optional<Pose3> contradicted;
    std::vector<size_t> written;
    int prev_index = resume.index;
    for (auto it = b.frames.rbegin(); it != b.frames.rend(); ++it) {
      if (it->index != prev_index - 1) break;
      prev_index = it->index;
      const double stamp = 2.0 * b.resume_stamp - it->stamp;
      const FrameFeatures& f = it->features;
      const FeatureGrid grid(f.points, calib.image_width, calib.image_height);
      FrameResult r;
      Pose3 T;
      std::vector<int> matches;
      backtracking = true;
      const bool ok = TrackFrame(f, grid, true, stamp, &T, &matches, &r);
      backtracking = false;
      if (!ok || (r.markers_used == 0 && r.inliers < opt.backtrack_min_inliers)) break;
      T = Orthonormalised(T);
      if (checked && r.markers_used == 0 && ProbationContradicted(f, T)) {
        contradicted = T;
        break;
      }
      velocity = Orthonormalised(T * last_T_c_w.inverse());
      last_T_c_w = T;
      last_tracked_stamp = stamp;
      last_matches.clear();
      for (int p : matches) {
        if (p >= 0) last_matches.push_back(p);
      }
      FrameResult& out = results[it->result];
      written.push_back(it->result);
      out.state = TrackState::kTracking;
      out.backtracked = true;
      out.matches = r.matches;
      out.inliers = r.inliers;
      out.markers_used = r.markers_used;
      out.T_w_c = T.inverse();
      out.reference_keyframe = ref_kf;
      out.T_c_ref = T * map.keyframe(ref_kf).T_c_w.inverse();
    }
    std::tie(last_T_c_w, velocity, last_matches, last_tracked_stamp, ref_kf, local_kfs, local_points, local_kf_set,
             held_markers) = saved;
    if (checked) probation->backtracked = std::move(written);
    if (contradicted) {
      results.back().relocalisation_undone = true;
      UndoRelocalisation(*contradicted);
    }
  }

  // Tracks a frame. The recent map (keypoints and the markers it holds) is tried
  // first, so that an old marker in view then closes a loop with the drift measured;
  // only if that fails may an old marker place the camera on its own (as it would
  // without loop closure).
  bool TrackFrame(const FrameFeatures& f, const FeatureGrid& grid, bool continuous, double stamp, Pose3* T_out,
                  std::vector<int>* matches, FrameResult* r) {
    if (TrackFrameWith(f, grid, continuous, stamp, T_out, matches, r, true)) return true;
    return !held_markers.empty() && TrackFrameWith(f, grid, continuous, stamp, T_out, matches, r, false);
  }

  bool TrackFrameWith(const FrameFeatures& f, const FeatureGrid& grid, bool continuous, double stamp, Pose3* T_out,
                      std::vector<int>* matches, FrameResult* r, bool hold_old_markers) {
    const Pose3 pred = velocity ? *velocity * last_T_c_w : last_T_c_w;
    // SlamOptions::pose_floor_accel: the prediction and the frame interval it spans
    floor_prior.reset();
    const double interval = stamp - last_tracked_stamp;
    if (opt.pose_floor_accel > 0.0 && velocity && continuous && !backtracking && interval > 0.0) {
      floor_prior.emplace(pred, interval);
    }
    if (hold_old_markers) {
      HoldOldMarkers(f, pred, continuous);
    } else {
      held_markers.clear();
    }
    std::vector<PoseObservation> mobs;
    MarkerObservations(f, &mobs);
    bool marker_trusted = false;
    const bool have_markers = !mobs.empty();
    Pose3 guess = have_markers ? BestMarkerPose(f, mobs, pred, continuous, stamp, &marker_trusted) : pred;
    const bool use_markers = have_markers && marker_trusted;
    if (use_markers) {
      // The markers alone first: a good prediction for the point search.
      Pose3 T_markers = guess;
      if (OptimizePose(cam, &mobs, &T_markers) >= 4) guess = T_markers;
    }

    std::vector<int> seeds0 = last_matches;
    bool relocalised = false;
    if (!continuous && !use_markers) {
      if (!Relocalise(f, stamp, &guess, &seeds0)) return false;
      relocalised = true;
      r->relocalised = true;
    }
    UpdateLocalMap(seeds0, f, guess);
    const size_t n = f.size();
    int markers_used = 0, inliers = 0;
    Pose3 T = guess;
    // Stage 1: a wide search around the prediction; then wider, then from the reference keyframe.
    const double radii[3] = {relocalised ? 10.0 : (velocity ? 15.0 : 30.0), 50.0, 50.0};
    for (int attempt = 0; attempt < (relocalised ? 1 : 3); ++attempt) {
      if (attempt == 2) {
        if (ref_kf < 0) break;
        guess = map.keyframe(ref_kf).T_c_w;
      }
      T = guess;
      matches->assign(n, -1);
      SearchByProjection(f, grid, local_points, T, radii[attempt], matches, false);
      inliers = Refine(f, matches, &T, &markers_used);
      if (inliers >= opt.min_inliers || markers_used > 0) break;
    }
    // After a loss, an ambiguous marker alone cannot restart tracking (its flipped
    // solution fits as well); points must confirm.
    if (!continuous && !use_markers) markers_used = 0;
    if (inliers < 10 && markers_used == 0) return false;
    // Stage 2: the local map around the refined pose, narrow search.
    std::vector<int> seeds;
    for (int p : *matches) {
      if (p >= 0) seeds.push_back(p);
    }
    UpdateLocalMap(seeds, f, T);
    SearchByProjection(f, grid, local_points, T, 4.0, matches, !backtracking);
    inliers = Refine(f, matches, &T, &markers_used);
    int matched = 0;
    for (int p : *matches) {
      if (p < 0) continue;
      ++matched;
      if (!backtracking) ++map.point(p).found;
    }
    if (!continuous && !use_markers) markers_used = 0;
    r->matches = matched;
    r->inliers = inliers;
    r->markers_used = markers_used;
    *T_out = T;
    const int needed = continuous ? opt.min_inliers : 2 * opt.min_inliers;
    if (continuous) {
      // A camera does not jump: a pose far from the motion model is a wrong solution
      // (a flipped marker, or matches to a drifted part of the map); the frame is
      // reported lost rather than put into the trajectory. Frames tracked on points
      // alone get the physical bounds: close to the prediction,
      // and no faster than the camera can move (a slide onto an aliased copy of the map
      // accelerates a little every frame, each step close to the prediction). Marker
      // corners alone are noisier (a few cm and degrees a frame at 2 m): the looser jump
      // bound of the marker poses.
      // (Without a velocity yet the prediction is the last pose: twice the bounds.)
      const double frames = std::max(1.0, std::round((stamp - last_tracked_stamp) * calib.fps)) * (velocity ? 1.0 : 2.0);
      const Pose3 d = T * pred.inverse();
      if (markers_used > 0) {
        if (Jumps(T, pred, 2.0 * frames)) return false;
      } else {
        if (d.translation().norm() > frames * opt.max_track_deviation_m ||
            RotationAngle(d.linear()) > frames * opt.max_track_deviation_deg * M_PI / 180.0) {
          return false;
        }
        const double dt = frames / calib.fps;
        const Pose3 m = T * last_T_c_w.inverse();
        if (metric && ((T.inverse().translation() - last_T_c_w.inverse().translation()).norm() >
                           opt.max_speed_mps * dt + frames * 0.02 ||
                       RotationAngle(m.linear()) > (opt.max_turn_dps * dt + frames * 1.0) * M_PI / 180.0)) {
          return false;
        }
      }
    }
    return inliers >= needed || markers_used > 0;
  }

  // ------------------------------------------------------------ initialisation
  bool Initialise(const FrameFeatures& f, int index, double stamp, FrameResult* r) {
    int best = -1;
    for (size_t j = 0; j < f.markers.size(); ++j) {
      const auto& m = f.markers[j];
      if (m.Ratio() < opt.markers.min_ratio || m.side_px < opt.init_fallback_marker_side_px) continue;
      if (best < 0 || m.side_px > f.markers[static_cast<size_t>(best)].side_px) best = static_cast<int>(j);
    }
    // A marker big enough starts at once; a smaller one after init_max_wait_s of waiting
    // for a bigger one (meanwhile, as without one, two views may start the map).
    if (best >= 0 && !first_candidate_stamp) first_candidate_stamp = stamp;
    if (best >= 0 && f.markers[static_cast<size_t>(best)].side_px < opt.init_min_marker_side_px &&
        stamp - *first_candidate_stamp < opt.init_max_wait_s) {
      best = -1;
    }
    if (best < 0 && opt.marker_views_init && InitialiseFromMarkerViews(f, index, stamp, r)) return true;
    if (best < 0) {
      // Markers give metric scale at once: wait a while for one before starting from two views.
      // (Only when markers are about: without any, two views at once.)
      if (!f.markers.empty() && !first_marker_stamp) first_marker_stamp = stamp;
      const bool waited = !first_marker_stamp || stamp - *first_marker_stamp >= opt.two_view_delay_s;
      return opt.two_view_init && waited && InitialiseTwoView(f, index, stamp, r);
    }
    CreateKeyFrame(f, index, stamp, Pose3::Identity(), std::vector<int>(f.size(), -1));
    r->keyframe = true;
    last_T_c_w = Pose3::Identity();
    velocity.reset();
    return true;
  }

  // Initialisation from two views of ambiguous markers (UcoSLAM's): while no marker's pose
  // is unambiguous in one view, a view with at least two markers of init_fallback_marker_
  // side_px is kept, and a later one that sees two of them again gives the camera's
  // metric motion between the two: of the motions each marker's four pairings of IPPE
  // solutions imply, the one under which the markers explain both views best. It is
  // taken when that holds to marker_views_max_error_px, every other candidate that
  // differs from it by 2 cm or 1 deg explains them at least twice as badly, and at least
  // one marker's pose is resolved by the two views (TryInitMarker's rule: its better
  // candidate explains both at under half the error of the other); both views become
  // keyframes. Markers seen nearly head-on leave the motion loose (a small orbit about
  // the wall moves their corners by a tenth of a pixel: 19 cm / 4 deg where the camera
  // moved 2 cm on the blank marker wall of the tests); the keyframes that follow and the
  // bundle adjustment take that up.
  bool InitialiseFromMarkerViews(const FrameFeatures& f, int index, double stamp, FrameResult* r) {
    std::vector<size_t> big;
    for (size_t j = 0; j < f.markers.size(); ++j) {
      if (f.markers[j].side_px >= opt.init_fallback_marker_side_px) big.push_back(j);
    }
    if (big.size() < 2) return false;
    if (!marker_init_ref || index - marker_init_ref->index > opt.two_view_max_gap_frames) {
      marker_init_ref = InitReference{index, stamp, f};
      return false;
    }
    const FrameFeatures& f0 = marker_init_ref->features;
    std::vector<std::pair<size_t, size_t>> common;  // (index in f0, in f)
    for (size_t j : big) {
      for (size_t i = 0; i < f0.markers.size(); ++i) {
        if (f0.markers[i].id == f.markers[j].id && f0.markers[i].side_px >= opt.init_fallback_marker_side_px) {
          common.emplace_back(i, j);
        }
      }
    }
    if (common.size() < 2) {
      marker_init_ref = InitReference{index, stamp, f};
      return false;
    }
    // Each candidate motion T_c1_c0: the mean over the markers of their best candidate's
    // error, and how many of them the two views resolve.
    struct Motion {
      double err;
      int resolved;
      Pose3 T;
    };
    std::vector<Motion> motions;
    for (const auto& [i0, j0] : common) {
      for (int s0 = 0; s0 < 2; ++s0) {
        for (int s1 = 0; s1 < 2; ++s1) {
          Motion m{0.0, 0, f.markers[j0].T_c_m[static_cast<size_t>(s1)] * f0.markers[i0].T_c_m[static_cast<size_t>(s0)].inverse()};
          for (const auto& [i, j] : common) {
            const auto [err, other, T_w_m] =
                BestMarkerCandidate({{Pose3::Identity(), &f0.markers[i]}, {m.T, &f.markers[j]}}, opt.markers.marker_size);
            m.err += err / static_cast<double>(common.size());
            m.resolved += err < opt.marker_views_max_error_px && other > 2.0 * err ? 1 : 0;
          }
          motions.push_back(m);
        }
      }
    }
    std::sort(motions.begin(), motions.end(), [](const Motion& a, const Motion& b) { return a.err < b.err; });
    const Motion& best = motions.front();
    // The motion must be unambiguous too: any other that differs (by 2 cm or 1 deg) explains
    // the views at least twice as badly.
    for (const Motion& m : motions) {
      const Pose3 d = m.T * best.T.inverse();
      if ((d.translation().norm() > 0.02 || RotationAngle(d.linear()) > M_PI / 180.0) && m.err < 2.0 * best.err) return false;
    }
    if (best.err >= opt.marker_views_max_error_px || best.resolved == 0) return false;
    const Pose3 best_T = best.T;
    CreateKeyFrame(f0, marker_init_ref->index, marker_init_ref->stamp, Pose3::Identity(), std::vector<int>(f0.size(), -1));
    CreateKeyFrame(f, index, stamp, best_T, std::vector<int>(f.size(), -1));
    map.UpdateCovisibility(last_kf - 1);
    r->keyframe = true;
    last_T_c_w = best_T;
    velocity.reset();
    marker_init_ref.reset();
    return true;
  }

  // Two-view initialisation (no unambiguous marker yet): keypoints of a reference frame
  // matched to the current one, a homography and an essential matrix by RANSAC, the
  // model chosen by inlier share (ORB-SLAM's RH > 0.45 rule), the motion hypothesis
  // that puts most triangulated points in front of both cameras with enough parallax.
  // The scale is arbitrary (median depth 1) until a marker is mapped (FixScale).
  // With `bridge`, the views are a re-started segment of a metric map (Bridge): placed at
  // BridgePose and scaled by the camera's speed instead.
  bool InitialiseTwoView(const FrameFeatures& f, int index, double stamp, FrameResult* r, bool bridge = false) {
    if (f.size() < 100) return false;
    if (!init_ref || index - init_ref->index > opt.two_view_max_gap_frames) {
      init_ref = InitReference{index, stamp, f};
      return false;
    }
    const FrameFeatures& f1 = init_ref->features;
    const FeatureGrid grid(f.points, calib.image_width, calib.image_height);
    std::vector<int> match_of2(f.size(), -1), dist_of2(f.size(), 256);
    std::vector<int> cand;
    for (size_t i = 0; i < f1.size(); ++i) {
      grid.Query(f.points, f1.points[i].x(), f1.points[i].y(), 100.0, &cand);
      BestTwo b;
      for (int j : cand) {
        if (std::abs(f.octave[static_cast<size_t>(j)] - f1.octave[i]) > 1) continue;
        b.Add(HammingDistance(f1.descriptors[i], f.descriptors[static_cast<size_t>(j)]), j);
      }
      if (!b.Passes(50, 0.9)) continue;
      if (b.best < dist_of2[static_cast<size_t>(b.index)]) {
        dist_of2[static_cast<size_t>(b.index)] = b.best;
        match_of2[static_cast<size_t>(b.index)] = static_cast<int>(i);
      }
    }
    std::vector<cv::Point2f> p1, p2;
    std::vector<std::pair<int, int>> pairs;
    for (size_t j = 0; j < match_of2.size(); ++j) {
      if (match_of2[j] < 0) continue;
      const auto& a = f1.points[static_cast<size_t>(match_of2[j])];
      const auto& b = f.points[j];
      p1.emplace_back(static_cast<float>(a.x()), static_cast<float>(a.y()));
      p2.emplace_back(static_cast<float>(b.x()), static_cast<float>(b.y()));
      pairs.emplace_back(match_of2[j], static_cast<int>(j));
    }
    if (pairs.size() < 100) {
      if (pairs.size() < 50) init_ref = InitReference{index, stamp, f};  // the view changed too much
      return false;
    }
    const cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
    cv::Mat inl_e, inl_h;
    const cv::Mat E = cv::findEssentialMat(p1, p2, K, cv::RANSAC, 0.999, 1.0, inl_e);
    const cv::Mat H = cv::findHomography(p1, p2, cv::RANSAC, 2.0, inl_h);
    if (E.empty() || E.rows != 3 || H.empty()) return false;
    const int ne = cv::countNonZero(inl_e), nh = cv::countNonZero(inl_h);
    const bool use_h = static_cast<double>(nh) / std::max(1, nh + ne) > 0.45;
    std::vector<Pose3> hyps;
    auto to_pose = [](const cv::Mat& R, const cv::Mat& t) {
      Pose3 T = Pose3::Identity();
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) T.linear()(a, b) = R.at<double>(a, b);
        T.translation()[a] = t.at<double>(a);
      }
      return T;
    };
    const cv::Mat& inl = use_h ? inl_h : inl_e;
    if (use_h) {
      std::vector<cv::Mat> Rs, ts, ns;
      cv::decomposeHomographyMat(H, K, Rs, ts, ns);
      for (size_t k = 0; k < Rs.size(); ++k) {
        if (cv::norm(ts[k]) > 1e-9) hyps.push_back(to_pose(Rs[k], ts[k] / cv::norm(ts[k])));
      }
    } else {
      cv::Mat R, t, mask = inl_e.clone();
      cv::recoverPose(E, p1, p2, K, R, t, mask);
      hyps.push_back(to_pose(R, t));
    }
    // Score each hypothesis by the points it triangulates well.
    KeyFrame a, b;
    a.features = f1;
    b.features = f;
    // The hypothesis with the most well-triangulated points wins if it clearly beats the
    // others (ORB-SLAM's rule) and its points have the parallax to be trusted.
    int best_good = 0, second_good = 0;
    double best_parallax = 0.0;
    std::vector<std::pair<int, Eigen::Vector3d>> best_points;
    Pose3 best_T;
    for (const Pose3& T21 : hyps) {
      a.T_c_w = Pose3::Identity();
      b.T_c_w = T21;
      std::vector<std::pair<int, Eigen::Vector3d>> good;
      std::vector<double> parallax;
      for (size_t k = 0; k < pairs.size(); ++k) {
        if (!inl.at<uchar>(static_cast<int>(k))) continue;
        Eigen::Vector3d X;
        if (!Triangulate(a, pairs[k].first, b, pairs[k].second, &X)) continue;
        good.emplace_back(static_cast<int>(k), X);
        const Eigen::Vector3d r1 = X.normalized(), r2 = (X - b.Centre()).normalized();
        parallax.push_back(std::acos(std::clamp(r1.dot(r2), -1.0, 1.0)));
      }
      const int n = static_cast<int>(good.size());
      if (n > best_good) {
        second_good = best_good;
        best_good = n;
        best_points = std::move(good);
        best_T = T21;
        best_parallax = parallax.empty() ? 0.0 : Median(parallax);
      } else if (n > second_good) {
        second_good = n;
      }
    }
    if (best_good < 50 || second_good > 0.7 * best_good || best_parallax < opt.min_parallax_deg * M_PI / 180.0) {
      return false;
    }
    // Scale: median depth 1 (or, re-starting a metric map, the distance walked).
    std::vector<double> depths;
    for (const auto& [k, X] : best_points) depths.push_back(X.z());
    double scale = 1.0 / Median(depths);
    Pose3 T0 = Pose3::Identity();  // the first view's T_c_w
    if (bridge) {
      scale = world_velocity.norm() * (stamp - init_ref->stamp) / std::max(best_T.translation().norm(), 1e-9);
      T0 = BridgePose(init_ref->stamp);
      segment_start_kf = map.num_keyframes();
      segment_unscaled = opt.bridge_marker_scale;
    } else {
      metric = false;
    }
    best_T.translation() *= scale;
    CreateKeyFrame(f1, init_ref->index, init_ref->stamp, T0, std::vector<int>(f1.size(), -1));
    const int kf0 = last_kf;
    map.keyframe(kf0).segment_start = bridge;
    CreateKeyFrame(f, index, stamp, best_T * T0, std::vector<int>(f.size(), -1));
    const int kf1 = last_kf;
    const Pose3 T_w_c0 = T0.inverse();
    for (const auto& [k, X] : best_points) {
      MapPoint& mp = map.AddPoint(T_w_c0 * (X * scale));
      mp.first_keyframe = kf1;
      map.AddObservation(mp.id, kf0, pairs[static_cast<size_t>(k)].first);
      map.AddObservation(mp.id, kf1, pairs[static_cast<size_t>(k)].second);
      map.UpdatePoint(mp.id, pyramid);
    }
    map.UpdateCovisibility(kf0);
    r->keyframe = true;
    last_T_c_w = best_T * T0;
    velocity.reset();
    init_ref.reset();
    return true;
  }

  // A map started from two views has an arbitrary scale: the first marker seen from two
  // keyframes with parallax fixes it (its corners triangulated against its known size).
  void FixScale(const MapMarker& mm) {
    const std::optional<double> s = MarkerScale(mm);
    if (!s) return;
    RescaleMap(*s);
    metric = true;
  }

  // The same for a segment re-started from two views: its keyframes and the points they
  // made scaled about its first keyframe's camera centre (where the bridge placed it).
  void FixSegmentScale(const MapMarker& mm) {
    for (const auto& o : mm.observations) {
      if (o.keyframe < segment_start_kf) return;  // seen before the segment too: no measure of it
    }
    const std::optional<double> s = MarkerScale(mm);
    if (!s) return;
    segment_unscaled = false;
    const Eigen::Vector3d c0 = map.keyframe(segment_start_kf).T_c_w.inverse().translation();
    auto about = [&](const Eigen::Vector3d& X) -> Eigen::Vector3d { return c0 + *s * (X - c0); };
    auto rescale_pose = [&](Pose3* T_c_w) {
      Pose3 T_w_c = T_c_w->inverse();
      T_w_c.translation() = about(T_w_c.translation());
      *T_c_w = T_w_c.inverse();
    };
    for (int k = segment_start_kf; k < map.num_keyframes(); ++k) rescale_pose(&map.keyframe(k).T_c_w);
    for (int p = 0; p < map.num_points(); ++p) {
      MapPoint& mp = map.point(p);
      if (mp.first_keyframe < segment_start_kf) continue;
      mp.position = about(mp.position);
      mp.min_distance *= *s;
      mp.max_distance *= *s;
    }
    rescale_pose(&last_T_c_w);
    if (velocity) velocity->translation() *= *s;
    world_velocity *= *s;
    for (FrameResult& fr : results) {
      if (fr.state != TrackState::kTracking || fr.reference_keyframe < segment_start_kf) continue;
      fr.T_w_c.translation() = about(fr.T_w_c.translation());
      fr.T_c_ref.translation() *= *s;
    }
    if (prev_frame) {
      rescale_pose(&prev_frame->T_c_w);
      for (auto& X : prev_frame->X_w) {
        if (X) *X = about(*X);
      }
    }
  }

  // The scale factor that makes a marker's corners, triangulated from its first and last
  // keyframe views, its known size; none without enough parallax.
  std::optional<double> MarkerScale(const MapMarker& mm) const {
    if (mm.observations.size() < 2) return std::nullopt;
    const auto& o1 = mm.observations.front();
    const auto& o2 = mm.observations.back();
    const KeyFrame& k1 = map.keyframe(o1.keyframe);
    const KeyFrame& k2 = map.keyframe(o2.keyframe);
    const auto& m1 = k1.features.markers[static_cast<size_t>(o1.index)];
    const auto& m2 = k2.features.markers[static_cast<size_t>(o2.index)];
    std::array<Eigen::Vector3d, 4> X;
    for (size_t c = 0; c < 4; ++c) {
      const Eigen::Vector3d b1 = cam.Bearing(m1.corners_undistorted[c]), b2 = cam.Bearing(m2.corners_undistorted[c]);
      const Eigen::Vector3d r1 = k1.T_c_w.linear().transpose() * b1, r2 = k2.T_c_w.linear().transpose() * b2;
      if (r1.normalized().dot(r2.normalized()) > std::cos(opt.scale_min_parallax_deg * M_PI / 180.0)) {
        return std::nullopt;  // not yet
      }
      if (!TriangulateDlt(k1.T_c_w, b1, k2.T_c_w, b2, &X[c])) return std::nullopt;
    }
    double side = 0.0;
    for (size_t c = 0; c < 4; ++c) side += 0.25 * (X[c] - X[(c + 1) % 4]).norm();
    const double s = mm.size / side;
    if (!std::isfinite(s) || s <= 0.0) return std::nullopt;
    return s;
  }

  void RescaleMap(double s) {
    for (int k = 0; k < map.num_keyframes(); ++k) map.keyframe(k).T_c_w.translation() *= s;
    for (int p = 0; p < map.num_points(); ++p) {
      MapPoint& mp = map.point(p);
      mp.position *= s;
      mp.min_distance *= s;
      mp.max_distance *= s;
    }
    last_T_c_w.translation() *= s;
    if (velocity) velocity->translation() *= s;
    for (FrameResult& fr : results) {
      fr.T_w_c.translation() *= s;
      fr.T_c_ref.translation() *= s;
    }
    if (prev_frame) {
      prev_frame->T_c_w.translation() *= s;
      for (auto& X : prev_frame->X_w) {
        if (X) *X *= s;
      }
    }
  }

  // ------------------------------------------------------------ keyframes
  bool NeedKeyFrame(const FrameFeatures& f, const Pose3& T, int inliers, double stamp, int index) {
    if (index - last_kf_index < 1) return false;
    if (stamp - last_kf_stamp >= opt.max_keyframe_gap_s) return true;
    const KeyFrame& ref = map.keyframe(ref_kf);
    const int ref_tracked = ref.TrackedPoints(map, map.num_keyframes() <= 2 ? 2 : 3);
    if (ref_tracked < 50) {
      const double baseline = (T.inverse().translation() - map.keyframe(last_kf).Centre()).norm();
      if (baseline >= opt.bootstrap_baseline || index - last_kf_index >= 5) return true;
    } else if (inliers < opt.keyframe_ratio * ref_tracked && inliers > 15) {
      return true;
    }
    for (const auto& m : f.markers) {
      const MapMarker* mm = map.FindMarker(m.id);
      if (mm && LoopPending(*mm) && m.side_px >= opt.loop_min_side_px) {
        const auto tried = loop_tried.find(m.id);
        if (tried == loop_tried.end() || last_kf - tried->second >= 2) return true;
      }
      if (m.side_px < 20) continue;
      if (!mm) return true;
      if (!mm->valid && index - last_kf_index >= 5) return true;
    }
    return false;
  }

  // Of the IPPE solutions of a marker's views (camera T_c_w, observation), the marker
  // pose T_w_m that explains all the views best: its RMS corner error over them, the
  // error of the best candidate turned more than 20 deg from it (the other solution),
  // and the pose.
  std::tuple<double, double, Pose3> BestMarkerCandidate(const std::vector<std::pair<Pose3, const MarkerObservation*>>& views,
                                                        double size) const {
    std::vector<std::pair<double, Pose3>> cands;
    const auto corners = MarkerCorners(size);
    for (const auto& [T_c_w, m] : views) {
      for (int s = 0; s < 2; ++s) {
        const Pose3 T_w_m = T_c_w.inverse() * m->T_c_m[static_cast<size_t>(s)];
        double err = 0.0;
        for (const auto& [T_v, mv] : views) {
          for (int c = 0; c < 4; ++c) {
            const Eigen::Vector3d pc = T_v * (T_w_m * corners[static_cast<size_t>(c)]);
            err += pc.z() <= 1e-3 ? 1e4 : (mv->corners_undistorted[static_cast<size_t>(c)] - cam.Project(pc)).squaredNorm();
          }
        }
        cands.emplace_back(std::sqrt(err / (4.0 * static_cast<double>(views.size()))), T_w_m);
      }
    }
    std::sort(cands.begin(), cands.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    const auto& [best_err, best_T] = cands.front();
    double other = 1e9;
    for (const auto& [e, T] : cands) {
      if (RotationAngle(T.linear().transpose() * best_T.linear()) > 20.0 * M_PI / 180.0) {
        other = e;
        break;
      }
    }
    return {best_err, other, best_T};
  }

  void TryInitMarker(MapMarker* mm) {
    if (!metric) FixScale(*mm);
    if (!metric) return;
    if (segment_unscaled) {
      FixSegmentScale(*mm);
      if (segment_unscaled) return;  // mapped once the segment has its scale
    }
    // One unambiguous view is enough: take the largest.
    int best = -1;
    double best_side = 0.0;
    for (size_t i = 0; i < mm->observations.size(); ++i) {
      const auto& o = mm->observations[i];
      const auto& m = map.keyframe(o.keyframe).features.markers[static_cast<size_t>(o.index)];
      if (m.Ratio() >= opt.markers.min_ratio && m.side_px >= opt.single_view_min_side_px && m.side_px > best_side) {
        best_side = m.side_px;
        best = static_cast<int>(i);
      }
    }
    if (best >= 0) {
      const auto& o = mm->observations[static_cast<size_t>(best)];
      const KeyFrame& kf = map.keyframe(o.keyframe);
      mm->T_w_m = kf.T_c_w.inverse() * kf.features.markers[static_cast<size_t>(o.index)].T_c_m[0];
      mm->valid = true;
      return;
    }
    if (mm->observations.size() < 2) return;
    // Ambiguous views: the candidate (each view's two solutions) that explains all views.
    std::vector<std::pair<Pose3, const MarkerObservation*>> views;
    for (const auto& o : mm->observations) {
      const KeyFrame& kf = map.keyframe(o.keyframe);
      views.emplace_back(kf.T_c_w, &kf.features.markers[static_cast<size_t>(o.index)]);
    }
    const auto [best_err, other, best_T] = BestMarkerCandidate(views, mm->size);
    if (best_err >= 3.0) return;
    // where keypoints cannot carry the track (SlamOptions::ambiguous_marker_max_points)
    const bool starved = static_cast<int>(mm->observations.size()) >= opt.ambiguous_marker_views &&
                         map.keyframe(mm->observations.back().keyframe).TrackedPoints(map, 1) <
                             opt.ambiguous_marker_max_points;
    if (other > 2.0 * best_err || starved) {
      mm->T_w_m = best_T;
      mm->valid = true;
    }
  }

  void CullRecentPoints(int kf_id) {
    std::vector<int> keep;
    for (int p : recent_points) {
      MapPoint& mp = map.point(p);
      if (mp.bad) continue;
      if (mp.FoundRatio() < 0.25) {
        map.SetBad(p);
      } else if (kf_id - mp.first_keyframe >= 2 && mp.observations.size() <= 2) {
        map.SetBad(p);
      } else if (kf_id - mp.first_keyframe < 3) {
        keep.push_back(p);
      }
    }
    recent_points.swap(keep);
  }

  // Depths of the good points a keyframe sees.
  std::vector<double> PointDepths(const KeyFrame& kf) const {
    std::vector<double> z;
    for (int p : kf.point_of) {
      if (p >= 0 && !map.point(p).bad) z.push_back((kf.T_c_w * map.point(p).position).z());
    }
    return z;
  }

  double MedianDepth(const KeyFrame& kf) const {
    std::vector<double> z = PointDepths(kf);
    if (z.empty()) {
      for (const auto& m : kf.features.markers) z.push_back(m.T_c_m[0].translation().z());
    }
    return z.empty() ? 3.0 : Median(z);
  }

  // The 5th percentile depth of the points a keyframe sees (0 with fewer than 20).
  double NearDepth(const KeyFrame& kf) const {
    std::vector<double> z = PointDepths(kf);
    if (z.size() < 20) return 0.0;
    const auto k = z.begin() + static_cast<long>(z.size() / 20);
    std::nth_element(z.begin(), k, z.end());
    return *k;
  }

  bool Triangulate(const KeyFrame& k1, int i1, const KeyFrame& k2, int i2, Eigen::Vector3d* X) const {
    const Eigen::Vector3d b1 = cam.Bearing(k1.features.points[static_cast<size_t>(i1)]);
    const Eigen::Vector3d b2 = cam.Bearing(k2.features.points[static_cast<size_t>(i2)]);
    const Eigen::Vector3d r1 = k1.T_c_w.linear().transpose() * b1, r2 = k2.T_c_w.linear().transpose() * b2;
    const double cos_par = r1.dot(r2) / (r1.norm() * r2.norm());
    if (cos_par > std::cos(opt.min_parallax_deg * M_PI / 180.0) || cos_par < 0) return false;
    if (!TriangulateDlt(k1.T_c_w, b1, k2.T_c_w, b2, X)) return false;
    for (const auto* kp : {&k1, &k2}) {
      const int i = kp == &k1 ? i1 : i2;
      const Eigen::Vector3d pc = kp->T_c_w * *X;
      if (pc.z() <= 0) return false;
      const int oct = kp->features.octave[static_cast<size_t>(i)];
      const double chi2 = (kp->features.points[static_cast<size_t>(i)] - cam.Project(pc)).squaredNorm() *
                          pyramid.inv_sigma2[static_cast<size_t>(oct)];
      if (chi2 > 5.991) return false;
    }
    // Scale consistency: the distance ratio must agree with the pyramid levels.
    const double d1 = (*X - k1.Centre()).norm(), d2 = (*X - k2.Centre()).norm();
    const double ratio_dist = d2 / d1;
    const double ratio_oct = pyramid.scale[static_cast<size_t>(k1.features.octave[static_cast<size_t>(i1)])] /
                             pyramid.scale[static_cast<size_t>(k2.features.octave[static_cast<size_t>(i2)])];
    return ratio_dist * 1.8 > ratio_oct && ratio_dist < ratio_oct * 1.8;
  }

  std::vector<int> TriangulationNeighbours(const KeyFrame& kf) const {
    std::vector<int> nbs = kf.BestCovisible(opt.triangulation_neighbours);
    for (int k = kf.id - 1; k >= 0 && k >= kf.id - 3; --k) {
      if (!map.keyframe(k).bad && std::find(nbs.begin(), nbs.end(), k) == nbs.end()) nbs.push_back(k);
    }
    return nbs;
  }

  void CreateNewPoints(int kf_id) {
    KeyFrame& k1 = map.keyframe(kf_id);
    const Eigen::Matrix3d Kinv = calib.K().inverse();
    const Eigen::Vector3d O1 = k1.Centre();
    const double near1 = opt.new_point_min_depth_ratio * NearDepth(k1);
    for (int nb : TriangulationNeighbours(k1)) {
      KeyFrame& k2 = map.keyframe(nb);
      const double baseline = (k2.Centre() - O1).norm();
      if (baseline / MedianDepth(k2) < 0.01) continue;
      const double near2 = opt.new_point_min_depth_ratio * NearDepth(k2);
      const Pose3 T21 = k2.T_c_w * k1.T_c_w.inverse();
      const Eigen::Matrix3d F21 = Kinv.transpose() * Skew(T21.translation()) * T21.linear() * Kinv;
      std::vector<int> un2;
      for (size_t j = 0; j < k2.point_of.size(); ++j) {
        if (k2.point_of[j] < 0) un2.push_back(static_cast<int>(j));
      }
      std::vector<int> match_of2(k2.point_of.size(), -1), dist_of2(k2.point_of.size(), 256);
      for (size_t i = 0; i < k1.point_of.size(); ++i) {
        if (k1.point_of[i] >= 0) continue;
        const Eigen::Vector3d l = F21 * k1.features.points[i].homogeneous();
        const double ln = std::sqrt(l.x() * l.x() + l.y() * l.y());
        if (ln < 1e-12) continue;
        const Eigen::Vector3d ll = l / ln;
        const Descriptor& d1 = k1.features.descriptors[i];
        BestTwo b;
        for (int j : un2) {
          const auto& x2 = k2.features.points[static_cast<size_t>(j)];
          const double e = ll.x() * x2.x() + ll.y() * x2.y() + ll.z();
          const int oct = k2.features.octave[static_cast<size_t>(j)];
          if (e * e > 3.84 * pyramid.sigma2[static_cast<size_t>(oct)]) continue;
          b.Add(HammingDistance(d1, k2.features.descriptors[static_cast<size_t>(j)]), j);
        }
        if (!b.Passes(opt.triangulation_threshold, 0.75)) continue;
        if (b.best < dist_of2[static_cast<size_t>(b.index)]) {
          dist_of2[static_cast<size_t>(b.index)] = b.best;
          match_of2[static_cast<size_t>(b.index)] = static_cast<int>(i);
        }
      }
      for (size_t j = 0; j < match_of2.size(); ++j) {
        const int i = match_of2[j];
        if (i < 0 || k1.point_of[static_cast<size_t>(i)] >= 0) continue;
        Eigen::Vector3d X;
        if (!Triangulate(k1, i, k2, static_cast<int>(j), &X)) continue;
        if ((k1.T_c_w * X).z() < near1 || (k2.T_c_w * X).z() < near2) continue;
        MapPoint& mp = map.AddPoint(X);
        mp.first_keyframe = kf_id;
        map.AddObservation(mp.id, kf_id, i);
        map.AddObservation(mp.id, nb, static_cast<int>(j));
        map.UpdatePoint(mp.id, pyramid);
        recent_points.push_back(mp.id);
      }
    }
  }

  // Projects `points` into keyframe `target`: adds observations, merges duplicates.
  int FuseInto(int target_id, const std::vector<int>& points) {
    int fused = 0;
    KeyFrame& kf = map.keyframe(target_id);
    const Eigen::Vector3d Ow = kf.Centre();
    std::vector<int> cand;
    for (int p : points) {
      MapPoint& mp = map.point(p);
      if (mp.bad || mp.observations.count(target_id)) continue;
      const Eigen::Vector3d pc = kf.T_c_w * mp.position;
      if (pc.z() < 0.05) continue;
      const Eigen::Vector2d uv = cam.Project(pc);
      if (!cam.Inside(uv)) continue;
      const Eigen::Vector3d po = mp.position - Ow;
      const double dist = po.norm();
      if (dist < 0.8 * mp.min_distance || dist > 1.2 * mp.max_distance || po.dot(mp.normal) < 0.5 * dist) continue;
      const int level = PredictLevel(dist, mp.max_distance);
      kf.grid.Query(kf.features.points, uv.x(), uv.y(), 3.0 * pyramid.scale[static_cast<size_t>(level)], &cand);
      int best = 256, best_i = -1;
      for (int i : cand) {
        const int oct = kf.features.octave[static_cast<size_t>(i)];
        if (oct < level - 1 || oct > level) continue;
        if ((kf.features.points[static_cast<size_t>(i)] - uv).squaredNorm() * pyramid.inv_sigma2[static_cast<size_t>(oct)] > 5.991) continue;
        const int d = HammingDistance(mp.descriptor, kf.features.descriptors[static_cast<size_t>(i)]);
        if (d < best) {
          best = d;
          best_i = i;
        }
      }
      if (best_i < 0 || best > 50) continue;
      const int q = kf.point_of[static_cast<size_t>(best_i)];
      if (q < 0) {
        map.AddObservation(p, target_id, best_i);
        map.UpdatePoint(p, pyramid);
        ++fused;
      } else if (q != p && !map.point(q).bad) {
        const bool keep_q = map.point(q).observations.size() >= mp.observations.size();
        Replace(keep_q ? p : q, keep_q ? q : p);
        ++fused;
      }
    }
    return fused;
  }

  void Replace(int from, int to) {
    MapPoint& a = map.point(from);
    MapPoint& b = map.point(to);
    const auto obs = a.observations;
    for (const auto& [k, idx] : obs) map.keyframe(k).point_of[static_cast<size_t>(idx)] = -1;
    a.observations.clear();
    a.bad = true;
    for (const auto& [k, idx] : obs) {
      if (!b.observations.count(k)) map.AddObservation(to, k, idx);
    }
    b.visible += a.visible;
    b.found += a.found;
    map.UpdatePoint(to, pyramid);
  }

  void Fuse(int kf_id) {
    const std::vector<int> nbs = map.keyframe(kf_id).BestCovisible(opt.triangulation_neighbours);
    std::vector<int> own;
    for (int p : map.keyframe(kf_id).point_of) {
      if (p >= 0) own.push_back(p);
    }
    for (int nb : nbs) FuseInto(nb, own);
    FuseInto(kf_id, PointsOf(nbs));  // theirs, after their fusion with this keyframe's
  }

  bool lost_since_kf = false;  // tracking resumed after a loss since the last keyframe
  void CreateKeyFrame(const FrameFeatures& f, int index, double stamp, const Pose3& T_c_w,
                      const std::vector<int>& matches) {
    KeyFrame& kf = map.AddKeyFrame();
    kf.weak_link = lost_since_kf;
    lost_since_kf = false;
    kf.frame_index = index;
    kf.stamp = stamp;
    kf.T_c_w = T_c_w;
    kf.features = f;
    kf.grid = FeatureGrid(kf.features.points, calib.image_width, calib.image_height);
    kf.point_of.assign(f.size(), -1);
    for (size_t i = 0; i < matches.size(); ++i) {
      const int p = matches[i];
      if (p < 0 || map.point(p).bad || map.point(p).observations.count(kf.id)) continue;
      map.AddObservation(p, kf.id, static_cast<int>(i));
      map.UpdatePoint(p, pyramid);
    }
    loop_candidates.clear();
    for (size_t j = 0; j < kf.features.markers.size(); ++j) {
      if (probation) {  // a marker new to the map is placed once the relocalisation stands
        const MapMarker* known = map.FindMarker(kf.features.markers[j].id);
        if (!known || !known->valid) {
          probation->new_markers.emplace_back(kf.id, static_cast<int>(j));
          continue;
        }
      }
      MapMarker& mm = map.Marker(kf.features.markers[j].id, opt.markers.marker_size);
      if (LoopPending(mm)) {  // observed once the loop is closed (CloseMarkerLoop)
        loop_candidates.push_back(static_cast<int>(j));
        continue;
      }
      if (TurnedAgainstMap(mm, kf.features.markers[j], T_c_w)) continue;
      ObserveMarker(kf.id, static_cast<int>(j));
    }
    last_kf = ref_kf = kf.id;
    last_kf_stamp = stamp;
    last_kf_index = index;
  }

  // SlamOptions::keyframe_marker_max_turn_deg: a mapped marker that both IPPE solutions
  // of this view see turned more than that against the map at pose T_c_w.
  bool TurnedAgainstMap(const MapMarker& mm, const MarkerObservation& m, const Pose3& T_c_w) const {
    return opt.keyframe_marker_max_turn_deg > 0.0 && mm.valid &&
           MarkerTurnAgainstMap(m, T_c_w, mm.T_w_m) > opt.keyframe_marker_max_turn_deg * M_PI / 180.0;
  }

  void ObserveMarker(int kf_id, int j) {
    MapMarker& mm = map.Marker(map.keyframe(kf_id).features.markers[static_cast<size_t>(j)].id, opt.markers.marker_size);
    mm.observations.push_back({kf_id, j});
    if (!mm.valid) TryInitMarker(&mm);
  }

  // Drops the map; the frames tracked in it are reported lost (their world is gone).
  void Reset() {
    map = Map();
    segment_unscaled = false;
    loaded_keyframes = 0;
    state = TrackState::kNotInitialised;
    velocity.reset();
    last_matches.clear();
    recent_points.clear();
    local_kfs.clear();
    local_kf_set.clear();
    local_points.clear();
    point_tag.clear();
    init_ref.reset();
    marker_init_ref.reset();
    first_marker_stamp.reset();
    first_candidate_stamp.reset();
    metric = true;
    ref_kf = last_kf = last_kf_index = -1;
    walled_markers.clear();
    room_walls.clear();
    last_loop_kf = -1;
    loop_candidates.clear();
    loop_tried.clear();
    loop_released.clear();
    vocabulary = Vocabulary();
    keyframe_db.Clear();
    vocabulary_keyframes = 0;
    loop_groups.clear();
    last_keypoint_loop_kf = -1;
    segment_start_kf = -1;
    world_velocity.setZero();
    untracked.clear();
    pending_backtrack.reset();
    probation.reset();
    aliased_places.clear();
    ++resets;
    for (FrameResult& fr : results) {
      if (fr.state == TrackState::kTracking) fr.state = TrackState::kLost;
      fr.reference_keyframe = -1;
    }
  }

  // Why the walls or rooms just updated reach outside keyframe kf_id's local window (a
  // semantic loop), or "" when they do not: a marker joined a wall none of whose other
  // markers a local keyframe sees, or a room formed or changed with a wall that none
  // of the local keyframes sees a marker of.
  std::string SemanticLoop(int kf_id, const std::map<int, int>& wall_before, const std::vector<MapRoom>& rooms_before) {
    std::set<int> window{kf_id};
    for (int n : map.keyframe(kf_id).BestCovisible(opt.ba.max_local_keyframes - 1)) window.insert(n);
    std::set<int> seen;  // markers the window sees
    for (int k : window) {
      for (const auto& m : map.keyframe(k).features.markers) seen.insert(m.id);
    }
    const auto wall_seen = [&](const MapWall& w, int except) {
      return std::any_of(w.markers.begin(), w.markers.end(), [&](int id) { return id != except && seen.count(id); });
    };
    // Only a first join counts (a marker re-placed after drifting, or a wall re-sorted
    // into a room it was in before, closes nothing new), and loops are at least
    // kLoopGap keyframes apart.
    std::string why;
    for (const auto& [id, m] : map.markers()) {
      const int w = map.WallOfMarker(id);
      const auto before = wall_before.find(id);
      if (w < 0 || (before != wall_before.end() && before->second == w) || !walled_markers.insert(id).second) continue;
      const MapWall& wall = map.walls()[static_cast<size_t>(w)];
      if (why.empty() && wall.markers.size() > 1 && !wall_seen(wall, id)) {
        why = "marker " + std::to_string(id) + " joined wall " + std::to_string(w) + " outside the local window";
      }
    }
    for (const MapRoom& room : map.rooms()) {
      const auto old = std::find_if(rooms_before.begin(), rooms_before.end(), [&](const MapRoom& r) { return r.id == room.id; });
      if (old != rooms_before.end() && old->sides == room.sides) continue;
      for (int w : room.Walls()) {
        if (!room_walls[room.id].insert(w).second) continue;
        if (why.empty() && !wall_seen(map.walls()[static_cast<size_t>(w)], -1)) {
          why = "room " + std::to_string(room.id) + " took wall " + std::to_string(w) + " outside the local window";
        }
      }
    }
    constexpr int kLoopGap = 5;
    if (why.empty() || (last_loop_kf >= 0 && kf_id - last_loop_kf < kLoopGap)) return "";
    last_loop_kf = kf_id;
    return why;
  }
  // Tracking (re-)started with the keyframe just made: the frame's result and the
  // tracking state taken from it.
  void StartedAt(double stamp, FrameResult* r) {
    r->state = TrackState::kTracking;
    r->reference_keyframe = last_kf;
    r->T_c_ref = Pose3::Identity();
    last_T_c_w = map.keyframe(last_kf).T_c_w;
    r->T_w_c = last_T_c_w.inverse();
    last_tracked_stamp = stamp;
    velocity.reset();
    last_matches.clear();
    for (int p : map.keyframe(last_kf).point_of) {
      if (p >= 0) last_matches.push_back(p);
    }
  }

  // ------------------------------------------------------------- loop closure
  std::vector<int> loop_candidates;  // the new keyframe's pending loop markers (features.markers indices)
  std::map<int, int> loop_tried;     // marker id -> keyframe of its last loop attempt
  std::set<int> loop_released;       // markers of rejected loops: used by tracking again
  std::vector<LoopEvent> loop_events;

  // How many of the old map's points keyframe kf_id sees at the loop pose *T: the points
  // of the keyframes `views` and their covisible neighbours as old as they are, searched
  // by projection around *T (wide, then narrow about the refined pose) and kept by a
  // robust refinement of *T on them.
  int OldPointSupport(int kf_id, const std::set<int>& views, Pose3* T) {
    const KeyFrame& kf = map.keyframe(kf_id);
    const int newest = views.empty() ? -1 : *views.rbegin();
    std::set<int> kfs(views);
    for (int k : views) {
      for (int n : map.keyframe(k).BestCovisible(opt.triangulation_neighbours)) {
        if (n <= newest) kfs.insert(n);
      }
    }
    const std::vector<int> points = PointsOf(kfs);
    int inliers = 0;
    for (const double radius : {30.0, 6.0}) {
      std::vector<int> matches(kf.features.size(), -1);
      SearchByProjection(kf.features, kf.grid, points, *T, radius, &matches, false);
      if (std::count_if(matches.begin(), matches.end(), [](int p) { return p >= 0; }) < opt.loop_keypoint_min_inliers / 2) {
        return 0;
      }
      inliers = RefineOnPoints(kf.features, &matches, T);
    }
    return inliers;
  }

  // A robust refinement of *T on the matched map points alone (matches: a map point or -1
  // per keypoint of f); outliers are unmatched. Returns the inliers.
  int RefineOnPoints(const FrameFeatures& f, std::vector<int>* matches, Pose3* T) {
    std::vector<PoseObservation> obs;
    std::vector<int> of;
    for (size_t i = 0; i < matches->size(); ++i) {
      if ((*matches)[i] < 0) continue;
      obs.push_back({map.point((*matches)[i]).position, f.points[i], pyramid.inv_sigma2[static_cast<size_t>(f.octave[i])], 1.0,
                     false});
      of.push_back(static_cast<int>(i));
    }
    const int n = OptimizePose(cam, &obs, T);
    for (size_t j = 0; j < obs.size(); ++j) {
      if (obs[j].outlier) (*matches)[static_cast<size_t>(of[j])] = -1;
    }
    return n;
  }

  // The loop of SlamOptions::loop_closing at keyframe kf_id; true when it was applied.
  bool CloseMarkerLoop(int kf_id, FrameResult* r) {
    KeyFrame& kf = map.keyframe(kf_id);
    std::vector<int> used;  // features.markers indices seen large enough
    for (int j : loop_candidates) {
      const MarkerObservation& m = kf.features.markers[static_cast<size_t>(j)];
      loop_tried[m.id] = kf_id;
      if (m.side_px >= opt.loop_min_side_px) used.push_back(j);
    }
    int anchor = -1;  // the view whose solution is known, and which one
    int anchor_solution = 0;
    // First the old map's points: each IPPE solution of the largest view is tried
    // against them, and the one they support, clearly (or the one pose both lead them
    // to: seen head-on), is the anchor, with the pose they refine it to. This resolves an
    // ambiguous view however far the drift has turned the map, and checks an unambiguous one.
    int supported = -1;
    Pose3 T_supported;
    if (!used.empty()) {
      int largest = used.front();
      for (int j : used) {
        if (kf.features.markers[static_cast<size_t>(j)].side_px > kf.features.markers[static_cast<size_t>(largest)].side_px) largest = j;
      }
      const auto& m = kf.features.markers[static_cast<size_t>(largest)];
      std::set<int> old_views;
      for (const auto& o : map.FindMarker(m.id)->observations) old_views.insert(o.keyframe);
      int support[2];
      Pose3 T_s[2];
      for (int k = 0; k < 2; ++k) {
        T_s[k] = m.T_c_m[static_cast<size_t>(k)] * map.FindMarker(m.id)->T_w_m.inverse();
        support[k] = OldPointSupport(kf_id, old_views, &T_s[k]);
      }
      const int best = support[1] > support[0] ? 1 : 0;
      const Pose3 d = T_s[0] * T_s[1].inverse();
      const bool same = d.translation().norm() < 0.02 && RotationAngle(d.linear()) < M_PI / 180.0;
      if (support[best] >= opt.loop_keypoint_min_inliers && (same || support[best] >= 2 * support[1 - best])) {
        anchor = largest;
        anchor_solution = best;
        supported = support[best];
        T_supported = T_s[best];
      }
    }
    // Too few old points in view (a blank wall): the largest unambiguous view, or an
    // ambiguous one with one IPPE solution near the tracked pose's orientation (drift is
    // small in rotation) and the flipped one three times farther.
    for (int j : used) {
      if (supported >= 0) break;
      const MarkerObservation& m = kf.features.markers[static_cast<size_t>(j)];
      int solution = 0;
      if (m.Ratio() < opt.markers.min_ratio) {
        const Pose3 T_m_w = map.FindMarker(m.id)->T_w_m.inverse();
        double angle[2];
        for (int k = 0; k < 2; ++k) {
          angle[k] = RotationAngle((m.T_c_m[static_cast<size_t>(k)] * T_m_w).linear() * kf.T_c_w.linear().transpose());
        }
        solution = angle[1] < angle[0] ? 1 : 0;
        const double near = angle[solution], far = angle[1 - solution];
        if (near > opt.loop_max_correction_deg * M_PI / 180.0 || far < 3.0 * near) continue;
      }
      if (anchor < 0 || m.side_px > kf.features.markers[static_cast<size_t>(anchor)].side_px) {
        anchor = j;
        anchor_solution = solution;
      }
    }
    if (anchor < 0) return false;  // not a verifiable view yet: a later keyframe may give one
    const std::vector<int> large = used;  // before the disagreeing ones are dropped
    LoopEvent ev;
    ev.frame = kf.frame_index;
    ev.stamp = kf.stamp;
    ev.keyframe = kf_id;
    // The camera pose the old markers imply: the anchor's solution, refined over the
    // corners of all of them; a marker whose corners disagree is dropped. Where the old
    // map's points supported the anchor, the pose is the one they refined.
    const auto& am = kf.features.markers[static_cast<size_t>(anchor)];
    Pose3 T = am.T_c_m[static_cast<size_t>(anchor_solution)] * map.FindMarker(am.id)->T_w_m.inverse();
    const double inv_sigma2 = 1.0 / (opt.ba.marker_sigma_px * opt.ba.marker_sigma_px);
    for (int round = 0; round < 2; ++round) {
      std::vector<PoseObservation> obs;
      for (int j : used) {
        const auto& m = kf.features.markers[static_cast<size_t>(j)];
        const auto corners = map.FindMarker(m.id)->CornersWorld();
        for (size_t c = 0; c < 4; ++c) obs.push_back({corners[c], m.corners_undistorted[c], inv_sigma2, 1.0, false});
      }
      OptimizePose(cam, &obs, &T);
      std::vector<int> agree;
      for (size_t u = 0; u < used.size(); ++u) {
        bool all = true;
        for (size_t c = 0; c < 4; ++c) all = all && !obs[4 * u + c].outlier;
        if (all) agree.push_back(used[u]);
      }
      if (agree.size() == used.size()) break;
      used = agree;
      if (std::find(used.begin(), used.end(), anchor) == used.end() || round == 1) used.clear();
      if (used.empty()) break;
    }
    if (supported >= 0 && !used.empty()) {
      T = T_supported;  // the markers' corners and the old map's points
      ev.inliers = supported;
    }
    std::set<int> old;
    for (int j : large) {
      const MarkerObservation& m = kf.features.markers[static_cast<size_t>(j)];
      ev.markers.push_back(m.id);
      for (const auto& o : map.FindMarker(m.id)->observations) old.insert(o.keyframe);
    }
    ev.old_keyframes.assign(old.begin(), old.end());
    const auto observe = [&] {
      for (int j : used) map.markers()[kf.features.markers[static_cast<size_t>(j)].id].observations.push_back({kf_id, j});
    };
    const LoopOutcome outcome = SettleLoop(kf_id, T, old, used.empty() ? "rejected: the re-observed markers disagree on the camera pose" : "",
                                           &ev, r, observe);
    if (outcome == LoopOutcome::kRejected) {
      // Not applied; the markers go back to tracking (as without loop closure): held out
      // after a failed loop, they would leave tracking to the drifted keypoints alone.
      for (int id : ev.markers) loop_released.insert(id);
    }
    return outcome == LoopOutcome::kApplied;
  }

  enum class LoopOutcome { kRejected, kConsistent, kApplied };

  // A loop detected at keyframe kf_id (ev: what the detection found, old: the old
  // keyframes it re-observes), whose camera pose by the old part of the map is T:
  // rejected when `failed` says why verification failed or the correction is beyond the
  // bounds, recorded as consistent when it is below loop_min_correction_*, else applied:
  // a pose graph with the old part of the map fixed and the loop keyframe pinned to T,
  // `observe` (the re-observations the loop keyframe adds), the old map's points fused
  // into the new part, walls and rooms refitted. The event goes to loop_events.
  LoopOutcome SettleLoop(int kf_id, const Pose3& T, const std::set<int>& old, const std::string& failed, LoopEvent* event,
                         FrameResult* r, const std::function<void()>& observe) {
    LoopEvent& ev = *event;
    KeyFrame& kf = map.keyframe(kf_id);
    for (int k : ev.old_keyframes) ev.old_stamps.push_back(map.keyframe(k).stamp);
    const int newest_old = *old.rbegin();
    Eigen::Vector3d prev = map.keyframe(newest_old).Centre();
    for (int k = newest_old + 1; k <= kf_id; ++k) {
      if (map.keyframe(k).bad) continue;
      ev.path_m += (map.keyframe(k).Centre() - prev).norm();
      prev = map.keyframe(k).Centre();
    }
    if (failed.empty()) {  // else T is not a verified pose
      ev.correction_m = (T.inverse().translation() - kf.Centre()).norm();
      ev.correction_deg = RotationAngle(T.linear() * kf.T_c_w.linear().transpose()) * 180.0 / M_PI;
    }
    int bridges = 0;  // re-started segments in between: their placement was a guess
    for (int k = newest_old + 1; k <= kf_id; ++k) bridges += map.keyframe(k).segment_start ? 1 : 0;
    // A marker loop whose pose the old map's points verified may correct more.
    const double factor = ev.kind == "marker" && ev.inliers > 0 ? opt.loop_supported_correction_factor : 1.0;
    const double max_m =
        factor * (opt.loop_max_correction_m + opt.loop_max_correction_ratio * ev.path_m) + bridges * opt.bridge_correction_m;
    const double max_deg = factor * (opt.loop_max_correction_deg + 1.0 * ev.path_m) + bridges * opt.bridge_correction_deg;
    std::ostringstream why;
    if (!failed.empty()) {
      why << failed;
    } else if (ev.correction_m > max_m || ev.correction_deg > max_deg) {
      why.precision(3);
      why << "rejected: correction " << ev.correction_m << " m / " << ev.correction_deg << " deg beyond " << max_m
          << " m / " << max_deg << " deg for " << ev.path_m << " m of path";
    }
    r->loop = static_cast<int>(loop_events.size());
    if (!why.str().empty()) {
      ev.verdict = why.str();
      ev.rejected = true;
      loop_events.push_back(ev);
      return LoopOutcome::kRejected;
    }
    if (ev.correction_m < opt.loop_min_correction_m && ev.correction_deg < opt.loop_min_correction_deg) {
      ev.verdict = "consistent";
      observe();
      loop_events.push_back(ev);
      return LoopOutcome::kConsistent;
    }
    // Pose graph: the old part of the map fixed, the loop keyframe pinned to T.
    std::vector<Pose3> before(static_cast<size_t>(map.num_keyframes()));
    std::set<int> fixed;
    for (int k = 0; k < map.num_keyframes(); ++k) {
      before[static_cast<size_t>(k)] = map.keyframe(k).T_c_w;
      if (k <= newest_old) fixed.insert(k);
    }
    const std::vector<PoseGraphEdge> edges = EssentialGraph(map, opt.pose_graph);
    ev.pose_graph = OptimisePoseGraph(&map, edges, {{kf_id, T, 1e4}}, fixed, opt.pose_graph);
    MoveWithKeyFrames(&map, before);
    observe();
    // The old map's points seen again: fused into the loop keyframe and its neighbours.
    std::set<int> old_kfs(old.begin(), old.end());
    for (int k : old) {
      for (int n : map.keyframe(k).BestCovisible(opt.triangulation_neighbours)) old_kfs.insert(n);
    }
    const std::vector<int> old_points = PointsOf(old_kfs);
    std::vector<int> targets{kf_id};
    for (int n : kf.BestCovisible(opt.triangulation_neighbours)) {
      if (!old_kfs.count(n)) targets.push_back(n);
    }
    for (int k : targets) ev.fused_points += FuseInto(k, old_points);
    for (int k : targets) map.UpdateCovisibility(k);
    for (int k : old_kfs) map.UpdateCovisibility(k);
    // The semantic layer follows its markers.
    for (MapWall& w : map.walls()) {
      if (!w.markers.empty()) FitWall(map, &w);
    }
    RefitRooms(&map);
    ev.applied = true;
    ev.verdict = "applied";
    loop_events.push_back(ev);
    return LoopOutcome::kApplied;
  }

  // Keypoint loop closure (SlamOptions::keypoint_loops): the vocabulary, the keyframes'
  // bags of words, and the candidate groups of the last keyframe with their consistency.
  Vocabulary vocabulary;
  KeyFrameDatabase keyframe_db;
  int vocabulary_keyframes = 0;  // the map's keyframes when the vocabulary was trained
  struct LoopGroup {
    std::set<int> keyframes;
    int consistency = 0;  // keyframes in a row that found this group (this one included)
  };
  std::vector<LoopGroup> loop_groups;
  int last_keypoint_loop_kf = -1;

  // Trains the vocabulary once the map has enough keyframes (again when it has doubled),
  // indexing every keyframe but kf_id; returns kf_id's bag of words (empty without a
  // vocabulary).
  BowVector KeyFrameWords(int kf_id) {
    const int n = map.num_keyframes();
    if (vocabulary.empty() ? n >= opt.vocabulary_keyframes : n >= 2 * vocabulary_keyframes) {
      std::vector<const std::vector<Descriptor>*> images;
      for (int k = 0; k < n; ++k) {
        if (!map.keyframe(k).bad) images.push_back(&map.keyframe(k).features.descriptors);
      }
      vocabulary = Vocabulary::Train(images, opt.vocabulary);
      vocabulary_keyframes = n;
      keyframe_db.Clear();
      for (int k = 0; k < n; ++k) {
        if (k != kf_id && !map.keyframe(k).bad) keyframe_db.Add(k, vocabulary.Transform(map.keyframe(k).features.descriptors));
      }
      loop_groups.clear();
    }
    return vocabulary.Transform(map.keyframe(kf_id).features.descriptors);
  }

  // ORB-SLAM's loop detection: the groups of old keyframes (a candidate and its covisible
  // neighbours) that look like keyframe kf_id and have done so for
  // loop_keypoint_consistency keyframes in a row, each with its best-scoring keyframe.
  struct KeypointLoopCandidate {
    int best;                // the group's best-scoring keyframe
    std::set<int> group;     // it and its old covisible neighbours
    double score;            // the best keyframe's bag-of-words score
  };
  std::vector<KeypointLoopCandidate> KeypointLoopCandidates(int kf_id, const BowVector& bow) {
    const KeyFrame& kf = map.keyframe(kf_id);
    const int newest_old = kf_id - opt.loop_min_keyframes;
    std::vector<KeypointLoopCandidate> accepted;
    // The lowest score among the keyframe's covisible neighbours (those sharing at least
    // 15 points, ORB-SLAM's covisibility edges; all of them if none does).
    double min_score = 1.0;
    bool any = false;
    for (int pass = 0; pass < 2 && !any; ++pass) {
      for (const auto& [n, w] : kf.covisible) {
        const BowVector* b = keyframe_db.Find(n);
        if (!b || (pass == 0 && w < 15)) continue;
        min_score = std::min(min_score, Vocabulary::Score(bow, *b));
        any = true;
      }
    }
    if (!any || newest_old < 0 || (last_keypoint_loop_kf >= 0 && kf_id - last_keypoint_loop_kf < opt.loop_min_keyframes)) {
      loop_groups.clear();
      return accepted;
    }
    const auto old = [&](int k) { return k <= newest_old && !map.keyframe(k).bad && !kf.covisible.count(k); };
    const auto cands = keyframe_db.Query(bow, min_score, [&](int k) { return !old(k); });
    std::map<int, double> score_of;
    for (const auto& [sc, k] : cands) score_of[k] = sc;
    struct Group {
      double accumulated;
      int best;
      std::set<int> keyframes;
    };
    std::vector<Group> groups;
    double best_accumulated = 0.0;
    for (const auto& [sc, k] : cands) {
      Group g{sc, k, {k}};
      double best = sc;
      for (int n : map.keyframe(k).BestCovisible(10)) {
        if (!old(n)) continue;
        g.keyframes.insert(n);
        const auto it = score_of.find(n);
        if (it == score_of.end()) continue;
        g.accumulated += it->second;
        if (it->second > best) {
          best = it->second;
          g.best = n;
        }
      }
      best_accumulated = std::max(best_accumulated, g.accumulated);
      groups.push_back(std::move(g));
    }
    std::vector<LoopGroup> now;
    std::set<int> taken;  // best keyframes accepted already
    std::sort(groups.begin(), groups.end(), [](const Group& a, const Group& b) {
      return a.accumulated != b.accumulated ? a.accumulated > b.accumulated : a.best < b.best;
    });
    for (const Group& g : groups) {
      if (g.accumulated < 0.75 * best_accumulated) continue;
      int consistency = 1;
      for (const LoopGroup& prev : loop_groups) {
        const bool shared = std::any_of(g.keyframes.begin(), g.keyframes.end(), [&](int k) { return prev.keyframes.count(k) > 0; });
        if (shared) consistency = std::max(consistency, prev.consistency + 1);
      }
      now.push_back({g.keyframes, consistency});
      if (consistency >= opt.loop_keypoint_consistency && static_cast<int>(accepted.size()) < opt.loop_keypoint_verify &&
          taken.insert(g.best).second) {
        accepted.push_back({g.best, g.keyframes, score_of[g.best]});
      }
    }
    loop_groups = std::move(now);
    return accepted;
  }

  // Verifies a keypoint loop between keyframe kf_id and an old group: the keyframe's
  // keypoints matched to the group's map points by descriptor, PnP RANSAC, then a search
  // by projection at the pose found and a refinement. Returns the inliers (the pose in *T).
  int VerifyKeypointLoop(int kf_id, const std::set<int>& group, Pose3* T) {
    const KeyFrame& kf = map.keyframe(kf_id);
    const FrameFeatures& f = kf.features;
    const std::vector<int> points = PointsOf(group);
    // Descriptor matches within the vocabulary's nodes two levels above the words (10^2
    // of them): a hundredth of the comparisons of matching every pair.
    const int level = std::max(1, vocabulary.depth() - 2);
    std::map<int, std::vector<int>> keypoints_in;
    for (size_t i = 0; i < f.size(); ++i) keypoints_in[vocabulary.NodeAt(f.descriptors[i], level)].push_back(static_cast<int>(i));
    std::vector<int> matches(f.size(), -1);
    for (int p : points) {
      const auto bucket = keypoints_in.find(vocabulary.NodeAt(map.point(p).descriptor, level));
      if (bucket == keypoints_in.end()) continue;
      BestTwo b;
      for (int i : bucket->second) b.Add(HammingDistance(map.point(p).descriptor, f.descriptors[static_cast<size_t>(i)]), i);
      if (!b.Passes(50, 0.8) || matches[static_cast<size_t>(b.index)] >= 0) continue;
      matches[static_cast<size_t>(b.index)] = p;
    }
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> img;
    std::vector<int> kp;
    for (size_t i = 0; i < matches.size(); ++i) {
      if (matches[i] < 0) continue;
      const Eigen::Vector3d& X = map.point(matches[i]).position;
      obj.emplace_back(static_cast<float>(X.x()), static_cast<float>(X.y()), static_cast<float>(X.z()));
      img.emplace_back(static_cast<float>(f.points[i].x()), static_cast<float>(f.points[i].y()));
      kp.push_back(static_cast<int>(i));
    }
    if (static_cast<int>(obj.size()) < opt.loop_keypoint_min_inliers / 2) return 0;
    const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
    cv::Mat rvec, tvec;
    std::vector<int> inl;
    cv::setRNGSeed(kf_id);  // repeatable RANSAC
    if (!cv::solvePnPRansac(obj, img, K, cv::noArray(), rvec, tvec, false, 300, 4.0f, 0.99, inl, cv::SOLVEPNP_EPNP) ||
        static_cast<int>(inl.size()) < opt.loop_keypoint_min_inliers / 2) {
      return 0;
    }
    *T = PoseFromRvecTvec(rvec, tvec);
    std::vector<int> verified(f.size(), -1);
    for (int i : inl) verified[static_cast<size_t>(kp[static_cast<size_t>(i)])] = matches[static_cast<size_t>(kp[static_cast<size_t>(i)])];
    if (RefineOnPoints(f, &verified, T) < opt.loop_keypoint_min_inliers / 2) return 0;
    SearchByProjection(f, kf.grid, points, *T, 4.0, &verified, false);
    return RefineOnPoints(f, &verified, T);
  }

  // Why the markers contradict a keypoint loop's pose T for keyframe kf_id ("" if they do
  // not): marker ids are unique, so they expose a place that only looks like an old one
  // (repeated posters, doors). The markers of the old part of the map (first seen up to
  // keyframe newest_old, so in the frame T is in) that T puts well inside the image,
  // facing the camera and at least 20 px large must be detected there (within 20 px plus
  // 5 % of the side), and no marker the keyframe detects may be elsewhere.
  std::string MarkersContradict(int kf_id, const Pose3& T, int newest_old) const {
    const KeyFrame& kf = map.keyframe(kf_id);
    for (const auto& [id, mm] : map.markers()) {
      if (!mm.valid || mm.observations.empty() || mm.observations.front().keyframe > newest_old) continue;
      const auto corners = mm.CornersWorld();
      std::array<Eigen::Vector2d, 4> uv;
      bool inside = true;
      for (size_t c = 0; c < 4 && inside; ++c) {
        const Eigen::Vector3d pc = T * corners[c];
        inside = pc.z() > 0.1;
        if (inside) uv[c] = cam.Project(pc);
        inside = inside && uv[c].x() >= 10 && uv[c].y() >= 10 && uv[c].x() < cam.width - 10 && uv[c].y() < cam.height - 10;
      }
      const MarkerObservation* seen = nullptr;
      for (const auto& m : kf.features.markers) seen = m.id == id ? &m : seen;
      if (!inside) {
        if (seen) return "rejected: marker " + std::to_string(id) + " is in view, the loop's pose puts it outside";
        continue;
      }
      double side = 0.0;
      for (size_t c = 0; c < 4; ++c) side += 0.25 * (uv[c] - uv[(c + 1) % 4]).norm();
      const Eigen::Vector3d normal = T.linear() * mm.T_w_m.linear().col(2);
      const Eigen::Vector3d centre = T * mm.T_w_m.translation();
      if (side < 20.0 || normal.dot(centre) > -0.3 * centre.norm()) continue;  // small, or seen edge-on
      if (!seen) return "rejected: marker " + std::to_string(id) + " should be in view at the loop's pose, it is not";
      double err = 0.0;
      for (size_t c = 0; c < 4; ++c) err = std::max(err, (seen->corners_undistorted[c] - uv[c]).norm());
      if (err > 20.0 + 0.05 * side) return "rejected: marker " + std::to_string(id) + " is " + std::to_string(static_cast<int>(err)) + " px from where the loop's pose puts it";
    }
    return "";
  }

  // Detects, verifies and settles a keypoint loop at keyframe kf_id (when `detect`), and
  // indexes the keyframe. Returns whether a loop was applied.
  bool CloseKeypointLoop(int kf_id, bool detect, FrameResult* r) {
    const BowVector bow = KeyFrameWords(kf_id);
    if (bow.empty()) return false;
    bool applied = false;
    const std::vector<KeypointLoopCandidate> candidates = detect ? KeypointLoopCandidates(kf_id, bow) : std::vector<KeypointLoopCandidate>{};
    for (const auto& [best, group, score] : candidates) {
      const auto t0 = Clock::now();
      Pose3 T = map.keyframe(kf_id).T_c_w;
      const int inliers = VerifyKeypointLoop(kf_id, group, &T);
      LoopEvent ev;
      ev.kind = "keypoints";
      ev.frame = map.keyframe(kf_id).frame_index;
      ev.stamp = map.keyframe(kf_id).stamp;
      ev.keyframe = kf_id;
      ev.old_keyframes.assign(group.begin(), group.end());
      ev.inliers = inliers;
      ev.score = score;
      std::ostringstream failed;
      if (inliers < opt.loop_keypoint_min_inliers) {
        failed << "rejected: " << inliers << " keypoint inliers, " << opt.loop_keypoint_min_inliers << " needed";
      } else {
        failed << MarkersContradict(kf_id, T, *group.rbegin());
      }
      ev.verify_s = Seconds(t0, Clock::now());  // the pose graph and adjustment are timed apart
      const LoopOutcome outcome = SettleLoop(kf_id, T, group, failed.str(), &ev, r, [] {});
      if (outcome == LoopOutcome::kRejected) continue;
      last_keypoint_loop_kf = kf_id;
      loop_groups.clear();
      applied = outcome == LoopOutcome::kApplied;
      break;
    }
    keyframe_db.Add(kf_id, bow);
    return applied;
  }

  std::set<int> walled_markers;           // markers that have been on a wall
  std::map<int, std::set<int>> room_walls;  // walls that have been in each room
  int last_loop_kf = -1;

  void LocalMapping(int kf_id, FrameResult* r) {
    map.UpdateCovisibility(kf_id);
    CullRecentPoints(kf_id);
    CreateNewPoints(kf_id);
    map.UpdateCovisibility(kf_id);
    Fuse(kf_id);
    map.UpdateCovisibility(kf_id);
    const bool loops = opt.semantic && opt.global_ba && opt.semantic_loops;
    std::map<int, int> wall_before;  // the walls and rooms before this keyframe's update
    std::vector<MapRoom> rooms_before;
    if (loops) {
      for (const auto& [id, m] : map.markers()) wall_before[id] = map.WallOfMarker(id);
      rooms_before = map.rooms();
    }
    bool closed = !loop_candidates.empty() && CloseMarkerLoop(kf_id, r);
    loop_candidates.clear();
    if (opt.loop_closing && opt.keypoint_loops) closed = CloseKeypointLoop(kf_id, !closed && r->loop < 0, r) || closed;
    if (opt.semantic) UpdateWalls(&map, opt.rooms, opt.walls);
    if (ba_options.rooms) UpdateRooms(&map, *opt.rooms, opt.room_layer);
    if (closed) {
      if (opt.global_ba) r->global_ba = GlobalBundleAdjustment(&map, cam, pyramid, ba_options);
      loop_events[static_cast<size_t>(r->loop)].global_ba = r->global_ba;
    } else if (map.num_keyframes() >= 2) {
      r->ba = LocalBundleAdjustment(&map, kf_id, cam, pyramid, ba_options);
    }
    if (loops && !closed) {
      r->loop_reason = SemanticLoop(kf_id, wall_before, rooms_before);
      if (!r->loop_reason.empty()) {
        r->semantic_loop = true;
        r->global_ba = GlobalBundleAdjustment(&map, cam, pyramid, ba_options);
      }
    }
    last_matches.clear();
    for (int p : map.keyframe(kf_id).point_of) {
      if (p >= 0 && !map.point(p).bad) last_matches.push_back(p);
    }
  }
};

System::System(const CameraCalibration& calibration, const SlamOptions& options)
    : impl_(std::make_unique<Impl>(calibration, options)) {
  CheckCpuSupportsBuild();
  options.Check();
  calibration.Check();
}

System::~System() = default;

const Map& System::map() const { return impl_->map; }
const std::vector<FrameResult>& System::results() const { return impl_->results; }
const SlamOptions& System::options() const { return impl_->opt; }
const std::vector<LoopEvent>& System::loops() const { return impl_->loop_events; }
const std::vector<TrackedMatch>& System::last_matches() const { return impl_->recorded_matches; }
int System::resets() const { return impl_->resets; }
int System::loaded_keyframes() const { return impl_->loaded_keyframes; }

LocalBaStats System::GlobalOptimise() {
  Finish();
  Impl& m = *impl_;
  if (!m.opt.global_ba || m.map.num_keyframes() < 2) return {};
  if (m.opt.semantic) UpdateWalls(&m.map, m.opt.rooms, m.opt.walls);
  if (m.ba_options.rooms) UpdateRooms(&m.map, *m.opt.rooms, m.opt.room_layer);
  LocalBaStats stats = GlobalBundleAdjustment(&m.map, m.cam, m.pyramid, m.ba_options);
  // The whole map refined, walls split while it had drifted may agree again (corridor_small:
  // two pairs 25 cm apart before, 2-4 cm after): merged, the map is adjusted once more.
  if (m.opt.semantic && !stats.rejected && UpdateWalls(&m.map, m.opt.rooms, m.opt.walls) > 0) {
    if (m.ba_options.rooms) UpdateRooms(&m.map, *m.opt.rooms, m.opt.room_layer);
    const double first_s = stats.seconds;
    stats = GlobalBundleAdjustment(&m.map, m.cam, m.pyramid, m.ba_options);
    stats.seconds += first_s;
  }
  return stats;
}

void System::LoadMap(Map map) {
  Impl& m = *impl_;
  if (!m.results.empty()) throw InputError("a map can only be loaded before the first frame");
  for (int k = 0; k < map.num_keyframes(); ++k) {
    for (int o : map.keyframe(k).features.octave) {
      if (o >= m.pyramid.levels()) {
        throw InputError("the map has keypoints of pyramid level " + std::to_string(o) + ", this run extracts " +
                         std::to_string(m.pyramid.levels()) + " levels (give the --features/ORB settings it was made with)");
      }
    }
  }
  m.map = std::move(map);
  m.loaded_keyframes = m.map.num_keyframes();
  int last = -1;
  for (int k = 0; k < m.map.num_keyframes(); ++k) last = m.map.keyframe(k).bad ? last : k;
  if (last < 0) return;  // nothing in it: start as usual
  m.state = TrackState::kLost;
  m.metric = true;
  m.last_kf = m.ref_kf = last;
  m.last_T_c_w = m.map.keyframe(last).T_c_w;
  m.last_tracked_stamp = -1e9;  // no bound on how far the camera is from it
  m.last_kf_stamp = -1e9;
  m.last_kf_index = -1;
}

Pose3 System::FramePose(const FrameResult& r) const {
  if (r.reference_keyframe < 0) return r.T_w_c;
  return impl_->CameraPose(r).inverse();
}

const FrameResult& System::Track(int index, double stamp, FrameFeatures features) {
  Impl& s = *impl_;
  const auto t0 = Clock::now();
  s.recorded_matches.clear();
  FrameResult r;
  r.index = index;
  r.stamp = stamp;
  r.keypoints = static_cast<int>(features.size());
  r.markers_detected = static_cast<int>(features.markers.size());
  if (s.state == TrackState::kNotInitialised) {
    if (s.Initialise(features, index, stamp, &r)) {
      s.state = TrackState::kTracking;
      const auto t1 = Clock::now();
      s.LocalMapping(s.last_kf, &r);
      r.t_mapping_s = Seconds(t1, Clock::now());
      s.StartedAt(stamp, &r);
    }
    r.t_track_s = Seconds(t0, Clock::now()) - r.t_mapping_s;
    s.results.push_back(r);
    if (r.state == TrackState::kTracking) {
      s.Resumed(s.results.size() - 1, stamp);
    } else {
      s.KeepUntracked(s.results.size() - 1, index, stamp, std::move(features));
    }
    return s.results.back();
  }
  // The rolling shutter compensated at the rate the last two frame steps agree on (a second
  // pass at the rate of the tracked pose, or an exponentially smoothed rate, lagging a
  // turn, did not do better on seq04).
  if (s.opt.rolling_shutter && s.calib.rolling_shutter_line_s && s.velocity) {
    CompensateRollingShutter(s.cam, *s.calib.rolling_shutter_line_s,
                             TurnRate(s.previous_angular_rate, s.angular_rate), &features);
  }
  std::vector<Eigen::Vector2d> raw_points;
  Impl::RawCorners raw_corners;
  if (s.opt.rolling_shutter_flow && s.calib.rolling_shutter_line_s) {
    raw_points = features.points;
    raw_corners = Impl::CornersOf(features);
  }
  const FeatureGrid grid(features.points, s.calib.image_width, s.calib.image_height);
  Pose3 T;
  std::vector<int> matches;
  // After a coasted frame (SlamOptions::coast) the frame is tracked as after a loss, and
  // if that fails, frame to frame from the coasted one.
  const bool after_coast = s.coasted.has_value();
  bool continuous = !after_coast && !s.results.empty() && s.results.back().state == TrackState::kTracking;
  bool ok = s.TrackFrame(features, grid, continuous, stamp, &T, &matches, &r);
  std::vector<std::optional<Eigen::Vector3d>> frame_to_frame_X;
  if (!ok && continuous && s.TrackFrameToFrame(features, grid, index, stamp, &T, &frame_to_frame_X, &r)) {
    ok = true;
    matches.assign(features.size(), -1);
  }
  if (!ok && after_coast && s.TrackFromCoasted(features, grid, index, stamp, &T, &frame_to_frame_X, &r)) {
    ok = true;
    continuous = true;  // the motion model goes on through the coasted frame
    matches.assign(features.size(), -1);
  }
  s.coasted.reset();
  if (!r.frame_to_frame) {
    s.frame_to_frame_since = -1.0;
  } else if (s.frame_to_frame_since < 0.0) {
    s.frame_to_frame_since = stamp;
  }
  const auto t1 = Clock::now();
  r.t_track_s = Seconds(t0, t1);
  if (!ok && continuous && s.Coast(features, index, stamp, r)) {
    s.state = r.state = TrackState::kLost;
    r.coasted = true;
    s.results.push_back(r);
    if (s.pending_backtrack) s.RunBacktrack();  // as after any loss
    s.KeepUntracked(s.results.size() - 1, index, stamp, std::move(features));
    return s.results.back();
  }
  if (!ok) {
    s.state = TrackState::kLost;
    s.velocity.reset();
    r.state = TrackState::kLost;
    // Lost right after initialisation, and not back within a moment (a small marker
    // flickering out of detection): the map is too small to relocalise in; start over.
    if (s.map.num_keyframes() <= s.opt.reset_max_keyframes && stamp - s.last_tracked_stamp > s.opt.short_loss_s) {
      s.Reset();
    } else if (s.opt.bridge && s.metric && stamp - s.last_tracked_stamp >= s.opt.bridge_after_s &&
               s.Bridge(features, index, stamp, &r)) {
      // Lost in unmapped space: a new segment of the same map from here.
      r.segment_start = true;
      const auto t2 = Clock::now();
      s.LocalMapping(s.last_kf, &r);
      r.t_mapping_s = Seconds(t2, Clock::now());
      s.state = TrackState::kTracking;
      s.ref_kf = s.last_kf;
      s.StartedAt(stamp, &r);
      r.t_track_s = Seconds(t0, Clock::now()) - r.t_mapping_s;
      s.results.push_back(r);
      s.Resumed(s.results.size() - 1, stamp);
      return s.results.back();
    }
    s.results.push_back(r);
    if (s.pending_backtrack) s.RunBacktrack();  // the map will not grow there any more
    s.KeepUntracked(s.results.size() - 1, index, stamp, std::move(features));
    return s.results.back();
  }
  T = Orthonormalised(T);
  if (continuous && s.probation && s.ProbationFails(features, T, r.markers_used, stamp)) {
    r.state = TrackState::kLost;
    r.relocalisation_undone = true;
    s.results.push_back(r);
    s.KeepUntracked(s.results.size() - 1, index, stamp, std::move(features));
    return s.results.back();
  }
  if (!continuous) {
    s.probation.reset();  // lost on probation: what it saw is not mapped
    if (r.relocalised && s.opt.reloc_probation_s > 0.0) {
      s.probation = Impl::Probation{s.results.size(), stamp, s.last_T_c_w, s.last_tracked_stamp, {}, {}};
    }
  }
  if (!raw_points.empty() && continuous) {
    s.CompensateByImageMotion(index, stamp, raw_points, raw_corners, &features, &matches, &T, &r);
  }
  if (s.opt.record_matches) s.RecordMatches(features, matches);
  if (continuous && r.markers_used > 0) s.aliased_places.clear();  // a marker tells the map's places apart again
  s.state = r.state = TrackState::kTracking;
  if (!continuous) {
    s.lost_since_kf = true;
    // resumed anywhere in the map: the keyframes from here may not be the segment's
    s.segment_unscaled = false;
  }
  // A lost stretch breaks the motion model.
  if (continuous) {
    const double dt = stamp - s.last_tracked_stamp;
    if (dt > 0.0) {
      const Eigen::Vector3d v = (T.inverse().translation() - s.last_T_c_w.inverse().translation()) / dt;
      s.world_velocity = 0.8 * s.world_velocity + 0.2 * v;
    }
    s.previous_angular_rate = s.velocity ? s.angular_rate : Eigen::Vector3d::Zero();
    s.velocity = Orthonormalised(T * s.last_T_c_w.inverse());
    s.angular_rate = CameraAngularRate(s.velocity->linear(), dt);
  } else {
    s.velocity.reset();
  }
  s.last_T_c_w = T;
  s.last_tracked_stamp = stamp;
  r.T_w_c = T.inverse();
  const bool need_keyframe = r.frame_to_frame ? stamp - s.last_kf_stamp >= s.opt.frame_to_frame_keyframe_s
                                              : s.NeedKeyFrame(features, T, r.inliers, stamp, index);
  if (need_keyframe) {
    s.CreateKeyFrame(features, index, stamp, T, matches);
    r.keyframe = true;
    s.LocalMapping(s.last_kf, &r);
    r.t_mapping_s = Seconds(t1, Clock::now());
    s.last_T_c_w = s.map.keyframe(s.last_kf).T_c_w;  // the optimised pose
    r.T_w_c = s.last_T_c_w.inverse();
  } else {
    s.last_matches.clear();
    for (int p : matches) {
      if (p >= 0) s.last_matches.push_back(p);
    }
  }
  r.reference_keyframe = s.ref_kf;
  r.T_c_ref = s.last_T_c_w * s.map.keyframe(s.ref_kf).T_c_w.inverse();
  s.KeepPreviousFrame(index, features, s.last_T_c_w, matches, frame_to_frame_X, r.keyframe ? s.last_kf : -1);
  if (!raw_points.empty() && s.prev_frame && s.prev_frame->index == index) {
    s.prev_frame->stamp = stamp;
    s.prev_frame->raw_points = std::move(raw_points);
    s.prev_frame->raw_corners = std::move(raw_corners);
  }
  s.results.push_back(r);
  if (!continuous || after_coast) {
    s.Resumed(s.results.size() - 1, stamp);  // after coasting: the coasted frame tracked backwards
  } else if (s.pending_backtrack && stamp - s.pending_backtrack->resume_stamp >= s.opt.backtrack_delay_s) {
    s.RunBacktrack();
  }
  return s.results.back();
}

void System::Finish() {
  if (impl_->pending_backtrack) impl_->RunBacktrack();
}

}  // namespace mhslam::slam
