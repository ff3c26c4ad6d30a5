#include "bv/sim/simulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <thread>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/rng.h"
#include "bv/sim/direct_path.h"

namespace bv::sim {
namespace {

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

SimulationConfig SimulationConfig::fromConfig(const ConfigNode& root) {
  SimulationConfig c;
  // The acoustics first: the recording's frequencies are checked against the synthesis rate as
  // they are read.
  c.acoustics = readSimConfig(root);
  const int sampleRate = c.acoustics.synthesis.sampleRate;
  c.binaural = BinauralConfig::fromConfig(root.child("binaural"));
  c.hrtf = hrtf::HrirSetOptions::fromConfig(root.child("hrtf"));
  c.recording = RecordingConfig::fromConfig(root.child("recording"), sampleRate);
  c.camera = parseCamera(root.child("camera"));
  const ConfigNode poses = root.child("poses");
  const bool posesSetHeight = poses.has("head_height_m");
  c.poses = scenes::PoseSamplerConfig::fromConfig(poses);
  // One head height for the acoustics, the camera and the pose sampler.
  if (posesSetHeight && std::abs(c.poses.headHeightM - c.acoustics.rig.headHeightM) > 1e-12)
    poses.fail("head_height_m", "differs from rig.head_height_m; set the head height once, in \"rig\"");
  c.poses.headHeightM = c.acoustics.rig.headHeightM;
  c.poses.validate(root.file(), poses.path());
  if (root.child("hrtf").has("sample_rate_hz") && c.hrtf.sampleRateHz != c.acoustics.synthesis.sampleRate)
    root.child("hrtf").fail("sample_rate_hz", "differs from synthesis.sample_rate_hz");
  c.hrtf.sampleRateHz = c.acoustics.synthesis.sampleRate;
  // Provenance lines (a calibrated config says what was fitted, on what): read, not used.
  (void)root.get("calibration", std::vector<std::string>{});
  root.finish();
  // Files named in a config file are found beside it, wherever the command runs.
  if (fileExists(root.file())) {
    const std::filesystem::path base = std::filesystem::path(root.file()).parent_path();
    std::vector<std::string*> paths = {&c.hrtf.sofaPath, &c.recording.source.wavPath,
                                       &c.recording.sensor.speaker.firPath, &c.recording.sensor.microphone.firPath};
    if (c.recording.sensor.microphoneRight) paths.push_back(&c.recording.sensor.microphoneRight->firPath);
    for (std::string* path : paths)
      if (!path->empty() && std::filesystem::path(*path).is_relative())
        *path = (base / *path).lexically_normal().string();
  }
  refuseExhaustingRequests(c, root.file());
  return c;
}

ResourceEstimate estimateResources(const SimulationConfig& c) {
  ResourceEstimate e;
  e.cores = std::max(1u, std::thread::hardware_concurrency());
  const int threads = c.acoustics.propagation.threads;
  if (threads > 0) e.cores = std::min(e.cores, threads);
  const double fs = c.acoustics.synthesis.sampleRate;
  const double rays = static_cast<double>(c.acoustics.propagation.rays);
  const double cameraRays =
      static_cast<double>(c.camera.width) * c.camera.height * c.camera.supersample * c.camera.supersample;
  e.secondsByKey = {{"rays", rays / (2.0e4 * e.cores)}, {"camera", cameraRays / (1.0e7 * e.cores)}};
  e.bytesByKey = {{"duration_s", c.acoustics.propagation.durationSeconds * fs * 80.0},
                  {"recording.sensor.frames", static_cast<double>(c.recording.sensor.frames) * 320.0},
                  {"camera", cameraRays * 48.0},
                  {"rays", std::min(rays, static_cast<double>(c.acoustics.propagation.batchRays) * e.cores) * 512.0},
                  // the octave bank and its spectra: about 330 bytes a tap (measured at 1e7 taps: 3.3 GB)
                  {"synthesis.filter_length", static_cast<double>(c.acoustics.synthesis.filterLength) * 330.0}};
  for (const auto& [key, v] : e.secondsByKey) e.seconds += v;
  e.bytes = 64.0e6;  // the program, the scene and the HRIRs
  for (const auto& [key, v] : e.bytesByKey) e.bytes += v;
  if (std::FILE* f = std::fopen("/proc/meminfo", "r")) {
    char line[256];
    while (std::fgets(line, sizeof line, f))
      if (std::strncmp(line, "MemAvailable:", 13) == 0) e.availableBytes = std::atof(line + 13) * 1024.0;
    std::fclose(f);
  }
  return e;
}

namespace {
std::string human(double bytes) {
  char b[48];
  std::snprintf(b, sizeof b, bytes >= 1e9 ? "%.1f GB" : "%.0f MB", bytes >= 1e9 ? bytes / 1e9 : bytes / 1e6);
  return b;
}
std::string duration(double s) {
  char b[48];
  if (s >= 86400 * 365.0)
    std::snprintf(b, sizeof b, "%.3g years", s / (86400 * 365.0));
  else if (s >= 86400)
    std::snprintf(b, sizeof b, "%.1f days", s / 86400);
  else
    std::snprintf(b, sizeof b, "%.1f hours", s / 3600);
  return b;
}
}  // namespace

void refuseExhaustingRequests(const SimulationConfig& config, const std::string& source) {
  constexpr double kMaxSecondsPerPose = 86400;
  const ResourceEstimate e = estimateResources(config);
  auto dominant = [](const std::vector<std::pair<std::string, double>>& terms) {
    return std::max_element(terms.begin(), terms.end(),
                            [](const auto& a, const auto& b) { return a.second < b.second; })
        ->first;
  };
  if (e.seconds > kMaxSecondsPerPose)
    throw InputError("one pose would take about " + duration(e.seconds) + " on " + std::to_string(e.cores) +
                         " core(s) (at about 20 000 source rays and 10 M camera rays per second per core); the limit "
                         "is a day per pose",
                     {source, dominant(e.secondsByKey), "a request that finishes within a day per pose"});
  if (e.availableBytes > 0 && e.bytes > 0.9 * e.availableBytes)
    throw InputError("one pose would need about " + human(e.bytes) + " of memory, and this machine has " +
                         human(e.availableBytes) + " available",
                     {source, dominant(e.bytesByKey), "a request that fits in memory"});
}

SimulationConfig SimulationConfig::fromFile(const std::string& path) {
  return fromConfig(ConfigNode::parseFile(path));
}

SimulationConfig SimulationConfig::defaults() {
  return fromConfig(ConfigNode::empty("<defaults>"));
}

SimulationResources SimulationResources::load(const SimulationConfig& config) {
  SimulationResources r;
  r.hrirs_ = std::make_shared<const hrtf::HrirSet>(hrtf::HrirSet::load(config.hrtf));
  r.recorder_ = std::make_shared<const Recorder>(config.recording, config.acoustics.synthesis.sampleRate);
  return r;
}

struct Simulator::Impl {
  const SimulationConfig* config;
  const SimulationResources* resources;
  EmbreeDevice device;
  AcousticScene acoustic;
  BinauralRenderer binaural;
  double directTimeZeroSamples = 0;  // the HRIR set's frontal onset: the binaural IR's time zero

  Impl(const scenes::Scene& scene, const SimulationConfig& c, const SimulationResources& r)
      : config(&c), resources(&r), acoustic(device, scene), binaural(r.hrirs(), c.acoustics.synthesis, c.binaural) {
    std::array<std::vector<float>, hrtf::kEarCount> aligned;
    const auto onsets = r.hrirs().interpolatedAligned(Vec3::UnitX(), aligned);
    directTimeZeroSamples = 0.5 * (onsets[0] + onsets[1]);
  }
};

Simulator::Simulator(const scenes::Scene& scene, const SimulationConfig& config, const SimulationResources& resources)
    : impl_(std::make_unique<Impl>(scene, config, resources)) {}

Simulator::~Simulator() = default;

const AcousticScene& Simulator::acousticScene() const {
  return impl_->acoustic;
}

SimulatedSample Simulator::simulate(const RigPose& pose, std::uint64_t seed, std::uint64_t sample) const {
  const SimulationConfig& c = *impl_->config;
  SimulatedSample out;
  out.pose = pose;
  const std::uint64_t key = streamKey(seed, {c.acoustics.propagation.seed, sample});

  auto t0 = std::chrono::steady_clock::now();
  PropagationConfig propagation = c.acoustics.propagation;
  propagation.seed = key;
  // The near-field model renders the direct sound itself (direct_path.h); "none" drops it.
  const DirectModel directModel = c.acoustics.rig.direct.model;
  const bool rigDirect = propagation.direct && directModel == DirectModel::HeadShadow;
  if (directModel != DirectModel::Hrir) propagation.direct = false;
  const Source speaker = speakerAt(c.acoustics, pose);
  out.propagation = propagate(impl_->acoustic, speaker, pose.headWorld, propagation);
  out.timings.propagationSeconds = secondsSince(t0);

  t0 = std::chrono::steady_clock::now();
  const auto frames = static_cast<std::size_t>(c.recording.sensor.frames);
  out.binauralIr = impl_->binaural.render(out.propagation, pose, frames, key);
  if (rigDirect) {
    out.directIr = renderDirectPath(c.acoustics.rig, c.acoustics.directivity, out.propagation.speedOfSound,
                                    c.acoustics.synthesis.sampleRate, frames, impl_->directTimeZeroSamples);
    for (int ear = 0; ear < 2; ++ear)
      for (std::size_t n = 0; n < frames; ++n) out.binauralIr.channels[ear][n] += out.directIr.channels[ear][n];
  }
  out.timings.synthesisSeconds = secondsSince(t0);

  t0 = std::chrono::steady_clock::now();
  out.recording = impl_->resources->recorder().record(out.binauralIr, seed, sample);
  out.timings.recordingSeconds = secondsSince(t0);

  t0 = std::chrono::steady_clock::now();
  CameraRequest request;
  request.tracer = &impl_->acoustic.tracer();
  request.pose = pose;
  request.rig = c.acoustics.rig;
  request.camera = c.camera;
  request.seed = seed;
  request.sample = sample;
  out.camera = renderCamera(request);
  out.timings.cameraSeconds = secondsSince(t0);
  return out;
}

}  // namespace bv::sim
