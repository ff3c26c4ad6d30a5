#include "commands.h"

#include "bv/core/fs.h"
#include "bv/dataset/calibrate.h"

#include "bv/core/version.h"
#include "bv/hrtf/version.h"
#include "bv/scenes/version.h"
#include "bv/sim/version.h"
#ifdef BV_WITH_TORCH
#include "bv/model/version.h"
#endif

namespace bv::app {

std::string versionText() {
  std::vector<DependencyVersion> deps;
  for (auto list : {sim::dependencyVersions(), scenes::dependencyVersions(), hrtf::dependencyVersions()})
    deps.insert(deps.end(), list.begin(), list.end());
#ifdef BV_WITH_TORCH
  for (const auto& d : model::dependencyVersions()) deps.push_back(d);
#else
  deps.push_back({"libtorch", "not built (BV_WITH_TORCH=OFF)"});
#endif
  std::string text = "batvision " + versionString() + "\nbuilt with:";
  for (const auto& d : deps) text += "\n  " + d.name + " " + d.version;
  return text;
}

ConfigText resolveConfig(const std::string& option) {
  if (option.empty() || option == "builtin:calibrated")
    return {dataset::shippedCalibratedConfig(), dataset::kShippedCalibratedConfigName, false};
  if (option == "builtin:physical") return {"{}", "<built-in physical defaults>", false};
  return {readFile(option), option, true};
}

std::vector<Command> registerCommands(CLI::App& app) {
  std::vector<Command> commands;
  commands.push_back(addMakeSceneCommand(app));
  commands.push_back(addSimulateCommand(app));
  commands.push_back(addMakeDatasetCommand(app));
  commands.push_back(addMergeDatasetCommand(app));
  commands.push_back(addReportCommand(app));
  commands.push_back(addCalibrateCommand(app));
#ifdef BV_WITH_TORCH
  commands.push_back(addPretrainCommand(app));
  commands.push_back(addFinetuneCommand(app));
  commands.push_back(addEvaluateCommand(app));
  commands.push_back(addPredictCommand(app));
#endif
  return commands;
}

}  // namespace bv::app
