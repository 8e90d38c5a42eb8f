// Finite-difference checks of every loss and of the squashed Gaussian, in double.
#include "algos/nn/losses.h"

#include <gtest/gtest.h>

#include "tests/algos/nn/grad_check.h"

namespace afb::nn {
namespace {

using testing::ExpectGradMatches;
using testing::MatD;
using testing::Project;
using testing::RandomMat;

TEST(LossTest, Mse) {
  Rng rng(1);
  MatD p = RandomMat(3, 4, rng), t = RandomMat(3, 4, rng), dp = MatD::Zero(3, 4);
  const double l = MseLoss<double>(p, t, dp);
  EXPECT_NEAR(l, (p - t).squaredNorm() / 12, 1e-14);
  auto loss = [&] { return MseLoss<double>(p, t, NoInputGrad<double>()); };
  ExpectGradMatches("mse", p.data(), p.size(), dp.data(), loss);
}

TEST(LossTest, MaskedL1) {
  Rng rng(2);
  MatD p = RandomMat(3, 5, rng), t = RandomMat(3, 5, rng), dp = MatD::Zero(3, 5);
  MatD mask(1, 5);
  mask << 1, 0, 1, 1, 0;
  const double l = MaskedL1Loss<double>(p, t, mask, dp);
  double expect = 0;
  for (int n : {0, 2, 3}) expect += (p.col(n) - t.col(n)).cwiseAbs().sum();
  EXPECT_NEAR(l, expect / 9, 1e-14);
  auto loss = [&] { return MaskedL1Loss<double>(p, t, mask, NoInputGrad<double>()); };
  ExpectGradMatches("masked l1", p.data(), p.size(), dp.data(), loss);
  EXPECT_EQ(MaskedL1Loss<double>(p, t, MatD::Zero(1, 5), NoInputGrad<double>()), 0.0);
}

TEST(LossTest, SoftmaxCrossEntropy) {
  Rng rng(3);
  MatD z = RandomMat(6, 4, rng, 3.0), dz = MatD::Zero(6, 4);
  const int32_t target[4] = {2, -1, 5, 0};
  const double l = SoftmaxCrossEntropyLoss<double>(z, target, dz);
  double expect = 0;
  for (int n : {0, 2, 3}) expect += std::log(z.col(n).array().exp().sum()) - z(target[n], n);
  EXPECT_NEAR(l, expect / 3, 1e-12);
  auto loss = [&] { return SoftmaxCrossEntropyLoss<double>(z, target, NoInputGrad<double>()); };
  ExpectGradMatches("softmax ce", z.data(), z.size(), dz.data(), loss);
}

// logp and action of the squashed Gaussian, wrt mean and raw log_std (some outside the clamp).
TEST(LossTest, SquashedGaussian) {
  const int A = 3, N = 6;
  Rng rng(4);
  MatD mean = RandomMat(A, N, rng), raw = RandomMat(A, N, rng), eps = RandomMat(A, N, rng);
  raw(0, 0) = 2.5;    // above LOG_STD_MAX: no gradient
  raw(1, 2) = -21.0;  // below LOG_STD_MIN: no gradient
  MatD rl = RandomMat(1, N, rng), ra = RandomMat(A, N, rng);
  SquashedGaussianCache<double> cache;
  cache.Allocate(A, N);
  MatD logp(1, N);
  auto loss = [&] {
    SquashedGaussianForward<double>(mean, raw, eps, &cache, logp);
    return Project(rl, logp) + Project(ra, cache.action);
  };
  loss();
  MatD dmean = MatD::Zero(A, N), draw = MatD::Zero(A, N);
  SquashedGaussianBackward<double>(cache, rl, ra, dmean, draw);
  ExpectGradMatches("squashed gaussian mean", mean.data(), mean.size(), dmean.data(), loss);
  ExpectGradMatches("squashed gaussian log_std", raw.data(), raw.size(), draw.data(), loss);
  EXPECT_EQ(draw(0, 0), 0.0);
  EXPECT_EQ(draw(1, 2), 0.0);
  // logp against the textbook formula
  SquashedGaussianForward<double>(mean, raw, eps, &cache, logp);
  for (int n = 0; n < N; ++n) {
    double lp = 0;
    for (int i = 0; i < A; ++i) {
      const double ls = std::clamp(raw(i, n), -20.0, 2.0), sd = std::exp(ls);
      const double u = mean(i, n) + sd * eps(i, n);
      lp += -0.5 * std::pow((u - mean(i, n)) / sd, 2) - ls - 0.5 * std::log(2 * M_PI) -
            std::log(1 - std::pow(std::tanh(u), 2) + 1e-6);
    }
    EXPECT_NEAR(logp(0, n), lp, 1e-7) << n;  // log_std = -20 loses digits in the textbook form
  }
}

}  // namespace
}  // namespace afb::nn
