// PackedMatrix: an inference-only copy of a weight matrix for products with few columns
// (a planner's handful of candidates), y = W x (+ b).
//
// Why: at 4 columns a product is matrix-vector-like and costs what it takes to stream W. The
// AFTT model's blocks hold 3.1 MB of fp32 weights, more than a core's 2 MB L2, so every pass
// read them again from L3 (reports/results/tt-online/README.md). Stored as 16-bit floats they
// take half the bytes and stay in L2; the kernel widens them to fp32 and multiplies fp32
// activations, so only the weights are rounded.
//
// Layout: rows padded to a multiple of 16 and cut into panels of up to 64 rows; a panel stores,
// for each input column i, its rows' W(r, i) contiguously (panel-major, then i, then r), so the
// kernel reads every panel front to back.
//
// Numerics: y(r, j) = b(r) + sum_i W~(r, i) x(i, j), summed in order i = 0, 1, ... with fp32
// fused multiply-adds (W~: W rounded to the format, round-to-nearest-even). The result of a
// column therefore does not depend on how many columns are multiplied with it, nor on the
// machine's vector width (the scalar path uses std::fma in the same order).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "algos/nn/param_store.h"

namespace afb::nn {

// How a PackedMatrix stores its weights. bf16: 8-bit mantissa, fp32's range. fp16: 11-bit
// mantissa, |w| <= 65504 (Pack throws beyond that).
enum class WeightFormat { kFp32, kBf16, kFp16 };

inline const char* WeightFormatName(WeightFormat f) {
  return f == WeightFormat::kBf16 ? "bf16" : f == WeightFormat::kFp16 ? "fp16" : "fp32";
}

// fp32 <-> 16-bit conversions (round to nearest even), as the kernel stores and reads them.
uint16_t FloatToBf16(float x);
float Bf16ToFloat(uint16_t h);
uint16_t FloatToFp16(float x);
float Fp16ToFloat(uint16_t h);

class PackedMatrix {
 public:
  static constexpr int kPanelRows = 64;

  PackedMatrix() = default;
  // Packs W (rows x cols) and b (rows, or empty: no bias). Throws if a weight is not finite or
  // out of the format's range.
  void Pack(CMatRef<float> W, const float* bias, WeightFormat format);

  // y (rows x n, leading dimension ldy) = W~ x (+ b), x (cols x n, leading dimension ldx).
  // Allocates nothing.
  void Apply(const float* x, int64_t ldx, int n, float* y, int64_t ldy) const;
  void Apply(CMatRef<float> x, MatRef<float> y) const;

  // W~(r, i): the stored weight, widened back to fp32 (for tests).
  float Weight(int r, int i) const;

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  WeightFormat format() const { return format_; }
  int64_t bytes() const;  // storage of the weights

 private:
  int rows_ = 0, cols_ = 0, rows_padded_ = 0;
  WeightFormat format_ = WeightFormat::kFp32;
  // fp32 panels (16-bit formats too in a build without AVX-512: their widened values)
  std::vector<float, Eigen::aligned_allocator<float>> w32_;
  std::vector<uint16_t, Eigen::aligned_allocator<uint16_t>> w16_;  // bf16 / fp16 panels
  std::vector<float, Eigen::aligned_allocator<float>> bias_;       // (rows_padded), zero padded
  bool has_bias_ = false;

  int64_t Offset(int r, int i) const;  // index of W(r, i) in the panels
};

}  // namespace afb::nn
