#include "suite/profile.h"

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "core/file_util.h"
#include "core/yaml_reader.h"

namespace mhslam::suite {
namespace fs = std::filesystem;

const std::vector<GateFigure>& GateFigures() {
  static const std::vector<GateFigure> figures = {
      {"ate_rmse_m", true, "SE(3) ATE RMSE over the tracked frames, metres"},
      {"ate_path_percent", true, "SE(3) ATE RMSE as a percentage of the path length"},
      {"tracked_min", false, "share of the frames tracked (0..1)"},
      {"vs_baseline", true,
       "ATE RMSE relative to the baseline variant's of the same scene, minus 1 (0.02: at most 2 % worse; "
       "-0.25: at least 25 % better)"},
      {"marker_position_median_m", true, "median centre error of the mapped markers, metres"},
      {"wall_angle_median_deg", true, "median normal error of the matched walls against gt_map.yaml, degrees"},
      {"wall_offset_median_m", true, "median offset error of the matched walls against gt_map.yaml, metres"},
      {"wall_recall_min", false,
       "share of the labelled walls the run reached (holding a marker it mapped) that are found, by their markers"},
      {"wall_labelled_recall_min", false, "share of all the labelled walls (gt_map.yaml walls with markers) found"},
      {"wall_precision_min", false,
       "share of the mapped walls that are a true wall's one counterpart (not a split, mixed or unlabelled wall)"},
      {"room_centre_median_m", true, "median room centre error against gt_map.yaml, metres"},
      {"room_recall_min", false,
       "share of the rooms the run reached (two opposite labelled walls holding markers it mapped) that are found"},
      {"room_labelled_recall_min", false, "share of all the rooms of gt_map.yaml found"},
      {"room_precision_min", false, "share of the mapped rooms that match a true room"},
      {"scale_p5_min", false, "5th percentile of the map's scale along the path (eval scale_per_m; 1: metric)"},
      {"scale_p95_max", true, "95th percentile of the map's scale along the path (eval scale_per_m; 1: metric)"},
  };
  return figures;
}

const GateFigure* FindGateFigure(const std::string& name) {
  for (const GateFigure& f : GateFigures()) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

const Variant* Profile::FindVariant(const std::string& n) const {
  for (const Variant& v : variants) {
    if (v.name == n) return &v;
  }
  return nullptr;
}

const SuiteScene* Profile::FindScene(const std::string& n) const {
  for (const SuiteScene& s : scenes) {
    if (s.name == n) return &s;
  }
  return nullptr;
}

namespace {

bool ValidName(const std::string& s) {
  if (s.empty()) return false;
  return std::all_of(s.begin(), s.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-'; });
}

std::string NearestOf(const std::string& key, const std::vector<std::string>& names) {
  std::string best;
  size_t best_d = 1000;
  for (const std::string& n : names) {
    const size_t d = EditDistance(key, n);
    if (d < best_d) best_d = d, best = n;
  }
  return best;
}

std::vector<std::string> VariantNames(const Profile& p) {
  std::vector<std::string> names;
  for (const Variant& v : p.variants) names.push_back(v.name);
  return names;
}

void CheckVariantNames(YamlMap& n, const std::string& key, const std::vector<std::string>& names, const Profile& p) {
  for (const std::string& v : names) {
    if (p.FindVariant(v)) continue;
    const std::string near = NearestOf(v, VariantNames(p));
    n.Fail(n.Raw(key), key, "'" + v + "' is not a variant of the profile" + (near.empty() ? "" : " (did you mean '" + near + "'?)"));
  }
}

// gates: {variant: {figure: bound, ...}, ...}
std::map<std::string, std::vector<Gate>> ReadGates(YamlMap& gates, const std::vector<std::string>& variants,
                                                   const Profile& p, const std::string& not_a_variant) {
  std::map<std::string, std::vector<Gate>> out;
  for (const std::string& variant : gates.Keys()) {
    YamlMap g = gates.Child(variant);
    if (std::find(variants.begin(), variants.end(), variant) == variants.end()) {
      gates.Fail(gates.Raw(variant), variant, not_a_variant);
    }
    for (const std::string& figure : g.Keys()) {
      const GateFigure* f = FindGateFigure(figure);
      if (!f) {
        std::vector<std::string> names;
        for (const GateFigure& gf : GateFigures()) names.push_back(gf.name);
        g.Fail(g.Raw(figure), figure, "not a gate figure (did you mean '" + NearestOf(figure, names) + "'?)");
      }
      if (figure == "vs_baseline" && !p.FindVariant("baseline")) g.Fail(g.Raw(figure), figure, "needs a variant named baseline");
      out[variant].push_back({figure, g.Required<double>(figure)});
    }
    g.Done();
  }
  gates.Done();
  return out;
}

}  // namespace

Profile ParseProfile(const std::string& text, const std::string& path) {
  const YAML::Node root = ParseYaml(text, path);
  YamlMap top(root, "", path);
  top.ExpectMap();
  Profile p;
  p.path = path;
  p.text = text;
  p.name = top.Required<std::string>("profile");
  if (!ValidName(p.name)) top.Fail(top.Raw("profile"), "profile", "expected a name of letters, digits, '_' and '-'");
  top.Get("description", &p.description);
  top.Get("seeds", &p.seeds);
  if (p.seeds < 1) top.Fail(top.Raw("seeds"), "seeds", "expected at least 1");
  top.Get("spp", &p.spp);
  if (p.spp < 1) top.Fail(top.Raw("spp"), "spp", "expected at least 1 sample a pixel");

  YamlMap variants = top.Child("variants");
  for (const std::string& name : variants.Keys()) {
    YamlMap v = variants.Child(name);
    if (!ValidName(name)) variants.Fail(variants.Raw(name), name, "expected a variant name of letters, digits, '_' and '-'");
    Variant variant;
    variant.name = name;
    variant.run_args = v.Required<std::vector<std::string>>("run");
    v.Get("about", &variant.about);
    for (const std::string& a : variant.run_args) {
      if (a == "-o" || a == "--output" || a == "-q" || a == "--quiet") {
        v.Fail(v.Raw("run"), "run", "'" + a + "' is the suite's to set");
      }
    }
    v.Done();
    p.variants.push_back(variant);
  }
  if (p.variants.empty()) top.Fail(top.Raw("variants"), "variants", "expected at least one variant");
  std::vector<std::string> default_variants;
  if (top.Has("default_variants")) {
    default_variants = top.Required<std::vector<std::string>>("default_variants");
    CheckVariantNames(top, "default_variants", default_variants, p);
  } else {
    default_variants = VariantNames(p);
  }

  const fs::path base = fs::path(path).parent_path();
  for (YamlMap s : top.Items("scenes")) {
    s.ExpectMap();
    SuiteScene scene;
    scene.name = s.Required<std::string>("name");
    if (!ValidName(scene.name)) s.Fail(s.Raw("name"), "name", "expected a scene name of letters, digits, '_' and '-'");
    if (p.FindScene(scene.name)) s.Fail(s.Raw("name"), "name", "'" + scene.name + "' is listed twice");
    std::string file = "../" + scene.name + ".yaml";
    s.Get("scene", &file);
    scene.scene_file = (fs::path(file).is_absolute() ? fs::path(file) : base / file).lexically_normal().string();
    if (!fs::is_regular_file(scene.scene_file)) {
      s.Fail(s.Has("scene") ? s.Raw("scene") : s.Raw("name"), "scene", "no scene file " + scene.scene_file);
    }
    s.Get("fps", &scene.fps);
    s.Get("start", &scene.start_s);
    s.Get("end", &scene.end_s);
    s.Get("spp", &scene.spp);
    if (scene.fps && *scene.fps <= 0) s.Fail(s.Raw("fps"), "fps", "expected a frame rate > 0");
    if (scene.start_s && *scene.start_s < 0) s.Fail(s.Raw("start"), "start", "expected seconds >= 0");
    if (scene.end_s && *scene.end_s <= scene.start_s.value_or(0.0)) s.Fail(s.Raw("end"), "end", "expected seconds after start");
    if (scene.spp && *scene.spp < 1) s.Fail(s.Raw("spp"), "spp", "expected at least 1 sample a pixel");
    scene.variants = default_variants;
    if (s.Has("variants")) {
      scene.variants = s.Required<std::vector<std::string>>("variants");
      CheckVariantNames(s, "variants", scene.variants, p);
    }
    if (s.Has("gates")) {
      YamlMap gates = s.Child("gates");
      scene.gates = ReadGates(gates, scene.variants, p, "not a variant run on this scene");
    }
    s.Done();
    p.scenes.push_back(scene);
  }
  if (p.scenes.empty()) top.Fail(top.Raw("scenes"), "scenes", "expected at least one scene");
  if (top.Has("overall_gates")) {
    YamlMap gates = top.Child("overall_gates");
    p.overall_gates = ReadGates(gates, VariantNames(p), p, "not a variant of the profile");
  }
  top.Done();
  return p;
}

Profile ReadProfile(const std::string& path) { return ParseProfile(ReadFile(path), path); }

std::string ResolveProfilePath(const std::string& name_or_path, const std::string& source_dir) {
  if (name_or_path.find('/') != std::string::npos ||
      (name_or_path.size() > 5 && name_or_path.compare(name_or_path.size() - 5, 5, ".yaml") == 0)) {
    return name_or_path;
  }
  return (fs::path(source_dir) / "scenes" / "profiles" / (name_or_path + ".yaml")).string();
}

}  // namespace mhslam::suite
