# The source's regulation (docs/method.md §10): end effector from A to B, at rest at both ends.
description: "SDDRE + ILC regulation of the 3-DoF arm from A = (0.7, 0, 0.7) m to B = (0, -0.4, 0.3) m"
trials: 30
t_final: 4.0
model:
  file: package://drake_sdre/spherical_3dof.urdf
  literal_inertias: true
motion:
  start: [0.7, 0.0, 0.7]
  target: [0.0, -0.4, 0.3]
  elbow: elbow_up
controller:
  kind: sddre
  gain_mode: sddre
  Q: [10, 10, 10, 20, 20, 20]
  F_over_Q: 5.0
  R0: [1, 1, 1]
  rho1: 1.5
learning:
  rule: regulation
  beta_R: 0.3
  alpha_L: 0.01
