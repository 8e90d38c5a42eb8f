// ant-goal (envs/tasks/ant_goal.cc): observation layout, commanded directions, reward and
// termination. The generic contract (shapes, clipping, truncation, snapshots, determinism) is
// covered by env_contract_test / env_determinism_test, which run every registered env.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "envs/env.h"
#include "tests/envs/mujoco_fixture.h"

namespace afb::envs {
namespace {

class AntGoalTest : public MujocoTest {};

Eigen::Vector2f Direction(const StepBatch& b, int i) { return b.obs.col(i).tail<2>(); }

TEST_F(AntGoalTest, ModelIsTheAntmazeAntWithoutWalls) {
  BatchedEnv env("ant-goal", 1, Serial());
  BatchedEnv maze("antmaze-umaze", 1, Serial());
  const mjModel* m = env.model();
  EXPECT_EQ(m->ngeom, 14);  // floor + 13 ant geoms
  EXPECT_EQ(m->nq, 15);
  EXPECT_EQ(m->nu, 8);
  EXPECT_EQ(m->opt.timestep, 0.02);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(env.spec().frame_skip, 5);
  for (int j = 0; j < m->nu; ++j) {
    EXPECT_EQ(m->actuator_gear[6 * j], 1.0);
    EXPECT_EQ(m->actuator_ctrlrange[2 * j + 1], 30.0);
  }
  // the ant's body masses match the antmaze model exactly
  for (int b = 0; b < m->nbody; ++b) EXPECT_EQ(m->body_mass[b], maze.model()->body_mass[b]);
}

TEST_F(AntGoalTest, ObservationIsAntmazeObs2To29PlusDirectionOfNorm10) {
  BatchedEnv env("ant-goal", 2, Serial());
  StepBatch b = env.MakeBatch();
  env.Reset(4, &b);
  Rng rng(5);
  for (int t = 0; t < 3; ++t) env.Step(RandomActions(&rng, 8, 2), &b);
  for (int i = 0; i < 2; ++i) {
    const mjData* d = env.data(i);
    for (int j = 0; j < 13; ++j) EXPECT_EQ(b.obs(j, i), static_cast<float>(d->qpos[2 + j]));
    for (int j = 0; j < 14; ++j) EXPECT_EQ(b.obs(13 + j, i), static_cast<float>(d->qvel[j]));
    EXPECT_NEAR(Direction(b, i).norm(), 10.0f, 1e-4f);
  }
  // the two envs (and their episodes) command different directions
  EXPECT_GT((Direction(b, 0) - Direction(b, 1)).norm(), 1e-3f);
}

TEST_F(AntGoalTest, DirectionsAreHeld25To250StepsAndForwardIsVelocityAlongIt) {
  BatchedEnv env("ant-goal", 1, Serial());
  StepBatch b = env.MakeBatch();
  const Eigen::MatrixXf zero = Eigen::MatrixXf::Zero(8, 1);
  std::vector<int> holds;  // lengths of the direction segments that start and end in an episode
  for (const uint64_t seed : {8, 9, 10}) {
    env.Reset(seed, &b);
    std::vector<Eigen::Vector2f> dirs{Direction(b, 0)};
    for (int t = 1; t < 1000; ++t) {
      const double x0 = env.data(0)->qpos[0], y0 = env.data(0)->qpos[1];
      const Eigen::Vector2f u = Direction(b, 0) / 10.0f;  // what the action was chosen for
      env.Step(zero, &b);
      ASSERT_FALSE(b.terminated(0)) << "step " << t;  // a passive ant stays healthy
      const double vx = (env.data(0)->qpos[0] - x0) / 0.1, vy = (env.data(0)->qpos[1] - y0) / 0.1;
      ASSERT_NEAR(b.reward_terms(0, 0), vx * u.x() + vy * u.y(), 1e-5) << "step " << t;
      ASSERT_EQ(b.reward_terms(1, 0), 0.5f);
      ASSERT_EQ(b.reward_terms(2, 0), 0.0f);
      dirs.push_back(Direction(b, 0));
    }
    // segments: runs of one direction; each change is a new direction (not a tiny jitter)
    int start = 0, changes = 0;
    for (int t = 1; t < 1000; ++t) {
      if (dirs[t] == dirs[t - 1]) continue;
      EXPECT_GT((dirs[t] - dirs[t - 1]).norm(), 1e-3f);
      holds.push_back(t - start);  // a whole segment (the episode's last one is not)
      ++changes;
      start = t;
    }
    EXPECT_GE(changes, 3) << "seed " << seed;  // ~7 expected per episode
  }
  for (const int h : holds) {
    EXPECT_GE(h, 25);
    EXPECT_LE(h, 250);
  }
  EXPECT_NE(*std::min_element(holds.begin(), holds.end()),
            *std::max_element(holds.begin(), holds.end()));
}

TEST_F(AntGoalTest, ControlCostIsTenthOfSquaredAction) {
  BatchedEnv env("ant-goal", 1, Serial());
  StepBatch b = env.MakeBatch();
  env.Reset(1, &b);
  Eigen::MatrixXf a = Eigen::MatrixXf::Constant(8, 1, 0.5f);
  a(0, 0) = 3.0f;  // clipped to 1
  env.Step(a, &b);
  EXPECT_NEAR(b.reward_terms(2, 0), -0.1 * (7 * 0.25 + 1.0), 1e-6);
}

TEST_F(AntGoalTest, TerminatesWhenFlippedOrOutOfHeightRange) {
  BatchedEnv env("ant-goal", 1, Serial());
  StepBatch b = env.MakeBatch();
  const Eigen::MatrixXf zero = Eigen::MatrixXf::Zero(8, 1);
  const mjModel* m = env.model();
  std::vector<double> qvel(m->nv, 0.0);
  struct Case {
    double z, w, x;
    bool terminated;
  };
  // upright at the start height; upside down; too high
  for (const Case c : {Case{0.75, 1, 0, false}, Case{0.6, 0, 1, true}, Case{2.0, 1, 0, true}}) {
    env.Reset(2, &b);
    std::vector<double> qpos(m->qpos0, m->qpos0 + m->nq);
    qpos[2] = c.z;
    qpos[3] = c.w;
    qpos[4] = c.x;
    env.SetPhysicsState(0, qpos.data(), qvel.data());
    env.Step(zero, &b);
    EXPECT_EQ(b.terminated(0) != 0, c.terminated) << "z " << c.z << " w " << c.w;
    EXPECT_EQ(b.reward_terms(1, 0), c.terminated ? 0.0f : 0.5f) << "z " << c.z;
    if (c.terminated) EXPECT_EQ(b.elapsed(0), 1);
  }
}

}  // namespace
}  // namespace afb::envs
