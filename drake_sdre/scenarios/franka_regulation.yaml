# Regulation on a Franka Research 3 (docs/method.md §14 f, README "On a Franka robot"):
# drake-sdre serve franka_regulation --robot franka://HOST runs it on the robot's own
# protocol at its 1 kHz, the robot compensating gravity itself; drake-sdre run
# franka_regulation simulates it in Drake. The model is the shipped FR3 description
# (Franka's franka_description, its own inertias and damping), the weights sized to it at
# 2 Hz (docs/method.md §16). The motion goes from Franka's home pose (libfranka's
# examples' [0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4]) by 0.3 rad on every joint; the table
# learns with [E31]'s position term, as robot_regulation.
base: robot_regulation
description: "SDDRE + ILC regulation of a Franka FR3 from its home pose by 0.3 rad a joint"
model:
  file: package://drake_sdre/fr3.urdf
  actuate: transmissions
controller:
  warm_start: true
  sample_period: 0.001
motion:
  initial_position: [0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0,
                     1.5707963267948966, 0.7853981633974483]
  target_position: [0.3, -0.4853981633974483, 0.3, -2.056194490192345, 0.3,
                    1.8707963267948966, 1.0853981633974483]
wire:
  return_inertia_floor: 0.1
  return_bandwidth: 2.0
