#include "slam/map.h"

#include <algorithm>

#include "core/error.h"

namespace mhslam::slam {

std::array<Eigen::Vector3d, 4> MarkerCorners(double size) {
  const double h = 0.5 * size;
  return {Eigen::Vector3d(-h, h, 0), Eigen::Vector3d(h, h, 0), Eigen::Vector3d(h, -h, 0),
          Eigen::Vector3d(-h, -h, 0)};
}

std::array<Eigen::Vector3d, 4> MapMarker::CornersWorld() const {
  std::array<Eigen::Vector3d, 4> c = MarkerCorners(size);
  for (auto& p : c) p = T_w_m * p;
  return c;
}

int KeyFrame::TrackedPoints(const Map& map, int min_observations) const {
  int n = 0;
  for (int p : point_of) {
    if (p < 0) continue;
    const MapPoint& mp = map.point(p);
    if (!mp.bad && static_cast<int>(mp.observations.size()) >= min_observations) ++n;
  }
  return n;
}

std::vector<int> KeyFrame::BestCovisible(int n) const {
  std::vector<std::pair<int, int>> w;  // (weight, id)
  for (const auto& [id, weight] : covisible) w.emplace_back(weight, id);
  std::sort(w.begin(), w.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  std::vector<int> out;
  for (const auto& [weight, id] : w) {
    if (static_cast<int>(out.size()) >= n) break;
    out.push_back(id);
  }
  return out;
}

KeyFrame& Map::AddKeyFrame() {
  keyframes_.push_back(std::make_unique<KeyFrame>());
  keyframes_.back()->id = static_cast<int>(keyframes_.size()) - 1;
  return *keyframes_.back();
}

MapPoint& Map::AddPoint(const Eigen::Vector3d& position) {
  points_.push_back(std::make_unique<MapPoint>());
  MapPoint& p = *points_.back();
  p.id = static_cast<int>(points_.size()) - 1;
  p.position = position;
  return p;
}

MapMarker& Map::Marker(int id, double size) {
  auto [it, inserted] = markers_.try_emplace(id);
  if (inserted) {
    it->second.id = id;
    it->second.size = size;
  }
  return it->second;
}

const MapMarker* Map::FindMarker(int id) const {
  const auto it = markers_.find(id);
  return it == markers_.end() ? nullptr : &it->second;
}

int Map::WallOfMarker(int marker_id) const {
  for (const MapWall& w : walls_) {
    if (std::find(w.markers.begin(), w.markers.end(), marker_id) != w.markers.end()) return w.id;
  }
  return -1;
}

double Map::MarkerBestSidePx(int marker_id) const {
  const MapMarker* m = FindMarker(marker_id);
  double best = 0.0;
  if (!m) return best;
  for (const MarkerObservationRef& o : m->observations) {
    const KeyFrame& kf = keyframe(o.keyframe);
    if (kf.bad) continue;
    const auto& c = kf.features.markers[static_cast<size_t>(o.index)].corners_undistorted;
    double side = 0.0;
    for (size_t k = 0; k < 4; ++k) side += (c[k] - c[(k + 1) % 4]).norm();
    best = std::max(best, 0.25 * side);
  }
  return best;
}

std::vector<int> MapRoom::Walls() const {
  std::vector<int> all;
  for (const auto& side : sides) all.insert(all.end(), side.begin(), side.end());
  std::sort(all.begin(), all.end());
  return all;
}

int Map::CountGoodPoints() const {
  int n = 0;
  for (const auto& p : points_) n += p->bad ? 0 : 1;
  return n;
}

void Map::AddObservation(int point, int keyframe_id, int keypoint) {
  MapPoint& p = this->point(point);
  KeyFrame& kf = this->keyframe(keyframe_id);
  MHSLAM_CHECK(kf.point_of[static_cast<size_t>(keypoint)] < 0, "keypoint already has a map point");
  p.observations[keyframe_id] = keypoint;
  kf.point_of[static_cast<size_t>(keypoint)] = point;
}

void Map::EraseObservation(int point, int keyframe_id) {
  MapPoint& p = this->point(point);
  const auto it = p.observations.find(keyframe_id);
  if (it == p.observations.end()) return;
  keyframe(keyframe_id).point_of[static_cast<size_t>(it->second)] = -1;
  p.observations.erase(it);
  if (p.observations.size() < 2) SetBad(point);
}

void Map::SetBad(int point) {
  MapPoint& p = this->point(point);
  p.bad = true;
  for (const auto& [kf, idx] : p.observations) keyframe(kf).point_of[static_cast<size_t>(idx)] = -1;
  p.observations.clear();
}

void Map::UpdatePoint(int point, const ScalePyramid& pyramid) {
  MapPoint& p = this->point(point);
  if (p.bad || p.observations.empty()) return;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  std::vector<const Descriptor*> descs;
  for (const auto& [kf_id, idx] : p.observations) {
    const KeyFrame& kf = keyframe(kf_id);
    normal += (p.position - kf.Centre()).normalized();
    descs.push_back(&kf.features.descriptors[static_cast<size_t>(idx)]);
  }
  p.normal = normal.normalized();
  // Distance range from the most recent... here the first observation's keyframe
  // (ORB-SLAM uses the reference keyframe): the level that saw it and the pyramid.
  const auto& [ref_kf, ref_idx] = *p.observations.begin();
  const KeyFrame& kf = keyframe(ref_kf);
  const double dist = (p.position - kf.Centre()).norm();
  const int level = kf.features.octave[static_cast<size_t>(ref_idx)];
  const double level_scale = pyramid.scale[static_cast<size_t>(level)];
  p.max_distance = dist * level_scale;
  p.min_distance = p.max_distance / pyramid.scale.back();
  // The descriptor with the least median distance to the others.
  if (descs.size() <= 2) {
    p.descriptor = *descs.back();
    return;
  }
  int best = 0, best_median = 1 << 30;
  std::vector<int> d(descs.size());
  for (size_t i = 0; i < descs.size(); ++i) {
    for (size_t j = 0; j < descs.size(); ++j) d[j] = HammingDistance(*descs[i], *descs[j]);
    std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
    const int median = d[d.size() / 2];
    if (median < best_median) {
      best_median = median;
      best = static_cast<int>(i);
    }
  }
  p.descriptor = *descs[static_cast<size_t>(best)];
}

void Map::UpdateCovisibility(int keyframe_id) {
  KeyFrame& kf = keyframe(keyframe_id);
  std::map<int, int> weights;
  for (int p : kf.point_of) {
    if (p < 0) continue;
    for (const auto& [other, idx] : point(p).observations) {
      if (other != keyframe_id) ++weights[other];
    }
  }
  for (const auto& m : kf.features.markers) {
    const MapMarker* marker = FindMarker(m.id);
    if (!marker) continue;
    for (const auto& obs : marker->observations) {
      if (obs.keyframe != keyframe_id) weights[obs.keyframe] += 10;
    }
  }
  // Drop this keyframe from former neighbours, then write the new weights both ways.
  for (const auto& [other, w] : kf.covisible) keyframe(other).covisible.erase(keyframe_id);
  kf.covisible.clear();
  for (const auto& [other, w] : weights) {
    if (w < 5 || keyframe(other).bad) continue;
    kf.covisible[other] = w;
    keyframe(other).covisible[keyframe_id] = w;
  }
  // Always connect to the best neighbour, however weak.
  if (kf.covisible.empty() && !weights.empty()) {
    const auto best = std::max_element(weights.begin(), weights.end(),
                                       [](const auto& a, const auto& b) { return a.second < b.second; });
    kf.covisible[best->first] = best->second;
    keyframe(best->first).covisible[keyframe_id] = best->second;
  }
}

}  // namespace mhslam::slam
