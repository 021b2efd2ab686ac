# vp_experiment upright (docs/method.md §10): the bench's rotor, friction, encoder and
# irregular sampling on the inverted pendulum, theta = 0 unstable.
description: "Inverted VP rotor pendulum on the bench as it ran: rotor and servo, friction, encoder, irregular sampling; SDDRE + ILC"
base: vp_experiment
model:
  file: package://drake_sdre/vp_pendulum_inverted.urdf
