#include "bv/sim/audio_plot.h"

#include <algorithm>
#include <cmath>

#include "bv/core/check.h"
#include "bv/core/math.h"
#include "bv/core/plot.h"
#include "bv/sim/fft.h"

namespace bv::sim {

void writeAudioPlotPng(const std::string& path, const AudioBuffer& audio, const AudioPlotOptions& o) {
  audioPlotFigure(audio, o).writePng(path);
}

plot::Figure audioPlotFigure(const AudioBuffer& audio, const AudioPlotOptions& o) {
  BV_CHECK_GT(audio.channelCount(), 0);
  const int ears = audio.channelCount();
  const std::size_t frames =
      o.maxSeconds > 0 ? std::min(audio.frameCount(), static_cast<std::size_t>(o.maxSeconds * audio.sampleRate))
                       : audio.frameCount();
  BV_CHECK_GT(frames, 0u);
  const int w = std::max(16, o.width - 160);  // columns of the data (the margins take the rest)
  const double msPerFrame = 1000.0 / audio.sampleRate;
  const double columnMs = frames * msPerFrame / w;
  plot::Figure f(o.width, ears * (o.waveformHeight + o.spectrogramHeight + 100) + 60);

  // Waveforms: the min/max envelope per column, one amplitude scale for both ears.
  float peak = 1e-12f;
  for (const auto& ch : audio.channels)
    for (std::size_t n = 0; n < frames; ++n) peak = std::max(peak, std::abs(ch[n]));
  for (int e = 0; e < ears; ++e) {
    std::vector<std::vector<double>> rows;
    for (int x = 0; x < w; ++x) {
      const std::size_t n0 = frames * x / w, n1 = std::max(n0 + 1, frames * (x + 1) / w);
      float lo = 0, hi = 0;
      for (std::size_t n = n0; n < n1 && n < frames; ++n)
        lo = std::min(lo, audio.channels[e][n]), hi = std::max(hi, audio.channels[e][n]);
      rows.push_back({(x + 0.5) * columnMs, lo, hi});
    }
    f << plot::dataBlock("wave" + std::to_string(e), rows);
  }

  // Spectrograms: one Hann-windowed frame centred on each column, dB re the loudest bin.
  const int n = o.fftSize;
  const RealFft fft(n);
  std::vector<float> window(n), frame(n);
  for (int i = 0; i < n; ++i) window[i] = static_cast<float>(0.5 - 0.5 * std::cos(2 * kPi * i / n));
  std::vector<std::complex<float>> spectrum(fft.bins());
  const int bins = fft.bins();
  std::vector<std::vector<float>> db(ears, std::vector<float>(static_cast<std::size_t>(w) * bins));
  double maxDb = -1e300;
  for (int e = 0; e < ears; ++e)
    for (int x = 0; x < w; ++x) {
      const long centre = static_cast<long>(frames * (2 * x + 1) / (2 * w));
      for (int i = 0; i < n; ++i) {
        const long s = centre - n / 2 + i;
        frame[i] = s >= 0 && s < static_cast<long>(frames) ? audio.channels[e][s] * window[i] : 0.0f;
      }
      fft.forward(frame.data(), spectrum.data());
      for (int k = 0; k < bins; ++k) {
        const double v = 10 * std::log10(std::norm(spectrum[k]) + 1e-30);
        db[e][static_cast<std::size_t>(k) * w + x] = static_cast<float>(v);  // row k: frequency bin k
        maxDb = std::max(maxDb, v);
      }
    }
  std::vector<std::string> images;
  for (int e = 0; e < ears; ++e) {
    for (float& v : db[e]) v = static_cast<float>(std::max(v - maxDb, -o.rangeDb));
    images.push_back(f.floatArray(db[e], w, bins));
  }
  const double khzPerBin = audio.sampleRate / 1000.0 / n;
  const char* names[2] = {"left ear", "right ear"};
  const std::string xrange = "set xrange [0:" + plot::number(frames * msPerFrame) + "]\n";
  f << "set multiplot layout " + std::to_string(2 * ears) + ",1 margins 0.08,0.86,0.06,0.96 spacing 0,0.1\n"
    << xrange
    << "set grid\nset ylabel 'amplitude'\nset yrange [" + plot::number(-1.05 * peak) + ":" + plot::number(1.05 * peak) +
           "]\n";
  for (int e = 0; e < ears; ++e)
    f << "set title " + plot::quoted(std::string("Waveform, ") + (e < 2 ? names[e] : "channel")) + "\n"
      << (e == ears - 1 ? "set xlabel 'time (ms)'\n" : "unset xlabel\n")
      << "plot $wave" + std::to_string(e) + " using 1:2:3 with filledcurves lc rgb " +
             (e == 0 ? "'#1f50c8'" : "'#c83228'") + " notitle\n";
  f << "unset grid\nset ylabel 'frequency (kHz)'\nset yrange [0:" + plot::number(audio.sampleRate / 2000.0) + "]\n"
    << "set cbrange [" + plot::number(-o.rangeDb) + ":0]\nset cblabel 'dB re the loudest bin'\n"
    << plot::kMagmaPalette;
  for (int e = 0; e < ears; ++e)
    f << "set title " +
             plot::quoted(std::string("Spectrogram, ") + (e < 2 ? names[e] : "channel") + " (" + std::to_string(n) +
                          "-sample Hann)") +
             "\n"
      << (e == ears - 1 ? "set xlabel 'time (ms)'\n" : "unset xlabel\n")
      << "plot " + images[e] + " dx=" + plot::number(columnMs) + " dy=" + plot::number(khzPerBin) + " origin=(" +
             plot::number(columnMs / 2) + ",0) with image notitle\n";
  f << "unset multiplot\n";
  return f;
}

}  // namespace bv::sim
