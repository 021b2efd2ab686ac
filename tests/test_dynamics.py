"""ManipulatorModel against independent computations: closed forms, autodiff, the plant."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.multibody.plant import MultibodyPlant

from drake_sdre.model import dynamics
from drake_sdre.model.dynamics import (
    SPHERICAL_ARM_LITERAL_TABLE,
    ManipulatorModel,
    ModelError,
    literal_spherical_arm_inertias,
    parse_model_file,
    vp_pendulum_inertia,
)
from drake_sdre.model.kinematics import SphericalArmGeometry
from drake_sdre.model.model_files import model_path

ARM_URDF = model_path("spherical_3dof.urdf")
PENDULUM_URDF = model_path("vp_pendulum.urdf")

# Central moments (Ixx, Iyy, Izz) about each CoM of the URDF's cylinders (radius 0.025 m).
URDF_MOMENTS = {
    "link1": (0.0603125, 0.0603125, 0.000625),
    "link2": (0.000625, 0.0419791666666667, 0.0419791666666667),
    "link3": (0.000625, 0.0269791666666667, 0.0269791666666667),
}
LITERAL_MOMENTS = {name: row[2] for name, row in SPHERICAL_ARM_LITERAL_TABLE.items()}


def closed_form_mass_matrix(q, moments, payload_mass, m=2.0, d1=0.6, a2=0.5, a3=0.4):
    """M(q) of the arm from its kinetic energy, written out by hand (see kinematics.py).

    Links 2 and 3 have angular velocity (q1' sin q, -q', q1' cos q) in their own frames
    (q = q2 or q2 + q3), CoMs at a2/2 and a3/2; the payload is a point mass at a3.
    """
    _, q2, q3 = q
    ac2, ac3 = a2 / 2, a3 / 2
    I1, I2, I3 = moments["link1"], moments["link2"], moments["link3"]
    s2, c2, s23, c23, c3 = np.sin(q2), np.cos(q2), np.sin(q2 + q3), np.cos(q2 + q3), np.cos(q3)
    M = np.zeros((3, 3))
    M[0, 0] = (I1[2] + I2[0] * s2**2 + I2[2] * c2**2 + m * (ac2 * c2) ** 2
               + I3[0] * s23**2 + I3[2] * c23**2 + m * (a2 * c2 + ac3 * c23) ** 2
               + payload_mass * (a2 * c2 + a3 * c23) ** 2)
    M[1, 1] = (I2[1] + m * ac2**2 + I3[1] + m * (a2**2 + ac3**2 + 2 * a2 * ac3 * c3)
               + payload_mass * (a2**2 + a3**2 + 2 * a2 * a3 * c3))
    M[1, 2] = M[2, 1] = (I3[1] + m * (ac3**2 + a2 * ac3 * c3)
                         + payload_mass * (a3**2 + a2 * a3 * c3))
    M[2, 2] = I3[1] + m * ac3**2 + payload_mass * a3**2
    return M


def random_states(rng, count=5, size=3):
    return [(rng.uniform(-np.pi, np.pi, size), rng.uniform(-3, 3, size)) for _ in range(count)]


def simulated_plant(urdf):
    """A second, independent plant from the same URDF (as the simulator would hold)."""
    plant = MultibodyPlant(time_step=0.0)
    parse_model_file(urdf, plant)
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def plant_state_derivative(plant, context, q, v, actuation):
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v)
    plant.get_actuation_input_port().FixValue(context, actuation)
    return plant.EvalTimeDerivatives(context).CopyToVector()


# --- mass matrix, inertias -------------------------------------------------------------

@pytest.mark.parametrize("payload_mass", [None, 0.0, 1.5])
def test_mass_matrix_matches_closed_form_with_urdf_inertias(payload_mass, rng):
    model = ManipulatorModel.from_file(ARM_URDF, payload_mass=payload_mass)
    expected_payload = 0.25 if payload_mass is None else payload_mass
    for q, _ in random_states(rng):
        np.testing.assert_allclose(model.mass_matrix(q),
                                   closed_form_mass_matrix(q, URDF_MOMENTS, expected_payload),
                                   rtol=1e-12, atol=1e-13)


def test_literal_table_reaches_bodies_and_mass_matrix(literal_arm, rng):
    for name, (mass, com, moments) in SPHERICAL_ARM_LITERAL_TABLE.items():
        body = literal_arm.plant.GetBodyByName(name)
        inertia = body.CalcSpatialInertiaInBodyFrame(literal_arm.context)
        assert inertia.get_mass() == mass
        np.testing.assert_allclose(inertia.get_com(), com, atol=1e-15)
        central = inertia.Shift(np.asarray(com)).CalcRotationalInertia().CopyToFullMatrix3()
        np.testing.assert_allclose(central, np.diag(moments), atol=1e-15)
        assert not inertia.IsPhysicallyValid()
    for q, _ in random_states(rng):
        np.testing.assert_allclose(literal_arm.mass_matrix(q),
                                   closed_form_mass_matrix(q, LITERAL_MOMENTS, 0.25),
                                   rtol=1e-12, atol=1e-13)


def test_literal_table_is_warned_once(monkeypatch, caplog):
    monkeypatch.setattr(dynamics, "_WARNED_NONPHYSICAL", set())
    with caplog.at_level(logging.WARNING, logger="drake_sdre.model.dynamics"):
        for _ in range(2):
            ManipulatorModel.from_file(ARM_URDF, inertia_overrides=literal_spherical_arm_inertias())
    warnings = [r for r in caplog.records if "non-physical" in r.getMessage()]
    assert len(warnings) == 1
    assert "link1, link2, link3" in warnings[0].getMessage()


def test_literal_table_in_a_urdf_is_refused_not_replaced(tmp_path):
    text = ARM_URDF.read_text().replace(
        'ixx="0.0603125" ixy="0" ixz="0" iyy="0.0603125" iyz="0" izz="0.000625"',
        'ixx="0.000625" ixy="0" ixz="0" iyy="0.000625" iyz="0" izz="0.06"')
    assert 'izz="0.06"' in text
    path = tmp_path / "literal.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match="triangle inequality"):
        ManipulatorModel.from_file(path)


def test_mass_matrix_is_symmetric_positive_definite(arm, literal_arm, rng):
    for model in (arm, literal_arm):
        for q, _ in random_states(rng):
            M = model.mass_matrix(q)
            np.testing.assert_array_equal(M, M.T)
            assert np.linalg.eigvalsh(M)[0] > 0


# --- Coriolis ----------------------------------------------------------------------------

def test_coriolis_times_velocity_is_the_bias_term(arm, rng):
    for q, v in random_states(rng):
        np.testing.assert_allclose(arm.coriolis_matrix(q, v) @ v, arm.bias(q, v),
                                   rtol=1e-12, atol=1e-12)


def test_bias_term_is_quadratic_in_velocity(arm, rng):
    """The premise of C = dc/dv / 2: no damping or other linear term inside c(q, v)."""
    for q, v in random_states(rng):
        np.testing.assert_allclose(arm.bias(q, 2.0 * v), 4.0 * arm.bias(q, v),
                                   rtol=1e-12, atol=1e-12)


def test_mass_matrix_derivative_minus_twice_coriolis_is_skew(arm, literal_arm, rng):
    step = 1e-6
    for model in (arm, literal_arm):
        for q, v in random_states(rng):
            M_dot = (model.mass_matrix(q + step * v) - model.mass_matrix(q - step * v)) / (2 * step)
            N = M_dot - 2.0 * model.coriolis_matrix(q, v)
            assert np.abs(N + N.T).max() <= 1e-7 * max(1.0, np.abs(N).max())


def test_coriolis_matches_autodiff(arm, rng):
    plant = arm.plant.ToAutoDiffXd()
    context = plant.CreateDefaultContext()
    for q, v in random_states(rng):
        plant.SetPositions(context, [AutoDiffXd(value, np.zeros(3)) for value in q])
        plant.SetVelocities(context, InitializeAutoDiff(v))
        jacobian = ExtractGradient(plant.CalcBiasTerm(context))
        np.testing.assert_allclose(arm.coriolis_matrix(q, v), 0.5 * jacobian,
                                   rtol=1e-12, atol=1e-12)


# --- gravity, damping, SDC ----------------------------------------------------------------

def test_gravity_compensation_holds_the_arm_still(arm, rng):
    plant, context = simulated_plant(ARM_URDF)
    for q, _ in random_states(rng):
        derivative = plant_state_derivative(plant, context, q, np.zeros(3), arm.gravity(q))
        np.testing.assert_allclose(derivative, 0.0, atol=1e-12)


def test_pendulum_gravity_and_mass_match_the_scenario_equation(pendulum):
    m, I_yy, r_c, g = 0.870, 9.354e-3, 0.29, 9.81
    for theta in (-0.6519, 0.0, 0.4, 2.0):
        np.testing.assert_allclose(pendulum.gravity([theta]), [m * g * r_c * np.sin(theta)],
                                   rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(pendulum.mass_matrix([theta]), [[m * r_c**2 + I_yy]],
                                   rtol=1e-12)
    np.testing.assert_array_equal(pendulum.damping(), [[0.25]])


def test_the_inverted_pendulum_has_the_upright_gravity_term():
    """vp_pendulum_inverted.urdf: -m g r_c sin(theta), the same M; r_c stays above."""
    inverted = ManipulatorModel.from_file(model_path("vp_pendulum_inverted.urdf"))
    m, I_yy, g = 0.870, 9.354e-3, 9.81
    for theta in (-0.6519, 0.0, 0.4, 2.0):
        np.testing.assert_allclose(inverted.gravity([theta]), [-m * g * 0.29 * np.sin(theta)],
                                   rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(inverted.mass_matrix([theta]), [[m * 0.29**2 + I_yy]],
                                   rtol=1e-12)
    moved = ManipulatorModel.from_file(model_path("vp_pendulum_inverted.urdf"),
                                       inertia_overrides=vp_pendulum_inertia(0.2, upright=True))
    np.testing.assert_allclose(moved.gravity([0.3]), [-m * g * 0.2 * np.sin(0.3)], rtol=1e-12)


def test_pendulum_com_distance_is_a_parameter():
    model = ManipulatorModel.from_file(PENDULUM_URDF, inertia_overrides=vp_pendulum_inertia(0.2))
    np.testing.assert_allclose(model.mass_matrix([0.3]), [[0.870 * 0.2**2 + 9.354e-3]],
                               rtol=1e-12)
    np.testing.assert_allclose(model.gravity([0.3]), [0.870 * 9.81 * 0.2 * np.sin(0.3)],
                               rtol=1e-12)
    with pytest.raises(ValueError, match="com_distance"):
        vp_pendulum_inertia(0.0)


def test_damping_is_read_from_the_urdf(arm):
    np.testing.assert_array_equal(arm.damping(), 0.025 * np.eye(3))


def test_damping_override_and_actuation_matrix():
    model = ManipulatorModel.from_file(ARM_URDF, damping=[0.1, 0.2, 0.3])
    np.testing.assert_array_equal(model.damping(), np.diag([0.1, 0.2, 0.3]))
    np.testing.assert_array_equal(ManipulatorModel.from_file(ARM_URDF, damping=0.5).damping(),
                                  0.5 * np.eye(3))
    np.testing.assert_array_equal(model.actuation_matrix, np.eye(3))
    with pytest.raises(ModelError, match="damping must be finite and >= 0"):
        ManipulatorModel.from_file(ARM_URDF, damping=[0.1, -0.2, 0.3])


def test_sdc_form_reproduces_the_plant_dynamics(arm, rng):
    """[E7]: with u + g(q) applied, A x + B u equals the simulated plant's [q'; q'']."""
    plant, context = simulated_plant(ARM_URDF)
    for q, v in random_states(rng):
        u = rng.uniform(-5, 5, 3)
        A, B = arm.sdc(q, v)
        expected = plant_state_derivative(plant, context, q, v, u + arm.gravity(q))
        np.testing.assert_allclose(A @ np.concatenate([q, v]) + B @ u, expected,
                                   rtol=1e-10, atol=1e-10)


def test_sdc_matrices_have_the_e7_structure(arm, rng):
    q, v = random_states(rng, 1)[0]
    A, B = arm.sdc(q, v)
    M_inv = np.linalg.inv(arm.mass_matrix(q))
    np.testing.assert_array_equal(A[:3, :3], 0.0)
    np.testing.assert_array_equal(A[:3, 3:], np.eye(3))
    np.testing.assert_array_equal(A[3:, :3], 0.0)
    np.testing.assert_array_equal(B[:3], 0.0)
    np.testing.assert_allclose(B[3:], M_inv, rtol=1e-12)


def test_end_effector_matches_closed_form_kinematics(arm, rng):
    geometry = SphericalArmGeometry()
    for q, _ in random_states(rng):
        np.testing.assert_allclose(arm.end_effector_position(q), geometry.forward(q), atol=1e-14)


# --- bad input --------------------------------------------------------------------------

def _write(tmp_path, text, name="model.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_missing_urdf(tmp_path):
    with pytest.raises(ModelError, match="model file not found"):
        ManipulatorModel.from_file(tmp_path / "absent.urdf")


def test_urdf_that_does_not_parse(tmp_path):
    path = _write(tmp_path, "<robot name='x'><link name='a'></robot>")
    with pytest.raises(ModelError, match="does not parse"):
        ManipulatorModel.from_file(path)


def test_floating_base(tmp_path, rng):
    """One floating root is welded where the world joint stood; two are refused, named."""
    text = ARM_URDF.read_text()
    start, end = text.index('<joint name="world_to_base"'), text.index("</joint>") + len("</joint>")
    path = _write(tmp_path, text[:start] + text[end:])
    welded = ManipulatorModel.from_file(path)
    assert welded.load_report.welded == "base" and welded.load_report.auto_welded
    reference = ManipulatorModel.from_file(ARM_URDF)
    for q, v in random_states(rng):
        np.testing.assert_allclose(welded.mass_matrix(q), reference.mass_matrix(q), rtol=1e-14)
        np.testing.assert_allclose(welded.bias(q, v), reference.bias(q, v), rtol=1e-14,
                                   atol=1e-14)
        np.testing.assert_allclose(welded.gravity(q), reference.gravity(q), rtol=1e-14)
    second_root = text[:start] + '<link name="loose"><inertial><mass value="1"/><inertia ' \
        'ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>' + text[end:]
    path = _write(tmp_path, second_root, "two_roots.urdf")
    with pytest.raises(ModelError, match=r"floating base \(bodies \['base', 'loose'\]\).*"
                                         r"model\.weld"):
        ManipulatorModel.from_file(path)


def test_unactuated_joint(tmp_path):
    text = ARM_URDF.read_text()
    start = text.index('<transmission name="joint2_transmission">')
    end = text.index("</transmission>", start) + len("</transmission>")
    path = _write(tmp_path, text[:start] + text[end:])
    with pytest.raises(ModelError, match=r"joint\(s\) \['joint2'\] have no actuator"):
        ManipulatorModel.from_file(path)


@pytest.mark.parametrize(("call", "message"), [
    (lambda m: m.mass_matrix(np.zeros(2)), "q must be a vector of 3 entries"),
    (lambda m: m.coriolis_matrix(np.zeros(3), np.zeros(4)), "v must be a vector of 3 entries"),
    (lambda m: m.gravity(np.zeros((3, 1))), "q must be a vector of 3 entries"),
    (lambda m: m.sdc(np.array([0.0, np.nan, 0.0]), np.zeros(3)), "q has a non-finite entry"),
    (lambda m: m.end_effector_position([0.0]), "q must be a vector of 3 entries"),
])
def test_wrong_size_or_non_finite_state(arm, call, message):
    with pytest.raises(ValueError, match=message):
        call(arm)


def test_bad_model_options():
    with pytest.raises(ModelError, match="payload_mass must be finite and >= 0"):
        ManipulatorModel.from_file(ARM_URDF, payload_mass=-0.1)
    with pytest.raises(ModelError, match="no payload body named 'tool'"):
        ManipulatorModel.from_file(ARM_URDF, payload_mass=0.1, payload_body="tool")
    with pytest.raises(ModelError, match="no body named 'hand'"):
        ManipulatorModel.from_file(ARM_URDF, end_effector="hand")
    with pytest.raises(ModelError, match="no body named 'link9'"):
        ManipulatorModel.from_file(ARM_URDF, inertia_overrides={
            "link9": literal_spherical_arm_inertias()["link1"]})


def test_an_unfinalized_plant_is_refused():
    plant = MultibodyPlant(time_step=0.0)
    parse_model_file(ARM_URDF, plant)
    with pytest.raises(ModelError, match="must be finalized"):
        ManipulatorModel(plant)


def world_plant(time_step: float) -> MultibodyPlant:
    """The arm on a table beside a free box (arm_on_table.dmd.yaml), finalized."""
    plant = MultibodyPlant(time_step=time_step)
    parse_model_file("package://drake_sdre/arm_on_table.dmd.yaml", plant)
    plant.Finalize()
    return plant


def assert_same_dynamics(model, reference, rng):
    np.testing.assert_array_equal(model.damping(), reference.damping())
    np.testing.assert_array_equal(model.actuation_matrix, reference.actuation_matrix)
    for _ in range(4):
        q, v = rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3)
        np.testing.assert_allclose(model.mass_matrix(q), reference.mass_matrix(q),
                                   rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(model.coriolis_matrix(q, v), reference.coriolis_matrix(q, v),
                                   rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(model.gravity(q), reference.gravity(q), rtol=1e-14,
                                   atol=1e-14)
        np.testing.assert_allclose(model.end_effector_position(q),
                                   reference.end_effector_position(q), rtol=0, atol=1e-15)
        for left, right in zip(model.sdc(q, v), reference.sdc(q, v), strict=True):
            np.testing.assert_allclose(left, right, rtol=1e-12, atol=1e-13)


def test_a_discrete_plant_has_the_continuous_dynamics(arm, rng):
    discrete = MultibodyPlant(time_step=1e-3)
    parse_model_file(ARM_URDF, discrete)
    discrete.Finalize()
    assert_same_dynamics(ManipulatorModel(discrete), arm, rng)


@pytest.mark.parametrize("time_step", [0.0, 1e-3])
def test_the_arm_instance_of_a_world_is_the_arm_alone(arm, rng, time_step):
    plant = world_plant(time_step)
    assert plant.num_velocities() == 3 + 6  # the arm and the free box
    model = ManipulatorModel(plant, model_instance=plant.GetModelInstanceByName("spherical_3dof"))
    assert model.num_coordinates == 3
    assert_same_dynamics(model, arm, rng)
    assert model.end_effector_frame.body().name() == "payload"
    by_name = ManipulatorModel.from_file("arm_on_table.dmd.yaml", robot="spherical_3dof")
    assert_same_dynamics(by_name, arm, rng)


def test_a_world_without_a_robot_named_or_with_a_free_one_is_refused():
    with pytest.raises(ModelError, match=r"floating base .*box"):
        ManipulatorModel.from_file("arm_on_table.dmd.yaml")
    with pytest.raises(ModelError, match=r"no model instance named 'iiwa'.*'spherical_3dof'"):
        ManipulatorModel.from_file("arm_on_table.dmd.yaml", robot="iiwa")
    with pytest.raises(ModelError, match="floating base"):
        ManipulatorModel.from_file("arm_on_table.dmd.yaml", robot="box")


def test_unchecked_sdc_terms_are_the_checked_ones(arm, rng):
    q, v = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
    checked, unchecked = arm.sdc_terms(q, v), arm.sdc_terms_unchecked(q, v)
    for name in ("mass", "mass_inverse", "A", "B"):
        np.testing.assert_array_equal(getattr(unchecked, name), getattr(checked, name))
    np.testing.assert_allclose(checked.mass_inverse @ checked.mass, np.eye(3), atol=1e-12)
    np.testing.assert_array_equal(arm.gravity_unchecked(q), arm.gravity(q))


def test_end_effector_positions_are_the_pointwise_ones(arm, rng):
    """The batch forward kinematics (repeated columns reused) equals the one-point call."""
    columns = rng.uniform(-2, 2, (3, 5))
    positions = np.concatenate([columns, columns[:, -1:], columns[:, -1:]], axis=1)
    batch = arm.end_effector_positions(positions)
    for k in range(positions.shape[1]):
        np.testing.assert_array_equal(batch[:, k], arm.end_effector_position(positions[:, k]))
    with pytest.raises(ValueError, match="3 x K"):
        arm.end_effector_positions(np.zeros((2, 4)))
