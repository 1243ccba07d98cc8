<!-- Shared simulation options and visuals for the vehicle models. Contacts are off: the tyre is
     a force computed from the road each step, and the strut end stops are joint limits. -->
<mujoco>
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="2e-4" gravity="0 0 -9.81" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <default>
    <geom contype="0" conaffinity="0"/>
    <!-- Strut end stops: a stiff, well-damped limit (time constant 5 ms). -->
    <joint solreflimit="0.005 1"/>
  </default>
  <asset>
    <material name="body_paint" rgba="0.2 0.4 0.8 1"/>
    <material name="rubber" rgba="0.1 0.1 0.1 1"/>
    <material name="steel" rgba="0.7 0.7 0.75 1"/>
  </asset>
</mujoco>
