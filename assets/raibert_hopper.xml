<!--
  Raibert's planar one-leg hopper ([Raibert86], Sec. II; M. H. Raibert, "Legged Robots That
  Balance", 1986). A body and one telescoping leg joined by an actuated hip hinge, held to the
  sagittal (x-z) plane. The leg's axial spring acts in series with a hydraulic thrust actuator.

  Every physical figure of the robot lives in this file. Sources:
    [P3] shared reference parameters, section 3: the simulation parameter set of the open
         RaibertFast code (hopperParameters.m), said to follow Raibert's 1984 simulations.
    [D]  chosen here (not given by any source); the reason is stated beside it.

  Kinematic chain:  world -x,z,pitch-> body -hip hinge-> housing -leg_thrust slide-> piston
                    -leg_spring slide-> leg (with foot)
  Sign conventions: pitch and hip angles are rotations about +y (positive tips the body nose
  down / swings the foot backwards, towards -x); leg_thrust > 0 extends the leg; leg_spring > 0
  is compression.
-->
<mujoco model="raibert_hopper">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <!-- 0.5 ms steps resolve the landing transient; implicitfast integrates the servo damping.
       Measured (on the earlier 0.012 s contact) with python -m legged_envs.train.studies.hopper_physics_check
       (its docstring gives the options: seeds 0-2, 0.3 / 0.5 / 1.0 m/s, 15 s; expert, mujoco 4.2.0, 100 Hz control kept):
       0.5 ms: speed error -0.009..-0.030 m/s, max |pitch| at 1 m/s 4.29-4.63 deg, ~7,200
       env+expert steps/s; 1 ms: -0.001..-0.033 m/s, 4.77-4.98 deg (the test bound is 5.0),
       ~11,000 steps/s (1.5x); 0.25 ms: -0.009..-0.029 m/s, 4.09-4.31 deg; no fall. 1 ms passes
       tests/test_raibert_hopper.py but leaves the pitch peak 0.02 deg under its bound and the
       speed error at 0.5 m/s 0.012 m/s worse, so 0.5 ms is kept.
       Contact: the default pyramidal cone, impratio 1 (cone="elliptic" impratio="100", as in
       Menagerie's legged robots, cuts the foot creep only 10 %; impratio 1 to 10^4 changes
       nothing; the same command, variants 1 and 3): the contact itself is on the foot geom, below. -->
  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <!-- a sky for rendered frames (visual only: no geom, no physics) -->
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.85" rgb2="0.1 0.12 0.15"
             width="128" height="768"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.3 0.35" rgb2="0.35 0.4 0.45"
             width="256" height="256" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="2 2" texuniform="true"/>
    <material name="body" rgba="0.75 0.45 0.2 1"/>
    <material name="leg" rgba="0.3 0.55 0.8 1"/>
    <!-- uneven ground for robustness tests, 20 m x 4 m at 5 cm resolution: 0.2 m below the
         floor (out of reach) unless PerturbationWrapper(terrain_roughness=...) raises bumps -->
    <hfield name="terrain" nrow="81" ncol="401" size="10 2 0.4 0.05"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0" density="0"/>
  </default>

  <worldbody>
    <light pos="0 -2 4" dir="0 0.4 -1" directional="true"/>
    <!-- friction 1.0 [D]: a rubber foot on a lab floor; the gait needs well under 0.5. -->
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1"
          friction="1.0 0.005 0.0001" condim="3"/>
    <geom name="terrain" type="hfield" hfield="terrain" pos="8 0 -0.2" contype="1" conaffinity="1"
          material="grid" friction="1.0 0.005 0.0001" condim="3"/>
    <!-- Body frame origin is the hip; root_z is the hip height above the floor. -->
    <body name="body" pos="0 0 0">
      <camera name="side" mode="trackcom" pos="0 -4.0 0.2" xyaxes="1 0 0 0 0 1"/>
      <joint name="root_x" type="slide" axis="1 0 0" limited="false"/>
      <joint name="root_z" type="slide" axis="0 0 1" limited="false"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0" limited="false"/>
      <!-- body mass 10 kg, pitch inertia 10 kg m^2 about its COM, COM 0.4 m above the hip [P3];
           the roll/yaw entries do not act in the plane and are set equal [D]. -->
      <inertial pos="0 0 0.4" mass="10" diaginertia="10 10 10"/>
      <geom name="body_geom" type="capsule" fromto="-0.35 0 0.4 0.35 0 0.4" size="0.08" material="body"/>
      <geom name="body_strut" type="capsule" fromto="0 0 0 0 0 0.4" size="0.03" material="body"/>
      <body name="housing">
        <!-- hip sweep +-1.0 rad [D]: ample for foot placement at 1 m/s. -->
        <joint name="hip" type="hinge" axis="0 1 0" range="-1.0 1.0" damping="0.1"/>
        <!-- actuator housing: 0.1 kg [D], small next to the leg so the leg figures of [P3] dominate -->
        <inertial pos="0 0 -0.05" mass="0.1" diaginertia="0.001 0.001 0.001"/>
        <geom name="housing_geom" type="cylinder" fromto="0 0 0.05 0 0 -0.15" size="0.045" material="leg"/>
        <body name="piston">
          <!-- hydraulic stroke -0.1 (retracted for flight clearance) to +0.2 m extension [D] -->
          <joint name="leg_thrust" type="slide" axis="0 0 -1" range="-0.1 0.2" damping="1"/>
          <inertial pos="0 0 -0.1" mass="0.1" diaginertia="0.001 0.001 0.001"/>
          <body name="leg">
            <!-- axial spring: 1000 N/m, unloaded (springref 0) at the 1.0 m rest length [P3];
                 0.3 m of compression stroke between stiff stops (solreflimit 4 ms) [D]; light damping 2 N s/m [D]
                 for the real spring's losses. -->
            <joint name="leg_spring" type="slide" axis="0 0 1" range="0 0.3" stiffness="1000"
                   springref="0" damping="2" solreflimit="0.004 1"/>
            <!-- leg mass 1 kg, inertia 1 kg m^2 about its COM, COM 0.5 m above the foot [P3] -->
            <inertial pos="0 0 -0.5" mass="1" diaginertia="1 1 1"/>
            <geom name="leg_geom" type="capsule" fromto="0 0 -0.2 0 0 -0.97" size="0.02" material="leg"/>
            <!-- foot at the 1.0 m rest length; radius 0.03 m [D].
                 Contact [D]: priority="1" makes the foot's solref / solimp / friction the
                 contact's against the floor and the terrain (without it MuJoCo's solmix rule
                 averages them: the earlier solref 0.004 s with the floor's default 0.02 s ran
                 at 0.012 s, and the loaded foot crept). Time constant 0.003 s (>= 2 timesteps),
                 critically damped: the stiffest that keeps the expert's outcomes. Measured with
                 python -m legged_envs.train.studies.hopper_physics_check with the contact options its docstring
                 gives (variants 7 0 2 4 8 9, seeds 0-2, 0.5 / 1.0 m/s, 15 s; mujoco 4.2.0; ranges over seeds;
                 creep: contact-point speed while loaded, > 50 N; no fall anywhere)
                 contact      cmd  creep median  creep p90  speed err     stride     hop height  max|pitch|
                                   mm/s          mm/s       m/s           m          m           deg
                 0.012 s old  0.5  10.4-10.7     16.9-17.3  -0.019..-0.021 0.367-0.400 0.287-0.291 2.59-2.66
                              1.0  22.0-23.7     36.8-39.3  -0.013..-0.030 0.725-0.796 0.273-0.335 4.29-4.63
                 0.003 s new  0.5   2.6-2.7       4.5-4.7   -0.017..-0.025 0.343-0.366 0.258-0.262 2.82-2.95
                              1.0   6.4-6.6      10.4-10.8  -0.010..-0.015 0.723-0.771 0.275-0.333 4.50-4.90
                 0.004 s gives 3.7 / 8.6 mm/s (pitch 4.47-4.70 deg); 0.002 s 1.9 / 4.3 mm/s but
                 max |pitch| 5.05 deg (over the test's 5.0) and -0.046 m/s at 1 m/s (seed 0);
                 0.0015 s 5.57 deg and -0.061 m/s; 0.001 s (2 timesteps) 5.25-5.72 deg. -->
            <geom name="foot" type="sphere" pos="0 0 -1.0" size="0.03" material="leg"
                  contype="1" conaffinity="1" condim="3" priority="1" solref="0.003 1"/>
            <site name="foot_touch" pos="0 0 -1.0" size="0.035"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- hip torque limit 150 N m [D]: swings the 1.25 kg m^2 leg through 0.6 rad in a 0.25 s
         flight and holds the 10 kg m^2 body against the stance servo of eq. (1). -->
    <motor name="hip_torque" joint="hip" ctrlrange="-150 150"/>
    <!-- hydraulic thrust actuator: a position servo ([Raibert86], eq. (10)) on the leg_thrust
         stroke; force limit 800 N [D], over three times body weight, enough to hop from rest. -->
    <position name="leg_thrust" joint="leg_thrust" ctrlrange="-0.1 0.2" kp="30000" kv="400"
              forcerange="-800 800"/>
  </actuator>

  <sensor>
    <touch name="foot_touch" site="foot_touch"/>
  </sensor>
</mujoco>
