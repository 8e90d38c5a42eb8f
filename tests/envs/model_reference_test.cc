// Model numbers against the reference MJCF files (gym 0.18 assets, D4RL ant.xml and
// pointmaze/maze_model.py). Masses follow from the reference geometry and density with MuJoCo
// 2.2's exact capsule volume (the choice documented in envs/README.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "core/error.h"
#include "envs/env.h"
#include "envs/maze_layout.h"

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

// MuJoCo <= 2.1.1's capsule: a cylinder of length len + r (r/2 added at either end).
double LegacyCapsuleMass(double r, double len, double rho) { return rho * kPi * r * r * (len + r); }

TEST(LegacyCapsuleInertiaTest, HopperGetsTheOldCylinderRule) {
  EnvOptions options;
  options.capsule_inertia = CapsuleInertia::kLegacy;
  BatchedEnv legacy("hopper", 1, options), exact("hopper", 1);
  const mjModel* m = legacy.model();
  const struct {
    const char* body;
    double r, len;
  } parts[] = {
      {"torso", 0.05, 0.4}, {"thigh", 0.05, 0.45}, {"leg", 0.04, 0.5}, {"foot", 0.06, 0.39}};
  double total = 0;
  for (const auto& p : parts) {
    const int b = Id(m, mjOBJ_BODY, p.body);
    const double mass = LegacyCapsuleMass(p.r, p.len, 1000);
    total += mass;
    EXPECT_NEAR(m->body_mass[b], mass, 1e-9) << p.body;
    const double len = p.len + p.r;  // axis moment of the old cylinder, then the two others
    double in[3] = {m->body_inertia[3 * b], m->body_inertia[3 * b + 1], m->body_inertia[3 * b + 2]};
    std::sort(in, in + 3);
    EXPECT_NEAR(in[0], mass * p.r * p.r / 2, 1e-9) << p.body;
    EXPECT_NEAR(in[1], mass * (3 * p.r * p.r + len * len) / 12, 1e-9) << p.body;
    EXPECT_NEAR(in[2], in[1], 1e-9) << p.body;
    // the centre of mass stays at the capsule's centre
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(m->body_ipos[3 * b + k], exact.model()->body_ipos[3 * b + k], 1e-12) << p.body;
  }
  EXPECT_NEAR(m->body_subtreemass[Id(m, mjOBJ_BODY, "torso")], total, 1e-9);  // mj_setConst ran
  EXPECT_LT(total, exact.model()->body_subtreemass[Id(m, mjOBJ_BODY, "torso")]);

  // the same seed and actions give another trajectory (the option reaches the dynamics)
  StepBatch bl = legacy.MakeBatch(), be = exact.MakeBatch();
  legacy.Reset(7, &bl);
  exact.Reset(7, &be);
  EXPECT_EQ(bl.obs(0, 0), be.obs(0, 0));  // same reset draw
  const Eigen::MatrixXf a = Eigen::MatrixXf::Constant(3, 1, 0.5f);
  for (int t = 0; t < 20; ++t) {
    legacy.Step(a, &bl);
    exact.Step(a, &be);
  }
  EXPECT_NE(bl.obs(0, 0), be.obs(0, 0));
}

// halfcheetah's <compiler settotalmass="14"> holds in legacy mode too: the old rule's masses,
// scaled to 14 kg, as the old compiler scaled them.
TEST(LegacyCapsuleInertiaTest, HalfCheetahKeepsItsTotalMass) {
  EnvOptions options;
  options.capsule_inertia = CapsuleInertia::kLegacy;
  BatchedEnv legacy("halfcheetah", 1, options), exact("halfcheetah", 1);
  const mjModel* m = legacy.model();
  EXPECT_NEAR(m->body_subtreemass[0], 14.0, 1e-9);
  EXPECT_NEAR(exact.model()->body_subtreemass[0], 14.0, 1e-9);
  // one-capsule bodies: bthigh r 0.046 half-length 0.145, ffoot r 0.046 half-length 0.07
  const int bthigh = Id(m, mjOBJ_BODY, "bthigh"), ffoot = Id(m, mjOBJ_BODY, "ffoot");
  EXPECT_NEAR(m->body_mass[bthigh] / m->body_mass[ffoot],
              LegacyCapsuleMass(0.046, 0.29, 1) / LegacyCapsuleMass(0.046, 0.14, 1), 1e-9);
  EXPECT_EQ(SetTotalMassOf("<mujoco><compiler angle=\"radian\"/></mujoco>"), 0.0);
}

// Bodies without capsules keep exactly what MuJoCo 2.2 compiled, however their geoms combine:
// this checks the combination (parallel axes, rotated geoms, eigen frame) against the compiler.
TEST(LegacyCapsuleInertiaTest, OtherShapesKeepTheCompilersInertia) {
  const char* xml = R"(<mujoco><worldbody><body name="b" pos="0 0 1">
    <joint type="free"/>
    <geom type="sphere" size="0.1" pos="0.2 0 0" density="700"/>
    <geom type="box" size="0.1 0.2 0.05" pos="-0.1 0.1 0.3" euler="20 40 -10" density="700"/>
    <geom type="cylinder" size="0.05 0.2" pos="0 -0.2 0" euler="90 0 30" density="700"/>
    <geom type="ellipsoid" size="0.1 0.05 0.2" pos="0.1 0.2 -0.1" euler="-30 10 60" density="700"/>
  </body></worldbody></mujoco>)";
  ModelPtr before = LoadModelFromXml(xml, "shapes"), after = LoadModelFromXml(xml, "shapes");
  UseLegacyCapsuleInertia(after.get(), "shapes");
  const auto tensor = [](const mjModel* m, int b, double out[9]) {
    double rot[9];
    mju_quat2Mat(rot, m->body_iquat + 4 * b);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        out[3 * i + j] = 0;
        for (int k = 0; k < 3; ++k)
          out[3 * i + j] += rot[3 * i + k] * m->body_inertia[3 * b + k] * rot[3 * j + k];
      }
  };
  double t0[9], t1[9];
  tensor(before.get(), 1, t0);
  tensor(after.get(), 1, t1);
  EXPECT_NEAR(after->body_mass[1], before->body_mass[1], 1e-12);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(after->body_ipos[3 + k], before->body_ipos[3 + k], 1e-12);
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(t1[k], t0[k], 1e-12) << "tensor entry " << k;
}

TEST(LegacyCapsuleInertiaTest, RefusesBodiesItCannotRederive) {
  ModelPtr inertial = LoadModelFromXml(R"(<mujoco><worldbody><body>
    <joint type="free"/><inertial pos="0 0 0" mass="3" diaginertia="1 1 1"/>
    <geom type="capsule" size="0.05 0.2"/></body></worldbody></mujoco>)",
                                       "inertial");
  try {
    UseLegacyCapsuleInertia(inertial.get(), "inertial");
    ADD_FAILURE() << "an explicit <inertial> was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("explicit <inertial>"), std::string::npos) << e.what();
  }
  ModelPtr mixed = LoadModelFromXml(R"(<mujoco><worldbody><body>
    <joint type="free"/><geom type="sphere" size="0.1" density="100"/>
    <geom type="sphere" size="0.1" pos="0.3 0 0" density="900"/></body></worldbody></mujoco>)",
                                    "mixed");
  EXPECT_THROW(UseLegacyCapsuleInertia(mixed.get(), "mixed"), Error);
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
  const std::vector<std::string> names = {
      "halfcheetah",  "hopper",        "walker2d",       "maze2d-umaze",  "maze2d-medium",
      "maze2d-large", "antmaze-umaze", "antmaze-medium", "antmaze-large", "ant-goal"};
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
