#include "core/calibration.h"

#include "core/error.h"
#include "tests/testing.h"

namespace mhslam {
namespace {

using ::testing::HasSubstr;

const char* kOrbSlamStyle = R"(%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 612.41, 0., 314.25, 0., 610.65, 237.78, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.1, -0.2, 0.001, 0.002, 0.05 ]
fps: 30
)";

void ExpectCalibError(const std::string& text, const std::string& what) {
  try {
    ParseCalibration(text, "camera.yaml");
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("camera.yaml"));
    EXPECT_THAT(e.what(), HasSubstr(what));
  }
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t pos = s.find(from);
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

TEST(Calibration, ReadsOpenCvFileStorage) {
  const CameraCalibration c = ParseCalibration(kOrbSlamStyle, "camera.yaml");
  EXPECT_EQ(c.image_width, 640);
  EXPECT_EQ(c.image_height, 480);
  EXPECT_DOUBLE_EQ(c.fx, 612.41);
  EXPECT_DOUBLE_EQ(c.fy, 610.65);
  EXPECT_DOUBLE_EQ(c.cx, 314.25);
  EXPECT_DOUBLE_EQ(c.cy, 237.78);
  EXPECT_DOUBLE_EQ(c.distortion[0], 0.1);
  EXPECT_DOUBLE_EQ(c.distortion[4], 0.05);
  EXPECT_DOUBLE_EQ(c.fps, 30.0);
  EXPECT_FALSE(c.rolling_shutter_line_s.has_value());
  EXPECT_TRUE(c.HasDistortion());
}

TEST(Calibration, RoundTrip) {
  CameraCalibration c;
  c.distortion = {0.12, -0.25, 1e-4, -2e-4, 0.03};
  c.rolling_shutter_line_s = 3.2e-5;
  testing::TempDir tmp;
  WriteCalibration(tmp.File("camera.yaml"), c);
  const CameraCalibration back = ReadCalibration(tmp.File("camera.yaml"));
  EXPECT_EQ(back.image_width, c.image_width);
  EXPECT_NEAR(back.fx, c.fx, 1e-12);
  EXPECT_NEAR(back.cy, c.cy, 1e-12);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(back.distortion[i], c.distortion[i], 1e-15);
  ASSERT_TRUE(back.rolling_shutter_line_s.has_value());
  EXPECT_NEAR(*back.rolling_shutter_line_s, 3.2e-5, 1e-18);
  EXPECT_THAT(back.K(), testing::IsNearMatrix(c.K(), 1e-12));
}

TEST(Calibration, FourCoefficientsMeanZeroK3AndNoDirectiveIsAccepted) {
  std::string text = Replace(kOrbSlamStyle, "cols: 5", "cols: 4");
  text = Replace(text, ", 0.05 ]", " ]");
  text = Replace(text, "%YAML:1.0\n---\n", "");
  const CameraCalibration c = ParseCalibration(text, "camera.yaml");
  EXPECT_DOUBLE_EQ(c.distortion[3], 0.002);
  EXPECT_DOUBLE_EQ(c.distortion[4], 0.0);
}

TEST(Calibration, BadInputNamesTheField) {
  ExpectCalibError(Replace(kOrbSlamStyle, "fps: 30", ""), "missing key 'fps'");
  ExpectCalibError(Replace(kOrbSlamStyle, "image_width: 640", "image_width: wide"), "'image_width'");
  ExpectCalibError(Replace(kOrbSlamStyle, "rows: 3\n", "rows: 1\n"), "camera_matrix");
  ExpectCalibError(Replace(kOrbSlamStyle, "612.41", "-612.41"), "fx must be positive");
  ExpectCalibError(Replace(kOrbSlamStyle, "fps: 30", "fps: 0"), "fps must be positive");
  ExpectCalibError(Replace(kOrbSlamStyle, "image_height: 480", "image_height: -4"), "image_height");
  ExpectCalibError(Replace(Replace(kOrbSlamStyle, "cols: 5", "cols: 2"), "0.1, -0.2, 0.001, 0.002, 0.05", "0.1, 0.2"),
                   "distortion_coefficients");
  ExpectCalibError("image_width: [1, 2\n", "camera.yaml:2: column 1: not valid YAML");
  ExpectCalibError("", "");
}


TEST(Calibration, EquidistantModelRoundTripsAndUnknownModelsAreNamed) {
  const std::string fisheye = Replace(Replace(kOrbSlamStyle, "fps: 30", "distortion_model: equidistant\nfps: 30"),
                                      "0.1, -0.2, 0.001, 0.002, 0.05", "0.1, -0.02, 0.003, -0.001, 0");
  const CameraCalibration k = ParseCalibration(fisheye, "camera.yaml");
  EXPECT_EQ(k.distortion_model, DistortionModel::kEquidistant);
  EXPECT_DOUBLE_EQ(k.distortion[2], 0.003);
  const CameraCalibration back = ParseCalibration(FormatCalibration(k), "formatted");
  EXPECT_EQ(back.distortion_model, DistortionModel::kEquidistant);
  EXPECT_EQ(back.distortion, k.distortion);
  // the default model is not written, and reads back as radial-tangential
  EXPECT_EQ(FormatCalibration(ParseCalibration(kOrbSlamStyle, "c")).find("distortion_model"), std::string::npos);
  ExpectCalibError(Replace(kOrbSlamStyle, "fps: 30", "distortion_model: kannala\nfps: 30"), "distortion_model");
  ExpectCalibError(Replace(kOrbSlamStyle, "fps: 30", "distortion_model: equidistant\nfps: 30"), "4 coefficients");
}

}  // namespace
}  // namespace mhslam
