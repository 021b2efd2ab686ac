"""drake-sdre: PD-type SDRE/SDDRE control with iterative learning, on Drake.

Modules: ``riccati`` (frozen Riccati gains [E4], [E5]), ``gains`` (PD-type gains [E15]
and the scaling-factor law [E16], [E34]), ``dynamics`` (the plant's M, C, g, D_f and the
SDC form [E6], [E7]), ``kinematics`` (the 3-DoF arm's closed-form kinematics).
"""

__version__ = "0.1.0"
