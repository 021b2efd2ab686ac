"""The compiled kernels (drake_sdre.control.riccati_kernels) against the NumPy path, and the choice
of path (drake_sdre.control.kernels): with the real Drake models and numba."""

from __future__ import annotations

import copy
import json
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest

from drake_sdre.control import kernels, riccati_kernels
from drake_sdre.control.kernels import KERNELS_VARIABLE, KernelPath, path_override
from drake_sdre.control.scaling_law import NormOption, RiccatiWeight, RLaw, RLawOptions
from drake_sdre.control.sddre_evaluation import (
    WarmStart,
    evaluate,
    filtered_dynamics,
    scaling_dynamics,
)
from drake_sdre.control.sddre_parameters import GainMode, SDDREParameters
from drake_sdre.core import _numba
from drake_sdre.core.errors import RiccatiError
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.model import tree_kernels
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.model.model_files import model_path

pytest.importorskip("numba")

EQUAL = 1e-12  # the NumPy path and the kernels, relative, normwise


def _relative(ours: np.ndarray, reference: np.ndarray) -> float:
    scale = np.linalg.norm(reference)
    return float(np.linalg.norm(ours - reference) / (scale if scale > 0 else 1.0))


def _parameters(size: int, **changes) -> SDDREParameters:
    weight = 10.0 * np.diag(np.r_[np.ones(size), 2.0 * np.ones(size)])
    return SDDREParameters(Q=weight, F=weight, R0=np.eye(size), r0=1.1, **changes)


def _both_paths(model, state, time_s, r, parameters):
    with path_override(KernelPath.NUMPY):
        reference = evaluate(model, state, time_s, r, parameters)
    with path_override(KernelPath.NUMBA):
        compiled = evaluate(model, state, time_s, r, parameters)
    return reference, compiled


def _assert_equal_evaluations(reference, compiled) -> None:
    """K, M and the SDC terms to EQUAL; what is made of G = K12 M^-1 to EQUAL times the
    amplification ||K|| ||M^-1|| / ||G|| of K's rounding (near t_f, where K12 -> F12 = 0,
    G is a small difference of large numbers on both paths)."""
    assert compiled.time_to_go == reference.time_to_go
    gain, factor = reference.riccati_gain, reference.law_factor
    amplification = max(1.0, np.linalg.norm(gain) * np.linalg.norm(
        reference.sdc_terms.mass_inverse) / max(np.linalg.norm(factor), 1e-300))
    for name, tolerance in (("riccati_gain", EQUAL), ("mass_matrix", EQUAL),
                            ("position_gain", EQUAL * amplification),
                            ("velocity_gain", EQUAL), ("law_factor", EQUAL * amplification),
                            ("feedback_matrix", EQUAL * amplification)):
        difference = _relative(getattr(compiled, name), getattr(reference, name))
        assert difference <= tolerance, (name, difference, tolerance)
    for name in ("mass_inverse", "A", "B"):
        difference = _relative(getattr(compiled.sdc_terms, name),
                               getattr(reference.sdc_terms, name))
        assert difference <= EQUAL, (name, difference)
    sigma, left, right = compiled.law_factor_top
    sigma_np, left_np, right_np = reference.law_factor_top
    assert sigma == pytest.approx(sigma_np, rel=EQUAL * amplification, abs=1e-300)
    values = np.linalg.svd(reference.law_factor, compute_uv=False)
    if values.size == 1 or values[1] < (1 - 1e-6) * values[0]:
        # a simple sigma_1: its vectors up to their common sign, as the rank one u v^T,
        # whose rounding grows as sigma_1 / (sigma_1 - sigma_2) (where sigma_1 is repeated,
        # any unit vectors of its subspace are right)
        gap = 1.0 if values.size == 1 else values[0] / (values[0] - values[1])
        assert (_relative(np.outer(left, right), np.outer(left_np, right_np))
                <= 10 * EQUAL * amplification * gap)


ARM_7DOF = model_path("arm_7dof.urdf")


@pytest.fixture(scope="module")
def arm_7dof() -> ManipulatorModel:
    return ManipulatorModel.from_file(ARM_7DOF)


@pytest.mark.parametrize("model_name", ["pendulum", "arm", "literal_arm", "arm_7dof"])
def test_the_kernels_equal_the_numpy_path_along_random_states(model_name, request, rng):
    model = request.getfixturevalue(model_name)
    size = model.num_coordinates
    parameters = _parameters(size)
    for _ in range(25):
        state = np.r_[rng.uniform(-2, 2, size), rng.uniform(-3, 3, size)]
        time_s = rng.uniform(0.0, 4.2)  # past t_f too: K = F there
        r = rng.uniform(parameters.r0, 2 * parameters.r0)
        _assert_equal_evaluations(*_both_paths(model, state, time_s, r, parameters))


@pytest.mark.parametrize("changes", [
    {"gain_mode": GainMode.SDRE},
    {"riccati_weight": RiccatiWeight.NOMINAL},
    {"r_law": RLawOptions(law=RLaw.TIME_TO_GO_FLOOR, time_to_go_floor=0.3)},
    {"r_law": RLawOptions(norm=NormOption.FROBENIUS)},
    {"t_final": 1e-6},  # tau tiny: the expm1 branch of W
], ids=["sdre", "nominal", "time_to_go_floor", "frobenius", "tiny_tau"])
def test_the_kernels_equal_the_numpy_path_under_each_option(changes, arm, rng):
    parameters = _parameters(3, **changes)
    for time_s in (0.0, 0.5 * parameters.t_final, 0.999 * parameters.t_final):
        state = np.r_[rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)]
        _assert_equal_evaluations(*_both_paths(arm, state, time_s, 1.4, parameters))


@pytest.mark.parametrize("law", [RLaw.SATURATION, RLaw.EIGENVALUE_FLOOR, RLaw.LITERAL])
@pytest.mark.parametrize("norm", [NormOption.SPECTRAL, NormOption.FROBENIUS])
def test_the_r_law_kernel_equals_the_numpy_path(law, norm, arm, rng):
    parameters = _parameters(3, rho2_bar=0.7, r_law=RLawOptions(law=law, norm=norm))
    damping = float(np.min(np.diag(arm.damping())))
    for _ in range(20):
        state = np.r_[rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)]
        r = rng.uniform(1.1, 2.0)
        with path_override(KernelPath.NUMPY):
            evaluation = evaluate(arm, state, rng.uniform(0, 3.9), r, parameters)
        factor_rate = rng.standard_normal((3, 3))
        e, e_dot = rng.standard_normal(3), rng.standard_normal(3)
        results = {}
        for path in KernelPath:
            with path_override(path):
                results[path] = scaling_dynamics(parameters, evaluation, r, factor_rate, e,
                                                 e_dot, damping, 1.0)
        reference, compiled = results[KernelPath.NUMPY], results[KernelPath.NUMBA]
        assert compiled[0] == pytest.approx(reference[0], rel=EQUAL, abs=1e-14)
        assert _relative(compiled[1], reference[1]) <= EQUAL


def test_the_r_law_kernel_says_inf_where_beta_is_singular(arm):
    """G of rank 2: lambda_min(beta) = 0, the literal law undefined on both paths."""
    factor = np.diag([1.0, 2.0, 0.0])
    rate = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    first, _ = riccati_kernels.scaling_rate_terms(
        factor, rate + np.eye(3), np.eye(3), (2.0, np.array([0.0, 1.0, 0.0]),
                                               np.array([0.0, 1.0, 0.0])),
        np.zeros(3), np.zeros(3), 1.2, 1.1, 1.5, 0.0, 0.1, 0.0, True)
    assert first == np.inf


def test_a_pair_without_a_reliable_eigenvector_form_falls_back_to_the_robust_form(arm):
    """Zero velocity and damping: A = [[0, I], [0, 0]], a defective double integrator whose
    closed loop is the nearly defective one of docs/method.md §3."""
    model = ManipulatorModel.from_file(model_path("spherical_3dof.urdf"), damping=0.0)
    parameters = _parameters(3)
    state = np.r_[0.2, -0.4, 0.9, 0.0, 0.0, 0.0]
    mass, coriolis = model.mass_and_coriolis_unchecked(state[:3], state[3:])
    weight_inverse = parameters.R0 / 1.1
    gains, *_ = riccati_kernels.compiled_gains(
        mass, coriolis, model.damping_matrix, weight_inverse, parameters.Q, parameters.F,
        weight_inverse, 1.0, 1.0)
    reference, compiled = _both_paths(model, state, 3.0, 1.1, parameters)
    _assert_equal_evaluations(reference, compiled)
    if gains[0] == riccati_kernels.NOT_RELIABLE:  # then the NumPy path computed both
        np.testing.assert_array_equal(compiled.riccati_gain, reference.riccati_gain)


def test_a_state_with_no_stabilizing_solution_falls_back_and_fails_with_the_numpy_message(
        arm):
    """Q = 0: (Q, A) not detectable, no stabilizing Riccati solution on either path."""
    parameters = SDDREParameters(Q=np.zeros((6, 6)), F=np.eye(6), R0=np.eye(3), r0=1.1)
    state = np.r_[0.2, -0.4, 0.9, 0.3, 0.0, -0.1]
    messages = []
    for path in KernelPath:
        with path_override(path), pytest.raises(RiccatiError) as raised:
            evaluate(arm, state, 1.0, 1.1, parameters)
        messages.append(str(raised.value))
    assert messages[0] == messages[1] and "t = 1 s" in messages[0]


def test_a_non_finite_state_is_refused_on_the_compiled_path(arm):
    with path_override(KernelPath.NUMBA), pytest.raises(RiccatiError, match="non-finite"):
        evaluate(arm, np.r_[0.1, np.nan, 0, 0, 0, 0], 0.5, 1.1, _parameters(3))


def test_the_controller_step_times_are_recorded():
    experiment = build_experiment(load_scenario("regulation", {"trials": 1, "t_final": 0.2}))
    controller = experiment.controlled.controller
    controller.record_step_times()
    record, _ = experiment.runner.run_trial(np.zeros((3, experiment.runner.grid.size)))
    steps = controller.step_times_us()
    # every evaluation but the initialization event's (it sets z = G(x(0)))
    assert steps.size == record.evaluations - 1 and np.all(steps > 0)
    controller.record_step_times(False)
    assert controller.step_times_us().size == 0


def test_a_context_keeps_the_parameters_read_only(arm):
    """Drake's Value clones its object with deepcopy; SDDREParameters stays itself (the
    kernels are typed for read-only weights)."""
    parameters = _parameters(3)
    assert copy.deepcopy(parameters) is parameters and copy.copy(parameters) is parameters
    experiment = build_experiment(load_scenario("regulation", {"trials": 1}))
    controller = experiment.controlled.controller
    held = controller.GetParameters(controller.CreateDefaultContext())
    assert not (held.Q.flags.writeable or held.F.flags.writeable or held.R0.flags.writeable)


def test_compile_kernels_covers_every_signature_an_evaluation_uses(arm_7dof):
    """After ``compile_kernels`` the controllers' evaluations add no signature: a run never
    stops to compile."""
    kernels.compile_kernels()
    dispatchers = (riccati_kernels._evaluation_gains, riccati_kernels._warm_evaluation_gains,
                   riccati_kernels._scaling_rate_terms, riccati_kernels._filtered_dynamics,
                   tree_kernels._mass_and_coriolis)
    before = [len(dispatcher.signatures) for dispatcher in dispatchers]
    with path_override(KernelPath.NUMBA):
        short = {"t_final": 0.0625, "grid_step": 1 / 1024}
        for name, overrides in (("regulation", short), ("regulation_7dof", short),
                                ("vp_pendulum", {}),  # sampled at irregular instants
                                ("vp_pendulum", {**short, "sample_period": 0.0}),
                                ("regulation", {**short, "plant_time_step": 1e-3,
                                                "r_law": "time_to_go_floor"}),
                                ("regulation", {**short, "sample_period": 1 / 256,
                                                "controller.warm_start": True})):
            experiment = build_experiment(load_scenario(name, {"trials": 1, **overrides}))
            experiment.runner.run_trial(np.zeros((experiment.runner.size,
                                                  experiment.runner.grid.size)))
    assert [len(dispatcher.signatures) for dispatcher in dispatchers] == before


def test_an_unknown_kernels_setting_is_refused_by_name(monkeypatch):
    monkeypatch.setenv(KERNELS_VARIABLE, "fortran")
    with pytest.raises(ValueError, match=KERNELS_VARIABLE):
        kernels._decide()


def test_path_override_refuses_an_unknown_path():
    with pytest.raises(ValueError), path_override("fortran"):
        pass


def _path_in_fresh_process(cache: str, setting: str) -> dict:
    """kernel_path() of a new process (after one evaluation) and what it left in the
    environment, with the user cache at ``cache``."""
    code = ("import json, os, numpy as np\n"
            "from drake_sdre.control import kernels\n"
            "from drake_sdre.model.dynamics import ManipulatorModel\n"
            "from drake_sdre.model.model_files import model_path\n"
            "from drake_sdre.control.sddre_evaluation import evaluate\n"
            "from drake_sdre.control.sddre_parameters import SDDREParameters\n"
            "m = ManipulatorModel.from_file(model_path('vp_pendulum.urdf'))\n"
            "p = SDDREParameters(Q=np.eye(2), F=np.eye(2), R0=np.eye(1), r0=1.1)\n"
            "evaluate(m, np.array([0.3, 0.1]), 0.5, 1.1, p)\n"
            "print(json.dumps({'path': str(kernels.kernel_path()),\n"
            "                  'variable': os.environ['DRAKE_SDRE_KERNELS']}))\n")
    environment = {**os.environ, "XDG_CACHE_HOME": cache, KERNELS_VARIABLE: setting}
    completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               env=environment, timeout=300)
    assert completed.returncode == 0, completed.stderr
    return json.loads(completed.stdout.strip().splitlines()[-1])


def test_auto_runs_numpy_until_a_background_process_has_compiled_the_kernels(tmp_path):
    """The first process is not kept waiting: it computes on the NumPy path (and says so to
    its children) while a detached process compiles; the next one runs the kernels."""
    first = _path_in_fresh_process(str(tmp_path), "auto")
    assert first == {"path": "numpy", "variable": "numpy"}
    markers = tmp_path / "drake-sdre" / "kernels"
    deadline = time.monotonic() + 240
    while not list(markers.glob("*.ready")) and time.monotonic() < deadline:
        assert not list(markers.glob("*.failed")), list(markers.glob("*.failed"))
        time.sleep(0.5)
    assert list(markers.glob("*.ready")), "the background compilation did not finish"
    assert not list(markers.glob("*.lock"))
    assert _path_in_fresh_process(str(tmp_path), "auto") == {"path": "numba",
                                                              "variable": "numba"}


def test_numpy_and_numba_settings_are_obeyed_whatever_the_cache(tmp_path):
    assert _path_in_fresh_process(str(tmp_path), "numpy")["path"] == "numpy"
    assert not (tmp_path / "drake-sdre" / "kernels").exists()  # no compilation started
    assert _path_in_fresh_process(str(tmp_path), "numba")["path"] == "numba"


@pytest.mark.parametrize("law", [RLaw.SATURATION, RLaw.CONSTANT, RLaw.EIGENVALUE_FLOOR])
def test_the_filtered_derivatives_equal_the_numpy_path(law, arm, rng):
    parameters = _parameters(3, rho2_bar=0.4, r_law=RLawOptions(law=law))
    damping = float(np.min(np.diag(arm.damping())))
    for r in (1.3, 1.9, 2.1, 2.2, 2.5):  # below, at and beyond the SATURATION law's r_max
        # = r_max_over_r0 r0 = 2.2 (1.9 and 2.1 lie above r_max_over_r0 / r0)
        state = np.r_[rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)]
        with path_override(KernelPath.NUMPY):
            evaluation = evaluate(arm, state, 1.0, min(r, 2.2), parameters)
        continuous_state = np.r_[r, rng.standard_normal(9)]
        error = rng.standard_normal(6)
        results = {}
        for path in KernelPath:
            with path_override(path):
                results[path] = filtered_dynamics(parameters, evaluation, min(r, 2.2),
                                                  continuous_state, error, damping, 1.0)
        (reference, reference_terms), (compiled, terms) = (results[KernelPath.NUMPY],
                                                           results[KernelPath.NUMBA])
        np.testing.assert_array_equal(compiled[1:], reference[1:])  # (G - z) / tau_d
        assert compiled[0] == pytest.approx(reference[0], rel=EQUAL, abs=1e-14)
        assert _relative(terms, reference_terms) <= EQUAL
        if law is RLaw.CONSTANT:
            assert compiled[0] == 0.0 and not terms.any()


def test_the_bench_compares_two_checkouts_alternating():
    """The probe of ``drake-sdre bench --against``, run against this very checkout."""
    from pathlib import Path

    from drake_sdre.apps.bench import alternating_comparison, format_comparison

    root = Path(__file__).resolve().parents[1]
    data = alternating_comparison(root, rounds=1, scenarios=("regulation",), trial_repeats=1)
    (before, after, ratio), = [data["summary"]["regulation"]["trial_s"]]
    assert before > 0 and after > 0 and ratio == pytest.approx(before / after)
    assert "regulation, trial_s" in format_comparison(data)


def test_a_ctrl_c_while_numba_boxes_the_results_is_a_keyboard_interrupt():
    """numba reports a signal handler's KeyboardInterrupt raised while it boxes a kernel's
    results as a SystemError chained to it (seen: Ctrl-C during a run printed that chain
    and exited 1); the wrappers raise the KeyboardInterrupt itself."""
    def chained(cause: BaseException) -> SystemError:
        try:
            try:
                raise cause
            except BaseException as inner:
                raise SystemError("returned a result with an exception set") from inner
        except SystemError as error:
            return error

    with pytest.raises(KeyboardInterrupt):
        _numba.raise_signalled(chained(KeyboardInterrupt()))
    _numba.raise_signalled(chained(ValueError("an ordinary error")))  # no raise

    def interrupted_while_boxing(*arguments):
        raise chained(KeyboardInterrupt())

    with pytest.raises(KeyboardInterrupt):  # every kernel call goes through _numba.call
        _numba.call(interrupted_while_boxing, 1.0)


@pytest.mark.parametrize("path", list(KernelPath))
def test_an_undefined_r_law_of_the_filtered_controller_names_the_time(path, arm, rng):
    """G of rank 2 under the literal law (lambda_min(beta) = 0), with a z that makes
    G' = (G - z) / tau_d nonzero: r' is infinite, and either path says so naming t and r."""
    import dataclasses

    parameters = _parameters(3, r_law=RLawOptions(law=RLaw.LITERAL))
    with path_override(KernelPath.NUMPY):
        evaluation = evaluate(arm, rng.uniform(-1, 1, 6), 2.75, 1.1, parameters)
    singular = dataclasses.replace(evaluation, law_factor=np.diag([1.0, 2.0, 0.0]))
    z = rng.uniform(-1, 1, 9)
    with path_override(path), pytest.raises(
            RiccatiError, match=r"the r law is undefined at t = 2\.75 s .*r = 1\.1\)"):
        filtered_dynamics(parameters, singular, 1.1, np.r_[1.1, z], rng.uniform(-1, 1, 6),
                          0.025, 2.75)


# --- the warm start (docs/method.md §3, "Warm start") ----------------------------------------


def _gain_arguments(model, state, time_s, r, parameters):
    size = model.num_coordinates
    mass, coriolis = model.mass_and_coriolis_unchecked(state[:size], state[size:])
    weight_inverse = parameters.R0 / r
    tau = max(parameters.t_final - time_s, 0.0)
    return (mass, coriolis, model.damping_matrix, weight_inverse, parameters.Q, parameters.F,
            weight_inverse, tau, tau)


def test_the_modal_lyapunov_solve_equals_scipys(rng):
    """A^T X + X A + W = 0 in the modes of a stable A with complex pairs and real modes,
    against scipy's Bartels-Stewart."""
    import scipy.linalg

    riccati_kernels.load()
    A = rng.normal(size=(6, 6)) - 3.0 * np.eye(6)
    weight = rng.normal(size=(6, 6))
    weight = weight @ weight.T
    stable, packed, eigenvalues, pair = riccati_kernels._closed_loop_modes(A, 1e-9)
    assert stable and np.any(pair != 0) and np.any(pair == 0)
    solution = riccati_kernels._modal_lyapunov(weight, packed, np.linalg.inv(packed),
                                               eigenvalues, pair)
    reference = scipy.linalg.solve_continuous_lyapunov(A.T, -weight)
    assert _relative(solution, reference) <= 1e-12


def test_the_closed_loop_modes_refuse_an_unstable_or_marginal_loop():
    riccati_kernels.load()
    for shift in (0.0, 1e-10, 0.5):  # on the axis, inside the margin, unstable
        A = np.diag([-1.0, -2.0, shift])
        assert not riccati_kernels._closed_loop_modes(A, 1e-9)[0]
    assert not riccati_kernels._closed_loop_modes(np.diag([-1.0, -np.inf, -3.0]), 1e-9)[0]
    assert riccati_kernels._closed_loop_modes(np.diag([-1.0, -2.0, -3.0]), 1e-9)[0]


@pytest.mark.parametrize("model_name", ["arm", "arm_7dof"])
def test_the_warm_start_equals_the_full_solve_along_a_motion(model_name, request, rng):
    """Each sample warm-started from the last along a motion sampled at 1 ms (r and tau
    changing too): K(tau), the PD gains, G and K_ss equal the full solve's to 1e-10."""
    model = request.getfixturevalue(model_name)
    size = model.num_coordinates
    parameters = _parameters(size)
    start, end = rng.uniform(-1, 1, size), rng.uniform(-1, 1, size)
    previous, modes = None, None
    for k in range(200):
        s = k / 199
        state = np.r_[start + (end - start) * s, (end - start) * np.sin(np.pi * s)]
        arguments = _gain_arguments(model, state, 1.5 + 1e-3 * k, 1.1 + 0.2 * s, parameters)
        full = riccati_kernels.compiled_gains(*arguments)[0]
        assert full[0] == riccati_kernels.MODAL_OK
        if previous is not None:
            (warm, *_), modes = riccati_kernels.warm_gains(*arguments, previous, modes)
            assert warm[0] == riccati_kernels.MODAL_OK, k
            for index in (1, 2, 6, 7, 8, 9):
                assert _relative(warm[index], full[index]) <= 1e-10, (k, index)
            assert warm[3] == pytest.approx(full[3], rel=1e-10)
        previous = full[9]
    assert modes is not None and modes[0].shape == (2 * size, 2 * size)
    # The modes handed on are the Hamiltonian's stable vectors' top halves, scaled as dgeev
    # scales those: |[Y1; K_ss Y1]| = 1 per mode (a pair's two columns together).
    vectors, _, imaginary_parts = modes
    stacked = np.vstack([vectors, warm[9] @ vectors])
    norms = (stacked ** 2).sum(axis=0)
    j = 0
    while j < 2 * size:
        width = 2 if imaginary_parts[j] != 0 else 1
        assert norms[j:j + width].sum() == pytest.approx(1.0, rel=1e-12), j
        j += width


def test_the_warm_start_gives_way_where_it_cannot_converge(arm):
    """From K = 0 (the free arm's A - S K = A, on the imaginary axis), from far away
    (chord steps that do not converge in WARM_ITERATIONS), from so far that they overflow
    and from a K whose closed loop overflows (which LAPACK must not be given): NOT_RELIABLE,
    no error; then ``evaluate``
    takes the full solve, with the same result as without a warm start."""
    parameters = _parameters(3)
    state = np.r_[0.2, -0.4, 0.9, 0.3, 0.0, -0.1]
    arguments = _gain_arguments(arm, state, 1.0, 1.2, parameters)
    full = riccati_kernels.compiled_gains(*arguments)[0]
    for start in (np.zeros((6, 6)), 1e3 * full[9], 1e150 * full[9], 1e307 * full[9]):
        (warm, *_), _ = riccati_kernels.warm_gains(*arguments, start)
        assert warm[0] == riccati_kernels.NOT_RELIABLE
        with path_override(KernelPath.NUMBA):
            given_way = evaluate(arm, state, 1.0, 1.2, parameters, WarmStart(start))
            reference = evaluate(arm, state, 1.0, 1.2, parameters)
        np.testing.assert_array_equal(given_way.riccati_gain, reference.riccati_gain)
        assert given_way.warm_start.modes is None  # the full solve's: none to hand on
        np.testing.assert_array_equal(given_way.warm_start.steady_state,
                                      reference.warm_start.steady_state)


def test_a_warm_start_with_a_singular_mass_matrix_gives_way(arm):
    parameters = _parameters(3)
    state = np.r_[0.2, -0.4, 0.9, 0.3, 0.0, -0.1]
    arguments = _gain_arguments(arm, state, 1.0, 1.2, parameters)
    steady_state = riccati_kernels.compiled_gains(*arguments)[0][9]
    (gains, *_), _ = riccati_kernels.warm_gains(np.zeros((3, 3)), *arguments[1:],
                                                steady_state)
    assert gains[0] == riccati_kernels.NOT_RELIABLE


def test_a_warm_start_round_trips_through_its_vector(rng):
    steady_state = rng.normal(size=(4, 4))
    modes = (rng.normal(size=(4, 4)), rng.normal(size=4), np.array([1.0, -1.0, 0.0, 0.0]))
    assert WarmStart.length(4) == 2 + 32 + 8
    for warm_start in (WarmStart(steady_state), WarmStart(steady_state, modes)):
        vector = warm_start.to_vector()
        assert vector.shape == (WarmStart.length(4),)
        back = WarmStart.from_vector(vector, 4)
        np.testing.assert_array_equal(back.steady_state, steady_state)
        if warm_start.modes is None:
            assert back.modes is None
        else:
            for held, given in zip(back.modes, modes, strict=True):
                np.testing.assert_array_equal(held, given)
    assert WarmStart.from_vector(np.zeros(WarmStart.length(4)), 4) is None


def test_a_warm_started_controller_runs_the_trial_of_the_full_solve():
    """The 7-DoF arm sampled at 4 ms: the trial warm-started from sample to sample (held
    in the controller's discrete state) equals the one solved in full at every sample."""
    short = {"trials": 1, "t_final": 0.5, "grid_step": 1 / 256, "sample_period": 1 / 256}
    data, held = {}, {}
    with path_override(KernelPath.NUMBA):
        for warm in (False, True):
            experiment = build_experiment(load_scenario(
                "regulation_7dof", {**short, "controller.warm_start": warm}))
            runner = experiment.runner
            record, data[warm] = runner.run_trial(np.zeros((runner.size, runner.grid.size)))
            assert record.status == "ok"
            controller = runner.controlled.controller
            context = controller.GetMyContextFromRoot(runner.simulator.get_context())
            held[warm] = controller.held(context, "gains")
            if warm:  # the last sample was warm-started: it handed on its modes
                assert controller.held(context, "warm_start")[:2].tolist() == [1.0, 1.0]
    for name in ("position", "velocity", "torque", "position_gain", "scaling"):
        assert _relative(getattr(data[True], name), getattr(data[False], name)) <= 1e-9, name
    np.testing.assert_allclose(held[True], held[False], rtol=1e-9, atol=1e-12)


def test_a_warm_start_is_refused_where_there_is_nothing_to_start_from():
    from drake_sdre.core.errors import ScenarioError
    from drake_sdre.systems.sddre_controller import SDDREController

    arm = ManipulatorModel.from_file(model_path("spherical_3dof.urdf"))
    with pytest.raises(ValueError, match=r"warm_start needs a sampled controller "
                                         r"\(sample_period > 0, got 0\)"):
        SDDREController(arm, _parameters(3), warm_start=True)
    with pytest.raises(ScenarioError, match=re.escape(
            "controller.warm_start is the SDDRE controller's Riccati solve; controller.kind "
            "is 'pd'")):
        load_scenario("regulation_pd", {"controller.warm_start": True})


def test_a_warm_started_controller_on_the_numpy_path_holds_no_warm_start():
    """The NumPy path has no warm start: each sample solves in full and the held vector
    says there is nothing to start from (zeros), the trial the plain controller's."""
    short = {"trials": 1, "t_final": 0.125, "grid_step": 1 / 256, "sample_period": 1 / 256}
    data = {}
    with path_override(KernelPath.NUMPY):
        for warm in (False, True):
            runner = build_experiment(load_scenario(
                "regulation", {**short, "controller.warm_start": warm})).runner
            record, data[warm] = runner.run_trial(np.zeros((runner.size, runner.grid.size)))
            assert record.status == "ok"
            if warm:
                controller = runner.controlled.controller
                held = controller.held(
                    controller.GetMyContextFromRoot(runner.simulator.get_context()),
                    "warm_start")
                np.testing.assert_array_equal(held, np.zeros(WarmStart.length(6)))
    np.testing.assert_array_equal(data[True].torque, data[False].torque)
