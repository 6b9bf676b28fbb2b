#include "fuzz/fuzz_targets.h"

#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/calibration.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "eval/map_view.h"
#include "eval/match_truth.h"
#include "slam/bag_source.h"
#include "slam/map_io.h"
#include "slam/room_dictionary.h"
#include "suite/profile.h"
#include "synth/scene_io.h"

namespace mhslam::fuzz {
namespace {

std::string Text(const uint8_t* data, size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }

// A scratch folder of this process (files for the parsers that read paths).
const std::string& Scratch() {
  static const std::string dir = [] {
    const std::string d = (std::filesystem::exists("/dev/shm") ? std::string("/dev/shm") : std::filesystem::temp_directory_path().string()) +
                          "/mhslam-fuzz-" + std::to_string(::getpid());
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

std::string WriteScratch(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = Scratch() + "/" + name;
  WriteFileAtomic(path, std::string_view(reinterpret_cast<const char*>(data), size));
  return path;
}

// Runs `f`; a named InputError is the expected rejection of bad input.
template <typename F>
void Expecting(F&& f) {
  try {
    f();
  } catch (const InputError&) {
  }
}

CameraCalibration D435() { return CameraCalibration{}; }  // the defaults are a D435's

}  // namespace

void Trajectory(const uint8_t* data, size_t size) {
  const std::string text = Text(data, size);
  for (TrajectoryFormat f : {TrajectoryFormat::kAuto, TrajectoryFormat::kTum, TrajectoryFormat::kEuroc, TrajectoryFormat::kKitti}) {
    for (DuplicateStamps d : {DuplicateStamps::kKeepFirst, DuplicateStamps::kError}) {
      TrajectoryReadOptions o;
      o.format = f, o.duplicates = d;
      std::vector<std::string> warnings;
      Expecting([&] { ParseTrajectory(text, "fuzz.txt", o, &warnings); });
    }
  }
}

void Calibration(const uint8_t* data, size_t size) {
  Expecting([&] { ParseCalibration(Text(data, size), "camera.yaml").Check(); });
}

void RoomDictionary(const uint8_t* data, size_t size) {
  Expecting([&] { slam::ParseRoomDictionary(Text(data, size), "rooms.yaml"); });
}

void Scene(const uint8_t* data, size_t size) {
  Expecting([&] { synth::ParseScene(Text(data, size), "scene.yaml"); });
}

void Profile(const uint8_t* data, size_t size) {
  Expecting([&] { suite::ParseProfile(Text(data, size), Scratch() + "/profile.yaml"); });
}

void MapFile(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("map.bin", data, size);
  Expecting([&] { slam::LoadMap(path, D435()); });
}

void MapPly(const uint8_t* data, size_t size) {
  static const bool once = [] {
    WriteFileAtomic(Scratch() + "/map.yaml", "version: 1\nmarkers: []\nwalls: []\nrooms: []\n");
    WriteFileAtomic(Scratch() + "/trajectory.txt", "1 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n");
    return true;
  }();
  (void)once;
  WriteScratch("map.ply", data, size);
  eval::MapViewSources s;
  s.run_dir = Scratch();
  Expecting([&] { eval::ReadMapView(s); });
}

void Bag(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("fuzz.bag", data, size);
  Expecting([&] {
    const slam::BagInfo info = slam::ReadBagInfo(path);
    for (const slam::BagTopic& t : info.topics) {
      if (t.type != "sensor_msgs/Image" && t.type != "sensor_msgs/CompressedImage") continue;
      slam::BagImageSource source(path, t.name);
      std::string warning;
      for (int i = 0; i < 8 && source.Next(&warning); ++i) {
      }
    }
  });
}

void Matches(const uint8_t* data, size_t size) {
  // a camera walking along x in front of a wall at z = 4 m, for 10 s
  static const mhslam::Trajectory truth = [] {
    mhslam::Trajectory t;
    for (int i = 0; i <= 100; ++i) {
      Pose3 T = Pose3::Identity();
      T.translation() = Eigen::Vector3d(0.05 * i, 0.0, 0.0);
      t.Append(100.0 + 0.1 * i, T);
    }
    return t;
  }();
  const std::string path = WriteScratch("matches.txt", data, size);
  Expecting([&] {
    eval::CheckMatches(
        path, truth, D435(),
        [](const Eigen::Vector3d& o, const Eigen::Vector3d& d) -> std::optional<double> {
          if (!(d.z() > 1e-9)) return std::nullopt;
          return (4.0 - o.z()) / d.z();
        },
        {}, [](const Eigen::Vector3d& p) { return p.x() < 0.0 ? std::string("left") : std::string("right"); });
  });
}

const std::vector<NamedTarget>& Targets() {
  static const std::vector<NamedTarget> targets = {
      {"trajectory", Trajectory}, {"calibration", Calibration}, {"room_dictionary", RoomDictionary},
      {"scene", Scene},           {"profile", Profile},         {"map_file", MapFile},
      {"map_ply", MapPly},        {"bag", Bag},           {"matches", Matches}};
  return targets;
}

}  // namespace mhslam::fuzz
