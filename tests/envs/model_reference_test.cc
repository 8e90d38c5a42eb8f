// Model numbers against the reference MJCF files (gym 0.18 assets, D4RL ant.xml and
// pointmaze/maze_model.py). Masses follow from the reference geometry and density with MuJoCo
// 2.2's exact capsule volume (the choice documented in envs/README.md).
#include <gtest/gtest.h>

#include <cmath>

#include "envs/env.h"
#include "envs/maze_layout.h"
#include "suite/core/error.h"

namespace afb::envs {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Exact capsule: cylinder of length `len` plus a sphere, density rho.
double CapsuleMass(double r, double len, double rho) {
  return rho * (kPi * r * r * len + 4.0 / 3.0 * kPi * r * r * r);
}
// Axial moment of inertia of that capsule.
double CapsuleAxialInertia(double r, double len, double rho) {
  const double m_cyl = rho * kPi * r * r * len, m_sph = rho * 4.0 / 3.0 * kPi * r * r * r;
  return m_cyl * r * r / 2 + m_sph * 2 * r * r / 5;
}

int Id(const mjModel* m, mjtObj type, const char* name) {
  const int id = mj_name2id(m, type, name);
  EXPECT_GE(id, 0) << name;
  return id;
}

void ExpectRange(const mjModel* m, const char* joint, double lo, double hi) {
  const int j = Id(m, mjOBJ_JOINT, joint);
  EXPECT_TRUE(m->jnt_limited[j]) << joint;
  EXPECT_NEAR(m->jnt_range[2 * j], lo, 1e-12) << joint;
  EXPECT_NEAR(m->jnt_range[2 * j + 1], hi, 1e-12) << joint;
}

TEST(ModelReferenceTest, HalfCheetah) {
  BatchedEnv env("halfcheetah", 1);
  const mjModel* m = env.model();
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->nv, 9);
  EXPECT_EQ(m->opt.timestep, 0.01);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  double total = 0;
  for (int b = 1; b < m->nbody; ++b) total += m->body_mass[b];
  EXPECT_NEAR(total, 14.0, 1e-9);  // settotalmass
  ExpectRange(m, "bthigh", -.52, 1.05);
  ExpectRange(m, "bshin", -.785, .785);
  ExpectRange(m, "bfoot", -.4, .785);
  ExpectRange(m, "fthigh", -1, .7);
  ExpectRange(m, "fshin", -1.2, .87);
  ExpectRange(m, "ffoot", -.5, .5);
  const int bthigh = Id(m, mjOBJ_JOINT, "bthigh");
  EXPECT_EQ(m->jnt_stiffness[bthigh], 240);
  EXPECT_EQ(m->dof_damping[m->jnt_dofadr[bthigh]], 6);
  EXPECT_EQ(m->dof_armature[m->jnt_dofadr[bthigh]], 0.1);
  EXPECT_EQ(m->dof_armature[0], 0.0);  // root joints
  const double gears[6] = {120, 90, 60, 120, 60, 30};
  for (int a = 0; a < 6; ++a) EXPECT_EQ(m->actuator_gear[6 * a], gears[a]) << a;
  const int torso = Id(m, mjOBJ_GEOM, "torso");
  EXPECT_NEAR(m->geom_friction[3 * torso], 0.4, 1e-12);
  EXPECT_EQ(m->geom_conaffinity[torso], 0);
  EXPECT_EQ(m->geom_contype[Id(m, mjOBJ_GEOM, "floor")], 1);
}

TEST(ModelReferenceTest, HopperLocalFrameMatchesGlobalReference) {
  BatchedEnv env("hopper", 1);
  const mjModel* m = env.model();
  mjData* d = env.data(0);
  mj_resetData(m, d);
  mj_forward(m, d);
  EXPECT_EQ(m->nq, 6);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_EQ(m->opt.timestep, 0.002);
  EXPECT_EQ(d->qpos[1], 1.25);  // rootz ref: qpos[1] is the torso height
  // masses and inertia from reference geometry (density 1000)
  EXPECT_NEAR(m->body_mass[Id(m, mjOBJ_BODY, "torso")], CapsuleMass(0.05, 0.4, 1000), 1e-9);
  EXPECT_NEAR(m->body_mass[Id(m, mjOBJ_BODY, "thigh")], CapsuleMass(0.05, 0.45, 1000), 1e-9);
  EXPECT_NEAR(m->body_mass[Id(m, mjOBJ_BODY, "leg")], CapsuleMass(0.04, 0.5, 1000), 1e-9);
  EXPECT_NEAR(m->body_mass[Id(m, mjOBJ_BODY, "foot")], CapsuleMass(0.06, 0.39, 1000), 1e-9);
  const int torso = Id(m, mjOBJ_BODY, "torso");
  EXPECT_NEAR(m->body_inertia[3 * torso + 2], CapsuleAxialInertia(0.05, 0.4, 1000), 1e-9);
  // world positions at qpos0 equal the reference's global coordinates
  const int thigh_j = Id(m, mjOBJ_JOINT, "thigh_joint"), leg_j = Id(m, mjOBJ_JOINT, "leg_joint");
  const int foot_j = Id(m, mjOBJ_JOINT, "foot_joint");
  EXPECT_NEAR(d->xanchor[3 * thigh_j + 2], 1.05, 1e-12);
  EXPECT_NEAR(d->xanchor[3 * leg_j + 2], 0.6, 1e-12);
  EXPECT_NEAR(d->xanchor[3 * foot_j + 2], 0.1, 1e-12);
  const int foot_g = Id(m, mjOBJ_GEOM, "foot_geom");
  EXPECT_NEAR(d->geom_xpos[3 * foot_g + 0], (-0.13 + 0.26) / 2, 1e-12);
  EXPECT_NEAR(d->geom_xpos[3 * foot_g + 2], 0.1, 1e-12);
  const int torso_g = Id(m, mjOBJ_GEOM, "torso_geom");
  EXPECT_NEAR(d->geom_xpos[3 * torso_g + 2], 1.25, 1e-12);
  // joints, contact, gear
  ExpectRange(m, "thigh_joint", -150 * kDeg, 0);
  ExpectRange(m, "leg_joint", -150 * kDeg, 0);
  ExpectRange(m, "foot_joint", -45 * kDeg, 45 * kDeg);
  EXPECT_EQ(m->dof_armature[m->jnt_dofadr[thigh_j]], 1.0);
  EXPECT_EQ(m->dof_damping[m->jnt_dofadr[thigh_j]], 1.0);
  EXPECT_EQ(m->jnt_axis[3 * thigh_j + 1], -1.0);
  EXPECT_NEAR(m->geom_friction[3 * foot_g], 2.0, 1e-12);
  EXPECT_EQ(m->geom_condim[foot_g], 1);
  EXPECT_NEAR(m->geom_margin[foot_g], 0.001, 1e-12);
  EXPECT_EQ(m->geom_condim[Id(m, mjOBJ_GEOM, "floor")], 3);
  for (int a = 0; a < 3; ++a) EXPECT_EQ(m->actuator_gear[6 * a], 200.0);
}

TEST(ModelReferenceTest, Walker2d) {
  BatchedEnv env("walker2d", 1);
  const mjModel* m = env.model();
  mjData* d = env.data(0);
  mj_resetData(m, d);
  mj_forward(m, d);
  EXPECT_EQ(m->nq, 9);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_NEAR(m->body_mass[Id(m, mjOBJ_BODY, "foot")], CapsuleMass(0.06, 0.2, 1000), 1e-9);
  EXPECT_NEAR(m->body_mass[Id(m, mjOBJ_BODY, "foot_left")], CapsuleMass(0.06, 0.2, 1000), 1e-9);
  EXPECT_NEAR(m->geom_friction[3 * Id(m, mjOBJ_GEOM, "foot_geom")], 0.9, 1e-12);
  EXPECT_NEAR(m->geom_friction[3 * Id(m, mjOBJ_GEOM, "foot_left_geom")], 1.9, 1e-12);
  // a single friction number keeps the class's torsional/rolling values (.1 .1)
  EXPECT_NEAR(m->geom_friction[3 * Id(m, mjOBJ_GEOM, "foot_geom") + 1], 0.1, 1e-12);
  ExpectRange(m, "foot_left_joint", -45 * kDeg, 45 * kDeg);
  const int thigh_j = Id(m, mjOBJ_JOINT, "thigh_left_joint");
  EXPECT_EQ(m->dof_armature[m->jnt_dofadr[thigh_j]], 0.01);
  EXPECT_EQ(m->dof_damping[m->jnt_dofadr[thigh_j]], 0.1);
  EXPECT_NEAR(d->xanchor[3 * Id(m, mjOBJ_JOINT, "foot_left_joint") + 2], 0.1, 1e-12);
  const int foot_g = Id(m, mjOBJ_GEOM, "foot_left_geom");
  EXPECT_NEAR(d->geom_xpos[3 * foot_g], 0.1, 1e-12);
  for (int a = 0; a < 6; ++a) EXPECT_EQ(m->actuator_gear[6 * a], 100.0);
}

TEST(ModelReferenceTest, AntMazeAnt) {
  BatchedEnv env("antmaze-umaze", 1);
  const mjModel* m = env.model();
  EXPECT_EQ(m->nq, 15);
  EXPECT_EQ(m->nv, 14);
  EXPECT_EQ(m->opt.timestep, 0.02);
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  EXPECT_NEAR(m->body_mass[Id(m, mjOBJ_BODY, "torso")], 5.0 * 4.0 / 3.0 * kPi * 0.25 * 0.25 * 0.25,
              1e-12);
  const double leg = 0.2 * std::sqrt(2.0);
  EXPECT_NEAR(m->body_mass[Id(m, mjOBJ_BODY, "aux_1")], CapsuleMass(0.08, leg, 5.0), 1e-12);
  EXPECT_NEAR(m->body_mass[Id(m, mjOBJ_BODY, "ankle_1_body")], CapsuleMass(0.08, 2 * leg, 5.0),
              1e-12);
  ExpectRange(m, "hip_1", -30 * kDeg, 30 * kDeg);
  ExpectRange(m, "ankle_1", 30 * kDeg, 70 * kDeg);
  ExpectRange(m, "ankle_2", -70 * kDeg, -30 * kDeg);
  ExpectRange(m, "ankle_3", -70 * kDeg, -30 * kDeg);
  ExpectRange(m, "ankle_4", 30 * kDeg, 70 * kDeg);
  EXPECT_EQ(m->dof_armature[6], 1.0);
  EXPECT_EQ(m->dof_damping[6], 1.0);
  EXPECT_EQ(m->dof_armature[0], 0.0);
  const int g = Id(m, mjOBJ_GEOM, "left_ankle_geom");
  EXPECT_NEAR(m->geom_margin[g], 0.01, 1e-12);
  EXPECT_NEAR(m->geom_friction[3 * g + 1], 0.5, 1e-12);
  EXPECT_NEAR(m->geom_solimp[mjNIMP * g], 0.8, 1e-12);
  for (int a = 0; a < 8; ++a) {
    EXPECT_EQ(m->actuator_gear[6 * a], 1.0);
    EXPECT_EQ(m->actuator_ctrlrange[2 * a], -30.0);
    EXPECT_EQ(m->actuator_ctrlrange[2 * a + 1], 30.0);
  }
  // actuator order: hip_4, ankle_4, hip_1, ...
  EXPECT_EQ(m->actuator_trnid[0], Id(m, mjOBJ_JOINT, "hip_4"));
  EXPECT_EQ(m->actuator_trnid[2 * 2], Id(m, mjOBJ_JOINT, "hip_1"));
  EXPECT_EQ(m->body_pos[3 * Id(m, mjOBJ_BODY, "torso") + 2], 0.75);
}

TEST(ModelReferenceTest, MazeWallsFromLayouts) {
  for (const char* size : {"umaze", "medium", "large"}) {
    // maze2d: box (0.5, 0.5, 0.2) at (r+1, c+1, 0) per wall cell
    BatchedEnv maze(std::string("maze2d-") + size, 1);
    const mjModel* m = maze.model();
    const MazeLayout& layout = Maze2dLayout(size);
    int walls = 0;
    for (int r = 0; r < layout.rows(); ++r)
      for (int c = 0; c < layout.cols(); ++c) {
        if (!layout.IsWall({r, c})) continue;
        ++walls;
        const int g =
            Id(m, mjOBJ_GEOM, ("wall_" + std::to_string(r) + "_" + std::to_string(c)).c_str());
        EXPECT_EQ(m->geom_pos[3 * g], r + 1.0);
        EXPECT_EQ(m->geom_pos[3 * g + 1], c + 1.0);
        EXPECT_EQ(m->geom_size[3 * g + 2], 0.2);
      }
    EXPECT_EQ(m->ngeom, walls + 2) << size;  // + ground + ball
    const int ball = Id(m, mjOBJ_BODY, "particle");
    EXPECT_NEAR(m->body_mass[ball], 1000 * 4.0 / 3.0 * kPi * 1e-3, 1e-9);
    EXPECT_EQ(m->dof_damping[0], 1.0);
    EXPECT_EQ(m->opt.gravity[2], 0.0);
    EXPECT_EQ(m->opt.integrator, mjINT_EULER);
    EXPECT_EQ(m->opt.iterations, 20);
    EXPECT_EQ(m->actuator_gear[0], 100.0);
    // antmaze: 4 x 4 x 2 m boxes, R cell at the origin
    BatchedEnv ant(std::string("antmaze-") + size, 1);
    const mjModel* am = ant.model();
    const int g = Id(am, mjOBJ_GEOM, "block_0_0");
    EXPECT_EQ(am->geom_pos[3 * g], -4.0);
    EXPECT_EQ(am->geom_pos[3 * g + 1], -4.0);
    EXPECT_EQ(am->geom_pos[3 * g + 2], 1.0);
    EXPECT_EQ(am->geom_size[3 * g], 2.0);
    EXPECT_EQ(am->geom_size[3 * g + 2], 1.0);
    EXPECT_EQ(am->ngeom, walls + 14) << size;  // + floor + 13 ant geoms
  }
}

TEST(ModelReferenceTest, SpecsAndRegistry) {
  const std::vector<std::string> names = {"halfcheetah",   "hopper",         "walker2d",
                                          "maze2d-umaze",  "maze2d-medium",  "maze2d-large",
                                          "antmaze-umaze", "antmaze-medium", "antmaze-large",
                                          "ant-goal"};
  EXPECT_EQ(EnvNames(), names);
  const int limits[] = {1000, 1000, 1000, 300, 600, 800, 700, 1000, 1000, 1000};
  const int obs[] = {17, 11, 17, 4, 4, 4, 29, 29, 29, 29};
  const int act[] = {6, 3, 6, 2, 2, 2, 8, 8, 8, 8};
  const double dt[] = {0.05, 0.008, 0.008, 0.01, 0.01, 0.01, 0.1, 0.1, 0.1, 0.1};
  for (size_t k = 0; k < names.size(); ++k) {
    const EnvSpec s = MakeEnvSpec(names[k]);
    EXPECT_EQ(s.max_episode_steps, limits[k]) << names[k];
    EXPECT_EQ(s.obs_dim, obs[k]) << names[k];
    EXPECT_EQ(s.act_dim, act[k]) << names[k];
    EXPECT_NEAR(s.timestep * s.frame_skip, dt[k], 1e-12) << names[k];
  }
  try {
    MakeEnvSpec("ant");
    FAIL() << "expected afb::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("antmaze-large"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace afb::envs
