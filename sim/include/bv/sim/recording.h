#pragma once
// The recording: the binaural impulse response convolved with the source signal, through the
// sensor model (sensor.h), as the rig's two microphones would capture it.
//
//   recording[ear][n] = clip(g * mic(speaker(source) * ir[ear])[n - latency] + noise[ear][n])
//
// for n in [0, frames), g = 10^(gain_db / 20); the convolution by FFT (FftConvolver, spectrum of
// the emitted signal computed once per Recorder).
#include <cstdint>
#include <string>
#include <vector>

#include "bv/sim/audio.h"
#include "bv/sim/sensor.h"
#include "bv/sim/signal.h"

namespace bv {
class ConfigNode;
}

namespace bv::sim {

// Config keys: "source" (SourceSignalConfig) and "sensor" (SensorConfig) objects.
struct RecordingConfig {
  SourceSignalConfig source;
  SensorConfig sensor;

  // Reads both sections; frequencies are checked against `sampleRateHz`, the synthesis rate the
  // recording will be made at (see SourceSignalConfig and ResponseConfig).
  static RecordingConfig fromConfig(const ConfigNode& node, int sampleRateHz);
};

struct Recording {
  AudioBuffer audio;               // 2 channels (left, right), sensor.frames frames
  std::size_t clippedSamples = 0;  // samples that clipping changed (both channels)
};

class Recorder {
 public:
  // Builds the source signal and the responses; throws InputError for a bad config or file.
  Recorder(const RecordingConfig& config, int sampleRate);
  ~Recorder();
  Recorder(Recorder&&) noexcept;
  Recorder& operator=(Recorder&&) = delete;
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  int sampleRate() const { return sampleRate_; }
  const RecordingConfig& config() const { return config_; }
  // The signal as played (before the speaker response) and as radiated (after it).
  const std::vector<float>& sourceSignal() const { return source_; }
  const std::vector<float>& emittedSignal() const { return emitted_; }

  // The recording of `binauralIr` (2 channels at sampleRate(), any length; samples at or after
  // frames - latency cannot reach the recording and are ignored). Noise keyed by (seed,
  // recordingIndex, channel). Throws InputError for a wrong channel count or rate.
  Recording record(const AudioBuffer& binauralIr, std::uint64_t seed, std::uint64_t recordingIndex) const;
  // The same without noise and clipping: the clean signal part.
  AudioBuffer recordClean(const AudioBuffer& binauralIr) const;

 private:
  RecordingConfig config_;
  int sampleRate_;
  std::vector<float> source_;
  std::vector<float> emitted_;
  FrequencyResponse microphone_;       // the left ear's (and the right's without microphone_right)
  FrequencyResponse microphoneRight_;  // the right ear's
  const FrequencyResponse& microphone(int ear) const { return ear == 0 ? microphone_ : microphoneRight_; }
  FftConvolver convolver_;
};

// Writes the recording as a stereo WAV in the configured sample format (atomically).
void writeRecording(const std::string& path, const Recording& recording, const SensorConfig& sensor);

}  // namespace bv::sim
