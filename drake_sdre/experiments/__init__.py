"""Layer 5, experiments: from a scenario's settings to trials run in a Drake diagram.

Scenarios: their settings (``settings``), read from YAML (``yaml_reading``,
``scenario_loading``), checked (``scenario_checks``), and series of them (``series``).
The diagram around a MultibodyPlant (``diagram``), the desired motion (``trajectory``,
``desired_motion``), the controller, weights and learning rule a scenario names
(``controllers``, ``weight_sizing``, ``learning_setup``, ``trial_grid``,
``controller_side``), the model loop of the model-based rules
(``closed_loop_linearization``), the trial loop (``trials``), and the built experiment
(``build``, ``experiment``: its run and retune) or its controller's side for the wire
(``wire_side``).

May import: core, model, control, learning, systems.
"""
