#include "slam/map_io.h"

#include <cmath>
#include <cstring>
#include <type_traits>

#include "core/error.h"
#include "core/file_util.h"

namespace mhslam::slam {
namespace {

constexpr char kMagic[10] = {'M', 'H', 'S', 'L', 'A', 'M', 'M', 'A', 'P', '\0'};

class Writer {
 public:
  template <typename T>
  void Put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const char* p = reinterpret_cast<const char*>(&v);
    out_.append(p, sizeof(T));
  }
  void Count(size_t n) { Put(static_cast<uint32_t>(n)); }
  void Vec(const Eigen::Vector3d& v) { Put(v.x()), Put(v.y()), Put(v.z()); }
  void Vec(const Eigen::Vector2d& v) { Put(v.x()), Put(v.y()); }
  void PoseOut(const Pose3& T) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) Put(T.matrix()(r, c));
    }
  }
  void Str(const std::string& s) {
    Count(s.size());
    out_.append(s);
  }
  const std::string& data() const { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  Reader(const std::string& data, const std::string& path) : data_(data), path_(path) {}
  template <typename T>
  T Get(const char* what) {
    static_assert(std::is_trivially_copyable_v<T>);
    Need(sizeof(T), what);
    T v;
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  double Real(const char* what) {
    const double v = Get<double>(what);
    if (!std::isfinite(v)) Fail(std::string("a non-finite number in ") + what);
    return v;
  }
  // A count of items of at least `min_item_bytes` each: no more than the bytes left hold.
  size_t Count(const char* what, size_t min_item_bytes) {
    const size_t n = Get<uint32_t>(what);
    if (n * std::max<size_t>(min_item_bytes, 1) > data_.size() - pos_) {
      Fail(std::string("a count of ") + std::to_string(n) + " " + what + " that the rest of the file cannot hold");
    }
    return n;
  }
  // An index into a list of `size` items.
  int Index(const char* what, size_t size, bool allow_none = false) {
    const int32_t i = Get<int32_t>(what);
    if ((allow_none && i == -1) || (i >= 0 && static_cast<size_t>(i) < size)) return i;
    Fail(std::string("an out-of-range ") + what + " " + std::to_string(i) + " (of " + std::to_string(size) + ")");
  }
  Eigen::Vector3d Vec3(const char* what) {
    const double x = Real(what), y = Real(what), z = Real(what);
    return {x, y, z};
  }
  Eigen::Vector2d Vec2(const char* what) {
    const double x = Real(what), y = Real(what);
    return {x, y};
  }
  Pose3 PoseIn(const char* what) {
    Pose3 T = Pose3::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) T.matrix()(r, c) = Real(what);
    }
    if (!(T.linear() * T.linear().transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-6)) {
      Fail(std::string("a ") + what + " whose rotation is not orthonormal");
    }
    return T;
  }
  std::string Str(const char* what) {
    const size_t n = Count(what, 1);
    std::string s = data_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  bool AtEnd() const { return pos_ == data_.size(); }
  [[noreturn]] void Fail(const std::string& why) const {
    throw InputError(path_, 0, "not a valid mhslam map file: " + why + " at byte " + std::to_string(pos_));
  }

 private:
  void Need(size_t n, const char* what) const {
    if (data_.size() - pos_ < n) Fail(std::string("cut short while reading ") + what);
  }
  const std::string& data_;
  const std::string& path_;
  size_t pos_ = 0;
};

void WriteMarkerObservation(Writer* w, const MarkerObservation& m) {
  w->Put(static_cast<int32_t>(m.id));
  for (int c = 0; c < 4; ++c) w->Vec(m.corners_px[static_cast<size_t>(c)]);
  for (int c = 0; c < 4; ++c) w->Vec(m.corners_undistorted[static_cast<size_t>(c)]);
  for (int s = 0; s < 2; ++s) w->PoseOut(m.T_c_m[static_cast<size_t>(s)]);
  w->Put(m.error_px[0]), w->Put(m.error_px[1]), w->Put(m.side_px);
}

MarkerObservation ReadMarkerObservation(Reader* r) {
  MarkerObservation m;
  m.id = r->Get<int32_t>("marker observation id");
  for (int c = 0; c < 4; ++c) m.corners_px[static_cast<size_t>(c)] = r->Vec2("marker corner");
  for (int c = 0; c < 4; ++c) m.corners_undistorted[static_cast<size_t>(c)] = r->Vec2("marker corner");
  for (int s = 0; s < 2; ++s) m.T_c_m[static_cast<size_t>(s)] = r->PoseIn("marker pose in a keyframe");
  m.error_px[0] = r->Real("marker reprojection error");
  m.error_px[1] = r->Real("marker reprojection error");
  m.side_px = r->Real("marker side");
  return m;
}

}  // namespace

void SaveMap(const Map& map, const CameraCalibration& calib, const std::string& path) {
  Writer w;
  for (char c : kMagic) w.Put(c);
  w.Put(kMapFormatVersion);
  w.Put(static_cast<int32_t>(calib.image_width)), w.Put(static_cast<int32_t>(calib.image_height));
  w.Put(calib.fx), w.Put(calib.fy), w.Put(calib.cx), w.Put(calib.cy);
  w.Count(static_cast<size_t>(map.num_keyframes()));
  for (int k = 0; k < map.num_keyframes(); ++k) {
    const KeyFrame& kf = map.keyframe(k);
    w.Put(static_cast<int32_t>(kf.frame_index));
    w.Put(kf.stamp);
    w.PoseOut(kf.T_c_w);
    w.Put(static_cast<uint8_t>(kf.bad)), w.Put(static_cast<uint8_t>(kf.segment_start)), w.Put(static_cast<uint8_t>(kf.weak_link));
    const FrameFeatures& f = kf.features;
    w.Count(f.size());
    for (size_t i = 0; i < f.size(); ++i) {
      w.Vec(f.points[i]);
      w.Put(static_cast<int32_t>(f.octave[i]));
      w.Put(f.angle[i]);
      w.Put(f.descriptors[i]);
      w.Put(static_cast<int32_t>(kf.point_of[i]));
    }
    w.Count(f.markers.size());
    for (const MarkerObservation& m : f.markers) WriteMarkerObservation(&w, m);
    w.Count(kf.covisible.size());
    for (const auto& [n, weight] : kf.covisible) w.Put(static_cast<int32_t>(n)), w.Put(static_cast<int32_t>(weight));
  }
  w.Count(static_cast<size_t>(map.num_points()));
  for (int p = 0; p < map.num_points(); ++p) {
    const MapPoint& mp = map.point(p);
    w.Vec(mp.position);
    w.Put(mp.descriptor);
    w.Vec(mp.normal);
    w.Put(mp.min_distance), w.Put(mp.max_distance);
    w.Put(static_cast<int32_t>(mp.first_keyframe));
    w.Put(static_cast<int32_t>(mp.visible)), w.Put(static_cast<int32_t>(mp.found));
    w.Put(static_cast<uint8_t>(mp.bad));
    w.Count(mp.observations.size());
    for (const auto& [k, idx] : mp.observations) w.Put(static_cast<int32_t>(k)), w.Put(static_cast<int32_t>(idx));
  }
  w.Count(map.markers().size());
  for (const auto& [id, m] : map.markers()) {
    w.Put(static_cast<int32_t>(id));
    w.Put(m.size);
    w.Put(static_cast<uint8_t>(m.valid));
    w.PoseOut(m.T_w_m);
    w.Count(m.observations.size());
    for (const auto& o : m.observations) w.Put(static_cast<int32_t>(o.keyframe)), w.Put(static_cast<int32_t>(o.index));
  }
  w.Count(map.walls().size());
  for (const MapWall& wall : map.walls()) {
    w.Vec(wall.normal);
    w.Put(wall.d);
    w.Put(static_cast<int32_t>(wall.room));
    w.Count(wall.markers.size());
    for (int id : wall.markers) w.Put(static_cast<int32_t>(id));
  }
  w.Count(map.rooms().size());
  for (const MapRoom& room : map.rooms()) {
    w.Put(static_cast<int32_t>(room.id));
    w.Str(room.name);
    w.Put(static_cast<uint8_t>(room.shape == RoomShape::kFourWall));
    for (const auto& side : room.sides) {
      w.Count(side.size());
      for (int wid : side) w.Put(static_cast<int32_t>(wid));
    }
    w.Vec(room.centre);
    w.Vec(room.anchor);
  }
  WriteFileAtomic(path, w.data());
}

Map LoadMap(const std::string& path, const CameraCalibration& calib) {
  const std::string data = ReadFile(path);
  Reader r(data, path);
  for (char c : kMagic) {
    if (r.Get<char>("the file's magic") != c) r.Fail("the file does not start with \"MHSLAMMAP\"");
  }
  const uint32_t version = r.Get<uint32_t>("the format version");
  if (version != kMapFormatVersion) {
    throw InputError(path, 0, "map format version " + std::to_string(version) + ", this mhslam reads version " +
                                  std::to_string(kMapFormatVersion) + " (save the map again with this version)");
  }
  const int w = r.Get<int32_t>("image width"), h = r.Get<int32_t>("image height");
  const double fx = r.Real("fx"), fy = r.Real("fy"), cx = r.Real("cx"), cy = r.Real("cy");
  const auto differs = [](double a, double b) { return std::abs(a - b) > 1e-6 * std::max(1.0, std::abs(b)); };
  if (w != calib.image_width || h != calib.image_height || differs(fx, calib.fx) || differs(fy, calib.fy) ||
      differs(cx, calib.cx) || differs(cy, calib.cy)) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "map made with another camera: %dx%d fx %.3f fy %.3f cx %.3f cy %.3f, the input's %dx%d fx %.3f fy %.3f cx %.3f cy %.3f",
                  w, h, fx, fy, cx, cy, calib.image_width, calib.image_height, calib.fx, calib.fy, calib.cx, calib.cy);
    throw InputError(path, 0, buf);
  }
  Map map;
  const size_t n_kf = r.Count("keyframes", 100);
  std::vector<std::vector<std::pair<int, int>>> covis(n_kf);
  for (size_t k = 0; k < n_kf; ++k) {
    KeyFrame& kf = map.AddKeyFrame();
    kf.frame_index = r.Get<int32_t>("keyframe frame index");
    kf.stamp = r.Real("keyframe stamp");
    kf.T_c_w = r.PoseIn("keyframe pose");
    kf.bad = r.Get<uint8_t>("keyframe flags") != 0;
    kf.segment_start = r.Get<uint8_t>("keyframe flags") != 0;
    kf.weak_link = r.Get<uint8_t>("keyframe flags") != 0;
    const size_t n = r.Count("keypoints", 56);
    FrameFeatures& f = kf.features;
    kf.point_of.resize(n);
    for (size_t i = 0; i < n; ++i) {
      f.points.push_back(r.Vec2("keypoint"));
      // undistorted, a keypoint may lie a little outside the image, never far (fuzzing
      // found 5e154 here, which the feature grid cannot hold)
      if (!(std::abs(f.points.back().x()) < 4.0 * w && std::abs(f.points.back().y()) < 4.0 * h)) {
        r.Fail("a keypoint far outside the " + std::to_string(w) + "x" + std::to_string(h) + " image");
      }
      f.octave.push_back(r.Get<int32_t>("keypoint octave"));
      if (f.octave.back() < 0 || f.octave.back() > 31) r.Fail("a keypoint octave outside 0..31");
      f.angle.push_back(r.Get<float>("keypoint angle"));
      f.descriptors.push_back(r.Get<Descriptor>("keypoint descriptor"));
      kf.point_of[i] = r.Get<int32_t>("keypoint's map point");  // checked below, once points are known
    }
    const size_t n_markers = r.Count("marker observations", 200);
    for (size_t j = 0; j < n_markers; ++j) f.markers.push_back(ReadMarkerObservation(&r));
    const size_t n_cov = r.Count("covisibility entries", 8);
    for (size_t j = 0; j < n_cov; ++j) {
      const int other = r.Index("covisible keyframe", n_kf);
      for (const auto& [o, weight] : covis[k]) {
        if (o == other) r.Fail("keyframe " + std::to_string(k) + " lists covisible keyframe " + std::to_string(other) + " twice");
      }
      covis[k].emplace_back(other, r.Get<int32_t>("covisibility weight"));
    }
    kf.grid = FeatureGrid(f.points, calib.image_width, calib.image_height);
  }
  for (size_t k = 0; k < n_kf; ++k) {
    for (const auto& [other, weight] : covis[k]) map.keyframe(static_cast<int>(k)).covisible[other] = weight;
  }
  const size_t n_points = r.Count("map points", 110);
  for (size_t p = 0; p < n_points; ++p) {
    MapPoint& mp = map.AddPoint(r.Vec3("map point position"));
    mp.descriptor = r.Get<Descriptor>("map point descriptor");
    mp.normal = r.Vec3("map point normal");
    mp.min_distance = r.Real("map point distance range");
    mp.max_distance = r.Real("map point distance range");
    mp.first_keyframe = r.Index("map point's first keyframe", n_kf, true);
    mp.visible = r.Get<int32_t>("map point counts");
    mp.found = r.Get<int32_t>("map point counts");
    if (mp.visible < 1 || mp.found < 0) r.Fail("map point counts that are not positive");
    mp.bad = r.Get<uint8_t>("map point flags") != 0;
    const size_t n_obs = r.Count("map point observations", 8);
    for (size_t j = 0; j < n_obs; ++j) {
      const int k = r.Index("observing keyframe", n_kf);
      const int idx = r.Index("observed keypoint", map.keyframe(k).features.size());
      if (!mp.observations.emplace(k, idx).second) {
        r.Fail("map point " + std::to_string(p) + " lists keyframe " + std::to_string(k) + " twice");
      }
    }
  }
  for (size_t k = 0; k < n_kf; ++k) {
    const KeyFrame& kf = map.keyframe(static_cast<int>(k));
    for (size_t i = 0; i < kf.point_of.size(); ++i) {
      const int p = kf.point_of[i];
      if (p < -1 || p >= static_cast<int>(n_points) ||
          (p >= 0 && map.point(p).observations.count(static_cast<int>(k)) == 0)) {
        r.Fail("keyframe " + std::to_string(k) + " keypoint " + std::to_string(i) + " names map point " +
               std::to_string(p) + ", which does not list it");
      }
    }
  }
  for (size_t p = 0; p < n_points; ++p) {
    for (const auto& [k, idx] : map.point(static_cast<int>(p)).observations) {
      if (map.keyframe(k).point_of[static_cast<size_t>(idx)] != static_cast<int>(p)) {
        r.Fail("map point " + std::to_string(p) + " names keypoint " + std::to_string(idx) + " of keyframe " +
               std::to_string(k) + ", which names another point");
      }
    }
  }
  const size_t n_markers = r.Count("markers", 110);
  for (size_t j = 0; j < n_markers; ++j) {
    const int id = r.Get<int32_t>("marker id");
    const double size = r.Real("marker size");
    if (!(size > 0.0)) r.Fail("a marker size that is not positive");
    if (map.FindMarker(id)) r.Fail("marker " + std::to_string(id) + " listed twice");
    MapMarker& m = map.Marker(id, size);
    m.valid = r.Get<uint8_t>("marker flags") != 0;
    m.T_w_m = r.PoseIn("marker pose");
    const size_t n_obs = r.Count("marker observations", 8);
    for (size_t o = 0; o < n_obs; ++o) {
      const int k = r.Index("marker's keyframe", n_kf);
      const int idx = r.Index("marker's observation", map.keyframe(k).features.markers.size());
      m.observations.push_back({k, idx});
    }
  }
  const size_t n_walls = r.Count("walls", 40);
  for (size_t j = 0; j < n_walls; ++j) {
    MapWall wall;
    wall.id = static_cast<int>(j);
    wall.normal = r.Vec3("wall normal");
    wall.d = r.Real("wall offset");
    wall.room = r.Get<int32_t>("wall room");
    const size_t n = r.Count("wall markers", 4);
    for (size_t i = 0; i < n; ++i) wall.markers.push_back(r.Get<int32_t>("wall marker"));
    map.walls().push_back(wall);
  }
  const size_t n_rooms = r.Count("rooms", 70);
  for (size_t j = 0; j < n_rooms; ++j) {
    MapRoom room;
    room.id = r.Get<int32_t>("room id");
    room.name = r.Str("room name");
    room.shape = r.Get<uint8_t>("room kind") ? RoomShape::kFourWall : RoomShape::kTwoWall;
    for (auto& side : room.sides) {
      const size_t n = r.Count("room side walls", 4);
      for (size_t i = 0; i < n; ++i) side.push_back(r.Index("room wall", n_walls));
    }
    room.centre = r.Vec3("room centre");
    room.anchor = r.Vec3("room anchor");
    map.rooms().push_back(room);
  }
  if (!r.AtEnd()) r.Fail("bytes after the last room");
  return map;
}

}  // namespace mhslam::slam
