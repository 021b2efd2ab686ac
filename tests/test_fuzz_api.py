"""A fuzzer over the public numerics of docs/method.md §12: any array in, a result or a
one-line ValueError (RiccatiError, an ArithmeticError, where the problem has no
stabilizing solution) out; never an assertion, a LinAlgError or an IndexError."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from drake_sdre.control.gains import pd_type_gains
from drake_sdre.control.riccati import care, sddre_gain
from drake_sdre.core.errors import RiccatiError

ENTRIES = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from(
    [0.0, 1.0, -1.0, 1e-300, 1e300])
SHAPES = st.sampled_from([(0,), (2,), (1, 1), (2, 2), (2, 1), (1, 2), (3, 3), (4, 4), (2, 2, 2)])
MATRICES = SHAPES.flatmap(lambda shape: arrays(np.float64, shape, elements=ENTRIES))
WELL_FORMED = st.integers(1, 2).flatmap(lambda n: st.tuples(
    arrays(np.float64, (2 * n, 2 * n), elements=st.floats(-10, 10)),
    arrays(np.float64, (2 * n, n), elements=st.floats(-10, 10))))


def refuses_cleanly(call) -> None:
    try:
        result = call()
    except RiccatiError as error:
        assert len(str(error).splitlines()) == 1, error
        return
    except ValueError as error:
        assert str(error) and len(str(error).splitlines()) == 1, repr(error)
        return
    for array in np.atleast_1d(result) if not isinstance(result, tuple) else result:
        assert np.all(np.isfinite(array)), result


FAST = settings(max_examples=300, derandomize=True, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])


@FAST
@given(A=MATRICES, B=MATRICES, Q=MATRICES, R=MATRICES)
def test_care_takes_any_arrays(A, B, Q, R):
    refuses_cleanly(lambda: care(A, B, Q, R))


@FAST
@given(pair=WELL_FORMED, Q=MATRICES, R=MATRICES, F=MATRICES,
       tau=st.floats(allow_nan=True, allow_infinity=True))
def test_sddre_gain_takes_any_weights_and_time_to_go(pair, Q, R, F, tau):
    A, B = pair
    refuses_cleanly(lambda: sddre_gain(A, B, Q, R, F, tau))


@FAST
@given(K=MATRICES, M=MATRICES, R_inv=MATRICES)
def test_pd_type_gains_take_any_arrays(K, M, R_inv):
    refuses_cleanly(lambda: pd_type_gains(K, M, R_inv))


SCALES = st.sampled_from([0.0, -1.0, 1e-300, 1e-12, 1.0, 1e12, 1e300, np.inf, np.nan])


@FAST
@given(pair=WELL_FORMED, q=st.lists(SCALES, min_size=4, max_size=4),
       r=st.lists(SCALES, min_size=2, max_size=2), f=SCALES,
       tau=st.sampled_from([0.0, 1e-9, 1.0, 1e9, np.inf]))
def test_sddre_gain_with_right_shapes_and_extreme_weights(pair, q, r, f, tau):
    A, B = pair
    n = B.shape[1]
    Q = np.diag(q[: 2 * n])
    R = np.diag(r[:n])
    with np.errstate(all="ignore"):  # inf * 0 in F itself; the function must refuse it
        F = f * Q
    refuses_cleanly(lambda: sddre_gain(A, B, Q, R, F, tau))


SCALARS = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [0.0, -1.0, 1.1, 1e-300, 1e300])


@FAST
@given(Q=MATRICES, F=MATRICES, R0=MATRICES, r0=SCALARS, rho1=SCALARS, rho2_bar=SCALARS,
       t_final=SCALARS)
def test_sddre_parameters_take_any_values(Q, F, R0, r0, rho1, rho2_bar, t_final):
    from drake_sdre.control.sddre_parameters import SDDREParameters

    try:
        SDDREParameters(Q=Q, F=F, R0=R0, r0=r0, rho1=rho1, rho2_bar=rho2_bar,
                        t_final=t_final)
    except ValueError as error:
        assert str(error) and len(str(error).splitlines()) == 1, repr(error)


@FAST
@given(q=MATRICES, v=MATRICES)
def test_the_model_takes_any_state(arm, q, v):
    for call in (lambda: arm.mass_matrix(q), lambda: arm.gravity(q),
                 lambda: arm.coriolis_matrix(q, v), lambda: arm.sdc(q, v),
                 lambda: arm.end_effector_position(q)):
        try:
            result = call()
        except ValueError as error:
            assert len(str(error).splitlines()) == 1, repr(error)
            continue
        for array in result if isinstance(result, tuple) else (result,):
            assert np.all(np.isfinite(array)), (q, v)
