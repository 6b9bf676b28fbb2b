// The SLAM map: keyframes, map points and marker landmarks, addressed by dense ids
// (indices into the map's vectors) so every loop over them is in a fixed order and
// two runs are identical. Nothing is ever freed during a run: culled elements are
// flagged bad and skipped.
#pragma once

#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/pose.h"
#include "slam/frame.h"

namespace mhslam::slam {

struct KeyFrame {
  int id = -1;
  int frame_index = -1;  // index in the input sequence
  double stamp = 0.0;
  Pose3 T_c_w = Pose3::Identity();
  FrameFeatures features;
  FeatureGrid grid;
  std::vector<int> point_of;     // map point id observed by each keypoint, or -1
  std::map<int, int> covisible;  // keyframe id -> shared points + 10 x shared markers
  bool bad = false;
  // The first keyframe of a segment re-started after tracking was lost in unmapped
  // space: placed where the camera was guessed to be (SlamOptions::bridge_after_s), so
  // its link to the keyframe before is weak.
  bool segment_start = false;
  // Tracking was lost and resumed (relocalised, or a segment re-started) since the
  // previous keyframe: the relative pose to it may hold a jump, so the pose graph links
  // the two weakly and a loop's correction goes mostly there.
  bool weak_link = false;

  Eigen::Vector3d Centre() const { return T_c_w.inverse().translation(); }
  int TrackedPoints(const class Map& map, int min_observations) const;
  // Neighbours by covisibility weight, heaviest first (ties by id).
  std::vector<int> BestCovisible(int n) const;
};

struct MapPoint {
  int id = -1;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world
  Descriptor descriptor{};
  std::map<int, int> observations;  // keyframe id -> keypoint index
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // mean viewing direction (unit)
  double min_distance = 0.0, max_distance = 0.0;      // scale-invariance range, metres
  int first_keyframe = -1;
  int visible = 1, found = 1;  // frames where it was predicted in view / matched
  bool bad = false;
  int last_seen_frame = -1;    // tracking bookkeeping
  double FoundRatio() const { return static_cast<double>(found) / visible; }
};

struct MarkerObservationRef {
  int keyframe = -1;
  int index = -1;  // into the keyframe's features.markers
};

struct MapMarker {
  int id = -1;        // dictionary id
  double size = 0.0;  // metres
  bool valid = false;  // pose known (else only observed, ambiguous so far)
  Pose3 T_w_m = Pose3::Identity();
  std::vector<MarkerObservationRef> observations;
  // Corner positions in the world, ArUco order.
  std::array<Eigen::Vector3d, 4> CornersWorld() const;
};

// A wall of the semantic layer: the plane n.x + d = 0 (n unit, pointing into the room,
// as the markers' z axes do) on which its markers lie.
struct MapWall {
  int id = -1;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  double d = 0.0;
  std::vector<int> markers;  // marker ids
  int room = -1;             // room id of the dictionary, -1 without one
};

// A room of the semantic layer, made from the room dictionary's marker ids once walls
// on opposite sides are mapped (paper III-B, "Rooms"). sides[0] and sides[1] face each
// other (normals opposite); a four-wall room also has the crossing pair sides[2] and
// sides[3]. A side may hold several wall nodes (one wall mapped twice).
enum class RoomShape { kTwoWall, kFourWall };

struct MapRoom {
  int id = -1;  // the dictionary's room id
  std::string name;
  RoomShape shape = RoomShape::kTwoWall;
  std::array<std::vector<int>, 4> sides;     // wall ids
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // the room node
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();  // c of core/room_geometry.h: mean marker centre
  std::vector<int> Walls() const;  // all sides' walls, sorted
};

// Marker corners in the marker frame (x right, y up, z out of the wall), ArUco order,
// the object points OpenCV's IPPE_SQUARE expects.
std::array<Eigen::Vector3d, 4> MarkerCorners(double size);

class Map {
 public:
  KeyFrame& AddKeyFrame();
  MapPoint& AddPoint(const Eigen::Vector3d& position);
  MapMarker& Marker(int id, double size);  // created on first use

  KeyFrame& keyframe(int id) { return *keyframes_[static_cast<size_t>(id)]; }
  const KeyFrame& keyframe(int id) const { return *keyframes_[static_cast<size_t>(id)]; }
  MapPoint& point(int id) { return *points_[static_cast<size_t>(id)]; }
  const MapPoint& point(int id) const { return *points_[static_cast<size_t>(id)]; }
  int num_keyframes() const { return static_cast<int>(keyframes_.size()); }
  int num_points() const { return static_cast<int>(points_.size()); }
  int CountGoodPoints() const;
  std::map<int, MapMarker>& markers() { return markers_; }
  const std::map<int, MapMarker>& markers() const { return markers_; }
  const MapMarker* FindMarker(int id) const;
  std::vector<MapWall>& walls() { return walls_; }
  const std::vector<MapWall>& walls() const { return walls_; }
  // The wall a marker belongs to, -1 if none.
  int WallOfMarker(int marker_id) const;
  // The mean side (pixels) of a marker's largest view among its keyframe observations,
  // 0 if none: how well its pose is observed.
  double MarkerBestSidePx(int marker_id) const;
  std::vector<MapRoom>& rooms() { return rooms_; }
  const std::vector<MapRoom>& rooms() const { return rooms_; }

  // Observation bookkeeping (both directions).
  void AddObservation(int point, int keyframe, int keypoint);
  void EraseObservation(int point, int keyframe);
  void SetBad(int point);
  // Recomputes a point's normal, distance range and representative descriptor.
  void UpdatePoint(int point, const ScalePyramid& pyramid);
  // Rebuilds the covisibility weights of one keyframe (and its neighbours' entries).
  void UpdateCovisibility(int keyframe);

 private:
  std::vector<std::unique_ptr<KeyFrame>> keyframes_;
  std::vector<std::unique_ptr<MapPoint>> points_;
  std::map<int, MapMarker> markers_;
  std::vector<MapWall> walls_;
  std::vector<MapRoom> rooms_;
};

}  // namespace mhslam::slam
