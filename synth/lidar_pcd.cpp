// The one synth file that includes PCL (slow headers): the PCD writer.
#include <unistd.h>

#include <cstdio>

#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "core/error.h"
#include "synth/lidar.h"

namespace mhslam::synth {

void WritePcd(const std::string& path, const std::vector<Eigen::Vector3f>& points) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) cloud[i] = pcl::PointXYZ(points[i].x(), points[i].y(), points[i].z());
  cloud.width = static_cast<uint32_t>(points.size());
  cloud.height = 1;
  cloud.is_dense = true;
  const std::string tmp = path + ".tmp." + std::to_string(::getpid()) + ".pcd";
  if (pcl::io::savePCDFileBinaryCompressed(tmp, cloud) != 0) {
    std::remove(tmp.c_str());
    throw InputError(path, 0, "cannot write the PCD file");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw InputError(path, 0, "cannot rename the PCD file into place");
  }
}

}  // namespace mhslam::synth
