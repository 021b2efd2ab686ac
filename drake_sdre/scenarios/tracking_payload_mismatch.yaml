# Tracking with the payload mismatch of payload_mismatch.
base: tracking
description: "tracking with the controller's payload 0 kg, the plant's 0.1 kg"
mismatch:
  controller_payload_mass: 0.0
  plant_payload_mass: 0.1
