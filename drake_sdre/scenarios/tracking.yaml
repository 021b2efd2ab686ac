# The source's tracking (docs/method.md §10): a straight end-effector line from A to B in 3 s,
# quintic time scaling (rest to rest), the tracking rule [E33] with S_d of the model [E25].
base: regulation
description: "SDDRE + ILC tracking of the line A = (0.7, 0.3, 0.7) m -> B = (-0.651, 0.57, 0.7) m in 3 s"
trials: 10
t_final: 3.0
motion:
  trajectory_duration: 3.0
  start: [0.7, 0.3, 0.7]
  target: [-0.651, 0.57, 0.7]
controller:
  rho1: 1.5
  rho2_bar: 8.16
  R0: [0.1, 0.1, 0.1]
  Q: [1000, 1000, 1000, 500, 500, 500]
  F_over_Q: 10.0
learning:
  rule: tracking
  beta_T: 0.5
