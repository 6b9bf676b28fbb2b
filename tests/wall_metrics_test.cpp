// Wall metrics close the loop on a known perturbation of the true walls.
#include "eval/wall_metrics.h"

#include "core/error.h"
#include "synth/scene_io.h"
#include "tests/testing.h"

namespace mhslam::eval {
namespace {

std::vector<WallPlane> TrueWalls(const synth::SceneGeometry& g) {
  std::vector<WallPlane> out;
  for (const synth::WallGeometry& w : g.walls) {
    if (w.open) continue;
    WallPlane p;
    p.id = w.id;
    p.normal = w.normal;
    p.d = w.d;
    p.centre = w.Point(0.5 * w.length, 0.5 * w.height);
    for (double s = 0.1; s < w.length; s += 0.25) {
      for (double z = 0.1; z < w.height; z += 0.25) p.samples.push_back(w.Point(s, z));
    }
    out.push_back(p);
  }
  return out;
}

// Rotates a wall by `angle_deg` about the vertical line through its centre, then moves
// it `offset` metres along its normal.
WallPlane Perturb(const WallPlane& w, double angle_deg, double offset) {
  WallPlane p = w;
  p.id = "est:" + w.id;
  p.normal = Eigen::AngleAxisd(angle_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()) * w.normal;
  p.centre = w.centre + offset * w.normal;
  p.d = -p.normal.dot(p.centre);
  p.samples.clear();
  return p;
}

TEST(WallMetrics, ReportsAKnownPerturbationExactly) {
  const synth::Scene scene = synth::LoadScene(std::string(MHSLAM_SOURCE_DIR) + "/scenes/corridor_small.yaml");
  const auto reference = TrueWalls(synth::BuildGeometry(scene));
  std::vector<WallPlane> estimate;
  for (const auto& w : reference) estimate.push_back(Perturb(w, 2.0, 0.04));
  estimate.push_back(Perturb(reference[0], 45.0, 1.0));  // a spurious wall: unmatched
  const WallMetrics m = MatchWalls(reference, estimate);
  ASSERT_EQ(m.matched.size(), reference.size());
  for (const WallError& e : m.matched) {
    EXPECT_EQ(e.estimate_id, "est:" + e.reference_id);
    EXPECT_NEAR(e.angle_deg, 2.0, 1e-9);
    // the tilted plane through centre + 0.04 n passes 0.04 cos(2 deg) from the centre
    EXPECT_NEAR(e.offset_m, 0.04 * std::cos(2.0 * M_PI / 180.0), 1e-12);
    EXPECT_GT(e.rms_m, 0.04);  // tilt adds to the offset away from the centre
  }
  EXPECT_NEAR(*m.recall, 1.0, 1e-12);
  EXPECT_NEAR(*m.precision, reference.size() / (reference.size() + 1.0), 1e-12);
  EXPECT_NEAR(*m.median_angle_deg, 2.0, 1e-9);
  EXPECT_NEAR(*m.max_offset_m, 0.04 * std::cos(2.0 * M_PI / 180.0), 1e-12);
  // a pure offset: the RMS equals the offset
  const WallMetrics shifted = MatchWalls(reference, {Perturb(reference[1], 0.0, 0.07)});
  ASSERT_EQ(shifted.matched.size(), 1u);
  EXPECT_NEAR(shifted.matched[0].rms_m, 0.07, 1e-9);
}

TEST(WallMetrics, NothingToMatchIsReportedAsAbsent) {
  const WallMetrics none = MatchWalls({}, {});
  EXPECT_FALSE(none.precision.has_value());
  EXPECT_FALSE(none.recall.has_value());
  EXPECT_FALSE(none.median_angle_deg.has_value());
  WallMatchOptions bad;
  bad.max_angle_deg = 0.0;
  EXPECT_THROW(MatchWalls({}, {}, bad), InputError);
}

}  // namespace
}  // namespace mhslam::eval
