#pragma once
// The tiny network sizes the model tests share (every part present, a few thousand parameters).
#include "bv/model/spec.h"

namespace bv::model::testing {

inline ModelSpec tinySpec(dataset::AudioEncoding input, Arch arch, int rrdbBlocks = 1) {
  ModelSpec s;
  s.input = input;
  s.arch = arch;
  s.outputSize = 32;
  s.latentDim = 64;
  s.encoderChannels = {8, 8, 16, 16, 32, 32, 32, 64};
  s.spectrogramChannels = {4, 8, 8, 16, 16, 32, 32, 32};
  s.rrdbLowRes = 8;
  s.rrdbNf = 8;
  s.rrdbGc = 4;
  s.rrdbBlocks = rrdbBlocks;
  s.unetWidth = 4;
  s.unetLevels = 2;
  s.directChannels = {16, 16, 8, 8};
  s.discNdf = 8;
  s.discLayers = 3;
  s.inputShape =
      input == dataset::AudioEncoding::Spectrogram ? std::vector<int>{2, 257, 201} : std::vector<int>{2, 3200};
  return s;
}

}  // namespace bv::model::testing
