# Tracking on a Franka Research 3 (docs/method.md §14 f): robot_tracking's 5 cm circle in
# the horizontal plane in 3 s, starting where the end effector is at franka_regulation's
# target pose, on the robot's protocol at 1 kHz (drake-sdre serve franka_tracking
# --robot franka://HOST) or simulated in Drake.
base: robot_tracking
description: "SDDRE + ILC tracking of a 5 cm circle on a Franka FR3"
model:
  file: package://drake_sdre/fr3.urdf
  actuate: transmissions
controller:
  warm_start: true
  sample_period: 0.001
motion:
  initial_position: [0.3, -0.4853981633974483, 0.3, -2.056194490192345, 0.3,
                     1.8707963267948966, 1.0853981633974483]
wire:
  return_inertia_floor: 0.1
  return_bandwidth: 2.0
