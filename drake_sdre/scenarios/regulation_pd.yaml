# PD + gravity compensation with the regulation rule, W built from Kp, Kd (docs/method.md §10).
base: regulation
description: "PD + g + ILC regulation, Kp = I, Kd = 2 I"
controller:
  kind: pd
  Kp: [1, 1, 1]
  Kd: [2, 2, 2]
