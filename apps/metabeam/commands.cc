#include "commands.h"

namespace metabeam::cli {

void AddCommands(CLI::App& app, Action& run) {
  AddRunCommand(app, run);
  AddDesignCommands(app, run);
  AddExperimentCommands(app, run);
  AddFrfCommands(app, run);
  AddModelCommands(app, run);
  AddLoopCommands(app, run);
  AddCalibrateCommand(app, run);
  AddServeCommand(app, run);
}

}  // namespace metabeam::cli
