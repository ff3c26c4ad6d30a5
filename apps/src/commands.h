#pragma once
// Each subcommand of `batvision` registers itself here: it adds its CLI11 subcommand with its
// options and returns the function that runs it once the command line is parsed.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

#include "bv/scenes/load.h"

namespace bv::app {

using Run = std::function<int()>;

struct Command {
  CLI::App* cli = nullptr;
  Run run;
};

Command addSimulateCommand(CLI::App& app);
Command addMakeSceneCommand(CLI::App& app);
Command addMakeDatasetCommand(CLI::App& app);
Command addMergeDatasetCommand(CLI::App& app);
Command addReportCommand(CLI::App& app);
Command addCalibrateCommand(CLI::App& app);
#ifdef BV_WITH_TORCH
Command addPretrainCommand(CLI::App& app);
Command addFinetuneCommand(CLI::App& app);
Command addEvaluateCommand(CLI::App& app);
Command addPredictCommand(CLI::App& app);
Command addExperimentCommand(CLI::App& app);
#endif
inline constexpr const char* kExperimentDescription =
    "The learning experiments: learning-curve, transfer, seed-table or ablation, at scale smoke, small or paper "
    "(resumable)";

// For unsigned options (counts, seeds): CLI11 alone would wrap "-1" to 2^64 - 1.
inline CLI::Validator nonNegativeInteger() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (!text.empty() && text.find_first_not_of("0123456789") == std::string::npos) return "";
        return "'" + text + "' is not a non-negative integer";
      },
      "");
}

// For real-valued options in (0, max]: a readable message (CLI11's PositiveNumber prints DBL_MAX).
inline CLI::Validator positiveNumber(double max) {
  return CLI::Validator(
      [max](std::string& text) -> std::string {
        try {
          std::size_t used = 0;
          const double v = std::stod(text, &used);
          if (used == text.size() && v > 0 && v <= max) return "";
        } catch (const std::exception&) {
        }
        return "'" + text + "' is not a number in (0, " + CLI::detail::to_string(max) + "]";
      },
      "");
}

// The mesh-import flags every command that loads a scene takes: --unit-scale, --up-axis,
// --default-material (scenes::ImportOptions).
struct ImportFlags {
  double unitScale = 1.0;
  std::string upAxis = "auto";
  std::string defaultMaterial;
};
void addImportFlags(CLI::App* cli, ImportFlags& flags);
// ConfigError for an unknown up axis.
scenes::ImportOptions importOptions(const ImportFlags& flags);

// The simulation config a --config option names, as (JSON text, name for messages):
//   ""                  the shipped calibrated config (scripts/configs/bv2_sample_calibrated.json,
//                       compiled in), the same as "builtin:calibrated"
//   "builtin:physical"  the library's own defaults (every key's documented default), "{}"
//   anything else       a JSON file, read whole
struct ConfigText {
  std::string text, source;
  bool isFile = false;
};
ConfigText resolveConfig(const std::string& option);
inline constexpr const char* kConfigHelp =
    "simulation config (JSON; see sim/include/bv/sim/simulator.h); default: the shipped calibration against the real "
    "BV2 "
    "sample (builtin:calibrated); builtin:physical: the library's uncalibrated defaults";

// The command line as main() got it. In batvision (built with libtorch found), a training command
// (pretrain, finetune, evaluate, predict) replaces this process with batvision-train beside it,
// given the same command line; IoError when that executable cannot be run.
void setCommandLine(int argc, char** argv);

// All subcommands, in the order `--help` lists them.
std::vector<Command> registerCommands(CLI::App& app);

// Printed by `batvision --version`.
std::string versionText();

}  // namespace bv::app
