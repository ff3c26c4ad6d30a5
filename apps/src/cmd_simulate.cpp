// batvision simulate --scene S [--pose x,y,z,yaw] [--config sim.json] --out DIR
// Simulates the rig at one pose: the arrivals at the head centre, the omnidirectional and binaural
// impulse responses, the two-ear recording, and the camera's depth and grayscale images, with
// pictures of each for a person to check.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <future>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bv/core/error.h"
#include "bv/core/fs.h"
#include "bv/core/log.h"
#include "bv/dataset/pictures.h"
#include "bv/io/image_io.h"
#include "bv/scenes/load.h"
#include "bv/scenes/poses.h"
#include "bv/scenes/query.h"
#include "bv/sim/audio_plot.h"
#include "bv/sim/echogram.h"
#include "bv/sim/simulator.h"
#include "bv/sim/synthesis.h"

#include "commands.h"

namespace bv::app {
namespace {

double number(const std::string& text, const std::string& field, const std::string& expected) {
  try {
    std::size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw InputError("not a number: '" + text + "'", {"", field, expected});
}

RigPose parsePose(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) parts.push_back(item);
  const std::string expected = "x,y,z,yaw (head centre in metres, yaw in degrees)";
  if (parts.size() != 4 || text.back() == ',') throw InputError("bad pose '" + text + "'", {"", "--pose", expected});
  RigPose pose;
  for (int i = 0; i < 3; ++i) pose.headWorld[i] = number(parts[i], "--pose", expected);
  pose.yawRadians = degToRad(number(parts[3], "--pose", expected));
  return pose;
}

// The pose: the one given (checked against the scene), or one sampled with the config's rules.
RigPose choosePose(const std::string& given, const std::string& sceneName, const scenes::Scene& scene,
                   const sim::SimulationConfig& config, std::uint64_t seed) {
  scenes::PoseSamplerConfig poseConfig = config.poses;
  poseConfig.count = 1;
  const scenes::SceneQuery query(scene);
  const scenes::PoseSampler sampler(query, poseConfig);
  if (!given.empty()) {
    const RigPose pose = parsePose(given);
    const std::string why = sampler.whyInvalid(pose.headWorld);
    if (!why.empty())
      throw InputError("pose '" + given + "' in scene '" + sceneName + "': " + why,
                       {"", "--pose", "a head position inside the scene"});
    return pose;
  }
  const RigPose pose = sampler.sample(seed).at(0);
  log::info("sampled pose {:.3f},{:.3f},{:.3f},{:.1f}", pose.headWorld.x(), pose.headWorld.y(), pose.headWorld.z(),
            radToDeg(pose.yawRadians));
  return pose;
}

// The sample's files: the recording, the binaural and omnidirectional IRs (and the arrivals when
// asked for), the depth EXR and the camera image.
void writeSampleFiles(const std::string& out, const sim::SimulatedSample& s, const sim::SimulationConfig& config,
                      std::uint64_t seed, bool arrivals) {
  const sim::AudioBuffer omni =
      sim::synthesizeImpulseResponse(s.propagation, config.acoustics.synthesis, s.binauralIr.frameCount(), seed);
  const int rate = config.acoustics.synthesis.sampleRate;
  sim::writeRecording(out + "/recording.wav", s.recording, config.recording.sensor);
  sim::writeWav(out + "/binaural_ir.wav", s.binauralIr, sim::SampleFormat::Float32);
  sim::writeWav(out + "/ir.wav", omni, sim::SampleFormat::Float32);
  if (arrivals) sim::writeArrivalsCsv(out + "/arrivals.csv", s.propagation, rate);
  io::ImageF depth;
  depth.width = s.camera.width;
  depth.height = s.camera.height;
  depth.pixels = s.camera.depthM;
  io::writeExrDepth(out + "/depth.exr", depth);
  io::Image8 gray;
  gray.width = s.camera.width;
  gray.height = s.camera.height;
  gray.channels = 1;
  gray.pixels = s.camera.gray;
  io::writePng(out + "/camera.png", gray);
}

// The run's one-paragraph summary: the scene, the pose, what the renderer did, the wall times
// (set-up, the pose, the files, the files with the pictures) and the files written.
void printSummary(const scenes::Scene& scene, const RigPose& pose, const sim::SimulatedSample& s,
                  const std::string& out, bool arrivals, const std::array<double, 4>& wall) {
  const sim::PropagationStats& st = s.propagation.stats;
  std::printf(
      "scene %s (%zu triangles), pose %.3f,%.3f,%.3f,%.1f: %zu arrivals (%llu specular paths, complete to order %d)\n"
      "  propagation %.3f s (%.2f M Embree rays/s), binaural %.3f s, recording %.3f s, camera %.3f s; %zu clipped "
      "samples\n"
      "  wall: set-up %.2f s, the pose %.2f s, files %.2f s, and with the pictures beside them %.2f s\n"
      "  wrote %s/{recording.wav,binaural_ir.wav,ir.wav,%sechogram.png,recording.png,binaural_ir.png,"
      "depth.exr,depth.png,camera.png}\n",
      scene.name.c_str(), scene.triangleCount(), pose.headWorld.x(), pose.headWorld.y(), pose.headWorld.z(),
      radToDeg(pose.yawRadians), s.propagation.arrivals.size(), static_cast<unsigned long long>(st.specularPaths),
      st.specularCompleteOrder, s.timings.propagationSeconds, st.embreeQueries() / std::max(1e-9, st.seconds) / 1e6,
      s.timings.synthesisSeconds, s.timings.recordingSeconds, s.timings.cameraSeconds, s.recording.clippedSamples,
      wall[0], wall[1], wall[2], wall[3], out.c_str(), arrivals ? "arrivals.csv," : "");
}

}  // namespace

Command addSimulateCommand(CLI::App& app) {
  struct Options {
    std::string scene, pose, config, out;
    std::uint64_t seed = 1;
    bool arrivals = false;
    ImportFlags import;
  };
  auto options = std::make_shared<Options>();
  CLI::App* cli = app.add_subcommand(
      "simulate",
      "Simulate the rig at one pose: impulse responses, two-ear recording, depth and gray images, pictures");
  cli->add_option("--scene", options->scene,
                  "preset:office?seed=7, a shipped scene (plate, shoebox, l-office), a .plan.json or a mesh file")
      ->required();
  cli->add_option("--pose", options->pose,
                  "x,y,z,yaw: head centre (m, world frame) and heading (degrees from +x); default: a sampled pose");
  cli->add_option("--config", options->config, kConfigHelp);
  cli->add_option("--seed", options->seed, "seed of the sample's randomness (and of the sampled pose)")
      ->check(nonNegativeInteger());
  cli->add_option("--out", options->out, "output folder")->required();
  addImportFlags(cli, options->import);
  cli->add_flag("--arrivals", options->arrivals,
                "also write arrivals.csv, every arrival (tens of MB for a room: 200x the recording)");
  Run run = [options]() {
    const ConfigText text = resolveConfig(options->config);
    const auto t0 = std::chrono::steady_clock::now();
    auto since = [](std::chrono::steady_clock::time_point t) {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    };
    const sim::SimulationConfig config =
        text.isFile ? sim::SimulationConfig::fromFile(options->config)
                    : sim::SimulationConfig::fromConfig(ConfigNode::parseString(text.text, text.source));
    const scenes::Scene scene = scenes::loadSceneDetailed(options->scene, importOptions(options->import)).scene;
    const RigPose pose = choosePose(options->pose, options->scene, scene, config, options->seed);
    const sim::SimulationResources resources = sim::SimulationResources::load(config);
    const sim::Simulator simulator(scene, config, resources);
    const double setupSeconds = since(t0);
    const auto t1 = std::chrono::steady_clock::now();
    const sim::SimulatedSample s = simulator.simulate(pose, options->seed, 0);
    const double poseSeconds = since(t1);
    const auto t2 = std::chrono::steady_clock::now();
    const std::string& out = options->out;
    makeDirectories(out);
    // The pictures need only the sample: each is built and rendered (by a gnuplot process) on its
    // own thread while this one synthesises the omnidirectional IR and writes the files. What the
    // pictures read is declared before the futures, whose destructors wait for them if anything
    // here throws.
    const double duration = config.acoustics.propagation.durationSeconds;
    sim::AudioPlotOptions audioPlot;
    audioPlot.maxSeconds = 0.05;
    std::vector<std::future<void>> rendering;
    auto picture = [&rendering](std::function<plot::Figure()> figure, std::string path) {
      rendering.push_back(std::async(
          std::launch::async, [figure = std::move(figure), path = std::move(path)] { figure().writePng(path); }));
    };
    picture([&] { return sim::echogramFigure(s.propagation, duration); }, out + "/echogram.png");
    picture([&] { return sim::audioPlotFigure(s.recording.audio, audioPlot); }, out + "/recording.png");
    picture([&] { return sim::audioPlotFigure(s.binauralIr, audioPlot); }, out + "/binaural_ir.png");
    picture(
        [&] {
          return dataset::depthFigure(s.camera.width, s.camera.height, s.camera.depthM, "Depth seen by the camera");
        },
        out + "/depth.png");

    writeSampleFiles(out, s, config, options->seed, options->arrivals);
    const double filesSeconds = since(t2);
    for (auto& r : rendering) r.get();
    const double picturesSeconds = since(t2);

    printSummary(scene, pose, s, out, options->arrivals, {setupSeconds, poseSeconds, filesSeconds, picturesSeconds});
    return 0;
  };
  return {cli, run};
}

}  // namespace bv::app
