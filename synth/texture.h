// Procedural, seeded, tileable textures for the scene's materials, and the marker
// images, with mip pyramids and bilinear lookup. Albedo is linear RGB in [0, 1].
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include <xmmintrin.h>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "synth/scene.h"

namespace mhslam::synth {

class Texture {
 public:
  // `base` is CV_32FC3 (linear RGB); wrap = tiled, else clamped at the border.
  Texture(const cv::Mat& base, bool wrap);
  // Albedo at texture coordinates (u, v) in [0, 1) (tiled or clamped) for a footprint of
  // `texels_per_sample` base-level texels (selects the mip level).
  Eigen::Vector3f Sample(float u, float v, float texels_per_sample) const;
  int width() const { return view_.front().w; }

 private:
  struct Level {
    const float* data;  // RGB, row-major, continuous
    int w, h;
  };
  std::vector<std::vector<float>> levels_;  // owns the pixels (RGB, and one float of padding)
  std::vector<Level> view_;
  bool wrap_;
};

// The texture of a material: one tile covering material.tile_m metres.
Texture MakeMaterialTexture(const Material& material, int size_px = 1024);

// An ArUco marker as the wall shows it: the black square of `cells` cells plus a
// white margin of margin_cells on every side; `px_per_cell` pixels a cell.
// Black is albedo 0.04, white 0.86 (matte paper).
Texture MakeMarkerTexture(const std::string& dictionary, int id, double margin_cells, int px_per_cell = 16);

namespace texture_detail {

inline int FloorToInt(float x) {
  const int i = static_cast<int>(x);
  return x < static_cast<float>(i) ? i - 1 : i;
}

// floor(log2(x)) for x >= 1, from the float's exponent bits (no libm call).
inline int FloorLog2(float x) {
  uint32_t bits = 0;
  std::memcpy(&bits, &x, sizeof(bits));
  return static_cast<int>((bits >> 23) & 0xff) - 127;
}

}  // namespace texture_detail

// Inline: the renderer calls it for every sample (render_bench: ~3 % faster frames than
// with the call, the same bits).
inline Eigen::Vector3f Texture::Sample(float u, float v, float texels_per_sample) const {
  const int coarsest = static_cast<int>(view_.size()) - 1;
  const int level = texels_per_sample > 1.0f ? std::min(texture_detail::FloorLog2(texels_per_sample), coarsest) : 0;
  const Level& L = view_[level];
  const float x = u * L.w - 0.5f, y = v * L.h - 0.5f;
  int x0 = texture_detail::FloorToInt(x), y0 = texture_detail::FloorToInt(y);
  const float fx = x - x0, fy = y - y0;
  int x1, y1;
  if (wrap_) {  // power-of-two sizes: wrap with a mask (also for negative coordinates)
    x0 &= L.w - 1;
    y0 &= L.h - 1;
    x1 = (x0 + 1) & (L.w - 1);
    y1 = (y0 + 1) & (L.h - 1);
  } else {
    x1 = std::clamp(x0 + 1, 0, L.w - 1);
    y1 = std::clamp(y0 + 1, 0, L.h - 1);
    x0 = std::clamp(x0, 0, L.w - 1);
    y0 = std::clamp(y0, 0, L.h - 1);
  }
  const float* r0 = L.data + static_cast<size_t>(y0) * L.w * 3;
  const float* r1 = L.data + static_cast<size_t>(y1) * L.w * 3;
  // The three channels at once (the fourth lane, the next texel's red or the level's
  // padding, is dropped): the same subtract, multiply and add per channel as scalar
  // code, so the same bits.
  const __m128 vfx = _mm_set1_ps(fx), vfy = _mm_set1_ps(fy);
  const __m128 a = _mm_loadu_ps(r0 + x0 * 3), b = _mm_loadu_ps(r0 + x1 * 3);
  const __m128 c = _mm_loadu_ps(r1 + x0 * 3), d = _mm_loadu_ps(r1 + x1 * 3);
  const __m128 top = _mm_add_ps(a, _mm_mul_ps(vfx, _mm_sub_ps(b, a)));
  const __m128 bottom = _mm_add_ps(c, _mm_mul_ps(vfx, _mm_sub_ps(d, c)));
  alignas(16) float out[4];
  _mm_store_ps(out, _mm_add_ps(top, _mm_mul_ps(vfy, _mm_sub_ps(bottom, top))));
  return {out[0], out[1], out[2]};
}

}  // namespace mhslam::synth
