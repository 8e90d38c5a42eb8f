// Physics sanity: walls stop the ball and the ant, starts and goals are where D4RL puts them,
// a PD controller solves maze2d, termination rules fire, divergence is contained.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "envs/env.h"
#include "envs/maze_layout.h"
#include "tests/envs/mujoco_fixture.h"

namespace afb::envs {
namespace {

using EnvPhysicsTest = MujocoTest;

TEST_F(EnvPhysicsTest, HalfCheetahNeverTerminatesAndTruncatesAt1000) {
  BatchedEnv env("halfcheetah", 1, Serial());
  StepBatch b = env.MakeBatch();
  env.Reset(1, &b);
  Rng rng(4);
  for (int t = 1; t <= 1000; ++t) {
    env.Step(RandomActions(&rng, 6, 1), &b);
    ASSERT_FALSE(b.terminated.any()) << t;
    ASSERT_EQ(b.truncated.all(), t == 1000) << t;
    ASSERT_EQ(b.elapsed(0), t);
  }
  ExpectNoDataWarnings(env, b);
}

TEST_F(EnvPhysicsTest, HopperAndWalkerTerminateUnderABadConstantAction) {
  for (const char* name : {"hopper", "walker2d"}) {
    BatchedEnv env(name, 1, Serial());
    StepBatch b = env.MakeBatch();
    env.Reset(2, &b);
    const Eigen::MatrixXf bad = Eigen::MatrixXf::Constant(env.spec().act_dim, 1, 1.0f);
    int ended_at = 0;
    for (int t = 1; t <= 1000 && !ended_at; ++t) {
      env.Step(bad, &b);
      if (b.terminated(0)) ended_at = t;
      ASSERT_FALSE(b.truncated(0)) << name << " " << t;
    }
    EXPECT_GT(ended_at, 1) << name;
    EXPECT_LT(ended_at, 300) << name;
    // the terminal step still carries the healthy bonus; final_obs shows the fall
    EXPECT_EQ(b.reward_terms(1, 0), 1.0f);
    const float height = b.final_obs(0, 0), angle = b.final_obs(1, 0);
    if (std::string(name) == "hopper")
      EXPECT_TRUE(height <= 0.7f || std::abs(angle) >= 0.2f) << height << " " << angle;
    else
      EXPECT_TRUE(height <= 0.8f || height >= 2.0f || std::abs(angle) >= 1.0f);
    EXPECT_NEAR(b.obs(0, 0), 1.25f, 0.01f) << name;  // reset state
    ExpectNoDataWarnings(env, b);
  }
}

TEST_F(EnvPhysicsTest, Maze2dWallStopsTheBall) {
  BatchedEnv env("maze2d-umaze", 1, Serial());
  StepBatch b = env.MakeBatch();
  env.Reset(0, &b);
  // start at cell (1,2) and push toward row 2, a wall cell; wall face at qpos x = 1.3
  const double qpos[2] = {1.0, 2.0}, qvel[2] = {0.0, 0.0};
  env.SetPhysicsState(0, qpos, qvel);
  const Eigen::MatrixXf push = (Eigen::MatrixXf(2, 1) << 1.0f, 0.0f).finished();
  double max_x = 0;
  for (int t = 0; t < 200; ++t) {
    env.Step(push, &b);
    max_x = std::max<double>(max_x, b.obs(0, 0));
  }
  EXPECT_GT(max_x, 1.15);  // it moved up to the wall
  EXPECT_LT(max_x, 1.3);   // and not into it (ball radius 0.1)
  EXPECT_NEAR(b.obs(1, 0), 2.0f, 0.05f);
  ExpectNoDataWarnings(env, b);
}

TEST_F(EnvPhysicsTest, Maze2dPdControllerReachesTheGoal) {
  BatchedEnv env("maze2d-umaze", 1, Serial());
  const MazeLayout& layout = Maze2dLayout("umaze");
  StepBatch b = env.MakeBatch();
  env.Reset(0, &b);
  // start in the far arm of the U, cell (3,1)
  const double qpos[2] = {3.0, 1.0}, qvel[2] = {0.0, 0.0};
  env.SetPhysicsState(0, qpos, qvel);
  const auto goal = env.goal(0);
  EXPECT_EQ(goal[0], 1.0);
  EXPECT_EQ(goal[1], 1.0);
  Eigen::MatrixXf a(2, 1);
  int reached_at = 0;
  Eigen::Vector2d pos(qpos[0], qpos[1]), vel(0, 0);
  for (int t = 1; t <= 300 && !reached_at; ++t) {
    // D4RL waypoint controller: next cell on the shortest path, a = 10 (wp - pos) - vel
    const Cell next = layout.NextCellToward(Maze2dCellAt(pos), layout.goal());
    const Eigen::Vector2d wp = Maze2dCellPoint(next);
    const Eigen::Vector2d u = 10.0 * (wp - pos) - 1.0 * vel;
    a << static_cast<float>(u.x()), static_cast<float>(u.y());
    env.Step(a, &b);
    pos << b.obs(0, 0), b.obs(1, 0);
    vel << b.obs(2, 0), b.obs(3, 0);
    if (b.success(0) > 0) reached_at = t;
  }
  ASSERT_GT(reached_at, 0) << "final distance " << b.goal_distance(0);
  EXPECT_LE(b.goal_distance(0), 0.5f);
  EXPECT_EQ(b.reward(0), 1.0f);
  EXPECT_FALSE(b.terminated(0));  // maze2d v1 never terminates by default
  ExpectNoDataWarnings(env, b);
}

TEST_F(EnvPhysicsTest, Maze2dTerminateAtGoalOption) {
  EnvOptions options;
  options.terminate_at_goal = true;
  BatchedEnv env("maze2d-umaze", 1, Serial(options));
  StepBatch b = env.MakeBatch();
  env.Reset(0, &b);
  const double qpos[2] = {1.1, 1.1}, qvel[2] = {0.0, 0.0};
  env.SetPhysicsState(0, qpos, qvel);
  env.Step(Eigen::MatrixXf::Zero(2, 1), &b);
  EXPECT_TRUE(b.terminated(0));
  EXPECT_EQ(b.success(0), 1.0f);
  EXPECT_EQ(b.reward(0), 1.0f);
}

TEST_F(EnvPhysicsTest, AntMazeStartsAtTheOriginWithGoalNearTheGCell) {
  BatchedEnv env("antmaze-umaze", 4, Serial());
  StepBatch b = env.MakeBatch();
  env.Reset(3, &b);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LE(std::abs(b.obs(0, i)), 0.1f);
    EXPECT_LE(std::abs(b.obs(1, i)), 0.1f);
    EXPECT_NEAR(b.obs(2, i), 0.75f, 0.1f);
    // D4RL goal_sampler for umaze: [0, 1.5] x [8, 9.5]
    const auto g = env.goal(i);
    EXPECT_GE(g[0], 0.0);
    EXPECT_LE(g[0], 1.5);
    EXPECT_GE(g[1], 8.0);
    EXPECT_LE(g[1], 9.5);
    EXPECT_NEAR(b.goal_distance(i), std::hypot(g[0] - b.obs(0, i), g[1] - b.obs(1, i)), 1e-4);
  }
  // goals stay fixed across autoresets (v0), and a goal override is honoured
  EnvOptions fixed;
  fixed.goal = std::array<double, 2>{4.0, 0.0};
  BatchedEnv env2("antmaze-umaze", 1, Serial(fixed));
  StepBatch b2 = env2.MakeBatch();
  env2.Reset(3, &b2);
  EXPECT_EQ(env2.goal(0)[0], 4.0);
  EXPECT_NEAR(b2.goal_distance(0), 4.0f, 0.2f);
  // random free-cell starts ("diverse" data) leave the start cell
  EnvOptions diverse;
  diverse.ant_start = AntStart::kRandomFreeCell;
  BatchedEnv env3("antmaze-medium", 16, Serial(diverse));
  StepBatch b3 = env3.MakeBatch();
  env3.Reset(3, &b3);
  int away = 0;
  const MazeLayout& layout = AntMazeLayout("medium");
  for (int i = 0; i < 16; ++i) {
    const Cell c = AntMazeCellAt(layout, Eigen::Vector2d(b3.obs(0, i), b3.obs(1, i)));
    EXPECT_FALSE(layout.IsWall(c));
    EXPECT_FALSE(c == layout.goal());
    away += !(c == layout.start());
  }
  EXPECT_GT(away, 8);
  ExpectNoDataWarnings(env, b);
}

TEST_F(EnvPhysicsTest, AntMazeWallStopsTheAnt) {
  BatchedEnv env("antmaze-umaze", 1, Serial());
  StepBatch b = env.MakeBatch();
  env.Reset(0, &b);
  const mjModel* m = env.model();
  // throw the ant at 6 m/s toward the wall row 0 (face at y = -2), then along the free row (+x)
  for (int dir = 0; dir < 2; ++dir) {
    std::vector<double> qpos(m->qpos0, m->qpos0 + m->nq), qvel(m->nv, 0.0);
    qpos[1] = dir == 0 ? -1.0 : 0.0;
    qvel[dir == 0 ? 1 : 0] = dir == 0 ? -6.0 : 6.0;
    env.SetPhysicsState(0, qpos.data(), qvel.data());
    double min_y = 1e9, max_x = -1e9;
    const Eigen::MatrixXf zero = Eigen::MatrixXf::Zero(8, 1);
    for (int t = 0; t < 15; ++t) {
      env.Step(zero, &b);
      min_y = std::min<double>(min_y, b.final_obs(1, 0));
      max_x = std::max<double>(max_x, b.final_obs(0, 0));
    }
    if (dir == 0) {
      EXPECT_GT(min_y, -2.0 + 0.25) << "torso entered the wall";
    } else {
      EXPECT_GT(max_x, 2.0) << "the free direction should not stop the ant";
    }
  }
  ExpectNoDataWarnings(env, b);
}

TEST_F(EnvPhysicsTest, AntMazeTerminatesAtTheGoal) {
  BatchedEnv env("antmaze-umaze", 1, Serial());
  StepBatch b = env.MakeBatch();
  env.Reset(0, &b);
  const mjModel* m = env.model();
  const auto g = env.goal(0);
  std::vector<double> qpos(m->qpos0, m->qpos0 + m->nq), qvel(m->nv, 0.0);
  qpos[0] = g[0];
  qpos[1] = g[1];
  env.SetPhysicsState(0, qpos.data(), qvel.data());
  env.Step(Eigen::MatrixXf::Zero(8, 1), &b);
  EXPECT_TRUE(b.terminated(0));
  EXPECT_EQ(b.reward(0), 1.0f);
  EXPECT_EQ(b.success(0), 1.0f);
  EXPECT_LE(std::abs(b.obs(0, 0)), 0.1f);  // autoreset to the start
}

// Divergence makes MuJoCo warn, so this test uses a plain fixture.
TEST(EnvDivergenceTest, DivergedEnvIsResetCountedAndTruncated) {
  auto* previous = mju_user_warning;
  mju_user_warning = [](const char*) {};
  for (const char* name : {"halfcheetah", "antmaze-umaze"}) {
    BatchedEnv env(name, 3, Serial());
    const mjModel* m = env.model();
    StepBatch b = env.MakeBatch();
    env.Reset(0, &b);
    const Eigen::MatrixXf zero = Eigen::MatrixXf::Zero(env.spec().act_dim, 3);
    env.Step(zero, &b);
    const Eigen::VectorXf last_good = b.obs.col(1);
    // env 1 gets absurd velocities, env 2 a NaN position
    std::vector<double> qpos(env.data(1)->qpos, env.data(1)->qpos + m->nq);
    std::vector<double> qvel(m->nv, 1e9);
    env.SetPhysicsState(1, qpos.data(), qvel.data());
    qpos[0] = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> zero_vel(m->nv, 0.0);
    env.SetPhysicsState(2, qpos.data(), zero_vel.data());
    env.Step(zero, &b);
    EXPECT_EQ(b.diverged(0), 0) << name;
    EXPECT_FALSE(b.truncated(0)) << name;
    for (int i : {1, 2}) {
      EXPECT_EQ(b.diverged(i), 1) << name << " env " << i;
      EXPECT_TRUE(b.truncated(i)) << name << " env " << i;
      EXPECT_FALSE(b.terminated(i)) << name << " env " << i;
      EXPECT_EQ(b.reward(i), 0.0f) << name << " env " << i;
      EXPECT_TRUE(b.obs.col(i).allFinite()) << name << " env " << i;
    }
    EXPECT_TRUE(b.final_obs.col(1).allFinite());
    // the batch keeps going
    for (int t = 0; t < 5; ++t) env.Step(zero, &b);
    EXPECT_TRUE(b.obs.allFinite());
    EXPECT_EQ(b.diverged(1), 1);
    EXPECT_EQ(b.elapsed(1), 5);
  }
  mju_user_warning = previous;
}

}  // namespace
}  // namespace afb::envs
