# Regulation of any fully actuated arm (docs/method.md §12, "Your own robot"): give its
# file with --set model.file=FILE (and model.packages for the package:// URIs it names,
# model.locked_joints for a gripper). The weights size themselves to the arm
# (docs/method.md §16): Q, R0 and F from its mass matrix along the motion and its damping,
# every undamped joint at controller.bandwidth (Hz) with damping ratio 0.9, lowered where
# the effort limits or the controller's period ask it. The plant is discrete at 1 ms and
# the controller sampled with it (a robot's 1 kHz); the motion goes from the model's
# default pose to that pose plus 0.3 rad on every revolute joint (0.03 m on a prismatic
# one), clipped into the joint limits; every joint without a transmission gets an actuator.
description: "SDDRE + ILC regulation of any arm (--set model.file=FILE), default pose + 0.3 rad"
trials: 10
t_final: 4.0
model:
  file: package://drake_sdre/arm_7dof.urdf
  literal_inertias: false
  actuate: all
  plant_time_step: 0.001
controller:
  kind: sddre
  gain_mode: sddre
  bandwidth: 2.0
  rho1: 1.5
learning:
  rule: regulation
  beta_R: 0.3
  alpha_L: 0.01
  position_only_correction: true
