# Regulation of any fully actuated arm (docs/method.md §12, "Your own robot"): give its
# file with --set model.file=FILE (and model.packages for the package:// URIs it names,
# model.locked_joints for a gripper). The weights size themselves to the model's N joints
# (Q = 10 diag(1_N, 2_N), F = 5 Q, R0 = I_N); the motion goes from the model's default pose
# to that pose plus 0.3 rad on every revolute joint (0.03 m on a prismatic one), clipped
# into the joint limits; every joint without a transmission gets an actuator. The rule is
# [E31] with the position term of W only (docs/method.md §11 g): under these weights a
# heavy arm is still moving at t_f (the UR5: |e'(t_f)| = 0.03 rad/s), where the velocity
# term's fixed point lies away from the target; measured on the UR5, [E31] as written rises
# for two trials (45.9 -> 52.3 mm) before it falls, the position-only form falls every one.
description: "SDDRE + ILC regulation of any arm (--set model.file=FILE), default pose + 0.3 rad"
trials: 10
t_final: 4.0
model:
  file: package://drake_sdre/arm_7dof.urdf
  literal_inertias: false
  actuate: all
controller:
  kind: sddre
  gain_mode: sddre
  F_over_Q: 5.0
  r0: 1.1
  rho1: 1.5
learning:
  rule: regulation
  beta_R: 0.3
  alpha_L: 0.01
  position_only_correction: true
