"""The LeafSystems alone and wired: ports, prerequisites, outputs against the numerics."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_sdre.control.gains import position_factor
from drake_sdre.control.riccati import integrate_riccati_ode, sddre_gain
from drake_sdre.control.scaling_law import (
    RLawOptions,
    saturated_rate,
    scaling_rate_terms,
    scaling_terms,
)
from drake_sdre.control.sddre_evaluation import evaluate
from drake_sdre.control.sddre_parameters import FactorRate
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.diagram import build_controlled_plant
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.model.model_files import model_path
from drake_sdre.systems import (
    FeedforwardSource,
    GravityCompensation,
    PDController,
    PDParameters,
    SDDREController,
    SDDREParameters,
)

Q = 10.0 * np.diag([1, 1, 1, 2, 2, 2])


# DOP853's tolerance for the reference gains: over tau = 3-4 s with a closed-loop mode near
# -95/s, rtol 1e-13 leaves ~1e-8 of its own error in G; 3e-14 leaves ~1e-11.
REFERENCE_RTOL = 3e-14


def parameters(**changes) -> SDDREParameters:
    values = dict(Q=Q, F=5 * Q, R0=np.eye(3), r0=1.1, rho1=1.5, rho2_bar=8.1675, t_final=4.0)
    values.update(changes)
    return SDDREParameters(**values)


def port_layout(system):
    inputs = {system.get_input_port(i).get_name(): system.get_input_port(i).size()
              for i in range(system.num_input_ports())}
    outputs = {system.get_output_port(i).get_name(): system.get_output_port(i).size()
               for i in range(system.num_output_ports())}
    return inputs, outputs


def test_port_names_and_sizes(literal_arm):
    assert port_layout(SDDREController(literal_arm, parameters())) == (
        {"estimated_state": 6, "desired_state": 6},
        {"control": 3, "gains": 18, "scaling": 1, "lyapunov": 1, "scaling_rates": 2})
    assert port_layout(PDController(PDParameters(np.eye(3), 2 * np.eye(3)))) == (
        {"estimated_state": 6, "desired_state": 6}, {"control": 3, "gains": 18})
    assert port_layout(GravityCompensation(literal_arm)) == (
        {"estimated_state": 6}, {"generalized_force": 3})
    assert port_layout(FeedforwardSource(3, [0.0, 1.0])) == ({}, {"feedforward": 3})


@pytest.mark.parametrize("sample_period", [0.0, 0.01])
def test_every_port_has_a_named_accessor(literal_arm, sample_period):
    systems = [SDDREController(literal_arm, parameters(), sample_period=sample_period),
               PDController(PDParameters(np.eye(3), 2 * np.eye(3)), sample_period=sample_period),
               GravityCompensation(literal_arm), FeedforwardSource(3, [0.0, 1.0])]
    for system in systems:
        for index in range(system.num_input_ports()):
            port = system.get_input_port(index)
            accessor = getattr(system, f"get_input_port_{port.get_name()}")
            assert accessor().get_index() == index
        for index in range(system.num_output_ports()):
            port = system.get_output_port(index)
            accessor = getattr(system, f"get_output_port_{port.get_name()}")
            assert accessor().get_index() == index


def test_outputs_declare_their_true_prerequisites(literal_arm):
    controller = SDDREController(literal_arm, parameters())
    estimated, desired = 0, 1
    outputs = {controller.get_output_port(i).get_name(): i
               for i in range(controller.num_output_ports())}
    assert controller.HasDirectFeedthrough(estimated, outputs["control"])
    assert controller.HasDirectFeedthrough(desired, outputs["control"])
    assert controller.HasDirectFeedthrough(estimated, outputs["gains"])
    assert not controller.HasDirectFeedthrough(desired, outputs["gains"])
    assert not controller.HasDirectFeedthrough(estimated, outputs["scaling"])
    assert not controller.HasDirectFeedthrough(desired, outputs["scaling"])
    pd = PDController(PDParameters(np.eye(3), np.eye(3)))
    assert not pd.HasDirectFeedthrough(0, 1) and not pd.HasDirectFeedthrough(1, 1)
    assert not FeedforwardSource(3, [0.0, 1.0]).HasAnyDirectFeedthrough()


def test_a_fully_wired_diagram_builds_and_runs(literal_arm):
    controller = SDDREController(literal_arm, parameters())
    controlled = build_controlled_plant(model_path("spherical_3dof.urdf"), literal_arm,
                                        controller, np.linspace(0, 4, 5),
                                        desired_state=np.zeros(6))
    simulator = Simulator(controlled.diagram)
    simulator.AdvanceTo(0.01)  # would raise on an algebraic loop
    assert set(controlled.loggers) == {"state", "torque", "feedback", "desired", "gains",
                                       "scaling", "lyapunov", "scaling_rates"}


def independent_pd_type_control(arm, x, x_d, riccati_R, R_inv, time_to_go):
    """[E5] by backward integration (DOP853) and [E15] written out with numpy's norms."""
    A, B = arm.sdc(x[:3], x[3:])
    K = integrate_riccati_ode(A, B, Q, riccati_R, 5 * Q, time_to_go, rtol=REFERENCE_RTOL)
    M_inv = np.linalg.inv(arm.mass_matrix(x[:3]))
    G, H = K[:3, 3:] @ M_inv, K[3:, 3:] @ M_inv
    K_SP = G @ R_inv @ G.T / np.linalg.norm(G, 2) if np.any(G) else np.zeros((3, 3))
    K_SD = H @ R_inv @ H.T / np.linalg.norm(H, 2)
    e, e_dot = x[:3] - x_d[:3], x[3:] - x_d[3:]
    return -K_SP @ e - K_SD @ e_dot, K_SP, K_SD


@pytest.mark.parametrize("weight", ["current", "nominal"])
@pytest.mark.parametrize("time", [0.0, 2.5, 3.99, 4.0, 5.0])
def test_control_equals_pd_type_gains_of_the_current_error(literal_arm, rng, time, weight):
    params = parameters(riccati_weight=weight)
    controller = SDDREController(literal_arm, params)
    context = controller.CreateDefaultContext()
    x, x_d = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
    r, r0 = 1.7, params.r0  # r != r0: the two weights of docs/method.md §11 a differ
    context.SetTime(time)
    context.get_mutable_continuous_state_vector().SetAtIndex(0, r)
    controller.get_input_port(0).FixValue(context, x)
    controller.get_input_port(1).FixValue(context, x_d)
    time_to_go = max(4.0 - time, 0.0)
    # Independent: R = (R0 / r)^-1 (current) or (R0 / r0)^-1 (nominal) in the Riccati
    # equation, R^-1 = R0 / r in [E15] under both.
    riccati_R = {"current": r * np.eye(3), "nominal": r0 * np.eye(3)}
    u, K_SP, K_SD = independent_pd_type_control(literal_arm, x, x_d, riccati_R[weight],
                                                np.eye(3) / r, time_to_go)
    np.testing.assert_allclose(controller.GetOutputPort("control").Eval(context), u,
                               rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(controller.GetOutputPort("gains").Eval(context),
                               np.concatenate([K_SP.ravel(), K_SD.ravel()]), rtol=1e-8,
                               atol=1e-10)
    if time_to_go > 0:  # the other weight's control is measurably different
        other = riccati_R["nominal" if weight == "current" else "current"]
        u_other = independent_pd_type_control(literal_arm, x, x_d, other, np.eye(3) / r,
                                              time_to_go)[0]
        assert np.linalg.norm(u_other - u) > 1e-3 * np.linalg.norm(u)
    assert controller.GetOutputPort("scaling").Eval(context)[0] == r
    e, e_dot = x[:3] - x_d[:3], x[3:] - x_d[3:]
    M = literal_arm.mass_matrix(x[:3])
    assert controller.GetOutputPort("lyapunov").Eval(context)[0] == pytest.approx(
        0.5 * (e_dot @ M @ e_dot + e @ K_SP @ e), rel=1e-8)


def test_the_default_riccati_weight_is_the_current_r():
    assert parameters().riccati_weight == "current"


def test_scaling_rates_output_sums_to_the_r_derivative(literal_arm, rng):
    controller = SDDREController(literal_arm, parameters(rho2_bar=50.0))
    context = controller.CreateDefaultContext()
    context.SetTime(3.0)
    state = context.get_mutable_continuous_state_vector()
    state.SetAtIndex(0, 1.5)
    for index in range(1, 10):
        state.SetAtIndex(index, rng.uniform(-1, 1))
    controller.get_input_port(0).FixValue(context, rng.uniform(-1, 1, 6))
    controller.get_input_port(1).FixValue(context, rng.uniform(-1, 1, 6))
    rates = controller.GetOutputPort("scaling_rates").Eval(context)
    assert rates[0] > 0 and rates[1] < 0  # rho1 term >= 0; rho2 < 0 for r > r0, e' != 0
    r_dot = controller.EvalTimeDerivatives(context).CopyToVector()[0]
    assert r_dot == pytest.approx(rates.sum(), rel=1e-12)


def test_sdre_mode_uses_the_algebraic_gain(literal_arm, rng):
    controller = SDDREController(literal_arm, parameters(gain_mode="sdre"))
    context = controller.CreateDefaultContext()
    x = rng.uniform(-1, 1, 6)
    context.get_mutable_continuous_state_vector().SetAtIndex(0, 1.1)
    controller.get_input_port(0).FixValue(context, x)
    controller.get_input_port(1).FixValue(context, np.zeros(6))
    A, B = literal_arm.sdc(x[:3], x[3:])
    K = sddre_gain(A, B, Q, 1.1 * np.eye(3), 5 * Q, np.inf)
    # to rounding, relative to K's scale (the compiled path's sums run in another order)
    np.testing.assert_allclose(controller.GetEvaluation(context).riccati_gain, K, rtol=1e-12,
                               atol=1e-12 * np.abs(K).max())


def test_each_context_holds_its_own_parameters(literal_arm):
    controller = SDDREController(literal_arm, parameters())
    first, second = controller.CreateDefaultContext(), controller.CreateDefaultContext()
    controller.SetParameters(second, parameters(rho1=0.0, t_final=2.0))
    assert controller.GetParameters(first).rho1 == 1.5
    assert controller.GetParameters(second).t_final == 2.0


def test_derivative_estimator_follows_the_rate_of_g(literal_arm):
    """z' = (G - z)/tau_d against a central difference of G(t) along a smooth input."""
    tau_d = 1e-3
    controller = SDDREController(literal_arm, parameters(
        rho1=0.0, derivative_time_constant=tau_d, r_law=RLawOptions("constant")))
    times = np.linspace(0.0, 2.0, 401)
    positions = np.array([0.3 * np.sin(times), 0.5 + 0.2 * np.cos(2 * times),
                          -1.0 + 0.3 * np.sin(1.5 * times)])
    velocities = np.gradient(positions, times, axis=1)
    trajectory = PiecewisePolynomial.CubicShapePreserving(
        times, np.vstack([positions, velocities]), zero_end_point_derivatives=False)
    builder = DiagramBuilder()
    source = builder.AddSystem(TrajectorySource(trajectory))
    builder.AddSystem(controller)
    builder.Connect(source.get_output_port(), controller.get_input_port(0))
    builder.Connect(source.get_output_port(), controller.get_input_port(1))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(1e-8)
    root = simulator.get_mutable_context()
    controller_context = controller.GetMyMutableContextFromRoot(root)

    def factor_at(t):
        x = trajectory.value(t).ravel()
        A, B = literal_arm.sdc(x[:3], x[3:])
        K = sddre_gain(A, B, Q, 1.1 * np.eye(3), 5 * Q, 4.0 - t)
        return position_factor(K, literal_arm.mass_matrix(x[:3]))

    simulator.Initialize()
    initial = factor_at(0.0)  # z(0) = G(x(0)), to rounding on either kernel path
    np.testing.assert_allclose(
        controller_context.get_continuous_state_vector().CopyToVector()[1:],
        initial.ravel(), rtol=0, atol=1e-12 * np.linalg.norm(initial))
    for t in (0.5, 1.0, 1.5):
        simulator.AdvanceTo(t)
        z = controller_context.get_continuous_state_vector().CopyToVector()[1:].reshape(3, 3)
        estimate = (controller.GetEvaluation(controller_context).law_factor - z) / tau_d
        h = 1e-4
        central = (factor_at(t + h) - factor_at(t - h)) / (2 * h)
        assert np.linalg.norm(estimate - central) <= 0.02 * np.linalg.norm(central)


def test_feedforward_interpolates_and_holds_its_ends():
    source = FeedforwardSource(2, [0.0, 1.0])
    context = source.CreateDefaultContext()
    source.SetTable(context, [0.0, 1.0, 2.0], [[0.0, 2.0, 4.0], [1.0, -1.0, 5.0]])
    port = source.get_output_port()
    for time, expected in [(0.5, [1.0, 0.0]), (1.25, [2.5, 0.5]), (2.0, [4.0, 5.0]),
                           (7.0, [4.0, 5.0]), (0.0, [0.0, 1.0])]:
        context.SetTime(time)
        np.testing.assert_allclose(port.Eval(context), expected, atol=1e-14)
    times, values = source.GetTable(context)
    np.testing.assert_array_equal(times, [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(values, [[0.0, 2.0, 4.0], [1.0, -1.0, 5.0]])


@pytest.mark.parametrize(("times", "values", "message"), [
    ([0.0], [[0.0]], "vector of >= 2 entries"),
    ([0.0, 0.0], [[0.0, 1.0]], "the table's times must be strictly increasing"),
    ([0.0, 1.0], [[0.0, 1.0, 2.0]], "must be 1x2"),
    ([0.0, 1.0], [[0.0, np.nan]], "the table has a non-finite entry"),
])
def test_feedforward_table_errors(times, values, message):
    source = FeedforwardSource(1, [0.0, 1.0])
    with pytest.raises(ValueError, match=message):
        source.SetTable(source.CreateDefaultContext(), times, values)


def test_gravity_compensation_outputs_g(literal_arm, rng):
    system = GravityCompensation(literal_arm)
    context = system.CreateDefaultContext()
    x = rng.uniform(-1, 1, 6)
    system.get_input_port().FixValue(context, x)
    np.testing.assert_array_equal(system.get_output_port().Eval(context),
                                  literal_arm.gravity(x[:3]))


def test_pd_controller_output():
    pd = PDController(PDParameters(np.diag([1.0, 2.0]), np.diag([3.0, 4.0])))
    context = pd.CreateDefaultContext()
    pd.get_input_port(0).FixValue(context, [1.0, 1.0, 1.0, 1.0])
    pd.get_input_port(1).FixValue(context, [0.5, 0.0, 0.0, 2.0])
    np.testing.assert_allclose(pd.GetOutputPort("control").Eval(context), [-3.5, -2.0 + 4.0])


@pytest.mark.parametrize(("changes", "message"), [
    (dict(Q=-Q), "Q must be positive semidefinite"),
    (dict(F=Q + np.triu(np.ones((6, 6)), 1)), "F must be symmetric"),
    (dict(R0=np.eye(3) * -1), "R0 must be positive definite"),
    (dict(r0=1.0), r"r0 must be > \|\|R0\|\|_2"),
    (dict(rho1=-1.0), "rho1 must be finite and >= 0"),
    (dict(t_final=0.0), "t_final must be finite and > 0"),
    (dict(Q=np.eye(4)), "Q must be 6x6"),
    (dict(gain_mode="lqr"), "gain_mode must be one of sdre, sddre; got 'lqr'"),
])
def test_bad_parameters_name_the_problem(changes, message):
    with pytest.raises(ValueError, match=message):
        parameters(**changes)


def test_parameters_for_another_size_are_refused(pendulum):
    with pytest.raises(ValueError, match="N = 3, the model has N = 1"):
        SDDREController(pendulum, parameters())


def test_log_of_a_controller_alone_in_a_users_diagram(literal_arm):
    """The controller composes without the package's diagram builder."""
    builder = DiagramBuilder()
    controller = builder.AddSystem(SDDREController(literal_arm, parameters()))
    source = builder.AddSystem(TrajectorySource(PiecewisePolynomial(np.ones((6, 1)) * 0.1)))
    builder.Connect(source.get_output_port(), controller.get_input_port(0))
    builder.Connect(source.get_output_port(), controller.get_input_port(1))
    log = LogVectorOutput(controller.GetOutputPort("scaling"), builder)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.5)
    r = log.FindLog(simulator.get_context()).data()[0]
    assert r[0] == 1.1 and np.all(np.isfinite(r))


def test_sampled_controllers_have_no_direct_feedthrough(literal_arm):
    sampled = SDDREController(literal_arm, parameters(), sample_period=1 / 64)
    pd = PDController(PDParameters(np.eye(3), np.eye(3)), sample_period=1 / 64)
    for system in (sampled, pd):
        assert not system.HasAnyDirectFeedthrough()
    with pytest.raises(ValueError, match="sample_period must be finite and >= 0"):
        PDController(PDParameters(np.eye(3), np.eye(3)), sample_period=-1.0)


def test_sampled_pd_controller_holds_u_between_samples():
    pd = PDController(PDParameters(np.eye(1), np.eye(1)), sample_period=0.25)
    builder = DiagramBuilder()
    builder.AddSystem(pd)
    ramp = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(
        [0.0, 1.0], np.array([[0.0, 1.0], [0.0, 0.0]]))))
    builder.Connect(ramp.get_output_port(), pd.get_input_port(0))
    zero = builder.AddSystem(TrajectorySource(PiecewisePolynomial(np.zeros((2, 1)))))
    builder.Connect(zero.get_output_port(), pd.get_input_port(1))
    log = LogVectorOutput(pd.GetOutputPort("control"), builder, publish_period=1 / 64)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.99)
    samples = log.FindLog(simulator.get_context())
    for time, value in zip(samples.sample_times(), samples.data()[0], strict=True):
        # u = -Kp q(t_k) with q = t; a log at exactly t_k is published at the end of the
        # step before the sample's update, so it still shows u_{k-1}.
        held_time = max(np.ceil(time / 0.25 - 1e-9) - 1, 0) * 0.25
        assert value == pytest.approx(-held_time, abs=1e-12), time


def law_factor_by_integration(arm, x, r, time_to_go):
    """G = K12 M^-1 at ``time_to_go`` with R = (R0 / r)^-1, K by DOP853 (independent)."""
    A, B = arm.sdc(x[:3], x[3:])
    K = integrate_riccati_ode(A, B, Q, r * np.eye(3), 5 * Q, time_to_go, rtol=REFERENCE_RTOL)
    return K[:3, 3:] @ np.linalg.inv(arm.mass_matrix(x[:3])), K


@pytest.mark.parametrize(("time", "law_time_to_go"), [(3.8, 0.5), (1.0, 3.0)])
def test_time_to_go_floor_acts_on_the_r_law_only(literal_arm, rng, time, law_time_to_go):
    law = RLawOptions("time_to_go_floor", time_to_go_floor=0.5)
    controller = SDDREController(literal_arm, parameters(r_law=law))
    context = controller.CreateDefaultContext()
    x = rng.uniform(-1, 1, 6)
    r = 1.3
    context.SetTime(time)
    context.get_mutable_continuous_state_vector().SetAtIndex(0, r)
    controller.get_input_port_estimated_state().FixValue(context, x)
    controller.get_input_port_desired_state().FixValue(context, np.zeros(6))
    evaluation = controller.GetEvaluation(context)
    G_law, _ = law_factor_by_integration(literal_arm, x, r, law_time_to_go)
    _, K_control = law_factor_by_integration(literal_arm, x, r, 4.0 - time)
    np.testing.assert_allclose(evaluation.law_factor, G_law, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(evaluation.riccati_gain, K_control, rtol=1e-8, atol=1e-10)


def test_sampled_controller_matches_a_hand_rolled_sampled_loop(literal_arm, rng):
    """r_{k+1} = clip(max(r_k + h r'_k, r0)) with G'_k = (G_k - G_{k-1}) / h, G'_0 = 0,
    computed here sample by sample from the pure numerics, against the system's state."""
    period, start, samples = 1 / 128, 3.5, 6
    params = parameters(rho2_bar=50.0)
    controller = SDDREController(literal_arm, params, sample_period=period)
    x, x_d = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    context.SetTime(start)
    controller.get_input_port_estimated_state().FixValue(context, x)
    controller.get_input_port_desired_state().FixValue(context, x_d)
    simulator.Initialize()
    simulator.AdvanceTo(start + (samples - 0.5) * period)  # samples at start + k h, k < 6

    e, e_dot = x[:3] - x_d[:3], x[3:] - x_d[3:]
    damping_min = float(np.min(np.diag(literal_arm.damping())))
    r, previous = params.r0, None
    for k in range(samples):
        r_at_sample = r
        G, _ = law_factor_by_integration(literal_arm, x, r, 4.0 - (start + k * period))
        G_dot = np.zeros((3, 3)) if previous is None else (G - previous) / period
        terms = scaling_terms(G, G_dot, params.R0)
        rate = saturated_rate(r, params.r0, sum(scaling_rate_terms(
            r, params.r0, params.rho1, params.rho2_bar, terms, e, e_dot, damping_min,
            params.r_law)), params.r_law)
        r = min(max(r + period * rate, params.r0), params.r_law.r_max_over_r0 * params.r0)
        previous = G
    assert controller.held(context, "scaling")[0] == pytest.approx(r, rel=1e-8)
    assert r > params.r0  # the test exercises the update, not just the floor
    np.testing.assert_allclose(controller.held(context, "previous_factor").reshape(3, 3),
                               previous, rtol=1e-8, atol=1e-10)
    # The outputs hold the last sample's u, gains and V, made at that sample's r.
    control, K_SP, K_SD = independent_pd_type_control(
        literal_arm, x, x_d, np.linalg.inv(params.R0 / r_at_sample), params.R0 / r_at_sample,
        4.0 - (start + (samples - 1) * period))
    outputs = {name: controller.GetOutputPort(name).Eval(context)
               for name in ("control", "gains", "lyapunov", "scaling")}
    np.testing.assert_allclose(outputs["control"], control, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(outputs["gains"], np.concatenate([K_SP.ravel(), K_SD.ravel()]),
                               rtol=1e-6, atol=1e-9)
    mass = literal_arm.mass_matrix(x[:3])
    assert outputs["lyapunov"][0] == pytest.approx(
        0.5 * (e_dot @ mass @ e_dot + e @ K_SP @ e), rel=1e-6)
    assert outputs["scaling"][0] == controller.held(context, "scaling")[0]


def test_controllers_refuse_bad_construction_arguments(literal_arm):
    with pytest.raises(TypeError, match="parameters must be SDDREParameters, got <class 'dict'>"):
        SDDREController(literal_arm, {})
    with pytest.raises(TypeError, match="parameters must be PDParameters, got <class 'dict'>"):
        PDController({})
    for period in (-1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="sample_period must be finite and >= 0, got"):
            SDDREController(literal_arm, parameters(), sample_period=period)


@pytest.mark.parametrize(("gains", "message"), [
    ((np.ones((2, 3)), np.eye(2)), r"Kp must be a non-empty square matrix, got shape \(2, 3\)"),
    ((np.eye(2), np.eye(3)), "Kd must be 2x2"),
    ((-np.eye(2), np.eye(2)), "Kp must be positive semidefinite"),
    ((np.eye(2), np.array([[1.0, 2.0], [0.0, 1.0]])), "Kd must be symmetric"),
])
def test_bad_pd_gains_name_the_problem(gains, message):
    with pytest.raises(ValueError, match=message):
        PDParameters(*gains)


def test_parameters_are_read_only():
    pd = PDParameters(np.eye(2), 2 * np.eye(2))
    for matrix in (pd.Kp, pd.Kd, parameters().Q, parameters().R0):
        with pytest.raises(ValueError, match="read-only"):
            matrix[0, 0] = 5.0


def test_pd_gains_output_and_retuning():
    pd = PDController(PDParameters(np.diag([1.0, 2.0]), np.array([[3.0, 1.0], [1.0, 4.0]])))
    context = pd.CreateDefaultContext()
    np.testing.assert_array_equal(pd.GetOutputPort("gains").Eval(context),
                                  [1.0, 0.0, 0.0, 2.0, 3.0, 1.0, 1.0, 4.0])
    pd.get_input_port_estimated_state().FixValue(context, [1.0, 0.0, 0.0, 0.0])
    pd.get_input_port_desired_state().FixValue(context, np.zeros(4))
    pd.SetParameters(context, PDParameters(5 * np.eye(2), np.eye(2)))
    np.testing.assert_array_equal(pd.get_output_port_control().Eval(context), [-5.0, 0.0])
    np.testing.assert_array_equal(pd.GetOutputPort("gains").Eval(context),
                                  [5.0, 0.0, 0.0, 5.0, 1.0, 0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="parameters must be PDParameters for N = 2"):
        pd.SetParameters(context, PDParameters(np.eye(3), np.eye(3)))


def test_evaluations_are_counted_once_per_state(literal_arm, rng):
    """Every output of one Context shares one cached evaluation; a new state makes one more."""
    controller = SDDREController(literal_arm, parameters())
    assert controller.evaluation_count == 0
    simulator = Simulator(controller)
    context = simulator.get_mutable_context()
    controller.get_input_port_estimated_state().FixValue(context, rng.uniform(-1, 1, 6))
    controller.get_input_port_desired_state().FixValue(context, np.zeros(6))
    simulator.Initialize()  # r(0) = r0 and the G' filter at G(x0): one evaluation
    assert controller.evaluation_count == 1
    for name in ("control", "gains", "lyapunov", "control"):
        controller.GetOutputPort(name).Eval(context)
    assert controller.evaluation_count == 2
    controller.get_input_port_estimated_state().FixValue(context, rng.uniform(-1, 1, 6))
    controller.get_output_port_control().Eval(context)
    assert controller.evaluation_count == 3


def test_a_sampled_controller_has_no_continuous_evaluation(literal_arm):
    controller = SDDREController(literal_arm, parameters(), sample_period=0.01)
    context = controller.CreateDefaultContext()
    assert context.num_continuous_states() == 0
    derivatives = controller.AllocateTimeDerivatives()
    controller.CalcTimeDerivatives(context, derivatives)
    assert derivatives.size() == 0
    with pytest.raises(RuntimeError, match="a sampled controller holds its evaluation"):
        controller.GetEvaluation(context)


def test_feedforward_starts_from_the_table_it_is_given():
    source = FeedforwardSource(1, [0.0, 1.0], [[2.0, 4.0]])
    context = source.CreateDefaultContext()
    context.SetTime(0.25)
    np.testing.assert_allclose(source.get_output_port().Eval(context), [2.5])
    with pytest.raises(ValueError, match="size must be >= 1, got 0"):
        FeedforwardSource(0, [0.0, 1.0])


def test_the_directional_estimate_is_the_derivative_of_g_along_the_model_motion(
        literal_arm, rng):
    """Independent: x' from M, C, D_f of the model and u_S = -K_SP e - K_SD e', then a
    central difference of the evaluated G over +-1e-4 s; the controller's forward
    difference over 1e-5 s agrees to 1e-3 in the rho1 term it drives. The controller's
    state is r alone."""
    params = parameters(rho2_bar=50.0)
    controller = SDDREController(literal_arm, params, factor_rate="directional")
    assert controller.factor_rate is FactorRate.DIRECTIONAL
    context = controller.CreateDefaultContext()
    assert context.num_continuous_states() == 1
    x, x_d, r, time = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), 1.4, 2.0
    context.SetTime(time)
    context.get_mutable_continuous_state_vector().SetAtIndex(0, r)
    controller.get_input_port(0).FixValue(context, x)
    controller.get_input_port(1).FixValue(context, x_d)
    q, v = x[:3], x[3:]
    evaluation = evaluate(literal_arm, x, time, r, params)
    u = (-evaluation.position_gain @ (q - x_d[:3])
         - evaluation.velocity_gain @ (v - x_d[3:]))
    acceleration = np.linalg.solve(literal_arm.mass_matrix(q),
                                   u - (literal_arm.coriolis_matrix(q, v)
                                        + literal_arm.damping()) @ v)
    x_dot, h = np.concatenate([v, acceleration]), 1e-4
    expected = (evaluate(literal_arm, x + h * x_dot, time + h, r, params).law_factor
                - evaluate(literal_arm, x - h * x_dot, time - h, r, params).law_factor) / (2 * h)
    e, e_dot = q - x_d[:3], v - x_d[3:]
    expected_terms = scaling_rate_terms(
        r, params.r0, params.rho1, params.rho2_bar,
        scaling_terms(evaluation.law_factor, expected, params.R0), e, e_dot,
        float(np.min(np.diag(literal_arm.damping()))), params.r_law)
    rates = controller.GetOutputPort("scaling_rates").Eval(context)
    assert rates[0] > 0
    np.testing.assert_allclose(rates, expected_terms, rtol=1e-3)
    r_dot = controller.EvalTimeDerivatives(context).CopyToVector()
    assert r_dot.tolist() == [pytest.approx(saturated_rate(r, params.r0, rates.sum(),
                                                           params.r_law), rel=1e-12)]


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"factor_rate": "directional", "sample_period": 0.01},
     "factor_rate 'directional' is for the continuous controller"),
    ({"factor_rate": "central"},
     "factor_rate must be one of filter, directional, stepwise; got 'central'"),
    ({"factor_rate": "directional", "directional_step": 0.0},
     "directional_step must be finite and > 0, got 0.0"),
])
def test_bad_factor_rate_settings_name_the_problem(literal_arm, kwargs, message):
    with pytest.raises(ValueError, match=message):
        SDDREController(literal_arm, parameters(), **kwargs)


def test_a_directional_closed_loop_initializes_r_alone_and_runs(literal_arm):
    """The Simulator's initialization sets r = r0 (no filter state), and the loop runs."""
    controller = SDDREController(literal_arm, parameters(), factor_rate="directional")
    controlled = build_controlled_plant(model_path("spherical_3dof.urdf"), literal_arm,
                                        controller, np.linspace(0, 4, 5),
                                        desired_state=np.zeros(6))
    simulator = Simulator(controlled.diagram)
    root = simulator.get_mutable_context()
    controlled.plant.SetPositions(controlled.plant.GetMyMutableContextFromRoot(root),
                                  [0.2, 0.4, -0.3])
    simulator.Initialize()
    state = controller.GetMyContextFromRoot(root).get_continuous_state_vector()
    assert state.CopyToVector().tolist() == [1.1]
    simulator.AdvanceTo(0.2)
    r = controller.GetOutputPort("scaling").Eval(controller.GetMyContextFromRoot(root))[0]
    assert r > 1.1  # the rho1 term acted on the directional G'


def test_the_diagram_compensates_the_controller_models_gravity(rng):
    """The wired gravity compensation (Drake's, on the model's Context) gives the
    GravityCompensation LeafSystem's g(q) of the controller's model, whose payload (set in
    its Context) differs from the URDF's."""
    path = model_path("spherical_3dof.urdf")
    model = ManipulatorModel.from_file(path, payload_mass=3.0)
    controlled = build_controlled_plant(path, model, PDController(PDParameters(
        np.eye(3), np.eye(3))), np.linspace(0, 4, 5), desired_state=np.zeros(6))
    context = controlled.diagram.CreateDefaultContext()
    compensation = controlled.diagram.GetSubsystemByName("gravity_compensation")
    reference = GravityCompensation(model)
    reference_context = reference.CreateDefaultContext()
    urdf_arm = ManipulatorModel.from_file(path)
    for _ in range(3):
        x = rng.uniform(-1.5, 1.5, 6)
        controlled.plant.SetPositionsAndVelocities(
            controlled.plant.GetMyMutableContextFromRoot(context), x)
        ours = compensation.get_output_port_generalized_force().Eval(
            compensation.GetMyContextFromRoot(context))
        reference.get_input_port_estimated_state().FixValue(reference_context, x)
        np.testing.assert_allclose(
            ours, reference.get_output_port_generalized_force().Eval(reference_context),
            rtol=1e-12, atol=1e-12)
        assert np.abs(ours - urdf_arm.gravity(x[:3])).max() > 1e-2


def test_only_a_sampled_controller_holds_samples(literal_arm):
    controller = SDDREController(literal_arm, parameters())
    with pytest.raises(RuntimeError, match="holds no samples"):
        controller.held(controller.CreateDefaultContext(), "scaling")
    sampled = SDDREController(literal_arm, parameters(), sample_period=1e-3)
    with pytest.raises(KeyError):
        sampled.held(sampled.CreateDefaultContext(), "torque")


def test_the_stepwise_filter_advances_z_by_the_exact_solution_over_each_step(literal_arm):
    """z_{k+1} = G_k + (z_k - G_k) e^(-h / tau_d), then G_{k+1} = G(x(t_{k+1})): the filter's
    exact solution over a step with G held, whatever the step."""
    tau_d = 5e-3
    controller = SDDREController(literal_arm, parameters(derivative_time_constant=tau_d),
                                 factor_rate="stepwise")
    context = controller.CreateDefaultContext()
    context.get_mutable_continuous_state_vector().SetAtIndex(0, 1.1)
    x = np.array([0.2, -0.4, 0.9, 0.3, 0.0, -0.1])
    controller.get_input_port(0).FixValue(context, x)
    controller.get_input_port(1).FixValue(context, np.zeros(6))
    z_k, G_k, t_k, t = np.arange(9.0), np.linspace(-1, 1, 9), 0.25, 0.2534
    groups = controller._stepwise
    context.get_mutable_discrete_state(groups["filter"]).SetFromVector(z_k)
    context.get_mutable_discrete_state(groups["factor"]).SetFromVector(G_k)
    context.get_mutable_discrete_state(groups["time"]).SetAtIndex(0, t_k)
    context.SetTime(t)
    controller._StepFilter(context, context.get_mutable_state())
    expected = G_k + (z_k - G_k) * np.exp(-(t - t_k) / tau_d)
    np.testing.assert_allclose(context.get_discrete_state(groups["filter"]).value(), expected,
                               rtol=1e-15)
    G_now = controller.GetEvaluation(context).law_factor.ravel()
    np.testing.assert_array_equal(context.get_discrete_state(groups["factor"]).value(), G_now)
    assert context.get_discrete_state(groups["time"]).GetAtIndex(0) == t
    # within the step: G' ~= (G - z_{k+1}) / tau_d
    _, _, factor_rate, _ = controller._dynamics.Eval(context)
    np.testing.assert_allclose(factor_rate.ravel(), (G_now - expected) / tau_d, rtol=1e-12)


def test_the_stepwise_filter_frees_the_step_from_the_filter_pole():
    """Off the continuous state, z's 5 ms pole no longer sets RK3's step: fewer evaluations
    for the same regulation, the final error close to the filter's."""
    records = {}
    for option in ("filter", "stepwise"):
        experiment = build_experiment(load_scenario("regulation", {"trials": 1,
                                                                   "factor_rate": option}))
        records[option], _ = experiment.runner.run_trial(
            np.zeros((3, experiment.runner.grid.size)))
    assert records["stepwise"].status == "ok"
    assert records["stepwise"].evaluations < 0.6 * records["filter"].evaluations
    assert records["stepwise"].final_ee_error_m == pytest.approx(
        records["filter"].final_ee_error_m, rel=0.03)


def test_a_sampled_controller_on_a_tick_clock_samples_every_h_by_default(literal_arm):
    """With a sample_tick and no instants set, the controller samples every h, its clock
    reading k h: the same control, sample for sample, as the regular sampled controller."""
    trajectory = PiecewisePolynomial.FirstOrderHold(
        [0.0, 1.0], np.array([[0.3, 0.5], [-0.2, 0.1], [0.4, 0.9], [0.2, 0.0],
                              [0.3, -0.1], [0.5, 0.5]]))
    controls = []
    for tick in (0.0, 2.0**-10):
        controller = SDDREController(literal_arm, parameters(), sample_period=2.0**-5,
                                     sample_tick=tick)
        builder = DiagramBuilder()
        builder.AddSystem(controller)
        source = builder.AddSystem(TrajectorySource(trajectory))
        target = builder.AddSystem(TrajectorySource(PiecewisePolynomial(np.zeros((6, 1)))))
        builder.Connect(source.get_output_port(), controller.get_input_port(0))
        builder.Connect(target.get_output_port(), controller.get_input_port(1))
        log = LogVectorOutput(controller.GetOutputPort("control"), builder,
                              publish_period=2.0**-6)
        simulator = Simulator(builder.Build())
        simulator.AdvanceTo(0.25)
        controls.append(log.FindLog(simulator.get_context()).data())
    np.testing.assert_array_equal(controls[1], controls[0])
    assert np.unique(controls[0][0]).size >= 8  # it did sample, 8 times in 0.25 s
