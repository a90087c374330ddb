#pragma once
/// @file commands.h
/// @brief The subcommands of `ilc`; each registers itself on the application.

#include <CLI/CLI.hpp>

namespace ilc {
namespace tools {

/// @brief `ilc panorama INPUT --out FILE.png [--json]`.
void addPanoramaCommand(CLI::App& app);

/// @brief `ilc features INPUT --extractor orb|brisk|surf|learned [--out FILE.png] [--json]`.
void addFeaturesCommand(CLI::App& app);

/// @brief `ilc train-vocabulary INPUTS... --extractor E --k 10 --levels 5 --out FILE`.
void addTrainVocabularyCommand(CLI::App& app);

/// @brief `ilc simulate --sensor S --route NAME|--route-file F --seed N --out DIR`.
void addSimulateCommand(CLI::App& app);

/// @brief `ilc match A B [--config F] [--json]`.
void addMatchCommand(CLI::App& app);

/// @brief `ilc db info|verify DIR [--json]`, `ilc db export DIR [--tum F] [--csv F] [--session N]`.
void addDbCommand(CLI::App& app);

/// @brief `ilc detect INPUT [--config F] [--database DB] [--odometry TUM] --out DIR`.
void addDetectCommand(CLI::App& app);

/// @brief `ilc evaluate INPUT [--ground-truth FILE] [--config F | --sweep paper] --out DIR`.
void addEvaluateCommand(CLI::App& app);

}  // namespace tools
}  // namespace ilc
