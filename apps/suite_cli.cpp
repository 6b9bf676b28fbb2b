#include "apps/suite_cli.h"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <sstream>

#include "core/error.h"
#include "core/file_util.h"
#include "suite/process.h"
#include "suite/suite.h"

namespace mhslam::apps {
namespace {

#ifndef MHSLAM_SOURCE_DIR
#define MHSLAM_SOURCE_DIR "."
#endif

// --variant-flags NAME=FLAGS (FLAGS split at spaces)
void ParseVariantFlags(const std::vector<std::string>& specs, suite::SuiteOptions* o) {
  for (const std::string& spec : specs) {
    const size_t eq = spec.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw InputError("--variant-flags '" + spec + "': expected VARIANT=FLAGS, as semantic=--no-rooms");
    }
    std::istringstream words(spec.substr(eq + 1));
    std::string w;
    auto& args = o->extra_run_args[spec.substr(0, eq)];
    while (words >> w) args.push_back(w);
  }
}

}  // namespace

void AddSuiteCommand(CLI::App& app) {
  struct Args {
    std::string profile = "ci", emit_jobs;
    std::vector<std::string> merge, variant_flags, scenes, variants;
    suite::SuiteOptions options;
    bool no_plots = false;
    suite::Job job;
  };
  auto a = std::make_shared<Args>();
  a->options.source_dir = MHSLAM_SOURCE_DIR;
  CLI::App* cmd = app.add_subcommand(
      "suite", "regression suite: render the profile's scenes, run every variant, evaluate, tables, plots, gates");
  cmd->add_option("--profile", a->profile, "profile name (scenes/profiles/NAME.yaml) or file")->capture_default_str();
  cmd->add_option("-o,--output", a->options.out_dir, "output folder (runs, tables, plots)");
  cmd->add_option("--scenes", a->scenes, "only these scenes of the profile")->delimiter(',');
  cmd->add_option("--variants", a->variants, "only these variants (of those each scene runs)")->delimiter(',');
  cmd->add_flag("--every-scene", a->options.every_scene,
                "the variants (all, or --variants) on every scene, also where the profile does not list them");
  cmd->add_option("--seeds", a->options.seeds, "sensor-noise seeds 1..N (default: the profile's)");
  cmd->add_option("--jobs,-j", a->options.jobs, "jobs at once")->capture_default_str();
  cmd->add_option("--cache", a->options.cache_dir, "folder of rendered sequences (default: OUT/sequences)");
  cmd->add_option("--variant-flags", a->variant_flags,
                  "VARIANT=FLAGS: extra `mhslam run` flags for a variant (e.g. semantic=--no-rooms)");
  cmd->add_option("--emit-jobs", a->emit_jobs,
                  "write the job list (one shell command a line, for GNU parallel or a Slurm array) and stop");
  cmd->add_option("--merge", a->merge, "build the tables and gates from these suite folders (no jobs run)")
      ->expected(1, -1);
  cmd->add_flag("--resume", a->options.resume, "keep the jobs a previous run of the same commands finished");
  cmd->add_flag("--no-plots", a->no_plots, "no plots");
  cmd->add_option("--mhslam", a->options.mhslam, "the mhslam binary the jobs run (default: this one)");
  cmd->add_flag("--quiet,-q", a->options.quiet, "only the table and the gate failures");

  CLI::App* job = cmd->add_subcommand("job", "run one job of a suite (what --emit-jobs lists)");
  job->fallthrough();  // --profile, -o, --cache, --variant-flags, --mhslam are the suite's
  job->add_option("--scene", a->job.scene, "scene name")->required();
  job->add_option("--variant", a->job.variant, "variant name")->required();
  job->add_option("--seed", a->job.seed, "seed")->required();
  job->callback([a] {
    if (a->options.out_dir.empty()) throw InputError("suite job: -o DIR (the suite folder) is required");
    ParseVariantFlags(a->variant_flags, &a->options);
    const suite::Profile profile = suite::ReadProfile(suite::ResolveProfilePath(a->profile, a->options.source_dir));
    const suite::SuiteScene* scene = profile.FindScene(a->job.scene);
    if (!scene) throw InputError(profile.path, 0, "no scene '" + a->job.scene + "' in the profile");
    if (!profile.FindVariant(a->job.variant)) {
      throw InputError(profile.path, 0, "no variant '" + a->job.variant + "' in the profile");
    }
    const std::vector<std::string> runs = suite::SceneVariants(profile, *scene, a->options.every_scene);
    if (std::find(runs.begin(), runs.end(), a->job.variant) == runs.end()) {
      throw InputError(profile.path, 0, "scene " + a->job.scene + " has no variant '" + a->job.variant +
                                            "' (--every-scene runs it anyway)");
    }
    if (a->job.seed < 1) throw InputError("suite job: --seed must be 1 or more");
    const int rc = suite::RunJob(profile, a->job, a->options);
    if (rc != 0) throw ExitStatus{rc};
  });

  cmd->callback([a, cmd, job] {
    if (job->parsed()) return;
    if (a->options.out_dir.empty()) throw InputError("suite: -o DIR is required");
    a->options.plots = !a->no_plots;
    suite::MergeOptions mo;
    mo.plots = !a->no_plots;
    mo.quiet = a->options.quiet;
    mo.source_dir = a->options.source_dir;
    if (!a->merge.empty()) {
      // The gates: of --profile when given, else of the profile the jobs were made from.
      std::unique_ptr<suite::Profile> profile;
      if (cmd->count("--profile") > 0) {
        profile = std::make_unique<suite::Profile>(
            suite::ReadProfile(suite::ResolveProfilePath(a->profile, a->options.source_dir)));
      }
      const suite::MergeOutcome outcome = suite::MergeSuite(a->merge, a->options.out_dir, profile.get(), mo);
      if (!outcome.Passed()) throw ExitStatus{3};
      return;
    }
    ParseVariantFlags(a->variant_flags, &a->options);
    a->options.scenes = a->scenes;
    a->options.variants = a->variants;
    const suite::Profile profile = suite::ReadProfile(suite::ResolveProfilePath(a->profile, a->options.source_dir));
    if (!a->emit_jobs.empty()) {
      const std::vector<suite::Job> jobs = suite::ListJobs(profile, a->options);
      suite::WriteSuiteJson(profile, a->options, jobs);
      std::string text;
      for (const suite::Job& j : jobs) text += suite::ShellCommand(suite::JobCommand(j, profile, a->options)) + "\n";
      WriteFileAtomic(a->emit_jobs, text);
      std::fprintf(stderr, "suite: %zu jobs written to %s\n", jobs.size(), a->emit_jobs.c_str());
      return;
    }
    const int rc = suite::RunSuite(profile, a->options);
    if (rc != 0) throw ExitStatus{rc};
  });
}

}  // namespace mhslam::apps
