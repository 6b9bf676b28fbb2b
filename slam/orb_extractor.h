// ORB keypoints spread over the image, UcoSLAM/ORB-SLAM style: a scale pyramid
// (default 8 levels, factor 1.2), a per-level budget proportional to the level's
// scale, FAST corners found cell by cell (with a lower threshold where a cell has
// none), then taken round-robin over the cells, strongest first, so that textured
// corners do not take all the features. Orientation by the intensity centroid,
// rotated BRIEF (cv::ORB) descriptors. Keypoints are in level-0 pixels; octave = level.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace mhslam::slam {

struct OrbOptions {
  int features = 2000;       // total budget
  int levels = 8;            // pyramid levels
  double scale = 1.2;        // between levels
  int fast_threshold = 20;   // FAST threshold, then min_fast_threshold in empty cells
  int min_fast_threshold = 7;
  int cell_px = 32;          // grid cell, pixels of each level
  void Check() const;        // throws InputError
};

struct OrbFeatures {
  std::vector<cv::KeyPoint> keypoints;  // level-0 pixel coordinates, octave = level
  cv::Mat descriptors;                  // N x 32, CV_8U
};

class OrbExtractor {
 public:
  explicit OrbExtractor(const OrbOptions& options = {});
  // `grey` is CV_8UC1. Deterministic.
  OrbFeatures Extract(const cv::Mat& grey) const;
  const OrbOptions& options() const { return options_; }

 private:
  OrbOptions options_;
  std::vector<int> per_level_;  // budget per level
};

}  // namespace mhslam::slam
