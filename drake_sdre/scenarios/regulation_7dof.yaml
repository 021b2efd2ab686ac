# A regulation of the 7-DoF arm (models/arm_7dof.urdf), for the benchmarks: joint-space
# start and target, the regulation scenario's weights scaled to 7 joints.
description: "SDDRE + ILC regulation of the 7-DoF arm between two joint-space poses"
trials: 30
t_final: 4.0
model:
  file: package://drake_sdre/arm_7dof.urdf
  literal_inertias: false
motion:
  initial_position: [0.0, 0.5, 0.0, -1.0, 0.0, 0.6, 0.0]
  target_position: [0.8, 0.2, -0.5, -1.4, 0.4, 0.9, 0.3]
controller:
  kind: sddre
  gain_mode: sddre
  Q: [10, 10, 10, 10, 10, 10, 10, 20, 20, 20, 20, 20, 20, 20]
  F_over_Q: 5.0
  R0: [1, 1, 1, 1, 1, 1, 1]
  rho1: 1.5
learning:
  rule: regulation
  beta_R: 0.3
  alpha_L: 0.01
