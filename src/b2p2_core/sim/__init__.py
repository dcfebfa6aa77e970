"""pybullet simulation of B2P2 (no ROS): model, worlds, motors, sensors, ground truth.

See b2p2_sim/doc/simulator.md. Modules: :mod:`.params` (physics.yaml), :mod:`.model`
(simulation URDF with the endless-belt track model), :mod:`.world` (world YAML),
:mod:`.engine` (the Simulation), :mod:`.ground_truth`, :mod:`.tension_monitor`,
:mod:`.sensors` (IR ray casts, inclinometers), :mod:`.devices` (serial boards on ptys),
:mod:`.scripts` (scripted command sequences used by the sanity gates).
"""
