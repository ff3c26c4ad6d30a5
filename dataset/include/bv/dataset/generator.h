#pragma once
// The scene-to-dataset generator: for every sample index, a rig pose in one of the scenes, the
// two-ear recording of the chirp, the camera's depth and grayscale images, written in the
// BatVision V2 location layout (a folder per scene with train/val/test CSVs; writer.h).
//
// Reproducibility and scale:
//  - Sample i goes to scene i mod #scenes and is that scene's pose number i div #scenes; all its
//    randomness is keyed by (seed, scene, i), so a sample's bytes do not depend on which shard,
//    thread or run made it.
//  - `--shard K/N` makes the samples with i mod N == K. Each sample is finished by an atomically
//    written record `<scene>/meta/<stem>.json` with its CSV row and the checksums of its three
//    files; a sample counts as done only when its record exists and the checksums match, so a
//    killed run resumes (done samples are kept, partial or corrupted ones redone).
//  - merge() checks that every sample of every shard is done and writes the split CSVs and
//    `dataset.json` (configuration, seed, versions, per-file checksums). A single-process run is
//    shard 0/1 followed by merge(), so shards merged give the same bytes as one run.
//  - Splits are by scene: whole scenes go to train, val or test (test scenes never appear in
//    training, as the real test set is another floor), stratified by preset: within each preset's
//    scenes, in their order, the last ones are test and the ones before them val (with 3 or more
//    scenes of a preset each split with a positive ratio gets at least one), so the held-out
//    scenes cover every kind of room the training split has. Mesh files form one group; a list
//    with a group of fewer than 3 scenes is split in order as one group.
#include <cstdint>
#include <string>
#include <vector>

#include "bv/core/config.h"
#include "bv/dataset/reader.h"

namespace bv::dataset {

struct SplitRatios {
  double train = 0.8, val = 0.1, test = 0.1;  // shares of the scenes; normalised
};

struct Shard {
  std::uint32_t index = 0;  // K
  std::uint32_t count = 1;  // N
};
// Parses "K/N" with 0 <= K < N (InputError naming the flag otherwise).
Shard parseShard(const std::string& text);

struct GeneratorOptions {
  std::vector<std::string> scenes = {"preset:office"};  // scene specs for bv::scenes::loadScene
  std::uint64_t samples = 100;
  std::uint64_t seed = 1;
  DatasetFormat format = DatasetFormat::Synthetic;  // Synthetic or BatVisionV2
  SplitRatios splits;
  double maxDepthM = 12.0;        // recorded in dataset.json for the reader; the network's depth scale
  int threads = 0;                // 0: all hardware threads
  std::string configText = "{}";  // the simulation configuration (JSON) every sample is made with
  std::string configSource = "<built-in>";
};

struct GeneratorTimings {
  double sceneSeconds = 0, propagationSeconds = 0, synthesisSeconds = 0, recordingSeconds = 0, cameraSeconds = 0,
         ioSeconds = 0, wallSeconds = 0;
  std::uint64_t generated = 0;  // samples made in this run
  std::uint64_t kept = 0;       // samples already done and verified
  std::uint64_t redone = 0;     // samples whose files were missing or corrupted
};

// Makes the samples of `shard` under `outDir`. Throws InputError when `outDir` holds a dataset
// made with other options (a mismatching generation.json).
// The split of each scene (see "Splits" above): stratified by the preset a spec names
// ("preset:NAME?..."), mesh files as one group; within a group, in order, the last scenes are
// test and the ones before them val, at least one scene per split with a positive ratio from 3
// scenes on, and at least one training scene unless the training ratio is 0. When a group has
// fewer than 3 scenes (too few to hold one out for val and for test) the whole list is split in
// order as one group.
std::vector<Split> assignSceneSplits(const std::vector<std::string>& specs, const SplitRatios& ratios);

GeneratorTimings generateShard(const GeneratorOptions& options, const std::string& outDir, Shard shard);

// Writes the CSVs and dataset.json of a dataset whose shards are all done (InputError naming the
// first missing or corrupted sample otherwise).
void mergeDataset(const std::string& outDir);

// Reads the options recorded in `<outDir>/generation.json` by generateShard.
GeneratorOptions readGenerationOptions(const std::string& outDir);

// Throws InputError naming `<outDir>/generation.json` when it records other options than
// `options` (a folder without one passes): what reuses a finished dataset checks it is the one
// it asked for.
void checkGenerationRecord(const GeneratorOptions& options, const std::string& outDir);

}  // namespace bv::dataset
