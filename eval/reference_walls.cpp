// The one eval file that includes PCL (slow headers).
#include "eval/reference_walls.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <pcl/ModelCoefficients.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "core/error.h"

namespace mhslam::eval {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

constexpr double kDeg = M_PI / 180.0;

// Least-squares plane of a set of points (PCA), with inlier RMS.
void FitPlane(const Cloud& cloud, const std::vector<int>& idx, ExtractedPlane* out) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : idx) mean += cloud[i].getVector3fMap().cast<double>();
  mean /= static_cast<double>(idx.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : idx) {
    const Eigen::Vector3d p = cloud[i].getVector3fMap().cast<double>() - mean;
    cov += p * p.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  out->normal = eig.eigenvectors().col(0).normalized();
  out->centroid = mean;
  out->d = -out->normal.dot(mean);
  out->inliers = idx.size();
  double sse = 0.0;
  for (int i : idx) {
    const double e = out->normal.dot(cloud[i].getVector3fMap().cast<double>()) + out->d;
    sse += e * e;
  }
  out->rms = std::sqrt(sse / idx.size());
}

void SetExtent(const Cloud& cloud, const std::vector<int>& idx, const Eigen::Vector3d& up, ExtractedPlane* p) {
  if (p->kind == PlaneKind::kWall) {
    p->axis = up.cross(p->normal).normalized();
  } else {
    p->axis = Eigen::Vector3d::UnitX();
  }
  const Eigen::Vector3d second = p->kind == PlaneKind::kWall ? up : Eigen::Vector3d(Eigen::Vector3d::UnitY());
  p->s_min = p->z_min = 1e300;
  p->s_max = p->z_max = -1e300;
  for (int i : idx) {
    const Eigen::Vector3d q = cloud[i].getVector3fMap().cast<double>();
    const double s = p->axis.dot(q), z = second.dot(q);
    p->s_min = std::min(p->s_min, s);
    p->s_max = std::max(p->s_max, s);
    p->z_min = std::min(p->z_min, z);
    p->z_max = std::max(p->z_max, z);
  }
}

// Finds the largest plane of `model` type in `rest`; returns its inlier indices.
std::vector<int> Ransac(const Cloud::Ptr& rest, int model, const Eigen::Vector3d& axis, double eps,
                        const PlaneExtractionOptions& o) {
  pcl::SACSegmentation<pcl::PointXYZ> seg;
  seg.setOptimizeCoefficients(true);
  seg.setModelType(model);
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setAxis(axis.cast<float>());
  seg.setEpsAngle(eps);
  seg.setDistanceThreshold(o.distance_threshold);
  seg.setMaxIterations(o.max_iterations);
  seg.setInputCloud(rest);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  seg.segment(inliers, coefficients);
  return inliers.indices;
}

// Splits the points `idx` of `cloud` into Euclidean clusters.
std::vector<std::vector<int>> Clusters(const Cloud::Ptr& cloud, const std::vector<int>& idx, const PlaneExtractionOptions& o) {
  Cloud::Ptr sub(new Cloud);
  sub->reserve(idx.size());
  for (int i : idx) sub->push_back((*cloud)[i]);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(sub);
  std::vector<pcl::PointIndices> found;
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(o.cluster_tolerance);
  ec.setMinClusterSize(o.min_inliers);
  ec.setMaxClusterSize(std::numeric_limits<int>::max());
  ec.setSearchMethod(tree);
  ec.setInputCloud(sub);
  ec.extract(found);
  std::vector<std::vector<int>> out;
  for (const auto& c : found) {
    std::vector<int> members;
    for (int j : c.indices) members.push_back(idx[j]);
    out.push_back(std::move(members));
  }
  return out;
}

// Indices of the points of `cloud` within `band` metres of the least-squares plane of
// `inliers`: the inliers plus the noise tails RANSAC's threshold cut off, which would
// otherwise come back as parallel "shell" planes a few centimetres away.
std::vector<int> Band(const Cloud& cloud, const std::vector<int>& inliers, double band) {
  ExtractedPlane p;
  FitPlane(cloud, inliers, &p);
  std::vector<int> out;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (std::abs(p.normal.dot(cloud[i].getVector3fMap().cast<double>()) + p.d) <= band) out.push_back(static_cast<int>(i));
  }
  return out;
}

// +1 if more floor points lie within 0.2-1.5 m in front of the wall piece (along its
// normal, within its horizontal extent) than behind it, -1 if fewer, 0 if undecided.
int FloorSide(const std::vector<Eigen::Vector3d>& floor, const ExtractedPlane& p) {
  size_t front = 0, back = 0;
  for (const Eigen::Vector3d& q : floor) {
    const double s = p.axis.dot(q);
    if (s < p.s_min || s > p.s_max) continue;
    const double e = p.normal.dot(q) + p.d;
    if (e > 0.2 && e < 1.5) ++front;
    if (e < -0.2 && e > -1.5) ++back;
  }
  if (front > 1.5 * back + 10) return 1;
  if (back > 1.5 * front + 10) return -1;
  return 0;
}

// Refits a plane piece on the full-resolution points within `band` of it and inside its
// extent (twice): the voxel filter keeps one point per occupied voxel, which flattens
// the noise across the band, so fits on voxels are only the first guess.
void RefineOnRaw(const std::vector<Eigen::Vector3f>& raw, double band, const Eigen::Vector3d& up, ExtractedPlane* p) {
  const bool wall = p->kind == PlaneKind::kWall;
  const Eigen::Vector3d second = wall ? up : Eigen::Vector3d(Eigen::Vector3d::UnitY());
  // a regular stride keeps at most ~600k points: plenty for a plane, and bounded time
  const size_t stride = std::max<size_t>(1, (raw.size() + 599999) / 600000);
  for (int iteration = 0; iteration < 2; ++iteration) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    size_t n = 0;
    for (size_t i = 0; i < raw.size(); i += stride) {
      const Eigen::Vector3d q = raw[i].cast<double>();
      if (std::abs(p->normal.dot(q) + p->d) > band) continue;
      const double s = p->axis.dot(q), z = second.dot(q);
      if (s < p->s_min - 0.05 || s > p->s_max + 0.05 || z < p->z_min - 0.05 || z > p->z_max + 0.05) continue;
      mean += q;
      outer += q * q.transpose();
      ++n;
    }
    if (n < 3) return;
    mean /= static_cast<double>(n);
    const Eigen::Matrix3d cov = outer / static_cast<double>(n) - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    Eigen::Vector3d normal = eig.eigenvectors().col(0);
    if (wall) normal -= normal.dot(up) * up;
    normal.normalize();
    if (normal.dot(p->normal) < 0) normal = -normal;
    // keep the first guess when the band caught other structure (clutter, a second level)
    if (normal.dot(p->normal) < std::cos(2.0 * kDeg) || std::abs(normal.dot(mean) + p->d) > 0.5 * band) return;
    p->normal = normal;
    p->centroid = mean;
    p->d = -normal.dot(mean);
    p->inliers = n * stride;  // full-resolution points (estimated from the strided ones)
    p->rms = std::sqrt(std::max(0.0, eig.eigenvalues()[0]));
  }
}

Cloud::Ptr Without(const Cloud::Ptr& cloud, const std::vector<int>& remove) {
  pcl::PointIndices::Ptr r(new pcl::PointIndices);
  r->indices = remove;
  pcl::ExtractIndices<pcl::PointXYZ> extract;
  extract.setInputCloud(cloud);
  extract.setIndices(r);
  extract.setNegative(true);
  Cloud::Ptr out(new Cloud);
  extract.filter(*out);
  return out;
}

}  // namespace

const char* PlaneKindName(PlaneKind kind) {
  switch (kind) {
    case PlaneKind::kWall: return "wall";
    case PlaneKind::kFloor: return "floor";
    case PlaneKind::kCeiling: return "ceiling";
    case PlaneKind::kOtherHorizontal: return "horizontal";
  }
  return "?";
}

void PlaneExtractionOptions::Check() const {
  if (!(voxel >= 0.0) || !(distance_threshold > 0.0) || !(cluster_tolerance > 0.0)) {
    throw InputError("plane extraction: voxel must be >= 0, distance_threshold and cluster_tolerance > 0 (metres)");
  }
  if (!(vertical_eps_deg > 0 && vertical_eps_deg < 45) || !(horizontal_eps_deg > 0 && horizontal_eps_deg < 45)) {
    throw InputError("plane extraction: angle tolerances must be in (0, 45) degrees");
  }
  if (min_inliers < 3 || max_iterations < 1 || max_planes < 1) {
    throw InputError("plane extraction: min_inliers >= 3, max_iterations and max_planes >= 1");
  }
  if (!(up.norm() > 0.5)) throw InputError("plane extraction: up must be a unit vector");
}

std::vector<ExtractedPlane> ExtractPlanes(const std::vector<Eigen::Vector3f>& points, const PlaneExtractionOptions& o) {
  o.Check();
  if (points.empty()) throw InputError("the point cloud is empty");
  Cloud::Ptr cloud(new Cloud);
  cloud->reserve(points.size());
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!p.allFinite()) throw InputError("point " + std::to_string(i) + " of the cloud is not finite");
    cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    centroid += p.cast<double>();
  }
  centroid /= static_cast<double>(points.size());
  const Eigen::Vector3d up = o.up.normalized();
  const Eigen::Vector3d viewpoint = o.viewpoint.value_or(centroid);

  Cloud::Ptr rest(new Cloud);
  if (o.voxel > 0.0) {
    pcl::VoxelGrid<pcl::PointXYZ> vg;
    vg.setInputCloud(cloud);
    vg.setLeafSize(static_cast<float>(o.voxel), static_cast<float>(o.voxel), static_cast<float>(o.voxel));
    vg.filter(*rest);
  } else {
    *rest = *cloud;
  }

  // Normals decide which points may belong to horizontal and which to vertical planes:
  // without them, any thin horizontal slab through the walls looks like a plane.
  pcl::PointCloud<pcl::Normal> normals;
  {
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    ne.setSearchMethod(tree);
    ne.setInputCloud(rest);
    ne.setRadiusSearch(o.normal_radius);
    ne.compute(normals);
  }
  Cloud::Ptr horizontal_points(new Cloud), vertical_points(new Cloud);
  const double cos_h = std::cos(o.normal_eps_deg * kDeg), sin_v = std::sin(o.normal_eps_deg * kDeg);
  for (size_t i = 0; i < rest->size(); ++i) {
    const Eigen::Vector3d n(normals[i].normal_x, normals[i].normal_y, normals[i].normal_z);
    if (!n.allFinite()) continue;  // too few neighbours
    const double c = std::abs(n.normalized().dot(up));
    if (c >= cos_h) horizontal_points->push_back((*rest)[i]);
    if (c <= sin_v) vertical_points->push_back((*rest)[i]);
  }

  std::vector<ExtractedPlane> horizontal, walls;
  // 1. horizontal planes (floor, ceiling, table tops...)
  rest = horizontal_points;
  for (int round = 0; round < o.max_planes && static_cast<int>(rest->size()) >= o.min_inliers; ++round) {
    const std::vector<int> idx = Ransac(rest, pcl::SACMODEL_PERPENDICULAR_PLANE, up, o.horizontal_eps_deg * kDeg, o);
    if (static_cast<int>(idx.size()) < o.min_inliers) break;
    for (const auto& piece : Clusters(rest, idx, o)) {
      ExtractedPlane p;
      p.kind = PlaneKind::kOtherHorizontal;
      FitPlane(*rest, piece, &p);
      if (p.normal.dot(up) < 0) {
        p.normal = -p.normal;
        p.d = -p.d;
      }
      SetExtent(*rest, piece, up, &p);
      RefineOnRaw(points, o.removal_band_factor * o.distance_threshold, up, &p);
      horizontal.push_back(p);
    }
    rest = Without(rest, Band(*rest, idx, o.removal_band_factor * o.distance_threshold));
  }
  // floor: the lowest large horizontal plane (normal up); ceiling: the highest (normal down)
  if (!horizontal.empty()) {
    size_t largest = 0;
    for (const auto& h : horizontal) largest = std::max(largest, h.inliers);
    ExtractedPlane* floor = nullptr;
    ExtractedPlane* ceiling = nullptr;
    for (auto& h : horizontal) {
      if (h.inliers < 0.2 * largest) continue;
      const double height = h.centroid.dot(up);
      if (!floor || height < floor->centroid.dot(up)) floor = &h;
      if (!ceiling || height > ceiling->centroid.dot(up)) ceiling = &h;
    }
    if (floor) floor->kind = PlaneKind::kFloor;
    if (ceiling && ceiling != floor) {
      ceiling->kind = PlaneKind::kCeiling;
      ceiling->normal = -ceiling->normal;  // into the room: downwards
      ceiling->d = -ceiling->d;
    }
  }
  // floor points, to tell the inside of each wall
  std::vector<Eigen::Vector3d> floor_points;
  for (const auto& h : horizontal) {
    if (h.kind != PlaneKind::kFloor) continue;
    for (const auto& q : *horizontal_points) {
      const Eigen::Vector3d v = q.getVector3fMap().cast<double>();
      if (std::abs(h.normal.dot(v) + h.d) < o.distance_threshold) floor_points.push_back(v);
    }
  }
  // 2. vertical planes (walls)
  rest = vertical_points;
  for (int round = 0; round < o.max_planes && static_cast<int>(rest->size()) >= o.min_inliers; ++round) {
    const std::vector<int> idx = Ransac(rest, pcl::SACMODEL_PARALLEL_PLANE, up, o.vertical_eps_deg * kDeg, o);
    if (static_cast<int>(idx.size()) < o.min_inliers) break;
    for (const auto& piece : Clusters(rest, idx, o)) {
      ExtractedPlane p;
      p.kind = PlaneKind::kWall;
      FitPlane(*rest, piece, &p);
      // exactly vertical: remove the tiny up component, renormalise
      p.normal -= p.normal.dot(up) * up;
      p.normal.normalize();
      SetExtent(*rest, piece, up, &p);
      // into the scanned space: towards the side with floor in front of the wall (a
      // wall is scanned from where the sensor stood), else towards the viewpoint
      const int side = FloorSide(floor_points, p);
      if (side < 0 || (side == 0 && p.normal.dot(viewpoint - p.centroid) < 0)) {
        p.normal = -p.normal;
        p.axis = -p.axis;
        std::swap(p.s_min, p.s_max);
        p.s_min = -p.s_min;
        p.s_max = -p.s_max;
      }
      p.d = -p.normal.dot(p.centroid);
      RefineOnRaw(points, o.removal_band_factor * o.distance_threshold, up, &p);
      walls.push_back(p);
    }
    rest = Without(rest, Band(*rest, idx, o.removal_band_factor * o.distance_threshold));
  }
  std::vector<ExtractedPlane> out = horizontal;
  out.insert(out.end(), walls.begin(), walls.end());
  return out;
}

namespace {

// PCL's readers crash on some malformed files (PCL 1.13 segfaults on a PCD without a
// header), so the header is checked here first: clear errors, never a crash.
void CheckPcdHeader(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open the point cloud");
  in.seekg(0, std::ios::end);
  const auto file_size = static_cast<long long>(in.tellg());
  in.seekg(0);
  std::map<std::string, std::vector<std::string>> header;
  std::string line;
  int line_no = 0;
  long long header_bytes = 0;
  while (std::getline(in, line)) {
    ++line_no;
    header_bytes += static_cast<long long>(line.size()) + 1;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    std::vector<std::string> values;
    for (std::string v; ls >> v;) values.push_back(v);
    static const std::set<std::string> kKeys = {"VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH",
                                                "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
    if (!kKeys.count(key)) {
      throw InputError(path, line_no, "not a PCD header line (expected VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, VIEWPOINT, POINTS or DATA)");
    }
    header[key] = values;
    if (key == "DATA") break;
  }
  for (const char* key : {"FIELDS", "SIZE", "TYPE", "WIDTH", "POINTS", "DATA"}) {
    if (!header.count(key)) throw InputError(path, 0, std::string("PCD header has no ") + key + " line");
  }
  const auto& fields = header["FIELDS"];
  for (const char* f : {"x", "y", "z"}) {
    if (std::find(fields.begin(), fields.end(), f) == fields.end()) {
      throw InputError(path, 0, std::string("PCD has no '") + f + "' field");
    }
  }
  if (header["SIZE"].size() != fields.size() || header["TYPE"].size() != fields.size() ||
      (header.count("COUNT") && header["COUNT"].size() != fields.size())) {
    throw InputError(path, 0, "PCD header: FIELDS, SIZE, TYPE and COUNT must have as many entries");
  }
  long long points = -1, width = -1, height = 1, point_bytes = 0;
  try {
    points = std::stoll(header["POINTS"].at(0));
    width = std::stoll(header["WIDTH"].at(0));
    if (header.count("HEIGHT")) height = std::stoll(header["HEIGHT"].at(0));
    for (size_t i = 0; i < fields.size(); ++i) {
      const long long count = header.count("COUNT") ? std::stoll(header["COUNT"][i]) : 1;
      point_bytes += std::stoll(header["SIZE"][i]) * count;
    }
  } catch (const std::exception&) {
    throw InputError(path, 0, "PCD header: POINTS, WIDTH, HEIGHT, SIZE and COUNT must be integers");
  }
  if (points < 0 || width < 0 || height < 0 || width * height != points) {
    throw InputError(path, 0, "PCD header: WIDTH x HEIGHT must equal POINTS (" + std::to_string(points) + ")");
  }
  const std::string data = header["DATA"].empty() ? "" : header["DATA"][0];
  if (data != "ascii" && data != "binary" && data != "binary_compressed") {
    throw InputError(path, 0, "PCD header: DATA must be ascii, binary or binary_compressed");
  }
  if (data == "binary" && header_bytes + points * point_bytes > file_size) {
    throw InputError(path, 0, "PCD file is truncated: the header announces " + std::to_string(points) + " points");
  }
  if (data == "binary_compressed" && header_bytes + 8 > file_size) {
    throw InputError(path, 0, "PCD file is truncated after its header");
  }
}

void CheckPlyHeader(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open the point cloud");
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) throw InputError(path, 1, "not a PLY file (expected 'ply')");
  bool vertex = false, x = false, y = false, z = false;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.rfind("element", 0) == 0) vertex = line.find("vertex") != std::string::npos;
    if (vertex && line.rfind("property", 0) == 0) {
      const std::string name = line.substr(line.find_last_of(' ') + 1);
      x |= name == "x";
      y |= name == "y";
      z |= name == "z";
    }
    if (line.rfind("end_header", 0) == 0) {
      if (!(x && y && z)) throw InputError(path, line_no, "PLY has no vertex element with x, y, z properties");
      return;
    }
  }
  throw InputError(path, 0, "PLY header has no end_header line");
}

}  // namespace

std::vector<Eigen::Vector3f> ReadPointCloud(const std::string& path) {
  Cloud cloud;
  const bool ply = path.size() > 4 && path.compare(path.size() - 4, 4, ".ply") == 0;
  if (ply) CheckPlyHeader(path); else CheckPcdHeader(path);
  int rc = -1;
  try {
    rc = ply ? pcl::io::loadPLYFile(path, cloud) : pcl::io::loadPCDFile(path, cloud);
  } catch (const std::exception& e) {
    throw InputError(path, 0, std::string("cannot read the point cloud: ") + e.what());
  }
  if (rc < 0) throw InputError(path, 0, std::string("cannot read the point cloud (expected a ") + (ply ? "PLY" : "PCD") + " file with x y z)");
  std::vector<Eigen::Vector3f> out;
  out.reserve(cloud.size());
  for (const auto& p : cloud) {
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) out.emplace_back(p.x, p.y, p.z);
  }
  if (out.empty()) throw InputError(path, 0, "the point cloud has no finite points");
  return out;
}

}  // namespace mhslam::eval
