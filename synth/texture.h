// Procedural, seeded, tileable textures for the scene's materials, and the marker
// images, with mip pyramids and bilinear lookup. Albedo is linear RGB in [0, 1].
#pragma once

#include <vector>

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

}  // namespace mhslam::synth
