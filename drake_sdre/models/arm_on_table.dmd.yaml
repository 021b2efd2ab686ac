# The 3-DoF arm standing on a table, a free box resting beside it (Drake model
# directives): a world for the simulated plant, while the controller's model is the arm
# alone (docs/method.md §6, notebook 05).
directives:
- add_model:
    name: spherical_3dof
    file: package://drake_sdre/spherical_3dof.urdf
- add_model:
    name: table
    file: package://drake_sdre/table.sdf
- add_model:
    name: box
    file: package://drake_sdre/box.sdf
    default_free_body_pose:
      box:
        translation: [0.5, 0.5, 0.05]
