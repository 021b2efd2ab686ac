"""Layer 8, apps: what a user runs.

The command line (``cli``), its progress bar (``progress``), the benchmark (``bench``),
sweeps, local or on Dask (``sweep``), and series (``study``).

May import: every layer.
"""
