// stereoplanes: a table of subcommands over the library (README, "Command line").
#include <malloc.h>

#include <cstdio>
#include <functional>

#include <CLI/CLI.hpp>
#include <opencv2/core/utility.hpp>

#include "cli_common.h"
#include "commands.h"

int main(int argc, char** argv) {
  using namespace stereoplanes::cli;
  // Keep large image buffers in the heap rather than mapping them afresh for every image: on
  // virtual machines the page faults cost more than the object segmentation itself.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  CLI::App app{"stereoplanes: planar scene models and dense depth from stereo pairs"};
  app.require_subcommand(1);
  app.fallthrough();  // --threads after the subcommand too
  app.set_version_flag("--version", "stereoplanes 0.1.0");
  int threads = 0;
  app.add_option("--threads", threads,
                 "worker threads for the parallel stages (0 = OpenCV's default, all cores)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  std::function<int()> run;
  AddPlanesCommand(app, &run);
  AddSynthCommand(app, &run);
  AddEvalCommand(app, &run);
  AddCalibCommand(app, &run);
  AddRangeCommand(app, &run);
  AddPatchesCommand(app, &run);
  AddRegisterCommand(app, &run);
  AddMapCommand(app, &run);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "stereoplanes: usage error: %s (see --help)\n", e.what());
    return kExitUsage;
  }
  if (!run) return kExitUsage;
  if (threads > 0) cv::setNumThreads(threads);
  return run();
}
