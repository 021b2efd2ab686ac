# Friction mismatch: the controller's model keeps D_f = 0.025, the plant has ten times it.
base: tracking
description: "tracking with the controller's D_f = 0.025, the plant's 0.25 N m s/rad"
mismatch:
  controller_damping: 0.025
  plant_damping: 0.25
