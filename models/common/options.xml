<!-- Compiler and physics options shared by every vehicle (included first by each <vehicle>.xml).
     Measured settings (docs/mujoco_modelling.md): implicitfast keeps the velocity servos' damping
     implicit (Euler/RK4 with light wheels diverged), 2 ms step, elliptic friction cones with impratio
     10 cut tyre creep. -->
<mujoco>
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast" timestep="0.002" cone="elliptic" impratio="10"/>
</mujoco>
