"""The controller's model of real arms against an independent dynamics library.

Pinocchio (the ``pin`` package) builds its own model from the same URDF; its ``crba``,
``computeCoriolisMatrix`` (Christoffel-consistent) and ``computeGeneralizedGravity`` give
M(q), C(q, v) and g(q). The Panda's fingers are locked in both: by drake-sdre's loader and
by pinocchio's ``buildReducedModel``. Then the SDC pair of [E7] reproduces the simulated
plant's own forward dynamics: x' = A(x) x + B(x) (u - g(q)).
"""

from __future__ import annotations

import numpy as np
import pytest
from example_arms import example_arm_source
from pydrake.multibody.plant import MultibodyPlant

from drake_sdre.model.dynamics import ManipulatorModel
from drake_sdre.model.model_loading import load_model

pin = pytest.importorskip("pinocchio")

STATES = 20
RTOL = 1e-10


def pinocchio_model(source, locked: dict[str, float]):
    """Pinocchio's model of the URDF (fixed base), ``locked`` joints held."""
    model = pin.buildModelFromUrdf(str(source.path()))
    if locked:
        reference = pin.neutral(model)
        for name, position in locked.items():
            joint = model.joints[model.getJointId(name)]
            reference[joint.idx_q] = position
        model = pin.buildReducedModel(model, [model.getJointId(name) for name in locked],
                                      reference)
    return model


def random_state(rng, ours: ManipulatorModel):
    lower, upper = ours.position_limits()
    lower, upper = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
    return rng.uniform(lower, upper), rng.uniform(-2.0, 2.0, ours.num_coordinates)


def relative_error(mine: np.ndarray, theirs: np.ndarray) -> float:
    return float(np.max(np.abs(mine - theirs)) / max(1.0, np.max(np.abs(theirs))))


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_mass_coriolis_and_gravity_equal_pinocchios(name, rng):
    source = example_arm_source(name)
    ours = ManipulatorModel.from_file(source)
    theirs = pinocchio_model(source, dict(ours.load_report.locked))
    data = theirs.createData()
    names = [theirs.names[index] for index in range(1, theirs.njoints)]
    assert theirs.nq == theirs.nv == ours.num_coordinates
    # Pinocchio orders its coordinates depth first; map them onto ours by joint name.
    order = [names.index(joint) for joint in ours.joint_names()]
    for _ in range(STATES):
        q, v = random_state(rng, ours)
        q_pin, v_pin = np.empty_like(q), np.empty_like(v)
        q_pin[order], v_pin[order] = q, v
        mass = pin.crba(theirs, data, q_pin)
        mass = np.triu(mass) + np.triu(mass, 1).T
        coriolis = pin.computeCoriolisMatrix(theirs, data, q_pin, v_pin)
        gravity = pin.computeGeneralizedGravity(theirs, data, q_pin)
        pick = np.ix_(order, order)
        assert relative_error(ours.mass_matrix(q), mass[pick]) < RTOL
        assert relative_error(ours.coriolis_matrix(q, v), coriolis[pick]) < RTOL
        assert relative_error(ours.gravity(q), gravity[order]) < RTOL


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_the_sdc_pair_reproduces_the_plants_forward_dynamics(name, rng):
    source = example_arm_source(name)
    ours = ManipulatorModel.from_file(source)
    plant = MultibodyPlant(time_step=0.0)
    load_model(source, plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    size = ours.num_coordinates
    for _ in range(5):
        q, v = random_state(rng, ours)
        u = rng.uniform(-5.0, 5.0, size)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        plant.get_actuation_input_port().FixValue(context, ours.actuation_matrix.T @ u)
        derivative = plant.EvalTimeDerivatives(context).CopyToVector()
        A, B = ours.sdc(q, v)
        predicted = A @ np.concatenate([q, v]) + B @ (u - ours.gravity(q))
        np.testing.assert_allclose(predicted, derivative, rtol=1e-9, atol=1e-9)
