<!-- Default classes of every vehicle: the parameter sheet. SI units (m, kg, s, rad, N, N m).
     Sources and reasons: models/<vehicle>/README.md and docs/mujoco_modelling.md. -->
<mujoco>
  <default>
    <default class="vehicle">
      <!-- Visual geoms: drawn (group 2), no contact, no mass. -->
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
        <!-- Tyre as drawn: a cylinder of the collision ellipsoid's radius and width, axis along y. -->
        <default class="wheel_visual">
          <geom type="cylinder" size="0.15 0.04" zaxis="0 1 0" material="tyre"/>
        </default>
      </default>

      <!-- Collision geoms: hidden (group 3). Against the floor, the floor's contact parameters win
           (priority 1, see common/floor.xml); these values apply to contacts among priority-0 geoms. -->
      <default class="collision">
        <geom group="3" condim="3" friction="1 0.005 0.0001" solref="0.005 1"/>

        <!-- Every wheel: spin hinge about the body's y axis (positive = rolling forward along +x),
             ellipsoid tyre "r w r": one smooth contact point and exact rolling radius r = 0.15 m
             (cylinders scrub, meshes ripple: docs/mujoco_modelling.md). 1 kg per wheel. -->
        <default class="wheel">
          <joint type="hinge" axis="0 1 0"/>
          <geom type="ellipsoid" size="0.15 0.04 0.15" mass="1"/>

          <!-- Driven wheel: the wheel joint and its velocity servo in one class.
               kv 40 N m s/rad gives J_eff/kv = 5-13 ms over the four vehicles
               (J_eff = wheel + armature + m r^2 / 2 per driven wheel: 0.20-0.53 kg m^2);
               armature 0.05 kg m^2 >= kv dt / 2 = 0.04 (reflected motor inertia: keeps the servo
               stable when the wheel slips or saturates); speed limit 20 rad/s = 3 m/s at
               r = 0.15 m; torque limit 12 N m, just above mu N r = 10.7-11.4 N m of a driven car
               wheel at mu = 1 (N = 71 N, 76 N with a trailer's hitch load: measured). -->
          <default class="drive">
            <joint armature="0.05"/>
            <velocity kv="40" forcerange="-12 12" ctrlrange="-20 20"/>

            <!-- The unicycle's smaller motors: 5 N m, below mu N r = 6.1 N m (N = 40.5 N per
                 wheel at mu = 1, measured). Both at full torque pitch the chassis with 10 N m, 35 %
                 below the 15.5 N m by which its weight holds the caster down: no wheelies. -->
            <default class="drive_unicycle">
              <velocity forcerange="-5 5"/>
            </default>
          </default>
        </default>

        <!-- Passive caster: frictionless sphere fixed to the chassis. condim 1 (normal force only)
             with priority 2, above the floor's 1, so its own condim holds against the floor: the
             ideal caster (no tangential force, no extra degrees of freedom, no swivel flutter). -->
        <default class="caster">
          <geom type="sphere" size="0.05" condim="1" priority="2" mass="0.2"/>
        </default>
      </default>

      <!-- Steering hinge (kingpin) about the vertical axis, positive = wheel turned left
           (counter-clockwise seen from above), with its position servo. Joint range 1.3 rad is wider
           than the servo's ctrlrange 1.25 rad, which is wider than the inner Ackermann angle 1.24 rad
           at bicycle angle phi = 1.0 rad (l = 1, track 0.6). kp 40 N m/rad on ~0.011 kg m^2 about the
           kingpin: natural frequency ~60 rad/s, critically damped (dampratio 1); torque limit 10 N m.
           Armature 0.005 kg m^2 (docs/mujoco_modelling.md). -->
      <default class="steer">
        <joint type="hinge" axis="0 0 1" range="-1.3 1.3" armature="0.005"/>
        <position kp="40" dampratio="1" ctrlrange="-1.25 1.25" forcerange="-10 10"/>

        <!-- Tiller: the firetruck trailer's steered rear axle (axle beam + two wheels, ~0.22 kg m^2
             about its vertical hinge). kp 800 N m/rad: natural frequency ~60 rad/s like the front
             steering; torque limit 60 N m. -->
        <default class="tiller">
          <joint armature="0.02"/>
          <position kp="800" dampratio="1" ctrlrange="-1.25 1.25" forcerange="-60 60"/>
        </default>
      </default>
    </default>
  </default>
</mujoco>
