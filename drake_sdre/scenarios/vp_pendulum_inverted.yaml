# The variable-pitch rotor pendulum read as the source's introduction calls it, an inverted
# pendulum (docs/method.md §10): theta = 0 upright (unstable), gravity term -m g r_c sin theta;
# otherwise vp_pendulum: from theta = -0.6519 rad at rest to 0 at rest, the controller
# sampled at h = 27/1024 s, 250 samples, t_f = 250 h.
description: "Inverted VP rotor pendulum from theta = -0.6519 rad to upright at rest, SDDRE sampled at 27/1024 s + ILC"
base: vp_pendulum
model:
  file: package://drake_sdre/vp_pendulum_inverted.urdf
