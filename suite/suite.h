// `mhslam suite`: every (scene, variant, seed) of a profile as an independent job —
// render (or reuse) the scene's sequence, run the SLAM, evaluate — then the tables,
// plots and regression gates over all of them.
//
// An output folder DIR holds:
//   suite.json                         the profile (path and text), seeds, jobs, flags
//   sequences/<scene>_<form>_s<seed>/  rendered sequences (the cache; --cache elsewhere)
//   runs/<scene>/s<seed>/groundtruth.txt
//   runs/<scene>/s<seed>/<variant>/    the run (trajectory, map, stats.json),
//                                      metrics.json and job.json (status, commands, times)
//   runs/<scene>/s<seed>/<variant>.log what the job's commands printed
//   ate.md|csv|tex, ablation.md, walls.md, rooms.md, gates.md, summary.json, index.md,
//   plots/                             written by MergeSuite
#pragma once

#include <map>
#include <string>
#include <vector>

#include "suite/profile.h"

namespace mhslam::suite {

struct SuiteOptions {
  std::string out_dir;
  std::string cache_dir;                 // default <out_dir>/sequences
  std::vector<std::string> scenes;       // only these (names); empty: every scene of the profile
  std::vector<std::string> variants;     // only these variants; empty: each scene's
  bool every_scene = false;              // the variants on every scene, listed for it or not
  int seeds = 0;                         // 0: the profile's
  int jobs = 1;                          // jobs at once
  std::map<std::string, std::vector<std::string>> extra_run_args;  // by variant, appended to its flags
  bool resume = false;                   // keep jobs whose job.json says done with the same commands
  bool quiet = false;
  bool plots = true;
  std::string mhslam;                    // the binary the jobs run (default: this one)
  std::string source_dir;                // the checkout (scripts/plot.py)
};

struct Job {
  std::string scene, variant;
  int seed = 1;
  std::string Label() const;  // "seq04 semantic s1"
};

// The variants a scene runs, in the profile's order: those its entry lists, or with
// every_scene all of the profile's.
std::vector<std::string> SceneVariants(const Profile& profile, const SuiteScene& scene, bool every_scene);

// The jobs of a profile, scene by scene, seed by seed, variant by variant. Throws
// InputError for a --scenes, --variants or --variant-flags name the profile lacks.
std::vector<Job> ListJobs(const Profile& profile, const SuiteOptions& options);

// The command line that runs one job (`mhslam suite job ...`), absolute paths.
std::vector<std::string> JobCommand(const Job& job, const Profile& profile, const SuiteOptions& options);

// Writes DIR/suite.json (what the jobs are and where their outputs go).
void WriteSuiteJson(const Profile& profile, const SuiteOptions& options, const std::vector<Job>& jobs);

// One job, in this process: render under a lock on the sequence, `mhslam run` with
// the variant's flags, evaluate into metrics.json, write job.json. Returns 0 when the
// run and its evaluation succeeded, 1 otherwise (job.json says why).
int RunJob(const Profile& profile, const Job& job, const SuiteOptions& options);

// Runs every job (options.jobs at once, each a child process), then MergeSuite into
// options.out_dir. Ctrl-C stops starting jobs, lets the running ones write what they
// have, and still merges. Returns the exit status: 0, 3 when a gate failed or a job
// failed, 130 when interrupted.
int RunSuite(const Profile& profile, const SuiteOptions& options);

struct MergeOptions {
  bool plots = true;
  bool quiet = false;
  std::string source_dir;  // for scripts/plot.py and scripts/plot_suite.py
  std::string mhslam;      // the binary that draws the maps (`mhslam view`; default: this one)
};

struct MergeOutcome {
  size_t runs = 0, failed = 0, missing = 0;
  std::vector<std::string> gate_failures;  // one line per figure that crossed its bound
  bool Passed() const { return gate_failures.empty() && failed == 0 && missing == 0; }
};

// Whether the git tree at `src` has changes to tracked files outside the suite's own
// folders (`dirs`, `out_dir`, where they are inside the tree): a suite writing into a
// tracked results folder changes its suite.json as it starts, which is no change to the
// code that made the runs. False when `src` is not in a git tree.
bool SourceDirty(const std::string& src, const std::vector<std::string>& dirs, const std::string& out_dir);

// Tables, gates, summary and plots over the runs in `dirs` (output folders of one
// profile's jobs, e.g. from several machines), written into `out_dir`. `profile`
// gives the gates; when null, the profile recorded in the first suite.json is used.
MergeOutcome MergeSuite(const std::vector<std::string>& dirs, const std::string& out_dir, const Profile* profile,
                        const MergeOptions& options);

}  // namespace mhslam::suite
