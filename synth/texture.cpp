#include "synth/texture.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <xmmintrin.h>

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "core/aruco_dictionary.h"
#include "core/error.h"

namespace mhslam::synth {
namespace {

// Tileable value noise: a g x g random grid, upsampled with wrap-around.
cv::Mat TileNoise(cv::RNG& rng, int size, int grid) {
  cv::Mat g(grid, grid, CV_32F);
  rng.fill(g, cv::RNG::UNIFORM, -1.0, 1.0);
  const int pad = 2;
  cv::Mat padded;
  cv::copyMakeBorder(g, padded, pad, pad, pad, pad, cv::BORDER_WRAP);
  const double scale = static_cast<double>(size) / grid;
  cv::Mat big;
  cv::resize(padded, big, cv::Size(), scale, scale, cv::INTER_CUBIC);
  const int off = static_cast<int>(std::lround(pad * scale));
  return big(cv::Rect(off, off, size, size)).clone();
}

// Fractal sum of octaves from `grid` cells upwards, amplitude halving; about [-1, 1].
cv::Mat Fbm(cv::RNG& rng, int size, int grid, int octaves) {
  cv::Mat sum = cv::Mat::zeros(size, size, CV_32F);
  double amp = 1.0, total = 0.0;
  for (int o = 0; o < octaves && grid <= size; ++o, grid *= 2, amp *= 0.5) {
    sum += amp * TileNoise(rng, size, grid);
    total += amp;
  }
  return sum / total;
}

cv::Mat Colorise(const cv::Mat& luminance, const Eigen::Vector3d& color) {
  // luminance times the albedo colour; channels in R G B order
  std::vector<cv::Mat> ch(3);
  for (int c = 0; c < 3; ++c) ch[c] = luminance * color[c];
  cv::Mat out;
  cv::merge(ch, out);
  return out;
}

cv::Mat Grid(int size, int cells, double line_frac) {
  cv::Mat m(size, size, CV_32F, cv::Scalar(1.0));
  const double cell = static_cast<double>(size) / cells;
  const int lw = std::max(1, static_cast<int>(std::lround(cell * line_frac)));
  for (int k = 0; k < cells; ++k) {
    const int p = static_cast<int>(std::lround(k * cell));
    m.rowRange(p, std::min(size, p + lw)).setTo(0.55);
    m.colRange(p, std::min(size, p + lw)).setTo(0.55);
  }
  return m;
}

cv::Mat Posters(cv::RNG& rng, int size, const Eigen::Vector3d& wall, double contrast) {
  cv::Mat lum = 1.0f + 0.04f * static_cast<float>(contrast) * Fbm(rng, size, 8, 4);
  cv::Mat img = Colorise(lum, wall);
  const int count = 3 + rng.uniform(0, 3);
  for (int p = 0; p < count; ++p) {
    const int w = rng.uniform(size / 8, size / 4), h = rng.uniform(size / 6, size / 3);
    const int x = rng.uniform(0, size - w), y = rng.uniform(size / 6, size - h - size / 8);
    cv::Mat roi = img(cv::Rect(x, y, w, h));
    const cv::Vec3f bg(rng.uniform(0.1f, 0.9f), rng.uniform(0.1f, 0.9f), rng.uniform(0.1f, 0.9f));
    roi.setTo(bg);
    // content: blocks, bars and lines of "text"
    const int blocks = rng.uniform(4, 12);
    for (int b = 0; b < blocks; ++b) {
      const int bw = rng.uniform(w / 10, w / 2), bh = rng.uniform(h / 16, h / 4);
      const int bx = rng.uniform(0, std::max(1, w - bw)), by = rng.uniform(0, std::max(1, h - bh));
      const cv::Vec3f c(rng.uniform(0.02f, 0.95f), rng.uniform(0.02f, 0.95f), rng.uniform(0.02f, 0.95f));
      cv::rectangle(roi, cv::Rect(bx, by, bw, bh), c, cv::FILLED);
    }
    const int lines = rng.uniform(3, 9);
    for (int l = 0; l < lines; ++l) {
      const int ly = rng.uniform(h / 2, h - 4);
      int lx = rng.uniform(2, w / 6);
      while (lx < w - 8) {
        const int word = rng.uniform(6, 24);
        cv::rectangle(roi, cv::Rect(lx, ly, std::min(word, w - lx - 2), 3), cv::Vec3f(0.05f, 0.05f, 0.05f), cv::FILLED);
        lx += word + rng.uniform(4, 8);
      }
    }
    cv::rectangle(img, cv::Rect(x - 2, y - 2, w + 4, h + 4), cv::Vec3f(0.15f, 0.15f, 0.15f), 2);
  }
  return img;
}

}  // namespace

Texture::Texture(const cv::Mat& base, bool wrap) : wrap_(wrap) {
  MHSLAM_CHECK(base.type() == CV_32FC3 && !base.empty(), "texture must be CV_32FC3");
  MHSLAM_CHECK(!wrap || ((base.cols & (base.cols - 1)) == 0 && (base.rows & (base.rows - 1)) == 0),
               "a tiled texture needs power-of-two sides");
  std::vector<cv::Mat> mats{base.isContinuous() ? base : base.clone()};
  while (mats.back().cols > 4 && mats.back().rows > 4) {
    cv::Mat next;
    cv::resize(mats.back(), next, cv::Size(mats.back().cols / 2, mats.back().rows / 2), 0, 0, cv::INTER_AREA);
    mats.push_back(next);
  }
  // each level with one float of padding: Sample reads a texel's RGB as four floats
  for (const cv::Mat& m : mats) {
    const float* p = m.ptr<float>(0);
    levels_.emplace_back(p, p + m.total() * 3);
    levels_.back().push_back(0.0f);
  }
  for (size_t i = 0; i < mats.size(); ++i) view_.push_back({levels_[i].data(), mats[i].cols, mats[i].rows});
}

namespace {

// Wood panelling ("panelling"): horizontal boards (kBoardRows a tile, 15 cm for a 1.5 m
// tile) in lengths of a third to a whole tile with staggered butt joints, each board its
// own shade and grain phase, dark seams between them and a few knots. The grain alone
// ("wood") is stripes without corners: a room in it left ORB 60-240 keypoints a frame at
// 1 m (seq04), where real panelling has its joints and knots.
cv::Mat Panelling(cv::RNG& rng, int size, const Eigen::Vector3d& color, float k) {
  constexpr int kBoardRows = 10;
  const cv::Mat warp = Fbm(rng, size, 4, 4);
  const double row_h = static_cast<double>(size) / kBoardRows;
  const int seam = std::max(2, size / 256);  // 6 mm for a 1.5 m tile
  cv::Mat lum(size, size, CV_32F);
  for (int r = 0; r < kBoardRows; ++r) {
    // butt joints of this row from a random first one on, the last board wrapping round
    // to it: every board a third of a tile long at least
    std::vector<int> joints;
    for (int x = rng.uniform(0, size); joints.empty() || x < joints.front() + size - size / 3;
         x += rng.uniform(size / 3, size + 1))
      joints.push_back(x);
    std::vector<float> shade(joints.size()), phase(joints.size());
    for (size_t b = 0; b < joints.size(); ++b) {
      shade[b] = 1.0f + k * rng.uniform(-0.2f, 0.2f);
      phase[b] = rng.uniform(0.0f, 2.0f * static_cast<float>(M_PI));
    }
    const int y0 = static_cast<int>(std::lround(r * row_h)), y1 = static_cast<int>(std::lround((r + 1) * row_h));
    for (int y = y0; y < y1; ++y) {
      float* row = lum.ptr<float>(y);
      const float* w = warp.ptr<float>(y);
      const bool in_seam = y - y0 < seam;
      for (int x = 0; x < size; ++x) {
        // the board under x: the last joint at or before it (modulo the tile)
        const int xs = x < joints.front() ? x + size : x;
        size_t b = 0;
        while (b + 1 < joints.size() && joints[b + 1] <= xs) ++b;
        const int from_joint = xs - joints[b];
        if (in_seam || from_joint < seam) {
          row[x] = 0.32f;
          continue;
        }
        const float t = static_cast<float>(y - y0) / static_cast<float>(row_h) * 2.0f * static_cast<float>(M_PI) * 2.5f +
                        phase[b] + 5.0f * w[x];
        row[x] = shade[b] * (1.0f + k * 0.10f * std::sin(t));
      }
    }
  }
  const int knots = 4 + rng.uniform(0, 5);
  for (int n = 0; n < knots; ++n) {
    const int rx = rng.uniform(size / 160, size / 60), ry = std::max(2, rx * 2 / 3);
    const int margin = 2 * rx + 2;  // inside the tile, so it still tiles exactly
    const cv::Point c(rng.uniform(margin, size - margin), rng.uniform(margin, size - margin));
    for (int ring = 3; ring >= 1; --ring) {  // lighter rings round a dark heart
      cv::ellipse(lum, c, cv::Size(rx * ring / 2 + 1, ry * ring / 2 + 1), 0.0, 0.0, 360.0,
                  cv::Scalar(0.45f + 0.17f * (ring - 1)), cv::FILLED);
    }
  }
  lum += k * 0.05f * Fbm(rng, size, 64, 3);
  return Colorise(lum, color);
}

// Speckled stone ("speckle", terrazzo- or granite-like): mottled fBm with hard-edged
// dark and light grains of about 1 % of a tile. Smooth fBm alone ("noise") has no corners
// at pixel scale: ORB finds none in a wall of it filling the view at 1.2 m.
cv::Mat Speckle(cv::RNG& rng, int size, const Eigen::Vector3d& color, float k) {
  cv::Mat lum = 1.0f + k * 0.2f * Fbm(rng, size, 8, 4);
  const cv::Mat grains = TileNoise(rng, size, std::max(4, size / 10));
  for (int y = 0; y < size; ++y) {
    float* row = lum.ptr<float>(y);
    const float* g = grains.ptr<float>(y);
    for (int x = 0; x < size; ++x) {
      if (g[x] > 0.45f) row[x] -= k * 0.35f;
      else if (g[x] < -0.55f) row[x] += k * 0.25f;
    }
  }
  lum += k * 0.04f * Fbm(rng, size, 64, 3);
  return Colorise(lum, color);
}

}  // namespace

Texture MakeMaterialTexture(const Material& m, int size) {
  cv::RNG rng(0x9e3779b9u ^ m.seed);
  const float k = static_cast<float>(m.contrast);
  cv::Mat img;
  switch (m.family) {
    case TextureFamily::kPlaster: {  // feature-poor painted plaster
      cv::Mat lum = 1.0f + k * (0.035f * Fbm(rng, size, 4, 6) + 0.02f * TileNoise(rng, size, size / 4));
      img = Colorise(lum, m.color);
      break;
    }
    case TextureFamily::kNoise: {  // mottled, smooth: corners only where it is seen from afar
      cv::Mat lum = 1.0f + k * 0.45f * Fbm(rng, size, 16, 5);
      img = Colorise(lum, m.color);
      break;
    }
    case TextureFamily::kPosters: img = Posters(rng, size, m.color, m.contrast); break;
    case TextureFamily::kBrick: {
      cv::Mat lum(size, size, CV_32F, cv::Scalar(0.55));  // mortar
      const int rows = 30, cols = 8;  // bricks per tile: ~6.5 x 25 cm for a 2 m tile
      const double bh = static_cast<double>(size) / rows, bw = static_cast<double>(size) / cols;
      for (int r = 0; r < rows; ++r) {
        const double shift = (r % 2) * 0.5 * bw;
        for (int c = -1; c <= cols; ++c) {
          const float shade = 1.0f + k * rng.uniform(-0.18f, 0.18f);
          const int x0 = static_cast<int>(c * bw + shift) + 2, x1 = static_cast<int>((c + 1) * bw + shift) - 2;
          const int y0 = static_cast<int>(r * bh) + 2, y1 = static_cast<int>((r + 1) * bh) - 2;
          cv::rectangle(lum, cv::Rect(cv::Point(std::max(0, x0), y0), cv::Point(std::min(size, x1), y1)), shade, cv::FILLED);
        }
      }
      lum += k * 0.12f * Fbm(rng, size, 32, 4);
      img = Colorise(lum, m.color);
      break;
    }
    case TextureFamily::kWood: {
      cv::Mat warp = Fbm(rng, size, 4, 4);
      cv::Mat lum(size, size, CV_32F);
      for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
          const float t = static_cast<float>(y) / size * 2.0f * static_cast<float>(M_PI) * 24.0f + 6.0f * warp.at<float>(y, x);
          lum.at<float>(y, x) = 1.0f + k * 0.15f * std::sin(t);
        }
      }
      lum += k * 0.06f * Fbm(rng, size, 64, 3);
      img = Colorise(lum, m.color);
      break;
    }
    case TextureFamily::kPanelling: img = Panelling(rng, size, m.color, k); break;
    case TextureFamily::kSpeckle: img = Speckle(rng, size, m.color, k); break;
    case TextureFamily::kDoor: {
      cv::Mat lum = 1.0f + k * 0.05f * Fbm(rng, size, 8, 4);
      cv::rectangle(lum, cv::Rect(size / 8, size / 10, size * 3 / 4, size * 4 / 5), cv::Scalar(0.75), size / 64);
      cv::rectangle(lum, cv::Rect(size / 4, size / 5, size / 2, size * 3 / 5), cv::Scalar(0.85), size / 96);
      img = Colorise(lum, m.color);
      break;
    }
    case TextureFamily::kCeiling: {
      cv::Mat lum = Grid(size, 2, 0.01).mul(1.0f + k * 0.05f * Fbm(rng, size, 64, 3));
      img = Colorise(lum, m.color);
      break;
    }
    case TextureFamily::kFloorTiles: {
      cv::Mat lum = Grid(size, 4, 0.012).mul(1.0f + k * 0.12f * Fbm(rng, size, 32, 4));
      img = Colorise(lum, m.color);
      break;
    }
  }
  cv::max(img, 0.0, img);
  cv::min(img, 1.0, img);
  return Texture(img, true);
}

Texture MakeMarkerTexture(const std::string& dictionary, int id, double margin_cells, int px_per_cell) {
  const auto info = FindArucoDictionary(dictionary);
  MHSLAM_CHECK(info.has_value(), "unknown dictionary " << dictionary);
  const cv::Ptr<cv::aruco::Dictionary> dict =
      cv::aruco::getPredefinedDictionary(static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(info->cv_id));
  cv::Mat marker;
  cv::aruco::drawMarker(dict, id, info->cells() * px_per_cell, marker, 1);
  const int margin = static_cast<int>(std::lround(margin_cells * px_per_cell));
  cv::Mat with_margin;
  cv::copyMakeBorder(marker, with_margin, margin, margin, margin, margin, cv::BORDER_CONSTANT, cv::Scalar(255));
  cv::Mat f;
  with_margin.convertTo(f, CV_32F, (0.86 - 0.04) / 255.0, 0.04);
  cv::Mat rgb;
  cv::merge(std::vector<cv::Mat>{f, f, f}, rgb);
  return Texture(rgb, false);
}

}  // namespace mhslam::synth
