"""The public surface: every module says what it exports, and one exceptions module."""

from __future__ import annotations

import importlib
import pkgutil

import pytest

import drake_sdre
from drake_sdre import errors

MODULES = sorted(info.name for info in pkgutil.iter_modules(drake_sdre.__path__)
                 if not info.name.startswith("_"))


@pytest.mark.parametrize("name", MODULES)
def test_every_public_module_declares_what_it_exports(name):
    module = importlib.import_module(f"drake_sdre.{name}")
    assert module.__all__, f"drake_sdre.{name} exports nothing"
    assert [entry for entry in module.__all__ if not hasattr(module, entry)] == []


def test_the_exceptions_live_in_one_module():
    from drake_sdre.dynamics import ModelError
    from drake_sdre.riccati import RiccatiError
    from drake_sdre.scenario import ScenarioError

    assert (ModelError, RiccatiError, ScenarioError) == (
        errors.ModelError, errors.RiccatiError, errors.ScenarioError)
    assert issubclass(errors.ModelError, ValueError)
    assert issubclass(errors.ScenarioError, ValueError)
    assert issubclass(errors.RiccatiError, ArithmeticError)
