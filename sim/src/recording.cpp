#include "bv/sim/recording.h"

#include <algorithm>
#include <cmath>

#include "bv/core/check.h"
#include "bv/core/config.h"
#include "bv/core/error.h"

namespace bv::sim {

RecordingConfig RecordingConfig::fromConfig(const ConfigNode& node, int sampleRateHz) {
  RecordingConfig c;
  c.source = SourceSignalConfig::fromConfig(node.child("source"), sampleRateHz);
  c.sensor = SensorConfig::fromConfig(node.child("sensor"), sampleRateHz);
  return c;
}

namespace {

std::vector<float> emitted(const RecordingConfig& config, int sampleRate, const std::vector<float>& source) {
  std::vector<float> x = source;
  // Room for the speaker's ringing: the causal filter's tail after the source ends.
  if (config.sensor.speaker.kind == ResponseKind::BandPass) x.resize(x.size() + std::size_t(sampleRate / 100), 0.0f);
  FrequencyResponse(config.sensor.speaker, sampleRate).apply(x);
  if (x.empty()) x.push_back(0.0f);
  return x;
}

std::size_t usefulIrLength(const SensorConfig& s) {
  return static_cast<std::size_t>(s.frames - s.latencySamples);
}

}  // namespace

Recorder::Recorder(const RecordingConfig& config, int sampleRate)
    : config_(config),
      sampleRate_(sampleRate),
      source_(makeSourceSignal(config.source, sampleRate)),
      emitted_(emitted(config, sampleRate, source_)),
      microphone_(config.sensor.microphone, sampleRate),
      microphoneRight_(config.sensor.microphoneRight.value_or(config.sensor.microphone), sampleRate),
      convolver_(emitted_, usefulIrLength(config.sensor)) {
  if (config.sensor.latencySamples < 0 || config.sensor.latencySamples >= config.sensor.frames)
    throw InputError("latency " + std::to_string(config.sensor.latencySamples) + " samples",
                     {"", "sensor.latency_samples", "in [0, frames)"});
}

Recorder::~Recorder() = default;
Recorder::Recorder(Recorder&&) noexcept = default;

AudioBuffer Recorder::recordClean(const AudioBuffer& ir) const {
  if (ir.channelCount() != 2)
    throw InputError("binaural impulse response with " + std::to_string(ir.channelCount()) + " channels",
                     {"", "", "2"});
  if (ir.sampleRate != sampleRate_)
    throw InputError("impulse response at " + std::to_string(ir.sampleRate) + " Hz, recording at " +
                         std::to_string(sampleRate_) + " Hz",
                     {"", "", "the simulation sample rate"});
  const SensorConfig& s = config_.sensor;
  const std::size_t useful = usefulIrLength(s);
  AudioBuffer out;
  out.sampleRate = sampleRate_;
  out.channels.assign(2, std::vector<float>(s.frames, 0.0f));
  for (int ear = 0; ear < 2; ++ear) {
    const std::vector<float>& h = ir.channels[ear];
    std::vector<float> part(h.begin(), h.begin() + std::min(h.size(), useful));
    std::vector<float> y = convolver_.apply(part, useful);
    microphone(ear).apply(y);
    const float gain = static_cast<float>(std::pow(10.0, (s.gainDb + s.earGainDb[ear]) / 20.0));
    for (std::size_t n = 0; n < useful; ++n) out.channels[ear][n + s.latencySamples] = gain * y[n];
  }
  return out;
}

Recording Recorder::record(const AudioBuffer& ir, std::uint64_t seed, std::uint64_t recordingIndex) const {
  Recording r;
  r.audio = recordClean(ir);
  const SensorConfig& s = config_.sensor;
  for (int ear = 0; ear < 2; ++ear) {
    std::vector<float>& x = r.audio.channels[ear];
    const std::vector<float> noise =
        sensorNoise(s.noise, microphone(ear), sampleRate_, x.size(), seed, recordingIndex, ear);
    for (std::size_t n = 0; n < x.size(); ++n) {
      float v = x[n] + noise[n];
      if (s.clip && (v > 1.0f || v < -1.0f)) {
        v = std::clamp(v, -1.0f, 1.0f);
        ++r.clippedSamples;
      }
      x[n] = v;
    }
  }
  return r;
}

void writeRecording(const std::string& path, const Recording& recording, const SensorConfig& sensor) {
  writeWav(path, recording.audio, sensor.sampleFormat);
}

}  // namespace bv::sim
