#pragma once
// The metabeam subcommands: each parses its options, calls the library and writes its outputs.

#include <CLI/CLI.hpp>
#include <functional>

namespace metabeam::cli {

/// Adds every subcommand to `app`; `run` receives the action of the chosen one.
void AddCommands(CLI::App& app, std::function<void()>& run);

}  // namespace metabeam::cli
