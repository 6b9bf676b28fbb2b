#include "slam/orb_extractor.h"

#include <algorithm>
#include <cmath>

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace mhslam::slam {
namespace {

constexpr int kPatchRadius = 15;  // ORB's patch: 31 x 31
constexpr int kEdge = 19;         // keypoints keep this far from the level's border

// Orientation of a keypoint by the intensity centroid of its circular patch (Rosin).
float IcAngle(const cv::Mat& img, const cv::Point2f& pt) {
  const int cx = cvRound(pt.x), cy = cvRound(pt.y);
  double m01 = 0.0, m10 = 0.0;
  for (int v = -kPatchRadius; v <= kPatchRadius; ++v) {
    const int u_max = static_cast<int>(std::sqrt(static_cast<double>(kPatchRadius * kPatchRadius - v * v)));
    const uchar* row = img.ptr<uchar>(cy + v);
    for (int u = -u_max; u <= u_max; ++u) {
      const double value = row[cx + u];
      m10 += u * value;
      m01 += v * value;
    }
  }
  return static_cast<float>(std::atan2(m01, m10) * 180.0 / M_PI);
}

}  // namespace

void OrbOptions::Check() const {
  if (features < 10 || levels < 1 || levels > 16 || !(scale > 1.0 && scale < 2.0) || cell_px < 8 ||
      fast_threshold < 1 || min_fast_threshold < 1) {
    throw InputError("ORB options: features >= 10, levels 1..16, scale in (1, 2), cell_px >= 8, FAST thresholds >= 1");
  }
}

OrbExtractor::OrbExtractor(const OrbOptions& options) : options_(options) {
  options.Check();
  // ORB-SLAM's split: level l gets a share proportional to (1/scale)^l
  const double f = 1.0 / options.scale;
  double share = options.features * (1.0 - f) / (1.0 - std::pow(f, options.levels));
  int total = 0;
  for (int l = 0; l < options.levels - 1; ++l) {
    per_level_.push_back(static_cast<int>(std::lround(share)));
    total += per_level_.back();
    share *= f;
  }
  per_level_.push_back(std::max(0, options.features - total));
}

OrbFeatures OrbExtractor::Extract(const cv::Mat& grey) const {
  MHSLAM_CHECK(grey.type() == CV_8UC1, "ORB extraction needs an 8-bit grey image");
  const cv::Ptr<cv::ORB> orb = cv::ORB::create(500, static_cast<float>(options_.scale), 1, kEdge, 0, 2,
                                               cv::ORB::HARRIS_SCORE, 31, options_.fast_threshold);
  OrbFeatures out;
  std::vector<cv::Mat> descriptors;
  cv::Mat level = grey;
  double level_scale = 1.0;
  for (int l = 0; l < options_.levels; ++l) {
    if (l > 0) {
      level_scale *= options_.scale;
      cv::resize(grey, level, cv::Size(cvRound(grey.cols / level_scale), cvRound(grey.rows / level_scale)), 0, 0,
                 cv::INTER_LINEAR);
    }
    if (level.cols <= 2 * kEdge + 8 || level.rows <= 2 * kEdge + 8) break;
    // FAST cell by cell, over the area that leaves room for the descriptor patch
    const int x0 = kEdge, y0 = kEdge, x1 = level.cols - kEdge, y1 = level.rows - kEdge;
    const int cells_x = std::max(1, (x1 - x0) / options_.cell_px), cells_y = std::max(1, (y1 - y0) / options_.cell_px);
    const double w = static_cast<double>(x1 - x0) / cells_x, h = static_cast<double>(y1 - y0) / cells_y;
    std::vector<std::vector<cv::KeyPoint>> cells(static_cast<size_t>(cells_x) * cells_y);
    for (int cy = 0; cy < cells_y; ++cy) {
      for (int cx = 0; cx < cells_x; ++cx) {
        // a 3 px margin so that FAST's circle sees the whole cell
        const int ax = static_cast<int>(x0 + cx * w), ay = static_cast<int>(y0 + cy * h);
        const int bx = static_cast<int>(x0 + (cx + 1) * w), by = static_cast<int>(y0 + (cy + 1) * h);
        const cv::Rect roi(std::max(0, ax - 3), std::max(0, ay - 3), std::min(level.cols, bx + 3) - std::max(0, ax - 3),
                           std::min(level.rows, by + 3) - std::max(0, ay - 3));
        std::vector<cv::KeyPoint> found;
        cv::FAST(level(roi), found, options_.fast_threshold, true);
        if (found.empty()) cv::FAST(level(roi), found, options_.min_fast_threshold, true);
        auto& cell = cells[static_cast<size_t>(cy) * cells_x + cx];
        for (cv::KeyPoint& k : found) {
          k.pt.x += roi.x;
          k.pt.y += roi.y;
          if (k.pt.x >= ax && k.pt.x < bx && k.pt.y >= ay && k.pt.y < by) cell.push_back(k);
        }
        std::sort(cell.begin(), cell.end(), [](const cv::KeyPoint& a, const cv::KeyPoint& b) {
          if (a.response != b.response) return a.response > b.response;
          return a.pt.y != b.pt.y ? a.pt.y < b.pt.y : a.pt.x < b.pt.x;  // deterministic ties
        });
      }
    }
    // round-robin over the cells, strongest first
    std::vector<cv::KeyPoint> chosen;
    const int budget = per_level_[l];
    for (size_t rank = 0; static_cast<int>(chosen.size()) < budget; ++rank) {
      bool any = false;
      for (const auto& cell : cells) {
        if (rank < cell.size()) {
          chosen.push_back(cell[rank]);
          any = true;
          if (static_cast<int>(chosen.size()) == budget) break;
        }
      }
      if (!any) break;
    }
    for (cv::KeyPoint& k : chosen) {
      k.angle = IcAngle(level, k.pt);
      k.size = 31.0f;
      k.octave = 0;
    }
    cv::Mat desc;
    orb->compute(level, chosen, desc);  // may drop keypoints too close to the border
    for (cv::KeyPoint& k : chosen) {
      k.pt *= static_cast<float>(level_scale);
      k.size *= static_cast<float>(level_scale);
      k.octave = l;
    }
    out.keypoints.insert(out.keypoints.end(), chosen.begin(), chosen.end());
    if (!desc.empty()) descriptors.push_back(desc);
  }
  if (!descriptors.empty()) cv::vconcat(descriptors, out.descriptors);
  return out;
}

}  // namespace mhslam::slam
