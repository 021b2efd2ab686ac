# The variable-pitch rotor pendulum (docs/method.md §10), the controller sampled as in the source's
# experiment: h = 27/1024 s (0.0264 s, binary exact), 250 samples, t_f = 250 h.
description: "VP rotor pendulum from theta = -0.6519 rad to 0 at rest, SDDRE sampled at 27/1024 s + ILC"
trials: 10
t_final: 6.591796875
grid_step: 0.0009765625
model:
  file: package://drake_sdre/vp_pendulum.urdf
  literal_inertias: false
  pendulum_com_distance: 0.29
motion:
  initial_position: [-0.6519]
  target_position: [0.0]
controller:
  sample_period: 0.0263671875
  kind: sddre
  gain_mode: sddre
  Q: [190, 5]
  F_over_Q: 0.1
  R0: [1]
  r0: 1.1
  rho1: 1.5
learning:
  rule: regulation
  beta_R: 0.1
  alpha_L: 0.01
