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
    for (const synth::MarkerGeometry& m : g.markers) {
      if (m.wall == w.id) p.markers.push_back(m.id);
    }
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
  const synth::Scene scene = synth::LoadScene(mhslam::testing::SourcePath("scenes/corridor_small.yaml"));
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

const WallPlane& Named(const std::vector<WallPlane>& walls, const std::string& id) {
  for (const WallPlane& w : walls) {
    if (w.id == id) return w;
  }
  throw std::runtime_error("no wall " + id);
}

WallPlane Holding(WallPlane w, std::vector<int> markers) {
  w.markers = std::move(markers);
  return w;
}

// corridor_small: markers 1 3 5 7 on corridor/north, 2 4 6 8 on corridor/south, 9 on
// corridor/east, 10 on office/north; the other four walls carry none.
TEST(WallMetrics, TheTruthAssociatesWallsByTheirMarkers) {
  const synth::Scene scene = synth::LoadScene(mhslam::testing::SourcePath("scenes/corridor_small.yaml"));
  const auto truth = TrueWalls(synth::BuildGeometry(scene));
  const WallPlane& north = Named(truth, "corridor/north");
  const WallPlane& south = Named(truth, "corridor/south");
  const WallPlane& east = Named(truth, "corridor/east");
  ASSERT_EQ(north.markers, (std::vector<int>{1, 3, 5, 7}));
  const std::vector<WallPlane> estimate = {
      Holding(Perturb(north, 12.0, 0.5), {1, 3, 5}),  // far off (a drifted map): still its wall, error reported
      Holding(Perturb(north, 0.5, 0.01), {7}),        // the same true wall again: a split
      Holding(Perturb(south, 1.0, 0.02), {2, 4}),
      Holding(Perturb(east, 1.0, 0.02), {6, 9}),      // markers of two true walls: mixed
      Holding(Perturb(east, 1.0, 0.02), {42}),        // no labelled marker: unlabelled
  };
  const std::vector<int> mapped = {1, 2, 3, 4, 5, 6, 7, 9, 42};  // 8 and 10 not mapped
  const WallMetrics m = AssociateWallsByMarkers(truth, estimate, mapped);
  EXPECT_TRUE(m.by_markers);
  EXPECT_EQ(m.reference_walls, 4u);  // the labelled walls only
  EXPECT_EQ(m.reached_walls, 3u);    // office/north's only marker was not mapped
  EXPECT_EQ(m.estimated_walls, 5u);
  EXPECT_EQ(m.split_walls, 1u);
  EXPECT_EQ(m.mixed_walls, 1u);
  EXPECT_EQ(m.unlabelled_walls, 1u);
  ASSERT_EQ(m.matched.size(), 2u);
  EXPECT_EQ(m.matched[0].reference_id, "corridor/south");  // in the truth's order
  EXPECT_EQ(m.matched[1].reference_id, "corridor/north");
  EXPECT_EQ(m.matched[1].estimate_id, "est:corridor/north");
  EXPECT_NEAR(m.matched[1].angle_deg, 12.0, 1e-9);  // the one with most of its markers, however far
  EXPECT_NEAR(m.matched[1].offset_m, 0.5 * std::cos(12.0 * M_PI / 180.0), 1e-12);
  EXPECT_NEAR(*m.precision, 2.0 / 5.0, 1e-12);
  EXPECT_NEAR(*m.recall, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(*m.recall_labelled, 2.0 / 4.0, 1e-12);
  EXPECT_NEAR(*m.median_angle_deg, 6.5, 1e-9);
  // nothing mapped: no recall to give
  const WallMetrics empty = AssociateWallsByMarkers(truth, {}, {});
  EXPECT_FALSE(empty.recall.has_value());
  EXPECT_NEAR(*empty.recall_labelled, 0.0, 1e-12);
  EXPECT_FALSE(empty.precision.has_value());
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
