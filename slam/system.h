// The monocular ORB + marker SLAM (UcoSLAM-style baseline): initialisation from an
// unambiguous marker, tracking against the local map (motion model, projection
// search, Gauss-Newton pose refinement over points and marker corners), keyframe
// policy, and synchronous local mapping (marker landmarks, triangulation, fusion,
// point culling, Ceres local bundle adjustment). Frames go in in order; the same
// input gives the same output.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "slam/frame.h"
#include "slam/map.h"
#include "slam/optimizer.h"
#include "slam/orb_extractor.h"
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
  double init_min_marker_side_px = 30.0;  // an initialising marker must be at least this big
  int reset_max_keyframes = 3;       // lost with a map this small: start over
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
  int match_threshold = 75;        // Hamming distance of a projection match
  int triangulation_threshold = 55;
  int triangulation_neighbours = 10;
  int relocalisation_candidates = 12;
  double max_speed_mps = 2.0;          // a relocalised pose is at most this fast from the last tracked one
  double max_turn_dps = 120.0;         // ... and turned at most this fast (degrees a second)
  double short_loss_s = 1.0;           // lost this briefly, an ambiguous marker view is resolved by
                                       // the one IPPE solution reachable from the last tracked pose
  int spatial_neighbours = 10;         // keyframes added to the local map by position and view
  double spatial_neighbour_m = 2.0;    // ... within this distance  // keyframes tried, nearest the last known position first
  double min_parallax_deg = 1.0;
  LocalBaOptions ba;
  bool global_ba = true;  // GlobalOptimise does something (off: the local adjustments only)
  // Semantic mode: a wall or room re-visited optimises the whole map. Off by default:
  // on corridor_small (1 spp) it split walls (0.077 -> 0.107 m ATE), on seq01/seq04
  // (60 s) it changed little (see the README).
  bool semantic_loops = false;
  void Check() const;  // throws InputError
};

struct FrameResult {
  int index = -1;
  double stamp = 0.0;
  TrackState state = TrackState::kNotInitialised;
  bool keyframe = false;
  bool relocalised = false;         // tracking resumed here from keypoints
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
  // T_w_c of a tracked frame, re-expressed through its reference keyframe's current pose.
  Pose3 FramePose(const FrameResult& r) const;

  // The final optimisation: the walls and rooms brought up to date (semantic mode) and
  // one bundle adjustment of the whole map; FramePose follows it.
  LocalBaStats GlobalOptimise();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mhslam::slam
