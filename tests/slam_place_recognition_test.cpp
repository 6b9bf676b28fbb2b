// Place recognition (bag of binary words): the score's properties, deterministic
// training, and, closed on rendered truth, that a place walked through again in the same
// direction finds its first visit among views of the whole walk.
#include <random>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "slam/frontend.h"
#include "slam/place_recognition.h"
#include "synth/motion.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"
#include "tests/testing.h"
#include "tests/testing_synth.h"

namespace mhslam::slam {
namespace {

std::vector<std::vector<Descriptor>> RandomImages(int images, int per_image, uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<std::vector<Descriptor>> out(static_cast<size_t>(images));
  for (auto& im : out) {
    for (int i = 0; i < per_image; ++i) im.push_back({rng(), rng(), rng(), rng()});
  }
  return out;
}

std::vector<const std::vector<Descriptor>*> Pointers(const std::vector<std::vector<Descriptor>>& images) {
  std::vector<const std::vector<Descriptor>*> p;
  for (const auto& im : images) p.push_back(&im);
  return p;
}

TEST(PlaceRecognition, ScoreIsOneForTheSameWordsAndZeroForNoneInCommon) {
  const BowVector a{{1, 0.5}, {4, 0.25}, {9, 0.25}};
  const BowVector b{{2, 0.5}, {5, 0.5}};
  const BowVector c{{1, 0.25}, {4, 0.25}, {7, 0.5}};
  EXPECT_NEAR(Vocabulary::Score(a, a), 1.0, 1e-12);
  EXPECT_NEAR(Vocabulary::Score(a, b), 0.0, 1e-12);
  // 1 - |a - c|_1 / 2 = 1 - (0.25 + 0 + 0.5 + 0.25) / 2
  EXPECT_NEAR(Vocabulary::Score(a, c), 0.5, 1e-12);
  EXPECT_NEAR(Vocabulary::Score(c, a), Vocabulary::Score(a, c), 1e-15);
}

TEST(PlaceRecognition, TrainingIsDeterministicAndVectorsAreNormalised) {
  const auto images = RandomImages(20, 500, 7);
  VocabularyOptions o;
  o.depth = 3;
  const Vocabulary v1 = Vocabulary::Train(Pointers(images), o);
  const Vocabulary v2 = Vocabulary::Train(Pointers(images), o);
  ASSERT_FALSE(v1.empty());
  EXPECT_EQ(v1.words(), v2.words());
  EXPECT_GT(v1.words(), 500);  // 10^3 possible; random descriptors fill most of them
  for (const auto& im : images) {
    for (const Descriptor& d : im) ASSERT_EQ(v1.Word(d), v2.Word(d));
  }
  // A word's node at each level is the one the descent passes through.
  EXPECT_EQ(v1.depth(), 3);
  for (const Descriptor& d : images[5]) {
    ASSERT_EQ(v1.NodeAt(d, 0), 0);
    ASSERT_EQ(v1.NodeAt(d, v1.depth()), v1.NodeAt(d, v1.depth() + 1));
  }
  const BowVector bow = v1.Transform(images[3]);
  double sum = 0.0;
  for (size_t i = 0; i < bow.size(); ++i) {
    sum += bow[i].second;
    if (i > 0) {
      EXPECT_LT(bow[i - 1].first, bow[i].first);
    }
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  // An image scores highest against itself among the training images.
  KeyFrameDatabase db;
  for (size_t i = 0; i < images.size(); ++i) db.Add(static_cast<int>(i), v1.Transform(images[i]));
  const auto hits = db.Query(bow, 0.0, [](int) { return false; });
  ASSERT_FALSE(hits.empty());
  EXPECT_EQ(hits.front().second, 3);
  EXPECT_NEAR(hits.front().first, 1.0, 1e-12);
  db.Remove(3);
  for (const auto& [score, k] : db.Query(bow, 0.0, [](int) { return false; })) EXPECT_NE(k, 3);
  EXPECT_THROW(Vocabulary::Train(Pointers(images), VocabularyOptions{1, 3, 8, 100, 1}), InputError);
}

// The revisit corridor (tests/testing_synth.h): the second eastward walk's views must
// find the first's at the same place (the westward views of the same walls, and the
// rest of the walk, are in the database too).
TEST(PlaceRecognition, ASecondWalkFindsTheFirstAtTheSamePlace) {
  using namespace mhslam::synth;
  const Scene scene = ParseScene(testing::kRevisitCorridorScene, "revisit_corridor");
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const Renderer renderer(scene, g);
  CameraCalibration calib;
  const Frontend frontend(calib, OrbOptions{}, MarkerDetectorOptions{}, false);
  struct View {
    double t;
    Eigen::Vector3d position, forward;
    std::vector<Descriptor> descriptors;
  };
  std::vector<View> views;
  for (double t = 0.0; t < motion.duration(); t += 0.5) {
    cv::Mat grey;
    cv::cvtColor(renderer.RenderFrame(motion, t, 0), grey, cv::COLOR_BGR2GRAY);
    const Pose3 T = motion.T_w_c(t);
    views.push_back({t, T.translation(), T.linear().col(2), frontend.Process(grey).descriptors});
  }
  // The second eastward walk: after the last turn, facing east.
  size_t second = views.size();
  while (second > 0 && views[second - 1].forward.x() > 0.9) --second;
  ASSERT_LT(second + 6, views.size());
  std::vector<const std::vector<Descriptor>*> training;
  for (size_t i = 0; i < second; ++i) training.push_back(&views[i].descriptors);
  const Vocabulary vocabulary = Vocabulary::Train(training);
  KeyFrameDatabase db;
  for (size_t i = 0; i < second; ++i) db.Add(static_cast<int>(i), vocabulary.Transform(views[i].descriptors));
  int found = 0, queries = 0;
  for (size_t q = second; q < views.size(); ++q) {
    const auto hits = db.Query(vocabulary.Transform(views[q].descriptors), 0.0, [](int) { return false; });
    ASSERT_FALSE(hits.empty());
    const View& best = views[static_cast<size_t>(hits.front().second)];
    ++queries;
    const bool same_place = (best.position - views[q].position).norm() < 0.75 && best.forward.dot(views[q].forward) > 0.9;
    found += same_place ? 1 : 0;
    RecordProperty("query_" + std::to_string(q), std::to_string(hits.front().first));
  }
  RecordProperty("found", std::to_string(found) + " of " + std::to_string(queries));
  EXPECT_GE(found, 0.8 * queries) << found << " of " << queries;
}

}  // namespace
}  // namespace mhslam::slam
