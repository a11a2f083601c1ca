<!--
  Raibert, Chepponis and Brown's trotting quadruped ([Raibert86], Sec. V, Figs. 9-10, Table II;
  "Running on Four Legs As Though They Were One", IEEE J. Robotics and Automation, 1986).
  A rigid body and four telescoping legs. Each hip is a two-axis gimbal (fore-aft and sideways
  sweep, each driven by a hydraulic actuator); inside each leg a hydraulic length actuator acts in
  series with an air spring, below which sits the foot.

  Every physical figure of the robot lives in this file. Sources:
    [T2] [Raibert86], Table II (physical parameters of the four-legged running machine); English
         column where it disagrees with the metric one (yaw inertia, see the body).
    [F9] [Raibert86], Fig. 9 caption (sensors; hip spacing 0.78 m / 0.24 m).
    [D]  chosen here (not given by any source); the reason is stated beside it.

  Frames: body x forward, y left, z up; the body frame origin is the body's centre of mass, at
  the height of the hips ("the hips are located in symmetric positions about the center of
  mass", Sec. V). Legs are numbered as in Table I's footnote: 1 left front, 2 left rear,
  3 right rear, 4 right front; diagonal pair A = legs 1 and 3, pair B = legs 2 and 4.

  Kinematic chain of leg i:  body -hip_x_i, hip_y_i (one gimbal body, two hinges)-> housing_i
     -hydraulic_i slide-> rod_i -spring_i slide-> lower_i (foot)
  Signs: hip_x_i > 0 swings the foot forward (+x), hip_y_i > 0 swings it left (+y) (the second
  hinge's axis is carried by the first, so foot = r (cos hy sin hx, sin hy, -cos hy cos hx)
  relative to the hip in the body frame); hydraulic_i > 0 extends the leg; spring_i > 0 is
  air-spring compression.
  Leg length (hip to the bottom of the foot) r = 0.439 + hydraulic - spring, so
  r = w_l + r_s with hydraulic length w_l = 0.337 + hydraulic (0.337..0.566 m) and air-spring
  length r_s = 0.102 - spring (0..0.102 m, 0.102 = fully extended), as in eq. (9) of [Raibert86].
  Fully extended, r = 0.668 m = the maximum hip height [T2].
-->
<mujoco model="quadruped">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <!-- Timestep 0.5 ms, implicitfast (it integrates the servo damping). The stiff end of the air
       spring, about 32 kN/m on the 0.286 kg unsprung mass, has a 19 ms period. Measured with the
       experts at the same 200 Hz control (python -m legged_envs.train.studies.quadruped.physics_check, variants
       0 5 6 7, gaits trot pace bound, seeds 0 1, 20 s, mujoco 4.2.0): 0.25 ms and 1 ms give
       the outcomes of 0.5 ms (no fall, speed errors within 0.02 m/s, heading within 1.1 deg, the
       same slip); 2.5 ms turns the bound's heading by 16-22 deg in 20 s. The marginal figures
       move with the step in both directions (10 s runs, seed 0; 0.25 / 0.5 / 1 ms): the pace's
       stride-speed error at 0.75 m/s 0.036 / 0.021 / 0.043 m/s; the bound's start-up ablation
       (start_up_time 0.12, landing_extension off) falls at 2.27 / 2.35 s / not at (1.2 m/s, seed
       0) and not / at 4.0 s / not at (1.0 m/s, seed 2). 1 ms would run about 1.4x as many steps
       per second; 0.5 ms stays, the step every test figure and long-run report is measured at,
       until those are rerun at 1 ms.
       Contacts [D]: elliptic friction cones with impratio 100 (as MuJoCo Menagerie's quadrupeds,
       e.g. unitree_go2) so that loaded feet grip. Measured with the experts (python -m
       legged_envs.train.studies.quadruped.physics_check, 20 s, seeds 0-1, mujoco 4.2.0): the median slip of the
       loaded feet (normal force > 50 N) falls from 32-36 to 10-12 mm/s in the trot, 87 to 2-4 in
       the pace, 28-45 to 10-18 in the bound; on MuJoCo's default pyramidal cones with impratio 1
       it was large enough that the trot's heading estimate had to model it. noslip_iterations 5
       grips the same (11-12 mm/s) at more cost; impratio 10 a little less (12-13). -->
  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 -9.81" cone="elliptic" impratio="100">
    <!-- contacts are feet vs floor only; no energy or other expensive sensors -->
    <flag energy="disable"/>
  </option>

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
    <!-- 0.5 m grid squares, as the floor grid of Fig. 12 -->
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
    <material name="body" rgba="0.75 0.45 0.2 1"/>
    <material name="legA" rgba="0.3 0.55 0.8 1"/>
    <material name="legB" rgba="0.35 0.7 0.35 1"/>
    <!-- uneven ground for robustness tests, 20 m x 12 m at 5 cm resolution: 0.2 m below the
         floor (out of reach) unless PerturbationWrapper(terrain_roughness=...) raises bumps -->
    <hfield name="terrain" nrow="241" ncol="401" size="10 6 0.4 0.05"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0" density="0"/>
    <default class="leg">
      <!-- fore-aft sweep +-0.565 rad, sideways sweep +-0.384 rad [T2]; light viscous friction
           0.05 N m s/rad [D] ("low friction hydraulic actuators", Fig. 9) -->
      <joint damping="0.05"/>
      <default class="hip_x">
        <joint type="hinge" axis="0 -1 0" range="-0.565 0.565"/>
      </default>
      <default class="hip_y">
        <joint type="hinge" axis="1 0 0" range="-0.384 0.384"/>
      </default>
      <default class="hydraulic">
        <!-- hydraulic stroke 0.229 m [T2]; 10 N s/m of seal friction [D] -->
        <joint type="slide" axis="0 0 -1" range="0 0.229" damping="10"/>
      </default>
      <default class="spring">
        <!-- Air spring, stroke 0.102 m [T2], stiffness 2100 N/m at full extension [T2].
             Stiffening: an air spring's force follows the gas law, F(q) = p0 A (Lg/(Lg-q))^n
             - p_atm A, with q the compression. Here p0 = 20 psi gauge (the pressure of the
             Table II stiffness figure), polytropic exponent n = 1.4 (adiabatic: the 2-3 Hz
             bounce leaves little time for heat exchange) [D], gas column Lg = 0.15 m at full
             extension [D] (so that the spring does not bottom within its 0.102 m stroke); the
             piston area then follows from the stiffness at full extension, k0 = n p0abs A / Lg:
             A = 9.41 cm^2 (34.6 mm bore). This gives a preload F(0) = 129.7 N, 2100 N/m at
             q = 0, and 1014 N / 32 kN/m at full compression.
             MuJoCo's native polynomial spring f = -(a x + b x^2 + c x^3), x = q - springref,
             carries this law in C at no Python cost: the cubic below matches F(0) = 129.7 N and
             dF/dq(0) = 2100 N/m exactly and the gas law elsewhere within 5.5 % (least squares
             over the stroke; 958 N instead of 1014 N at full compression). APPROXIMATION.
             Damping 15 N s/m [D] for the losses of the real spring (seals, gas flow). -->
        <joint type="slide" axis="0 0 1" range="0 0.102" springref="-0.0371429"
               stiffness="5840.84 -89009.4 693752.3" damping="15"
               solreflimit="0.004 1" solimplimit="0.95 0.99 0.001"/>
      </default>
      <default class="foot">
        <!-- foot radius 0.025 m [D]; friction 1.0 [D] (rubber foot on a lab floor). priority="1"
             makes the foot's solref the contact's [D]: a time constant of 0.012 s, critically damped,
             the contact of the earlier file (whose foot 0.004 s MuJoCo averaged with the floor's
             default 0.02 s). A stiffer 0.004 s grips more (4-9 mm/s) but the landing feet bounce:
             the trot's heading estimate then turns up to 21 deg in 20 s (python -m
             legged_envs.train.studies.quadruped.physics_check --variants 4, then on pyramidal cones). -->
        <geom type="sphere" size="0.025" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001"
              priority="1" solref="0.012 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0 -2 4" dir="0 0.4 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="0" conaffinity="1"
          condim="3" friction="1.0 0.005 0.0001"/>
    <geom name="terrain" type="hfield" hfield="terrain" pos="8 0 -0.2" contype="0" conaffinity="1"
          material="grid" condim="3" friction="1.0 0.005 0.0001"/>
    <body name="body" pos="0 0 0.6">
      <camera name="side" mode="trackcom" pos="0 -3.2 0.2" xyaxes="1 0 0 0 0 1"/>
      <camera name="oblique" mode="trackcom" pos="1.8 -2.4 1.0" xyaxes="0.8 0.6 0 -0.2 0.27 0.94"/>
      <freejoint name="root"/>
      <!-- body mass 25.2 kg [T2]; moments of inertia x (roll) 0.257, y (pitch) 1.60 kg m^2 [T2];
           z (yaw) 1.855 kg m^2 (~1.86) from the English column (6340 lb in^2 = 1.8554 kg m^2)
           [T2]: the metric column's 0.86 is inconsistent with the body being a flat frame, for
           which I_z ~ I_x + I_y = 1.857 kg m^2 (perpendicular-axis theorem); it looks like a
           dropped digit. The exact conversion 1.855 is used rather than the rounded 1.86,
           which would violate the triangle inequality I_z <= I_x + I_y that any real body
           satisfies (MuJoCo rejects it). -->
      <inertial pos="0 0 0" mass="25.2" diaginertia="0.257 1.60 1.855"/>
      <!-- overall length 1.05 m, width 0.35 m [T2]; visual only -->
      <geom name="body_geom" type="box" size="0.525 0.175 0.05" pos="0 0 0.06" material="body"/>
      <geom name="body_box" type="box" size="0.2 0.1 0.08" pos="0 0 0.18" material="body"/>

      <!-- Hips at +-0.388 m fore-aft and +-0.1195 m sideways: hip spacing 0.776 m / 0.239 m [T2].
           Each leg: total mass 1.40 kg, of which 0.286 kg unsprung (below the air spring) [T2];
           the 1.114 kg sprung part split into a 0.70 kg housing (hydraulic cylinder, moves with
           the hip only) and a 0.414 kg rod (piston and air-spring cylinder) [D]. Leg moment of
           inertia about the hip 0.14 kg m^2 [T2], met exactly at the reference configuration
           hydraulic mid-stroke (0.1145 m), air spring fully extended (so r = 0.5535 m); the
           inertia varies with leg length (0.083..0.216 kg m^2 over the hydraulic stroke), as on the
           machine. Housing inertia 0.0028 kg m^2 about its COM chosen [D] to meet this. -->
      <body name="housing_1" pos="0.388 0.1195 0">
        <joint name="hip_x_1" class="hip_x"/>
        <joint name="hip_y_1" class="hip_y"/>
        <inertial pos="0 0 -0.12" mass="0.70" diaginertia="0.0028 0.0028 0.0004"/>
        <geom name="housing_geom_1" type="cylinder" fromto="0 0 0.04 0 0 -0.26" size="0.03" material="legA"/>
        <body name="rod_1">
          <joint name="hydraulic_1" class="hydraulic"/>
          <inertial pos="0 0 -0.25" mass="0.414" diaginertia="0.004 0.004 0.0001"/>
          <geom name="rod_geom_1" type="capsule" fromto="0 0 -0.1 0 0 -0.3" size="0.02" material="legA"/>
          <body name="lower_1">
            <joint name="spring_1" class="spring"/>
            <inertial pos="0 0 -0.37" mass="0.286" diaginertia="0.001 0.001 0.00003"/>
            <geom name="lower_geom_1" type="capsule" fromto="0 0 -0.3 0 0 -0.414" size="0.012" material="legA"/>
            <geom name="foot_1" class="foot" pos="0 0 -0.414" material="legA"/>
            <site name="foot_1" pos="0 0 -0.414" size="0.03"/>
          </body>
        </body>
      </body>
      <body name="housing_2" pos="-0.388 0.1195 0">
        <joint name="hip_x_2" class="hip_x"/>
        <joint name="hip_y_2" class="hip_y"/>
        <inertial pos="0 0 -0.12" mass="0.70" diaginertia="0.0028 0.0028 0.0004"/>
        <geom name="housing_geom_2" type="cylinder" fromto="0 0 0.04 0 0 -0.26" size="0.03" material="legB"/>
        <body name="rod_2">
          <joint name="hydraulic_2" class="hydraulic"/>
          <inertial pos="0 0 -0.25" mass="0.414" diaginertia="0.004 0.004 0.0001"/>
          <geom name="rod_geom_2" type="capsule" fromto="0 0 -0.1 0 0 -0.3" size="0.02" material="legB"/>
          <body name="lower_2">
            <joint name="spring_2" class="spring"/>
            <inertial pos="0 0 -0.37" mass="0.286" diaginertia="0.001 0.001 0.00003"/>
            <geom name="lower_geom_2" type="capsule" fromto="0 0 -0.3 0 0 -0.414" size="0.012" material="legB"/>
            <geom name="foot_2" class="foot" pos="0 0 -0.414" material="legB"/>
            <site name="foot_2" pos="0 0 -0.414" size="0.03"/>
          </body>
        </body>
      </body>
      <body name="housing_3" pos="-0.388 -0.1195 0">
        <joint name="hip_x_3" class="hip_x"/>
        <joint name="hip_y_3" class="hip_y"/>
        <inertial pos="0 0 -0.12" mass="0.70" diaginertia="0.0028 0.0028 0.0004"/>
        <geom name="housing_geom_3" type="cylinder" fromto="0 0 0.04 0 0 -0.26" size="0.03" material="legA"/>
        <body name="rod_3">
          <joint name="hydraulic_3" class="hydraulic"/>
          <inertial pos="0 0 -0.25" mass="0.414" diaginertia="0.004 0.004 0.0001"/>
          <geom name="rod_geom_3" type="capsule" fromto="0 0 -0.1 0 0 -0.3" size="0.02" material="legA"/>
          <body name="lower_3">
            <joint name="spring_3" class="spring"/>
            <inertial pos="0 0 -0.37" mass="0.286" diaginertia="0.001 0.001 0.00003"/>
            <geom name="lower_geom_3" type="capsule" fromto="0 0 -0.3 0 0 -0.414" size="0.012" material="legA"/>
            <geom name="foot_3" class="foot" pos="0 0 -0.414" material="legA"/>
            <site name="foot_3" pos="0 0 -0.414" size="0.03"/>
          </body>
        </body>
      </body>
      <body name="housing_4" pos="0.388 -0.1195 0">
        <joint name="hip_x_4" class="hip_x"/>
        <joint name="hip_y_4" class="hip_y"/>
        <inertial pos="0 0 -0.12" mass="0.70" diaginertia="0.0028 0.0028 0.0004"/>
        <geom name="housing_geom_4" type="cylinder" fromto="0 0 0.04 0 0 -0.26" size="0.03" material="legB"/>
        <body name="rod_4">
          <joint name="hydraulic_4" class="hydraulic"/>
          <inertial pos="0 0 -0.25" mass="0.414" diaginertia="0.004 0.004 0.0001"/>
          <geom name="rod_geom_4" type="capsule" fromto="0 0 -0.1 0 0 -0.3" size="0.02" material="legB"/>
          <body name="lower_4">
            <joint name="spring_4" class="spring"/>
            <inertial pos="0 0 -0.37" mass="0.286" diaginertia="0.001 0.001 0.00003"/>
            <geom name="lower_geom_4" type="capsule" fromto="0 0 -0.3 0 0 -0.414" size="0.012" material="legB"/>
            <geom name="foot_4" class="foot" pos="0 0 -0.414" material="legB"/>
            <site name="foot_4" pos="0 0 -0.414" size="0.03"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Hip torque limits, "Hip torque @2000 psi (x) 111 N m, (y) 77.6 N m" [T2], with the table's
       footnote "x - fore and aft, y - sideways". Interpretation: as for the "leg sweep angle (x)/(y)"
       rows just above, x and y name the direction in which the actuator moves the leg, so 111 N m
       drives the fore-aft sweep (a torque about the body's lateral axis, the one the pitch servo of
       eq. (5) uses) and 77.6 N m the sideways sweep (about the fore-aft axis, the roll servo of
       eq. (6)). The larger torque where the larger (pitch) inertia must be controlled fits this.
       Hydraulic leg actuator: a position servo, eq. (10) (u = -kp (w - w_d) - kv dw/dt), force
       limited to the leg thrust at 2000 psi, 765 N [T2]; gains kp 40 kN/m, kv 600 N s/m [D]
       (stiff next to the air spring, well damped on the 0.7 kg rod and foot). -->
  <actuator>
    <motor name="hip_x_1" joint="hip_x_1" ctrlrange="-111 111"/>
    <motor name="hip_y_1" joint="hip_y_1" ctrlrange="-77.6 77.6"/>
    <position name="hydraulic_1" joint="hydraulic_1" ctrlrange="0 0.229" kp="40000" kv="600" forcerange="-765 765"/>
    <motor name="hip_x_2" joint="hip_x_2" ctrlrange="-111 111"/>
    <motor name="hip_y_2" joint="hip_y_2" ctrlrange="-77.6 77.6"/>
    <position name="hydraulic_2" joint="hydraulic_2" ctrlrange="0 0.229" kp="40000" kv="600" forcerange="-765 765"/>
    <motor name="hip_x_3" joint="hip_x_3" ctrlrange="-111 111"/>
    <motor name="hip_y_3" joint="hip_y_3" ctrlrange="-77.6 77.6"/>
    <position name="hydraulic_3" joint="hydraulic_3" ctrlrange="0 0.229" kp="40000" kv="600" forcerange="-765 765"/>
    <motor name="hip_x_4" joint="hip_x_4" ctrlrange="-111 111"/>
    <motor name="hip_y_4" joint="hip_y_4" ctrlrange="-77.6 77.6"/>
    <position name="hydraulic_4" joint="hydraulic_4" ctrlrange="0 0.229" kp="40000" kv="600" forcerange="-765 765"/>
  </actuator>

  <sensor>
    <!-- foot switches (Fig. 9: "contact between the feet and the floor") -->
    <touch name="foot_touch_1" site="foot_1"/>
    <touch name="foot_touch_2" site="foot_2"/>
    <touch name="foot_touch_3" site="foot_3"/>
    <touch name="foot_touch_4" site="foot_4"/>
  </sensor>
</mujoco>
