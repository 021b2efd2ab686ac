"""Layer 2, control: the controller's numerics, free of Drake systems.

Frozen Riccati gains (``riccati``), the PD-type gains (``gains``), the scaling-factor law
(``scaling_law``), the controller's tunables (``sddre_parameters``), one evaluation of the
law at a frozen state (``sddre_evaluation``) and its compiled kernels (``riccati_kernels``,
``kernels``: which path a process computes on), and the weights sized to an arm
(``arm_weights``).

May import: core, model.
"""
