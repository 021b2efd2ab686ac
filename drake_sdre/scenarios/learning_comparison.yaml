# The learning rules side by side on every scenario (docs/method.md §15; the README's table):
# the source's rule ([E31] for regulation, [E33] for tracking), the PD-type ILC (its gains
# as in the comparison series), norm-optimal ILC and, for regulation, the Newton step; on
# the nominal model, on the four mismatched ones (the model-based rules' model is then
# wrong) and on the simulated VP bench.
# [E31] runs its scenarios' 30 trials (it first ends below 0.01 mm at trial 23-29), the rest 10.
# Regenerate with: drake-sdre run learning_comparison
series: regulation
table: learning
description: "every learning rule on regulation, tracking, the mismatch scenarios and vp_experiment"
variants:
  - {label: "regulation: [E31]", base: regulation}
  - {label: "regulation: PD-type ILC", base: regulation, set: {trials: 10, learning.rule: pd_type, learning.ilc_gain_P: [5, 5, 5], learning.ilc_gain_D: [1, 1, 1], learning.q_filter_cutoff: 5.0}}
  - {label: "regulation: norm_optimal", base: regulation, set: {trials: 10, learning.rule: norm_optimal}}
  - {label: "regulation: newton", base: regulation, set: {trials: 10, learning.rule: newton}}
  - {label: "tracking: [E33]", base: tracking}
  - {label: "tracking: PD-type ILC", base: tracking, set: {learning.rule: pd_type, learning.ilc_gain_P: [50, 50, 50], learning.ilc_gain_D: [5, 5, 5], learning.q_filter_cutoff: 20.0}}
  - {label: "tracking: norm_optimal", base: tracking, set: {learning.rule: norm_optimal}}
  - {label: "payload_mismatch: [E31]", base: payload_mismatch}
  - {label: "payload_mismatch: PD-type ILC", base: payload_mismatch, set: {trials: 10, learning.rule: pd_type, learning.ilc_gain_P: [5, 5, 5], learning.ilc_gain_D: [1, 1, 1], learning.q_filter_cutoff: 5.0}}
  - {label: "payload_mismatch: norm_optimal", base: payload_mismatch, set: {trials: 10, learning.rule: norm_optimal}}
  - {label: "payload_mismatch: newton", base: payload_mismatch, set: {trials: 10, learning.rule: newton}}
  - {label: "payload_bound: [E31]", base: payload_bound}
  - {label: "payload_bound: PD-type ILC", base: payload_bound, set: {trials: 10, learning.rule: pd_type, learning.ilc_gain_P: [5, 5, 5], learning.ilc_gain_D: [1, 1, 1], learning.q_filter_cutoff: 5.0}}
  - {label: "payload_bound: norm_optimal", base: payload_bound, set: {trials: 10, learning.rule: norm_optimal}}
  - {label: "payload_bound: newton", base: payload_bound, set: {trials: 10, learning.rule: newton}}
  - {label: "tracking_payload_mismatch: [E33]", base: tracking_payload_mismatch}
  - {label: "tracking_payload_mismatch: PD-type ILC", base: tracking_payload_mismatch, set: {learning.rule: pd_type, learning.ilc_gain_P: [50, 50, 50], learning.ilc_gain_D: [5, 5, 5], learning.q_filter_cutoff: 20.0}}
  - {label: "tracking_payload_mismatch: norm_optimal", base: tracking_payload_mismatch, set: {learning.rule: norm_optimal}}
  - {label: "friction_mismatch: [E33]", base: friction_mismatch}
  - {label: "friction_mismatch: PD-type ILC", base: friction_mismatch, set: {learning.rule: pd_type, learning.ilc_gain_P: [50, 50, 50], learning.ilc_gain_D: [5, 5, 5], learning.q_filter_cutoff: 20.0}}
  - {label: "friction_mismatch: norm_optimal", base: friction_mismatch, set: {learning.rule: norm_optimal}}
  - {label: "vp_experiment: [E31]", base: vp_experiment}
  - {label: "vp_experiment: PD-type ILC", base: vp_experiment, set: {learning.rule: pd_type, learning.ilc_gain_P: [8.0], learning.ilc_gain_D: [0.0], learning.lookahead_samples: 1}}
  - {label: "vp_experiment: norm_optimal", base: vp_experiment, set: {learning.rule: norm_optimal}}
  - {label: "vp_experiment: newton", base: vp_experiment, set: {learning.rule: newton}}
