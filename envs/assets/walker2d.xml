<!-- afbench Walker2d: the gym 0.18 walker2d.xml model (facts.md 3.3) rewritten in LOCAL
     coordinates (see hopper.xml for why and what changes: body frame origins only). Left foot
     friction 1.9 vs right 0.9 as in the reference. Capsule inertia: MuJoCo 2.2 exact. -->
<mujoco model="walker2d">
  <compiler angle="degree" coordinate="local" inertiafromgeom="true"/>
  <!-- capacities only (no effect on dynamics): MuJoCo 2.2 defaults make every mjData ~13 MB,
       which resets must zero; overflowing contacts/constraints raise a warning, which BatchedEnv
       treats as divergence (env reset), never a crash -->
  <size nconmax="50" njmax="200" nstack="50000"/>
  <default>
    <joint armature="0.01" damping=".1" limited="true"/>
    <geom conaffinity="0" condim="3" contype="1" density="1000" friction=".7 .1 .1"
          rgba="0.8 0.6 .4 1"/>
  </default>
  <option integrator="RK4" timestep="0.002"/>
  <worldbody>
    <light directional="true" diffuse="1 1 1" pos="0 0 1.3" dir="0 0 -1.3"/>
    <geom name="floor" type="plane" pos="0 0 0" size="40 40 40" conaffinity="1" condim="3"
          rgba="0.8 0.9 0.8 1"/>
    <body name="torso" pos="0 0 1.25">
      <joint name="rootx" type="slide" axis="1 0 0" pos="0 0 0" armature="0" damping="0"
             limited="false" stiffness="0"/>
      <joint name="rootz" type="slide" axis="0 0 1" pos="0 0 0" ref="1.25" armature="0"
             damping="0" limited="false" stiffness="0"/>
      <joint name="rooty" type="hinge" axis="0 1 0" pos="0 0 0" armature="0" damping="0"
             limited="false" stiffness="0"/>
      <geom name="torso_geom" type="capsule" fromto="0 0 .2 0 0 -.2" size="0.05" friction="0.9"/>
      <!-- right leg -->
      <body name="thigh" pos="0 0 -.2">
        <joint name="thigh_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
        <geom name="thigh_geom" type="capsule" fromto="0 0 0 0 0 -.45" size="0.05"
              friction="0.9"/>
        <body name="leg" pos="0 0 -.45">
          <joint name="leg_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
          <geom name="leg_geom" type="capsule" fromto="0 0 0 0 0 -.5" size="0.04" friction="0.9"/>
          <body name="foot" pos="0 0 -.5">
            <joint name="foot_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-45 45"/>
            <geom name="foot_geom" type="capsule" fromto="0 0 0 .2 0 0" size="0.06"
                  friction="0.9"/>
          </body>
        </body>
      </body>
      <!-- left leg: same geometry, foot friction 1.9 -->
      <body name="thigh_left" pos="0 0 -.2">
        <joint name="thigh_left_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
        <geom name="thigh_left_geom" type="capsule" fromto="0 0 0 0 0 -.45" size="0.05"
              friction="0.9" rgba=".7 .3 .6 1"/>
        <body name="leg_left" pos="0 0 -.45">
          <joint name="leg_left_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-150 0"/>
          <geom name="leg_left_geom" type="capsule" fromto="0 0 0 0 0 -.5" size="0.04"
                friction="0.9" rgba=".7 .3 .6 1"/>
          <body name="foot_left" pos="0 0 -.5">
            <joint name="foot_left_joint" type="hinge" axis="0 -1 0" pos="0 0 0" range="-45 45"/>
            <geom name="foot_left_geom" type="capsule" fromto="0 0 0 .2 0 0" size="0.06"
                  friction="1.9" rgba=".7 .3 .6 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="thigh_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
    <motor joint="leg_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
    <motor joint="foot_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
    <motor joint="thigh_left_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
    <motor joint="leg_left_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
    <motor joint="foot_left_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
  </actuator>
</mujoco>
