#include "synth/sequence_writer.h"

#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <mutex>
#include <thread>

#include <embree3/rtcore_config.h>
#include <nlohmann/json.hpp>
#include <opencv2/core/version.hpp>
#include <opencv2/imgcodecs.hpp>
#include <yaml-cpp/yaml.h>

#include "core/calibration.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/progress.h"
#include "core/trajectory_io.h"
#include "synth/bag_writer.h"
#include "synth/lidar.h"
#include "synth/motion.h"
#include "synth/renderer.h"
#include "synth/scene_io.h"
#include "synth/source_fingerprint.h"

namespace mhslam::synth {
namespace fs = std::filesystem;
namespace {

uint64_t Fnv1a(const std::string& s, uint64_t h = 1469598103934665603ULL) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

std::string Hex(uint64_t v) {
  char buf[24];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// What drew the images besides the scene: the hash of synth/ and core/ with the compiler
// and build type, and the versions of Embree and OpenCV (resampling, PNG encoding).
std::string RendererBuild() {
  return std::string("sources ") + MHSLAM_RENDERER_SOURCES + " embree " + RTC_VERSION_STRING + " " + TraceIsa() +
         " opencv " + CV_VERSION;
}

void EmitVector(YAML::Emitter& out, const Eigen::Vector3d& v) {
  out << YAML::Flow << YAML::BeginSeq << v.x() << v.y() << v.z() << YAML::EndSeq;
}

const char* RoomKindName(RoomKind k) { return k == RoomKind::kCorridor ? "corridor" : "room"; }

// Writes PNG frames on a background thread, overlapped with rendering.
class FrameWriter {
 public:
  FrameWriter(int level) : params_{cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_RLE},
                           thread_([this] { Run(); }) {}
  ~FrameWriter() { Close(); }

  void Push(std::string path, cv::Mat image) {
    std::unique_lock<std::mutex> lock(mutex_);
    space_.wait(lock, [&] { return queue_.size() < 4 || !error_.empty(); });
    if (!error_.empty()) throw InputError(error_);
    queue_.emplace_back(std::move(path), std::move(image));
    ready_.notify_one();
  }
  // Waits for every frame; throws if one could not be written.
  void Close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_) return;
      closed_ = true;
      ready_.notify_one();
    }
    thread_.join();
    if (!error_.empty()) throw InputError(error_);
  }
  double encode_s() const { return encode_s_; }

 private:
  void Run() {
    while (true) {
      std::pair<std::string, cv::Mat> job;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        ready_.wait(lock, [&] { return !queue_.empty() || closed_; });
        if (queue_.empty()) return;
        job = std::move(queue_.front());
        queue_.pop_front();
        space_.notify_one();
      }
      const auto t0 = std::chrono::steady_clock::now();
      bool ok = false;
      try {
        ok = cv::imwrite(job.first, job.second, params_);
      } catch (const cv::Exception&) {
        ok = false;
      }
      encode_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (!ok) {
        std::lock_guard<std::mutex> lock(mutex_);
        error_ = job.first + ": cannot write the frame";
        space_.notify_all();
        return;
      }
    }
  }

  std::vector<int> params_;
  std::mutex mutex_;
  std::condition_variable ready_, space_;
  std::deque<std::pair<std::string, cv::Mat>> queue_;
  bool closed_ = false;
  std::string error_;
  double encode_s_ = 0.0;
  std::thread thread_;
};

}  // namespace

std::string FormatRoomsYaml(const Scene& scene, const SceneGeometry& g) {
  YAML::Emitter out;
  out << YAML::Comment("room dictionary: marker ids per room only (no poses), as the paper's");
  out << YAML::BeginMap;
  out << YAML::Key << "dictionary" << YAML::Value << scene.marker_options.dictionary;
  out << YAML::Key << "marker_size" << YAML::Value << scene.marker_options.size;
  out << YAML::Key << "rooms" << YAML::Value << YAML::BeginSeq;
  for (const RoomGeometry& r : g.rooms) {
    out << YAML::BeginMap << YAML::Key << "id" << YAML::Value << r.id << YAML::Key << "name" << YAML::Value << r.name
        << YAML::Key << "kind" << YAML::Value << RoomKindName(r.kind) << YAML::Key << "markers" << YAML::Value
        << YAML::Flow << r.markers << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::string FormatGtMapYaml(const SceneGeometry& g) {
  YAML::Emitter out;
  out.SetDoublePrecision(12);
  out << YAML::Comment("exact ground truth, world frame (z up), metres; planes n.x + d = 0, n into the room");
  out << YAML::BeginMap;
  out << YAML::Key << "walls" << YAML::Value << YAML::BeginSeq;
  for (const WallGeometry& w : g.walls) {
    if (w.open) continue;
    std::vector<int> ids;
    for (const MarkerGeometry& m : g.markers) {
      if (m.wall == w.id) ids.push_back(m.id);
    }
    out << YAML::BeginMap << YAML::Key << "id" << YAML::Value << w.id;
    out << YAML::Key << "plane" << YAML::Value << YAML::Flow << YAML::BeginSeq << w.normal.x() << w.normal.y()
        << w.normal.z() << w.d << YAML::EndSeq;
    out << YAML::Key << "polygon" << YAML::Value << YAML::BeginSeq;
    for (const auto& p : {w.Point(0, 0), w.Point(w.length, 0), w.Point(w.length, w.height), w.Point(0, w.height)}) {
      EmitVector(out, p);
    }
    out << YAML::EndSeq;
    out << YAML::Key << "markers" << YAML::Value << YAML::Flow << ids << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "markers" << YAML::Value << YAML::BeginSeq;
  for (const MarkerGeometry& m : g.markers) {
    const Eigen::Quaterniond q(m.T_w_m.linear());
    out << YAML::BeginMap << YAML::Key << "id" << YAML::Value << m.id << YAML::Key << "size" << YAML::Value << m.size
        << YAML::Key << "wall" << YAML::Value << m.wall;
    out << YAML::Key << "T_w_m" << YAML::Value << YAML::BeginMap << YAML::Key << "t" << YAML::Value;
    EmitVector(out, m.T_w_m.translation());
    out << YAML::Key << "q_xyzw" << YAML::Value << YAML::Flow << YAML::BeginSeq << q.x() << q.y() << q.z() << q.w()
        << YAML::EndSeq << YAML::EndMap;
    out << YAML::Key << "corners" << YAML::Value << YAML::BeginSeq;
    for (const auto& c : m.corners_w) EmitVector(out, c);
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "rooms" << YAML::Value << YAML::BeginSeq;
  for (const RoomGeometry& r : g.rooms) {
    out << YAML::BeginMap << YAML::Key << "id" << YAML::Value << r.id << YAML::Key << "name" << YAML::Value << r.name
        << YAML::Key << "kind" << YAML::Value << RoomKindName(r.kind) << YAML::Key << "centre" << YAML::Value;
    EmitVector(out, r.centre);
    out << YAML::Key << "walls" << YAML::Value << YAML::Flow << r.walls;
    out << YAML::Key << "markers" << YAML::Value << YAML::Flow << r.markers << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::string SceneTextHash(const std::string& scene_text) { return Hex(Fnv1a(scene_text)); }

Scene LoadRenderedScene(const std::string& sequence_dir) {
  const std::string json_path = (fs::path(sequence_dir) / "render.json").string();
  if (!fs::exists(json_path)) throw InputError(json_path, 0, "not found: the folder is not a rendered sequence (mhslam render)");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadFile(json_path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(json_path, 0, std::string("not valid JSON: ") + e.what());
  }
  if (!j.contains("scene_file") || !j["scene_file"].is_string() || !j.contains("scene_hash") || !j["scene_hash"].is_string()) {
    throw InputError(json_path, 0, "expected the strings scene_file and scene_hash");
  }
  const std::string scene_file = j["scene_file"].get<std::string>();
  if (!fs::exists(scene_file)) {
    throw InputError(json_path, 0, "scene_file " + scene_file + " is not there any more (give the scene file instead)");
  }
  const std::string text = ReadFile(scene_file);
  const std::string hash = SceneTextHash(text);
  if (hash != j["scene_hash"].get<std::string>()) {
    throw InputError(scene_file, 0, "changed since " + sequence_dir + " was rendered (hash " + hash + ", render.json: " +
                                        j["scene_hash"].get<std::string>() + "); render it again or give the scene file");
  }
  return ParseScene(text, scene_file);
}

RenderSummary RenderSequence(const Scene& scene_in, const std::string& scene_text, const RenderSequenceOptions& o) {
  Scene scene = scene_in;
  if (o.spp) scene.render.spp = *o.spp;
  if (o.seed) scene.render.seed = *o.seed;
  if (o.fps) scene.camera.calibration.fps = *o.fps;
  scene.Check();
  const Motion motion(scene.trajectory);
  const double end = o.end_s ? *o.end_s : (scene.duration_s > 0 ? scene.duration_s : motion.duration());
  const double fps = scene.camera.calibration.fps;
  if (!(o.start_s >= 0.0) || !(end > o.start_s)) {
    throw InputError("--start/--end: need 0 <= start < end (the trajectory lasts " + std::to_string(motion.duration()) + " s)");
  }
  int n_frames = static_cast<int>(std::floor((end - o.start_s) * fps + 1e-9)) + 1;
  if (o.frames) n_frames = std::min(n_frames, *o.frames);
  if (n_frames < 1) throw InputError("--frames must be at least 1");

  // The reuse key: everything that changes the output, the renderer's own sources and
  // the libraries that draw and encode included.
  std::string key_text = scene_text + "\n#overrides " + std::to_string(scene.sensor.grey) + " " + std::to_string(o.bag) +
                         (o.bag && o.bag_compression != "none" ? o.bag_compression : "") + " " +
                         std::to_string(scene.render.spp) + " " +
                         std::to_string(scene.render.seed) + " " + std::to_string(fps) + " " +
                         std::to_string(o.start_s) + " " + std::to_string(end) + " " + std::to_string(n_frames) + " " +
                         kRendererVersion + " " + RendererBuild();
  const std::string key = Hex(Fnv1a(key_text));
  RenderSummary summary;
  const fs::path out_dir(o.out_dir);
  if (!o.force && fs::exists(out_dir / "render.json")) {
    int frames = -1;
    try {
      const nlohmann::json j = nlohmann::json::parse(ReadFile((out_dir / "render.json").string()));
      if (j.value("key", "") == key) frames = j.value("frames", 0);
    } catch (const std::exception&) {
      // unreadable: render anew
    }
    if (frames >= 0) {
      // The truth files are cheap: written again from the scene, so a change of the
      // geometry code (not of the images) reaches cached sequences.
      const SceneGeometry geometry = BuildGeometry(scene);
      WriteFileAtomic((out_dir / "rooms.yaml").string(), FormatRoomsYaml(scene, geometry));
      WriteFileAtomic((out_dir / "gt_map.yaml").string(), FormatGtMapYaml(geometry));
      summary.reused = true;
      summary.frames = frames;
      return summary;
    }
  }

  const fs::path tmp = out_dir.string() + ".tmp." + std::to_string(::getpid());
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp / "images", ec);
  if (ec) throw InputError(tmp.string(), 0, "cannot create the output folder: " + ec.message());

  const auto t_start = std::chrono::steady_clock::now();
  const SceneGeometry geometry = BuildGeometry(scene);
  CameraCalibration calib = scene.camera.calibration;
  if (!scene.sensor.rolling_shutter) calib.rolling_shutter_line_s.reset();
  WriteCalibration((tmp / "camera.yaml").string(), calib);
  WriteFileAtomic((tmp / "rooms.yaml").string(), FormatRoomsYaml(scene, geometry));
  WriteFileAtomic((tmp / "gt_map.yaml").string(), FormatGtMapYaml(geometry));

  const Renderer renderer(scene, geometry);
  Trajectory gt;
  // With a rolling shutter, the truth at the exposure midpoints of each frame's first,
  // centre and last rows (row r at t + (r - (H-1)/2) readout_s / (H-1)).
  const double readout = scene.sensor.rolling_shutter ? scene.camera.readout_s : 0.0;
  Trajectory gt_rows;
  std::string images_txt = "# timestamp [s] image path (relative to this folder)\n";
  double trace = 0, shade = 0, sensor = 0, render_wall = 0;
  uint64_t rays = 0;
  {
    std::unique_ptr<BagWriter> bag;
    if (o.bag) bag = std::make_unique<BagWriter>((tmp / "sequence.bag").string(), calib, o.bag_compression);
    FrameWriter writer(o.png_level);
    Progress progress("render " + scene.name, static_cast<size_t>(n_frames), o.quiet);
    for (int f = 0; f < n_frames; ++f) {
      const double t = o.start_s + f / fps;
      FrameTimings tm;
      cv::Mat image = renderer.RenderFrame(motion, t, static_cast<uint64_t>(f), &tm);
      trace += tm.trace_s;
      shade += tm.shade_s;
      sensor += tm.sensor_s;
      render_wall += tm.wall_s;
      rays += tm.rays;
      char name[32];
      std::snprintf(name, sizeof(name), "images/%06d.png", f);
      const double stamp_s = kStampEpoch + t;
      const Pose3 T_w_c = motion.T_w_c(t);
      if (bag) bag->Write(stamp_s, image, T_w_c);
      writer.Push((tmp / name).string(), std::move(image));
      gt.Append(stamp_s, T_w_c);
      if (readout > 0.0) {
        gt_rows.Append(stamp_s - 0.5 * readout, motion.T_w_c(t - 0.5 * readout));
        gt_rows.Append(stamp_s, T_w_c);
        gt_rows.Append(stamp_s + 0.5 * readout, motion.T_w_c(t + 0.5 * readout));
      }
      std::string stamp;
      AppendDouble(&stamp, stamp_s);
      images_txt += stamp + " " + name + "\n";
      progress.Update(static_cast<size_t>(f + 1));
    }
    writer.Close();
    if (bag) bag->Close();
    summary.encode_s = writer.encode_s();
  }
  WriteFileAtomic((tmp / "images.txt").string(), images_txt);
  WriteTrajectory((tmp / "groundtruth.txt").string(), gt, TrajectoryFormat::kTum);
  if (readout > 0.0) WriteTrajectory((tmp / "groundtruth_rows.txt").string(), gt_rows, TrajectoryFormat::kTum);
  LidarStats lidar;
  if (scene.lidar.enabled) {
    const double t_last = o.start_s + (n_frames - 1) / fps;
    WritePcd((tmp / "lidar.pcd").string(), SimulateLidar(scene, renderer, motion, o.start_s, t_last, 3000000, &lidar));
  }

  summary.frames = n_frames;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  summary.render_fps = render_wall > 0 ? n_frames / render_wall : 0.0;
  summary.trace_s = trace;
  summary.shade_s = shade;
  summary.sensor_s = sensor;
  summary.mrays_per_s = render_wall > 0 ? rays / render_wall / 1e6 : 0.0;
  nlohmann::json j;
  j["key"] = key;
  j["scene"] = scene.name;
  j["scene_file"] = scene.source;
  j["scene_hash"] = SceneTextHash(scene_text);
  j["renderer_version"] = kRendererVersion;
  j["renderer_build"] = RendererBuild();
  j["trace_isa"] = TraceIsa();
  j["seed"] = scene.render.seed;
  j["spp"] = scene.render.spp;
  j["fps"] = fps;
  j["start_s"] = o.start_s;
  j["end_s"] = end;
  j["frames"] = n_frames;
  j["stamp_convention"] = "exposure midpoint of the centre image row";
  j["stamp_offset_s"] = kStampEpoch;  // stamp = trajectory time + offset
  j["bag"] = o.bag;
  if (o.bag) j["bag_compression"] = o.bag_compression;
  j["timings"] = {{"wall_s", summary.seconds},         {"render_fps", summary.render_fps},
                  {"trace_thread_s", trace},           {"shade_thread_s", shade},
                  {"sensor_thread_s", sensor},         {"png_encode_s", summary.encode_s},
                  {"mrays_per_s", summary.mrays_per_s}};
  if (scene.lidar.enabled) {
    j["lidar"] = {{"rays", lidar.rays}, {"returns", lidar.returns}, {"points", lidar.kept},
                  {"seconds", lidar.seconds}};
  }
  WriteFileAtomic((tmp / "render.json").string(), j.dump(2) + "\n");

  fs::remove_all(out_dir, ec);
  fs::rename(tmp, out_dir, ec);
  if (ec) throw InputError(out_dir.string(), 0, "cannot move the rendered folder into place: " + ec.message());
  return summary;
}

}  // namespace mhslam::synth
