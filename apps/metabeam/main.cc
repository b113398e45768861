// metabeam: the command-line front of the library. Only this file catches exceptions, and it
// maps them to exit codes: 2 for bad input, 3 for a computation that could not give a result.
// A command returns 4 itself when the loop it was asked about is unstable (README).

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <functional>
#include <stdexcept>
#include <string>

#include "commands.h"
#include "metabeam/io/input.h"
#include "metabeam/io/temporary_paths.h"

int main(int argc, char** argv) {
  // Before any thread starts: an interrupt removes the temporaries of unfinished writes, and no
  // command may overwrite a file it read.
  metabeam::io::InstallInterruptCleanup();
  metabeam::io::SetInputProtection(true);
  CLI::App app{"metabeam: digitally controlled mechatronic metamaterials"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "metabeam " METABEAM_VERSION);
  // Options of the program (--max-memory) may also follow the subcommand.
  app.fallthrough();
  metabeam::cli::AddBudgetOption(app);
  metabeam::cli::Action run;
  metabeam::cli::AddCommands(app, run);
  // A first word that is neither an option (with its value) nor a command: say so, rather than
  // CLI11's "A subcommand is required".
  int first = 1;
  while (first < argc && argv[first][0] == '-')
    first += std::string(argv[first]) == "--max-memory" ? 2 : 1;
  std::string names;
  bool known = false;
  const CLI::App& commands = app;
  for (const CLI::App* sub : commands.get_subcommands([](const CLI::App*) { return true; })) {
    names += (names.empty() ? "" : ", ") + sub->get_name();
    known = known || (first < argc && sub->check_name(argv[first]));
  }
  if (first < argc && !known) {
    std::fprintf(stderr, "metabeam: unknown command '%s'; expected one of: %s.\n", argv[first],
                 names.c_str());
    return metabeam::cli::kExitBadInput;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "metabeam: %s\n", e.what());
    return 2;
  }
  try {
    return run();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "metabeam: %s\n", e.what());
    return metabeam::cli::kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "metabeam: %s\n", e.what());
    return metabeam::cli::kExitFailed;
  }
}
