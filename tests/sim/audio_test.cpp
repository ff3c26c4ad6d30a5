#include "bv/sim/audio.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <thread>

#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv::sim {
namespace {

std::filesystem::path tempDir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("bv_audio_" + name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

AudioBuffer tone(int frames) {
  AudioBuffer a;
  a.sampleRate = 44100;
  a.channels.assign(2, std::vector<float>(frames));
  for (int i = 0; i < frames; ++i) {
    a.channels[0][i] = 0.5f * std::sin(0.01f * i);
    a.channels[1][i] = -0.25f * std::cos(0.02f * i);
  }
  return a;
}

TEST(Wav, FloatRoundTripIsExact) {
  const auto dir = tempDir("float");
  const AudioBuffer a = tone(1000);
  writeWav((dir / "a.wav").string(), a);
  const AudioBuffer b = readWav((dir / "a.wav").string(), 44100, 2);
  EXPECT_EQ(b.channels, a.channels);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);  // no temporary left
}

TEST(Wav, AFailedWriteSaysWhyAndLeavesNothing) {
  // A disk that takes no more bytes (here a file-size limit, as a full disk would): the error names
  // the file and the system's reason, and neither the file nor a temporary is left. In a child
  // process, so the limit and the ignored SIGXFSZ do not reach the other tests.
  const auto dir = tempDir("full");
  const std::string path = (dir / "a.wav").string();
  auto child = [&] {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{4096, 4096};
    setrlimit(RLIMIT_FSIZE, &limit);
    try {
      writeWav(path, tone(100000));
    } catch (const IoError& e) {
      const std::string m = e.what();
      const bool named = m.find(path) != std::string::npos && m.find("File too large") != std::string::npos;
      std::exit(named && std::distance(std::filesystem::directory_iterator(dir), {}) == 0 ? 0 : 2);
    }
    std::exit(3);
  };
  EXPECT_EXIT(child(), ::testing::ExitedWithCode(0), "");
}

TEST(Wav, SameAudioSameBytes) {
  // No timestamped PEAK chunk: files written at different times are identical.
  const auto dir = tempDir("bytes");
  const AudioBuffer a = tone(500);
  writeWav((dir / "a.wav").string(), a);
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  writeWav((dir / "b.wav").string(), a);
  EXPECT_EQ(readFile((dir / "a.wav").string()), readFile((dir / "b.wav").string()));
}

TEST(Wav, Pcm32RoundTripWithinQuantisationAndClips) {
  const auto dir = tempDir("pcm");
  AudioBuffer a = tone(100);
  a.channels[0][0] = 1.7f;  // beyond full scale: clipped, not wrapped
  writeWav((dir / "a.wav").string(), a, SampleFormat::Pcm32);
  const AudioBuffer b = readWav((dir / "a.wav").string());
  EXPECT_NEAR(b.channels[0][0], 1.0f, 1e-6);
  for (int i = 1; i < 100; ++i) EXPECT_NEAR(b.channels[0][i], a.channels[0][i], 1e-7);
}

TEST(Wav, ErrorsNameTheFileAndProblem) {
  const auto dir = tempDir("bad");
  const std::string path = (dir / "a.wav").string();
  writeWav(path, tone(1000));
  auto messageOf = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("<no error>");
  };
  EXPECT_NE(messageOf([&] { readWav(path, 48000); }).find("wrong sample rate 44100 Hz"), std::string::npos);
  EXPECT_NE(messageOf([&] { readWav(path, 0, 1); }).find("wrong channel count 2"), std::string::npos);
  EXPECT_NE(messageOf([&] { readWav((dir / "missing.wav").string()); }).find("missing.wav"), std::string::npos);
  // Truncate the data chunk: the header still announces 1000 frames.
  const std::string bytes = readFile(path);
  writeFileAtomic((dir / "short.wav").string(), bytes.substr(0, bytes.size() / 2));
  const std::string msg = messageOf([&] { readWav((dir / "short.wav").string()); });
  EXPECT_NE(msg.find("short.wav"), std::string::npos) << msg;
  writeFileAtomic((dir / "junk.wav").string(), "RIFF this is not audio");
  EXPECT_NE(messageOf([&] { readWav((dir / "junk.wav").string()); }).find("junk.wav"), std::string::npos);
}

}  // namespace
}  // namespace bv::sim
