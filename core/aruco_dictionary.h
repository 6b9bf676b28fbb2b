// Names of OpenCV 4.6's predefined ArUco dictionaries, their cv::aruco enum values
// and sizes, without including OpenCV (the modules that draw or detect do that).
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace mhslam {

struct ArucoDictionaryInfo {
  const char* name;  // e.g. "DICT_APRILTAG_36h11"
  int cv_id;         // cv::aruco::PREDEFINED_DICTIONARY_NAME value
  int size;          // number of ids
  int bits;          // marker side in bits, without the black border (4 for 4X4)
  // Cells across the black square, border included: bits + 2.
  int cells() const { return bits + 2; }
};

std::optional<ArucoDictionaryInfo> FindArucoDictionary(const std::string& name);
std::vector<std::string> ArucoDictionaryNames();

}  // namespace mhslam
