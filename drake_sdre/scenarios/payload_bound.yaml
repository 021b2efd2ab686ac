# An upper-bound model (docs/method.md §10): controller payload 1.5 kg, plant 1.2 kg, stiffer weights.
base: regulation
description: "regulation with the controller's payload 1.5 kg (a bound), the plant's 1.2 kg"
controller:
  Q: [100, 100, 100, 200, 200, 200]
  F_over_Q: 20.0
mismatch:
  controller_payload_mass: 1.5
  plant_payload_mass: 1.2
