/// `ilc`: the package's command-line program. Each subcommand lives in its own file.
#include <iostream>

#include <CLI/CLI.hpp>

#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"ilc: loop closure from LiDAR intensity (intensity_loop_closure)"};
  app.require_subcommand(1);
  ilc::tools::addPanoramaCommand(app);
  ilc::tools::addFeaturesCommand(app);
  ilc::tools::addTrainVocabularyCommand(app);
  ilc::tools::addSimulateCommand(app);
  ilc::tools::addMatchCommand(app);
  ilc::tools::addDbCommand(app);
  ilc::tools::addDetectCommand(app);
  ilc::tools::addEvaluateCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
