#include "apps/view_cli.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "core/error.h"
#include "eval/map_view.h"

namespace mhslam::apps {

void AddViewCommand(CLI::App& app) {
  struct Args {
    eval::MapViewSources sources;
    eval::MapViewOptions options;
    std::string out, seq, kind = "both", size;
    bool no_labels = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "view", "render a run's map offscreen (points by wall, markers, rooms, trajectory): top and perspective view");
  cmd->add_option("OUT", a->sources.run_dir, "output folder of mhslam run (map.ply, map.yaml, trajectory.txt)")->required();
  cmd->add_option("-o,--output", a->out, "PNG to write")->required();
  cmd->add_option("--seq", a->seq, "the run's sequence: its groundtruth.txt and lidar.pcd drawn beneath (needs mhslam eval first)");
  cmd->add_option("--reference-cloud", a->sources.reference_cloud, "a PCD/PLY reference cloud in the reference frame");
  cmd->add_option("--ground-truth", a->sources.ground_truth, "a TUM reference trajectory");
  cmd->add_option("--view", a->kind, "top, perspective or both")->capture_default_str();
  cmd->add_option("--size", a->size, "WIDTHxHEIGHT of the image (default 1600x800; 800x800 for one view)");
  cmd->add_flag("--no-labels", a->no_labels, "no titles or legend");
  cmd->callback([a] {
    const auto kind = eval::ParseMapViewKind(a->kind);
    if (!kind) throw InputError("--view '" + a->kind + "': expected top, perspective or both");
    a->options.kind = *kind;
    if (*kind != eval::MapViewKind::kBoth) a->options.width = 800;
    if (!a->size.empty()) {
      int w = 0, h = 0;
      char x = 0;
      if (std::sscanf(a->size.c_str(), "%d%c%d", &w, &x, &h) != 3 || x != 'x') {
        throw InputError("--size '" + a->size + "': expected WIDTHxHEIGHT, e.g. 1600x800");
      }
      a->options.width = w, a->options.height = h;
    }
    a->options.labels = !a->no_labels;
    if (!a->seq.empty()) {
      namespace fs = std::filesystem;
      const fs::path gt = fs::path(a->seq) / "groundtruth.txt", cloud = fs::path(a->seq) / "lidar.pcd";
      if (!fs::is_regular_file(gt)) throw InputError(gt.string(), 0, "missing: --seq needs the sequence's ground truth");
      if (a->sources.ground_truth.empty()) a->sources.ground_truth = gt.string();
      if (a->sources.reference_cloud.empty() && fs::is_regular_file(cloud)) a->sources.reference_cloud = cloud.string();
    }
    const auto t0 = std::chrono::steady_clock::now();
    const eval::MapView view = eval::ReadMapView(a->sources);
    const auto t1 = std::chrono::steady_clock::now();
    const eval::MapRender render = eval::RenderMapView(view, a->options);
    const auto t2 = std::chrono::steady_clock::now();
    eval::WriteMapRenderPng(render, a->out);
    auto ms = [](auto d) { return std::chrono::duration<double, std::milli>(d).count(); };
    std::fprintf(stderr, "view: %zu points, %zu markers, %zu rooms%s%s -> %s (%dx%d; read %.0f ms, render %.0f ms)\n",
                 view.points.size(), view.markers.size(), view.rooms.size(),
                 view.reference_cloud.empty() ? "" : (", " + std::to_string(view.reference_cloud.size()) + " reference points").c_str(),
                 view.aligned ? ", in the reference frame" : ", in the SLAM frame", a->out.c_str(), render.width,
                 render.height, ms(t1 - t0), ms(t2 - t1));
  });
}

}  // namespace mhslam::apps
