# Physics model of the simulated B2P2 (read by b2p2_core.sim.params.load_sim_params).
# The robot itself (geometry, masses, joint limits) comes from b2p2_description/config/b2p2.yaml;
# this file holds only what the simulation adds. SI units. See b2p2_sim/doc/simulator.md.
time_step: 0.004166666666666667   # s, 1/240: pybullet's native step
solver_iterations: 30             # chosen: the belt model needs no more (measured, see the doc)
sub_steps: 0
gravity: 9.81
track_friction: robot             # μ belt/ground: tan of the robot YAML's model_calibration.max_climb_angle (68 deg: 2.48), grousers hooking nosings (doc)
track_lateral_scale: 0.05         # lateral μ = 0.05 μ while turning (anisotropic friction): skid-steering turns follow the command (doc)
track_lateral_scale_straight: 0.6 # lateral μ = 0.6 μ with equal belt speeds: no sideways sliding on stairs (doc)
track_lateral_blend: 0.02         # m/s: scale = turning + (straight - turning) exp(-|v_left - v_right| / blend)
body_friction: 0.3                # chassis/front bodies between the tracks (metal)
world_friction: 1.0               # pybullet multiplies the two μ of a contact
element_mass: 0.04                # kg per belt element (12), taken from the solids
track_force_limit: 150.0          # N per belt element (drive motor stall force at the belt)
track_drag_force: 10.0            # N per element when not driven (disabled motor's gearbox, derailed belt)
track_accel_limit: 4.0            # m/s^2 of the drive motors
front_force_gain: 1.0
body_clearance: 0.012             # m between the belt's deepest hugged line and the chassis body box
belly_max_depth: robot            # m, the slack belly's deepest hug: the robot YAML's model_calibration.belly_hug_depth (doc)
belly_taper: robot                # m, its taper toward each pulley: model_calibration.belly_hug_taper
belly_force: 10.0                 # N per side, chosen: the belt's pretension pushing the unloaded belly out

# Mass models. "thesis": the solids of Appendix B.3 exactly as in the description URDF (S1 CoG
# at (0.161, 0.003, 0.035) m from axle 1, 3.5 cm ABOVE the axle line). "calibrated": the S1 CoG
# moved forward and down, which the simulator needs to climb 0.20 m risers (see the doc: with
# the thesis CoG the CoG cannot pass a 0.20 m nosing while pulley 1 is still below).
# chassis_cog_offset: "robot" = the robot YAML's model_calibration.chassis_cog_offset
# (b2p2_description/config/b2p2.yaml: the calibration's one home, its value and reasons, shared
# with the quasi-static stair simulator), or an explicit [x, y, z] in m to override it.
mass_model: calibrated         # the default of the simulator: see the doc; "thesis" = B.3 as is
mass_models:
  calibrated:
    chassis_cog_offset: robot
    note: >-
      S1 CoG moved by the robot YAML's model_calibration.chassis_cog_offset (forward and down),
      as a battery pack (4 LiPo, about 1.3 kg) mounted low at the front of the chassis would.
      Not in the thesis: the calibration that lets the simulated robot climb the thesis's
      0.20 m x 0.25 m stair.
