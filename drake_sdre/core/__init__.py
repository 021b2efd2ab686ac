"""Layer 0, core: what every layer shares.

The exceptions (``errors``), the checks on user-supplied arrays (``_validation``), thin
LAPACK calls (``_lapack``), the one-BLAS-thread setting (``_threads``), numba imported only
when used (``_numba``) and the per-user cache folder (``user_cache``).

May import: no other drake_sdre layer.
"""
