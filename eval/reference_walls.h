// Reference planes (walls, floor, ceiling) from a point cloud, as the map evaluation
// needs them from a LiDAR reference (the paper uses S-Graphs+ for this).
//
// Steps: voxel filter; point normals, which split the points into candidates for
// horizontal and for vertical planes; horizontal planes (RANSAC, normal within
// horizontal_eps_deg of `up`: floor = lowest, ceiling = highest large ones), then
// vertical planes by repeated RANSAC with PCL's SACMODEL_PARALLEL_PLANE (plane parallel
// to the up axis); each plane's inliers are split by Euclidean clustering, so coplanar
// but separate pieces become separate walls; each piece is refitted by least squares
// (PCA) and given its extent. Normals of walls point towards `viewpoint` (default: the
// cloud's centroid), i.e. into the scanned space, as DESIGN.md's walls do.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace mhslam::eval {

struct PlaneExtractionOptions {
  double voxel = 0.05;                // metres, voxel grid leaf (0: no filter)
  double normal_radius = 0.2;         // metres, neighbourhood of the point normals
  double normal_eps_deg = 25.0;       // a point's normal within this of up (horizontal
                                      // candidates) or of horizontal (wall candidates)
  double distance_threshold = 0.04;   // metres, RANSAC inlier distance
  double removal_band_factor = 2.5;   // a found plane takes the points within this many
                                      // thresholds of it out of the later searches
  double vertical_eps_deg = 3.0;      // walls: normal within this of horizontal
  double horizontal_eps_deg = 3.0;    // floor/ceiling: normal within this of up
  int min_inliers = 200;              // points (after the voxel filter) a plane piece needs
  double cluster_tolerance = 0.3;     // metres: gap that splits a plane into pieces
  int max_iterations = 500;           // RANSAC iterations a plane
  int max_planes = 60;                // stop after this many pieces
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  std::optional<Eigen::Vector3d> viewpoint;  // orients wall normals; default: centroid
  void Check() const;                 // throws InputError
};

enum class PlaneKind { kWall, kFloor, kCeiling, kOtherHorizontal };
const char* PlaneKindName(PlaneKind kind);

struct ExtractedPlane {
  PlaneKind kind = PlaneKind::kWall;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();  // unit; n.x + d = 0
  double d = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  size_t inliers = 0;
  double rms = 0.0;                   // metres, inliers' distance to the plane
  // extent in the plane: for walls along the horizontal axis (axis = up x n) and in
  // height; for horizontal planes the bounding box in x, y
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  double s_min = 0, s_max = 0, z_min = 0, z_max = 0;
};

// Points in metres; throws InputError on an empty cloud or non-finite points.
std::vector<ExtractedPlane> ExtractPlanes(const std::vector<Eigen::Vector3f>& points,
                                          const PlaneExtractionOptions& options = {});

// Reads a PCD or PLY file (x y z of any PCL point type); InputError names the file.
std::vector<Eigen::Vector3f> ReadPointCloud(const std::string& path);

}  // namespace mhslam::eval
