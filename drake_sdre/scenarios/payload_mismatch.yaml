# Model mismatch (docs/method.md §10): the controller's model has no payload, the plant 0.1 kg.
base: regulation
description: "regulation with the controller's payload 0 kg, the plant's 0.1 kg"
mismatch:
  controller_payload_mass: 0.0
  plant_payload_mass: 0.1
