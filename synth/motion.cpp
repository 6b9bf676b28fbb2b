#include "synth/motion.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace mhslam::synth {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kSampleStep = 0.01;  // metres between dense path samples

double WrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// Rounds the corners of a polyline and samples it densely.
std::vector<Eigen::Vector2d> SmoothPolyline(const std::vector<Eigen::Vector2d>& p, double radius) {
  std::vector<Eigen::Vector2d> out;
  auto line = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / kSampleStep)));
    for (int i = 1; i <= n; ++i) out.push_back(a + (b - a) * (static_cast<double>(i) / n));
  };
  out.push_back(p.front());
  Eigen::Vector2d cursor = p.front();
  for (size_t i = 1; i + 1 < p.size(); ++i) {
    const Eigen::Vector2d in = p[i] - p[i - 1], next = p[i + 1] - p[i];
    const double r = std::min({radius, 0.45 * in.norm(), 0.45 * next.norm()});
    const Eigen::Vector2d a = p[i] - r * in.normalized(), b = p[i] + r * next.normalized();
    line(cursor, a);
    const int n = std::max(2, static_cast<int>(std::ceil(2.0 * r / kSampleStep)));
    for (int k = 1; k <= n; ++k) {  // quadratic Bezier a -> p[i] -> b
      const double u = static_cast<double>(k) / n;
      out.push_back((1 - u) * (1 - u) * a + 2 * u * (1 - u) * p[i] + u * u * b);
    }
    cursor = b;
  }
  line(cursor, p.back());
  return out;
}

// Walking speed along a leg's samples: at most `speed`, and, facing along the path
// (yaw_rate > 0), at most yaw_rate / curvature, so that the body turns no faster in a
// corner than on the spot; from rest to rest with |acceleration| <= accel (the
// forward-backward pass of a time-optimal profile on a fixed path). Each sample step is
// walked at constant acceleration, so the speed is continuous.
void SpeedProfileOf(const std::vector<double>& s, const std::vector<double>& yaw, double speed, double accel,
                    double yaw_rate, std::vector<double>* v) {
  const size_t n = s.size();
  v->assign(n, speed);
  if (yaw_rate > 0.0) {
    for (size_t k = 0; k < n; ++k) {
      const size_t a = k == 0 ? 0 : k - 1, b = std::min(k + 1, n - 1);
      const double ds = s[b] - s[a];
      const double curvature = ds > 0.0 ? std::abs(yaw[b] - yaw[a]) / ds : 0.0;
      if (curvature > 0.0) (*v)[k] = std::min((*v)[k], yaw_rate / curvature);
    }
  }
  (*v)[0] = 0.0;
  (*v)[n - 1] = 0.0;
  for (size_t k = 1; k < n; ++k) {
    (*v)[k] = std::min((*v)[k], std::sqrt((*v)[k - 1] * (*v)[k - 1] + 2.0 * accel * (s[k] - s[k - 1])));
  }
  for (size_t k = n - 1; k-- > 0;) {
    (*v)[k] = std::min((*v)[k], std::sqrt((*v)[k + 1] * (*v)[k + 1] + 2.0 * accel * (s[k + 1] - s[k])));
  }
}

}  // namespace

Motion::Motion(const TrajectoryOptions& options) : options_(options) {
  MHSLAM_CHECK(!options.waypoints.empty() && options.waypoints.front().xy, "trajectory needs a start position");
  Eigen::Vector2d xy = *options.waypoints.front().xy;
  double yaw = options.heading == HeadingMode::kHold ? options.hold_heading_deg * kDeg : options.start_heading_deg * kDeg;
  bool yaw_known = options.heading == HeadingMode::kHold;
  double t = 0.0;
  const double yaw_rate = options.yaw_rate_deg * kDeg;

  auto add_turn = [&](double delta) {
    if (std::abs(delta) < 1e-9) return;
    Leg leg;
    leg.kind = Leg::kTurn;
    leg.t0 = t;
    leg.yaw0 = yaw;
    leg.yaw_delta = delta;
    leg.xy = xy;
    leg.duration = std::abs(delta) * M_PI / (2.0 * yaw_rate);  // cosine profile, peak = yaw_rate
    t += leg.duration;
    yaw += delta;
    legs_.push_back(leg);
  };

  size_t i = 1;
  while (i < options.waypoints.size()) {
    const Waypoint& w = options.waypoints[i];
    if (w.turn_deg) {
      add_turn(*w.turn_deg * kDeg);
      ++i;
    } else if (w.pause_s) {
      Leg leg;
      leg.kind = Leg::kPause;
      leg.t0 = t;
      leg.duration = *w.pause_s;
      leg.yaw0 = yaw;
      leg.xy = xy;
      t += leg.duration;
      legs_.push_back(leg);
      ++i;
    } else {
      // collect consecutive positions into one walking leg
      std::vector<Eigen::Vector2d> poly{xy};
      double speed = options.speed;
      bool speed_set = false;
      while (i < options.waypoints.size() && options.waypoints[i].xy) {
        if (!speed_set && options.waypoints[i].speed) {
          speed = *options.waypoints[i].speed;
          speed_set = true;
        }
        if ((*options.waypoints[i].xy - poly.back()).norm() > 1e-6) poly.push_back(*options.waypoints[i].xy);
        ++i;
      }
      if (poly.size() < 2) continue;
      Leg leg;
      leg.kind = Leg::kWalk;
      leg.points = SmoothPolyline(poly, options.corner_radius);
      leg.s.assign(leg.points.size(), 0.0);
      leg.yaw.assign(leg.points.size(), 0.0);
      for (size_t k = 1; k < leg.points.size(); ++k) {
        leg.s[k] = leg.s[k - 1] + (leg.points[k] - leg.points[k - 1]).norm();
      }
      for (size_t k = 0; k < leg.points.size(); ++k) {
        const size_t a = k == 0 ? 0 : k - 1, b = std::min(k + 1, leg.points.size() - 1);
        const Eigen::Vector2d d = leg.points[b] - leg.points[a];
        double y = std::atan2(d.y(), d.x());
        if (k > 0) y = leg.yaw[k - 1] + WrapAngle(y - leg.yaw[k - 1]);  // unwrap
        leg.yaw[k] = y;
      }
      leg.length = leg.s.back();
      if (options.heading == HeadingMode::kFollowPath) {
        if (!yaw_known) {
          yaw = leg.yaw.front();
          yaw_known = true;
        }
        add_turn(WrapAngle(leg.yaw.front() - yaw));
        // the leg's yaw table continues from the body's (unwrapped) yaw
        const double shift = yaw - leg.yaw.front();
        for (double& y : leg.yaw) y += shift;
      }
      SpeedProfileOf(leg.s, leg.yaw, speed, options.acceleration,
                     options.heading == HeadingMode::kFollowPath ? yaw_rate : 0.0, &leg.v);
      leg.time.assign(leg.s.size(), 0.0);
      for (size_t k = 1; k < leg.s.size(); ++k) {
        const double dv = leg.v[k - 1] + leg.v[k];
        leg.time[k] = leg.time[k - 1] + (dv > 0.0 ? 2.0 * (leg.s[k] - leg.s[k - 1]) / dv : 0.0);
      }
      leg.duration = leg.time.back();
      leg.t0 = t;
      t += leg.duration;
      xy = leg.points.back();
      if (options.heading == HeadingMode::kFollowPath) yaw = leg.yaw.back();
      legs_.push_back(std::move(leg));
    }
  }
  duration_ = t;

  // body -> camera: camera z = body x, camera x = -body y, camera y = -body z, then pitch
  Eigen::Matrix3d R_body_cam;
  R_body_cam.col(0) = -Eigen::Vector3d::UnitY();
  R_body_cam.col(1) = -Eigen::Vector3d::UnitZ();
  R_body_cam.col(2) = Eigen::Vector3d::UnitX();
  T_body_cam_ = Pose3::Identity();
  T_body_cam_.linear() = R_body_cam * Eigen::AngleAxisd(options.mount_pitch_deg * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T_body_cam_.translation() = Eigen::Vector3d(options.mount_forward, 0.0, options.mount_height);
}

double Motion::WalkDistance(const Leg& leg, double tau, double* speed) const {
  // the sample step walked at tau, at the constant acceleration that joins its speeds
  const size_t n = leg.time.size();
  tau = std::clamp(tau, 0.0, leg.duration);
  const size_t k = std::min<size_t>(
      std::max<ptrdiff_t>(std::upper_bound(leg.time.begin(), leg.time.end(), tau) - leg.time.begin(), 1) - 1, n - 2);
  const double ds = leg.s[k + 1] - leg.s[k], dt = leg.time[k + 1] - leg.time[k];
  const double a = ds > 0.0 ? (leg.v[k + 1] * leg.v[k + 1] - leg.v[k] * leg.v[k]) / (2.0 * ds) : 0.0;
  const double u = std::clamp(tau - leg.time[k], 0.0, dt);
  *speed = leg.v[k] + a * u;
  return std::min(leg.s[k] + leg.v[k] * u + 0.5 * a * u * u, leg.s[k + 1]);
}

Motion::State Motion::StateAt(double t) const {
  if (legs_.empty()) {
    const double yaw = options_.heading == HeadingMode::kHold ? options_.hold_heading_deg * kDeg
                                                              : options_.start_heading_deg * kDeg;
    return {*options_.waypoints.front().xy, yaw, 0.0};
  }
  t = std::clamp(t, 0.0, duration_);
  auto it = std::upper_bound(legs_.begin(), legs_.end(), t, [](double x, const Leg& l) { return x < l.t0; });
  const Leg& leg = *(it == legs_.begin() ? it : std::prev(it));
  const double tau = t - leg.t0;
  switch (leg.kind) {
    case Leg::kPause: return {leg.xy, leg.yaw0, 0.0};
    case Leg::kTurn: {
      const double u = leg.duration > 0 ? std::clamp(tau / leg.duration, 0.0, 1.0) : 1.0;
      return {leg.xy, leg.yaw0 + leg.yaw_delta * 0.5 * (1.0 - std::cos(M_PI * u)), 0.0};
    }
    case Leg::kWalk: {
      double speed = 0.0;
      const double s = WalkDistance(leg, tau, &speed);
      const size_t k = std::min<size_t>(
          std::max<ptrdiff_t>(std::upper_bound(leg.s.begin(), leg.s.end(), s) - leg.s.begin(), 1) - 1, leg.s.size() - 2);
      const double span = leg.s[k + 1] - leg.s[k];
      const double u = span > 0 ? std::clamp((s - leg.s[k]) / span, 0.0, 1.0) : 0.0;
      const Eigen::Vector2d xy = leg.points[k] + u * (leg.points[k + 1] - leg.points[k]);
      double yaw = leg.yaw[k] + u * (leg.yaw[k + 1] - leg.yaw[k]);
      if (options_.heading == HeadingMode::kHold) {
        // the held heading, plus the turns made so far
        yaw = options_.hold_heading_deg * kDeg;
        for (const Leg& l : legs_) {
          if (&l == &leg) break;
          if (l.kind == Leg::kTurn) yaw += l.yaw_delta;
        }
      }
      return {xy, yaw, speed};
    }
  }
  return {Eigen::Vector2d::Zero(), 0.0, 0.0};
}

Pose3 Motion::T_w_body(double t) const {
  const State st = StateAt(t);
  // trot-like oscillation, scaled by the walking speed (none when standing)
  const double scale = std::min(1.0, st.speed / std::max(0.3, options_.speed));
  const double phase = 2.0 * M_PI * options_.trot_frequency * t;
  const double z = scale * options_.trot_amplitude * std::sin(2.0 * phase);
  const double roll = scale * options_.trot_roll_deg * kDeg * std::sin(phase);
  const double pitch = scale * options_.trot_pitch_deg * kDeg * std::cos(2.0 * phase);
  Pose3 T = Pose3::Identity();
  T.linear() = (Eigen::AngleAxisd(st.yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(st.xy.x(), st.xy.y(), z);
  return T;
}

Pose3 Motion::T_w_c(double t) const { return T_w_body(t) * T_body_cam_; }

Eigen::Vector2d Motion::Position(double t) const { return StateAt(t).xy; }

double Motion::Speed(double t) const { return StateAt(t).speed; }

double Motion::PathLength() const {
  double length = 0.0;
  for (const Leg& l : legs_) length += l.length;
  return length;
}

std::vector<Eigen::Vector2d> Motion::SamplePath(double step) const {
  std::vector<Eigen::Vector2d> out{*options_.waypoints.front().xy};
  for (const Leg& l : legs_) {
    if (l.kind != Leg::kWalk) continue;
    double next = step;
    for (size_t k = 1; k < l.points.size(); ++k) {
      if (l.s[k] >= next || k + 1 == l.points.size()) {
        out.push_back(l.points[k]);
        next = l.s[k] + step;
      }
    }
  }
  return out;
}

namespace {

// Do segments p0-p1 and q0-q1 (2D) properly intersect?
bool SegmentsCross(const Eigen::Vector2d& p0, const Eigen::Vector2d& p1, const Eigen::Vector2d& q0,
                   const Eigen::Vector2d& q1) {
  auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); };
  const Eigen::Vector2d r = p1 - p0, s = q1 - q0;
  const double denom = cross(r, s);
  if (std::abs(denom) < 1e-12) return false;
  const double t = cross(q0 - p0, s) / denom, u = cross(q0 - p0, r) / denom;
  return t >= 0.0 && t <= 1.0 && u >= 0.0 && u <= 1.0;
}

}  // namespace

void CheckTrajectoryInFreeSpace(const Scene& scene, const SceneGeometry& geometry, const Motion& motion) {
  const double z_cam = scene.trajectory.mount_height;
  // camera positions every 2 cm of time-sampled motion (dense enough at walking speed)
  const double dt = 0.02 / std::max(0.3, scene.trajectory.speed);
  const auto where = [](double t, const Eigen::Vector3d& p) {
    char at[96];
    std::snprintf(at, sizeof(at), "at t = %.2f s, camera at (%.2f, %.2f, %.2f) m", t, p.x(), p.y(), p.z());
    return std::string(at);
  };
  // The path first (a wall walked through says so), then the clearance along it.
  struct Sample {
    double t;
    Eigen::Vector3d p;
    const Space* in;
  };
  std::vector<Sample> samples;
  Eigen::Vector2d prev = motion.T_w_c(0.0).translation().head<2>();
  for (double t = 0.0; t <= motion.duration() + dt; t += dt) {
    const double tc = std::min(t, motion.duration());
    const Eigen::Vector3d p = motion.T_w_c(tc).translation();
    const Eigen::Vector2d xy = p.head<2>();
    const Space* in = nullptr;
    for (const Space& sp : scene.spaces) {
      if (xy.x() >= sp.min.x() && xy.x() <= sp.max.x() && xy.y() >= sp.min.y() && xy.y() <= sp.max.y() &&
          p.z() > 0.0 && p.z() < sp.height) {
        in = &sp;
        break;
      }
    }
    if (!in) throw InputError(scene.source, scene.LineOf("trajectory"), "trajectory leaves the free space " + where(tc, p));
    for (const WallGeometry& w : geometry.walls) {
      for (const Eigen::Vector4d& r : w.SolidRects()) {
        if (z_cam < r[2] || z_cam > r[3]) continue;
        const Eigen::Vector2d a = w.Point(r[0], 0).head<2>(), b = w.Point(r[1], 0).head<2>();
        if (SegmentsCross(prev, xy, a, b)) {
          throw InputError(scene.source, scene.LineOf("trajectory"), "trajectory goes through the wall '" + w.id + "' " + where(tc, p));
        }
      }
    }
    samples.push_back({tc, p, in});
    prev = xy;
  }
  const std::string clearance = std::to_string(std::lround(kCameraClearance * 100)) + " cm";
  for (const auto& [t, p, in] : samples) {
    if (p.z() < kCameraClearance || p.z() > in->height - kCameraClearance) {
      throw InputError(scene.source, scene.LineOf("trajectory"), "camera inside geometry: closer than " + clearance +
                                            " to the floor or ceiling of '" + in->id + "' " + where(t, p));
    }
    for (const WallGeometry& w : geometry.walls) {
      for (const Eigen::Vector4d& r : w.SolidRects()) {
        const double s = std::clamp((p - w.origin).dot(w.axis), r[0], r[1]), z = std::clamp(p.z(), r[2], r[3]);
        if ((p - w.Point(s, z)).norm() < kCameraClearance) {
          throw InputError(scene.source, scene.LineOf("trajectory"),
                           "camera inside geometry: closer than " + clearance + " to the wall '" + w.id + "' " + where(t, p));
        }
      }
    }
  }
}

}  // namespace mhslam::synth
