# PD + gravity compensation without learning (docs/method.md §10).
base: regulation_pd
description: "PD + g regulation without learning (1 trial)"
trials: 1
learning:
  rule: none
