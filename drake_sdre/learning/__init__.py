"""Layer 3, learning: iterative learning control, free of Drake systems.

The learning rules (``rules``), what a trial records for them (``trial_data``), the lifted
trial of the model-based rules (``lifted_model``) and the measured trial linearised with its
gains frozen (``trial_linearization``).

May import: core, model, control.
"""
