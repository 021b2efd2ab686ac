# The VP rotor pendulum as the source's bench ran it (docs/method.md §10, vp_experiment):
# the torque reaches the pendulum through a variable-pitch rotor (servo lag, rate and range
# limits, asymmetric blades, a zero-pitch offset) at 66 % PWM, the pivot has Coulomb
# friction, the controller reads a 10000-count encoder, and every sample interval is drawn
# (mean about 0.028 s, seeded); 250 samples per trial. The controller's model is the ideal
# pendulum; its nominal clock is k h, h = 27/1024 s. Each setting is in models/README.md.
description: "VP rotor pendulum as the bench ran: rotor and servo, friction, encoder, irregular sampling; SDDRE + ILC"
base: vp_pendulum
bench:
  actuator: true
  coulomb_torque: 0.02
  encoder_counts: 10000
  irregular_sampling: true
