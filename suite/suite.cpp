#include "suite/suite.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/trajectory_io.h"
#include "eval/run_metrics.h"
#include "suite/process.h"

namespace mhslam::suite {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string Number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

std::string Absolute(const std::string& p) { return fs::absolute(p).lexically_normal().string(); }

std::string CacheDir(const SuiteOptions& o) {
  return Absolute(o.cache_dir.empty() ? (fs::path(o.out_dir) / "sequences").string() : o.cache_dir);
}

int SppOf(const Profile& p, const SuiteScene& s) { return s.spp.value_or(p.spp); }

// The sequence folder's name says its form: frame rate, cut, samples a pixel, seed.
std::string SequenceName(const Profile& p, const SuiteScene& s, int seed) {
  std::string name = s.name;
  name += "_" + (s.fps ? Number(*s.fps) + "fps" : std::string("camfps"));
  if (s.start_s || s.end_s) name += "_" + Number(s.start_s.value_or(0.0)) + "-" + (s.end_s ? Number(*s.end_s) : "end") + "s";
  name += "_" + std::to_string(SppOf(p, s)) + "spp_s" + std::to_string(seed);
  return name;
}

struct JobPaths {
  std::string sequence, seed_dir, run_dir, log, job_json, metrics;
};

JobPaths PathsOf(const Profile& p, const SuiteScene& s, const Job& job, const SuiteOptions& o) {
  JobPaths j;
  j.sequence = (fs::path(CacheDir(o)) / SequenceName(p, s, job.seed)).string();
  j.seed_dir = (fs::path(Absolute(o.out_dir)) / "runs" / job.scene / ("s" + std::to_string(job.seed))).string();
  j.run_dir = (fs::path(j.seed_dir) / job.variant).string();
  j.log = j.run_dir + ".log";
  j.job_json = (fs::path(j.run_dir) / "job.json").string();
  j.metrics = (fs::path(j.run_dir) / "metrics.json").string();
  return j;
}

const SuiteScene& SceneOf(const Profile& p, const Job& job) {
  const SuiteScene* s = p.FindScene(job.scene);
  if (!s) throw InputError(p.path, 0, "no scene '" + job.scene + "' in the profile");
  return *s;
}

std::string Binary(const SuiteOptions& o) { return o.mhslam.empty() ? SelfExecutable() : o.mhslam; }

std::vector<std::string> RenderCommand(const Profile& p, const SuiteScene& s, const Job& job, const JobPaths& paths,
                                       const SuiteOptions& o) {
  std::vector<std::string> argv = {Binary(o), "render", Absolute(s.scene_file), "-o", paths.sequence,
                                   "--seed", std::to_string(job.seed), "--spp", std::to_string(SppOf(p, s)),
                                   "--grey", "--quiet"};
  if (s.fps) argv.insert(argv.end(), {"--fps", Number(*s.fps)});
  if (s.start_s) argv.insert(argv.end(), {"--start", Number(*s.start_s)});
  if (s.end_s) argv.insert(argv.end(), {"--end", Number(*s.end_s)});
  return argv;
}

std::vector<std::string> RunCommand(const Profile& p, const Job& job, const JobPaths& paths, const SuiteOptions& o) {
  const Variant* v = p.FindVariant(job.variant);
  if (!v) throw InputError(p.path, 0, "no variant '" + job.variant + "' in the profile");
  std::vector<std::string> argv = {Binary(o), "run", paths.sequence, "-o", paths.run_dir, "--quiet"};
  argv.insert(argv.end(), v->run_args.begin(), v->run_args.end());
  if (auto it = o.extra_run_args.find(job.variant); it != o.extra_run_args.end()) {
    argv.insert(argv.end(), it->second.begin(), it->second.end());
  }
  return argv;
}

// What a finished job's results depend on: its commands and the binary that ran them.
std::string JobKey(const std::vector<std::string>& render, const std::vector<std::string>& run) {
  std::string key = ShellCommand(render) + "\n" + ShellCommand(run);
  struct stat st {};
  if (::stat(run[0].c_str(), &st) == 0) {
    key += "\n" + std::to_string(st.st_size) + " " + std::to_string(st.st_mtim.tv_sec) + "." +
           std::to_string(st.st_mtim.tv_nsec);
  }
  return key;
}


std::optional<nlohmann::json> ReadJson(const std::string& path) {
  if (!fs::is_regular_file(path)) return std::nullopt;
  try {
    return nlohmann::json::parse(ReadFile(path));
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

volatile std::sig_atomic_t g_interrupted = 0;
volatile pid_t g_job_child = 0;  // the command a job is waiting for (to pass Ctrl-C on)

void OnSuiteInterrupt(int) { g_interrupted = 1; }
void OnJobInterrupt(int sig) {
  g_interrupted = 1;
  if (g_job_child > 0) ::kill(g_job_child, sig);
}

// A handler without SA_RESTART, so that a waitpid() blocked in the suite returns (EINTR)
// and the interrupt is passed on to the running jobs at once. Returns the old action.
struct sigaction Install(int sig, void (*handler)(int)) {
  struct sigaction action {}, old {};
  action.sa_handler = handler;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;
  ::sigaction(sig, &action, &old);
  return old;
}

int RunStep(const std::vector<std::string>& argv, const std::string& log) {
  const pid_t pid = StartProcess(argv, log);
  g_job_child = pid;
  const int rc = WaitProcess(pid);
  g_job_child = 0;
  return rc;
}

}  // namespace

std::string Job::Label() const { return scene + " " + variant + " s" + std::to_string(seed); }

std::vector<std::string> SceneVariants(const Profile& profile, const SuiteScene& scene, bool every_scene) {
  if (!every_scene) return scene.variants;
  std::vector<std::string> names;
  for (const Variant& v : profile.variants) names.push_back(v.name);
  return names;
}

std::vector<Job> ListJobs(const Profile& profile, const SuiteOptions& options) {
  for (const std::string& name : options.scenes) {
    if (!profile.FindScene(name)) {
      std::string names;
      for (const SuiteScene& s : profile.scenes) names += (names.empty() ? "" : ", ") + s.name;
      throw InputError(profile.path, 0, "--scenes: no scene '" + name + "' in profile " + profile.name + " (it has " + names + ")");
    }
  }
  for (const std::string& name : options.variants) {
    if (!profile.FindVariant(name)) throw InputError(profile.path, 0, "--variants: no variant '" + name + "' in profile " + profile.name);
  }
  for (const auto& kv : options.extra_run_args) {
    if (!profile.FindVariant(kv.first)) {
      throw InputError(profile.path, 0, "--variant-flags: no variant '" + kv.first + "' in profile " + profile.name);
    }
  }
  const int seeds = options.seeds > 0 ? options.seeds : profile.seeds;
  std::vector<Job> jobs;
  for (const SuiteScene& s : profile.scenes) {
    if (!options.scenes.empty() && std::find(options.scenes.begin(), options.scenes.end(), s.name) == options.scenes.end()) {
      continue;
    }
    const std::vector<std::string> names = SceneVariants(profile, s, options.every_scene);
    for (int seed = 1; seed <= seeds; ++seed) {
      for (const std::string& v : names) {
        if (options.variants.empty() || std::find(options.variants.begin(), options.variants.end(), v) != options.variants.end()) {
          jobs.push_back({s.name, v, seed});
        }
      }
    }
  }
  return jobs;
}

std::vector<std::string> JobCommand(const Job& job, const Profile& profile, const SuiteOptions& o) {
  std::vector<std::string> argv = {Binary(o), "suite", "job", "--profile", Absolute(profile.path), "--scene", job.scene,
                                   "--variant", job.variant, "--seed", std::to_string(job.seed), "-o",
                                   Absolute(o.out_dir), "--cache", CacheDir(o)};
  if (auto it = o.extra_run_args.find(job.variant); it != o.extra_run_args.end()) {
    std::string flags;
    for (const std::string& a : it->second) flags += (flags.empty() ? "" : " ") + a;
    argv.insert(argv.end(), {"--variant-flags", job.variant + "=" + flags});
  }
  if (!o.mhslam.empty()) argv.insert(argv.end(), {"--mhslam", o.mhslam});
  if (o.every_scene) argv.push_back("--every-scene");
  return argv;
}

void WriteSuiteJson(const Profile& profile, const SuiteOptions& options, const std::vector<Job>& jobs) {
  nlohmann::json j;
  j["version"] = 1;
  j["profile"] = {{"name", profile.name}, {"path", Absolute(profile.path)}, {"text", profile.text}};
  j["created"] = UtcNow();
  j["seeds"] = options.seeds > 0 ? options.seeds : profile.seeds;
  j["cache"] = CacheDir(options);
  nlohmann::json extra = nlohmann::json::object();
  for (const auto& kv : options.extra_run_args) extra[kv.first] = kv.second;
  j["variant_flags"] = extra;
  nlohmann::json list = nlohmann::json::array();
  for (const Job& job : jobs) {
    list.push_back({{"scene", job.scene}, {"variant", job.variant}, {"seed", job.seed},
                    {"command", ShellCommand(JobCommand(job, profile, options))}});
  }
  j["jobs"] = list;
  fs::create_directories(options.out_dir);
  WriteFileAtomic((fs::path(options.out_dir) / "suite.json").string(), j.dump(1) + "\n");
}

int RunJob(const Profile& profile, const Job& job, const SuiteOptions& options) {
  const auto t0 = Clock::now();
  const SuiteScene& scene = SceneOf(profile, job);
  const JobPaths paths = PathsOf(profile, scene, job, options);
  const auto render = RenderCommand(profile, scene, job, paths, options);
  const auto run = RunCommand(profile, job, paths, options);
  fs::create_directories(paths.seed_dir);
  fs::create_directories(CacheDir(options));
  std::ofstream(paths.log, std::ios::trunc).flush();
  for (const std::string& f : {paths.job_json, paths.metrics}) fs::remove(f);
  Install(SIGINT, OnJobInterrupt);
  Install(SIGTERM, OnJobInterrupt);

  nlohmann::json j;
  j["version"] = 1;
  j["scene"] = job.scene;
  j["variant"] = job.variant;
  j["seed"] = job.seed;
  j["profile"] = profile.name;
  j["key"] = JobKey(render, run);
  j["sequence"] = paths.sequence;
  j["commands"] = {{"render", ShellCommand(render)}, {"run", ShellCommand(run)}};
  j["started"] = UtcNow();
  char host[256] = {0};
  ::gethostname(host, sizeof(host) - 1);
  j["host"] = host;
  auto finish = [&](const std::string& status, const std::string& error) {
    j["status"] = status;
    if (!error.empty()) j["error"] = error;
    j["seconds"]["total"] = SecondsSince(t0);
    fs::create_directories(paths.run_dir);
    WriteFileAtomic(paths.job_json, j.dump(1) + "\n");
    std::cerr << "suite job " << job.Label() << ": " << status << (error.empty() ? "" : ": " + error) << "\n";
    return status == "ok" ? 0 : 1;
  };

  {
    const auto t = Clock::now();
    const FileLock lock(paths.sequence + ".lock");  // the other variants of this seed render the same folder
    const int rc = RunStep(render, paths.log);
    j["seconds"]["render"] = SecondsSince(t);
    j["exit"]["render"] = rc;
    if (g_interrupted) return finish("interrupted", "interrupted while rendering");
    if (rc != 0) return finish("failed", "render exited with status " + std::to_string(rc) + "; see " + paths.log);
  }
  {
    const auto t = Clock::now();
    const int rc = RunStep(run, paths.log);
    j["seconds"]["run"] = SecondsSince(t);
    j["exit"]["run"] = rc;
    if (g_interrupted) return finish("interrupted", "interrupted while running the SLAM");
    if (rc != 0) return finish("failed", "run exited with status " + std::to_string(rc) + "; see " + paths.log);
  }
  try {
    const auto t = Clock::now();
    eval::RunMetrics m = eval::EvaluateRun(paths.sequence, paths.run_dir);
    m.sequence = job.scene;
    m.mode = job.variant;
    WriteFileAtomic(paths.metrics, eval::FormatRunMetricsJson(m));
    if (m.aligned_trajectory.size() > 0) {
      WriteTrajectory((fs::path(paths.run_dir) / "trajectory_aligned.txt").string(), m.aligned_trajectory,
                      TrajectoryFormat::kTum);
    }
    WriteFileAtomic((fs::path(paths.seed_dir) / "groundtruth.txt").string(),
                    ReadFile((fs::path(paths.sequence) / "groundtruth.txt").string()));
    j["seconds"]["eval"] = SecondsSince(t);
    if (m.ate_se3) j["ate_rmse_m"] = m.ate_se3->stats.rmse;
    j["tracked_ratio"] = m.tracked_ratio;
  } catch (const std::exception& e) {
    return finish("failed", std::string("evaluation failed: ") + e.what());
  }
  return finish("ok", "");
}

int RunSuite(const Profile& profile, const SuiteOptions& options) {
  const std::vector<Job> jobs = ListJobs(profile, options);
  WriteSuiteJson(profile, options, jobs);
  const auto t0 = Clock::now();
  std::deque<Job> pending;
  size_t kept = 0;
  for (const Job& job : jobs) {
    if (options.resume) {
      const SuiteScene& scene = SceneOf(profile, job);
      const JobPaths paths = PathsOf(profile, scene, job, options);
      const auto done = ReadJson(paths.job_json);
      const std::string key = JobKey(RenderCommand(profile, scene, job, paths, options), RunCommand(profile, job, paths, options));
      if (done && done->value("status", "") == "ok" && done->value("key", "") == key && fs::is_regular_file(paths.metrics)) {
        ++kept;
        continue;
      }
    }
    pending.push_back(job);
  }
  if (!options.quiet) {
    std::cerr << "suite " << profile.name << ": " << jobs.size() << " jobs (" << pending.size() << " to run"
              << (kept ? ", " + std::to_string(kept) + " kept from before" : "") << "), " << std::max(1, options.jobs)
              << " at once -> " << options.out_dir << "\n";
  }
  const struct sigaction old_int = Install(SIGINT, OnSuiteInterrupt);
  const struct sigaction old_term = Install(SIGTERM, OnSuiteInterrupt);
  std::map<pid_t, Job> running;
  const size_t to_run = pending.size();
  size_t finished = 0, failed = 0;
  bool forwarded = false;
  while (!pending.empty() || !running.empty()) {
    while (!g_interrupted && !pending.empty() && running.size() < static_cast<size_t>(std::max(1, options.jobs))) {
      const Job job = pending.front();
      pending.pop_front();
      const JobPaths paths = PathsOf(profile, SceneOf(profile, job), job, options);
      fs::create_directories(paths.seed_dir);
      running[StartProcess(JobCommand(job, profile, options), paths.log)] = job;
    }
    if (g_interrupted && !forwarded) {
      forwarded = true;
      for (const auto& kv : running) ::kill(kv.first, SIGINT);
      if (!options.quiet) std::cerr << "suite: interrupted; waiting for " << running.size() << " running jobs\n";
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = WaitAnyProcess(&status);
    if (pid <= 0) continue;  // a signal: loop to forward it
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const Job job = it->second;
    running.erase(it);
    ++finished;
    const JobPaths paths = PathsOf(profile, SceneOf(profile, job), job, options);
    const auto done = ReadJson(paths.job_json);
    const bool ok = status == 0 && done && done->value("status", "") == "ok";
    if (!ok) ++failed;
    if (!options.quiet) {
      char line[512];
      const double elapsed = SecondsSince(t0);
      const double eta = finished < to_run ? elapsed / finished * (to_run - finished) : 0.0;
      if (ok) {
        const double rmse = done->value("ate_rmse_m", -1.0);
        std::snprintf(line, sizeof(line), "suite: [%zu/%zu] %s: ATE %s, %.1f %% tracked (%.0f s); %.0f s elapsed, ETA %.0f s",
                      finished, to_run, job.Label().c_str(), rmse >= 0 ? (Number(rmse) + " m").c_str() : "-",
                      100.0 * done->value("tracked_ratio", 0.0), done->at("seconds").value("total", 0.0), elapsed, eta);
      } else {
        const std::string why = done ? done->value("error", "") : "exited with status " + std::to_string(status);
        std::snprintf(line, sizeof(line), "suite: [%zu/%zu] %s: FAILED: %s", finished, to_run, job.Label().c_str(), why.c_str());
      }
      std::cerr << line << "\n";
    }
  }
  ::sigaction(SIGINT, &old_int, nullptr);
  ::sigaction(SIGTERM, &old_term, nullptr);
  MergeOptions mo;
  mo.plots = options.plots;
  mo.quiet = options.quiet;
  mo.source_dir = options.source_dir;
  mo.mhslam = options.mhslam;
  const MergeOutcome outcome = MergeSuite({options.out_dir}, options.out_dir, &profile, mo);
  if (!options.quiet) {
    std::cerr << "suite " << profile.name << ": " << outcome.runs << " runs, " << failed << " failed, "
              << outcome.missing << " missing; " << (outcome.gate_failures.empty() ? "all gates passed" :
                 std::to_string(outcome.gate_failures.size()) + " gates failed")
              << " (" << Number(SecondsSince(t0)) << " s)\n";
  }
  if (g_interrupted) return 130;
  return outcome.Passed() ? 0 : 3;
}

}  // namespace mhslam::suite
