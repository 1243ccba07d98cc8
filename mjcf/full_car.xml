<!-- Full car: heave, pitch and roll of the sprung body on four corners (fl, fr, rl, rr).
     body_z: heave (m, + up); body_pitch: pitch (rad, + = nose down about +y, x forward);
     body_roll: roll (rad, + = left side up about +x; y points to the left).
     strut_<corner>: suspension extension (m), range = EHA stroke. The body's origin is its CG;
     the wheels' positions, masses and the struts' springs are set from the parameters (MjSpec).
     arb_front / arb_rear: the anti-roll bars, fixed tendons of length s_left - s_right whose
     stiffness is the bar's torsional stiffness over track² (N/m); 0 = no bar. -->
<mujoco model="full_car">
  <include file="common/options.xml"/>
  <worldbody>
    <light name="sun" pos="0 -6 6" dir="0 0.6 -0.8"/>
    <body name="body" pos="0 0 1.0">
      <joint name="body_z" type="slide" axis="0 0 1"/>
      <joint name="body_pitch" type="hinge" axis="0 1 0"/>
      <joint name="body_roll" type="hinge" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="8000" diaginertia="4000 24000 24000"/>
      <geom name="body_box" type="box" size="2.4 0.9 0.2" material="body_paint"/>
      <body name="wheel_fl" pos="1.9 1.0 -0.5">
        <joint name="strut_fl" type="slide" axis="0 0 -1" range="-0.05 0.05"
               stiffness="1.55e5" springref="0.1266" damping="8.8e3"/>
        <inertial pos="0 0 0" mass="300" diaginertia="20 20 20"/>
        <geom name="tyre_fl" type="cylinder" size="0.5 0.15" euler="1.5708 0 0" material="rubber"/>
      </body>
      <body name="wheel_fr" pos="1.9 -1.0 -0.5">
        <joint name="strut_fr" type="slide" axis="0 0 -1" range="-0.05 0.05"
               stiffness="1.55e5" springref="0.1266" damping="8.8e3"/>
        <inertial pos="0 0 0" mass="300" diaginertia="20 20 20"/>
        <geom name="tyre_fr" type="cylinder" size="0.5 0.15" euler="1.5708 0 0" material="rubber"/>
      </body>
      <body name="wheel_rl" pos="-1.9 1.0 -0.5">
        <joint name="strut_rl" type="slide" axis="0 0 -1" range="-0.05 0.05"
               stiffness="1.55e5" springref="0.1266" damping="8.8e3"/>
        <inertial pos="0 0 0" mass="300" diaginertia="20 20 20"/>
        <geom name="tyre_rl" type="cylinder" size="0.5 0.15" euler="1.5708 0 0" material="rubber"/>
      </body>
      <body name="wheel_rr" pos="-1.9 -1.0 -0.5">
        <joint name="strut_rr" type="slide" axis="0 0 -1" range="-0.05 0.05"
               stiffness="1.55e5" springref="0.1266" damping="8.8e3"/>
        <inertial pos="0 0 0" mass="300" diaginertia="20 20 20"/>
        <geom name="tyre_rr" type="cylinder" size="0.5 0.15" euler="1.5708 0 0" material="rubber"/>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="arb_front" stiffness="0" springlength="0">
      <joint joint="strut_fl" coef="1"/>
      <joint joint="strut_fr" coef="-1"/>
    </fixed>
    <fixed name="arb_rear" stiffness="0" springlength="0">
      <joint joint="strut_rl" coef="1"/>
      <joint joint="strut_rr" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="eha_fl" joint="strut_fl" gear="1"/>
    <motor name="eha_fr" joint="strut_fr" gear="1"/>
    <motor name="eha_rl" joint="strut_rl" gear="1"/>
    <motor name="eha_rr" joint="strut_rr" gear="1"/>
  </actuator>
</mujoco>
