# The comparison table of the README (docs/method.md §10 scenarios and the learning rules).
# Regenerate with: drake-sdre run comparison
series: regulation
table: first_last
description: "every scenario with its first and last trial, and the learning-rule comparison"
variants:
  - {label: "regulation: SDDRE + ILC [E31]", base: regulation}
  - {label: "regulation: SDDRE alone", base: regulation_sddre_only}
  - {label: "regulation: PD + g + ILC [E31]", base: regulation_pd}
  - {label: "regulation: PD + g alone", base: regulation_pd_only}
  - {label: "payload_mismatch: [E31]", base: payload_mismatch}
  - {label: "payload_mismatch: PD-type ILC", base: payload_mismatch, set: {trials: 10, learning.rule: pd_type, learning.ilc_gain_P: [5, 5, 5], learning.ilc_gain_D: [1, 1, 1], learning.q_filter_cutoff: 5.0}}
  - {label: "payload_bound: [E31]", base: payload_bound}
  - {label: "tracking: [E33]", base: tracking}
  - {label: "tracking: PD-type ILC", base: tracking, set: {learning.rule: pd_type, learning.ilc_gain_P: [50, 50, 50], learning.ilc_gain_D: [5, 5, 5], learning.q_filter_cutoff: 20.0}}
  - {label: "tracking_payload_mismatch: [E33]", base: tracking_payload_mismatch}
  - {label: "tracking_payload_mismatch: PD-type ILC", base: tracking_payload_mismatch, set: {learning.rule: pd_type, learning.ilc_gain_P: [50, 50, 50], learning.ilc_gain_D: [5, 5, 5], learning.q_filter_cutoff: 20.0}}
  - {label: "friction_mismatch: [E33]", base: friction_mismatch}
  - {label: "friction_mismatch: PD-type ILC", base: friction_mismatch, set: {learning.rule: pd_type, learning.ilc_gain_P: [50, 50, 50], learning.ilc_gain_D: [5, 5, 5], learning.q_filter_cutoff: 20.0}}
  - {label: "vp_pendulum: sampled 27/1024 s, [E31]", base: vp_pendulum}
  - {label: "vp_pendulum: continuous, [E31]", base: vp_pendulum, set: {controller.sample_period: 0.0}}
  - {label: "vp_experiment: bench, [E31]", base: vp_experiment}
  - {label: "vp_experiment: bench, PD-type ILC", base: vp_experiment, set: {learning.rule: pd_type, learning.ilc_gain_P: [8.0], learning.ilc_gain_D: [0.0], learning.lookahead_samples: 1}}
  - {label: "vp_pendulum_inverted: ideal, [E31]", base: vp_pendulum_inverted}
  - {label: "vp_experiment_inverted: bench, [E31]", base: vp_experiment_inverted}
