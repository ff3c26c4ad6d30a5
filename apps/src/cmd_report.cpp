// batvision report --sim SIM_DIR --real REAL_DIR [--attach DIR ...] --out REPORT_DIR
#include <array>
#include <cstdio>
#include <memory>

#include "bv/simreal/report.h"

#include "commands.h"

namespace bv::app {

Command addReportCommand(CLI::App& app) {
  auto r = std::make_shared<simreal::ReportRequest>();
  auto byKind = std::make_shared<std::array<std::vector<std::string>, 2>>();  // --runs, --experiments
  CLI::App* cli =
      app.add_subcommand("report", "Compare synthetic recordings with real ones: report.html, report.json, report.md");
  cli->add_option("--sim", r->simDir, "synthetic dataset folder")->required();
  cli->add_option("--real", r->realDir, "real dataset folder (BatVision V1 / V2, or a folder of BV2 sample files)")
      ->required();
  // Training runs and experiments write an attachment.json (bv/io/attachment.h); --runs and
  // --experiments name the same folders by kind.
  cli->add_option("--attach", r->attachments,
                  "folders with an attachment.json: training runs (their validation curves and eval.md), experiments "
                  "(ROOT/learning-curve, ...: their tables and pictures)");
  cli->add_option("--runs", (*byKind)[0], "training run folders (the same as --attach)");
  cli->add_option("--experiments", (*byKind)[1], "experiment folders (the same as --attach)");
  cli->add_option("--out", r->outDir, "report folder")->required();
  cli->add_option("--max-samples", r->maxSamples, "samples read from each dataset (the first ones)")
      ->check(CLI::Range(1, 100000000))
      ->capture_default_str();
  return {cli, [r, byKind] {
            for (int k = 0; k < 2; ++k)
              r->attachments.insert(r->attachments.end(), (*byKind)[k].begin(), (*byKind)[k].end());
            const simreal::ReportDistances d = simreal::writeReport(*r);
            std::printf(
                "report: %s/report.html; early bands max %.1f dB, direct-to-echo %.1f dB, envelope rms %.1f dB, "
                "noise floor %.1f dB, interaural corr %.2f, valid pixels %.0f points apart\n",
                r->outDir.c_str(), d.earlyBandMaxDb, d.directToEchoDb, d.envelopeRmsDb, d.noiseFloorDb,
                d.interauralCorrelation, d.validPixelsPoints);
            return 0;
          }};
}

}  // namespace bv::app
