#pragma once
// The metabeam subcommands: each parses its options, calls one library function and prints or
// writes its results. The numbers come from the library (metabeam/study/ and the modules below
// it); nothing here computes.

#include <CLI/CLI.hpp>

#include "cli_options.h"

namespace metabeam::cli {

/// Adds every subcommand to `app`; `run` receives the action of the chosen one.
void AddCommands(CLI::App& app, Action& run);

// One group of commands each (cmd_*.cc).
void AddRunCommand(CLI::App& app, Action& run);          // run
void AddDesignCommands(CLI::App& app, Action& run);      // design, sweep, cells
void AddExperimentCommands(CLI::App& app, Action& run);  // simulate, export
void AddFrfCommands(CLI::App& app, Action& run);         // identify, convert
void AddModelCommands(CLI::App& app, Action& run);       // modes, model
void AddLoopCommands(CLI::App& app, Action& run);        // transmissibility, stability, decompose
void AddCalibrateCommand(CLI::App& app, Action& run);    // calibrate
void AddServeCommand(CLI::App& app, Action& run);        // serve

}  // namespace metabeam::cli
