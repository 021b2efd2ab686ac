"""Layer 6, results: what a run leaves on disk and how it is read and shown.

The store of a finished run (``store``), every finished trial as it ends (``trial_store``,
what ``--resume`` carries on from), the tables (``tables``), the figures (``plots``) and
the Meshcat animation (``animation``).

May import: core, model, control, learning, systems, experiments.
"""
