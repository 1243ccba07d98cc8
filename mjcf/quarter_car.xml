<!-- Quarter car: one corner of the paper's medium/heavy-duty vehicle.
     body_z: vertical displacement of the sprung mass from static equilibrium (m, + up).
     strut_corner: suspension extension (m, + = wheel moves away from the body), range = EHA stroke.
     The spring is the strut joint's stiffness; springref carries the static preload so that the
     strut rests at mid-stroke. The tyre force is applied to wheel_corner from the road each step. -->
<mujoco model="quarter_car">
  <include file="common/options.xml"/>
  <worldbody>
    <light name="sun" pos="0 -3 4" dir="0 0.6 -0.8"/>
    <body name="body" pos="0 0 1.0">
      <joint name="body_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="2000" diaginertia="500 500 500"/>
      <geom name="body_box" type="box" size="0.5 0.4 0.15" material="body_paint"/>
      <body name="wheel_corner" pos="0 0 -0.5">
        <joint name="strut_corner" type="slide" axis="0 0 -1" range="-0.05 0.05"
               stiffness="1.55e5" springref="0.1266" damping="8.8e3"/>
        <inertial pos="0 0 0" mass="300" diaginertia="20 20 20"/>
        <geom name="tyre_corner" type="cylinder" size="0.5 0.15" euler="1.5708 0 0" material="rubber"/>
        <site name="strut_bottom_corner" pos="0 0 0"/>
      </body>
      <site name="strut_top_corner" pos="0 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="eha_corner" joint="strut_corner" gear="1"/>
  </actuator>
</mujoco>
