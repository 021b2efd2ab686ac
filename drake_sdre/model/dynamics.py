"""Dynamics terms of a fully actuated mechanical system, from a MultibodyPlant.

The plant model is [E6]:  M(q) q'' + C(q, q') q' + g(q) + D_f q' = u,  and its
state-dependent coefficient form with gravity left out is [E7]:

    A(x) = [[0, I], [0, -M^-1 (C + D_f)]],   B(x) = [[0], [M^-1]].

C is the Christoffel Coriolis matrix. Drake's bias term c(q, v) = C(q, v) v is quadratic
in v with symmetric Christoffel symbols, so C = (1/2) dc/dv exactly, and a central
difference with unit steps is exact for a quadratic: C[:, j] = (c(v + e_j) - c(v - e_j)) / 4.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, ModelInstanceIndex, SpatialInertia, UnitInertia

from drake_sdre.core import _lapack, _validation
from drake_sdre.core.errors import ModelError
from drake_sdre.model.kinematic_tree import KinematicTree, UnsupportedTreeError, kinematic_tree
from drake_sdre.model.model_loading import (
    Actuation,
    LoadReport,
    ModelSource,
    as_model_source,
    load_model,
)

__all__ = [
    "SPHERICAL_ARM_LITERAL_TABLE",
    "VP_PENDULUM_DEFAULT_COM_DISTANCE",
    "VP_PENDULUM_INERTIA_YY",
    "VP_PENDULUM_MASS",
    "ManipulatorModel",
    "ModelError",
    "SdcTerms",
    "instance_scope",
    "literal_spherical_arm_inertias",
    "parse_model_file",
    "robot_instance",
    "robot_joints",
    "vp_pendulum_inertia",
]

_LOGGER = logging.getLogger(__name__)
_WARNED_NONPHYSICAL: set[tuple[str, ...]] = set()


@dataclasses.dataclass(frozen=True)
class SdcTerms:
    """M(q), its inverse and the SDC pair (A, B) of [E7] at one state."""

    mass: np.ndarray
    mass_inverse: np.ndarray
    A: np.ndarray
    B: np.ndarray


def parse_model_file(source: str | Path | ModelSource, plant: MultibodyPlant) -> list:
    """Adds a model file (URDF, SDFormat, MJCF or model directives) to ``plant`` through
    ``drake_sdre.model.model_loading.load_model``: lenient parsing by default, the packages
    mapped, the inertias checked, welds, actuators and locked joints applied.

    Args:
        source: a ModelSource, or a model file (path, ``package://`` URL or a shipped
            model's name) loaded with the default options.
        plant: an unfinalized MultibodyPlant.

    Returns:
        The model instances added.

    Raises:
        ModelError: the file is missing or does not parse, or an option does not apply.
    """
    return load_model(as_model_source(source), plant).instances


def _check_fully_actuated(plant: MultibodyPlant, source: str,
                          instance: ModelInstanceIndex | None,
                          velocities: np.ndarray) -> np.ndarray:
    """Checks every degree of freedom (of ``instance``, or of the plant) has its own
    actuator; returns the actuation matrix (its velocities x its actuators)."""
    scope = instance_scope(instance)
    floating = sorted(plant.get_body(index).name() for index in plant.GetFloatingBaseBodies()
                      if instance is None or plant.get_body(index).model_instance() == instance)
    if floating:
        raise ModelError(
            f"{source} has a floating base (bodies {floating}); weld its root link to the "
            "world with model.weld (ModelSource.weld)"
        )
    if plant.num_positions(*scope) != plant.num_velocities(*scope):
        raise ModelError(
            f"{source} has joints with more positions than velocities (e.g. ball or "
            "quaternion joints); only revolute and prismatic joints are supported"
        )
    if plant.num_velocities(*scope) == 0:
        raise ModelError(f"{source} has no degrees of freedom")
    actuators = plant.GetJointActuatorIndices(*scope)
    actuated = {plant.get_joint_actuator(index).joint().index() for index in actuators}
    unactuated = [plant.get_joint(index).name() for index in plant.GetJointIndices(*scope)
                  if plant.get_joint(index).num_velocities() > 0 and index not in actuated]
    if unactuated:
        raise ModelError(
            f"{source}: joint(s) {unactuated} have no actuator; every joint must be "
            "actuated: set model.actuate: all, or hold them with model.locked_joints"
        )
    inputs = [plant.get_joint_actuator(index).input_start() for index in actuators]
    actuation = plant.MakeActuationMatrix()[np.ix_(velocities, inputs)]
    is_permutation = (actuation.shape[0] == actuation.shape[1]
                      and np.array_equal(np.sort(actuation, axis=None),
                                         np.sort(np.eye(actuation.shape[0]), axis=None))
                      and np.all(actuation.sum(axis=0) == 1)
                      and np.all(actuation.sum(axis=1) == 1))
    if not is_permutation:
        raise ModelError(f"{source}: each joint must have exactly one actuator")
    return actuation


def _apply_inertias(plant: MultibodyPlant, context, overrides: Mapping[str, SpatialInertia],
                    source: str, instance: ModelInstanceIndex | None = None) -> None:
    scope = instance_scope(instance)
    nonphysical = []
    for body_name, inertia in overrides.items():
        if not plant.HasBodyNamed(body_name, *scope):
            raise ModelError(f"{source} has no body named {body_name!r} (inertia override)")
        plant.GetBodyByName(body_name, *scope).SetSpatialInertiaInBodyFrame(context, inertia)
        if not inertia.IsPhysicallyValid():
            nonphysical.append(body_name)
    key = tuple(sorted(nonphysical))
    if nonphysical and key not in _WARNED_NONPHYSICAL:
        _WARNED_NONPHYSICAL.add(key)
        _LOGGER.warning(
            "applying non-physical spatial inertias to %s in the Context, validity check "
            "skipped (the source's literal table)", ", ".join(key))


class ManipulatorModel:
    """M, C, g, D_f, the SDC pair and forward kinematics of a fully actuated plant.

    The model owns its MultibodyPlant (continuous, finalized) and one scratch Context;
    it is the controller's model of docs/method.md §1 and is never the simulated plant.
    Generalized coordinates are in the plant's order; the actuation matrix maps them to
    actuators (a permutation, checked).
    """

    def __init__(self, plant: MultibodyPlant, *, end_effector: str | None = None,
                 inertia_overrides: Mapping[str, SpatialInertia] | None = None,
                 payload_body: str = "payload", payload_mass: float | None = None,
                 damping=None, source: str = "plant",
                 model_instance: ModelInstanceIndex | None = None):
        """Wraps a finalized plant, continuous or discrete (M, the bias term and g are the
        same functions on both).

        Args:
            plant: a finalized MultibodyPlant, every joint (of ``model_instance``) actuated.
            end_effector: name of the body whose origin is the end effector; by default
                the last body added (the tip link of a URDF that lists it last).
            inertia_overrides: body name -> SpatialInertia about the body origin, in the
                body frame, set in the Context (validity check skipped; warned once).
            payload_body: the body whose mass ``payload_mass`` sets.
            payload_mass: the payload's mass in kg (None keeps the model's).
            damping: D_f of this model: a scalar for every joint or one value per joint
                (N m s/rad); None keeps the URDF's.
            source: how to name the model in error messages.
            model_instance: the robot within a larger plant (its coordinates are the
                model's; the other models' stay at their default state in the model's
                Context), or None for the whole plant.

        Raises:
            ModelError: a floating base, an unactuated joint, an unknown body name, a
                negative payload mass.
        """
        if not plant.is_finalized():
            raise ModelError(f"{source}: the plant must be finalized")
        self._instance = model_instance
        self._scope = instance_scope(model_instance)
        self._velocity_indices = _velocity_indices(plant, model_instance)
        # The selection of the instance's rows and columns; None for the whole plant.
        self._subset = (None if model_instance is None
                        else np.ix_(self._velocity_indices, self._velocity_indices))
        self._actuation = _check_fully_actuated(plant, source, model_instance,
                                                self._velocity_indices)
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._size = self._velocity_indices.size
        self._source = source
        _apply_inertias(plant, self._context, inertia_overrides or {}, source, model_instance)
        scope = self._scope
        if payload_mass is not None:
            if not plant.HasBodyNamed(payload_body, *scope):
                raise ModelError(f"{source} has no payload body named {payload_body!r}")
            if not np.isfinite(payload_mass) or payload_mass < 0:
                raise ModelError(f"payload_mass must be finite and >= 0, got {payload_mass}")
            plant.GetBodyByName(payload_body, *scope).SetMass(self._context, float(payload_mass))
        if end_effector is None:
            bodies = (range(plant.num_bodies()) if model_instance is None
                      else plant.GetBodyIndices(model_instance))
            body = plant.get_body(BodyIndex(int(bodies[-1])))
        else:
            if not plant.HasBodyNamed(end_effector, *scope):
                raise ModelError(f"{source} has no body named {end_effector!r} (end effector)")
            body = plant.GetBodyByName(end_effector, *scope)
        self._end_effector = body.body_frame()
        self._damping = np.zeros(self._size)
        for joint, start in robot_joints(plant, model_instance):
            self._damping[start:start + joint.num_velocities()] = joint.default_damping_vector()
        if damping is not None:
            values = np.broadcast_to(np.asarray(damping, dtype=float), (self._size,)).copy() \
                if np.ndim(damping) == 0 else _validation.as_vector("damping", damping, self._size)
            if not (np.all(np.isfinite(values)) and np.all(values >= 0)):
                raise ModelError(f"damping must be finite and >= 0, got {values}")
            self._damping = values
        self._damping_matrix = np.diag(self._damping)
        self._damping_matrix.setflags(write=False)
        self._identity = np.eye(self._size)
        self._steps = np.concatenate([self._identity, -self._identity])  # rows +-e_j
        self._tree: KinematicTree | bool | None = False  # read by compiled_tree
        self.load_report: LoadReport | None = None  # set by from_file

    @classmethod
    def from_file(cls, path: str | Path | ModelSource, payload_mass: float | None = None, *,
                  end_effector: str | None = None,
                  inertia_overrides: Mapping[str, SpatialInertia] | None = None,
                  payload_body: str = "payload", damping=None,
                  robot: str | None = None, packages: Mapping[str, str | Path] | None = None,
                  weld: str | None = None, actuate: Actuation | str | None = None,
                  locked_joints: Mapping[str, float] | None = None,
                  strict: bool | None = None) -> ManipulatorModel:
        """Loads a model file (URDF, SDFormat, MJCF or model directives) into a new
        continuous plant with no SceneGraph (the controller's model needs no geometry) and
        wraps it (or its ``robot`` instance).

        Args:
            path: the model file (a path, a ``package://`` URL or a shipped model's name),
                or a ModelSource that carries the loading options below.
            payload_mass: the payload's mass in kg (None keeps the file's).
            end_effector: body whose origin is the end effector (default: last body).
            inertia_overrides: body name -> SpatialInertia set in the Context.
            payload_body: the body whose mass ``payload_mass`` sets.
            damping: D_f override (scalar or per joint); None keeps the file's.
            robot: the name of the robot's model instance, for a file that holds several
                models (a world); None for a file that holds the robot alone.
            packages, weld, actuate, locked_joints, strict: the loading options of
                ``drake_sdre.model.model_loading.ModelSource`` (with a file ``path`` only).

        Returns:
            The ManipulatorModel; its ``load_report`` says what the loader did.

        Raises:
            ModelError: the file is missing or does not parse, or the model is unusable.
        """
        source = as_model_source(path, packages=packages, weld=weld, actuate=actuate,
                                 locked_joints=locked_joints, strict=strict)
        plant = MultibodyPlant(time_step=0.0)
        report = load_model(source, plant)
        plant.Finalize()
        model = cls(plant, end_effector=end_effector, inertia_overrides=inertia_overrides,
                    payload_body=payload_body, payload_mass=payload_mass, damping=damping,
                    source=f"model file {source.file}",
                    model_instance=None if robot is None else robot_instance(plant, robot))
        model.load_report = report
        return model

    @property
    def plant(self) -> MultibodyPlant:
        """The model's MultibodyPlant."""
        return self._plant

    @property
    def context(self):
        """The model's Context (holds the inertia and payload settings). The compiled
        path reads its parameters once (``compiled_tree``); change them through a new
        model."""
        return self._context

    def compiled_tree(self) -> KinematicTree | None:
        """The robot's kinematic tree for drake_sdre.model.tree_kernels (the compiled path's M
        and C), read from the model's Context at the first call and checked against the
        plant's M and C at four seeded states (to 1e-10, normwise); None where the kernels
        do not model the plant or disagree with it (the reason is logged): the plant's
        calls then serve. Loads numba."""
        if self._tree is False:
            self._tree = self._checked_tree()
        return self._tree

    def _checked_tree(self) -> KinematicTree | None:
        try:
            tree = kinematic_tree(self._plant, self._context, self._velocity_indices)
        except UnsupportedTreeError as error:
            _LOGGER.info("%s: the plant's M and C serve the compiled path (%s)",
                         self._source, error)
            return None
        return tree if self.tree_agrees_with_plant(tree) else None

    def tree_agrees_with_plant(self, tree: KinematicTree) -> bool:
        """Whether drake_sdre.model.tree_kernels' M and C of ``tree`` equal the plant's at four
        seeded states, to 1e-10 of ||M|| and of ||M|| ||v|| (C's scale, which holds where C
        vanishes); a disagreement is logged. Loads numba."""
        from drake_sdre.model import tree_kernels

        rng = np.random.default_rng(0)
        for _ in range(4):
            q, v = rng.uniform(-np.pi, np.pi, self._size), rng.uniform(-2, 2, self._size)
            mass, coriolis = self.mass_and_coriolis_unchecked(q, v)
            scales = (np.linalg.norm(mass), np.linalg.norm(mass) * np.linalg.norm(v))
            for name, value, reference, scale in zip(
                    "MC", tree_kernels.mass_and_coriolis(q, v, tree), (mass, coriolis), scales,
                    strict=True):
                error = np.linalg.norm(value - reference) / scale
                if not error <= 1e-10:
                    _LOGGER.warning("%s: the tree kernels' %s is %.1e off the plant's; the "
                                    "plant's M and C serve the compiled path", self._source,
                                    name, error)
                    return False
        return True

    @property
    def num_coordinates(self) -> int:
        """N, the number of generalized coordinates (= velocities = actuators)."""
        return self._size

    @property
    def actuation_matrix(self) -> np.ndarray:
        """B_act with tau = B_act u (a permutation matrix)."""
        return self._actuation.copy()

    @property
    def end_effector_frame(self):
        """The frame whose origin is the end effector."""
        return self._end_effector

    @property
    def model_instance(self) -> ModelInstanceIndex | None:
        """The robot's model instance within its plant, or None for the whole plant."""
        return self._instance

    def joint_names(self) -> list[str]:
        """The name of the joint of each generalized coordinate, in the model's order."""
        return [joint.name() for joint, _ in robot_joints(self._plant, self._instance)]

    def joint_kinds(self) -> list[str]:
        """Each coordinate's joint type ("revolute", "prismatic", ...)."""
        return [joint.type_name() for joint, _ in robot_joints(self._plant, self._instance)]

    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint position limits (rad or m; -inf/inf where there are none)."""
        joints = robot_joints(self._plant, self._instance)
        return (np.concatenate([joint.position_lower_limits() for joint, _ in joints]),
                np.concatenate([joint.position_upper_limits() for joint, _ in joints]))

    def effort_limits(self) -> np.ndarray:
        """Each coordinate's actuator effort limit (N m or N; inf where there is none)."""
        scope = self._scope
        limits = [self._plant.get_joint_actuator(index).effort_limit()
                  for index in self._plant.GetJointActuatorIndices(*scope)]
        return self._actuation @ np.asarray(limits, dtype=float)

    def default_positions(self) -> np.ndarray:
        """The model's default pose q (the description's, zero for most joints)."""
        return self._plant.GetDefaultPositions(*self._scope).copy()

    def _write_positions(self, q: np.ndarray) -> None:
        self._plant.SetPositions(self._context, *self._scope, q)

    def _write_velocities(self, v: np.ndarray) -> None:
        self._plant.SetVelocities(self._context, *self._scope, v)

    def _vector(self, full: np.ndarray) -> np.ndarray:
        """The model's entries of a vector over the plant's velocities."""
        return full if self._subset is None else full[self._velocity_indices]

    def _matrix(self, full: np.ndarray) -> np.ndarray:
        """The model's block of a matrix over the plant's velocities."""
        return full if self._subset is None else full[self._subset]

    def _set_positions(self, q) -> None:
        self._write_positions(_validation.as_vector("q", q, self._size))

    def _set_state(self, q, v) -> None:
        self._set_positions(q)
        self._write_velocities(_validation.as_vector("v", v, self._size))

    def mass_matrix(self, q) -> np.ndarray:
        """Returns M(q), N x N symmetric positive definite [E6]."""
        self._set_positions(q)
        return self._matrix(self._plant.CalcMassMatrix(self._context))

    def bias(self, q, v) -> np.ndarray:
        """Returns c(q, v) = C(q, v) v (Coriolis, centripetal; no gravity or damping)."""
        self._set_state(q, v)
        return self._vector(self._plant.CalcBiasTerm(self._context))

    def coriolis_matrix(self, q, v) -> np.ndarray:
        """Returns the Christoffel Coriolis matrix C(q, v), so that M' - 2C is skew [E6].

        Exact: C[:, j] = (c(v + e_j) - c(v - e_j)) / 4 for the quadratic c(v).
        """
        self._set_positions(q)
        return self._coriolis(_validation.as_vector("v", v, self._size))

    def _coriolis(self, v: np.ndarray) -> np.ndarray:
        """C at the q already in the model's context and ``v`` (the context's velocities
        are left changed): 2N bias terms, Drake's cheapest exact route to C."""
        context, scope, vector = self._context, self._scope, self._vector
        set_velocities, bias = self._plant.SetVelocities, self._plant.CalcBiasTerm
        columns = np.array([vector((set_velocities(context, *scope, velocity), bias(context))[1])
                            for velocity in v + self._steps]).T
        return 0.25 * (columns[:, : self._size] - columns[:, self._size:])

    def gravity(self, q) -> np.ndarray:
        """Returns g(q) of [E6], the torque that gravity compensation applies (u = g)."""
        return self.gravity_unchecked(_validation.as_vector("q", q, self._size))

    def gravity_unchecked(self, q: np.ndarray) -> np.ndarray:
        """``gravity`` for a q already checked (N floats): GravityCompensation's input."""
        self._write_positions(q)
        return -self._vector(self._plant.CalcGravityGeneralizedForces(self._context))

    def damping(self) -> np.ndarray:
        """Returns D_f, the N x N diagonal viscous friction from the URDF's damping."""
        return np.diag(self._damping)

    @property
    def damping_matrix(self) -> np.ndarray:
        """D_f, read-only (the hot path's; ``damping()`` returns a copy)."""
        return self._damping_matrix

    def sdc(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """Returns the SDC pair (A, B) of [E7] at x = [q; v], gravity left out.

        Returns:
            A (2N x 2N) and B (2N x N).
        """
        terms = self.sdc_terms(q, v)
        return terms.A, terms.B

    def sdc_terms(self, q, v) -> SdcTerms:
        """Returns M(q), M(q)^-1 and the SDC pair of [E7], each computed once."""
        return self.sdc_terms_unchecked(_validation.as_vector("q", q, self._size),
                                        _validation.as_vector("v", v, self._size))

    def mass_and_coriolis_unchecked(self, q: np.ndarray,
                                    v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M(q), C(q, v)) for q, v already checked (N finite floats each): the
        controller's hot path, which checks its state once per evaluation."""
        self._write_positions(q)
        return self._matrix(self._plant.CalcMassMatrix(self._context)), self._coriolis(v)

    def sdc_terms_unchecked(self, q: np.ndarray, v: np.ndarray) -> SdcTerms:
        """``sdc_terms`` for q, v already checked (N finite floats each)."""
        size = self._size
        mass, coriolis = self.mass_and_coriolis_unchecked(q, v)
        mass_inverse = _lapack.inverse(mass)
        mass_inverse = 0.5 * (mass_inverse + mass_inverse.T)
        A = np.zeros((2 * size, 2 * size))
        A[:size, size:] = self._identity
        A[size:, size:] = -mass_inverse @ (coriolis + self._damping_matrix)
        B = np.zeros((2 * size, size))
        B[size:, :] = mass_inverse
        return SdcTerms(mass, mass_inverse, A, B)

    def end_effector_position(self, q) -> np.ndarray:
        """Returns the end effector's position in the world frame (m)."""
        self._set_positions(q)
        return self._end_effector_at_context()

    def _end_effector_at_context(self) -> np.ndarray:
        """The end effector's world position at the q in the model's context."""
        return self._plant.CalcRelativeTransform(
            self._context, self._plant.world_frame(), self._end_effector).translation().copy()

    def end_effector_positions(self, positions: np.ndarray) -> np.ndarray:
        """The end effector's world positions (3 x K, m) at the columns of ``positions``
        (N x K); a column equal to the one before it is not recomputed (a regulation's
        constant target)."""
        positions = np.asarray(positions, dtype=float)
        if positions.ndim != 2 or positions.shape[0] != self._size:
            raise ValueError(f"positions must be {self._size} x K, got {positions.shape}")
        result = np.empty((3, positions.shape[1]))
        for k in range(positions.shape[1]):
            if k > 0 and np.array_equal(positions[:, k], positions[:, k - 1]):
                result[:, k] = result[:, k - 1]
                continue
            self._write_positions(positions[:, k])
            result[:, k] = self._end_effector_at_context()
        return result

    def summary(self, q=None) -> str:
        """Returns a text summary: bodies with masses; joints with their type, position and
        effort limits and damping; what the loader did and what Drake ignored; M(q).

        Args:
            q: the pose for M(q) (default: zeros, the home pose).
        """
        q = np.zeros(self._size) if q is None else q
        robot = "" if self._instance is None else (
            f", robot {self._plant.GetModelInstanceName(self._instance)!r}")
        lines = [f"model: {self._source}{robot}", "bodies (mass, kg):"]
        bodies = (range(1, self._plant.num_bodies()) if self._instance is None
                  else self._plant.GetBodyIndices(self._instance))
        for index in bodies:
            body = self._plant.get_body(BodyIndex(int(index)))
            lines.append(f"  {body.name():<12} {body.get_mass(self._context):.4f}")
        lines.append("joints (type, position limits, effort limit, damping N m s/rad):")
        lower, upper = self.position_limits()
        rows = zip(self.joint_names(), self.joint_kinds(), lower, upper, self.effort_limits(),
                   self._damping, strict=True)
        for name, kind, low, high, effort, damping in rows:
            lines.append(f"  {name:<12} {kind:<9} [{low:.4g}, {high:.4g}] {effort:.4g} "
                         f"{damping:.4f}")
        actuators = [self._plant.get_joint_actuator(index).name()
                     for index in self._plant.GetJointActuatorIndices(*self._scope)]
        lines.append(f"actuators: {', '.join(actuators)}")
        if self.load_report is not None:
            lines.extend(f"loader: {line}" for line in self.load_report.actions())
            ignored = self.load_report.ignored_summary()
            lines.append(f"parser: {ignored}" if ignored else "parser: nothing ignored")
        with np.printoptions(precision=6, suppress=True):
            lines.append(f"M(q) at q = {np.asarray(q)}:")
            lines.extend("  " + row for row in str(self.mass_matrix(q)).splitlines())
            lines.append(f"end effector ({self._end_effector.body().name()}) at "
                         f"{self.end_effector_position(q)} m")
        return "\n".join(lines)


def instance_scope(instance: ModelInstanceIndex | None) -> tuple:
    """The trailing arguments of MultibodyPlant's per-instance overloads: ``(instance,)``,
    or ``()`` for the whole plant (``plant.GetJointIndices(*instance_scope(i))``)."""
    return () if instance is None else (instance,)


def robot_joints(plant: MultibodyPlant, instance: ModelInstanceIndex | None) -> list:
    """(joint, start) for every moving joint of ``instance`` (or of the plant), ``start``
    the place of the joint's first velocity in the robot's own velocity vector."""
    joints = sorted((plant.get_joint(index)
                     for index in plant.GetJointIndices(*instance_scope(instance))
                     if plant.get_joint(index).num_velocities() > 0),
                    key=lambda joint: joint.velocity_start())
    starts = np.cumsum([0] + [joint.num_velocities() for joint in joints[:-1]])
    return list(zip(joints, starts.tolist(), strict=True))


def robot_instance(plant: MultibodyPlant, robot: str) -> ModelInstanceIndex:
    """The model instance named ``robot`` in ``plant``.

    Raises:
        ModelError: no such instance; the message lists the plant's.
    """
    if not plant.HasModelInstanceNamed(robot):
        names = [plant.GetModelInstanceName(ModelInstanceIndex(index))
                 for index in range(2, plant.num_model_instances())]
        raise ModelError(f"no model instance named {robot!r}; the file holds {names}")
    return plant.GetModelInstanceByName(robot)


def _velocity_indices(plant: MultibodyPlant,
                      instance: ModelInstanceIndex | None) -> np.ndarray:
    """The indices of ``instance``'s velocities among the plant's (all of them for None)."""
    if instance is None:
        return np.arange(plant.num_velocities())
    marker = np.zeros(plant.num_velocities())
    plant.SetVelocitiesInArray(instance, np.ones(plant.num_velocities(instance)), marker)
    return np.flatnonzero(marker)


def _spatial_inertia(mass: float, center_of_mass, central_moments) -> SpatialInertia:
    """SpatialInertia about the body origin from mass, CoM and central principal moments."""
    center_of_mass = np.asarray(center_of_mass, dtype=float)
    unit_central = UnitInertia(*(np.asarray(central_moments, dtype=float) / mass))
    return SpatialInertia(mass, center_of_mass,
                          unit_central.ShiftFromCenterOfMass(-center_of_mass),
                          skip_validity_check=True)


# The source's inertia table for the 3-DoF arm (docs/method.md §10), per link:
# (mass kg, CoM in the link frame m, central moments Ixx, Iyy, Izz kg m^2 in the link
# frame). The large value, m L^2 / 12, is about the axis each link turns about (z for
# link 1, the joint axis y for links 2 and 3); the table breaks the triangle inequality.
SPHERICAL_ARM_LITERAL_TABLE = {
    "link1": (2.0, (0.0, 0.0, 0.3), (6.25e-4, 6.25e-4, 0.06)),
    "link2": (2.0, (0.25, 0.0, 0.0), (6.25e-4, 0.0417, 6.25e-4)),
    "link3": (2.0, (0.2, 0.0, 0.0), (6.25e-4, 0.0267, 6.25e-4)),
}


def literal_spherical_arm_inertias() -> dict[str, SpatialInertia]:
    """Returns the source's literal inertia table as ``inertia_overrides`` for the arm.

    These inertias are not physically valid (docs/method.md §10); Drake's parser would
    replace them, so they are set in the Context with the validity check skipped.
    """
    return {name: _spatial_inertia(*row) for name, row in SPHERICAL_ARM_LITERAL_TABLE.items()}


VP_PENDULUM_MASS = 0.870
VP_PENDULUM_INERTIA_YY = 9.354e-3
VP_PENDULUM_DEFAULT_COM_DISTANCE = 0.29


def vp_pendulum_inertia(com_distance: float,
                        upright: bool = False) -> dict[str, SpatialInertia]:
    """Returns ``inertia_overrides`` placing the VP pendulum's CoM at ``com_distance``.

    Args:
        com_distance: r_c, the distance from the pivot to the centre of mass (m), > 0.
        upright: the CoM above the pivot (vp_pendulum_inverted.urdf) instead of below it.

    Returns:
        {"pendulum": SpatialInertia} with m = 0.870 kg and I_yy = 9.354e-3 kg m^2 about
        the CoM, so that M = m r_c^2 + I_yy (docs/method.md §10).
    """
    if not np.isfinite(com_distance) or com_distance <= 0:
        raise ValueError(f"com_distance (r_c) must be > 0, got {com_distance}")
    height = float(com_distance) if upright else -float(com_distance)
    return {"pendulum": _spatial_inertia(
        VP_PENDULUM_MASS, (0.0, 0.0, height),
        (VP_PENDULUM_INERTIA_YY, VP_PENDULUM_INERTIA_YY, 1e-4))}
