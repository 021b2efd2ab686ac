"""The exceptions drake-sdre raises for bad input, one place for all of them, and the
few words of an error that its one-line messages quote (``error_detail``).

Each message is one line that names the problem. ``ModelError`` and ``ScenarioError`` are
ValueErrors (bad input at a boundary); ``StoreError`` too (a stored result that does not
load); ``RiccatiError`` is an ArithmeticError (a frozen Riccati problem with no
stabilizing solution, or non-finite values, during a trial); ``WireError`` a RuntimeError
(the controller and the robot on LCM: a message refused, a robot that went silent, a
channel already in use).
"""

from __future__ import annotations

__all__ = ["MeshError", "ModelError", "RiccatiError", "RobotFaultError", "RobotUnreachableError",
           "ScenarioError", "StoreError", "WireError", "error_detail"]


class ModelError(ValueError):
    """A model (URDF or plant) that drake-sdre cannot use: the message says why."""


class MeshError(ModelError):
    """A mesh file that cannot be read as triangles: ``problem`` says what is wrong with it."""

    def __init__(self, path, problem: str):
        super().__init__(f"mesh {path} cannot be converted to OBJ: {problem}")
        self.problem = problem


class RiccatiError(ArithmeticError):
    """The frozen Riccati problem has no stabilizing solution (or produced non-finite values)."""


class ScenarioError(ValueError):
    """A scenario name, setting or value that cannot be used; the message names it."""


class StoreError(ValueError):
    """A stored result (summary.json, history.npz, failed.json, sweep.json) that does not
    load: the message names the file and what is wrong with it."""


class WireError(RuntimeError):
    """The link between the controller and the robot failed: a status or command refused
    (wrong joint count, non-finite values, not decodable), no status for too long, or a
    second controller on the channel; the message says which."""


class RobotUnreachableError(WireError):
    """Nothing answers at the robot's address (nothing ran)."""


class RobotFaultError(WireError):
    """The robot stopped a motion (a reflex: a libfranka ControlException); the message
    names the robot's errors."""


def error_detail(error: BaseException) -> str:
    """What went wrong, in a few words for a one-line message: an OSError's strerror, or
    the first line of the message, or the exception's type."""
    if isinstance(error, OSError) and error.strerror:
        return error.strerror
    return str(error).splitlines()[0] if str(error) else type(error).__name__
