// The per-frame front end: ORB keypoints (undistorted as points) and ArUco markers
// with both IPPE poses. Stateless, so a pipeline may run it ahead of tracking.
#pragma once

#include <memory>

#include "slam/frame.h"
#include "slam/marker_detector.h"
#include "slam/orb_extractor.h"
#include "slam/undistort.h"

namespace mhslam::slam {

struct FrontendTimes {
  double orb_s = 0.0, markers_s = 0.0;
};

class Frontend {
 public:
  // `detect_markers` false: keypoints only (the markers-off ablation).
  Frontend(const CameraCalibration& calibration, const OrbOptions& orb, const MarkerDetectorOptions& markers,
           bool detect_markers = true);
  FrameFeatures Process(const cv::Mat& grey, FrontendTimes* times = nullptr) const;

 private:
  CameraCalibration calibration_;
  OrbExtractor orb_;
  MarkerDetector markers_;
  PixelUndistorter undistort_;
  bool detect_markers_;
};

}  // namespace mhslam::slam
