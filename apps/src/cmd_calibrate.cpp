// batvision calibrate --real REAL_DIR [--scenes ...] [--config BASE.json] --out calibrated.json
#include <cstdio>
#include <memory>

#include "bv/core/fs.h"
#include "bv/simreal/calibrate.h"

#include "commands.h"

namespace bv::app {

Command addCalibrateCommand(CLI::App& app) {
  auto r = std::make_shared<simreal::CalibrationRequest>();
  auto configPath = std::make_shared<std::string>();
  CLI::App* cli = app.add_subcommand(
      "calibrate",
      "Fit the rig and recording parameters to real recordings; writes a simulation config (and <stem>.md)");
  cli->add_option("--real", r->realDir, "real dataset folder (BatVision V1 / V2, or a folder of BV2 sample files)")
      ->required();
  cli->add_option("--scenes", r->scenes, "scenes to simulate the poses in (files or presets)")->capture_default_str();
  cli->add_option("--config", *configPath, std::string("base simulation config the fit starts from; ") + kConfigHelp);
  cli->add_option("--poses", r->poses, "simulated poses, spread over the scenes")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cli->add_option("--seed", r->seed, "keys the poses, the simulations and the noise")
      ->check(nonNegativeInteger())
      ->capture_default_str();
  std::string groups;
  for (const std::string& g : simreal::calibrationGroups()) groups += (groups.empty() ? "" : ", ") + g;
  cli->add_option("--fit", r->fit, "parameter groups to fit (" + groups + "); default: all but mic_low and mic_high");
  cli->add_option("--rounds", r->rounds, "rounds of updates per directivity value")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cli->add_option("--omni-fractions", r->omniFractions,
                  "the speaker directivity grid (omni fraction, 1 = omnidirectional)")
      ->capture_default_str();
  cli->add_option("--out", r->outPath, "the calibrated config (JSON)")->required();
  return {
      cli, [r, configPath] {
        const ConfigText config = resolveConfig(*configPath);
        r->configText = config.text;
        r->configSource = config.source;
        const simreal::CalibrationResult c = simreal::calibrate(*r);
        std::printf(
            "calibrate: wrote %s; objective %.2f -> %.2f; early bands max %.1f -> %.1f dB, direct-to-echo %.1f -> %.1f "
            "dB, "
            "envelope rms %.1f -> %.1f dB, noise floor %.1f -> %.1f dB, noise shape %.1f -> %.1f dB, interaural corr "
            "%.2f -> %.2f, valid pixels %.0f -> %.0f points\n",
            r->outPath.c_str(), c.objectiveBefore, c.objectiveAfter, c.before.earlyBandMaxDb, c.after.earlyBandMaxDb,
            c.before.directToEchoDb, c.after.directToEchoDb, c.before.envelopeRmsDb, c.after.envelopeRmsDb,
            c.before.noiseFloorDb, c.after.noiseFloorDb, c.before.noiseShapeMaxDb, c.after.noiseShapeMaxDb,
            c.before.interauralCorrelation, c.after.interauralCorrelation, c.before.validPixelsPoints,
            c.after.validPixelsPoints);
        return 0;
      }};
}

}  // namespace bv::app
