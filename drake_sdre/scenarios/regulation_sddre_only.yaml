# The SDDRE without learning (docs/method.md §10).
base: regulation
description: "SDDRE regulation without learning (1 trial)"
trials: 1
learning:
  rule: none
