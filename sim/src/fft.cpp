#include "bv/sim/fft.h"

#include <fftw3.h>

#include <cstring>
#include <mutex>
#include <new>

#include "bv/core/check.h"

namespace bv::sim {
namespace {

std::mutex& plannerMutex() {
  static std::mutex m;
  return m;
}

}  // namespace

struct RealFft::Plans {
  fftwf_plan forward = nullptr;
  fftwf_plan inverse = nullptr;
  ~Plans() {
    std::lock_guard<std::mutex> lock(plannerMutex());
    if (forward) fftwf_destroy_plan(forward);
    if (inverse) fftwf_destroy_plan(inverse);
  }
};

RealFft::RealFft(int size) : size_(size), plans_(std::make_unique<Plans>()) {
  BV_CHECK_GT(size, 0);
  // Planned on aligned arrays (so FFTW may use SIMD) and always executed on aligned per-thread
  // copies: the same plan, hence the same rounding, whatever buffers the caller passes.
  float* real = fftwf_alloc_real(size);
  fftwf_complex* spec = fftwf_alloc_complex(size / 2 + 1);
  if (!real || !spec) {
    fftwf_free(real);
    fftwf_free(spec);
    throw std::bad_alloc();  // out of memory, not a bug
  }
  {
    std::lock_guard<std::mutex> lock(plannerMutex());
    plans_->forward = fftwf_plan_dft_r2c_1d(size, real, spec, FFTW_ESTIMATE);
    plans_->inverse = fftwf_plan_dft_c2r_1d(size, spec, real, FFTW_ESTIMATE);
  }
  fftwf_free(real);
  fftwf_free(spec);
  if (!plans_->forward || !plans_->inverse) throw std::bad_alloc();  // FFTW plans fail only for want of memory
}

RealFft::~RealFft() = default;
RealFft::RealFft(RealFft&&) noexcept = default;
RealFft& RealFft::operator=(RealFft&&) noexcept = default;

namespace {

// Per-thread SIMD-aligned work arrays, grown on demand (never shrunk).
struct AlignedScratch {
  float* real = nullptr;
  fftwf_complex* spec = nullptr;
  int capacity = 0;
  ~AlignedScratch() {
    fftwf_free(real);
    fftwf_free(spec);
  }
  void reserve(int size) {
    if (size <= capacity) return;
    fftwf_free(real);
    fftwf_free(spec);
    real = fftwf_alloc_real(size);
    spec = fftwf_alloc_complex(size / 2 + 1);
    if (!real || !spec) {
      fftwf_free(real);
      fftwf_free(spec);
      real = nullptr;
      spec = nullptr;
      capacity = 0;
      throw std::bad_alloc();  // out of memory, not a bug
    }
    capacity = size;
  }
};

AlignedScratch& scratch(int size) {
  thread_local AlignedScratch s;
  s.reserve(size);
  return s;
}

}  // namespace

void RealFft::forward(const float* in, std::complex<float>* out) const {
  AlignedScratch& s = scratch(size_);
  std::memcpy(s.real, in, sizeof(float) * static_cast<std::size_t>(size_));
  fftwf_execute_dft_r2c(plans_->forward, s.real, s.spec);
  std::memcpy(static_cast<void*>(out), s.spec, sizeof(fftwf_complex) * static_cast<std::size_t>(bins()));
}

void RealFft::inverse(const std::complex<float>* in, float* out) const {
  // c2r overwrites its input: it runs on the copy.
  AlignedScratch& s = scratch(size_);
  std::memcpy(s.spec, static_cast<const void*>(in), sizeof(fftwf_complex) * static_cast<std::size_t>(bins()));
  fftwf_execute_dft_c2r(plans_->inverse, s.spec, s.real);
  std::memcpy(out, s.real, sizeof(float) * static_cast<std::size_t>(size_));
}

std::vector<std::complex<float>> RealFft::forward(const std::vector<float>& in) const {
  BV_CHECK_EQ(static_cast<int>(in.size()), size_);
  std::vector<std::complex<float>> out(bins());
  forward(in.data(), out.data());
  return out;
}

std::vector<float> RealFft::inverse(const std::vector<std::complex<float>>& in) const {
  BV_CHECK_EQ(static_cast<int>(in.size()), bins());
  std::vector<float> out(size_);
  inverse(in.data(), out.data());
  return out;
}

int fastFftSize(int n) {
  BV_CHECK_GT(n, 0);
  for (int m = n;; ++m) {
    int r = m;
    for (int p : {2, 3, 5})
      while (r % p == 0) r /= p;
    if (r == 1) return m;
  }
}

}  // namespace bv::sim
