#include "eval/match_truth.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include <Eigen/Geometry>

#include "core/error.h"
#include "core/file_util.h"

namespace mhslam::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The q-quantile of `v` (linear between order statistics, as numpy); NaN when empty.
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double x = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(x);
  if (i + 1 >= v.size()) return v.back();
  return v[i] + (x - static_cast<double>(i)) * (v[i + 1] - v[i]);
}

// The truth's pose at `t` (seconds): positions linear, orientations slerped between the
// two stamps around it; the end pose up to kHoldEnds_s past either end (the first and last
// frames' outer rows), none farther out.
constexpr double kHoldEnds_s = 0.05;
class TruthPoses {
 public:
  explicit TruthPoses(const Trajectory& truth) : truth_(truth) {}
  std::optional<Pose3> At(double t) const {
    const std::vector<double>& s = truth_.stamps;
    if (s.empty() || t < s.front() - kHoldEnds_s || t > s.back() + kHoldEnds_s) return std::nullopt;
    if (s.size() == 1) return truth_.pose(0);
    const size_t b = std::clamp<size_t>(static_cast<size_t>(std::lower_bound(s.begin(), s.end(), t) - s.begin()), 1,
                                        s.size() - 1);
    const size_t a = b - 1;
    const double u = std::clamp((t - s[a]) / (s[b] - s[a]), 0.0, 1.0);
    Pose3 T = Pose3::Identity();
    T.linear() = truth_.orientations[a].slerp(u, truth_.orientations[b]).toRotationMatrix();
    T.translation() = truth_.positions[a] + u * (truth_.positions[b] - truth_.positions[a]);
    return T;
  }

 private:
  const Trajectory& truth_;
};

struct Caster {
  const TruthPoses& poses;
  const CameraCalibration& calib;
  const SurfaceCast& cast;
  // The truth pose of a keypoint's row of the frame stamped `stamp`.
  std::optional<Pose3> RowPose(double stamp, const Eigen::Vector2d& px) const {
    const double row_s = calib.rolling_shutter_line_s.value_or(0.0);
    return poses.At(stamp + (px.y() - 0.5 * (calib.image_height - 1)) * row_s);
  }
  // The surface point an undistorted pixel of the frame stamped `stamp` sees.
  std::optional<Eigen::Vector3d> Surface(double stamp, const Eigen::Vector2d& px) const {
    const std::optional<Pose3> T = RowPose(stamp, px);
    if (!T) return std::nullopt;
    const Eigen::Vector3d dir_w =
        T->linear() * Eigen::Vector3d((px.x() - calib.cx) / calib.fx, (px.y() - calib.cy) / calib.fy, 1.0).normalized();
    const std::optional<double> d = cast(T->translation(), dir_w);
    if (!d || !(*d > 0.0)) return std::nullopt;
    return T->translation() + *d * dir_w;
  }
};

// tx ty tz qx qy qz qw; *unit is false when the quaternion is not one (|q| off 1 by 1e-3).
Pose3 ReadPose(std::istringstream& in, bool* unit) {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double qx = 0.0, qy = 0.0, qz = 0.0, qw = 1.0;
  in >> t.x() >> t.y() >> t.z() >> qx >> qy >> qz >> qw;
  const Eigen::Quaterniond q(qw, qx, qy, qz);
  *unit = std::abs(q.norm() - 1.0) < 1e-3;
  Pose3 T = Pose3::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = t;
  return T;
}

}  // namespace

MatchTruth CheckMatches(const std::string& path, const Trajectory& truth, const CameraCalibration& calibration,
                        const SurfaceCast& cast, const MatchTruthOptions& options, const SurfaceLabel& label) {
  if (!truth.has_stamps() || truth.empty()) throw InputError(path, 0, "the truth trajectory has no stamped poses");
  const std::string text = ReadFile(path);
  const TruthPoses poses(truth);
  const Caster caster{poses, calibration, cast};
  MatchTruth out;
  std::vector<double> all_ratios, est, tru, ratio;
  // the first right match of each point (by id and first view: ids restart after a reset)
  std::set<std::pair<int, double>> born;
  struct Birth {
    Pose3 T_w_c;                 // the keyframe's pose at the first of its points' right matches
    std::vector<double> ratios;  // their depth ratios
  };
  std::map<double, Birth> births;  // by the keyframe's stamp
  std::optional<FrameMatchTruth> frame;
  Pose3 T_c_w = Pose3::Identity();  // the frame's, as tracked
  auto close_frame = [&]() {
    if (!frame) return;
    frame->depth_est = Quantile(est, 0.5);
    frame->depth_true = Quantile(tru, 0.5);
    frame->depth_ratio = Quantile(ratio, 0.5);
    out.matches += frame->matches;
    out.cast += frame->cast;
    out.right += frame->right;
    out.frames.push_back(*frame);
    frame.reset();
  };
  std::istringstream lines(text);
  std::string line;
  int line_no = 0;
  bool header_seen = false;
  while (std::getline(lines, line)) {
    ++line_no;
    if (line.empty()) continue;
    if (line[0] == '#') {
      if (line_no == 1) {
        if (line.rfind("# mhslam tracked matches v1", 0) != 0) {
          throw InputError(path, line_no, "expected the header '# mhslam tracked matches v1' (mhslam run --record-matches)");
        }
        header_seen = true;
      }
      continue;
    }
    if (!header_seen) throw InputError(path, line_no, "expected the header '# mhslam tracked matches v1' first");
    std::istringstream in(line.substr(1));
    if (line[0] == 'F') {
      close_frame();
      FrameMatchTruth f;
      in >> f.stamp;
      bool unit = false;
      T_c_w = ReadPose(in, &unit).inverse();
      std::string rest;
      if (in.fail() || (in >> rest)) throw InputError(path, line_no, "expected 'F stamp tx ty tz qx qy qz qw'");
      if (!unit) throw InputError(path, line_no, "expected a unit quaternion qx qy qz qw");
      if (!poses.At(f.stamp)) {
        char msg[160];
        std::snprintf(msg, sizeof msg, "frame stamp %.6f s is outside the truth's %.6f-%.6f s", f.stamp,
                      truth.stamps.front(), truth.stamps.back());
        throw InputError(path, line_no, msg);
      }
      est.clear();
      tru.clear();
      ratio.clear();
      frame = f;
    } else if (line[0] == 'M') {
      if (!frame) throw InputError(path, line_no, "a match line 'M ...' before any frame line 'F ...'");
      Eigen::Vector2d px, first_px;
      Eigen::Vector3d X_est;
      int octave = 0, point = 0;
      double first_stamp = 0.0;
      in >> px.x() >> px.y() >> octave >> point >> X_est.x() >> X_est.y() >> X_est.z() >> first_stamp >> first_px.x() >>
          first_px.y();
      bool unit = false;
      const Pose3 first_T_w_c = ReadPose(in, &unit);
      std::string rest;
      if (in.fail() || (in >> rest)) {
        throw InputError(path, line_no,
                         "expected 'M u v octave point X Y Z first_stamp first_u first_v ftx fty ftz fqx fqy fqz fqw'");
      }
      if (!unit) throw InputError(path, line_no, "expected a unit quaternion fqx fqy fqz fqw");
      if (octave < 0 || octave > 31) throw InputError(path, line_no, "expected a pyramid level (octave) in 0-31");
      ++frame->matches;
      const std::optional<Eigen::Vector3d> X = caster.Surface(first_stamp, first_px);
      const std::optional<Pose3> T_now = caster.RowPose(frame->stamp, px);
      if (!X || !T_now) continue;
      const Eigen::Vector3d pc = T_now->inverse() * *X;
      if (!(pc.z() > 1e-6)) continue;
      ++frame->cast;
      const Eigen::Vector2d proj(calibration.fx * pc.x() / pc.z() + calibration.cx,
                                 calibration.fy * pc.y() / pc.z() + calibration.cy);
      const bool right = (proj - px).norm() <= options.right_px * std::pow(options.octave_scale, octave);
      if (label) {
        SurfaceTally& tally = out.surfaces[label(*X)];
        ++tally.cast;
        tally.right += right ? 1 : 0;
      }
      if (!right) continue;
      ++frame->right;
      const double z_est = (T_c_w * X_est).z();
      const double r = z_est / pc.z();
      if (!std::isfinite(r)) continue;  // a point at an overflowing distance: no ratio
      est.push_back(z_est);
      tru.push_back(pc.z());
      ratio.push_back(r);
      all_ratios.push_back(r);
      if (born.insert({point, first_stamp}).second) {
        Birth& b = births.try_emplace(first_stamp, Birth{first_T_w_c, {}}).first->second;
        b.ratios.push_back(r);
      }
    } else {
      throw InputError(path, line_no, "expected a line starting with 'F' (frame), 'M' (match) or '#'");
    }
  }
  close_frame();
  if (!header_seen) throw InputError(path, 0, "empty: expected the header '# mhslam tracked matches v1'");
  for (const auto& [stamp, birth] : births) {
    KeyFrameBirth k;
    k.stamp = stamp;
    k.points = static_cast<int>(birth.ratios.size());
    k.depth_ratio = Quantile(birth.ratios, 0.5);
    const std::optional<Pose3> T_true = poses.At(stamp);
    const std::optional<Pose3> T_prev = out.keyframes.empty() ? std::nullopt : poses.At(out.keyframes.back().stamp);
    if (T_true && T_prev) {
      const Pose3& A = births.at(out.keyframes.back().stamp).T_w_c;
      const Pose3& B = birth.T_w_c;
      const Pose3& G = *T_prev;
      const Eigen::Vector3d step_est = A.linear().transpose() * (B.translation() - A.translation());
      const Eigen::Vector3d step_true = G.linear().transpose() * (T_true->translation() - G.translation());
      k.step_est_m = step_est.norm();
      k.step_true_m = step_true.norm();
      const double c = step_est.dot(step_true) / std::max(1e-12, k.step_est_m * k.step_true_m);
      k.step_direction_deg = std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / M_PI;
    }
    out.keyframes.push_back(k);
  }
  out.depth_ratio_median = Quantile(all_ratios, 0.5);
  out.depth_ratio_p10 = Quantile(all_ratios, 0.1);
  out.depth_ratio_p90 = Quantile(all_ratios, 0.9);
  return out;
}

std::string MatchTruthCsv(const MatchTruth& truth) {
  std::string csv = "stamp,matches,cast,right,right_share,depth_est_median,depth_true_median,depth_ratio_median\n";
  char buf[256];
  for (const FrameMatchTruth& f : truth.frames) {
    std::snprintf(buf, sizeof buf, "%.6f,%d,%d,%d,%.4f,%.4f,%.4f,%.4f\n", f.stamp, f.matches, f.cast, f.right,
                  f.RightShare(), f.depth_est, f.depth_true, f.depth_ratio);
    csv += buf;
  }
  return csv;
}

std::string KeyFrameBirthCsv(const MatchTruth& truth) {
  std::string csv = "stamp,points,depth_ratio_median,step_est_m,step_true_m,step_direction_deg\n";
  char buf[160];
  for (const KeyFrameBirth& k : truth.keyframes) {
    std::snprintf(buf, sizeof buf, "%.6f,%d,%.4f,%.4f,%.4f,%.1f\n", k.stamp, k.points, k.depth_ratio, k.step_est_m,
                  k.step_true_m, k.step_direction_deg);
    csv += buf;
  }
  return csv;
}

}  // namespace mhslam::eval
