"""The thin LAPACK calls of the hot path against numpy.linalg."""

from __future__ import annotations

import numpy as np
import pytest

from drake_sdre.core import _lapack


def test_inverse_solve_and_symmetric_eigenvalues_match_numpy(rng):
    real = rng.standard_normal((5, 5))
    complex_matrix = real + 1j * rng.standard_normal((5, 5))
    symmetric = real @ real.T
    np.testing.assert_allclose(_lapack.inverse(real), np.linalg.inv(real), rtol=1e-12)
    np.testing.assert_allclose(_lapack.inverse(complex_matrix), np.linalg.inv(complex_matrix),
                               rtol=1e-12)
    right = rng.standard_normal((5, 2))
    np.testing.assert_allclose(_lapack.solve(real, right), np.linalg.solve(real, right),
                               rtol=1e-12)
    np.testing.assert_allclose(_lapack.symmetric_eigenvalues(symmetric),
                               np.linalg.eigvalsh(symmetric), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("call", [_lapack.inverse, lambda m: _lapack.solve(m, np.eye(2))])
def test_a_singular_matrix_is_a_linalg_error(call):
    with pytest.raises(np.linalg.LinAlgError, match="LAPACK"):
        call(np.ones((2, 2)))
