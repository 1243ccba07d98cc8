<!-- Half car: heave and pitch of the sprung body on two corners (front, rear).
     body_z: heave (m, + up); body_pitch: pitch (rad, + = nose down about +y with x forward).
     strut_front / strut_rear: suspension extension (m), range = EHA stroke. Front wheel at +x. -->
<mujoco model="half_car">
  <include file="common/options.xml"/>
  <worldbody>
    <light name="sun" pos="0 -6 6" dir="0 0.6 -0.8"/>
    <body name="body" pos="0 0 1.0">
      <joint name="body_z" type="slide" axis="0 0 1"/>
      <joint name="body_pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="4000" diaginertia="2000 12000 12000"/>
      <geom name="body_box" type="box" size="2.4 0.4 0.2" material="body_paint"/>
      <body name="wheel_front" pos="1.9 0 -0.5">
        <joint name="strut_front" type="slide" axis="0 0 -1" range="-0.05 0.05"
               stiffness="1.55e5" springref="0.1266" damping="8.8e3"/>
        <inertial pos="0 0 0" mass="300" diaginertia="20 20 20"/>
        <geom name="tyre_front" type="cylinder" size="0.5 0.15" euler="1.5708 0 0" material="rubber"/>
      </body>
      <body name="wheel_rear" pos="-1.9 0 -0.5">
        <joint name="strut_rear" type="slide" axis="0 0 -1" range="-0.05 0.05"
               stiffness="1.55e5" springref="0.1266" damping="8.8e3"/>
        <inertial pos="0 0 0" mass="300" diaginertia="20 20 20"/>
        <geom name="tyre_rear" type="cylinder" size="0.5 0.15" euler="1.5708 0 0" material="rubber"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="eha_front" joint="strut_front" gear="1"/>
    <motor name="eha_rear" joint="strut_rear" gear="1"/>
  </actuator>
</mujoco>
