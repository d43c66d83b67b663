<!-- The ground, lights and viewing settings, included by every scene.xml. The floor carries the ground
     contact parameters: with priority="1" above the vehicles' geoms (priority 0) MuJoCo takes condim,
     friction and solref of every floor contact from the floor alone (measured: d.contact.friction /
     solref equal the floor's), so a run sets mu in this one place. friction 1.0: dry rubber on
     asphalt/concrete is 0.7-1.0; solref "0.005 1": stiff, critically damped tyre contact (cut lateral
     creep from 4.7 to 1.2 mm/s, docs/mujoco_modelling.md); condim 3: no torsional friction (condim 4/6
     understeered, torsional 0.05 stalled the steering). -->
<mujoco>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="135" elevation="-25" offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512"
      height="3072"/>
    <texture name="floor" type="2d" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <!-- Coarse checker (texuniform: the pattern does not stretch with the plane). -->
    <material name="floor" texture="floor" texuniform="true" texrepeat="0.5 0.5" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 6" dir="0 0 -1" type="directional" diffuse="0.7 0.7 0.7"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" priority="1" condim="3"
      friction="1 0.005 0.0001" solref="0.005 1"/>
  </worldbody>
</mujoco>
