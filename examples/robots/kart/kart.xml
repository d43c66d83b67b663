<!-- kart: a small front-steered, rear-driven car written from scratch for nh_mujoco's "bring your own
     robot" (docs/robots.md). No floor: the testbed places it on its own floor. Torque (motor)
     actuators on the rear wheels: the testbed closes a wheel-speed PI loop around them. The steering
     knuckles have no actuators: the testbed adds the shipped car's position servos on them.
     Wheelbase 0.8 m, track 0.5 m, wheel radius 0.1 m, 15.8 kg in all (chassis 14 kg, wheels 0.4 kg
     each, knuckles 0.1 kg each). Names are the kart's own; kart.toml binds them to the testbed's roles. -->
<mujoco model="kart">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="tyre">
      <!-- ellipsoid tyre "r w r": one smooth contact point, rolling radius 0.1 m -->
      <geom type="ellipsoid" size="0.1 0.03 0.1" mass="0.4" condim="3" friction="1 0.005 0.0001"
        rgba="0.1 0.1 0.1 1"/>
      <joint type="hinge" axis="0 1 0" armature="0.01"/>
    </default>
    <default class="kingpin">
      <!-- vertical hinge through the wheel centre (zero scrub radius), +-1.3 rad -->
      <joint type="hinge" axis="0 0 1" range="-1.3 1.3" armature="0.002"/>
    </default>
  </default>

  <worldbody>
    <body name="frame" pos="0 0 0.1">
      <freejoint name="root"/>
      <!-- 14 kg tub 1.1 x 0.24 x 0.1 m from 0.15 m behind the rear axle to 0.15 m ahead of the front
           one, its centre mid-wheelbase; 0.08 m ground clearance -->
      <geom name="tub" type="box" pos="0.4 0 0.03" size="0.55 0.12 0.05" mass="14" rgba="0.2 0.6 0.3 1"/>
      <body name="rear_left" pos="0 0.25 0">
        <joint name="axle_rl" class="tyre"/>
        <geom name="tyre_rl" class="tyre"/>
      </body>
      <body name="rear_right" pos="0 -0.25 0">
        <joint name="axle_rr" class="tyre"/>
        <geom name="tyre_rr" class="tyre"/>
      </body>
      <body name="knuckle_left" pos="0.8 0.25 0">
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
        <joint name="kingpin_left" class="kingpin"/>
        <body name="front_left">
          <joint name="axle_fl" class="tyre"/>
          <geom name="tyre_fl" class="tyre"/>
        </body>
      </body>
      <body name="knuckle_right" pos="0.8 -0.25 0">
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.0002 0.0002 0.0002"/>
        <joint name="kingpin_right" class="kingpin"/>
        <body name="front_right">
          <joint name="axle_fr" class="tyre"/>
          <geom name="tyre_fr" class="tyre"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="frame" body2="front_left"/>
    <exclude body1="frame" body2="front_right"/>
  </contact>

  <actuator>
    <!-- geared DC motors, torque at the wheel [N m]; 4 N m is below the traction limit mu N r =
         3.9-4.0 N m of a rear wheel at mu = 1 (N = 39-40 N) -->
    <motor name="drive_left" joint="axle_rl" gear="1" ctrlrange="-4 4"/>
    <motor name="drive_right" joint="axle_rr" gear="1" ctrlrange="-4 4"/>
  </actuator>
</mujoco>
