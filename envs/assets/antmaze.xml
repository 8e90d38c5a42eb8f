<!-- afbench AntMaze ant: D4RL d4rl/locomotion/assets/ant.xml (facts.md 3.6): timestep 0.02, RK4,
     motors with gear 1 and ctrlrange +-30 (the env maps actions in [-1,1] onto it). The maze
     walls are generated in C++ (envs/tasks/antmaze.cc) from envs/maze_layout.cc and inserted at
     the marker below, as D4RL's maze_env.py appends them to the worldbody. Capsule inertia:
     MuJoCo 2.2 exact (envs/README.md). -->
<mujoco model="antmaze">
  <compiler angle="degree" coordinate="local" inertiafromgeom="true"/>
  <!-- capacities only (no effect on dynamics): MuJoCo 2.2 defaults make every mjData ~13 MB,
       which resets must zero; overflowing contacts/constraints raise a warning, which BatchedEnv
       treats as divergence (env reset), never a crash -->
  <size nconmax="100" njmax="300" nstack="100000"/>
  <option timestep="0.02" integrator="RK4"/>
  <default>
    <joint limited="true" armature="1" damping="1"/>
    <geom condim="3" conaffinity="0" margin="0.01" friction="1 0.5 0.5" solref=".02 1"
          solimp=".8 .8 .01" rgba="0.8 0.6 0.4 1" density="5.0"/>
  </default>
  <worldbody>
    <light directional="true" diffuse="1 1 1" pos="0 0 1.3" dir="0 0 -1.3"/>
    <geom name="floor" type="plane" pos="0 0 0" size="40 40 40" conaffinity="1" condim="3"
          rgba="0.8 0.9 0.8 1"/>
    <body name="torso" pos="0 0 0.75">
      <geom name="torso_geom" type="sphere" size="0.25" pos="0 0 0" rgba="0.3 0.9 0.5 1"/>
      <joint name="root" type="free" limited="false" pos="0 0 0" axis="0 0 1" margin="0.01"
             armature="0" damping="0"/>
      <!-- leg 1: front left (+x, +y) -->
      <body name="front_left_leg" pos="0 0 0">
        <geom name="aux_1_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0"/>
        <body name="aux_1" pos="0.2 0.2 0">
          <joint name="hip_1" type="hinge" pos="0 0 0" axis="0 0 1" range="-30 30"/>
          <geom name="left_leg_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 0.2 0"/>
          <body name="ankle_1_body" pos="0.2 0.2 0">
            <joint name="ankle_1" type="hinge" pos="0 0 0" axis="-1 1 0" range="30 70"/>
            <geom name="left_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 0.4 0.4 0"/>
          </body>
        </body>
      </body>
      <!-- leg 2: front right (-x, +y) -->
      <body name="front_right_leg" pos="0 0 0">
        <geom name="aux_2_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0"/>
        <body name="aux_2" pos="-0.2 0.2 0">
          <joint name="hip_2" type="hinge" pos="0 0 0" axis="0 0 1" range="-30 30"/>
          <geom name="right_leg_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 0.2 0"/>
          <body name="ankle_2_body" pos="-0.2 0.2 0">
            <joint name="ankle_2" type="hinge" pos="0 0 0" axis="1 1 0" range="-70 -30"/>
            <geom name="right_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 -0.4 0.4 0"/>
          </body>
        </body>
      </body>
      <!-- leg 3: back (-x, -y) -->
      <body name="back_leg" pos="0 0 0">
        <geom name="aux_3_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0"/>
        <body name="aux_3" pos="-0.2 -0.2 0">
          <joint name="hip_3" type="hinge" pos="0 0 0" axis="0 0 1" range="-30 30"/>
          <geom name="back_leg_geom" type="capsule" size="0.08" fromto="0 0 0 -0.2 -0.2 0"/>
          <body name="ankle_3_body" pos="-0.2 -0.2 0">
            <joint name="ankle_3" type="hinge" pos="0 0 0" axis="-1 1 0" range="-70 -30"/>
            <geom name="third_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 -0.4 -0.4 0"/>
          </body>
        </body>
      </body>
      <!-- leg 4: right back (+x, -y) -->
      <body name="right_back_leg" pos="0 0 0">
        <geom name="aux_4_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0"/>
        <body name="aux_4" pos="0.2 -0.2 0">
          <joint name="hip_4" type="hinge" pos="0 0 0" axis="0 0 1" range="-30 30"/>
          <geom name="rightback_leg_geom" type="capsule" size="0.08" fromto="0 0 0 0.2 -0.2 0"/>
          <body name="ankle_4_body" pos="0.2 -0.2 0">
            <joint name="ankle_4" type="hinge" pos="0 0 0" axis="1 1 0" range="30 70"/>
            <geom name="fourth_ankle_geom" type="capsule" size="0.08" fromto="0 0 0 0.4 -0.4 0"/>
          </body>
        </body>
      </body>
    </body>
    <!-- AFB_MAZE_WALLS -->
  </worldbody>
  <actuator>
    <!-- order as in D4RL: leg 4, leg 1, leg 2, leg 3 -->
    <motor joint="hip_4" ctrlrange="-30.0 30.0" ctrllimited="true"/>
    <motor joint="ankle_4" ctrlrange="-30.0 30.0" ctrllimited="true"/>
    <motor joint="hip_1" ctrlrange="-30.0 30.0" ctrllimited="true"/>
    <motor joint="ankle_1" ctrlrange="-30.0 30.0" ctrllimited="true"/>
    <motor joint="hip_2" ctrlrange="-30.0 30.0" ctrllimited="true"/>
    <motor joint="ankle_2" ctrlrange="-30.0 30.0" ctrllimited="true"/>
    <motor joint="hip_3" ctrlrange="-30.0 30.0" ctrllimited="true"/>
    <motor joint="ankle_3" ctrlrange="-30.0 30.0" ctrllimited="true"/>
  </actuator>
</mujoco>
