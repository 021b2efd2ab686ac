# The SDDRE beside what a Drake user would run instead (docs/method.md §16): Drake's
# InverseDynamicsController (computed torque on the same controller's model, kp = w^2 and
# kd = 2 zeta w at the same sized bandwidth, the trajectory's q''_d fed forward, no
# integral term), each learning its own table by the same rule, five trials each, on the
# arm named by --set model.file=FILE (as for robot_regulation). Per variant: the error in
# the first and last trial, the last trial's peak |u| and effort (the integral of u^T u),
# the seconds per update and per trial.
series: robot_regulation
table: comparison
description: "SDDRE and Drake's InverseDynamicsController, the same rule and table grid, on any arm"
variants:
  - {label: "regulation: SDDRE, [E31]", base: robot_regulation, set: {trials: 5}}
  - {label: "regulation: inverse dynamics, [E31]", base: robot_regulation, set: {trials: 5, controller.kind: inverse_dynamics}}
  - {label: "tracking: SDDRE, norm-optimal", base: robot_tracking, set: {trials: 5}}
  - {label: "tracking: inverse dynamics, norm-optimal", base: robot_tracking, set: {trials: 5, controller.kind: inverse_dynamics}}
