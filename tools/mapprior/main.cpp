// mapprior: the command-line tool. Parses options, calls the library, maps errors to exit codes.
#include <cstdlib>
#include <iostream>

#include <opencv2/core.hpp>

#include "commands.h"
#include "mapprior/core/error.h"
#include "mapprior/core/log.h"
#include "mapprior/core/threads.h"
#include "mapprior/core/version.h"

int main(int argc, char** argv) {
  using namespace mapprior;
  CLI::App app{
      "mapprior: a learned generative prior over bird's-eye-view road layouts.\n"
      "Generates endless realistic maps along a route and refines noisy BEV layouts."};
  app.set_version_flag("--version", std::string("mapprior ") + MAPPRIOR_VERSION);
  bool verbose = false, quiet = false;
  int threads = 0;
  app.add_flag("-v,--verbose", verbose, "Print debug messages");
  app.add_flag("-q,--quiet", quiet, "Print only errors");
  app.add_option("--threads", threads, "Worker threads (default: all cores)")
      ->check(CLI::NonNegativeNumber);
  app.require_subcommand(1);
  // Every option shows its default in --help; subcommands inherit this.
  app.option_defaults()->always_capture_default();
  app.fallthrough();

  cli::Registry reg;
  cli::register_render(app, reg);
  cli::register_dataset(app, reg);
  cli::register_eval(app, reg);
  cli::register_info(app, reg);
  cli::register_train(app, reg);
  cli::register_export(app, reg);
  cli::register_generate(app, reg);
  cli::register_refine(app, reg);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  log::set_level(quiet ? log::Level::kQuiet : verbose ? log::Level::kDebug : log::Level::kInfo);
  set_thread_count(threads);
  cv::setNumThreads(thread_count());
  setenv("OMP_NUM_THREADS", std::to_string(thread_count()).c_str(), 1);

  // Run the deepest parsed command.
  const cli::Command* chosen = nullptr;
  for (const auto& c : reg)
    if (c.app->parsed()) chosen = &c;
  if (!chosen) {
    std::cerr << app.help() << std::endl;
    return 2;
  }
  try {
    return chosen->run();
  } catch (const Error& e) {
    log::error() << e.what();
    return e.exit_code();
  } catch (const std::bad_alloc&) {
    log::error() << "out of memory; try a smaller input or fewer threads";
    return 1;
  } catch (const std::exception& e) {
    log::error() << "internal error: " << e.what();
    return 1;
  }
}
