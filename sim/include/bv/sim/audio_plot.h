#pragma once
// A picture of a two-ear signal for people to look at: per ear its waveform and its spectrogram.
#include <string>

#include "bv/core/plot.h"
#include "bv/sim/audio.h"

namespace bv::sim {

struct AudioPlotOptions {
  int width = 1000;             // pixels
  int waveformHeight = 120;     // pixels per ear
  int spectrogramHeight = 160;  // pixels per ear (0 Hz at the bottom, Nyquist at the top)
  int fftSize = 256;            // spectrogram window (Hann), samples
  double rangeDb = 70.0;        // dynamic range shown below the loudest bin
  double maxSeconds = 0.0;      // plot [0, maxSeconds); 0: the whole buffer
};

// PNG (gnuplot), panels top to bottom: left waveform, right waveform, left spectrogram, right
// spectrogram (dB re the loudest bin, with a colour bar), time in ms and frequency in kHz on the
// axes. Waveforms share one amplitude scale, so the interaural level difference is visible.
// `width` is the picture's; the panel heights set its height. Written atomically.
void writeAudioPlotPng(const std::string& path, const AudioBuffer& audio, const AudioPlotOptions& options = {});
// The same figure, to render later (several figures may render concurrently).
plot::Figure audioPlotFigure(const AudioBuffer& audio, const AudioPlotOptions& options = {});

}  // namespace bv::sim
