// mhslam: one command-line tool, one subcommand per job (DESIGN.md). No logic here.
//
// Exit status: 0 success, 2 bad input (a file or a flag), 1 internal error, 3 a suite
// regression gate failed (or a suite job failed), 130 interrupted suite.
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "apps/bag_cli.h"
#include "apps/eval_cli.h"
#include "apps/render_cli.h"
#include "apps/run_cli.h"
#include "apps/suite_cli.h"
#include "apps/view_cli.h"
#include "core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"mhslam: marker-based monocular SLAM with walls and rooms — render, run, evaluate"};
  app.set_version_flag("--version", "mhslam 0.1.0");
  app.require_subcommand(1);
  mhslam::apps::AddEvalCommands(app);
  mhslam::apps::AddRenderCommand(app);
  mhslam::apps::AddRunCommand(app);
  mhslam::apps::AddBagCommands(app);
  mhslam::apps::AddSuiteCommand(app);
  mhslam::apps::AddViewCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const mhslam::apps::ExitStatus& e) {
    return e.code;
  } catch (const mhslam::InputError& e) {
    std::cerr << "mhslam: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "mhslam: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
