#include "bv/sim/audio.h"

#include <sndfile.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>

#include "bv/core/check.h"
#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv::sim {
namespace {

// Move-only owner of a SNDFILE handle.
class SndFile {
 public:
  SndFile(const std::string& path, int mode, SF_INFO& info) : handle_(sf_open(path.c_str(), mode, &info)) {}
  ~SndFile() {
    if (handle_) sf_close(handle_);
  }
  SndFile(SndFile&& o) noexcept : handle_(o.handle_) { o.handle_ = nullptr; }
  SndFile(const SndFile&) = delete;
  SndFile& operator=(const SndFile&) = delete;
  SndFile& operator=(SndFile&&) = delete;

  SNDFILE* get() const { return handle_; }
  explicit operator bool() const { return handle_ != nullptr; }
  // Closes now, reporting a failure to flush.
  int close() {
    const int rc = handle_ ? sf_close(handle_) : 0;
    handle_ = nullptr;
    return rc;
  }

 private:
  SNDFILE* handle_;
};

// libsndfile quietly shortens a WAV whose data chunk runs past the end of the file; a truncated
// recording must be an error instead. Walks the RIFF chunks and compares the data chunk's declared
// size with the bytes present. Non-RIFF files are left to libsndfile.
void checkRiffNotTruncated(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char header[12];
  if (!in.read(header, 12) || std::string(header, 4) != "RIFF" || std::string(header + 8, 4) != "WAVE") return;
  in.seekg(0, std::ios::end);
  const auto fileSize = static_cast<std::uint64_t>(in.tellg());
  std::uint64_t offset = 12;
  while (offset + 8 <= fileSize) {
    in.seekg(static_cast<std::streamoff>(offset));
    unsigned char chunk[8];
    if (!in.read(reinterpret_cast<char*>(chunk), 8)) break;
    const std::uint64_t size = chunk[4] | (chunk[5] << 8) | (chunk[6] << 16) | (std::uint64_t(chunk[7]) << 24);
    if (std::string(reinterpret_cast<char*>(chunk), 4) == "data") {
      if (size != 0xffffffffu && offset + 8 + size > fileSize)
        throw InputError("truncated audio data: the data chunk announces " + std::to_string(size) +
                             " bytes but the file holds " + std::to_string(fileSize - offset - 8),
                         {path});
      return;
    }
    offset += 8 + size + (size & 1);
  }
}

}  // namespace

AudioBuffer readWav(const std::string& path, int expectedSampleRate, int expectedChannels) {
  if (!fileExists(path)) throw InputError("audio file does not exist", {path});
  checkRiffNotTruncated(path);
  SF_INFO info{};
  SndFile file(path, SFM_READ, info);
  if (!file) throw InputError(std::string("cannot read audio file: ") + sf_strerror(nullptr), {path});
  if (info.channels <= 0 || info.frames <= 0) throw InputError("audio file holds no samples", {path});
  if (expectedSampleRate > 0 && info.samplerate != expectedSampleRate)
    throw InputError("wrong sample rate " + std::to_string(info.samplerate) + " Hz",
                     {path, "sample rate", std::to_string(expectedSampleRate) + " Hz"});
  if (expectedChannels > 0 && info.channels != expectedChannels)
    throw InputError("wrong channel count " + std::to_string(info.channels),
                     {path, "channels", std::to_string(expectedChannels)});
  std::vector<float> interleaved(static_cast<std::size_t>(info.frames) * info.channels);
  const sf_count_t got = sf_readf_float(file.get(), interleaved.data(), info.frames);
  if (got != info.frames)
    throw InputError("truncated audio data: read " + std::to_string(got) + " of " + std::to_string(info.frames) +
                         " frames the header announces",
                     {path});
  AudioBuffer out;
  out.sampleRate = info.samplerate;
  out.channels.assign(info.channels, std::vector<float>(static_cast<std::size_t>(info.frames)));
  for (sf_count_t f = 0; f < info.frames; ++f)
    for (int c = 0; c < info.channels; ++c) out.channels[c][f] = interleaved[f * info.channels + c];
  return out;
}

void writeWav(const std::string& path, const AudioBuffer& audio, SampleFormat format) {
  BV_CHECK_GT(audio.channelCount(), 0);
  for (const auto& ch : audio.channels) BV_CHECK_EQ(ch.size(), audio.frameCount());
  SF_INFO info{};
  info.samplerate = audio.sampleRate;
  info.channels = audio.channelCount();
  switch (format) {
    case SampleFormat::Float32:
      info.format = SF_FORMAT_WAV | SF_FORMAT_FLOAT;
      break;
    case SampleFormat::Pcm32:
      info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_32;
      break;
    case SampleFormat::Pcm24:
      info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_24;
      break;
    case SampleFormat::Pcm16:
      info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
      break;
  }
  const std::size_t frames = audio.frameCount();
  std::vector<float> interleaved(frames * info.channels);
  for (std::size_t f = 0; f < frames; ++f)
    for (int c = 0; c < info.channels; ++c) {
      float v = audio.channels[c][f];
      // libsndfile's float-to-int conversion wraps without clipping unless asked; clip explicitly.
      if (format != SampleFormat::Float32) v = std::clamp(v, -1.0f, 1.0f);
      interleaved[f * info.channels + c] = v;
    }
  AtomicFile target(path);
  {
    SndFile file(target.tempPath(), SFM_WRITE, info);
    if (!file) throw IoError(std::string("cannot create audio file: ") + sf_strerror(nullptr), {path});
    if (format != SampleFormat::Float32) sf_command(file.get(), SFC_SET_CLIPPING, nullptr, SF_TRUE);
    // Float WAVs get a PEAK chunk by default, and it holds the time of writing: no PEAK chunk, so
    // the same audio always gives the same bytes.
    sf_command(file.get(), SFC_SET_ADD_PEAK_CHUNK, nullptr, SF_FALSE);
    errno = 0;
    const sf_count_t wrote = sf_writef_float(file.get(), interleaved.data(), static_cast<sf_count_t>(frames));
    // The reason (a full disk: "No space left on device") from the system when it set one, else libsndfile's.
    const int writeErrno = errno;
    const std::string why = writeErrno ? std::strerror(writeErrno) : sf_strerror(file.get());
    if (wrote != static_cast<sf_count_t>(frames)) throw IoError("cannot write audio data: " + why, {path});
    errno = 0;
    if (file.close() != 0)
      throw IoError(
          std::string("cannot write audio data: ") + (errno ? std::strerror(errno) : "closing the file failed"),
          {path});
  }
  target.commit();
}

}  // namespace bv::sim
