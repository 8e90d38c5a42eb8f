#include "algos/nn/packed_matrix.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "core/error.h"

namespace afb::nn {

// --- conversions --------------------------------------------------------------------------------

uint16_t FloatToBf16(float x) {
  uint32_t u;
  std::memcpy(&u, &x, 4);
  u += 0x7FFFu + ((u >> 16) & 1u);  // round to nearest even (finite inputs)
  return uint16_t(u >> 16);
}

float Bf16ToFloat(uint16_t h) {
  const uint32_t u = uint32_t(h) << 16;
  float x;
  std::memcpy(&x, &u, 4);
  return x;
}

uint16_t FloatToFp16(float x) {
  const _Float16 h = static_cast<_Float16>(x);  // round to nearest even
  uint16_t u;
  std::memcpy(&u, &h, 2);
  return u;
}

float Fp16ToFloat(uint16_t u) {
  _Float16 h;
  std::memcpy(&h, &u, 2);
  return static_cast<float>(h);
}

// --- packing ------------------------------------------------------------------------------------

int64_t PackedMatrix::Offset(int r, int i) const {
  const int p0 = r / kPanelRows * kPanelRows;
  const int P = std::min(kPanelRows, rows_padded_ - p0);
  return int64_t{p0} * cols_ + int64_t{i} * P + (r - p0);
}

void PackedMatrix::Pack(CMatRef<float> W, const float* bias, WeightFormat format) {
  AFB_CHECK(W.rows() > 0 && W.cols() > 0, "PackedMatrix: {} x {} matrix", W.rows(), W.cols());
  rows_ = int(W.rows());
  cols_ = int(W.cols());
  rows_padded_ = (rows_ + 15) / 16 * 16;
  format_ = format;
  const int64_t size = int64_t{rows_padded_} * cols_;
  w32_.clear();
  w16_.clear();
  if (format == WeightFormat::kFp32)
    w32_.assign(size, 0.f);
  else
    w16_.assign(size, 0);
  for (int i = 0; i < cols_; ++i)
    for (int r = 0; r < rows_; ++r) {
      const float w = W(r, i);
      AFB_CHECK(std::isfinite(w), "PackedMatrix: weight {} at ({}, {})", w, r, i);
      const int64_t o = Offset(r, i);
      switch (format) {
        case WeightFormat::kFp32:
          w32_[o] = w;
          break;
        case WeightFormat::kBf16:
          w16_[o] = FloatToBf16(w);
          break;
        case WeightFormat::kFp16:
          AFB_CHECK(std::abs(w) <= 65504.f,
                    "PackedMatrix: weight {} at ({}, {}) is outside fp16's range (use bf16)", w, r,
                    i);
          w16_[o] = FloatToFp16(w);
          break;
      }
    }
#if !defined(__AVX512F__)
  // the portable Apply multiplies in fp32: keep the rounded 16-bit weights widened (the same
  // values, without converting every weight on every call)
  if (format != WeightFormat::kFp32) {
    w32_.assign(size, 0.f);
    for (int64_t o = 0; o < size; ++o)
      w32_[o] = format == WeightFormat::kBf16 ? Bf16ToFloat(w16_[o]) : Fp16ToFloat(w16_[o]);
  }
#endif
  has_bias_ = bias != nullptr;
  bias_.assign(rows_padded_, 0.f);
  if (has_bias_) std::copy(bias, bias + rows_, bias_.begin());
}

float PackedMatrix::Weight(int r, int i) const {
  const int64_t o = Offset(r, i);
  switch (format_) {
    case WeightFormat::kBf16:
      return Bf16ToFloat(w16_[o]);
    case WeightFormat::kFp16:
      return Fp16ToFloat(w16_[o]);
    default:
      return w32_[o];
  }
}

int64_t PackedMatrix::bytes() const { return int64_t(w32_.size()) * 4 + int64_t(w16_.size()) * 2; }

// --- the product --------------------------------------------------------------------------------

namespace {

#if defined(__AVX512F__)
// 16 stored weights widened to fp32.
template <WeightFormat F>
inline __m512 Load16(const void* p) {
  if constexpr (F == WeightFormat::kFp32) {
    return _mm512_load_ps(p);
  } else if constexpr (F == WeightFormat::kBf16) {
    const __m512i u = _mm512_cvtepu16_epi32(_mm256_load_si256(static_cast<const __m256i*>(p)));
    return _mm512_castsi512_ps(_mm512_slli_epi32(u, 16));
  } else {
    return _mm512_cvtph_ps(_mm256_load_si256(static_cast<const __m256i*>(p)));
  }
}

// One panel of R x 16 rows times NC columns: acc(r, j) = sum_i w(r, i) x(i, j), in order i.
// w: the panel (cols x 16R stored values); y rows beyond `valid` are not written.
template <WeightFormat F, int R, int NC>
void PanelKernel(const void* w, int cols, const float* x, int64_t ldx, const float* bias, float* y,
                 int64_t ldy, int valid) {
  using Elem = std::conditional_t<F == WeightFormat::kFp32, float, uint16_t>;
  const Elem* wp = static_cast<const Elem*>(w);
  __m512 acc[R][NC];
  for (int r = 0; r < R; ++r)
    for (int j = 0; j < NC; ++j) acc[r][j] = _mm512_setzero_ps();
  for (int i = 0; i < cols; ++i, wp += 16 * R) {
    __m512 wv[R];
    for (int r = 0; r < R; ++r) wv[r] = Load16<F>(wp + 16 * r);
    for (int j = 0; j < NC; ++j) {
      const __m512 xb = _mm512_set1_ps(x[i + j * ldx]);
      for (int r = 0; r < R; ++r) acc[r][j] = _mm512_fmadd_ps(wv[r], xb, acc[r][j]);
    }
  }
  for (int r = 0; r < R; ++r) {
    const int left = valid - 16 * r;
    if (left <= 0) break;
    const __m512 b = _mm512_load_ps(bias + 16 * r);
    const __mmask16 m = left >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << left) - 1);
    for (int j = 0; j < NC; ++j)
      _mm512_mask_storeu_ps(y + 16 * r + j * ldy, m, _mm512_add_ps(acc[r][j], b));
  }
}

template <WeightFormat F, int R>
void PanelColumns(const void* w, int cols, const float* x, int64_t ldx, int n, const float* bias,
                  float* y, int64_t ldy, int valid) {
  // 6 columns at a time with 64 rows (24 accumulators), 4 with fewer rows; then the rest
  constexpr int kCols = R == 4 ? 6 : 4;
  int j = 0;
  for (; j + kCols <= n; j += kCols)
    PanelKernel<F, R, kCols>(w, cols, x + j * ldx, ldx, bias, y + j * ldy, ldy, valid);
  if (kCols == 6 && n - j >= 4) {
    PanelKernel<F, R, 4>(w, cols, x + j * ldx, ldx, bias, y + j * ldy, ldy, valid);
    j += 4;
  }
  switch (n - j) {
    case 5:
      PanelKernel<F, R, 5>(w, cols, x + j * ldx, ldx, bias, y + j * ldy, ldy, valid);
      break;
    case 3:
      PanelKernel<F, R, 3>(w, cols, x + j * ldx, ldx, bias, y + j * ldy, ldy, valid);
      break;
    case 2:
      PanelKernel<F, R, 2>(w, cols, x + j * ldx, ldx, bias, y + j * ldy, ldy, valid);
      break;
    case 1:
      PanelKernel<F, R, 1>(w, cols, x + j * ldx, ldx, bias, y + j * ldy, ldy, valid);
      break;
    default:
      break;
  }
}

template <WeightFormat F>
void PanelDispatch(int R, const void* w, int cols, const float* x, int64_t ldx, int n,
                   const float* bias, float* y, int64_t ldy, int valid) {
  switch (R) {
    case 4:
      PanelColumns<F, 4>(w, cols, x, ldx, n, bias, y, ldy, valid);
      break;
    case 3:
      PanelColumns<F, 3>(w, cols, x, ldx, n, bias, y, ldy, valid);
      break;
    case 2:
      PanelColumns<F, 2>(w, cols, x, ldx, n, bias, y, ldy, valid);
      break;
    default:
      PanelColumns<F, 1>(w, cols, x, ldx, n, bias, y, ldy, valid);
      break;
  }
}
#endif

}  // namespace

void PackedMatrix::Apply(const float* x, int64_t ldx, int n, float* y, int64_t ldy) const {
  if (n <= 0) return;
  for (int p0 = 0; p0 < rows_padded_; p0 += kPanelRows) {
    const int P = std::min(kPanelRows, rows_padded_ - p0);
    const int valid = std::min(P, rows_ - p0);
    const int64_t base = int64_t{p0} * cols_;
#if defined(__AVX512F__)
    const int R = P / 16;
    switch (format_) {
      case WeightFormat::kFp32:
        PanelDispatch<WeightFormat::kFp32>(R, w32_.data() + base, cols_, x, ldx, n,
                                           bias_.data() + p0, y + p0, ldy, valid);
        break;
      case WeightFormat::kBf16:
        PanelDispatch<WeightFormat::kBf16>(R, w16_.data() + base, cols_, x, ldx, n,
                                           bias_.data() + p0, y + p0, ldy, valid);
        break;
      case WeightFormat::kFp16:
        PanelDispatch<WeightFormat::kFp16>(R, w16_.data() + base, cols_, x, ldx, n,
                                           bias_.data() + p0, y + p0, ldy, valid);
        break;
    }
#else
    // portable path: the same sums in the same order (per row, fma over the inputs in order,
    // then the bias), 16 rows at a time so the accumulators stay in registers; 16-bit formats
    // read the fp32 copy of their rounded weights that Pack keeps in this build
    const float* wp = w32_.data() + base;
    for (int r0 = 0; r0 < valid; r0 += 16)
      for (int j = 0; j < n; ++j) {
        float acc[16] = {};
        const float* xj = x + j * ldx;
        for (int i = 0; i < cols_; ++i) {
          const float xi = xj[i];
          const float* w = wp + int64_t{i} * P + r0;
          for (int r = 0; r < 16; ++r) acc[r] = std::fma(w[r], xi, acc[r]);
        }
        for (int r = 0; r < std::min(16, valid - r0); ++r)
          y[p0 + r0 + r + j * ldy] = acc[r] + bias_[p0 + r0 + r];
      }
#endif
  }
}

void PackedMatrix::Apply(CMatRef<float> x, MatRef<float> y) const {
  AFB_CHECK(x.rows() == cols_ && y.rows() == rows_ && y.cols() == x.cols(),
            "PackedMatrix {} x {}: x {} x {}, y {} x {}", rows_, cols_, x.rows(), x.cols(),
            y.rows(), y.cols());
  Apply(x.data(), x.outerStride(), int(x.cols()), y.data(), y.outerStride());
}

}  // namespace afb::nn
