# The VP pendulum ideal and on the simulated bench, hanging and inverted (docs/method.md §10).
# The PD-type ILC's Gamma_P = 8 N m/rad is about half the static loop's stiffness
# K_SP + m g r_c = 15.6 N m/rad; Gamma_D = 0 (the encoder's differenced velocity is mostly
# quantization); one sample of look-ahead for the servo's lag.
series: vp_experiment
description: "the VP pendulum ideal and on the bench, hanging and inverted, under [E31] and the PD-type ILC"
variants:
  - {label: "vp_pendulum: ideal, [E31]", base: vp_pendulum}
  - {label: "vp_experiment: bench, [E31]", base: vp_experiment}
  - {label: "vp_experiment: bench, PD-type ILC", base: vp_experiment, set: {learning.rule: pd_type, learning.ilc_gain_P: [8.0], learning.ilc_gain_D: [0.0], learning.lookahead_samples: 1}}
  - {label: "vp_pendulum_inverted: ideal, [E31]", base: vp_pendulum_inverted}
  - {label: "vp_experiment_inverted: bench, [E31]", base: vp_experiment_inverted}
