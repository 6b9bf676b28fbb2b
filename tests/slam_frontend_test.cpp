// The SLAM's input and marker front end: real photos with published corners, rendered
// frames with exact marker poses, and the sequence folder reader.
#include <cmath>
#include <filesystem>
#include <map>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "slam/marker_detector.h"
#include "slam/orb_extractor.h"
#include "slam/room_dictionary.h"
#include "slam/sequence.h"
#include "slam/system.h"
#include "slam/undistort.h"
#include "synth/motion.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"
#include "tests/testing_synth.h"

namespace mhslam::slam {
namespace {

using ::testing::HasSubstr;

// ../shared/testdata/README.md: the upstream test's calibration and asserted corners,
// which are OpenCV's CORNER_REFINE_SUBPIX corners. cornerSubPix alone (the default)
// reproduces them; the side fits move them outwards by 0.35-1.1 px (mean 0.7 px). On these
// sharp photos with their sharpened edges there is no truth to tell which is right; on
// rendered frames, where there is, the side fits are (CornersOnRenderedFramesAreUnbiased).
TEST(MarkerFrontEnd, RealPhotosReproduceThePublishedCorners) {
  if (!testing::RequireTestdata("images/tag_01_d7_14cm.png")) return;
  CameraCalibration k;
  k.image_width = 1280;
  k.image_height = 960;
  k.fx = 1006.126285753055;
  k.fy = 1004.015433012594;
  k.cx = 655.8639244150409;
  k.cy = 490.6140221242933;
  k.distortion = {0.1349735087283542, -0.2335869827451621, 0.0006697030315075139, 0.004846737465872353, 0};
  struct Expected {
    const char* file;
    int id;
    double c[8];
  } expected[] = {
      {"tag_01_d7_14cm.png", 1, {569.89917, 201.55890, 777.42560, 206.85025, 767.95856, 415.37830, 565.75311, 409.24496}},
      {"tag_245-246_d7_14cm.png", 245, {307.68246, 157.38346, 545.10131, 167.04420, 540.11614, 403.27578, 305.64746, 395.01422}},
      {"tag_245-246_d7_14cm.png", 246, {671.51892, 173.46070, 900.29650, 178.44973, 895.06933, 407.39855, 666.39910, 403.12911}},
  };
  for (const bool edges : {false, true}) {
    MarkerDetectorOptions o;
    o.dictionary = "DICT_5X5_1000";
    o.marker_size = 0.14;
    o.edge_refinement = edges;
    const MarkerDetector detector(o, k);
    const double bound = edges ? 1.3 : 0.5;
    double worst = 0.0;
    for (const Expected& e : expected) {
      const cv::Mat grey = cv::imread(testing::TestdataPath(std::string("images/") + e.file), cv::IMREAD_GRAYSCALE);
      ASSERT_FALSE(grey.empty()) << e.file;
      const auto found = detector.Detect(grey);
      const auto it = std::find_if(found.begin(), found.end(), [&](const MarkerObservation& m) { return m.id == e.id; });
      ASSERT_NE(it, found.end()) << e.file << " id " << e.id;
      Eigen::Vector2d centre = Eigen::Vector2d::Zero();
      for (int c = 0; c < 4; ++c) centre += 0.25 * Eigen::Vector2d(e.c[2 * c], e.c[2 * c + 1]);
      for (int c = 0; c < 4; ++c) {
        const Eigen::Vector2d published(e.c[2 * c], e.c[2 * c + 1]);
        const Eigen::Vector2d d = it->corners_px[c] - published;
        worst = std::max(worst, d.norm());
        EXPECT_LT(d.norm(), bound) << e.file << " id " << e.id << " corner " << c << (edges ? " (side fits)" : "");
        // the side fits differ by moving the corner outwards, not sideways
        if (edges) {
          EXPECT_GT(d.dot((published - centre).normalized()), 0.7 * d.norm()) << e.file << " corner " << c;
        }
      }
      // 14 cm at well under a metre: a sane pose in front of the camera
      EXPECT_GT(it->T_c_m[0].translation().z(), 0.2);
      EXPECT_LT(it->T_c_m[0].translation().z(), 1.5);
    }
    std::printf("%s: worst corner difference to the published ones %.3f px\n",
                edges ? "side fits" : "cornerSubPix alone", worst);
  }
}

// With the sensor's noise but without motion blur and rolling shutter (whose skew of
// a moving robot's markers the SLAM resolves over views, not a single frame).
TEST(MarkerFrontEnd, IppePosesOnRenderedFramesMatchTheTruth) {
  using namespace mhslam::synth;
  Scene scene = LoadScene(mhslam::testing::SourcePath("scenes/marker_wall_small.yaml"));
  scene.sensor.motion_blur = false;
  scene.sensor.rolling_shutter = false;
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const Renderer renderer(scene, g);
  MarkerDetectorOptions o;
  const MarkerDetector detector(o, scene.camera.calibration);
  int checked = 0, unambiguous = 0, unambiguous_right = 0, resolvable = 0;
  double worst_t = 0.0;
  for (int f = 0; f < 60; ++f) {
    const double t = motion.duration() * f / 60.0;
    cv::Mat grey;
    cv::cvtColor(renderer.RenderFrame(motion, t, f), grey, cv::COLOR_BGR2GRAY);
    const Pose3 T_c_w = motion.T_w_c(t).inverse();
    for (const MarkerObservation& m : detector.Detect(grey)) {
      const auto truth = std::find_if(g.markers.begin(), g.markers.end(), [&](const MarkerGeometry& x) { return x.id == m.id; });
      ASSERT_NE(truth, g.markers.end());
      const Pose3 T_c_m = T_c_w * truth->T_w_m;
      if (T_c_m.translation().norm() > 1.6 || m.side_px < 60) continue;
      ++checked;
      const double t_err = (m.T_c_m[0].translation() - T_c_m.translation()).norm();
      worst_t = std::max(worst_t, t_err);
      EXPECT_LT(t_err, 0.03 * T_c_m.translation().norm()) << "marker " << m.id << " frame " << f;
      double best_angle = 1e9;
      for (const Pose3& s : m.T_c_m) best_angle = std::min(best_angle, RotationAngle(s.linear().transpose() * T_c_m.linear()));
      resolvable += best_angle * 180.0 / M_PI < 3.0;

      if (detector.Unambiguous(m)) {
        ++unambiguous;
        unambiguous_right += RotationAngle(m.T_c_m[0].linear().transpose() * T_c_m.linear()) * 180.0 / M_PI < 3.0;
      }
    }
  }
  std::printf("%d marker views: worst translation error %.3f m, %d unambiguous (%d right), %d with a right solution\n",
              checked, worst_t, unambiguous, unambiguous_right, resolvable);
  ASSERT_GT(checked, 30);
  EXPECT_EQ(resolvable, checked);          // one of the two IPPE solutions is the truth
  EXPECT_EQ(unambiguous_right, unambiguous);  // the trusted ones are right
  EXPECT_GT(unambiguous, 0);
}

// Marker corners against their true projections on rendered frames of seq01 (two a
// second over its first minute: markers 12-90 px a side, head-on and at grazing angles)
// with the default sensor model (noise, vignetting, the 2.2 tone curve) but without
// motion blur and rolling shutter: medians over the marker views of the corners' offset
// along the outward diagonal and of the relative error of the sides, and the corners'
// RMS error.
struct CornerErrors {
  double radial_px = 0.0, side_rel = 0.0, rms_px = 0.0;
  int views = 0;
};

class RenderedCorners {
 public:
  explicit RenderedCorners(const std::array<double, 5>& distortion = {}) {
    using namespace mhslam::synth;
    Scene scene = LoadScene(mhslam::testing::SourcePath("scenes/seq01.yaml"));
    scene.camera.calibration.distortion = distortion;
    scene.sensor.motion_blur = false;
    scene.sensor.rolling_shutter = false;
    calibration_ = scene.camera.calibration;
    const SceneGeometry g = BuildGeometry(scene);
    const Motion motion(scene.trajectory);
    const Renderer renderer(scene, g);
    for (const MarkerGeometry& m : g.markers) corners_w_[m.id] = m.corners_w;
    for (int f = 0; f < 120; ++f) {
      const double t = 0.5 * f;
      cv::Mat grey;
      cv::cvtColor(renderer.RenderFrame(motion, t, f), grey, cv::COLOR_BGR2GRAY);
      frames_.push_back({grey, motion.T_w_c(t).inverse()});
    }
  }

  CornerErrors Measure(const MarkerDetectorOptions& o) const {
    const CameraCalibration& k = calibration_;
    const MarkerDetector detector(o, k);
    std::vector<double> radial, side;
    double sse = 0.0;
    int corners = 0;
    for (const auto& [grey, T_c_w] : frames_) {
      for (const MarkerObservation& m : detector.Detect(grey)) {
        std::vector<cv::Point3d> in;
        for (const Eigen::Vector3d& c : corners_w_.at(m.id)) {
          const Eigen::Vector3d p = T_c_w * c;
          in.emplace_back(p.x(), p.y(), p.z());
        }
        std::vector<cv::Point2d> projected;
        cv::projectPoints(in, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Matx33d(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1),
                          std::vector<double>(k.distortion.begin(), k.distortion.end()), projected);
        std::array<Eigen::Vector2d, 4> px;
        for (int i = 0; i < 4; ++i) px[i] = {projected[static_cast<size_t>(i)].x, projected[static_cast<size_t>(i)].y};
        const Eigen::Vector2d centre = 0.25 * (px[0] + px[1] + px[2] + px[3]);
        double r = 0.0, s_true = 0.0, s_found = 0.0;
        for (int i = 0; i < 4; ++i) {
          const Eigen::Vector2d e = m.corners_px[i] - px[i];
          r += 0.25 * e.dot((px[i] - centre).normalized());
          sse += e.squaredNorm();
          ++corners;
          s_true += (px[(i + 1) % 4] - px[i]).norm();
          s_found += (m.corners_px[(i + 1) % 4] - m.corners_px[i]).norm();
        }
        radial.push_back(r);
        side.push_back(s_found / s_true - 1.0);
      }
    }
    CornerErrors out;
    out.views = static_cast<int>(radial.size());
    if (radial.empty()) return out;
    const auto median = [](std::vector<double> v) {
      std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
      return v[v.size() / 2];
    };
    out.radial_px = median(radial);
    out.side_rel = median(side);
    out.rms_px = std::sqrt(sse / corners);
    return out;
  }

 private:
  CameraCalibration calibration_;
  std::map<int, std::array<Eigen::Vector3d, 4>> corners_w_;
  std::vector<std::pair<cv::Mat, Pose3>> frames_;
};

// cornerSubPix finds the corners of the black border 0.4 px inside the true ones: the
// tone curve brightens the blurred edge (half of it), and on a blurred convex corner
// the gradients pull its estimate inwards (the rest). The markers look 2 % smaller,
// hence 2 % farther: the map's metric scale off by as much. Fitting the sides where
// the linear intensity is halfway between black and white removes both.
TEST(MarkerFrontEnd, CornersOnRenderedFramesAreUnbiased) {
  const RenderedCorners frames;
  MarkerDetectorOptions o;
  o.edge_refinement = true;
  const CornerErrors edges = frames.Measure(o);
  o.edge_refinement = false;
  const CornerErrors subpix = frames.Measure(o);
  std::printf("%d marker views: side fits radial %+.3f px, side %+.2f %%, RMS %.3f px; cornerSubPix alone %+.3f px, "
              "%+.2f %%, RMS %.3f px\n",
              edges.views, edges.radial_px, 100.0 * edges.side_rel, edges.rms_px, subpix.radial_px,
              100.0 * subpix.side_rel, subpix.rms_px);
  ASSERT_GT(edges.views, 40);
  EXPECT_LT(std::abs(edges.radial_px), 0.08);
  EXPECT_LT(std::abs(edges.side_rel), 0.005);
  EXPECT_LT(edges.rms_px, 0.3);
  EXPECT_LT(subpix.radial_px, -0.2);  // what the side fits correct
}

// The same through a lens with strong radial distortion: the sides are fitted straight in
// the undistorted image.
TEST(MarkerFrontEnd, CornersThroughLensDistortionAreUnbiased) {
  const RenderedCorners frames({-0.25, 0.08, 0.0, 0.0, 0.0});
  MarkerDetectorOptions o;
  o.edge_refinement = true;
  const CornerErrors edges = frames.Measure(o);
  std::printf("%d marker views: side fits radial %+.3f px, side %+.2f %%, RMS %.3f px\n", edges.views,
              edges.radial_px, 100.0 * edges.side_rel, edges.rms_px);
  ASSERT_GT(edges.views, 40);
  EXPECT_LT(std::abs(edges.radial_px), 0.08);
  EXPECT_LT(std::abs(edges.side_rel), 0.005);
  EXPECT_LT(edges.rms_px, 0.3);
}

// A wall of one texture family filling the view at 1.2 m, rendered at 1 sample a pixel
// with this sensor-noise seed, in grey.
cv::Mat RenderWall(const std::string& family, uint32_t seed) {
  using namespace mhslam::synth;
  Scene scene = ParseScene(std::string(R"(name: wall
materials:
  - {name: m, family: )") + family + R"(, color: [0.62, 0.50, 0.40], tile_m: 1.5, seed: 7}
spaces:
  - {id: room, min: [0, 0], max: [6, 3], height: 2.7, materials: {walls: m}}
trajectory:
  heading: hold
  hold_heading_deg: 90
  mount_height: 1.2
  mount_forward: 0.0
  trot_amplitude: 0
  waypoints:
    - [3.0, 1.8]
)", "wall.yaml");
  scene.render.spp = 1;
  scene.render.seed = seed;
  const SceneGeometry g = BuildGeometry(scene);
  const Motion motion(scene.trajectory);
  const Renderer renderer(scene, g);
  cv::Mat grey;
  cv::cvtColor(renderer.RenderFrame(motion, 0.0, 0), grey, cv::COLOR_BGR2GRAY);
  return grey;
}

// The texture families as the front end sees them: a wall of each filling the view at
// 1.2 m (1 sample a pixel, the default sensor model), ORB keypoints counted. Plaster,
// wood grain and smooth noise are the feature-poor end (a seq04 room in wood grain, seq05's
// noise wall seen close: tracking lost); wood panelling (joints, knots) and speckled stone
// (hard-edged grains) are their trackable counterparts.
TEST(OrbFrontEnd, TextureFamiliesRangeFromRichToFeaturePoor) {
  const OrbExtractor orb;
  std::map<std::string, size_t> count;
  for (const char* family : {"plaster", "wood", "noise", "posters", "brick", "panelling", "speckle"}) {
    SCOPED_TRACE(family);
    count[family] = orb.Extract(RenderWall(family, 1)).keypoints.size();
  }
  for (const auto& [family, n] : count) std::printf("%-9s %4zu ORB keypoints\n", family.c_str(), n);
  for (const char* poor : {"plaster", "wood", "noise"}) EXPECT_LT(count[poor], 300u) << poor;
  EXPECT_GT(count["brick"], 1000u);
  EXPECT_GT(count["panelling"], 1000u);
  EXPECT_GT(count["speckle"], 1000u);
  EXPECT_GT(count["panelling"], 5 * count["wood"]);
  EXPECT_GT(count["speckle"], 5 * count["noise"]);
}

// How many of a frame's ORB keypoints come back when only the sensor noise changes: the
// same wall rendered at 1 sample a pixel with two noise seeds, a keypoint counted as
// found again where the other frame has one within 2 px (times its level's scale), at
// a level one apart at most and with a descriptor within tracking's match threshold
// (SlamOptions::match_threshold) - what tracking needs of a keypoint to match its map
// point in the next frame. Noise decides which of a cell's FAST corners are kept and
// where, so on these walls only 40-63 % come back (measured when written: posters 0.63
// of 177 keypoints, brick 0.58 of 2000, panelling 0.49 of 1656, speckle 0.40 of 2000;
// on room_small's frames 42 %, the finest level 31 %, the coarsest 65 %); the frame
// with itself gives all of them.
TEST(OrbFrontEnd, KeypointsComeBackUnderAnotherSensorNoiseSeed) {
  const OrbExtractor orb;
  const int match_threshold = SlamOptions().match_threshold;
  const auto found_again = [&](const OrbFeatures& a, const OrbFeatures& b) {
    int found = 0;
    for (size_t i = 0; i < a.keypoints.size(); ++i) {
      const cv::KeyPoint& k = a.keypoints[i];
      const double radius = 2.0 * std::pow(orb.options().scale, k.octave);
      for (size_t j = 0; j < b.keypoints.size(); ++j) {
        const cv::KeyPoint& q = b.keypoints[j];
        if (std::abs(q.octave - k.octave) > 1 || cv::norm(k.pt - q.pt) > radius) continue;
        if (cv::norm(a.descriptors.row(static_cast<int>(i)), b.descriptors.row(static_cast<int>(j)), cv::NORM_HAMMING) <= match_threshold) {
          ++found;
          break;
        }
      }
    }
    return static_cast<double>(found) / static_cast<double>(std::max<size_t>(1, a.keypoints.size()));
  };
  for (const char* family : {"posters", "brick", "panelling", "speckle"}) {
    SCOPED_TRACE(family);
    const OrbFeatures a = orb.Extract(RenderWall(family, 1)), b = orb.Extract(RenderWall(family, 2));
    ASSERT_GT(a.keypoints.size(), 150u);
    EXPECT_DOUBLE_EQ(found_again(a, a), 1.0);
    const double share = found_again(a, b);
    std::printf("%-9s %4zu keypoints, %.2f found again under another noise seed\n", family, a.keypoints.size(), share);
    EXPECT_GT(share, 0.30);
    EXPECT_LT(share, 0.90);  // the finest levels are noise-bound (a change that fixes that should say so here)
  }
}

TEST(Sequence, ReadsARenderedFolderLikeACamera) {
  testing::TempDir tmp;
  const std::string out = testing::RenderSmallSequence(tmp, 3);
  const Sequence seq(out);
  EXPECT_EQ(seq.size(), 3u);
  EXPECT_EQ(seq.calibration().image_width, 640);
  ASSERT_TRUE(seq.rooms().has_value());
  EXPECT_EQ(seq.rooms()->dictionary, "DICT_APRILTAG_36h11");
  ASSERT_EQ(seq.rooms()->rooms.size(), 1u);
  EXPECT_EQ(seq.rooms()->rooms[0].kind, RoomKind::kRoom);
  EXPECT_EQ(seq.rooms()->rooms[0].markers.size(), 10u);
  const auto grey = seq.LoadGrey(1);
  ASSERT_TRUE(grey.has_value());
  EXPECT_EQ(grey->type(), CV_8UC1);

  // a missing frame is skipped with a warning, not an error
  std::filesystem::remove(out + "/images/000002.png");
  std::string warning;
  EXPECT_FALSE(seq.LoadGrey(2, &warning).has_value());
  EXPECT_THAT(warning, HasSubstr("000002.png"));
  // malformed lists and dictionaries name the file and line
  WriteFileAtomic(out + "/images.txt", "1.0 images/000000.png\nabc images/000001.png\n");
  try {
    Sequence bad(out);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("images.txt:2"));
  }
  WriteFileAtomic(out + "/images.txt", "2.0 images/000000.png\n1.0 images/000001.png\n");
  EXPECT_THROW(Sequence{out}, InputError);
  WriteFileAtomic(out + "/images.txt", "1.0 images/000000.png\n");
  WriteFileAtomic(out + "/rooms.yaml", "dictionary: DICT_NOPE\n");
  EXPECT_THROW(Sequence{out}, InputError);
  WriteFileAtomic(out + "/rooms.yaml", "marker_size: -1\n");
  EXPECT_THROW(Sequence{out}, InputError);
  EXPECT_THROW(Sequence{tmp.File("nowhere")}, InputError);
}


// Both distortion models: pixels distorted by OpenCV's forward model come back to the
// pinhole pixels they were made from.
TEST(Undistort, BothModelsInvertTheirForwardModelAndBack) {
  CameraCalibration k;
  std::vector<cv::Point3f> rays;
  for (float x = -0.5f; x <= 0.5f; x += 0.25f) {
    for (float y = -0.35f; y <= 0.35f; y += 0.175f) rays.emplace_back(x, y, 1.0f);
  }
  const cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  for (const DistortionModel model : {DistortionModel::kRadialTangential, DistortionModel::kEquidistant}) {
    k.distortion_model = model;
    std::vector<cv::Point2f> distorted;
    if (model == DistortionModel::kEquidistant) {
      k.distortion = {0.08, -0.02, 0.004, -0.001, 0.0};
      const std::vector<double> D(k.distortion.begin(), k.distortion.begin() + 4);
      cv::fisheye::projectPoints(rays, distorted, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D);
    } else {
      k.distortion = {-0.12, 0.05, 0.001, -0.0015, 0.01};
      const std::vector<double> D(k.distortion.begin(), k.distortion.end());
      cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, distorted);
    }
    std::vector<cv::Point2f> out, back;
    const PixelUndistorter undistort(k);
    undistort.Apply(distorted, &out);
    undistort.Distort(out, &back);  // and back again
    ASSERT_EQ(out.size(), rays.size());
    ASSERT_EQ(back.size(), rays.size());
    double moved = 0.0;
    for (size_t i = 0; i < rays.size(); ++i) {
      const cv::Point2f pinhole(static_cast<float>(k.fx * rays[i].x + k.cx), static_cast<float>(k.fy * rays[i].y + k.cy));
      EXPECT_LT(cv::norm(out[i] - pinhole), 0.02) << DistortionModelName(model) << " " << i;
      EXPECT_LT(cv::norm(back[i] - distorted[i]), 0.02) << DistortionModelName(model) << " " << i;
      moved = std::max(moved, cv::norm(distorted[i] - pinhole));
    }
    EXPECT_GT(moved, 5.0) << "the distortion must matter for the test to mean something";
  }
}


// The JSON form real users keep (vS-Graphs' ULMS building): rooms by name, marker
// pairs, door markers.
TEST(RoomDictionary, ReadsTheJsonFormOfARealBuilding) {
  if (!testing::RequireTestdata("rooms/ulms_seq04_jfk_e04_cor.json")) return;
  const RoomDictionary d = ReadRoomDictionary(testing::TestdataPath("rooms/ulms_seq04_jfk_e04_cor.json"));
  ASSERT_EQ(d.rooms.size(), 2u);
  EXPECT_EQ(d.rooms[0].name, "ARG Corr.");
  EXPECT_EQ(d.rooms[0].id, 1);
  EXPECT_EQ(d.rooms[0].kind, RoomKind::kCorridor);
  EXPECT_EQ(d.rooms[0].markers, (std::vector<int>{15, 17, 12, 13, 40, 36}));
  EXPECT_EQ(d.rooms[1].markers, (std::vector<int>{3, 10, 4, 5}));
  EXPECT_TRUE(d.IsDoorMarker(0));
  EXPECT_TRUE(d.IsDoorMarker(41));
  EXPECT_FALSE(d.IsDoorMarker(15));
  EXPECT_EQ(d.dictionary, "DICT_APRILTAG_36h11");  // not in the form: the default
  // broken JSON names the file and the line
  try {
    ParseRoomDictionary("{\n  \"rooms\": [\n    {\"name\": \"A\", \"markers\": [1, ]}\n  ]\n}\n", "rooms.json");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("rooms.json:3"));
  }
  EXPECT_THROW(ParseRoomDictionary("{\"rooms\": [{\"name\": \"A\", \"markers\": [\"x\"]}]}", "r.json"), InputError);
  EXPECT_THROW(ParseRoomDictionary("{\"walls\": []}", "r.json"), InputError);
}

}  // namespace
}  // namespace mhslam::slam
