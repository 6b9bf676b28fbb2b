// MergeSuite: tables, gates, summary and plots over the job outputs of a suite.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <set>
#include <thread>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "eval/pose_error.h"
#include "eval/statistics.h"
#include "eval/tables.h"
#include "suite/process.h"
#include "suite/suite.h"

namespace mhslam::suite {
namespace fs = std::filesystem;
namespace {

using Json = nlohmann::json;

struct RunRecord {
  std::string scene, variant;
  int seed = 1;
  std::string run_dir, seed_dir, status, error;
  Json job;
  std::optional<Json> metrics;
};

// What the runs cover, for the index (a profile's description names what it asks for;
// --seeds and --variants may ask less): "seeds 1-3; variants baseline, semantic".
std::string RunSetText(const std::vector<RunRecord>& runs, const std::vector<std::string>& variants) {
  std::set<int> seeds;
  for (const RunRecord& r : runs) seeds.insert(r.seed);
  std::string text = seeds.size() == 1 ? "seed " : "seeds ";
  if (!seeds.empty()) {
    const bool contiguous = *seeds.rbegin() - *seeds.begin() + 1 == static_cast<int>(seeds.size());
    if (contiguous && seeds.size() > 1) {
      text += std::to_string(*seeds.begin()) + "-" + std::to_string(*seeds.rbegin());
    } else {
      std::string list;
      for (int seed : seeds) list += (list.empty() ? "" : ", ") + std::to_string(seed);
      text += list;
    }
  }
  text += "; variants ";
  for (size_t i = 0; i < variants.size(); ++i) text += (i ? ", " : "") + variants[i];
  return text;
}

struct Key {
  std::string scene, variant;
  bool operator<(const Key& o) const { return std::tie(scene, variant) < std::tie(o.scene, o.variant); }
};

// A figure's value over the seeds of one (scene, variant): the mean, or why it is absent.
struct Value {
  std::optional<double> mean, std;
  std::string absent;  // the reason when !mean
};

std::optional<double> At(const Json& j, std::initializer_list<const char*> path) {
  const Json* node = &j;
  for (const char* k : path) {
    if (!node->is_object() || !node->contains(k)) return std::nullopt;
    node = &(*node)[k];
  }
  if (!node->is_number()) return std::nullopt;
  return node->get<double>();
}

// vs_baseline: a variant's SE(3) ATE RMSE against the baseline's of the same scene, each
// over the frames both runs of a seed tracked (the two may be lost in different places);
// the mean over the seeds both ran, as a ratio minus 1. `common` is the mean share of
// the variant's tracked frames the comparison covers. `per_seed` keeps each seed's own
// ratio minus 1: whether a mean change is the scene's or one seed's (a run that loses
// its map at one turn moves a three-seed mean by hundreds of percent).
struct Paired {
  Value vs;                              // the ratio minus 1, or why it is absent
  double mine_m = 0.0, base_m = 0.0;     // mean RMSEs over the common frames
  double common = 0.0;
  std::vector<std::pair<int, double>> per_seed;  // (seed, ratio minus 1), seeds in run order
};
Paired VsBaseline(const std::vector<const RunRecord*>& mine, const std::vector<const RunRecord*>& base) {
  Paired p;
  auto absent = [&](const std::string& why) {
    p.vs = Value{std::nullopt, std::nullopt, why};
    return p;
  };
  if (mine.empty()) return absent("no run");
  if (base.empty()) return absent("baseline: no run");
  double sum_mine = 0.0, sum_base = 0.0, share = 0.0;
  int n = 0;
  for (const RunRecord* r : mine) {
    const auto b = std::find_if(base.begin(), base.end(), [&](const RunRecord* x) { return x->seed == r->seed; });
    if (b == base.end()) continue;
    if (!r->metrics || !(*b)->metrics) {
      const RunRecord* bad = !r->metrics ? r : *b;
      return absent(std::string(bad == r ? "" : "baseline: ") + "seed " + std::to_string(bad->seed) + " " + bad->status +
                    (bad->error.empty() ? "" : ": " + bad->error));
    }
    const std::string gt = (fs::path(r->seed_dir) / "groundtruth.txt").string();
    const std::string ta = (fs::path(r->run_dir) / "trajectory.txt").string();
    const std::string tb = (fs::path((*b)->run_dir) / "trajectory.txt").string();
    try {
      const Trajectory est = ReadTrajectory(ta);
      eval::AteOptions o;
      o.keep_trajectories = false;
      const eval::CommonAte c = eval::ComputeAteOverCommonPoses(ReadTrajectory(gt), est, ReadTrajectory(tb), o, gt, ta, tb);
      sum_mine += c.a.stats.rmse;
      sum_base += c.b.stats.rmse;
      if (c.b.stats.rmse > 0.0) p.per_seed.emplace_back(r->seed, c.a.stats.rmse / c.b.stats.rmse - 1.0);
      share += est.size() ? static_cast<double>(c.common) / static_cast<double>(est.size()) : 0.0;
      ++n;
    } catch (const InputError& e) {
      return absent("seed " + std::to_string(r->seed) + ": " + e.message());
    }
  }
  if (n == 0) return absent("no seed with both runs");
  if (!(sum_base > 0.0)) return absent("the baseline's RMSE is 0");
  p.mine_m = sum_mine / n;
  p.base_m = sum_base / n;
  p.common = share / n;
  p.vs = Value{sum_mine / sum_base - 1.0, 0.0, ""};
  return p;
}

// The figure of one run's metrics.json (GateFigures() names, vs_baseline aside).
std::optional<double> RunFigure(const Json& m, const std::string& figure) {
  if (figure == "ate_rmse_m") return At(m, {"ate", "se3", "rmse"});
  if (figure == "ate_std_m") return At(m, {"ate", "se3", "std"});
  if (figure == "ate_path_percent") return At(m, {"ate", "se3_percent_of_path"});
  if (figure == "tracked_min") return At(m, {"tracked_ratio"});
  if (figure == "marker_position_median_m") return At(m, {"markers", "position_m", "median"});
  if (figure == "wall_angle_median_deg") return At(m, {"walls", "truth", "median_angle_deg"});
  if (figure == "wall_offset_median_m") return At(m, {"walls", "truth", "median_offset_m"});
  if (figure == "wall_recall_min") return At(m, {"walls", "truth", "recall"});
  if (figure == "wall_labelled_recall_min") return At(m, {"walls", "truth", "recall_labelled"});
  if (figure == "wall_precision_min") return At(m, {"walls", "truth", "precision"});
  if (figure == "room_centre_median_m") return At(m, {"rooms", "truth", "median_centre_m"});
  if (figure == "room_recall_min") return At(m, {"rooms", "truth", "recall"});
  if (figure == "room_labelled_recall_min") return At(m, {"rooms", "truth", "recall_labelled"});
  if (figure == "room_precision_min") return At(m, {"rooms", "truth", "precision"});
  if (figure == "scale_p5_min") return At(m, {"scale_per_m", "p5"});
  if (figure == "scale_p95_max") return At(m, {"scale_per_m", "p95"});
  if (figure == "scale_median") return At(m, {"scale_per_m", "median"});
  if (figure == "walls_mapped") return At(m, {"walls", "map"});
  if (figure == "rooms_mapped") return At(m, {"rooms", "map"});
  if (figure == "wall_lidar_angle_median_deg") return At(m, {"walls", "lidar", "median_angle_deg"});
  if (figure == "wall_lidar_offset_median_m") return At(m, {"walls", "lidar", "median_offset_m"});
  if (figure == "wall_lidar_rms_median_m") return At(m, {"walls", "lidar", "median_rms_m"});
  if (figure == "wall_matched") {
    const Json* t = m.contains("walls") ? &m["walls"]["truth"] : nullptr;
    if (!t || !t->is_object()) return std::nullopt;
    return static_cast<double>(t->at("matched").size());
  }
  if (figure == "wall_truth") return At(m, {"walls", "truth", "reference_walls"});
  if (figure == "wall_reached") return At(m, {"walls", "truth", "reached_walls"});
  if (figure == "room_matched") {
    const Json* t = m.contains("rooms") ? &m["rooms"]["truth"] : nullptr;
    if (!t || !t->is_object()) return std::nullopt;
    return static_cast<double>(t->at("matched").size());
  }
  if (figure == "room_truth") return At(m, {"rooms", "truth", "reference_rooms"});
  if (figure == "room_reached") return At(m, {"rooms", "truth", "reached_rooms"});
  if (figure == "room_lidar_centre_median_m") return At(m, {"rooms", "lidar", "median_centre_m"});
  return std::nullopt;
}

Value MeanOver(const std::vector<const RunRecord*>& runs, const std::string& figure) {
  Value v;
  if (runs.empty()) {
    v.absent = "no run";
    return v;
  }
  std::vector<double> xs;
  for (const RunRecord* r : runs) {
    if (!r->metrics) {
      v.absent = "seed " + std::to_string(r->seed) + " " + r->status + (r->error.empty() ? "" : ": " + r->error);
      return v;
    }
    const auto x = RunFigure(*r->metrics, figure);
    if (!x) {
      v.absent = "absent in seed " + std::to_string(r->seed);
      return v;
    }
    xs.push_back(*x);
  }
  double s = 0.0;
  for (double x : xs) s += x;
  const double mean = s / xs.size();
  double ss = 0.0;
  for (double x : xs) ss += (x - mean) * (x - mean);
  v.mean = mean;
  v.std = xs.size() > 1 ? std::sqrt(ss / (xs.size() - 1)) : 0.0;
  return v;
}

std::string Fixed(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

std::string Cell(const Value& v, double scale, int digits) {
  return v.mean ? Fixed(*v.mean * scale, digits) : "–";
}

std::string FirstLine(const std::string& path, const std::string& prefix) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(prefix, 0) == 0) return line;
  }
  return "";
}

Json MachineJson() {
  char host[256] = {0};
  ::gethostname(host, sizeof(host) - 1);
  std::string cpu = FirstLine("/proc/cpuinfo", "model name");
  if (auto p = cpu.find(':'); p != std::string::npos) cpu = cpu.substr(p + 2);
  std::string os = FirstLine("/etc/os-release", "PRETTY_NAME=");
  if (!os.empty()) os = os.substr(12);
  os.erase(std::remove(os.begin(), os.end(), '"'), os.end());
  return {{"host", host}, {"cpus", std::thread::hardware_concurrency()}, {"cpu", cpu}, {"os", os}};
}


// The runs of one suite output folder.
void CollectRuns(const std::string& dir, std::vector<RunRecord>* runs) {
  const fs::path root = fs::path(dir) / "runs";
  if (!fs::is_directory(root)) return;
  std::vector<fs::path> jobs;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_regular_file() && e.path().filename() == "job.json") jobs.push_back(e.path());
  }
  std::sort(jobs.begin(), jobs.end());
  for (const fs::path& p : jobs) {
    RunRecord r;
    try {
      r.job = Json::parse(ReadFile(p.string()));
      r.scene = r.job.at("scene").get<std::string>();
      r.variant = r.job.at("variant").get<std::string>();
      r.seed = r.job.at("seed").get<int>();
      r.status = r.job.value("status", "unknown");
      r.error = r.job.value("error", "");
    } catch (const Json::exception& e) {
      throw InputError(p.string(), 0, std::string("not a job.json of mhslam suite: ") + e.what());
    }
    r.run_dir = p.parent_path().string();
    r.seed_dir = p.parent_path().parent_path().string();
    const fs::path metrics = p.parent_path() / "metrics.json";
    if (r.status == "ok") {
      if (!fs::is_regular_file(metrics)) {
        r.status = "failed";
        r.error = "metrics.json missing";
      } else {
        try {
          r.metrics = Json::parse(ReadFile(metrics.string()));
        } catch (const Json::exception& e) {
          throw InputError(metrics.string(), 0, std::string("not valid JSON: ") + e.what());
        }
      }
    }
    runs->push_back(std::move(r));
  }
}

struct GateResult {
  std::string scene, variant, figure;
  double bound = 0.0;
  Value value;
  bool passed = false;
  std::string text;  // the verdict line
};

std::string FormatFigure(const std::string& figure, double v) {
  if (figure == "vs_baseline") return (v >= 0 ? "+" : "") + Fixed(100.0 * v, 1) + " %";
  if (figure == "tracked_min" || figure.find("recall") != std::string::npos || figure.find("precision") != std::string::npos) {
    return Fixed(100.0 * v, 1) + " %";
  }
  if (figure.size() > 2 && figure.compare(figure.size() - 2, 2, "_m") == 0) return Fixed(v, 4) + " m";
  if (figure.find("_deg") != std::string::npos) return Fixed(v, 2) + " deg";
  return Fixed(v, 3);
}

// The verdict and its line.
void Judge(GateResult* r) {
  const GateFigure* f = FindGateFigure(r->figure);
  const std::string what = r->scene + " " + r->variant + " " + r->figure;
  if (!r->value.mean) {
    r->passed = false;
    r->text = what + ": not measured (" + r->value.absent + ")";
    return;
  }
  r->passed = f->lower_is_better ? *r->value.mean <= r->bound : *r->value.mean >= r->bound;
  r->text = what + " = " + FormatFigure(r->figure, *r->value.mean) +
            (r->passed ? (f->lower_is_better ? " <= " : " >= ") : (f->lower_is_better ? " > " : " < ")) +
            FormatFigure(r->figure, r->bound) + (r->passed ? "" : " (bound crossed)");
}

}  // namespace

bool SourceDirty(const std::string& src, const std::vector<std::string>& dirs, const std::string& out_dir) {
  const std::string top = CommandOutput("git -C " + ShellQuote(src) + " rev-parse --show-toplevel 2>/dev/null");
  std::string command = "git -C " + ShellQuote(src) + " status --porcelain --untracked-files=no";
  if (!top.empty()) {
    std::error_code ec;
    const fs::path root = fs::weakly_canonical(top, ec);
    std::vector<std::string> own = dirs;
    own.push_back(out_dir);
    command += " -- " + ShellQuote(root.string());
    for (const std::string& d : own) {
      const fs::path p = fs::weakly_canonical(fs::absolute(d), ec);
      const fs::path rel = p.lexically_relative(root);
      if (ec || rel.empty() || *rel.begin() == "..") continue;  // outside the tree: a pathspec there is an error
      command += " " + ShellQuote(":(exclude)" + p.string());
    }
  }
  return !CommandOutput(command + " 2>/dev/null").empty();
}

MergeOutcome MergeSuite(const std::vector<std::string>& dirs, const std::string& out_dir, const Profile* profile_in,
                        const MergeOptions& options) {
  MHSLAM_CHECK(!dirs.empty(), "no folder to merge");
  // The profile and the jobs that were asked for.
  std::optional<Profile> recorded;
  std::set<std::tuple<std::string, std::string, int>> expected;
  for (const std::string& dir : dirs) {
    if (!fs::is_directory(dir)) throw InputError(dir, 0, "not a folder (expected a suite output folder)");
    const std::string suite_json = (fs::path(dir) / "suite.json").string();
    if (!fs::is_regular_file(suite_json)) continue;
    Json s;
    try {
      s = Json::parse(ReadFile(suite_json));
      for (const Json& j : s.at("jobs")) {
        expected.insert({j.at("scene").get<std::string>(), j.at("variant").get<std::string>(), j.at("seed").get<int>()});
      }
      if (!profile_in && !recorded) {
        recorded = ParseProfile(s.at("profile").at("text").get<std::string>(), s.at("profile").at("path").get<std::string>());
      }
    } catch (const Json::exception& e) {
      throw InputError(suite_json, 0, std::string("not a suite.json of mhslam suite: ") + e.what());
    }
  }
  if (!profile_in && !recorded) {
    throw InputError(dirs[0], 0, "no suite.json in the folders: give the profile (--profile)");
  }
  const Profile& profile = profile_in ? *profile_in : *recorded;

  std::vector<RunRecord> runs;
  for (const std::string& dir : dirs) CollectRuns(dir, &runs);
  std::map<std::tuple<std::string, std::string, int>, const RunRecord*> by_job;
  for (const RunRecord& r : runs) {
    const auto k = std::make_tuple(r.scene, r.variant, r.seed);
    if (by_job.count(k)) {
      throw InputError(r.run_dir, 0, "the run " + r.scene + " " + r.variant + " s" + std::to_string(r.seed) +
                                         " is also in " + by_job[k]->run_dir + " (merge each job once)");
    }
    by_job[k] = &r;
  }

  MergeOutcome outcome;
  std::vector<std::string> missing;
  for (const auto& e : expected) {
    if (!by_job.count(e)) missing.push_back(std::get<0>(e) + " " + std::get<1>(e) + " s" + std::to_string(std::get<2>(e)));
  }
  outcome.missing = missing.size();
  outcome.runs = runs.size();
  std::map<Key, std::vector<const RunRecord*>> cells;
  for (const auto& kv : by_job) {
    cells[{std::get<0>(kv.first), std::get<1>(kv.first)}].push_back(kv.second);
    if (!kv.second->metrics) ++outcome.failed;
  }
  for (const auto& e : expected) cells[{std::get<0>(e), std::get<1>(e)}];  // missing cells exist, empty

  // Scenes in profile order, variants in profile order.
  std::vector<std::string> scenes, variants;
  for (const SuiteScene& s : profile.scenes) {
    for (const auto& kv : cells) {
      if (kv.first.scene == s.name) {
        scenes.push_back(s.name);
        break;
      }
    }
  }
  for (const auto& kv : cells) {
    if (!profile.FindScene(kv.first.scene)) throw InputError(dirs[0], 0, "runs of scene '" + kv.first.scene + "', which profile " + profile.name + " does not have");
  }
  for (const Variant& v : profile.variants) {
    for (const auto& kv : cells) {
      if (kv.first.variant == v.name) {
        variants.push_back(v.name);
        break;
      }
    }
  }
  auto runs_of = [&](const std::string& scene, const std::string& variant) -> const std::vector<const RunRecord*>* {
    auto it = cells.find({scene, variant});
    return it == cells.end() ? nullptr : &it->second;
  };
  std::map<Key, Paired> paired_cache;  // VsBaseline reads trajectories: once per (scene, variant)
  auto paired = [&](const std::string& scene, const std::string& variant) -> const Paired* {
    const auto* rs = runs_of(scene, variant);
    const auto* base_runs = runs_of(scene, "baseline");
    if (!rs || !base_runs) return nullptr;
    const Key key{scene, variant};
    auto it = paired_cache.find(key);
    if (it == paired_cache.end()) it = paired_cache.emplace(key, VsBaseline(*rs, *base_runs)).first;
    return &it->second;
  };
  auto value = [&](const std::string& scene, const std::string& variant, const std::string& figure) {
    const auto* rs = runs_of(scene, variant);
    if (!rs) return Value{std::nullopt, std::nullopt, "not run"};
    if (figure != "vs_baseline") return MeanOver(*rs, figure);
    const Paired* p = paired(scene, variant);
    return p ? p->vs : Value{std::nullopt, std::nullopt, "the baseline was not run"};
  };

  // Gates.
  std::vector<GateResult> gates;
  for (const std::string& scene : scenes) {
    const SuiteScene& s = *profile.FindScene(scene);
    for (const std::string& variant : s.variants) {  // in the profile's order
      auto it = s.gates.find(variant);
      if (it == s.gates.end() || !runs_of(scene, variant)) continue;  // no gate, or not asked for (--variants)
      for (const Gate& g : it->second) {
        GateResult r;
        r.scene = scene, r.variant = variant, r.figure = g.figure, r.bound = g.bound;
        r.value = value(scene, variant, g.figure);
        Judge(&r);
        if (!r.passed) outcome.gate_failures.push_back(r.text);
        gates.push_back(r);
      }
    }
  }

  // Overall gates: the mean of a figure over every scene the variant ran on.
  for (const Variant& var : profile.variants) {
    auto it = profile.overall_gates.find(var.name);
    if (it == profile.overall_gates.end()) continue;
    std::vector<std::string> ran;
    for (const std::string& scene : scenes) {
      if (runs_of(scene, var.name)) ran.push_back(scene);
    }
    if (ran.empty()) continue;
    auto mean_of = [&](const std::string& variant, const std::string& figure) {
      double sum = 0.0;
      for (const std::string& scene : ran) {
        const Value x = value(scene, variant, figure);
        if (!x.mean) return Value{std::nullopt, std::nullopt, scene + " " + variant + ": " + x.absent};
        sum += *x.mean;
      }
      return Value{sum / static_cast<double>(ran.size()), 0.0, ""};
    };
    for (const Gate& g : it->second) {
      GateResult r;
      r.scene = "mean of " + std::to_string(ran.size()) + " scenes";
      r.variant = var.name, r.figure = g.figure, r.bound = g.bound;
      if (g.figure == "vs_baseline") {
        // the mean RMSEs over the scenes, each scene's over the frames both modes tracked
        double mine = 0.0, base = 0.0;
        r.value = Value{0.0, 0.0, ""};
        for (const std::string& scene : ran) {
          const Paired* p = paired(scene, var.name);
          if (!p || !p->vs.mean) {
            r.value = Value{std::nullopt, std::nullopt, scene + " " + var.name + ": " + (p ? p->vs.absent : "no baseline")};
            break;
          }
          mine += p->mine_m;
          base += p->base_m;
        }
        if (r.value.mean) r.value.mean = base > 0.0 ? mine / base - 1.0 : 0.0;
      } else {
        r.value = mean_of(var.name, g.figure);
      }
      Judge(&r);
      if (!r.passed) outcome.gate_failures.push_back(r.text);
      gates.push_back(r);
    }
  }

  fs::create_directories(out_dir);
  auto out = [&](const std::string& name) { return (fs::path(out_dir) / name).string(); };

  // Table II (baseline and semantic).
  std::vector<eval::RunRow> rows, all_rows;
  for (const RunRecord& r : runs) {
    if (!r.metrics) continue;
    const eval::RunRow row = eval::ReadRunRow((fs::path(r.run_dir) / "metrics.json").string());
    all_rows.push_back(row);
    if (r.variant == "baseline" || r.variant == "semantic") rows.push_back(row);
  }
  if (rows.empty()) rows = all_rows;
  const std::string ate_md = eval::FormatAteTable(rows, eval::TableFormat::kMarkdown);
  WriteFileAtomic(out("ate.md"), ate_md);
  WriteFileAtomic(out("ate.csv"), eval::FormatAteTable(rows, eval::TableFormat::kCsv));
  WriteFileAtomic(out("ate.tex"), eval::FormatAteTable(rows, eval::TableFormat::kLatex));

  // Ablations: every variant against the baseline.
  std::string ablation = "| Scene |";
  std::string rule = "|---|";
  for (const std::string& v : variants) ablation += " " + v + " RMSE (m) |" + (v == "baseline" ? "" : " vs baseline |"), rule += v == "baseline" ? "---:|" : "---:|---:|";
  ablation += "\n" + rule + "\n";
  std::map<std::string, std::vector<double>> ratios;
  for (const std::string& scene : scenes) {
    ablation += "| " + scene + " |";
    for (const std::string& v : variants) {
      const Value rmse = value(scene, v, "ate_rmse_m");
      ablation += " " + Cell(rmse, 1.0, 3) + (rmse.mean && rmse.std && *rmse.std > 0 ? " ± " + Fixed(*rmse.std, 3) : "") + " |";
      if (v == "baseline") continue;
      const Value vs = value(scene, v, "vs_baseline");
      const Paired* p = paired(scene, v);
      ablation += " " + (vs.mean ? FormatFigure("vs_baseline", *vs.mean) + " (" + Fixed(100.0 * p->common, 0) + " %)" : std::string("–")) + " |";
      if (vs.mean) ratios[v].push_back(*vs.mean);
    }
    ablation += "\n";
  }
  ablation += "| mean change |";
  for (const std::string& v : variants) {
    if (v == "baseline") {
      ablation += " |";
      continue;
    }
    const auto& rs = ratios[v];
    double s = 0.0;
    for (double x : rs) s += x;
    ablation += " | " + (rs.empty() ? std::string("–") : FormatFigure("vs_baseline", s / rs.size())) + " |";
  }
  ablation += "\n\nvs baseline: the variant's SE(3) ATE RMSE against the baseline's, both over the frames both "
              "runs tracked (in brackets: their share of the variant's tracked frames); the RMSE columns are each "
              "run's own, over the frames it tracked.\n";
  // Seed by seed: the same comparison for each seed on its own.
  std::string by_seed;
  for (const std::string& scene : scenes) {
    for (const std::string& v : variants) {
      const Paired* p = v == "baseline" ? nullptr : paired(scene, v);
      if (!p || !p->vs.mean || p->per_seed.size() < 2) continue;  // as the mean: every seed of both, or none
      std::vector<double> changes;
      std::string list;
      int better = 0;
      for (const auto& [seed, change] : p->per_seed) {
        list += (list.empty() ? "" : ", ") + std::string("s") + std::to_string(seed) + " " + FormatFigure("vs_baseline", change);
        changes.push_back(change);
        better += change < 0.0 ? 1 : 0;
      }
      by_seed += "| " + scene + " | " + v + " | " + list + " | " + std::to_string(better) + " of " +
                 std::to_string(changes.size()) + " | " + FormatFigure("vs_baseline", eval::ComputeStatistics(changes).median) + " |\n";
    }
  }
  if (!by_seed.empty()) {
    ablation += "\n| Scene | Variant | vs baseline, seed by seed | seeds better | median |\n|---|---|---|---:|---:|\n" +
                by_seed +
                "\nSeed by seed: each seed's variant against the same seed's baseline, over the frames both tracked; "
                "the mean change above is the ratio of the mean RMSEs, which one seed's failure can carry.\n";
  }
  WriteFileAtomic(out("ablation.md"), ablation);

  // Walls and rooms (as `mhslam eval table --kind walls|rooms`).
  std::vector<eval::MapRow> map_rows;
  for (const RunRecord& r : runs) {
    if (r.metrics) map_rows.push_back(eval::ReadMapRow((fs::path(r.run_dir) / "metrics.json").string()));
  }
  const std::string walls = eval::FormatWallTable(map_rows, eval::TableFormat::kMarkdown);
  const std::string rooms = eval::FormatRoomTable(map_rows, eval::TableFormat::kMarkdown);
  WriteFileAtomic(out("walls.md"), walls);
  WriteFileAtomic(out("rooms.md"), rooms);

  std::string gates_md = "| Scene | Variant | Figure | Value | Bound | Verdict |\n|---|---|---|---:|---:|---|\n";
  for (const GateResult& g : gates) {
    const GateFigure* f = FindGateFigure(g.figure);
    gates_md += "| " + g.scene + " | " + g.variant + " | " + g.figure + " | " +
                (g.value.mean ? FormatFigure(g.figure, *g.value.mean) : "– (" + g.value.absent + ")") + " | " +
                (f->lower_is_better ? "≤ " : "≥ ") + FormatFigure(g.figure, g.bound) + " | " +
                (g.passed ? "pass" : "**FAIL**") + " |\n";
  }
  WriteFileAtomic(out("gates.md"), gates_md);

  // summary.json
  Json summary;
  summary["version"] = 1;
  summary["profile"] = {{"name", profile.name}, {"path", profile.path}};
  const std::string src = options.source_dir.empty() ? "." : options.source_dir;
  const std::string commit = CommandOutput("git -C " + ShellQuote(src) + " rev-parse HEAD 2>/dev/null");
  summary["commit"] = commit.empty() ? Json(nullptr) : Json(commit);
  summary["commit_dirty"] = SourceDirty(src, dirs, out_dir);
  summary["date"] = UtcNow();
  summary["machine"] = MachineJson();
  static const std::vector<std::string> kFigures = {
      "ate_rmse_m", "ate_std_m", "ate_path_percent", "tracked_min", "scale_median", "scale_p5_min", "scale_p95_max",
      "marker_position_median_m", "walls_mapped",
      "wall_matched", "wall_truth", "wall_reached", "wall_angle_median_deg", "wall_offset_median_m", "wall_precision_min",
      "wall_recall_min", "wall_labelled_recall_min", "wall_lidar_angle_median_deg", "wall_lidar_offset_median_m", "wall_lidar_rms_median_m",
      "rooms_mapped", "room_matched", "room_truth", "room_reached", "room_centre_median_m", "room_precision_min", "room_recall_min",
      "room_labelled_recall_min",
      "room_lidar_centre_median_m"};
  Json jruns = Json::array();
  for (const RunRecord& r : runs) {
    Json f = Json::object();
    if (r.metrics) {
      for (const std::string& name : kFigures) {
        if (auto x = RunFigure(*r.metrics, name)) f[name] = *x;
      }
    }
    jruns.push_back({{"scene", r.scene}, {"variant", r.variant}, {"seed", r.seed}, {"status", r.status},
                     {"error", r.error}, {"dir", r.run_dir}, {"figures", f},
                     {"seconds", r.job.contains("seconds") ? r.job["seconds"] : Json(nullptr)},
                     {"host", r.job.value("host", "")}});
  }
  summary["runs"] = jruns;
  Json jcells = Json::array();
  for (const std::string& scene : scenes) {
    for (const std::string& v : variants) {
      const auto* rs = runs_of(scene, v);
      if (!rs) continue;
      Json f = Json::object();
      for (const std::string& name : kFigures) {
        const Value x = value(scene, v, name);
        if (x.mean) f[name] = {{"mean", *x.mean}, {"std", *x.std}};
      }
      const Value vs = value(scene, v, "vs_baseline");
      if (vs.mean && v != "baseline") {
        const Paired* p = paired(scene, v);
        Json per_seed = Json::array();
        for (const auto& [seed, change] : p->per_seed) per_seed.push_back({{"seed", seed}, {"change", change}});
        f["vs_baseline"] = {{"mean", *vs.mean}, {"common_share", p->common}, {"rmse_common_m", p->mine_m},
                            {"baseline_rmse_common_m", p->base_m}, {"per_seed", per_seed}};
      }
      jcells.push_back({{"scene", scene}, {"variant", v}, {"runs", rs->size()}, {"figures", f}});
    }
  }
  summary["cells"] = jcells;
  Json jgates = Json::array();
  for (const GateResult& g : gates) {
    jgates.push_back({{"scene", g.scene}, {"variant", g.variant}, {"figure", g.figure}, {"bound", g.bound},
                      {"value", g.value.mean ? Json(*g.value.mean) : Json(nullptr)}, {"passed", g.passed},
                      {"text", g.text}});
  }
  summary["gates"] = jgates;
  summary["missing"] = missing;
  summary["failed"] = outcome.failed;
  summary["passed"] = outcome.Passed();
  WriteFileAtomic(out("summary.json"), summary.dump(1) + "\n");

  // Plots: per scene (seed 1), then the suite's.
  std::vector<std::string> plotted;
  std::map<std::string, std::string> mapped;  // scene -> the variant whose map was drawn
  if (options.plots && !scenes.empty()) {
    fs::create_directories(out("plots"));
    const std::string python = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
    const std::string scripts = (fs::path(options.source_dir.empty() ? "." : options.source_dir) / "scripts").string();
    for (const std::string& scene : scenes) {
      std::vector<std::string> argv = {python, scripts + "/plot.py"};
      // The first seed's runs of every variant (each seed's runs share one folder).
      std::string seed_dir;
      std::vector<std::string> run_dirs;
      const RunRecord* shown = nullptr;  // the map drawn: the semantic run, else the first
      for (const std::string& v : variants) {
        const auto* rs = runs_of(scene, v);
        if (!rs) continue;
        for (const RunRecord* r : *rs) {
          if (r->seed == (*rs)[0]->seed && r->metrics &&
              fs::is_regular_file(fs::path(r->run_dir) / "trajectory_aligned.txt")) {
            if (seed_dir.empty()) seed_dir = r->seed_dir;
            if (r->seed_dir != seed_dir) continue;
            run_dirs.push_back(r->run_dir);
            if (!shown || (r->variant == "semantic" && shown->variant != "semantic")) shown = r;
          }
        }
      }
      if (run_dirs.empty()) continue;
      argv.push_back(seed_dir);
      argv.insert(argv.end(), run_dirs.begin(), run_dirs.end());
      argv.insert(argv.end(), {"-o", out("plots/" + scene), "--title", scene});
      fs::create_directories(out("plots/" + scene));
      const std::string log = out("plots/plot.log");
      if (RunProcess(argv, log) == 0) {
        plotted.push_back(scene);
      } else {
        std::cerr << "suite: warning: the plots of " << scene << " failed; see " << log << "\n";
      }
      // The map, over the sequence's LiDAR cloud when it is still at hand.
      if (shown) {
        std::vector<std::string> view = {options.mhslam.empty() ? SelfExecutable() : options.mhslam, "view", shown->run_dir,
                                         "-o", out("plots/" + scene + "/map.png"), "--size", "1200x600",
                                         "--ground-truth", (fs::path(shown->seed_dir) / "groundtruth.txt").string()};
        const fs::path cloud = fs::path(shown->job.value("sequence", "")) / "lidar.pcd";
        if (shown->job.contains("sequence") && fs::is_regular_file(cloud)) view.insert(view.end(), {"--reference-cloud", cloud.string()});
        if (RunProcess(view, log) == 0) mapped[scene] = shown->variant;
        else std::cerr << "suite: warning: the map render of " << scene << " failed; see " << log << "\n";
      }
    }
    if (!scenes.empty() &&
        RunProcess({python, scripts + "/plot_suite.py", out("summary.json"), "-o", out("plots")}, out("plots/plot.log")) != 0) {
      std::cerr << "suite: warning: the suite plot failed; see " << out("plots/plot.log") << "\n";
    }
  }

  // index.md
  std::string index = "# mhslam suite: " + profile.name + "\n\n";
  if (!profile.description.empty()) index += profile.description + "\n\n";
  const Json& machine = summary["machine"];
  index += "Commit `" + (commit.empty() ? std::string("unknown") : commit.substr(0, 12)) + "`" +
           (summary["commit_dirty"].get<bool>() ? " (with local changes)" : "") + ", " + summary["date"].get<std::string>() +
           ", " + machine["host"].get<std::string>() + " (" + std::to_string(machine["cpus"].get<unsigned>()) + " × " +
           machine["cpu"].get<std::string>() + ", " + machine["os"].get<std::string>() + "). " + std::to_string(runs.size()) +
           " runs (" + RunSetText(runs, variants) + ")" + (outcome.failed ? ", " + std::to_string(outcome.failed) + " failed" : "") +
           (missing.empty() ? "" : ", " + std::to_string(missing.size()) + " missing") + ". Gates: " +
           (outcome.gate_failures.empty() ? std::string("all ") + std::to_string(gates.size()) + " passed"
                                          : std::to_string(outcome.gate_failures.size()) + " of " +
                                                std::to_string(gates.size()) + " failed") +
           ".\n\n";
  index += "## ATE (Table II form; SE(3) alignment, metres; the lower RMSE in bold)\n\n" + ate_md + "\n";
  if (variants.size() > 2 || (variants.size() == 2 && !(variants[0] == "baseline" && variants[1] == "semantic"))) {
    index += "## Variants (ablations) against the baseline\n\n";
    for (const std::string& v : variants) {
      const Variant* var = profile.FindVariant(v);
      std::string flags;
      for (const std::string& a : var->run_args) flags += (flags.empty() ? "" : " ") + a;
      index += "- `" + v + "`: `mhslam run " + flags + "`" + (var->about.empty() ? "" : " — " + var->about) + "\n";
    }
    index += "\n" + ablation + "\n";
  }
  index += "## Walls (against gt_map.yaml, and against the walls PCL extracts from the LiDAR cloud)\n\n" + walls + "\n";
  index += "## Rooms\n\n" + rooms + "\n";
  index += "## Gates\n\n" + gates_md + "\n";
  if (!missing.empty()) {
    index += "Missing runs: ";
    for (size_t i = 0; i < missing.size(); ++i) index += (i ? ", " : "") + missing[i];
    index += "\n\n";
  }
  std::string failures;
  for (const RunRecord& r : runs) {
    if (!r.metrics) failures += "- " + r.scene + " " + r.variant + " s" + std::to_string(r.seed) + ": " + r.status + (r.error.empty() ? "" : ": " + r.error) + "\n";
  }
  if (!failures.empty()) index += "## Failed runs\n\n" + failures + "\n";
  if (!plotted.empty()) {
    index += "## Plots\n\n";
    if (fs::is_regular_file(out("plots/rmse_by_sequence.png"))) index += "![ATE RMSE per sequence](plots/rmse_by_sequence.png)\n\n";
    for (const std::string& scene : plotted) {
      index += "### " + scene + "\n\n![ATE over time](plots/" + scene + "/ate_over_time.png) ![top view](plots/" + scene +
               "/top_down.png)\n\n";
      if (mapped.count(scene)) {
        index += "The map of the " + mapped[scene] + " run (seed 1): points by wall, markers, rooms, trajectory (blue) "
                 "over the ground truth and the LiDAR reference:\n\n![map](plots/" + scene + "/map.png)\n\n";
      }
    }
  }
  WriteFileAtomic(out("index.md"), index);

  for (const std::string& f : outcome.gate_failures) std::cerr << "suite: gate failed: " << f << "\n";
  for (const std::string& m : missing) std::cerr << "suite: missing run: " << m << "\n";
  for (const RunRecord& r : runs) {
    if (!r.metrics) std::cerr << "suite: failed run: " << r.scene << " " << r.variant << " s" << r.seed << ": " << r.error << "\n";
  }
  if (!options.quiet) std::cout << ate_md << std::flush;
  return outcome;
}

}  // namespace mhslam::suite
