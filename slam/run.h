// Running the SLAM over a recording and writing its outputs (DESIGN.md, "What the
// SLAM writes"): trajectory.txt, keyframes.txt, map.yaml, map.ply, stats.json.
// Frames are decoded and put through the front end one frame ahead of tracking on a
// second thread; tracking and mapping stay in frame order, so runs are repeatable.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "core/calibration.h"
#include "slam/room_dictionary.h"
#include "slam/sources.h"
#include "slam/system.h"

namespace mhslam::slam {

enum class SlamMode { kBaseline, kSemantic };
SlamMode ParseSlamMode(const std::string& name);  // throws InputError
const char* SlamModeName(SlamMode mode);

struct RunOptions {
  std::string out_dir;
  SlamMode mode = SlamMode::kBaseline;
  SlamOptions slam;
  size_t max_frames = 0;  // 0: all
  bool use_markers = true;  // false: keypoints only (monocular ORB SLAM, arbitrary scale)
  bool quiet = false;
  std::string load_map;  // start from this saved map (slam/map_io.h), localise and extend it
  std::string save_map;  // write the final map here (also after an interrupted or failed run)
  bool record_matches = false;  // write matches.txt: each tracked frame's map matches (eval/match_truth.h)
};

struct RunSummary {
  size_t frames = 0, skipped = 0, tracked = 0, lost = 0, backtracked = 0, keyframes = 0, points = 0, markers = 0, walls = 0, rooms = 0;
  double seconds = 0.0, fps = 0.0;
  bool interrupted = false;  // stopped by SIGINT/SIGTERM (outputs marked incomplete)
  std::string stopped;       // why the input ended early (a truncated bag), if it did
  LocalBaStats global_ba;    // the final optimisation (none when interrupted)
  size_t resets = 0;                    // maps dropped (lost while too small) and restarted
  size_t loops = 0, loops_applied = 0;  // marker loops accepted (applied or consistent), applied
  double TrackedRatio() const { return frames ? static_cast<double>(tracked) / static_cast<double>(frames) : 0.0; }
};

// Runs the SLAM over `source` and writes the outputs into options.out_dir (each file
// atomically). If the run fails part-way, what was tracked so far is still written.
RunSummary RunSlam(FrameSource* source, const RunOptions& options);

}  // namespace mhslam::slam
