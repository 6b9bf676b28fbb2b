// Suite profiles (`scenes/profiles/<name>.yaml`): which scenes the suite renders, in
// what form (frame rate, cut, samples a pixel), which runs it makes of each (the
// *variants*: baseline, semantic and the ablations, each a list of `mhslam run`
// flags), and the bounds their figures must meet (the regression gates).
//
// The gates live in the profile, not in the scene files, because a scene's reduced
// `ci` form and its full form have different bounds, and because the render cache is
// keyed by the scene file's text: tightening a gate must not re-render a scene.
//
//   profile: ci
//   description: ...
//   seeds: 1                     # sensor-noise seeds (1, 2, ...); --seeds overrides
//   spp: 1                       # samples a pixel (default for every scene)
//   variants:                    # name: {run: [flags of mhslam run], about: text}
//     baseline: {run: [--mode, baseline], about: UcoSLAM-style}
//     semantic: {run: [--mode, semantic], about: walls and rooms}
//   default_variants: [baseline, semantic]
//   scenes:
//     - name: seq04               # scene file: scenes/<name>.yaml (or `scene: path`,
//       fps: 15                   #   relative to the profile file)
//       start: 0                  # seconds on the trajectory's clock
//       end: 62
//       variants: [baseline, semantic, walls]
//       gates:                    # per variant: figure: bound (see GateFigures())
//         baseline: {ate_rmse_m: 0.5, tracked_min: 0.9}
//         semantic: {vs_baseline: 0.02}
//   overall_gates:                # over every scene the variant ran on: the mean of each
//     semantic: {vs_baseline: 0}  #   figure; vs_baseline: the mean RMSE over the baseline's
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace mhslam::suite {

struct Variant {
  std::string name;
  std::vector<std::string> run_args;  // flags of `mhslam run`
  std::string about;
};

// A bound on one figure of one variant of a scene (the mean over the seeds).
struct Gate {
  std::string figure;  // one of GateFigures()
  double bound = 0.0;
};

struct GateFigure {
  std::string name;
  bool lower_is_better;  // true: figure <= bound; false: figure >= bound
  std::string about;
};
// The figures a gate may bound, with what they mean.
const std::vector<GateFigure>& GateFigures();
const GateFigure* FindGateFigure(const std::string& name);

struct SuiteScene {
  std::string name;        // the label in the tables (seq04)
  std::string scene_file;  // absolute or relative to the working directory
  std::optional<double> fps, start_s, end_s;
  std::optional<int> spp;
  std::vector<std::string> variants;  // names, in Profile::variants
  std::map<std::string, std::vector<Gate>> gates;  // by variant
};

struct Profile {
  std::string name, description, path, text;
  int seeds = 1;
  int spp = 1;
  std::vector<Variant> variants;
  std::vector<SuiteScene> scenes;
  // Bounds on the mean of a figure over the scenes a variant ran on (vs_baseline: the
  // variant's mean RMSE over the baseline's mean RMSE on the same scenes, minus 1).
  std::map<std::string, std::vector<Gate>> overall_gates;

  const Variant* FindVariant(const std::string& name) const;
  const SuiteScene* FindScene(const std::string& name) const;
};

// Parses a profile; every error names the file, line, column and key. Scene files are
// resolved against the profile file's folder and must exist.
Profile ParseProfile(const std::string& text, const std::string& path);
Profile ReadProfile(const std::string& path);

// `ci` -> <source>/scenes/profiles/ci.yaml; a path (holding '/' or ending in .yaml) as is.
std::string ResolveProfilePath(const std::string& name_or_path, const std::string& source_dir);

}  // namespace mhslam::suite
