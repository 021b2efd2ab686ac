"""One BLAS thread: the matrices are 2N x 2N and threading only adds overhead
(docs/method.md, "Drake traps"). Call before numpy loads; worker processes started
afterwards inherit it."""

import os

BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def limit_blas_threads() -> None:
    """Sets the BLAS thread variables to 1 where the user has not set them."""
    for variable in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(variable, "1")
