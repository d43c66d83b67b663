<!-- diffbot: a small differential-drive robot written from scratch for nh_mujoco's "bring your own
     robot" (docs/robots.md). No floor: the testbed places it on its own floor. Torque (motor)
     actuators on the wheels: the testbed closes a wheel-speed PI loop around them.
     Wheel radius 0.06 m, track 0.38 m, 6.0 kg in all (chassis 5.2 kg, wheels 0.3 kg each, caster
     0.2 kg). Names are the robot's own; diffbot.toml binds them to the testbed's roles. -->
<mujoco model="diffbot">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="tyre">
      <!-- ellipsoid tyre "r w r": one smooth contact point, rolling radius 0.06 m -->
      <geom type="ellipsoid" size="0.06 0.02 0.06" mass="0.3" condim="3" friction="1 0.005 0.0001"
        rgba="0.1 0.1 0.1 1"/>
      <joint type="hinge" axis="0 1 0" armature="0.002" damping="0.001"/>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0.06">
      <freejoint name="root"/>
      <!-- 5.2 kg deck 0.32 x 0.26 x 0.08 m, its centre 0.04 m ahead of the axle: the wheels carry
           (0.16 - 0.04) / 0.16 = 75 % of its weight, the caster 0.16 m ahead the rest. -->
      <geom name="deck" type="box" pos="0.04 0 0.03" size="0.16 0.13 0.04" mass="5.2" rgba="0.8 0.4 0.1 1"/>
      <geom name="ball" type="sphere" size="0.02" pos="0.16 0 -0.04" mass="0.2" condim="1" priority="2"
        friction="0 0 0" rgba="0.6 0.6 0.6 1"/>
      <body name="left_wheel_link" pos="0 0.19 0">
        <joint name="left_hinge" class="tyre"/>
        <geom name="left_tyre" class="tyre"/>
      </body>
      <body name="right_wheel_link" pos="0 -0.19 0">
        <joint name="right_hinge" class="tyre"/>
        <geom name="right_tyre" class="tyre"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="base" body2="left_wheel_link"/>
    <exclude body1="base" body2="right_wheel_link"/>
  </contact>

  <actuator>
    <!-- DC motors with gearbox, torque at the wheel [N m]; 0.8 N m is below the traction limit
         mu N r = 1.2 N m per wheel at mu = 1, and two of them (1.6 N m) pitch the deck less than
         its weight holds the caster down (2.0 N m): no wheelies. -->
    <motor name="left_motor" joint="left_hinge" gear="1" ctrlrange="-0.8 0.8"/>
    <motor name="right_motor" joint="right_hinge" gear="1" ctrlrange="-0.8 0.8"/>
  </actuator>
</mujoco>
