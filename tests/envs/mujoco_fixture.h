// Test fixture that fails on ANY MuJoCo warning: a mju_user_warning handler records every
// message, and ExpectNoDataWarnings checks each env's mjData warning counters and divergence.
#pragma once

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <mutex>
#include <string>
#include <vector>

#include "envs/env.h"

namespace afb::envs {

class MujocoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::lock_guard<std::mutex> lock(Mutex());
    Messages().clear();
    previous_ = mju_user_warning;
    mju_user_warning = &MujocoTest::Record;
  }
  void TearDown() override {
    mju_user_warning = previous_;
    std::lock_guard<std::mutex> lock(Mutex());
    for (const std::string& m : Messages()) ADD_FAILURE() << "MuJoCo warning: " << m;
  }
  // Every env of the batch: no warning counters set, nothing diverged.
  static void ExpectNoDataWarnings(BatchedEnv& env, const StepBatch& batch) {
    for (int i = 0; i < env.num_envs(); ++i) {
      for (int w = 0; w < mjNWARNING; ++w)
        EXPECT_EQ(env.data(i)->warning[w].number, 0) << "env " << i << " warning " << w;
      EXPECT_EQ(batch.diverged(i), 0) << "env " << i;
    }
  }
  static std::vector<std::string> TakeMessages() {
    std::lock_guard<std::mutex> lock(Mutex());
    std::vector<std::string> out;
    out.swap(Messages());
    return out;
  }

 private:
  static std::mutex& Mutex() {
    static std::mutex m;
    return m;
  }
  static std::vector<std::string>& Messages() {
    static std::vector<std::string> v;
    return v;
  }
  static void Record(const char* msg) {
    std::lock_guard<std::mutex> lock(Mutex());
    Messages().emplace_back(msg);
  }
  void (*previous_)(const char*) = nullptr;
};

// Bitwise equality of two batches, with a message naming the first differing field.
inline ::testing::AssertionResult BatchesEqual(const StepBatch& a, const StepBatch& b) {
  auto same = [](const auto& x, const auto& y) {
    return x.rows() == y.rows() && x.cols() == y.cols() &&
           std::memcmp(x.data(), y.data(), sizeof(*x.data()) * x.size()) == 0;
  };
  if (!same(a.obs, b.obs)) return ::testing::AssertionFailure() << "obs differ";
  if (!same(a.final_obs, b.final_obs)) return ::testing::AssertionFailure() << "final_obs differ";
  if (!same(a.reward, b.reward)) return ::testing::AssertionFailure() << "reward differs";
  if (!same(a.terminated, b.terminated)) return ::testing::AssertionFailure() << "terminated";
  if (!same(a.truncated, b.truncated)) return ::testing::AssertionFailure() << "truncated";
  if (!same(a.elapsed, b.elapsed)) return ::testing::AssertionFailure() << "elapsed differs";
  if (!same(a.reward_terms, b.reward_terms)) return ::testing::AssertionFailure() << "terms";
  if (!same(a.success, b.success)) return ::testing::AssertionFailure() << "success differs";
  if (!same(a.goal_distance, b.goal_distance)) return ::testing::AssertionFailure() << "dist";
  if (!same(a.diverged, b.diverged)) return ::testing::AssertionFailure() << "diverged";
  return ::testing::AssertionSuccess();
}

// Options for tests that do not test threading: one thread, so a loaded machine cannot slow
// them down through OpenMP barriers.
inline EnvOptions Serial(EnvOptions options = {}) {
  options.num_threads = 1;
  return options;
}

// Uniform actions in [-scale, scale] from a seeded generator: (act_dim x N).
inline Eigen::MatrixXf RandomActions(Rng* rng, int act_dim, int n, double scale = 1.0) {
  Eigen::MatrixXf a(act_dim, n);
  for (int i = 0; i < a.size(); ++i) a.data()[i] = static_cast<float>(rng->Uniform(-scale, scale));
  return a;
}

}  // namespace afb::envs
