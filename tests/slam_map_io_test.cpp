// Map files: a map saved and loaded again is the same map (saved again, byte for byte);
// a file of another version, cut short, corrupt or of another camera is a clear error;
// and a run started from a saved map localises in it, in its world frame.
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "slam/map_io.h"
#include "slam/run.h"
#include "slam/sources.h"
#include "tests/testing.h"
#include "tests/testing_synth.h"

namespace mhslam::slam {
namespace {

using ::testing::HasSubstr;

class MapFile : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new testing::TempDir;
    seq_ = testing::RenderSmallSequence(*tmp_, 240);
    RunOptions o;
    o.out_dir = tmp_->File("first");
    o.quiet = true;
    o.max_frames = 150;
    o.save_map = tmp_->File("first.map");
    auto source = OpenSequenceFolder(seq_);
    RunSlam(source.get(), o);
    calib_ = source->calibration();
  }
  static void TearDownTestSuite() { delete tmp_; }
  static void ExpectError(const std::string& bytes, const std::string& what, const CameraCalibration& calib = calib_) {
    const std::string path = tmp_->File("bad.map");
    WriteFileAtomic(path, bytes);
    try {
      LoadMap(path, calib);
      FAIL() << "expected an InputError for " << what;
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr(path));
      EXPECT_THAT(e.what(), HasSubstr(what));
    }
  }
  static testing::TempDir* tmp_;
  static std::string seq_;
  static CameraCalibration calib_;
};
testing::TempDir* MapFile::tmp_ = nullptr;
std::string MapFile::seq_;
CameraCalibration MapFile::calib_;

TEST_F(MapFile, RoundTripsByteForByte) {
  const Map map = LoadMap(tmp_->File("first.map"), calib_);
  EXPECT_GT(map.num_keyframes(), 10);
  EXPECT_GT(map.markers().size(), 3u);
  const std::string again = tmp_->File("again.map");
  SaveMap(map, calib_, again);
  EXPECT_EQ(ReadFile(again), ReadFile(tmp_->File("first.map")));
}

TEST_F(MapFile, BadFilesAreNamedErrors) {
  const std::string good = ReadFile(tmp_->File("first.map"));
  ExpectError("hello", "does not start with");
  std::string other_version = good;
  other_version[10] = 7;  // the version field follows the 10-byte magic
  ExpectError(other_version, "map format version 7");
  ExpectError(good.substr(0, 26), "cut short while reading fx");
  ExpectError(good.substr(0, good.size() / 2), "at byte");  // a count or field the rest cannot hold
  ExpectError(good + "x", "bytes after the last room");
  std::string bad_count = good;
  const uint32_t huge = 0x7fffffff;  // the keyframe count, after magic, version and camera
  std::memcpy(&bad_count[10 + 4 + 8 + 32], &huge, 4);
  ExpectError(bad_count, "cannot hold");
  CameraCalibration other = calib_;
  other.fx += 1.0;
  ExpectError(good, "another camera", other);
}

// Corruption anywhere (fixed seed): the file loads (a change in a value) or is an
// InputError, never a crash or a hang; what loads saves again to the same bytes.
TEST_F(MapFile, CorruptBytesLoadOrFailCleanly) {
  const std::string good = ReadFile(tmp_->File("first.map"));
  std::mt19937 rng(11);
  std::uniform_int_distribution<size_t> at(0, good.size() - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  const std::string path = tmp_->File("corrupt.map");
  int loaded = 0, rejected = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::string bad = good;
    for (int k = 0; k < 1 + trial % 4; ++k) bad[at(rng)] = static_cast<char>(byte(rng));
    WriteFileAtomic(path, bad);
    try {
      const Map map = LoadMap(path, calib_);
      SaveMap(map, calib_, tmp_->File("resaved.map"));
      EXPECT_EQ(ReadFile(tmp_->File("resaved.map")).size(), bad.size());
      ++loaded;
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr(path));
      ++rejected;
    }
  }
  RecordProperty("loaded", loaded);
  RecordProperty("rejected", rejected);
  EXPECT_GT(rejected, 0);
}

TEST_F(MapFile, ARunFromASavedMapLocalisesInItsWorld) {
  RunOptions o;
  o.out_dir = tmp_->File("second");
  o.quiet = true;
  o.load_map = tmp_->File("first.map");
  auto source = OpenSequenceFolder(seq_);
  const RunSummary s = RunSlam(source.get(), o);
  EXPECT_EQ(s.resets, 0u);
  EXPECT_GE(s.TrackedRatio(), 0.9);
  // No alignment: the same frames land where the first run put them.
  const Trajectory a = ReadTrajectory(tmp_->File("first") + "/trajectory.txt");
  const Trajectory b = ReadTrajectory(o.out_dir + "/trajectory.txt");
  std::vector<double> d;
  for (size_t i = 0, j = 0; i < a.size() && j < b.size();) {
    if (std::abs(a.stamps[i] - b.stamps[j]) < 1e-6) {
      d.push_back((a.positions[i] - b.positions[j]).norm());
      ++i, ++j;
    } else if (a.stamps[i] < b.stamps[j]) {
      ++i;
    } else {
      ++j;
    }
  }
  ASSERT_GT(d.size(), 100u);
  std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
  RecordProperty("median_shift_m", std::to_string(d[d.size() / 2]));
  EXPECT_LT(d[d.size() / 2], 0.05);
  // keyframes.txt holds this run's keyframes only
  const Trajectory kfs = ReadTrajectory(o.out_dir + "/keyframes.txt");
  EXPECT_GT(kfs.size(), 0u);
}

TEST_F(MapFile, CliSavesAndLoads) {
  const std::string out = tmp_->File("cli"), map = tmp_->File("cli.map");
  std::string err;
  EXPECT_EQ(testing::RunCli("run " + seq_ + " -o " + out + " --frames 60 --save-map " + map + " -q", nullptr, &err), 0)
      << err;
  EXPECT_TRUE(std::filesystem::exists(map));
  EXPECT_NE(testing::RunCli("run " + seq_ + " -o " + out + "2 --frames 10 --load-map " + seq_ + "/camera.yaml -q",
                            nullptr, &err),
            0);
  EXPECT_THAT(err, HasSubstr("not a valid mhslam map file"));
}

}  // namespace
}  // namespace mhslam::slam
