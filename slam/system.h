// The monocular ORB + marker SLAM (UcoSLAM-style baseline): initialisation from an
// unambiguous marker, tracking against the local map (motion model, projection
// search, Gauss-Newton pose refinement over points and marker corners), keyframe
// policy, and synchronous local mapping (marker landmarks, triangulation, fusion,
// point culling, Ceres local bundle adjustment). Frames go in in order; the same
// input gives the same output.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "slam/frame.h"
#include "slam/map.h"
#include "slam/optimizer.h"
#include "slam/orb_extractor.h"
#include "slam/place_recognition.h"
#include "slam/pose_graph.h"
#include "slam/room_dictionary.h"
#include "slam/rooms.h"
#include "slam/walls.h"

namespace mhslam::slam {

enum class TrackState { kNotInitialised, kTracking, kLost };
const char* TrackStateName(TrackState s);

struct SlamOptions {
  OrbOptions orb;
  MarkerDetectorOptions markers;
  // Semantic mode: walls from the mapped markers (slam/walls.h) with marker-to-wall
  // factors in the bundle adjustment, and rooms from the dictionary (slam/rooms.h)
  // with wall-to-room factors; off, the identical code path is the baseline.
  bool semantic = false;
  WallOptions walls;
  std::optional<RoomDictionary> rooms;  // which room each marker id is in (ids only)
  RoomOptions room_layer;               // rooms from the dictionary (slam/rooms.h)
  // An initialising marker of at least init_min_marker_side_px starts the map at once;
  // one of init_fallback_marker_side_px after init_max_wait_s of waiting for a bigger one
  // (by default: never). The keyframes that follow the start are placed by its views, and
  // their baseline sets the scale of the map: at 30 px (2.6 m for 0.17 m markers) its
  // distance is good to about 4 cm against 10-15 cm of baseline, and the ci forms of
  // seq03, seq05 and seq06 started at a half to a fourteenth of the metric scale (SE(3)
  // ATE 1.6-3.4 m); waiting for 45 px (1.8 m), 0.08-0.45 m. A wait of 1 s gave seq01 and
  // seq02 back their 30 px starts (0.16 -> 0.50 m, 0.08 -> 1.39 m). 0: the first
  // unambiguous marker of 30 px starts at once, as short clips may want.
  double init_min_marker_side_px = 45.0;
  double init_fallback_marker_side_px = 30.0;
  double init_max_wait_s = std::numeric_limits<double>::infinity();
  // A marker's pose is taken from one unambiguous view only when that view is at least
  // this large; a smaller one waits for a larger view or for the views that resolve it
  // (TryInitMarker). The IPPE error ratio of a small marker is a ratio of two noise-level
  // errors: seq04's marker straight ahead through the first door, mapped from one 16 px
  // view (ratio 6.4, 6.5 m away), was 27 deg off in the baseline's map and 49 deg in the
  // semantic one's (the first 60 s, 4 spp); from 20 px on the largest marker errors there
  // were 8 and 13 deg. ci suite: only seq04 moved, baseline 0.654 -> 0.559 m, semantic
  // 0.836 -> 0.520 m (+15 % -> -7 % against the baseline).
  double single_view_min_side_px = 20.0;
  int reset_max_keyframes = 3;       // lost with a map this small: start over
  // Without an unambiguous marker, start from two views of two or more ambiguous ones
  // (System::Impl::InitialiseFromMarkerViews) whose corners they explain to this error.
  bool marker_views_init = true;
  double marker_views_max_error_px = 1.5;
  bool two_view_init = true;          // without an unambiguous marker, start from two views ...
  double two_view_delay_s = 3.0;      // ... once this long has passed without one
  int two_view_max_gap_frames = 30;   // the two views at most this many frames apart
  double max_marker_jump_m = 0.25;   // while tracking, a marker pose this far from the
  double max_marker_jump_deg = 15.0; // motion model's prediction is not believed
  double max_track_deviation_m = 0.12;   // a tracked pose this far from the motion model's
  double max_track_deviation_deg = 8.0;  // prediction a frame is a wrong solution (aliased
                                         // texture, flipped marker): the frame is lost
  double keyframe_ratio = 0.6;     // keyframe when inliers < ratio x the reference keyframe's tracked points
  double max_keyframe_gap_s = 1.0; // ... or when this long has passed since the last one
  double bootstrap_baseline = 0.1; // metres: keyframe spacing while the map has no points yet
  int min_inliers = 20;            // point inliers needed to call a frame tracked without markers
  // Tracking on points crowded into a sliver of the image cannot tell a turn from a
  // sideways step: in a turn the map lags the view (what comes in at the leading edge is
  // seen by one keyframe only), the matched points bunch up at the trailing edge (a 60 px
  // sliver of 640 in a rendered room turning at 37 deg/s), the pose slides along that
  // direction (0.5 deg a frame too much turn, the step the wrong way), the next keyframe is
  // placed on the slid pose and the points triangulated from it come out at half the map's
  // scale, keyframe after keyframe. With pose_floor_accel > 0 the motion model's
  // prediction holds the directions the points leave free: where the pose's information
  // (translation as an angle at the points' median depth) is below that of an angle of
  // 0.5 a dt^2 (a = pose_floor_accel rad/s^2, dt the frame interval), the prediction adds
  // the lack, in those directions only (the remedy for degenerate directions of Zhang,
  // Kaess and Singh, ICRA 2016, with a prior where they project the update). Off by
  // default (README: at 30 frames/s a turning room kept its scale, the ci forms at 15
  // frames/s lost).
  double pose_floor_accel = 0.0;
  int match_threshold = 75;        // Hamming distance of a projection match
  int triangulation_threshold = 55;
  int triangulation_neighbours = 10;
  int relocalisation_candidates = 12;  // keyframes tried, nearest the last known position first
  // A relocalisation from keypoints alone is on probation for reloc_probation_s (0: off)
  // or until a mapped marker is tracked: the markers it sees first are mapped only when
  // it ends. A marker detected where the map holds one of another id (slam/
  // marker_consistency.h), in a frame it tracks or tracks backwards, undoes it: those
  // frames are reported lost, and keypoints alone may not relocalise within
  // reloc_alias_radius_m of that pose until a marker has been tracked (a look-alike
  // place: seq03's identical offices). A candidate pose with such a marker in its own
  // frame is not taken. The keyframes made on probation stay (a map cannot drop
  // keyframes yet): an undone relocalisation leaves them at the look-alike place.
  double reloc_probation_s = 2.0;
  double reloc_alias_radius_m = 2.0;
  double max_speed_mps = 2.0;          // a relocalised pose is at most this fast from the last tracked one
  double max_turn_dps = 120.0;         // ... and turned at most this fast (degrees a second)
  double short_loss_s = 1.0;           // lost this briefly, an ambiguous marker view is resolved by
                                       // the one IPPE solution reachable from the last tracked pose
  int spatial_neighbours = 10;         // keyframes added to the local map by position and view
  double spatial_neighbour_m = 2.0;    // ... within this distance
  double min_parallax_deg = 1.0;
  // A map started from two views takes its scale from the first marker whose corners two
  // keyframes see this far apart in angle (triangulated against the marker's size; at 3 deg and
  // 0.3 px corner noise the side is good to about 2 %, and the bundle adjustment refines
  // it with every marker view). Markers on a corridor's side walls are seen at 60-75 deg
  // from their normal while the camera walks past (seq04: 4.3-4.9 deg between the first
  // and last keyframes that see them).
  double scale_min_parallax_deg = 3.0;
  // A small marker seen head-on stays ambiguous for many keyframes: its two IPPE
  // solutions explain every view alike. With ambiguous_marker_max_points > 0, where
  // keypoints cannot carry the track (the newest keyframe that sees it holds fewer map
  // points than that: a blank wall), the better solution over all its views is taken
  // once ambiguous_marker_views keyframes see it, so tracking goes on from marker to
  // marker and the bundle adjustment refines the pose as the views spread. Off by
  // default (`--ambiguous-markers` sets 50): on a blank wall of head-on markers (noise
  // seed 3) 89 % of the frames were tracked instead of 5 %, and on the ci forms (three
  // seeds, baseline) marker_wall_small 93.1 % instead of 67.5 % (ATE 0.099 -> 0.107 m),
  // seq03 0.52 -> 0.37 m, seq05 0.22 -> 0.25 m, the five others unchanged; but seed 1,
  // the ci profile's, put seq05 at 0.078 -> 0.164 m and left marker_wall_small's semantic
  // mode 45 % behind its baseline (0.132 against 0.091 m).
  int ambiguous_marker_views = 2;
  int ambiguous_marker_max_points = 0;
  // A new point nearer a keyframe than this share of the nearest of the points it
  // already sees (their 5th percentile depth) is not created: a keyframe placed on few
  // matches triangulates its neighbours' keypoints into a layer in front of the camera
  // (corridor_small, a turn at the end wall 1 m away: points at 0.1-0.35 m), and the
  // layer, moving with each keyframe, then holds the pose still while the camera walks.
  double new_point_min_depth_ratio = 0.5;
  LocalBaOptions ba;
  bool global_ba = true;  // GlobalOptimise does something (off: the local adjustments only)
  // Semantic mode: a wall or room re-visited (a marker joins a wall, or a wall a room,
  // none of whose other members the local window sees) optimises the whole map. On by
  // default (`--no-semantic-loops` is the ablation): over the frames both tracked, the
  // ci forms' semantic runs (three seeds, 27 runs) summed 7.28 m with it against 8.81 m
  // without (worse in 5 runs, better in 13), and at full length (30 frames/s, 4 spp,
  // seeds 1-3) seq01 went 0.808 -> 0.607 m and seq06 1.022 -> 0.316 m (baseline 0.945
  // and 0.297 m; README).
  bool semantic_loops = true;
  // A new keyframe does not take the view of a mapped marker that both of the view's IPPE
  // solutions see turned more than this many degrees against the map (the map has
  // drifted from the marker: its view would pull the local adjustment to the old map).
  // 0: off (experimental).
  double keyframe_marker_max_turn_deg = 0.0;
  // Marker loop closure (UcoSLAM's): a mapped marker that no keyframe has seen for
  // loop_min_keyframes keyframes, none of whose keyframes is covisible with the tracking
  // reference keyframe, is held out of tracking when it comes back into view (its pose
  // belongs to the old, drifted-from part of the map), and the next keyframe
  // that sees it unambiguously and at least loop_min_side_px large closes a loop: the
  // camera pose the old markers imply (all of them in view, refined together, each
  // within the corner chi-square) becomes a prior in a pose graph over the essential
  // graph, with the keyframes up to the markers' last observation fixed; points and
  // markers follow their keyframes, the old map's points are fused into the new
  // keyframe's, and the whole map is bundle-adjusted. A correction beyond
  // loop_max_correction_m + loop_max_correction_ratio x the path walked since (or
  // loop_max_correction_deg + 1 deg per metre) is rejected and logged, and its markers
  // go back to tracking; one below loop_min_correction_* is consistent and only recorded.
  // The IPPE solution of the loop's largest view is the one the old map's points
  // support (each solution's pose is searched by projection for them and refined on
  // them; at least loop_keypoint_min_inliers, twice the other's, or the one pose both
  // lead to), which also gives the loop's pose; where they are too few, an unambiguous
  // view, or the solution near the tracked orientation. A loop the points support may
  // correct loop_supported_correction_factor times the bound. With loop closing on,
  // the old part of the map (loop_min_keyframes back, not covisible with the tracking
  // reference) is kept out of tracking's spatial neighbours, so that a revisit is
  // closed as a loop rather than absorbed.
  // Off by default: on corridor_small (1 spp, three seeds, both modes) a held-out
  // marker whose loop cannot be closed at once leaves tracking to drifted keypoints,
  // and the runs got worse (0.08 -> 0.11-1.06 m ATE); see the README.
  bool loop_closing = false;
  int loop_min_keyframes = 15;
  double loop_min_side_px = 30.0;
  double loop_max_correction_m = 0.3;
  double loop_max_correction_ratio = 0.1;
  double loop_max_correction_deg = 10.0;
  double loop_supported_correction_factor = 2.0;
  double loop_min_correction_m = 0.01;
  double loop_min_correction_deg = 0.3;
  // Keypoint loop closure (with loop_closing; ORB-SLAM's): each keyframe's bag of words
  // (slam/place_recognition.h, a vocabulary trained on the map's own keyframes once it
  // has vocabulary_keyframes of them, and again each time it has doubled) is queried
  // against the keyframes outside its covisible neighbours and older than
  // loop_min_keyframes. Candidates score at least the lowest score of the keyframe's own
  // neighbours; a candidate's group (it and its covisible neighbours) must come back
  // for loop_keypoint_consistency keyframes in a row (the loop_keypoint_verify best of
  // them are verified). Verified geometrically: the
  // keyframe's keypoints matched to the group's map points by descriptor, PnP RANSAC,
  // a guided search by projection and a refinement with at least
  // loop_keypoint_min_inliers inliers; the pose found then closes the loop as a marker's
  // does (pose graph, fusion, global bundle adjustment), with the same correction bounds.
  bool keypoint_loops = true;
  bool marker_loops = true;  // with loop_closing (off: keypoint loops only, an ablation)
  int vocabulary_keyframes = 10;
  int loop_keypoint_consistency = 3;
  int loop_keypoint_min_inliers = 50;
  int loop_keypoint_verify = 2;  // candidate groups verified per keyframe, at most
  VocabularyOptions vocabulary;
  PoseGraphOptions pose_graph;
  // Lost for bridge_after_s in a metric map and not relocalised (the camera walked on
  // into unmapped space), tracking re-starts in the same map: from an unambiguous new
  // marker, or from two views scaled by the speed the camera had, placed at the pose
  // extrapolated from the last tracked one (at most bridge_max_extrapolation_s). The
  // segment's link to the old map is a guess: a weak edge in the pose graph
  // (pose_graph.segment_weight), and a loop across it may correct up to
  // bridge_correction_m / _deg more.
  // Off by default: on seq06 (1 spp) it tracked 60 % of the frames instead of 19 %, but
  // the guessed placements (and the loops across them) left 4.9 m ATE.
  bool bridge = false;
  double bridge_after_s = 3.0;
  double bridge_max_extrapolation_s = 2.0;
  double bridge_correction_m = 3.0;
  double bridge_correction_deg = 45.0;
  // A segment re-started from two views gets its scale from the first marker its
  // keyframes see with parallax (as the map's first two-view start does); its markers are
  // mapped only then.
  bool bridge_marker_scale = true;
  // Frame-to-frame tracking: when the map does not reach the view (a turn on the spot
  // sweeps walls not mapped yet, which one camera cannot triangulate without moving),
  // the previous frame's keypoints are matched into this frame, each at its map point
  // or, if it had none, at the previous frame's median depth, and the pose is refined
  // on them (the guessed ones with twice the pixel sigma). Keyframes every
  // frame_to_frame_keyframe_s let the mapping triangulate the new view as parallax
  // builds up (the camera is mounted ahead of the turning axis, so it moves on an arc),
  // and tracking on map points takes over again. At most frame_to_frame_max_s in a row.
  bool frame_to_frame = true;
  // Coasting: a frame that nothing tracks right after one that markers tracked with fewer
  // than min_inliers points, in which no map point matched and no mapped marker is seen,
  // itself with keypoints enough for frame-to-frame tracking (2 x
  // frame_to_frame_min_inliers), is kept at the motion model's prediction (and reported
  // lost). The next frame is tracked as after a loss, and if that fails, frame to frame
  // from the coasted one, the motion model carried through it. The case: a marker alone
  // tracks the camera in front of a blank wall as it turns away; the first frame after
  // the marker has left the view sees the new view's keypoints, but the frame before it
  // had none to match them to (seq03 seed 1, first 30 s: 58 -> 81 % tracked).
  bool coast = true;
  double frame_to_frame_max_s = 2.0;
  int frame_to_frame_min_inliers = 20;
  double frame_to_frame_radius_px = 20.0;
  double frame_to_frame_keyframe_s = 0.2;
  double frame_to_frame_centre_sigma_m = 0.01;  // prior on the camera centre (see TrackFrameToFrame)
  // Rolling-shutter compensation (slam/rolling_shutter.h) when the calibration gives a
  // row time (rolling_shutter_line_s): each tracked frame's keypoints, marker corners and
  // marker poses are moved to the centre row's instant at the angular rate the last two
  // frame steps agree on (TurnRate; frames tracked backwards are not compensated: their
  // motion model runs in reverse time). Off by default: on the ci forms (15 frames/s,
  // three seeds) it moved the summed SE(3) ATE of the eight scenes by -5 % (baseline) and
  // +1 % (semantic), seq06 -53 % but seq01 +162 % (one seed's map started 7 % small),
  // within what a run's chaos at turns does; seq04 with a panelling room (30 s, six
  // seeds) -16 %; at 30 frames/s worse (corridor_small and marker_wall_small, three seeds
  // each: all six runs, two of them by over a metre): the rate of one frame step is
  // mostly its rotation error where the true rate is small (README).
  bool rolling_shutter = false;
  // Rolling-shutter compensation from the image motion (rolling_shutter.h
  // CompensateByFlow): after a frame is tracked, each keypoint and marker corner moved to
  // the stamp's instant by its own displacement from the previous frame (its partner
  // through the map point both were matched to, else found by descriptor near where the
  // fitted motion field puts it, else the field's flow), then the pose refined again.
  // Needs no rate from the motion model. Experimental, off by default: room_small in its
  // own form (30 frames/s, three seeds) 0.18-0.29 -> 0.07-0.09 m, but at full length
  // (six scenes, three seeds) +16 % summed (baseline), the fragile places (a door, a dead
  // end, a marker against the points) moved the other way (README).
  bool rolling_shutter_flow = false;
  // Tracking backwards: when tracking starts or resumes (initialisation, relocalisation),
  // the frames not tracked just before it (at most backtrack_max_s of them) are tracked
  // again in reverse order, from the resumed pose against the map, once the map has
  // grown there for backtrack_delay_s (or tracking is lost again). Localisation only:
  // no keyframes, the map is not changed. Offline processing makes this possible (a
  // live camera would have to wait that long for those poses). The forward run is
  // the same with it or without: the map's point statistics do not count these views.
  bool backtrack = true;
  double backtrack_max_s = 10.0;
  double backtrack_delay_s = 1.0;
  int backtrack_min_inliers = 50;  // point inliers a frame tracked backwards without a marker needs
  // Keep each frame's keypoint matches to map points as tracking leaves them
  // (System::last_matches; frames tracked forwards, not those tracked backwards later),
  // for checking them against a rendered scene's truth (eval/match_truth.h). Off: no cost.
  bool record_matches = false;
  void Check() const;  // throws InputError
};

// A keypoint of a frame tracked on the map, matched to a map point, with what is needed
// to check the match against the scene (SlamOptions::record_matches): the keypoint, the
// map point's estimate and the view it was first triangulated from.
struct TrackedMatch {
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // undistorted
  int octave = 0;
  int point = -1;                                   // map point id
  Eigen::Vector3d point_w = Eigen::Vector3d::Zero();  // its position when the frame was tracked
  double first_stamp = 0.0;                         // its first keyframe (lowest id still observing it)
  Eigen::Vector2d first_pixel = Eigen::Vector2d::Zero();  // undistorted, in that keyframe
  Pose3 first_T_w_c = Pose3::Identity();            // that keyframe's pose when the frame was tracked
};

// One loop (of markers or keypoints): detected at a keyframe, then applied, found
// consistent, or rejected.
struct LoopEvent {
  int frame = -1;
  double stamp = 0.0;
  int keyframe = -1;
  std::string kind = "marker";
  std::string verdict;     // "applied", "consistent" or "rejected: <why>"
  bool applied = false;
  bool rejected = false;           // failed verification: not applied, markers back to tracking
  std::vector<int> markers;        // dictionary ids of the re-observed markers
  std::vector<int> old_keyframes;  // the keyframes that had seen them (keypoint loops: the matched group)
  std::vector<double> old_stamps;  // ... their stamps
  double path_m = 0.0;             // keyframe path since the newest of those
  double correction_m = 0.0, correction_deg = 0.0;  // of the loop keyframe's pose
  int fused_points = 0;            // old map points merged into or observed by the new part
  int inliers = 0;                 // the old map's points that verified the loop pose (keypoint loops; marker loops where they did)
  double score = 0.0;              // keypoint loops: the matched keyframe's bag-of-words score
  double verify_s = 0.0;           // keypoint loops: verification time
  PoseGraphStats pose_graph;
  LocalBaStats global_ba;
};

struct FrameResult {
  int index = -1;
  double stamp = 0.0;
  TrackState state = TrackState::kNotInitialised;
  bool keyframe = false;
  bool relocalised = false;         // tracking resumed here from keypoints
  bool relocalisation_undone = false;  // a marker contradicted the relocalisation on probation here
                                       // (SlamOptions::reloc_probation_s); its frames are lost
  bool segment_start = false;       // tracking re-started here in unmapped space (SlamOptions::bridge)
  bool frame_to_frame = false;      // tracked on the previous frame's keypoints (SlamOptions::frame_to_frame)
  bool coasted = false;             // lost, kept at the motion model's prediction (SlamOptions::coast)
  bool backtracked = false;         // tracked afterwards, in reverse from where tracking resumed (SlamOptions::backtrack)
  Pose3 T_w_c = Pose3::Identity();  // as tracked (valid when state == kTracking)
  int reference_keyframe = -1;      // the frame's pose is kept relative to this keyframe
  Pose3 T_c_ref = Pose3::Identity();
  int keypoints = 0, markers_detected = 0, markers_used = 0, matches = 0, inliers = 0;
  double t_track_s = 0.0, t_mapping_s = 0.0;
  LocalBaStats ba;
  // Semantic loop closure at this keyframe: a marker joined a wall (or a wall a room)
  // whose other members are outside the local window, so the whole map was optimised.
  bool semantic_loop = false;
  std::string loop_reason;
  int loop = -1;  // index into System::loops() of a marker loop detected at this keyframe
  LocalBaStats global_ba;
};

class System {
 public:
  System(const CameraCalibration& calibration, const SlamOptions& options);
  ~System();
  System(const System&) = delete;
  System& operator=(const System&) = delete;

  // Processes one frame's features (from Frontend); frames must come in order.
  const FrameResult& Track(int index, double stamp, FrameFeatures features);

  const Map& map() const;
  const std::vector<FrameResult>& results() const;
  const SlamOptions& options() const;
  const std::vector<LoopEvent>& loops() const;
  // The map matches of the frame Track last tracked on map points (with
  // SlamOptions::record_matches; empty otherwise, and for frames lost or tracked frame to frame).
  const std::vector<TrackedMatch>& last_matches() const;
  int resets() const;  // times the map was dropped (lost while it was too small)
  // T_w_c of a tracked frame, re-expressed through its reference keyframe's current pose.
  Pose3 FramePose(const FrameResult& r) const;

  // Starts from a saved map (slam/map_io.h) instead of an empty one, before the first
  // frame: tracking begins lost and relocalises into it (from a mapped marker in view,
  // or keypoints near the map's last keyframe), then extends it.
  void LoadMap(Map map);
  int loaded_keyframes() const;  // keyframes that came with a loaded map (ids below it)

  // The final optimisation: the walls and rooms brought up to date (semantic mode) and
  // one bundle adjustment of the whole map; FramePose follows it.
  LocalBaStats GlobalOptimise();
  // After the last frame: the work still pending on earlier frames (tracking backwards
  // from the latest resumption). GlobalOptimise calls it too.
  void Finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mhslam::slam
