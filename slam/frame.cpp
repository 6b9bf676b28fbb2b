#include "slam/frame.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace mhslam::slam {

ScalePyramid::ScalePyramid(int levels, double factor) {
  double s = 1.0;
  for (int l = 0; l < levels; ++l) {
    scale.push_back(s);
    sigma2.push_back(s * s);
    inv_sigma2.push_back(1.0 / (s * s));
    s *= factor;
  }
}

FeatureGrid::FeatureGrid(const std::vector<Eigen::Vector2d>& points, int width, int height, int cell_px)
    : cell_(cell_px), cols_((width + cell_px - 1) / cell_px), rows_((height + cell_px - 1) / cell_px) {
  cells_.resize(static_cast<size_t>(cols_ * rows_));
  for (size_t i = 0; i < points.size(); ++i) {
    // clamped as doubles: a point far outside the image (or NaN) must not overflow the cast
    const double gx = points[i].x() / cell_, gy = points[i].y() / cell_;
    const int cx = gx >= 0.0 ? static_cast<int>(std::min(gx, cols_ - 1.0)) : 0;
    const int cy = gy >= 0.0 ? static_cast<int>(std::min(gy, rows_ - 1.0)) : 0;
    cells_[static_cast<size_t>(cy * cols_ + cx)].push_back(static_cast<int>(i));
  }
}

void FeatureGrid::Query(const std::vector<Eigen::Vector2d>& points, double x, double y, double radius,
                        std::vector<int>* out) const {
  out->clear();
  if (cols_ == 0) return;
  const int x0 = std::max(0, static_cast<int>(std::floor((x - radius) / cell_)));
  const int x1 = std::min(cols_ - 1, static_cast<int>(std::floor((x + radius) / cell_)));
  const int y0 = std::max(0, static_cast<int>(std::floor((y - radius) / cell_)));
  const int y1 = std::min(rows_ - 1, static_cast<int>(std::floor((y + radius) / cell_)));
  const double r2 = radius * radius;
  for (int cy = y0; cy <= y1; ++cy) {
    for (int cx = x0; cx <= x1; ++cx) {
      for (int i : cells_[static_cast<size_t>(cy * cols_ + cx)]) {
        const double dx = points[static_cast<size_t>(i)].x() - x, dy = points[static_cast<size_t>(i)].y() - y;
        if (dx * dx + dy * dy <= r2) out->push_back(i);
      }
    }
  }
}

void CheckCpuSupportsBuild() {
#if defined(__POPCNT__) && (defined(__x86_64__) || defined(__i386__))
  __builtin_cpu_init();
  if (!__builtin_cpu_supports("popcnt")) {
    throw InputError("this mhslam was built for CPUs with the POPCNT instruction, which this one lacks; "
                     "configure with -DMHSLAM_POPCNT=OFF");
  }
#endif
}

}  // namespace mhslam::slam
