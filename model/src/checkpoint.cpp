#include "bv/model/torch/checkpoint.h"

#include <c10/util/Exception.h>
#include <nlohmann/json.hpp>
#include <torch/csrc/jit/serialization/pickle.h>
#include <torch/serialize/input-archive.h>
#include <torch/serialize/output-archive.h>

#include <cstring>
#include <sstream>

#include "bv/core/error.h"
#include "bv/core/fs.h"

namespace bv::model {

using Json = nlohmann::json;

namespace {
constexpr char kMagic[9] = "BVCKPT01";
constexpr std::size_t kMagicSize = 8;
constexpr std::size_t kChecksumSize = 16;
constexpr int kMetaVersion = 1;

[[noreturn]] void damaged(const std::string& path, const std::string& what) {
  throw InputError("not a usable batvision checkpoint: " + what, {path, "", "a checkpoint written by batvision"});
}
}  // namespace

std::string CheckpointMeta::json() const {
  Json j;
  j["kind"] = "batvision-checkpoint";
  j["version"] = kMetaVersion;
  j["spec"] = Json::parse(spec.toJson());
  j["train_config"] = Json::parse(trainConfigJson.empty() ? "{}" : trainConfigJson);
  j["dataset"] = {{"root", datasetRoot}, {"format", datasetFormat}, {"digest", datasetDigest}};
  j["max_depth_m"] = maxDepthM;
  j["sample_rate"] = sampleRate;
  j["pipeline"] = Json::parse(pipelineJson.empty() ? "{}" : pipelineJson);
  j["gan"] = gan;
  j["epoch"] = epoch;
  j["batch_in_epoch"] = batchInEpoch;
  j["step"] = step;
  j["best_val_l1"] = bestValL1;
  j["best_epoch"] = bestEpoch;
  j["epochs_without_improvement"] = epochsWithoutImprovement;
  j["history"] = Json::parse(historyJson);
  j["epoch_partial"] = Json::parse(epochPartialJson);
  return j.dump();
}

CheckpointMeta CheckpointMeta::parse(const std::string& text, const std::string& source) {
  try {
    const Json j = Json::parse(text);
    if (j.value("kind", "") != "batvision-checkpoint") damaged(source, "its description is not a checkpoint's");
    if (j.at("version").get<int>() != kMetaVersion)
      damaged(source, "format version " + std::to_string(j.at("version").get<int>()) + " (this build reads " +
                          std::to_string(kMetaVersion) + ")");
    CheckpointMeta m;
    m.spec = ModelSpec::fromJson(j.at("spec").dump(), source);
    m.trainConfigJson = j.at("train_config").dump();
    m.datasetRoot = j.at("dataset").at("root").get<std::string>();
    m.datasetFormat = j.at("dataset").at("format").get<std::string>();
    m.datasetDigest = j.at("dataset").at("digest").get<std::string>();
    m.maxDepthM = j.at("max_depth_m").get<double>();
    m.sampleRate = j.at("sample_rate").get<int>();
    m.pipelineJson = j.at("pipeline").dump();
    m.gan = j.at("gan").get<bool>();
    m.epoch = j.at("epoch").get<int>();
    m.batchInEpoch = j.at("batch_in_epoch").get<std::int64_t>();
    m.step = j.at("step").get<std::int64_t>();
    m.bestValL1 = j.at("best_val_l1").get<double>();
    m.bestEpoch = j.at("best_epoch").get<int>();
    m.epochsWithoutImprovement = j.at("epochs_without_improvement").get<int>();
    m.historyJson = j.at("history").dump();
    m.epochPartialJson = j.value("epoch_partial", Json::object()).dump();
    return m;
  } catch (const Json::exception& e) {
    damaged(source, std::string("its description is damaged (") + e.what() + ")");
  }
}

void saveCheckpoint(const std::string& path, const CheckpointMeta& meta, const CheckpointTensors& tensors,
                    torch::nn::Module& generator, torch::nn::Module* discriminator, torch::optim::Optimizer* optG,
                    torch::optim::Optimizer* optD) {
  torch::serialize::OutputArchive archive;
  archive.write("meta", c10::IValue(meta.json()));
  torch::serialize::OutputArchive g;
  generator.save(g);
  archive.write("G", g);
  if (discriminator) {
    torch::serialize::OutputArchive d;
    discriminator->save(d);
    archive.write("D", d);
  }
  if (optG) {
    torch::serialize::OutputArchive o;
    optG->save(o);
    archive.write("opt_g", o);
  }
  if (optD) {
    torch::serialize::OutputArchive o;
    optD->save(o);
    archive.write("opt_d", o);
  }
  archive.write("chirp", tensors.chirp.defined() ? tensors.chirp : torch::zeros({0}));
  archive.write("baseline_mean", tensors.baselineMean.defined() ? tensors.baselineMean : torch::zeros({0}));
  archive.write("baseline_rows", tensors.baselineRows.defined() ? tensors.baselineRows : torch::zeros({0}));
  std::ostringstream payload;
  archive.save_to(payload);
  const std::string bytes = payload.str();
  std::string file(kMagic, kMagicSize);
  std::uint64_t size = bytes.size();
  char sizeBytes[8];
  for (int i = 0; i < 8; ++i) sizeBytes[i] = static_cast<char>((size >> (8 * i)) & 0xff);
  file.append(sizeBytes, 8);
  file += bytes;
  file += bytesChecksum(bytes);
  writeFileAtomic(path, file);
}

LoadedCheckpoint readCheckpoint(const std::string& path) {
  if (!fileExists(path)) throw InputError("no such checkpoint", {path, "", "a .ckpt file"});
  const std::string file = readFile(path);
  if (file.size() < kMagicSize + 8 + kChecksumSize || file.compare(0, kMagicSize, kMagic, kMagicSize) != 0)
    damaged(path, file.size() < kMagicSize + 8 + kChecksumSize
                      ? "the file is too short (" + std::to_string(file.size()) + " bytes)"
                      : "it does not start with the checkpoint signature");
  std::uint64_t size = 0;
  for (int i = 0; i < 8; ++i)
    size |= static_cast<std::uint64_t>(static_cast<unsigned char>(file[kMagicSize + i])) << (8 * i);
  if (size != file.size() - kMagicSize - 8 - kChecksumSize)
    damaged(path, "it is truncated or padded (" + std::to_string(file.size()) + " bytes, the header says " +
                      std::to_string(size + kMagicSize + 8 + kChecksumSize) + ")");
  LoadedCheckpoint c;
  c.path = path;
  c.payload = file.substr(kMagicSize + 8, size);
  if (bytesChecksum(c.payload) != file.substr(file.size() - kChecksumSize))
    damaged(path, "its checksum does not match (the file is damaged)");
  try {
    torch::serialize::InputArchive archive;
    std::istringstream in(c.payload);
    archive.load_from(in);
    c10::IValue meta;
    archive.read("meta", meta);
    c.meta = CheckpointMeta::parse(meta.toStringRef(), path);
    archive.read("chirp", c.tensors.chirp);
    archive.read("baseline_mean", c.tensors.baselineMean);
    archive.read("baseline_rows", c.tensors.baselineRows);
  } catch (const c10::Error& e) {
    damaged(path, std::string("libtorch cannot read it: ") + e.what_without_backtrace());
  }
  return c;
}

namespace {
torch::serialize::InputArchive openArchive(const LoadedCheckpoint& c) {
  torch::serialize::InputArchive archive;
  std::istringstream in(c.payload);
  archive.load_from(in);
  return archive;
}
}  // namespace

void loadWeights(const LoadedCheckpoint& c, torch::nn::Module& generator, torch::nn::Module* discriminator) {
  try {
    torch::serialize::InputArchive archive = openArchive(c);
    torch::serialize::InputArchive g;
    archive.read("G", g);
    generator.load(g);
    if (discriminator) {
      torch::serialize::InputArchive d;
      if (!archive.try_read("D", d)) damaged(c.path, "it holds no discriminator (trained without --gan)");
      discriminator->load(d);
    }
  } catch (const c10::Error& e) {
    throw InputError(
        std::string("the checkpoint's weights do not fit the network it describes: ") + e.what_without_backtrace(),
        {c.path, "", "a checkpoint of this architecture"});
  }
}

void loadOptimisers(const LoadedCheckpoint& c, torch::optim::Optimizer& optG, torch::optim::Optimizer* optD) {
  try {
    torch::serialize::InputArchive archive = openArchive(c);
    torch::serialize::InputArchive o;
    if (!archive.try_read("opt_g", o)) damaged(c.path, "it holds no optimiser state (cannot resume from it)");
    optG.load(o);
    if (optD) {
      torch::serialize::InputArchive od;
      if (!archive.try_read("opt_d", od)) damaged(c.path, "it holds no discriminator optimiser state");
      optD->load(od);
    }
  } catch (const c10::Error& e) {
    damaged(c.path, std::string("its optimiser state does not fit: ") + e.what_without_backtrace());
  }
}

void saveStateDictForPython(const std::string& path, const torch::nn::Module& module) {
  c10::Dict<std::string, at::Tensor> dict;
  for (const auto& p : module.named_parameters()) dict.insert(p.key(), p.value().detach());
  for (const auto& b : module.named_buffers()) dict.insert(b.key(), b.value().detach());
  const std::vector<char> bytes = torch::jit::pickle_save(c10::IValue(dict));
  writeFileAtomic(path, std::string_view(bytes.data(), bytes.size()));
}

}  // namespace bv::model
