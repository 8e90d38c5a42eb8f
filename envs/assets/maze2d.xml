<!-- afbench maze2d point mass: D4RL d4rl/pointmaze/maze_model.py point_maze() (facts.md 3.5).
     The walls are generated in C++ (envs/tasks/maze2d.cc) from envs/maze_layout.cc and inserted
     at the marker below: one box of half-size (0.5, 0.5, 0.2) at world (row+1, col+1, 0) per
     wall cell. The ball body sits at world (1.2, 1.2, 0), so qpos = world - 1.2. -->
<mujoco model="maze2d">
  <compiler inertiafromgeom="true" angle="radian" coordinate="local"/>
  <!-- capacities only (no effect on dynamics): MuJoCo 2.2 defaults make every mjData ~13 MB,
       which resets must zero; overflowing contacts/constraints raise a warning, which BatchedEnv
       treats as divergence (env reset), never a crash -->
  <size nconmax="20" njmax="40" nstack="10000"/>
  <option timestep="0.01" gravity="0 0 0" iterations="20" integrator="Euler"/>
  <default>
    <joint damping="1" limited="false"/>
    <geom friction=".5 .1 .1" density="1000" margin="0.002" condim="1" contype="2"
          conaffinity="1"/>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="40 40 0.25" pos="0 0 -0.1" contype="1" conaffinity="0"
          rgba="0.2 0.3 0.4 1"/>
    <body name="particle" pos="1.2 1.2 0">
      <geom name="particle_geom" type="sphere" size="0.1" contype="1" rgba="0 0 1 1"/>
      <joint name="ball_x" type="slide" pos="0 0 0" axis="1 0 0"/>
      <joint name="ball_y" type="slide" pos="0 0 0" axis="0 1 0"/>
    </body>
    <!-- AFB_MAZE_WALLS -->
  </worldbody>
  <actuator>
    <motor joint="ball_x" ctrlrange="-1.0 1.0" ctrllimited="true" gear="100"/>
    <motor joint="ball_y" ctrlrange="-1.0 1.0" ctrllimited="true" gear="100"/>
  </actuator>
</mujoco>
