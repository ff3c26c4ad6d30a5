// Plan items: the datasets (domains), the runs and the probes, and their ids.
#include "experiment_detail.h"

namespace bv::experiments::detail {

// ---------------------------------------------------------------------------------------------
// Plan items.

// The keyed fraction that keeps n samples of a split of `size`.
double fractionFor(std::size_t n, std::size_t size) {
  return size > 0 ? std::min(1.0, static_cast<double>(n) / static_cast<double>(size)) : 1.0;
}

Metrics metricsFromJson(const Json& row, const std::string& source) {
  Metrics m;
  m.done = true;
  try {
    for (const auto& name : metricNames()) {
      m.norm[name] = row.at("normalised").at(name).get<double>();
      m.metres[name] = row.at("metres").at(name).get<double>();
    }
    m.images = row.value("images", std::size_t{0});
  } catch (const Json::exception& e) {
    throw InputError(std::string("damaged metrics (delete it to redo that step): ") + e.what(), {source});
  }
  return m;
}

Json metricsJson(const Metrics& m) {
  if (!m.done) return nullptr;
  Json j{{"normalised", m.norm}, {"metres", m.metres}, {"images", m.images}};
  return j;
}

Metrics metricsFrom(const DepthMetrics& norm, const DepthMetrics& metres, std::size_t images) {
  Metrics m;
  m.done = true;
  for (const auto& name : metricNames())
    m.norm[name] = metricValue(norm, name), m.metres[name] = metricValue(metres, name);
  m.images = images;
  return m;
}

// A JSON file the experiment wrote earlier; damage is an InputError naming it.
Json readJson(const std::string& path) {
  try {
    return Json::parse(readFile(path));
  } catch (const Json::exception& e) {
    throw InputError(std::string("not valid JSON (delete it to redo that step): ") + e.what(), {path});
  }
}

std::string fmt(double v, int digits) {
  if (!std::isfinite(v)) return "nan";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string percent(double fraction) {
  return std::to_string(static_cast<int>(std::lround(fraction * 100)));
}

// ---------------------------------------------------------------------------------------------
// Domains.

std::string mergedConfig(const std::string& baseText, const Json& overlay) {
  Json j = Json::parse(baseText);
  j.merge_patch(overlay);
  return j.dump(2) + "\n";
}

DataSpec sourceData(const Scale& s) {
  DataSpec d;
  d.key = "lc_calibrated";
  d.options.scenes = s.scenes;
  d.options.samples = s.samples;
  d.options.seed = 11;
  d.options.splits = {0.8, 0.1, 0.1};
  d.options.configText = mergedConfig(sim::shippedCalibratedConfig(), s.simOverlay);
  d.options.configSource = "experiment: the calibrated defaults";
  d.description = "the calibrated defaults (bv2_sample_calibrated.json)";
  return d;
}

// The learning curve's dataset: the calibrated defaults over its own, larger scene list.
DataSpec curveData(const Scale& s) {
  DataSpec d = sourceData(s);
  d.key = "lc_curve";
  d.options.scenes = s.curveScenes;
  d.options.samples = s.curveSamples;
  d.options.seed = 13;
  d.description = "the calibrated defaults (bv2_sample_calibrated.json), " + std::to_string(s.curveScenes.size()) +
                  " scenes of offices, hallways and conference rooms";
  return d;
}

// The real-like target: how real data differs from the simulator, beyond the training jitter.
DataSpec realLikeTarget(const Scale& s) {
  DataSpec d;
  d.key = "reallike";
  d.options.scenes = s.targetScenes;
  d.options.samples = s.targetSamples;
  d.options.seed = 21;
  d.options.splits = {0.6, 0.2, 0.2};
  Json config = Json::parse(sim::shippedCalibratedConfig());
  Json& sensor = config["recording"]["sensor"];
  // Another speaker: the calibrated equaliser tilted by -4 .. +4 dB over the octaves.
  Json& eq = sensor["speaker"]["eq_db"];
  for (std::size_t b = 0; b < eq.size(); ++b) eq[b] = eq[b].get<double>() + (static_cast<double>(b) - 3.5) * 8.0 / 7.0;
  sensor["microphone"] = {{"type", "bandpass"}, {"low_hz", 150}, {"high_hz", 14000}, {"order", 2}};
  sensor["latency_samples"] = sensor.value("latency_samples", 218) + 30;
  sensor["ear_gain_db"] = {0.0, 1.5};
  sensor["noise"]["ambient_noise_dbfs"] = sensor["noise"].value("ambient_noise_dbfs", -46.43) + 5.0;
  config["camera"]["sensor"]["enabled"] = true;
  d.options.configText = mergedConfig(config.dump(), s.simOverlay);
  d.options.configSource = "experiment: the real-like target domain";
  d.description =
      "real-like: hallways and conference rooms of other seeds with materials at 2.5 x the training jitter; the "
      "calibrated sensor with the speaker equaliser tilted by +-4 dB, a 150 Hz - 14 kHz microphone, 30 samples more "
      "latency, a 1.5 dB right-ear gain, 5 dB more ambient noise; the depth-sensor model on";
  return d;
}

Json modelConfig(const Scale& s, const std::string& input, const std::string& arch, bool gan) {
  Json c = s.train;
  c["model"] = s.model;
  c["input"] = input;
  c["arch"] = arch;
  c["gan"] = gan;
  return c;
}

const char* inputLabel(const std::string& input) {
  return input == "gcc"        ? "GCC-PHAT"
         : input == "waveform" ? "waveform"
         : input == "envelope" ? "log envelope"
                               : "spectrogram";
}

// A dataset made with the calibrated defaults and the scale's overlay.
DataSpec calibratedData(const std::string& key, const std::vector<std::string>& scenes, std::uint64_t samples,
                        std::uint64_t seed, dataset::SplitRatios splits, const std::string& description) {
  DataSpec d;
  d.key = key;
  d.options.scenes = scenes;
  d.options.samples = samples;
  d.options.seed = seed;
  d.options.splits = splits;
  d.options.configSource = "experiment: the calibrated defaults";
  d.description = description;
  return d;
}

// The ablation's dataset: four presets, their held-out scenes stratified by preset.
DataSpec ablationData(const Scale& s) {
  DataSpec d =
      calibratedData("ab_calibrated", s.abScenes, s.abSamples, 31, {0.8, 0.1, 0.1},
                     "the calibrated defaults (bv2_sample_calibrated.json), offices, hallways, conference rooms "
                     "and mixed floors, val and test scenes stratified by preset");
  d.options.configText = mergedConfig(sim::shippedCalibratedConfig(), s.simOverlay);
  return d;
}

// A preset never trained on, all test: the out-of-domain column.
DataSpec outOfDomainData(const Scale& s) {
  DataSpec d =
      calibratedData("ood_open_plan", s.oodScenes, s.oodSamples, 32, {0.0, 0.0, 1.0},
                     "open-plan floors (a preset no run trains on), the calibrated defaults, every scene test");
  d.options.configText = mergedConfig(sim::shippedCalibratedConfig(), s.simOverlay);
  return d;
}

std::vector<AblationRow> ablationRows() {
  const Json paper = {{"recipe", "paper"}}, echoes = {{"recipe", "echoes"}};
  auto with = [](Json base, const Json& patch) {
    base.merge_patch(patch);
    return base;
  };
  const Json snr = {{"pipeline", {{"noise", "snr"}, {"snr_db", {20, 40}}}}};
  const Json smallJitter = {{"pipeline", {{"start_jitter_fraction", 0.015}, {"keep_direct_sound", true}}}};
  // In the order they run: the two recipes, the additions to the new recipe, the inputs, the
  // candidate for the best (with its seeds), then each factor taken out of the new one and each put
  // into the old one.
  const Json prior = {{"model", {{"depth_prior", true}}}};
  const Json longer = {{"max_steps_factor", 3}};  // read by ablationRun: 3 x the scale's step budget
  // The temporal encoder for the envelope's 200 bins: short kernels, stride 2 down to one step.
  const Json envelopeEncoder = {
      {"model", {{"encoder_kernels", {9, 7, 5, 5, 3, 3, 3, 3}}, {"encoder_strides", {2, 2, 2, 2, 2, 2, 2, 2}}}}};
  return {
      {"paper", "the paper's recipe", "gcc", paper, true},
      {"echoes", "the echoes recipe (every fix)", "gcc", echoes, true},
      {"echoes_prior_3x", "echoes, depth prior and 3 x the steps", "gcc", with(with(echoes, prior), longer)},
      {"echoes_depth_prior", "echoes, depth as a residual over the training mean image", "gcc", with(echoes, prior)},
      {"echoes_3x", "echoes, 3 x the steps", "gcc", with(echoes, longer)},
      {"echoes_waveform", "echoes, waveform input", "waveform", echoes},
      {"echoes_spectrogram", "echoes, spectrogram input", "spectrogram", echoes},
      {"echoes_envelope", "echoes, log envelope input (16-sample bins)", "envelope", with(echoes, envelopeEncoder)},
      // The candidate for the best network (the spectrogram led the 800-step screen), with its seeds.
      {"echoes_spectrogram_3x", "echoes, spectrogram input, 3 x the steps", "spectrogram", with(echoes, longer), true,
       "echoes_spectrogram_3x"},
      {"echoes_fullscale_noise", "echoes, but the paper's full-scale noise (variance [0, 0.1))", "gcc",
       with(echoes, {{"pipeline", {{"noise", "full_scale_variance"}}}})},
      {"echoes_wide_jitter", "echoes, but the paper's +-30 % start jitter (the direct sound may be cut)", "gcc",
       with(echoes, {{"pipeline", {{"start_jitter_fraction", 0.3}, {"keep_direct_sound", false}}}})},
      {"echoes_circular_gcc", "echoes, but the circular GCC", "gcc",
       with(echoes, {{"pipeline", {{"gcc_linear", false}}}})},
      {"echoes_linear_amplitude", "echoes, but no compression (linear amplitudes)", "gcc",
       with(echoes, {{"pipeline", {{"compression", "none"}}}})},
      {"echoes_constant_lr", "echoes, but a constant learning rate", "gcc",
       with(echoes, {{"lr_schedule", "constant"}})},
      {"echoes_no_augmentation", "echoes, augmentation off", "gcc", with(echoes, {{"augment", false}})},
      {"echoes_direct_sound_reference", "echoes, GCC against the recordings' direct sound instead of the source", "gcc",
       with(echoes, {{"pipeline", {{"gcc_reference", "direct_sound"}}}})},
      {"echoes_gray_0.1", "echoes, grayscale weight 0.1", "gcc", with(echoes, {{"gray_weight", 0.1}})},
      {"paper_snr_noise", "paper, with the noise at 20-40 dB SNR", "gcc", with(paper, snr)},
      {"paper_small_jitter", "paper, with +-1.5 % jitter keeping the direct sound", "gcc", with(paper, smallJitter)},
      {"paper_fixed_augmentation", "paper, with both augmentation fixes", "gcc", with(with(paper, snr), smallJitter)},
      {"paper_linear_gcc", "paper, with the linear GCC", "gcc", with(paper, {{"pipeline", {{"gcc_linear", true}}}})},
      {"paper_mu_law", "paper, with mu-law compression", "gcc",
       with(paper, {{"pipeline", {{"compression", "mu_law"}}}})},
  };
}

RunSpec ablationRun(const Scale& s, const DataSpec& d, const AblationRow& row, std::uint64_t seed) {
  RunSpec r;
  r.id = "ab_" + row.id + "_s" + std::to_string(seed);
  r.data = d.key;
  r.config = modelConfig(s, row.input, "rrdb", false);
  r.config["seed"] = seed;
  r.config["max_steps"] = s.abSteps;
  r.config["val_batches"] = 0;  // every val scene
  r.config["val_every_steps"] = s.abValEvery;
  r.config["patience"] = 0;  // the same budget for every row: the best of its validations
  Json overrides = row.overrides;
  if (overrides.contains("max_steps_factor")) {
    r.config["max_steps"] = s.abSteps * overrides["max_steps_factor"].get<std::int64_t>();
    overrides.erase("max_steps_factor");
  }
  r.config.merge_patch(overrides);
  r.description = row.label + " (" + inputLabel(row.input) + "), seed " + std::to_string(seed);
  return r;
}

// ---------------------------------------------------------------------------------------------
// The learning curve.

// A source run's id; stepsFactor > 1 names a run with that multiple of the scale's step budget.
std::string lcRunId(const DataSpec& d, const std::string& input, std::size_t n, std::uint64_t seed, int stepsFactor) {
  return d.key + "_" + input + "_n" + std::to_string(n) + (stepsFactor > 1 ? "_x" + std::to_string(stepsFactor) : "") +
         "_s" + std::to_string(seed);
}

RunSpec lcRun(const Scale& s, const DataSpec& d, const std::string& input, std::size_t n, std::uint64_t seed,
              const std::string& arch, bool gan, int stepsFactor) {
  RunSpec r;
  r.id = arch == "rrdb" && !gan ? lcRunId(d, input, n, seed, stepsFactor)
                                : "st_" + d.key + "_" + arch + "_" + input + (gan ? "_gan" : "_gen") + "_n" +
                                      std::to_string(n) + "_s" + std::to_string(seed);
  r.data = d.key;
  r.config = modelConfig(s, input, arch, gan);
  r.samples = n;
  r.config["seed"] = seed;
  r.config["max_steps"] = s.steps * stepsFactor;
  r.description = std::string(arch) + " + " + inputLabel(input) + (gan ? " + GAN" : "") + " on " + std::to_string(n) +
                  " samples of " + d.key +
                  (stepsFactor > 1 ? ", " + std::to_string(stepsFactor) + " x the steps" : "") + ", seed " +
                  std::to_string(seed);
  return r;
}

ProbeSpec lcProbe(const DataSpec& d, std::size_t n, std::uint64_t seed) {
  ProbeSpec p;
  p.id = d.key + "_n" + std::to_string(n) + "_s" + std::to_string(seed);
  p.data = d.key;
  p.samples = n;
  p.seed = seed;
  return p;
}

std::string sizeLabel(std::size_t n) {
  return n >= 1000 && n % 1000 == 0 ? std::to_string(n / 1000) + "k" : std::to_string(n);
}

// The seed table's inputs, ranked with every seed on the RRDB generator.
const std::vector<std::string>& seedTableInputs() {
  static const std::vector<std::string> inputs{"gcc", "spectrogram", "waveform"};
  return inputs;
}

const std::vector<std::string>& seedTableLongInputs() {
  static const std::vector<std::string> inputs{"spectrogram", "gcc", "waveform"};
  return inputs;
}

const std::vector<std::string>& curveInputs() {
  static const std::vector<std::string> inputs{"spectrogram", "gcc"};
  return inputs;
}

// The seed paper's Table 1 rows (architecture, input), in its order.
const std::vector<std::pair<std::string, std::string>>& tableOneRows() {
  static const std::vector<std::pair<std::string, std::string>> rows{
      {"direct", "waveform"}, {"direct", "spectrogram"}, {"direct", "gcc"}, {"rrdb", "waveform"}, {"rrdb", "gcc"}};
  return rows;
}

// The ablation's table: in-domain and out-of-domain columns per row (mean ± sd over the seeds
// done), the baselines, the headline against the probe, and the picture.
}  // namespace bv::experiments::detail
