// nn::Gemm: the oneDNN path against a double-precision reference, for every transpose
// combination, blocks with outer strides, and accumulation; the backend switch.
#include "algos/nn/gemm.h"

#include <gtest/gtest.h>

#include "core/rng.h"

namespace afb::nn {
namespace {

Mat<float> Random(int r, int c, Rng& rng) {
  Mat<float> m(r, c);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = float(rng.Uniform(-1, 1));
  return m;
}

// max |C - ref| / (k * max|a| max|b|) over the product
void ExpectNear(const Mat<float>& c, const Eigen::MatrixXd& ref, int k, const char* what) {
  ASSERT_EQ(c.rows(), ref.rows());
  ASSERT_EQ(c.cols(), ref.cols());
  for (Eigen::Index j = 0; j < c.cols(); ++j)
    for (Eigen::Index i = 0; i < c.rows(); ++i)
      ASSERT_NEAR(double(c(i, j)), ref(i, j), 1e-6 * k + 1e-6)
          << what << " at (" << i << ", " << j << ")";
}

class GemmTest : public ::testing::TestWithParam<GemmBackend> {};

TEST_P(GemmTest, MatchesDoubleReferenceForAllLayouts) {
  if (!GemmBackendAvailable(GetParam())) GTEST_SKIP() << "backend not in this build";
  const ScopedGemmBackend scope(GetParam());
  Rng rng(7);
  const int shapes[][3] = {{1, 1, 1},     {7, 5, 3},      {256, 64, 17},
                           {6, 256, 256}, {384, 40, 128}, {3, 2, 0}};
  for (const auto& s : shapes) {
    const int m = s[0], n = s[1], k = s[2];
    for (int ta = 0; ta < 2; ++ta)
      for (int tb = 0; tb < 2; ++tb)
        for (int acc = 0; acc < 2; ++acc) {
          const Mat<float> A = ta ? Random(k, m, rng) : Random(m, k, rng);
          const Mat<float> B = tb ? Random(n, k, rng) : Random(k, n, rng);
          const Mat<float> C0 = Random(m, n, rng);
          const Eigen::MatrixXd a = A.cast<double>(), b = B.cast<double>();
          Eigen::MatrixXd ref =
              (ta ? Eigen::MatrixXd(a.transpose()) : a) * (tb ? Eigen::MatrixXd(b.transpose()) : b);
          if (acc) ref += C0.cast<double>();
          Mat<float> C = C0;
          Gemm<float>(A, ta, B, tb, C, acc);
          ExpectNear(C, ref, k, "full matrices");
        }
  }
}

TEST_P(GemmTest, BlocksWithOuterStride) {
  if (!GemmBackendAvailable(GetParam())) GTEST_SKIP() << "backend not in this build";
  const ScopedGemmBackend scope(GetParam());
  Rng rng(8);
  // Row blocks of column-major matrices (outer stride > rows), as MLP::BackwardSplit uses them.
  const Mat<float> big_a = Random(40, 30, rng), big_b = Random(50, 20, rng);
  Mat<float> big_c = Random(60, 30, rng);
  const Mat<float> before = big_c;
  auto a = big_a.middleRows(5, 11).leftCols(13);  // 11 x 13
  auto b = big_b.middleRows(7, 13).rightCols(9);  // 13 x 9
  Gemm<float>(a, false, b, false, big_c.middleRows(20, 11).middleCols(3, 9), true);
  const Eigen::MatrixXd ref = a.cast<double>() * b.cast<double>();
  for (Eigen::Index j = 0; j < big_c.cols(); ++j)
    for (Eigen::Index i = 0; i < big_c.rows(); ++i) {
      const bool inside = i >= 20 && i < 31 && j >= 3 && j < 12;
      if (inside)
        ASSERT_NEAR(big_c(i, j), before(i, j) + ref(i - 20, j - 3), 1e-5) << i << ", " << j;
      else
        ASSERT_EQ(big_c(i, j), before(i, j)) << "outside the block changed at " << i << ", " << j;
    }
}

INSTANTIATE_TEST_SUITE_P(Backends, GemmTest,
                         ::testing::Values(GemmBackend::kEigen, GemmBackend::kDnnl),
                         [](const auto& info) { return std::string(GemmBackendName(info.param)); });

TEST(GemmBackendTest, ParseAndScope) {
  GemmBackend b;
  EXPECT_TRUE(ParseGemmBackend("eigen", &b));
  EXPECT_EQ(b, GemmBackend::kEigen);
  EXPECT_TRUE(ParseGemmBackend("onednn", &b));
  EXPECT_EQ(b, GemmBackend::kDnnl);
  EXPECT_FALSE(ParseGemmBackend("mkl", &b));
  const GemmBackend before = CurrentGemmBackend();
  {
    const ScopedGemmBackend scope(GemmBackend::kEigen);
    EXPECT_EQ(CurrentGemmBackend(), GemmBackend::kEigen);
    EXPECT_EQ(GemmKeySuffix(), "");
  }
  EXPECT_EQ(CurrentGemmBackend(), before);
}

#ifdef AFB_HAVE_DNNL
TEST(GemmBackendTest, OneDnnIsTheDefaultAndKeepsTheCallersOpenMpSetting) {
  if (std::getenv("AFB_GEMM")) GTEST_SKIP() << "AFB_GEMM is set";
  EXPECT_EQ(CurrentGemmBackend(), GemmBackend::kDnnl);
  const int before = omp_get_max_threads();
  omp_set_num_threads(2);
  Rng rng(9);
  const Mat<float> A = Random(64, 64, rng), B = Random(64, 64, rng);
  Mat<float> C(64, 64);
  const ScopedGemmBackend scope(GemmBackend::kDnnl);
  Gemm<float>(A, false, B, false, C, false);
  EXPECT_EQ(omp_get_max_threads(), 2);
  omp_set_num_threads(before);
}
#endif

}  // namespace
}  // namespace afb::nn
