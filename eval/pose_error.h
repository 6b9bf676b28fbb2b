// Absolute and relative pose errors (ATE/APE and RPE), as evo defines them
// (evo.core.metrics, Grupp 2017), so mhslam's figures match evo's to rounding.
//
// APE (Kümmerle et al. 2009): for associated, aligned pairs, E_i = P_i^-1 Q_i with
//   P the estimate and Q the reference; the error of a pair is given by the relation.
// RPE (Sturm et al., IROS 2012, the TUM RGB-D benchmark): for index pairs (i, j),
//   E_ij = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j). The pairs come from the estimate's poses:
//   every `delta` frames; every `delta` metres of travelled path; every `delta`
//   degrees/radians of accumulated rotation; or every `delta` seconds (an mhslam
//   extension; evo has no time unit). --all-pairs takes every start pose.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/pose.h"
#include "core/trajectory.h"
#include "eval/align.h"
#include "eval/associate.h"
#include "eval/statistics.h"

namespace mhslam::eval {

enum class PoseRelation {
  kTranslationPart,   // |t(E)|, metres                        (evo trans_part)
  kRotationAngleDeg,  // angle of R(E), degrees                 (evo angle_deg)
  kRotationAngleRad,  // angle of R(E), radians                 (evo angle_rad)
  kRotationPart,      // |R(E) - I|_F, dimensionless (chordal)  (evo rot_part)
  kFullTransformation,  // |E - I_4|_F, dimensionless           (evo full)
};

// "trans_part", "angle_deg", "angle_rad", "rot_part", "full"
std::optional<PoseRelation> ParsePoseRelation(const std::string& name);
const char* PoseRelationName(PoseRelation relation);
// evo's wording, e.g. "translation part", and the unit ("m", "deg", "rad", "").
const char* PoseRelationDescription(PoseRelation relation);
const char* PoseRelationUnit(PoseRelation relation);

// The error of one relative/absolute error pose E.
double PoseErrorValue(const Pose3& E, PoseRelation relation);

struct AteOptions {
  AssociationOptions association;
  AlignmentMode alignment = AlignmentMode::kSE3;
  long n_to_align = -1;  // the first N pairs estimate the alignment; <= 0: all
  PoseRelation relation = PoseRelation::kTranslationPart;
  // Fill AteResult::ref and ::est_aligned (for saving and plotting); off, the
  // translation ATE touches positions only and copies no trajectory.
  bool keep_trajectories = true;
};

struct AteResult {
  Association association;
  Sim3 alignment;          // S_ref_est applied to the estimate
  Trajectory ref;          // associated reference poses (if keep_trajectories)
  Trajectory est_aligned;  // associated, aligned estimate, pair k at index k (if keep_trajectories)
  std::vector<double> errors;  // per pair, in the relation's unit
  ErrorStatistics stats;
};

// Associates (by time, or by index without stamps), aligns and computes errors.
// Throws InputError on unmatched stamps, too few pairs or degenerate alignment.
AteResult ComputeAte(const Trajectory& ref, const Trajectory& est, const AteOptions& options,
                     const std::string& ref_name = "reference", const std::string& est_name = "estimate");

// Two estimates of one sequence on the same footing: the ATE of each over the poses
// both have (a's and b's stamps paired by options.association), each aligned to the
// reference on its own over those poses. An RMSE over different frames (one run lost
// where the other tracked) is no comparison of the two. Throws InputError when the
// two share no pose, or too few to align.
struct CommonAte {
  AteResult a, b;
  size_t common = 0;  // poses both estimates have
};
CommonAte ComputeAteOverCommonPoses(const Trajectory& ref, const Trajectory& a, const Trajectory& b,
                                    const AteOptions& options, const std::string& ref_name = "reference",
                                    const std::string& a_name = "estimate a", const std::string& b_name = "estimate b");

enum class DeltaUnit { kFrames, kMeters, kSeconds, kDegrees, kRadians };
// "f", "m", "s", "d", "r" (also the words frames, meters, seconds, degrees, radians)
std::optional<DeltaUnit> ParseDeltaUnit(const std::string& name);
const char* DeltaUnitName(DeltaUnit unit);

struct RpeOptions {
  AssociationOptions association;
  AlignmentMode alignment = AlignmentMode::kNone;  // evo_rpe's default
  long n_to_align = -1;
  double delta = 1.0;
  DeltaUnit delta_unit = DeltaUnit::kFrames;
  double rel_delta_tol = 0.1;  // tolerance of --all-pairs matching, relative to delta
  bool all_pairs = false;
  void Check() const;  // throws InputError
};

// Index pairs (i, j) for RPE from the estimate's poses (and stamps, for seconds).
std::vector<std::pair<size_t, size_t>> RpePairs(const Trajectory& est, const RpeOptions& options);

struct RpeResult {
  Association association;
  Sim3 alignment;
  std::vector<std::pair<size_t, size_t>> pairs;  // indices into the associated trajectories
  std::vector<double> translation_errors;        // metres
  std::vector<double> rotation_errors_deg;       // degrees
  ErrorStatistics translation;
  ErrorStatistics rotation_deg;
};

RpeResult ComputeRpe(const Trajectory& ref, const Trajectory& est, const RpeOptions& options,
                     const std::string& ref_name = "reference", const std::string& est_name = "estimate");

// Scale drift of a monocular map: for each associated pose i, the first later one j at
// least `delta_m` farther along the reference's path (and at least delta_m / 2 from it:
// a turn on the spot has no displacement to measure), the ratio of the estimate's
// displacement from i to j to the reference's. A ratio of lengths, so no alignment: 1
// everywhere for a map of the right scale; a map whose scale collapsed at a turn shows
// where (the stamps) and by how much. Throws InputError on unmatched stamps or no pair.
struct ScaleDriftResult {
  Association association;
  std::vector<std::pair<size_t, size_t>> pairs;  // indices into the associated trajectories
  std::vector<double> ratios;                    // estimate / reference displacement
  std::vector<double> stamps;                    // the reference's stamp of each pair's first pose
  ErrorStatistics stats;                         // of the ratios
  double p5 = 1.0, p95 = 1.0;                    // their 5th and 95th percentiles
  size_t worst = 0;                              // the pair of the largest |log ratio|
};
ScaleDriftResult ComputeScaleDrift(const Trajectory& ref, const Trajectory& est, double delta_m,
                                   const AssociationOptions& association, const std::string& ref_name = "reference",
                                   const std::string& est_name = "estimate");

}  // namespace mhslam::eval
