<!--
  RABBIT, the five-link, four-actuator planar biped of [Morris06] (Morris, Westervelt,
  Chevallereau, Buche, Grizzle 2006), held to the sagittal (x-z) plane as the boom held it.

  Every physical figure of the robot lives in this file. Sources:
    [P2] shared reference parameters, section 2 (Chevallereau et al., IEEE Control Systems
         Magazine 2003, Table II; Westervelt et al., IJRR 2004, Table 1):
         femur 0.4 m, 6.8 kg, 0.47 kg m^2 about its COM, COM 0.11 m below the hip;
         tibia 0.4 m, 3.2 kg, 0.20 kg m^2, COM 0.24 m below the knee;
         torso 0.625 m, 12 kg (as built; 17 kg in the IJRR 2005 running paper), 1.33 kg m^2,
         COM 0.24 m above the hip; rotor inertia reflected to each joint 0.83 kg m^2
         (3.32e-4 x 50^2); identified joint friction viscous 16.5 (hip) / 5.48 (knee) N m s/rad,
         static 15.0 (hip) / 8.84 (knee) N m; peak actuator torque 150 N m.
    [S3] [Morris06], Sec. 4.4: gait design ranges, knee in (0, -70 deg) and hip in (130, 250 deg)
         in the paper's convention, i.e. knee flexion 0..70 deg and femur -70..+50 deg about
         the torso axis in the convention below.
    [D]  chosen here (not given by any source); the reason is stated beside it.

  Options not in the compiled default are stored as <custom> numerics and applied by
  legged_envs.rabbit_run.RabbitRunEnv through mujoco.MjSpec (keywords torso_mass,
  rotor_inertia, joint_friction).

  Kinematic chain: world -root_x, root_z, root_pitch-> torso (frame origin = hip joint)
                   -hip_1-> femur_1 -knee_1-> tibia_1 (point foot_1), same for leg 2.
  Sign conventions: all hinges turn about +y. root_pitch > 0 tips the torso forward (its top
  towards +x); hip > 0 swings the femur backwards (foot towards -x) relative to the torso;
  knee > 0 flexes the knee (shank backwards relative to the femur). root_z is the hip height.
  The robot runs towards +x.
-->
<mujoco model="rabbit">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <!-- 0.2 ms steps [D] (frame_skip 10: 500 Hz control), the largest step that keeps the
       expert's outcomes. Measured with python -m legged_envs.train.studies.rabbit.timestep_check (12 kg, 20
       running steps, seeds 0-1 at 0.58 / 1.0 / 1.5 m/s, mujoco 4.2.0; the env's timestep
       keyword, 2 ms control kept):
       timestep        0.05 ms        0.1 ms         0.2 ms         0.5 ms
       speed error     -0.006..+0.014 -0.002..+0.015 -0.005..+0.010 -0.014..+0.011 m/s
       friction ratio  0.15-0.36      0.15-0.32      0.15-0.32      0.13-0.51 (landing spikes)
       impact map err  0.17-0.27      0.18-0.28      0.16-0.28      0.18-0.25 rad/s (jumps 5.4-5.7)
       stance creep    0.14-0.42      0.14-0.45      0.14-0.50      0.13-0.61 mm/s (median)
       step 0.5->1.0   3 strides      3              7              (resampling run clean at each)
       9-D radius 0.58 1.067          restart fell   1.375          (paper=True)
       restricted slope 1.077         1.151          1.203          (paper=True)
       env+expert steps/s ~1,700 / ~1,600 / ~3,300 / ~4,000 (shared 2-core machine, noisy).
       At 0.5 ms the landing friction ratio reaches 0.51. The suite's RABBIT tests pass at 0.2 ms
       (tests/test_rabbit_run.py, tests/test_paper_check.py). The paper controller's slow
       Poincare mode (a near-neutral eigenvalue, above 1 at every step) moves with the step, so
       the reports that give its figures say the step they used (the timestep keyword).
       Contact: the stance foot creeps < 1 mm/s (normal force > 50 N), so impratio 1 stays. -->
  <option timestep="0.0002" integrator="implicitfast" gravity="0 0 -9.81" cone="elliptic" impratio="1"/>

  <custom>
    <!-- [P2] IJRR 2005 running paper: torso with added mass -->
    <numeric name="torso_mass_ijrr2005" data="17.0"/>
    <!-- [P2] identified joint friction: viscous (N m s/rad) and static (N m) -->
    <numeric name="hip_viscous_friction" data="16.5"/>
    <numeric name="knee_viscous_friction" data="5.48"/>
    <numeric name="hip_static_friction" data="15.0"/>
    <numeric name="knee_static_friction" data="8.84"/>
  </custom>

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
    <material name="torso" rgba="0.75 0.45 0.2 1"/>
    <material name="leg1" rgba="0.3 0.55 0.8 1"/>
    <material name="leg2" rgba="0.3 0.75 0.4 1"/>
    <!-- uneven ground for robustness tests, 20 m x 2 m at 5 cm resolution: 0.2 m below the
         floor (out of reach) unless PerturbationWrapper(terrain_roughness=...) raises bumps -->
    <hfield name="terrain" nrow="41" ncol="401" size="10 1 0.4 0.05"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0" density="0"/>
    <!-- armature 0.83 kg m^2 [P2]: rotor inertia reflected through the 50:1 harmonic drive.
         The walking joint stops are wider than the design ranges of [S3] by 0.3 rad [D]. -->
    <default class="hip">
      <joint type="hinge" axis="0 1 0" armature="0.83" range="-1.52 1.17"/>
    </default>
    <default class="knee">
      <joint type="hinge" axis="0 1 0" armature="0.83" range="-0.3 1.52"/>
    </default>
    <!-- point foot: a 1 cm sphere [D] (RABBIT's feet are points). Contact [D], tuned to come
         close to the rigid, non-bouncing landing the papers assume: direct (mass-normalized)
         stiffness 2e5 1/s^2 and damping 2000 1/s (negative solref; overdamped, ratio ~2.2),
         hard impedance solimp 0.99-0.999. Measured in the running closed loop when the contact
         was set (commit 454c45d; the landing against the rigid impact map and the stance creep
         now by the timestep_check command above): penetration at landing < 1 mm, impact over
         in ~4 ms, no rebound. (MuJoCo's default-style solref="0.002 1" let the foot sink 7 mm
         and creep back up over 40 ms, which spoils the stance foot's pivot.) Floor friction
         1.0 [D], rubber on rubber; gaits need < 0.7. -->
    <default class="foot">
      <geom type="sphere" size="0.01" contype="1" conaffinity="0" condim="3" solref="-200000 -2000"
            solimp="0.99 0.999 0.001" friction="1.0 0.005 0.0001"/>
    </default>
  </default>

  <worldbody>
    <light pos="0 -2 4" dir="0 0.4 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="0" conaffinity="1"
          friction="1.0 0.005 0.0001" condim="3"/>
    <geom name="terrain" type="hfield" hfield="terrain" pos="8 0 -0.2" contype="0" conaffinity="1"
          material="grid" friction="1.0 0.005 0.0001" condim="3"/>
    <body name="torso" pos="0 0 0">
      <camera name="side" mode="trackcom" pos="0 -3.0 0.0" xyaxes="1 0 0 0 0 1"/>
      <joint name="root_x" type="slide" axis="1 0 0" limited="false"/>
      <joint name="root_z" type="slide" axis="0 0 1" limited="false"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0" limited="false"/>
      <!-- torso [P2]; roll/yaw inertia entries do not act in the plane and are set equal [D] -->
      <inertial pos="0 0 0.24" mass="12.0" diaginertia="1.33 1.33 1.33"/>
      <geom name="torso_geom" type="capsule" fromto="0 0 0 0 0 0.625" size="0.04" material="torso"/>
      <site name="hip" pos="0 0 0" size="0.02"/>

      <body name="femur_1">
        <joint name="hip_1" class="hip"/>
        <inertial pos="0 0 -0.11" mass="6.8" diaginertia="0.47 0.47 0.47"/>
        <geom name="femur_1_geom" type="capsule" fromto="0 -0.03 0 0 -0.03 -0.4" size="0.025" material="leg1"/>
        <body name="tibia_1" pos="0 0 -0.4">
          <joint name="knee_1" class="knee"/>
          <inertial pos="0 0 -0.24" mass="3.2" diaginertia="0.2 0.2 0.2"/>
          <geom name="tibia_1_geom" type="capsule" fromto="0 -0.03 0 0 -0.03 -0.39" size="0.02" material="leg1"/>
          <geom name="foot_1" class="foot" pos="0 0 -0.4" material="leg1"/>
          <site name="foot_1" pos="0 0 -0.4" size="0.015"/>
        </body>
      </body>

      <body name="femur_2">
        <joint name="hip_2" class="hip"/>
        <inertial pos="0 0 -0.11" mass="6.8" diaginertia="0.47 0.47 0.47"/>
        <geom name="femur_2_geom" type="capsule" fromto="0 0.03 0 0 0.03 -0.4" size="0.025" material="leg2"/>
        <body name="tibia_2" pos="0 0 -0.4">
          <joint name="knee_2" class="knee"/>
          <inertial pos="0 0 -0.24" mass="3.2" diaginertia="0.2 0.2 0.2"/>
          <geom name="tibia_2_geom" type="capsule" fromto="0 0.03 0 0 0.03 -0.39" size="0.02" material="leg2"/>
          <geom name="foot_2" class="foot" pos="0 0 -0.4" material="leg2"/>
          <site name="foot_2" pos="0 0 -0.4" size="0.015"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- peak actuator torque 150 N m [P2]; direct torque on each joint -->
    <motor name="hip_1" joint="hip_1" ctrlrange="-150 150"/>
    <motor name="knee_1" joint="knee_1" ctrlrange="-150 150"/>
    <motor name="hip_2" joint="hip_2" ctrlrange="-150 150"/>
    <motor name="knee_2" joint="knee_2" ctrlrange="-150 150"/>
  </actuator>

  <sensor>
    <!-- force sensitive resistors in the point feet ([Morris06], Sec. 5.1) -->
    <touch name="foot_1_touch" site="foot_1"/>
    <touch name="foot_2_touch" site="foot_2"/>
  </sensor>
</mujoco>
