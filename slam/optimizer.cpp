#include "slam/optimizer.h"

#include <ceres/sphere_manifold.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>
#include <map>
#include <set>

#include "slam/ba_costs.h"
#include "slam/walls.h"

namespace mhslam::slam {

namespace {

// PoseOptimizationOptions::floor_prior: the prior's residual is the pose's deviation from
// it, Log(T T_prior^-1), which the update Exp(delta) T moves by delta (to first order).
void AddInformationFloor(const PoseOptimizationOptions& o, const Pose3& T, Eigen::Matrix<double, 6, 6>* H,
                         Vector6d* g) {
  Vector6d s;
  s << o.floor_depth_m, o.floor_depth_m, o.floor_depth_m, 1.0, 1.0, 1.0;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(s.asDiagonal() * *H * s.asDiagonal());
  Eigen::Matrix<double, 6, 6> W = Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < 6; ++i) {
    const double lack = o.information_floor - es.eigenvalues()(i);
    if (lack > 0.0) W += lack * es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose();
  }
  if (W.isZero(0.0)) return;
  W = s.cwiseInverse().asDiagonal() * W * s.cwiseInverse().asDiagonal();
  *H += W;
  *g += W * LogSE3(T * o.floor_prior->inverse());
}

}  // namespace

int OptimizePose(const PinholeCamera& cam, std::vector<PoseObservation>* observations, Pose3* T_c_w,
                 const PoseOptimizationOptions& options) {
  auto& obs = *observations;
  const double huber = std::sqrt(options.chi2);
  // A solve that runs out of observations in front of the camera (or into NaN) has
  // nothing left to stand on: the pose goes back to where it started and every
  // observation is an outlier. Left as it was, a step that threw the camera behind its
  // points would keep their flags from before (seq06 seed 3: four marker corners and
  // two wrong matches sent it 12 km away with the marker counted in).
  const Pose3 T_start = *T_c_w;
  const auto fail = [&]() {
    *T_c_w = T_start;
    for (auto& o : obs) o.outlier = true;
    return 0;
  };
  int inliers = 0;
  for (int round = 0; round < options.rounds; ++round) {
    const bool robust = round < options.rounds - 1;
    for (int it = 0; it < options.iterations; ++it) {
      Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
      Vector6d g = Vector6d::Zero();
      int used = 0;
      for (const auto& o : obs) {
        if (o.outlier) continue;
        const Eigen::Vector3d p = *T_c_w * o.X_w;
        if (p.z() <= 1e-6) continue;
        const double iz = 1.0 / p.z();
        const Eigen::Vector2d r(o.uv.x() - (cam.fx * p.x() * iz + cam.cx), o.uv.y() - (cam.fy * p.y() * iz + cam.cy));
        Eigen::Matrix<double, 2, 3> Jp;
        Jp << -cam.fx * iz, 0, cam.fx * p.x() * iz * iz, 0, -cam.fy * iz, cam.fy * p.y() * iz * iz;
        Eigen::Matrix<double, 2, 6> J;
        J.leftCols<3>() = Jp;
        J.rightCols<3>() = -Jp * Skew(p);
        double w = o.inv_sigma2 * o.weight;
        if (robust) {
          const double e = std::sqrt(r.squaredNorm() * o.inv_sigma2);
          if (e > huber) w *= huber / e;
        }
        H.noalias() += w * J.transpose() * J;
        g.noalias() += w * J.transpose() * r;
        ++used;
      }
      if (used < 3) return fail();
      if (options.centre_prior) {
        // r = C_prior - C; C = -R^T t moves by -R^T rho under the update (rho, phi)
        const Eigen::Matrix3d Rt = T_c_w->linear().transpose();
        const Eigen::Vector3d r = *options.centre_prior - T_c_w->inverse().translation();
        const double w = 1.0 / (options.centre_prior_sigma_m * options.centre_prior_sigma_m);
        H.topLeftCorner<3, 3>().noalias() += w * Rt.transpose() * Rt;
        g.head<3>().noalias() += w * Rt.transpose() * r;
      }
      if (options.floor_prior && options.information_floor > 0.0) AddInformationFloor(options, *T_c_w, &H, &g);
      const Vector6d delta = H.ldlt().solve(-g);
      if (!delta.allFinite()) return fail();
      *T_c_w = ExpSE3(delta) * *T_c_w;
      if (delta.squaredNorm() < 1e-14) break;
    }
    // Classify every observation (outliers of earlier rounds may come back).
    inliers = 0;
    for (auto& o : obs) {
      const Eigen::Vector3d p = *T_c_w * o.X_w;
      if (p.z() <= 1e-6) {
        o.outlier = true;
        continue;
      }
      const double chi2 = (o.uv - cam.Project(p)).squaredNorm() * o.inv_sigma2;
      o.outlier = chi2 > options.chi2;
      inliers += o.outlier ? 0 : 1;
    }
    if (inliers < 6) break;
  }
  return inliers;
}

double MarkerCornerWeight(const LocalBaOptions& o, double point_weight, int markers) {
  const double base = 1.0 / (o.marker_sigma_px * o.marker_sigma_px);
  if (markers <= 0) return base;
  const double f = o.marker_weight_fraction * std::min(1.0, static_cast<double>(markers) / o.markers_for_full_weight);
  if (f <= 0.0 || f >= 1.0) return base;
  return std::max(base, f / (1.0 - f) * point_weight / (4.0 * markers));
}

namespace {

// A view of a marker not mapped yet that measures its centre (LocalBaOptions::marker_centres).
bool CentreView(const MarkerObservation& m, const LocalBaOptions& o) {
  return o.marker_centres && m.side_px >= o.marker_centre_min_side_px;
}

// The adjustment of `local` keyframes (with `fixed` ones held), `points`, `markers`,
// the `centres` of markers not mapped yet, and, in the semantic layer, the walls of
// those markers and their rooms.
LocalBaStats AdjustWindow(Map* map, std::set<int> local, std::set<int> fixed, const std::set<int>& points,
                          const std::set<int>& markers, const std::set<int>& centres, const PinholeCamera& cam,
                          const ScalePyramid& pyramid, const LocalBaOptions& options, bool global, bool hold_markers,
                          std::chrono::steady_clock::time_point t0);

}  // namespace

LocalBaStats LocalBundleAdjustment(Map* map, int kf_id, const PinholeCamera& cam, const ScalePyramid& pyramid,
                                   const LocalBaOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  // Local keyframes: the new one and its best neighbours.
  std::set<int> local{kf_id};
  for (int n : map->keyframe(kf_id).BestCovisible(options.max_local_keyframes - 1)) {
    if (!map->keyframe(n).bad) local.insert(n);
  }
  std::set<int> points, markers, centres;
  for (int k : local) {
    const KeyFrame& kf = map->keyframe(k);
    for (int p : kf.point_of) {
      if (p >= 0 && !map->point(p).bad) points.insert(p);
    }
    for (const auto& m : kf.features.markers) {
      const MapMarker* mm = map->FindMarker(m.id);
      if (mm && mm->valid) markers.insert(m.id);
      if (mm && !mm->valid && CentreView(m, options)) centres.insert(m.id);
    }
  }
  // Fixed keyframes: others that see the local points or markers, most shared first.
  std::map<int, int> outside;
  for (int p : points) {
    for (const auto& [k, idx] : map->point(p).observations) {
      if (!local.count(k)) ++outside[k];
    }
  }
  for (int m : markers) {
    for (const auto& o : map->FindMarker(m)->observations) {
      if (!local.count(o.keyframe)) outside[o.keyframe] += 10;
    }
  }
  for (int m : centres) {
    for (const auto& o : map->FindMarker(m)->observations) {
      const auto& view = map->keyframe(o.keyframe).features.markers[static_cast<size_t>(o.index)];
      if (!local.count(o.keyframe) && CentreView(view, options)) outside[o.keyframe] += 10;
    }
  }
  std::vector<std::pair<int, int>> by_weight;
  for (const auto& [k, w] : outside) by_weight.emplace_back(-w, k);
  std::sort(by_weight.begin(), by_weight.end());
  std::set<int> fixed;
  for (const auto& [w, k] : by_weight) {
    if (static_cast<int>(fixed.size()) >= options.max_fixed_keyframes) break;
    fixed.insert(k);
  }
  // Keyframe 0 anchors the world frame; with no outside keyframe, the oldest local is fixed.
  if (local.count(0)) {
    local.erase(0);
    fixed.insert(0);
  }
  if (fixed.empty()) {
    fixed.insert(*local.begin());
    local.erase(local.begin());
  }

  // LocalBaOptions::marker_hold_min_points: by the new keyframe's map points
  const bool hold = options.marker_hold_min_points > 0 &&
                    map->keyframe(kf_id).TrackedPoints(*map, 1) < options.marker_hold_min_points;
  return AdjustWindow(map, local, fixed, points, markers, centres, cam, pyramid, options, false, hold, t0);
}

LocalBaStats GlobalBundleAdjustment(Map* map, const PinholeCamera& cam, const ScalePyramid& pyramid,
                                    const LocalBaOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  std::set<int> local, fixed, points, markers;
  for (int k = 0; k < map->num_keyframes(); ++k) {
    if (!map->keyframe(k).bad) local.insert(k);
  }
  if (local.size() < 2) return {};
  // keyframe 0 (or the oldest) anchors the world frame
  fixed.insert(*local.begin());
  local.erase(local.begin());
  // Points seen from one keyframe only constrain nothing here, and a keyframe with
  // hardly any observations left would float: held fixed, or, with
  // carry_weak_keyframes, left out and carried along (LocalBaOptions).
  std::map<int, int> observations;
  for (int p = 0; p < map->num_points(); ++p) {
    const MapPoint& mp = map->point(p);
    if (mp.bad || mp.observations.size() < 2) continue;
    for (const auto& [k, idx] : mp.observations) ++observations[k];
  }
  for (const auto& [id, m] : map->markers()) {
    for (const auto& o : m.observations) observations[o.keyframe] += m.valid ? 4 : 0;
  }
  std::vector<int> carried;
  for (auto it = local.begin(); it != local.end();) {
    if (observations[*it] < options.global_min_observations) {
      if (options.carry_weak_keyframes) {
        carried.push_back(*it);
      } else {
        fixed.insert(*it);
      }
      it = local.erase(it);
    } else {
      ++it;
    }
  }
  // (a point seen twice, but once from a carried keyframe, has one view left)
  auto in_adjustment = [&](const auto& o) { return local.count(o.first) || fixed.count(o.first); };
  for (int p = 0; p < map->num_points(); ++p) {
    const MapPoint& mp = map->point(p);
    if (mp.bad || mp.observations.size() < 2) continue;
    if (carried.empty() || std::count_if(mp.observations.begin(), mp.observations.end(), in_adjustment) >= 2) {
      points.insert(p);
    }
  }
  std::set<int> centres;
  for (const auto& [id, m] : map->markers()) {
    if (m.valid) {
      markers.insert(id);
    } else if (options.marker_centres) {
      centres.insert(id);
    }
  }
  std::map<int, Pose3> before;
  if (!carried.empty()) {
    for (int k : local) before[k] = map->keyframe(k).T_c_w;
  }
  LocalBaStats stats = AdjustWindow(map, local, fixed, points, markers, centres, cam, pyramid, options, true, false, t0);
  stats.carried_keyframes = static_cast<int>(carried.size());
  if (before.empty()) return stats;
  // A carried keyframe takes the correction (in the world: T_w_c after = C * T_w_c
  // before) of the adjusted keyframes either side of it in time, interpolated by its
  // stamp, so that a stretch of them bends and stretches with the map around it; past
  // the last (or before the first) adjusted one, that one's.
  auto correction = [&](int a) -> Pose3 { return map->keyframe(a).T_c_w.inverse() * before.at(a); };
  for (int k : carried) {
    const auto next = before.lower_bound(k);
    Pose3 C;
    if (next == before.end()) {
      C = correction(std::prev(next)->first);
    } else if (next == before.begin()) {
      C = correction(next->first);
    } else {
      const int a = std::prev(next)->first, b = next->first;
      const double ta = map->keyframe(a).stamp, tb = map->keyframe(b).stamp;
      const double alpha = tb > ta ? std::clamp((map->keyframe(k).stamp - ta) / (tb - ta), 0.0, 1.0) : 0.5;
      const Pose3 Ca = correction(a), Cb = correction(b);
      C = Pose3::Identity();
      C.linear() = Ca.linear() * ExpSO3(alpha * LogSO3(Ca.linear().transpose() * Cb.linear()));
      C.translation() = (1.0 - alpha) * Ca.translation() + alpha * Cb.translation();
    }
    map->keyframe(k).T_c_w = map->keyframe(k).T_c_w * C.inverse();
  }
  return stats;
}

namespace {

LocalBaStats AdjustWindow(Map* map, std::set<int> local, std::set<int> fixed, const std::set<int>& points,
                          const std::set<int>& markers, const std::set<int>& centres, const PinholeCamera& cam,
                          const ScalePyramid& pyramid, const LocalBaOptions& options, bool global, bool hold_markers,
                          std::chrono::steady_clock::time_point t0) {
  LocalBaStats stats;
  stats.markers_held = hold_markers && !markers.empty();
  // Parameter storage: one array for poses and markers, one for points, so the
  // blocks' addresses (by which Ceres orders each elimination group) follow the ids
  // and two runs eliminate in the same order (bit-identical results).
  // Walls of the local markers (semantic layer), and their markers outside the window.
  std::vector<int> walls;
  size_t outer_markers = 0;
  if (options.walls) {
    for (const MapWall& w : map->walls()) {
      if (std::none_of(w.markers.begin(), w.markers.end(), [&](int id) { return markers.count(id) > 0; })) continue;
      walls.push_back(w.id);
      for (int id : w.markers) outer_markers += markers.count(id) || !options.wall_outer_anchors ? 0 : 1;
    }
  }
  // Rooms all of whose walls are in the adjustment (tied to walls held fixed outside the
  // window, a room would bend it, as outer markers do: the final optimisation ties them).
  std::vector<int> rooms;
  if (options.walls && options.rooms) {
    const std::set<int> local_walls(walls.begin(), walls.end());
    for (size_t r = 0; r < map->rooms().size(); ++r) {
      const std::vector<int> room_walls = map->rooms()[r].Walls();
      if (!room_walls.empty() &&
          std::all_of(room_walls.begin(), room_walls.end(), [&](int w) { return local_walls.count(w) > 0; })) {
        rooms.push_back(static_cast<int>(r));
      }
    }
  }
  std::vector<std::array<double, 7>> pose_storage(local.size() + fixed.size() + markers.size() + outer_markers +
                                                  walls.size() + rooms.size());
  std::vector<std::array<double, 3>> point_storage(points.size() + centres.size());
  size_t next_pose = 0, next_point = 0;
  std::map<int, double*> kf_params, mk_params, pt_params;
  ceres::Problem::Options popts;
  popts.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  popts.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(popts);
  PoseManifold manifold;
  ceres::HuberLoss point_loss(std::sqrt(options.chi2));
  ceres::HuberLoss marker_loss(std::sqrt(options.marker_chi2));
  auto pose_block = [&](int k) -> double* {
    auto [it, inserted] = kf_params.try_emplace(k, nullptr);
    if (inserted) {
      it->second = pose_storage[next_pose++].data();
      PoseToParams(map->keyframe(k).T_c_w, it->second);
      problem.AddParameterBlock(it->second, 7, &manifold);
      if (fixed.count(k)) problem.SetParameterBlockConstant(it->second);
    }
    return it->second;
  };
  struct PointResidual {
    ceres::ResidualBlockId id;
    int point, keyframe;
  };
  std::vector<PointResidual> point_residuals;
  ceres::ParameterBlockOrdering* ordering = new ceres::ParameterBlockOrdering;
  for (int p : points) {
    MapPoint& mp = map->point(p);
    double* X = pt_params[p] = point_storage[next_point++].data();
    X[0] = mp.position.x();
    X[1] = mp.position.y();
    X[2] = mp.position.z();
    for (const auto& [k, idx] : mp.observations) {
      if (!local.count(k) && !fixed.count(k)) continue;
      const KeyFrame& kf = map->keyframe(k);
      const int level = kf.features.octave[static_cast<size_t>(idx)];
      auto* cost = new PointReprojectionCost(kf.features.points[static_cast<size_t>(idx)],
                                             pyramid.scale[static_cast<size_t>(level)], cam.fx, cam.fy, cam.cx, cam.cy);
      const auto id = problem.AddResidualBlock(cost, &point_loss, pose_block(k), X);
      point_residuals.push_back({id, p, k});
    }
    ordering->AddElementToGroup(X, 0);
  }
  // The centres of markers not mapped yet, each seen from two keyframes of the window at
  // least (one of them adjusted), from where the views put it on average.
  ceres::HuberLoss centre_view_loss(std::sqrt(options.marker_centre_chi2));
  for (int m : centres) {
    const MapMarker& mm = *map->FindMarker(m);
    struct View {
      int keyframe;
      Eigen::Vector3d t;
      double sigma_lateral, sigma_range;
    };
    std::vector<View> views;
    bool adjusted = false;
    for (const auto& o : mm.observations) {
      if (!local.count(o.keyframe) && !fixed.count(o.keyframe)) continue;
      const auto& obs = map->keyframe(o.keyframe).features.markers[static_cast<size_t>(o.index)];
      if (!CentreView(obs, options)) continue;
      const Eigen::Vector3d t0c = obs.T_c_m[0].translation(), t1c = obs.T_c_m[1].translation();
      const Eigen::Vector3d t = 0.5 * (t0c + t1c);
      const double range = t.norm();
      const double rel = 2.0 * options.marker_centre_sigma_px / obs.side_px;
      const double disagree = 0.5 * (t0c - t1c).norm();
      views.push_back({o.keyframe, t, range * options.marker_centre_sigma_px / cam.fx,
                       std::sqrt(range * rel * range * rel + disagree * disagree)});
      adjusted = adjusted || local.count(o.keyframe) > 0;
    }
    if (views.size() < 2 || !adjusted) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const View& v : views) mean += map->keyframe(v.keyframe).T_c_w.inverse() * v.t;
    mean /= static_cast<double>(views.size());
    double* X = point_storage[next_point++].data();
    X[0] = mean.x(), X[1] = mean.y(), X[2] = mean.z();
    for (const View& v : views) {
      problem.AddResidualBlock(new MarkerCentreCost(v.t, v.sigma_lateral, v.sigma_range), &centre_view_loss,
                               pose_block(v.keyframe), X);
      ++stats.marker_centre_factors;
    }
    ordering->AddElementToGroup(X, 0);
  }
  // Marker weight per keyframe, from the point observations it contributes.
  std::map<int, double> point_weight;
  std::map<int, int> marker_count;
  for (int p : points) {
    for (const auto& [k, idx] : map->point(p).observations) {
      if (!local.count(k) && !fixed.count(k)) continue;
      const int level = map->keyframe(k).features.octave[static_cast<size_t>(idx)];
      point_weight[k] += pyramid.inv_sigma2[static_cast<size_t>(level)];
    }
  }
  for (int m : markers) {
    for (const auto& o : map->FindMarker(m)->observations) ++marker_count[o.keyframe];
  }
  for (int m : markers) {
    double* P = mk_params[m] = pose_storage[next_pose++].data();
    PoseToParams(map->FindMarker(m)->T_w_m, P);
    problem.AddParameterBlock(P, 7, &manifold);
    if (hold_markers) problem.SetParameterBlockConstant(P);
    ordering->AddElementToGroup(P, 1);
    const MapMarker& mm = *map->FindMarker(m);
    for (const auto& o : mm.observations) {
      if (!local.count(o.keyframe) && !fixed.count(o.keyframe)) continue;
      const auto& obs = map->keyframe(o.keyframe).features.markers[static_cast<size_t>(o.index)];
      const double w = MarkerCornerWeight(options, point_weight[o.keyframe], marker_count[o.keyframe]);
      auto* cost = new MarkerReprojectionCost(obs.corners_undistorted, mm.size, 1.0 / std::sqrt(w), cam.fx,
                                              cam.fy, cam.cx, cam.cy);
      problem.AddResidualBlock(cost, &marker_loss, pose_block(o.keyframe), P);
      ++stats.marker_factors;
    }
  }
  // The walls, tied to every marker they hold (in the same storage: see above).
  ceres::SphereManifold<3> sphere;
  ceres::HuberLoss wall_loss(std::sqrt(options.wall_chi2));
  std::vector<double*> wall_params;
  for (int wid : walls) {
    const MapWall& w = map->walls()[static_cast<size_t>(wid)];
    double* W = pose_storage[next_pose++].data();  // normal (3) and d (1)
    wall_params.push_back(W);
    W[0] = w.normal.x(), W[1] = w.normal.y(), W[2] = w.normal.z(), W[3] = w.d;
    problem.AddParameterBlock(W, 3, &sphere);
    problem.AddParameterBlock(W + 3, 1);
    ordering->AddElementToGroup(W, 1);
    ordering->AddElementToGroup(W + 3, 1);
    for (int id : w.markers) {
      const MapMarker* mm = map->FindMarker(id);
      if (!mm || !mm->valid) continue;
      double* P = nullptr;
      if (markers.count(id)) {
        P = mk_params[id];
      } else if (options.wall_outer_anchors) {  // a marker of the wall outside the window, held fixed
        P = pose_storage[next_pose++].data();
        PoseToParams(mm->T_w_m, P);
        problem.AddParameterBlock(P, 7, &manifold);
        problem.SetParameterBlockConstant(P);
      } else {
        continue;
      }
      const double scale = WallSigmaScale(options.wall_full_weight_side_px, map->MarkerBestSidePx(id));
      auto* cost = new MarkerOnWallCost(scale * options.wall_sigma_angle_deg * M_PI / 180.0,
                                        scale * options.wall_sigma_offset_m);
      problem.AddResidualBlock(cost, &wall_loss, P, W, W + 3);
      ++stats.wall_factors;
    }
  }
  stats.walls = static_cast<int>(walls.size());
  std::map<int, double*> wall_block;  // wall id -> its normal (3) and d (1)
  for (size_t i = 0; i < walls.size(); ++i) wall_block[walls[i]] = wall_params[i];
  // Point-on-wall factors: the adjustment's points on one of its walls (the rule of
  // AssignPointsToWalls, over these walls, at the positions before the adjustment).
  ceres::HuberLoss point_wall_loss(std::sqrt(options.point_wall_chi2));
  std::map<int, ceres::ResidualBlockId> point_wall_residual;
  if (options.point_on_wall && !walls.empty()) {
    for (int p : points) {
      const int wid = WallOfPoint(*map, map->point(p).position, options.point_wall_max_distance_m,
                                  options.point_wall_reach_m, &walls);
      if (wid < 0) continue;
      double* W = wall_block.at(wid);
      point_wall_residual[p] = problem.AddResidualBlock(new PointOnWallCost(options.point_wall_sigma_m),
                                                        &point_wall_loss, pt_params.at(p), W, W + 3);
      ++stats.point_wall_factors;
    }
  }
  // The rooms: node, wall-to-room factors over one wall of each side, structure.
  ceres::HuberLoss centre_loss(std::sqrt(options.room_centre_chi2));
  ceres::HuberLoss structure_loss(std::sqrt(options.room_structure_chi2));
  const double sigma_structure = options.room_sigma_structure_deg * M_PI / 180.0;
  std::vector<double*> room_params;
  for (int r : rooms) {
    const MapRoom& room = map->rooms()[static_cast<size_t>(r)];
    double* E = pose_storage[next_pose++].data();
    room_params.push_back(E);
    E[0] = room.centre.x(), E[1] = room.centre.y(), E[2] = room.centre.z();
    problem.AddParameterBlock(E, 3);
    ordering->AddElementToGroup(E, 1);
    auto side = [&](int s) -> const std::vector<int>& { return room.sides[static_cast<size_t>(s)]; };
    if (room.shape == RoomShape::kTwoWall) {
      for (int a : side(0)) {
        for (int b : side(1)) {
          double *A = wall_block[a], *B = wall_block[b];
          problem.AddResidualBlock(NewTwoWallRoomCost(room.anchor, options.room_sigma_centre_m), &centre_loss, E, A,
                                   A + 3, B, B + 3);
          ++stats.room_factors;
        }
      }
    } else {
      for (int a : side(0)) {
        for (int b : side(1)) {
          for (int e : side(2)) {
            for (int f : side(3)) {
              double *A = wall_block[a], *B = wall_block[b], *C = wall_block[e], *D = wall_block[f];
              problem.AddResidualBlock(NewFourWallRoomCost(room.anchor, options.room_sigma_centre_m), &centre_loss, E,
                                       A, A + 3, B, B + 3, C, C + 3, D, D + 3);
              ++stats.room_factors;
            }
          }
        }
      }
    }
    if (!options.room_structure) continue;
    for (int pair = 0; pair < (room.shape == RoomShape::kFourWall ? 2 : 1); ++pair) {
      for (int a : side(2 * pair)) {
        for (int b : side(2 * pair + 1)) {
          problem.AddResidualBlock(new OppositeWallsCost(sigma_structure), &structure_loss, wall_block[a], wall_block[b]);
          ++stats.structure_factors;
        }
      }
    }
    if (room.shape == RoomShape::kFourWall) {
      for (int a : side(0)) {
        for (int e : side(2)) {
          problem.AddResidualBlock(new PerpendicularWallsCost(sigma_structure), &structure_loss, wall_block[a],
                                   wall_block[e]);
          ++stats.structure_factors;
        }
      }
    }
  }
  stats.rooms = static_cast<int>(rooms.size());
  for (auto& [k, params] : kf_params) ordering->AddElementToGroup(params, 1);
  stats.local_keyframes = static_cast<int>(local.size());
  stats.fixed_keyframes = static_cast<int>(fixed.size());
  stats.points = static_cast<int>(points.size());
  stats.markers = static_cast<int>(markers.size());
  stats.observations = problem.NumResidualBlocks();
  stats.point_factors = static_cast<int>(point_residuals.size());
  if (local.empty() || problem.NumResidualBlocks() == 0) {
    delete ordering;
    return stats;
  }

  ceres::Solver::Options sopts;
  // The local window's reduced camera system is small and dense; the whole map's is
  // large and sparse.
  sopts.linear_solver_type = global ? ceres::SPARSE_SCHUR : ceres::DENSE_SCHUR;
  sopts.linear_solver_ordering.reset(ordering);
  sopts.max_num_iterations = global ? options.global_iterations : options.iterations;
  sopts.num_threads = 1;
  sopts.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(sopts, &problem, &summary);

  // Remove outlying point observations and solve again.
  std::vector<PointResidual> outliers;
  for (const auto& r : point_residuals) {
    double res[2];
    problem.EvaluateResidualBlock(r.id, false, nullptr, res, nullptr);
    const double* X = pt_params[r.point];
    const Eigen::Vector3d p = ParamsToPose(kf_params[r.keyframe]) * Eigen::Vector3d(X[0], X[1], X[2]);
    if (res[0] * res[0] + res[1] * res[1] > options.chi2 || p.z() <= 0) outliers.push_back(r);
  }
  if (!outliers.empty()) {
    for (const auto& r : outliers) problem.RemoveResidualBlock(r.id);
    // A point none of whose observations is left is not held by its wall alone (one
    // residual for three unknowns).
    if (!point_wall_residual.empty()) {
      std::map<int, int> left;
      for (const auto& r : point_residuals) ++left[r.point];
      for (const auto& r : outliers) --left[r.point];
      for (const auto& [p, id] : point_wall_residual) {
        if (left[p] <= 0) problem.RemoveResidualBlock(id);
      }
    }
    ceres::Solve(sopts, &problem, &summary);
  }

  // A local adjustment that throws a keyframe far off (more than half its median scene
  // depth, or 20 degrees: a weakly constrained new keyframe in a thin map) has failed:
  // nothing of it is applied.
  if (!global) {
    for (const auto& [k, params] : kf_params) {
      if (!local.count(k)) continue;
      const KeyFrame& kf = map->keyframe(k);
      const Pose3 moved = ParamsToPose(params) * kf.T_c_w.inverse();
      std::vector<double> depths;
      for (int p : kf.point_of) {
        if (p >= 0 && !map->point(p).bad) depths.push_back((kf.T_c_w * map->point(p).position).z());
      }
      if (depths.empty()) continue;
      std::nth_element(depths.begin(), depths.begin() + static_cast<long>(depths.size() / 2), depths.end());
      const double depth = std::max(depths[depths.size() / 2], 1e-3);
      if (moved.translation().norm() > 0.5 * depth || RotationAngle(moved.linear()) > 20.0 * M_PI / 180.0) {
        stats.rejected = true;
        stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return stats;
      }
    }
  }
  for (const auto& [k, params] : kf_params) {
    if (local.count(k)) map->keyframe(k).T_c_w = ParamsToPose(params);
  }
  for (int m : markers) map->markers()[m].T_w_m = ParamsToPose(mk_params[m]);
  for (size_t i = 0; i < walls.size(); ++i) {
    MapWall& w = map->walls()[static_cast<size_t>(walls[i])];
    const double* W = wall_params[i];
    w.normal = Eigen::Vector3d(W[0], W[1], W[2]).normalized();
    w.d = W[3];
  }
  for (size_t i = 0; i < rooms.size(); ++i) {
    const double* E = room_params[i];
    map->rooms()[static_cast<size_t>(rooms[i])].centre = Eigen::Vector3d(E[0], E[1], E[2]);
  }
  for (int p : points) {
    const double* X = pt_params[p];
    map->point(p).position = Eigen::Vector3d(X[0], X[1], X[2]);
  }
  for (const auto& r : outliers) map->EraseObservation(r.point, r.keyframe);
  for (int p : points) map->UpdatePoint(p, pyramid);
  stats.outliers_removed = static_cast<int>(outliers.size());
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return stats;
}

}  // namespace

}  // namespace mhslam::slam
