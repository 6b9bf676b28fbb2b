#include "core/aruco_dictionary.h"

namespace mhslam {
namespace {
constexpr ArucoDictionaryInfo kDictionaries[] = {
    {"DICT_4X4_50", 0, 50, 4},           {"DICT_4X4_100", 1, 100, 4},         {"DICT_4X4_250", 2, 250, 4},
    {"DICT_4X4_1000", 3, 1000, 4},       {"DICT_5X5_50", 4, 50, 5},           {"DICT_5X5_100", 5, 100, 5},
    {"DICT_5X5_250", 6, 250, 5},         {"DICT_5X5_1000", 7, 1000, 5},       {"DICT_6X6_50", 8, 50, 6},
    {"DICT_6X6_100", 9, 100, 6},         {"DICT_6X6_250", 10, 250, 6},        {"DICT_6X6_1000", 11, 1000, 6},
    {"DICT_7X7_50", 12, 50, 7},          {"DICT_7X7_100", 13, 100, 7},        {"DICT_7X7_250", 14, 250, 7},
    {"DICT_7X7_1000", 15, 1000, 7},      {"DICT_ARUCO_ORIGINAL", 16, 1024, 5}, {"DICT_APRILTAG_16h5", 17, 30, 4},
    {"DICT_APRILTAG_25h9", 18, 35, 5},   {"DICT_APRILTAG_36h10", 19, 2320, 6}, {"DICT_APRILTAG_36h11", 20, 587, 6},
};
}  // namespace

std::optional<ArucoDictionaryInfo> FindArucoDictionary(const std::string& name) {
  for (const ArucoDictionaryInfo& d : kDictionaries) {
    if (name == d.name) return d;
  }
  return std::nullopt;
}

std::vector<std::string> ArucoDictionaryNames() {
  std::vector<std::string> names;
  for (const ArucoDictionaryInfo& d : kDictionaries) names.emplace_back(d.name);
  return names;
}

}  // namespace mhslam
