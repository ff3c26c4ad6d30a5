#include "commands.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "bv/core/config.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/version.h"
#include "bv/hrtf/version.h"
#include "bv/scenes/version.h"
#include "bv/sim/defaults.h"
#include "bv/sim/version.h"
#ifdef BV_WITH_TORCH
#include "bv/model/version.h"
#endif

namespace bv::app {

std::string versionText() {
  std::vector<DependencyVersion> deps;
  for (auto list : {sim::dependencyVersions(), scenes::dependencyVersions(), hrtf::dependencyVersions()})
    deps.insert(deps.end(), list.begin(), list.end());
#if defined(BV_WITH_TORCH)
  for (const auto& d : model::dependencyVersions()) deps.push_back(d);
#elif defined(BV_FORWARD_TRAINING)
  deps.push_back(
      {"libtorch", std::string(BV_TORCH_VERSION) + " (in batvision-train, which runs the training commands)"});
#else
  deps.push_back({"libtorch", "not built (BV_WITH_TORCH=OFF)"});
#endif
  std::string text = "batvision " + versionString() + "\nbuilt with:";
  for (const auto& d : deps) text += "\n  " + d.name + " " + d.version;
  return text;
}

void addImportFlags(CLI::App* cli, ImportFlags& f) {
  cli->add_option("--unit-scale", f.unitScale, "Metres per unit of an imported mesh")->capture_default_str();
  cli->add_option("--up-axis", f.upAxis, "Up axis of an imported mesh: auto, y or z")->capture_default_str();
  cli->add_option("--default-material", f.defaultMaterial, "Library material for names no mapping rule matches");
}

scenes::ImportOptions importOptions(const ImportFlags& f) {
  scenes::ImportOptions import;
  import.unitScale = f.unitScale;
  if (f.upAxis == "y")
    import.upAxis = scenes::UpAxis::Y;
  else if (f.upAxis == "z")
    import.upAxis = scenes::UpAxis::Z;
  else if (f.upAxis != "auto")
    throw ConfigError("unknown up axis '" + f.upAxis + "'", {"--up-axis", "", "auto, y or z"});
  if (!f.defaultMaterial.empty()) import.defaultMaterial = f.defaultMaterial;
  return import;
}

ConfigText resolveConfig(const std::string& option) {
  if (option.empty() || option == "builtin:calibrated")
    return {sim::shippedCalibratedConfig(), sim::kShippedCalibratedConfigName, false};
  if (option == "builtin:physical") return {"{}", "<built-in physical defaults>", false};
  return {readConfigText(option), option, true};
}

namespace {

const char* const kTrainingCommands[] = {"pretrain", "finetune", "evaluate", "predict", "experiment"};

// The training command the command line names (its first word that is not a global flag), or "".
[[maybe_unused]] std::string trainingCommandIn(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-q" || a == "--quiet" || a == "-v" || a == "--verbose") continue;
    for (const char* name : kTrainingCommands)
      if (a == name) return a;
    break;
  }
  return "";
}

}  // namespace

#ifdef BV_FORWARD_TRAINING
namespace {

int savedArgc = 0;
char** savedArgv = nullptr;

// The training executable beside this one.
std::string trainExecutable() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ((ec ? std::filesystem::path(savedArgv && savedArgv[0] ? savedArgv[0] : "batvision") : self).parent_path() /
          "batvision-train")
      .string();
}

[[noreturn]] void runTrainExecutable() {
  const std::string exe = trainExecutable();
  std::vector<char*> args(savedArgv, savedArgv + savedArgc);
  args.push_back(nullptr);  // argv[0] stays the user's: usage lines read "batvision pretrain ..."
  ::execv(exe.c_str(), args.data());
  throw IoError(std::string("cannot run the training executable: ") + std::strerror(errno) +
                    " (it is built beside batvision when libtorch is found)",
                {exe});
}

// A training command as --help lists it; the command line itself never reaches it (see
// setCommandLine).
Command addForwardedCommand(CLI::App& app, const std::string& name, const std::string& description) {
  CLI::App* cli = app.add_subcommand(name, description);
  cli->allow_extras();
  return {cli, []() -> int { runTrainExecutable(); }};
}

}  // namespace
#endif

void setCommandLine(int argc, char** argv) {
#ifdef BV_FORWARD_TRAINING
  savedArgc = argc;
  savedArgv = argv;
  // A training command goes, with the whole command line (its --help included), to batvision-train.
  if (!trainingCommandIn(argc, argv).empty()) runTrainExecutable();
#elif !defined(BV_TRAIN_EXECUTABLE)
  // A build without libtorch: one line saying so, before the command line is parsed against
  // commands it does not have.
  const std::string command = trainingCommandIn(argc, argv);
  if (!command.empty())
    throw InputError("'" + command +
                     "' is not built: this batvision was built without libtorch (BV_WITH_TORCH=OFF, or "
                     "libtorch-dev was not found); install it (scripts/install-deps.sh) and rebuild (scripts/build.sh) "
                     "for the training commands (pretrain, finetune, evaluate, predict, experiment)");
#else
  (void)argc;
  (void)argv;
#endif
}

std::vector<Command> registerCommands(CLI::App& app) {
  std::vector<Command> commands;
#ifdef BV_TRAIN_EXECUTABLE
  commands.push_back(addPretrainCommand(app));
  commands.push_back(addFinetuneCommand(app));
  commands.push_back(addEvaluateCommand(app));
  commands.push_back(addPredictCommand(app));
  commands.push_back(addExperimentCommand(app));
#else
  commands.push_back(addMakeSceneCommand(app));
  commands.push_back(addSimulateCommand(app));
  commands.push_back(addMakeDatasetCommand(app));
  commands.push_back(addMergeDatasetCommand(app));
  commands.push_back(addReportCommand(app));
  commands.push_back(addCalibrateCommand(app));
#ifdef BV_FORWARD_TRAINING
  commands.push_back(
      addForwardedCommand(app, "pretrain", "Train the network from scratch (typically on synthetic data)"));
  commands.push_back(
      addForwardedCommand(app, "finetune", "Continue training a checkpoint on other data (typically real recordings)"));
  commands.push_back(addForwardedCommand(app, "evaluate",
                                         "The seed's depth metrics of checkpoints on a dataset split, with baselines"));
  commands.push_back(addForwardedCommand(
      app, "predict", "One two-ear recording to a depth map (EXR in metres, coloured PNG) and a grayscale image"));
  commands.push_back(addForwardedCommand(app, "experiment", kExperimentDescription));
#endif
#endif
  return commands;
}

}  // namespace bv::app
