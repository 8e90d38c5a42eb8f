<!-- afbench Hopper: the gym 0.18 hopper.xml model (facts.md 3.2) rewritten in LOCAL
     coordinates (the reference uses coordinate="global", removed in MuJoCo 2.3.4). Every joint
     and geom sits at the same world position as in the reference at qpos0; only the body frame
     origins of leg and foot differ (they never enter the dynamics: inertia comes from the geoms
     and joint positions are explicit). Capsule inertia: MuJoCo 2.2 exact (envs/README.md). -->
<mujoco model="hopper">
  <compiler angle="degree" coordinate="local" inertiafromgeom="true"/>
  <!-- capacities only (no effect on dynamics): MuJoCo 2.2 defaults make every mjData ~13 MB,
       which resets must zero; overflowing contacts/constraints raise a warning, which BatchedEnv
       treats as divergence (env reset), never a crash -->
  <size nconmax="50" njmax="200" nstack="50000"/>
  <default>
    <joint armature="1" damping="1" limited="true"/>
    <geom conaffinity="1" condim="1" contype="1" margin="0.001" rgba="0.8 0.6 .4 1"
          solimp=".8 .8 .01" solref=".02 1"/>
    <motor ctrllimited="true" ctrlrange="-.4 .4"/>
  </default>
  <option integrator="RK4" timestep="0.002"/>
  <worldbody>
    <light directional="true" diffuse="1 1 1" pos="0 0 1.3" dir="0 0 -1.3"/>
    <geom name="floor" type="plane" pos="0 0 0" size="20 20 .125" conaffinity="1" condim="3"
          rgba="0.8 0.9 0.8 1"/>
    <!-- torso: world z 1.05..1.45 -->
    <body name="torso" pos="0 0 1.25">
      <joint name="rootx" type="slide" axis="1 0 0" pos="0 0 0" armature="0" damping="0"
             limited="false" stiffness="0"/>
      <joint name="rootz" type="slide" axis="0 0 1" pos="0 0 0" ref="1.25" armature="0"
             damping="0" limited="false" stiffness="0"/>
      <joint name="rooty" type="hinge" axis="0 1 0" pos="0 0 0" armature="0" damping="0"
             limited="false" stiffness="0"/>
      <geom name="torso_geom" type="capsule" fromto="0 0 .2 0 0 -.2" size="0.05" friction="0.9"/>
      <!-- thigh: world z 0.6..1.05, joint at 1.05 -->
      <body name="thigh" pos="0 0 -.2">
        <joint name="thigh_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
        <geom name="thigh_geom" type="capsule" fromto="0 0 0 0 0 -.45" size="0.05"
              friction="0.9"/>
        <!-- leg: world z 0.1..0.6, joint at 0.6 -->
        <body name="leg" pos="0 0 -.45">
          <joint name="leg_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
          <geom name="leg_geom" type="capsule" fromto="0 0 0 0 0 -.5" size="0.04" friction="0.9"/>
          <!-- foot: world x -0.13..0.26 at z 0.1, joint at (0, 0, 0.1) -->
          <body name="foot" pos="0 0 -.5">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-45 45"/>
            <geom name="foot_geom" type="capsule" fromto="-.13 0 0 .26 0 0" size="0.06"
                  friction="2.0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="thigh_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="200.0"/>
    <motor joint="leg_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="200.0"/>
    <motor joint="foot_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="200.0"/>
  </actuator>
</mujoco>
