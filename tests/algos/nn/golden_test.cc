// Forward outputs and gradients against PyTorch (tests/golden/*.bin, made by make_golden.py).
#include "tests/algos/nn/golden.h"

#include <gtest/gtest.h>

#include "algos/nn/attention.h"
#include "algos/nn/mlp.h"

namespace afb::nn {
namespace {

using testing::GoldenFile;

// max |a - b| <= atol + rtol * max |b|
void ExpectClose(const std::string& what, const float* a, const float* b, int64_t n,
                 double rtol = 1e-5, double atol = 1e-6) {
  double scale = 0, worst = 0;
  int64_t at = 0;
  for (int64_t i = 0; i < n; ++i) scale = std::max(scale, double(std::abs(b[i])));
  for (int64_t i = 0; i < n; ++i)
    if (std::abs(double(a[i]) - b[i]) > worst) worst = std::abs(double(a[i]) - b[i]), at = i;
  EXPECT_LE(worst, atol + rtol * scale) << what << ": worst |ours - torch| at index " << at << ": "
                                        << a[at] << " vs " << b[at] << " (scale " << scale << ")";
}
void ExpectClose(const std::string& what, const Mat<float>& a, const Mat<float>& b) {
  ASSERT_EQ(a.rows(), b.rows()) << what;
  ASSERT_EQ(a.cols(), b.cols()) << what;
  ExpectClose(what, a.data(), b.data(), a.size());
}

TEST(GoldenTest, MlpMatchesPytorch) {
  const GoldenFile g("mlp.bin");
  ParamStore<float> ps;
  Mlp<float> mlp(&ps, "mlp", {6, 16, 16, 4}, Activation::kRelu);
  ps.Allocate();
  ASSERT_EQ(ps.size(), g["params"].size());
  std::copy_n(g["params"].data(), ps.size(), ps.params());
  MlpCache<float> cache;
  mlp.AllocateCache(&cache, 5);
  Mat<float> y(4, 5), dx = Mat<float>::Zero(6, 5);
  mlp.Forward(ps, g["x"], &cache, y);
  mlp.Backward(ps, g["x"], &cache, g["dy"], dx, &ps);
  ExpectClose("mlp y", y, g["y"]);
  ExpectClose("mlp dx", dx, g["dx"]);
  ExpectClose("mlp param grads", ps.grads(), g["grads"].data(), ps.size());
}

TEST(GoldenTest, GptBlockMatchesPytorch) {
  const GoldenFile g("gpt.bin");
  const int C = 16, NH = 2, B = 2, T = 5;
  ParamStore<float> ps;
  GptBlock<float> block(&ps, "blocks.0", C, NH, 0.1);
  ps.Allocate();
  for (const auto& e : ps.entries()) {
    const Mat<float>& w = g[e.name];
    ASSERT_EQ(w.size(), e.slice.size()) << e.name;
    ps.Param(e.slice) = Eigen::Map<const Mat<float>>(w.data(), e.slice.rows, e.slice.cols);
  }
  GptBlockCache<float> cache;
  block.AllocateCache(&cache, B, T);
  Mat<float> y(C, B * T), dx = Mat<float>::Zero(C, B * T);
  Rng rng(0);
  block.Forward(ps, g["x"], /*training=*/false, rng, &cache, y);
  block.Backward(ps, g["x"], &cache, g["dy"], dx, &ps);
  ExpectClose("gpt y", y, g["y"]);
  ExpectClose("gpt dx", dx, g["dx"]);
  for (const auto& e : ps.entries()) {
    const Mat<float>& gw = g["grad." + e.name];
    ExpectClose("grad " + e.name, ps.Grad(e.slice).data(), gw.data(), e.slice.size(), 1e-4, 1e-6);
  }
}

}  // namespace
}  // namespace afb::nn
