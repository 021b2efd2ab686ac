# The regulation with the arm standing on a table beside a free box (Drake's
# controller-plant pattern, docs/method.md §6): the simulated plant is the whole world on a
# 1 ms discrete MultibodyPlant (contact between the box and the table), the controller's
# model is the arm alone, and the diagram connects through the arm's own state and
# actuation ports. The controller is sampled at the plant's period.
description: "Regulation with the arm on a table beside a free box: a 1 ms discrete world plant, the arm-only controller model"
base: regulation
model:
  file: package://drake_sdre/arm_on_table.dmd.yaml
  robot: spherical_3dof
  controller_file: package://drake_sdre/spherical_3dof.urdf
  plant_time_step: 0.001
