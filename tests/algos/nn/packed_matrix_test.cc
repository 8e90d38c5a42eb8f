// PackedMatrix: the product against a double-precision reference on the stored (rounded)
// weights, for every panel height and column remainder; the rounding stays within the format's
// half ulp; a column's result does not depend on the other columns; strided operands; range
// checks.
#include "algos/nn/packed_matrix.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "core/rng.h"

namespace afb::nn {
namespace {

Mat<float> Random(int r, int c, Rng& rng, double scale = 1) {
  Mat<float> m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = float(scale * rng.Uniform(-1, 1));
  return m;
}

class PackedMatrixTest : public ::testing::TestWithParam<WeightFormat> {};

TEST_P(PackedMatrixTest, MatchesDoubleReferenceOnTheStoredWeights) {
  Rng rng(3);
  // rows: 1 panel row block, partial 16s, several panels with a short last one (100: the bins)
  const int shapes[][3] = {{1, 1, 1},     {5, 3, 2},     {16, 8, 4},    {100, 128, 4},
                           {128, 128, 5}, {512, 128, 9}, {128, 512, 3}, {200, 17, 55}};
  for (const auto& s : shapes) {
    const int m = s[0], k = s[1], n = s[2];
    const Mat<float> W = Random(m, k, rng, 0.1), x = Random(k, n, rng);
    const Mat<float> b = Random(m, 1, rng);
    PackedMatrix p;
    p.Pack(W, b.data(), GetParam());
    Mat<float> y = Mat<float>::Constant(m, n, 7.f);
    p.Apply(x, y);
    for (int j = 0; j < n; ++j)
      for (int r = 0; r < m; ++r) {
        double ref = b(r);
        for (int i = 0; i < k; ++i) ref += double(p.Weight(r, i)) * x(i, j);
        ASSERT_NEAR(y(r, j), ref, 1e-6 * (k + 1))
            << m << "x" << k << "x" << n << " at (" << r << ", " << j << ")";
      }
  }
}

TEST_P(PackedMatrixTest, StoredWeightsAreRoundedToTheFormat) {
  Rng rng(4);
  const Mat<float> W = Random(37, 11, rng, 0.05);
  PackedMatrix p;
  p.Pack(W, nullptr, GetParam());
  // half an ulp of the format: 2^-8 (bf16, 8 significant bits), 2^-11 (fp16), 0 (fp32)
  const double rel = GetParam() == WeightFormat::kBf16   ? std::ldexp(1.0, -8)
                     : GetParam() == WeightFormat::kFp16 ? std::ldexp(1.0, -11)
                                                         : 0.0;
  for (int i = 0; i < 11; ++i)
    for (int r = 0; r < 37; ++r)
      ASSERT_LE(std::abs(p.Weight(r, i) - W(r, i)), rel * std::abs(W(r, i)) + 1e-12)
          << "(" << r << ", " << i << ")";
}

TEST_P(PackedMatrixTest, AColumnDoesNotDependOnItsNeighboursOrStrides) {
  Rng rng(5);
  const Mat<float> W = Random(100, 128, rng, 0.1), x = Random(128 + 3, 9, rng);
  PackedMatrix p;
  p.Pack(W, nullptr, GetParam());
  Mat<float> all(100 + 5, 9), one(100, 1);
  p.Apply(x.topRows(128), all.topRows(100));  // strided operands
  for (int j = 0; j < 9; ++j) {
    p.Apply(x.block(0, j, 128, 1), one);
    for (int r = 0; r < 100; ++r) ASSERT_EQ(one(r, 0), all(r, j)) << "column " << j << " row " << r;
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, PackedMatrixTest,
                         ::testing::Values(WeightFormat::kFp32, WeightFormat::kBf16,
                                           WeightFormat::kFp16),
                         [](const auto& info) {
                           return std::string(WeightFormatName(info.param));
                         });

TEST(PackedMatrixTest, RejectsWeightsOutsideTheFormat) {
  Mat<float> W = Mat<float>::Ones(3, 2);
  PackedMatrix p;
  W(1, 1) = 1e5f;
  EXPECT_THROW(p.Pack(W, nullptr, WeightFormat::kFp16), Error);
  p.Pack(W, nullptr, WeightFormat::kBf16);  // within bf16's range
  W(1, 1) = std::nanf("");
  EXPECT_THROW(p.Pack(W, nullptr, WeightFormat::kFp32), Error);
}

TEST(PackedMatrixTest, ConversionsRoundToNearestEven) {
  EXPECT_EQ(FloatToBf16(1.0f), 0x3F80);
  EXPECT_EQ(Bf16ToFloat(FloatToBf16(1.0f + 0x1.0p-8f)), 1.0f);              // tie: to even
  EXPECT_EQ(Bf16ToFloat(FloatToBf16(1.0f + 0x1.8p-8f)), 1.0f + 0x1.0p-7f);  // above the tie
  EXPECT_EQ(Fp16ToFloat(FloatToFp16(1.0f + 0x1.0p-11f)), 1.0f);
  EXPECT_EQ(Fp16ToFloat(FloatToFp16(-2.5f)), -2.5f);
}

}  // namespace
}  // namespace afb::nn
