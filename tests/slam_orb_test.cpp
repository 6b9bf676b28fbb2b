// ORB extraction against known image transforms: spread, determinism, and matches that
// follow a known rotation and scale; the descriptors' Hamming distance.
#include <bitset>
#include <random>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "slam/frame.h"
#include "slam/orb_extractor.h"
#include "synth/motion.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"
#include "tests/testing.h"

namespace mhslam::slam {
namespace {

cv::Mat RenderedFrame(const std::string& scene_name, double t) {
  using namespace mhslam::synth;
  const Scene scene = LoadScene(mhslam::testing::SourcePath("scenes/" + scene_name + ".yaml"));
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const Renderer renderer(scene, g);
  cv::Mat grey;
  cv::cvtColor(renderer.RenderFrame(motion, t, 0), grey, cv::COLOR_BGR2GRAY);
  return grey;
}

// Fraction of matches (cross-checked Hamming) whose keypoints agree with the known
// image transform A (2x3) within tol pixels.
double ConsistentMatches(const OrbFeatures& a, const OrbFeatures& b, const cv::Matx23d& A, double tol, size_t* count) {
  cv::BFMatcher matcher(cv::NORM_HAMMING, true);
  std::vector<cv::DMatch> matches;
  matcher.match(a.descriptors, b.descriptors, matches);
  size_t good = 0, used = 0;
  for (const cv::DMatch& m : matches) {
    if (m.distance > 50) continue;
    ++used;
    const cv::Point2f p = a.keypoints[m.queryIdx].pt;
    const cv::Point2d q(A(0, 0) * p.x + A(0, 1) * p.y + A(0, 2), A(1, 0) * p.x + A(1, 1) * p.y + A(1, 2));
    good += cv::norm(q - cv::Point2d(b.keypoints[m.trainIdx].pt)) < tol;
  }
  *count = used;
  return used ? static_cast<double>(good) / used : 0.0;
}

TEST(Orb, HammingDistanceCountsTheDifferingBits) {
  std::mt19937_64 rng(5);
  for (int n = 0; n < 2000; ++n) {
    const uint64_t x = n == 0 ? 0 : n == 1 ? ~0ULL : n == 2 ? 1ULL << 63 : rng();
    ASSERT_EQ(Popcount64(x), static_cast<int>(std::bitset<64>(x).count())) << x;
  }
  Descriptor a{}, b{};
  EXPECT_EQ(HammingDistance(a, b), 0);
  b = {~0ULL, ~0ULL, ~0ULL, ~0ULL};
  EXPECT_EQ(HammingDistance(a, b), 256);
  a = {rng(), rng(), rng(), rng()};
  b = a;
  b[1] ^= 1ULL << 7;
  b[3] ^= 0xF0ULL;
  EXPECT_EQ(HammingDistance(a, b), 5);
  EXPECT_NO_THROW(CheckCpuSupportsBuild());  // the machine the tests run on runs this build
}

TEST(Orb, BudgetSpreadAndDeterminism) {
  const cv::Mat grey = RenderedFrame("corridor_small", 2.0);
  const OrbExtractor orb;
  const OrbFeatures f = orb.Extract(grey);
  EXPECT_GE(f.keypoints.size(), 1500u);
  EXPECT_LE(f.keypoints.size(), 2000u);
  EXPECT_EQ(f.descriptors.rows, static_cast<int>(f.keypoints.size()));
  // spread: most cells of an 8 x 6 grid hold level-0 keypoints
  std::vector<int> cells(48, 0);
  std::vector<int> per_octave(8, 0);
  for (const cv::KeyPoint& k : f.keypoints) {
    ++per_octave[k.octave];
    if (k.octave == 0) ++cells[static_cast<int>(k.pt.y / grey.rows * 6) * 8 + static_cast<int>(k.pt.x / grey.cols * 8)];
  }
  const int occupied = static_cast<int>(std::count_if(cells.begin(), cells.end(), [](int c) { return c > 0; }));
  EXPECT_GE(occupied, 36) << "of 48 cells";
  for (int l = 0; l < 8; ++l) EXPECT_GT(per_octave[l], 0) << "level " << l;
  const OrbFeatures again = orb.Extract(grey);
  ASSERT_EQ(again.keypoints.size(), f.keypoints.size());
  EXPECT_EQ(cv::norm(again.descriptors, f.descriptors, cv::NORM_HAMMING), 0.0);
}

TEST(Orb, MatchesFollowAKnownRotationAndScale) {
  const cv::Mat grey = RenderedFrame("corridor_small", 2.0);
  const OrbExtractor orb;
  const OrbFeatures a = orb.Extract(grey);
  for (const auto& [angle, scale] : {std::pair<double, double>{20.0, 1.0}, {0.0, 1.3}, {-10.0, 0.85}}) {
    SCOPED_TRACE(angle);
    const cv::Point2f centre(grey.cols / 2.0f, grey.rows / 2.0f);
    const cv::Mat M = cv::getRotationMatrix2D(centre, angle, scale);
    cv::Mat warped;
    cv::warpAffine(grey, warped, M, grey.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT);
    const OrbFeatures b = orb.Extract(warped);
    size_t used = 0;
    const double ratio = ConsistentMatches(a, b, cv::Matx23d(M), 3.0, &used);
    std::printf("rotation %.0f deg, scale %.2f: %zu matches, %.0f %% consistent\n", angle, scale, used, 100 * ratio);
    EXPECT_GT(used, 200u);
    EXPECT_GT(ratio, 0.7);
  }
}

}  // namespace
}  // namespace mhslam::slam
