// Trajectory alignment (the estimate is moved onto the reference).
//
// Umeyama, "Least-squares estimation of transformation parameters between two point
// patterns", IEEE TPAMI 13(4), 1991: R, t (and s) minimising
//     sum_i || p_ref_i - (s R p_est_i + t) ||^2,
// with the reflection fix (S = diag(1, 1, -1) when det(U) det(V) < 0), computed as
// evo's geometry.umeyama_alignment so that the figures agree with evo.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/pose.h"
#include "core/trajectory.h"
#include "eval/associate.h"

namespace mhslam::eval {

enum class AlignmentMode {
  kNone,    // identity
  kSE3,     // rotation + translation (evo --align)
  kSim3,    // rotation + translation + scale (evo --align --correct_scale)
  kScale,   // the Umeyama scale alone (evo --correct_scale)
  kOrigin,  // the first estimated pose onto the first reference pose (evo --align_origin)
};

std::optional<AlignmentMode> ParseAlignmentMode(const std::string& name);  // none|se3|sim3|scale|origin
const char* AlignmentModeName(AlignmentMode mode);
// A human description as evo prints it, e.g. "SE(3) Umeyama alignment".
std::string AlignmentDescription(AlignmentMode mode);

// S_ref_est with p_ref ~ S * p_est. nullopt when the points are degenerate (fewer
// than 2 non-zero singular values of the cross-covariance, i.e. collinear or fewer
// than 3 distinct points) or the estimate's points have no spread.
std::optional<Sim3> Umeyama(const std::vector<Eigen::Vector3d>& p_est,
                            const std::vector<Eigen::Vector3d>& p_ref, bool with_scale,
                            size_t count);

// The transform S_ref_est for `mode`, computed from the first `n_to_align` associated
// pairs (all when n_to_align <= 0). `ref` and `est` are already associated (equal
// length, pair k at index k). Throws InputError when the mode needs more pairs than
// there are (3 for Umeyama, 1 for origin) or the points are degenerate.
Sim3 ComputeAlignment(const Trajectory& ref, const Trajectory& est, AlignmentMode mode,
                      long n_to_align = -1);
// The same for trajectories not yet reduced to their pairs: pair k is
// (ref[association.ref_indices[k]], est[association.est_indices[k]]).
Sim3 ComputeAlignment(const Trajectory& ref, const Trajectory& est, const Association& association,
                      AlignmentMode mode, long n_to_align = -1);

// The rigid S_ref_est that moves the estimated poses onto the reference ones, positions
// and orientations together: R, t minimising
//     sum_k || p_ref_k - (R p_est_k + t) ||^2  +  w || R_ref_k - R R_est_k ||_F^2
// (closed form: the Kabsch/Umeyama rotation of the positions' cross-covariance plus
// w sum_k R_ref_k R_est_k^T). The positions alone leave a rotation about a straight or
// planar path ill-determined (a corridor walk: the roll about its axis rests on a few
// centimetres of height), and a map brought in by it is turned by whatever the noise
// picks; the orientations fix it. With the chordal distance ~ 2 theta^2, w = 1 m^2 weighs
// a 1 deg orientation error as a 2.5 cm position error. Throws InputError for fewer
// than 1 pair.
Sim3 PoseAlignment(const Trajectory& ref, const Trajectory& est, const Association& association,
                   double orientation_weight_m2 = 1.0);

// Applies S_ref_est to every pose of `est`.
Trajectory ApplyAlignment(const Sim3& S_ref_est, const Trajectory& est);

}  // namespace mhslam::eval
