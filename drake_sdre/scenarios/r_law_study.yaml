# The reproduction study of the r law (docs/method.md §5, §11 a, b, f, g): every
# candidate on the regulation scenario, under the default Riccati weight (R at the current
# r, §11 a) and under the nominal weight R_nom = (R0 / r0)^-1.
# Regenerate the README table with: drake-sdre run r_law_study
series: regulation
description: "the r-law candidates of §11 f and the options of §11 b, g, under both Riccati weights of §11 a"
variants:
  - {label: "literal", set: {r_law.law: literal}}
  - {label: "saturation 2 r0 (default)", set: {r_law.law: saturation, r_law.r_max_over_r0: 2.0}}
  - {label: "saturation 3 r0", set: {r_law.law: saturation, r_law.r_max_over_r0: 3.0}}
  - {label: "saturation 10 r0", set: {r_law.law: saturation, r_law.r_max_over_r0: 10.0}}
  - {label: "saturation 30 r0", set: {r_law.law: saturation, r_law.r_max_over_r0: 30.0}}
  - {label: "eigenvalue floor 1e-2", set: {r_law.law: eigenvalue_floor, r_law.eigenvalue_floor: 0.01}}
  - {label: "time-to-go floor 0.2 s", set: {r_law.law: time_to_go_floor, r_law.time_to_go_floor: 0.2}}
  - {label: "time-to-go floor 1 s", set: {r_law.law: time_to_go_floor, r_law.time_to_go_floor: 1.0}}
  - {label: "constant r = r0 (rho1 = 0)", set: {r_law.law: constant}}
  - {label: "default, Frobenius norm rate", set: {r_law.norm: frobenius}}
  - {label: "default, W position term only", set: {learning.position_only_correction: true}}
  - {label: "nominal weight: literal", set: {controller.riccati_weight: nominal, r_law.law: literal}}
  - {label: "nominal weight: saturation 2 r0", set: {controller.riccati_weight: nominal, r_law.law: saturation, r_law.r_max_over_r0: 2.0}}
  - {label: "nominal weight: saturation 3 r0", set: {controller.riccati_weight: nominal, r_law.law: saturation, r_law.r_max_over_r0: 3.0}}
  - {label: "nominal weight: saturation 10 r0", set: {controller.riccati_weight: nominal, r_law.law: saturation, r_law.r_max_over_r0: 10.0}}
  - {label: "nominal weight: saturation 30 r0", set: {controller.riccati_weight: nominal, r_law.law: saturation, r_law.r_max_over_r0: 30.0}}
  - {label: "nominal weight: eigenvalue floor 1e-2", set: {controller.riccati_weight: nominal, r_law.law: eigenvalue_floor, r_law.eigenvalue_floor: 0.01}}
  - {label: "nominal weight: time-to-go floor 0.2 s", set: {controller.riccati_weight: nominal, r_law.law: time_to_go_floor, r_law.time_to_go_floor: 0.2}}
  - {label: "nominal weight: time-to-go floor 1 s", set: {controller.riccati_weight: nominal, r_law.law: time_to_go_floor, r_law.time_to_go_floor: 1.0}}
  - {label: "nominal weight: constant r = r0 (rho1 = 0)", set: {controller.riccati_weight: nominal, r_law.law: constant}}
  - {label: "nominal weight: Frobenius norm rate", set: {controller.riccati_weight: nominal, r_law.norm: frobenius}}
  - {label: "nominal weight: W position term only", set: {controller.riccati_weight: nominal, learning.position_only_correction: true}}
