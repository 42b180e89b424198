// The pnpbench command line: a thin layer over the library. Every error ends in one line on stderr that
// names what is wrong, and a non-zero exit.
#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>

#include <csignal>
#include <iostream>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/file_io.h"
#include "experiments/cli/build_id.h"
#include "experiments/cli/commands.h"
#include "experiments/register_all.h"
#include "solvers/plugin.h"
#include "solvers/version.h"

namespace pnpbench {
namespace {

// Exit status of a usage error (a bad flag, value or subcommand), as for the scripts of plots/; a runtime
// error (a file that cannot be read) exits 1.
constexpr int kUsageExit = 2;

// CLI11's message for a usage error, on one line, where needed said more plainly: an unknown word before any
// subcommand is named (CLI11 only says that a subcommand is required), and an option given twice.
std::string usage_message(const CLI::App& app, const CLI::ParseError& e) {
  std::string message = e.what();
  if (e.get_name() == "RequiredError" && app.get_subcommands().empty()) {
    std::string names;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
      names += (names.empty() ? "" : ", ") + sub->get_name();
    const std::vector<std::string> rest = app.remaining();
    if (rest.empty())
      message = "a subcommand is required (one of " + names + ")";
    else if (rest[0].rfind('-', 0) == 0)
      message = "unknown option '" + rest[0] + "' before the subcommand (one of " + names + ")";
    else
      message = "unknown subcommand '" + rest[0] + "' (one of " + names + ")";
  }
  const std::string twice = ": At Most 1 required but received ";
  const size_t at = message.find(twice);
  if (e.get_name() == "ArgumentMismatch" && at != std::string::npos)
    message =
        message.substr(0, at) + " given " + message.substr(at + twice.size()) + " times; it takes one value";
  for (char& c : message)
    if (c == '\n' || c == '\r') c = ' ';
  return message;
}

// Two rules for every option of every subcommand, set here once. An option or flag given twice is an error,
// never the last of the two silently (CLI11's default for a flag, TakeLast; the repeatable options, TakeAll,
// stay). An empty value ('') is an error, never the default an unset option falls back to (`--out ''` wrote
// a default name, `--out-dir ''` into results/paper, `--shard ''` ran the whole sweep).
void apply_option_rules(CLI::App* app) {
  const CLI::Validator non_empty(
      [](std::string& text) {
        return text.empty() ? std::string("an empty value ('') is not one") : std::string();
      },
      "");
  for (CLI::Option* opt : app->get_options()) {
    if (opt->get_multi_option_policy() == CLI::MultiOptionPolicy::TakeLast)
      opt->multi_option_policy(CLI::MultiOptionPolicy::Throw);
    if (opt->get_type_size_max() > 0) opt->check(non_empty);
  }
  for (CLI::App* sub : app->get_subcommands([](const CLI::App*) { return true; })) apply_option_rules(sub);
}

int main_impl(int argc, char** argv) {
  register_all_solvers();
  // Sweeps parallelise over problems; OpenCV's own threads inside each solve would only compete.
  cv::setNumThreads(1);

  CLI::App app{
      "pnpbench: classical and learned PnP solvers on the synthetic protocol of Hu et al. (CVPR 2020)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("pnpbench ") + kVersion + " (commit " + build_commit() + ")",
                       "Print the version and the commit this binary was built from, and exit");
  // Options of the app are accepted after the subcommand too: `pnpbench sweep --plugin P ...`.
  app.fallthrough();
  // Loaded as the option is parsed, before any subcommand runs (or, for a bad plugin, in place of it).
  app.add_option_function<std::vector<std::string>>(
         "--plugin",
         [](const std::vector<std::string>& paths) {
           for (const std::string& path : paths) load_solver_plugin(path);
         },
         "Load a solver plugin (a shared library, solvers/plugin.h) whose solvers every subcommand can then "
         "name (repeatable)")
      ->type_name("LIB.so");
  int exit_code = 0;
  add_solve_commands(app, &exit_code);
  add_sweep_commands(app, &exit_code);
  add_report_commands(app, &exit_code);
#if PNPBENCH_WITH_TORCH
  add_train_commands(app, &exit_code);
#endif
  apply_option_rules(&app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --help-all print their text and exit 0; every other parse error is one line and exit 2,
    // not CLI11's own two lines and codes (105, 106, 109, 114, ...).
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    std::cerr << "pnpbench: error: " << usage_message(app, e) << '\n';
    return kUsageExit;
  }
  return exit_code;
}

}  // namespace
}  // namespace pnpbench

int main(int argc, char** argv) {
  // Beyond a file-size limit (ulimit -f) a write then fails with EFBIG, which is reported as an error,
  // instead of the default SIGXFSZ ending the process with the output half written.
  std::signal(SIGXFSZ, SIG_IGN);
  // Ctrl-C, kill and a closed terminal leave no temporary file behind.
  pnpbench::install_temporary_cleanup();
  try {
    return pnpbench::main_impl(argc, argv);
  } catch (const std::bad_alloc&) {
    std::cerr << "pnpbench: error: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "pnpbench: error: " << e.what() << '\n';
    return 1;
  }
}
