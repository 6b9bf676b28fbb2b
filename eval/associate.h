// Pairing the poses of a reference and an estimated trajectory.
//
// kNearest (evo's sync.associate_trajectories, nearest_time): every stamp of the
//   shorter trajectory is matched to the nearest stamp of the longer one within
//   t_max_diff (inclusive); the matched stamps of the longer one are then matched
//   back to the shorter one. A stamp of the longer trajectory can pair only once
//   per stamp of the shorter. Default t_max_diff 0.01 s, as evo.
// kOneToOne (TUM benchmark tools, associate.py): all pairs with |t_ref - (t_est +
//   offset)| < t_max_diff (strict), sorted by difference, taken greedily so that each
//   stamp is used at most once. Default t_max_diff 0.02 s, as the TUM tools.
// t_offset (seconds) is added to the estimate's stamps in both methods.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/trajectory.h"

namespace mhslam::eval {

enum class AssociationMethod { kNearest, kOneToOne };

struct AssociationOptions {
  AssociationMethod method = AssociationMethod::kNearest;
  // Seconds; unset means the method's default (0.01 nearest, 0.02 one-to-one).
  std::optional<double> t_max_diff;
  double t_offset = 0.0;  // seconds, added to the estimate's stamps

  double MaxDiff() const;
  void Check() const;  // throws InputError
};

struct Association {
  std::vector<size_t> ref_indices;  // ascending in the reference's time
  std::vector<size_t> est_indices;  // est_indices[k] pairs with ref_indices[k]
  size_t size() const { return ref_indices.size(); }
};

// Pairs by time; both trajectories need stamps. Throws InputError when no stamp
// matches, printing both stamp ranges with a hint on ns vs s and --t-offset.
// `ref_name` and `est_name` name the inputs in that message.
Association AssociateByTime(const Trajectory& ref, const Trajectory& est,
                            const AssociationOptions& options, const std::string& ref_name = "reference",
                            const std::string& est_name = "estimate");

// Pairs by index (KITTI, or any pair without stamps): the two must be equally long.
Association AssociateByIndex(const Trajectory& ref, const Trajectory& est,
                             const std::string& ref_name = "reference",
                             const std::string& est_name = "estimate");

// AssociateByTime when both have stamps, else AssociateByIndex.
Association Associate(const Trajectory& ref, const Trajectory& est, const AssociationOptions& options,
                      const std::string& ref_name = "reference", const std::string& est_name = "estimate");

}  // namespace mhslam::eval
