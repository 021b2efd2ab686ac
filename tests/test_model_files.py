"""The shipped models as the Drake package drake_sdre, and any model file Drake reads."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.parsing import PackageMap

from drake_sdre.core.errors import ScenarioError
from drake_sdre.experiments.build import build_experiment
from drake_sdre.experiments.scenario_loading import load_scenario
from drake_sdre.model.dynamics import ManipulatorModel, ModelError
from drake_sdre.model.model_files import (
    MODELS_DIRECTORY,
    add_model_package,
    model_path,
    resolve_model_file,
    shipped_models,
)


def test_the_models_live_in_the_package_with_their_package_xml():
    assert MODELS_DIRECTORY.parent.name == "drake_sdre"
    assert (MODELS_DIRECTORY / "package.xml").is_file()
    assert {"spherical_3dof.urdf", "spherical_3dof.sdf", "vp_pendulum.urdf",
            "vp_pendulum_inverted.urdf", "arm_7dof.urdf"} <= set(shipped_models())
    assert "package.xml" not in shipped_models()


def test_package_urls_resolve_once_the_package_is_added():
    package_map = PackageMap()
    add_model_package(package_map)
    add_model_package(package_map)  # a second registration is a no-op
    url = "package://drake_sdre/vp_pendulum.urdf"
    assert package_map.ResolveUrl(url) == str(model_path("vp_pendulum.urdf"))
    assert resolve_model_file(url) == model_path("vp_pendulum.urdf")


def test_a_model_is_named_by_url_path_or_shipped_name(tmp_path):
    shipped = model_path("spherical_3dof.urdf")
    copy = tmp_path / "arm.urdf"
    copy.write_text(shipped.read_text())
    assert resolve_model_file("spherical_3dof.urdf") == shipped
    assert resolve_model_file(copy) == copy
    assert resolve_model_file(str(copy)) == copy


@pytest.mark.parametrize("reference, message", [
    ("absent.urdf", "model file not found: absent.urdf"),
    ("package://drake_sdre/absent.urdf", "absent.urdf.*does not exist"),
    ("package://no_such_package/arm.urdf", "does not resolve"),
    ("/tmp", "is a folder"),
])
def test_a_missing_model_names_the_reference_and_the_shipped_models(reference, message):
    with pytest.raises(FileNotFoundError, match=message):
        resolve_model_file(reference)
    with pytest.raises(ModelError, match="model file"):
        ManipulatorModel.from_file(reference)


def test_the_sdformat_arm_is_the_urdf_arm(rng):
    urdf = ManipulatorModel.from_file("spherical_3dof.urdf")
    sdf = ManipulatorModel.from_file("package://drake_sdre/spherical_3dof.sdf")
    assert np.array_equal(sdf.damping(), urdf.damping())
    for _ in range(5):
        q, v = rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3)
        assert np.allclose(sdf.mass_matrix(q), urdf.mass_matrix(q), rtol=1e-14, atol=1e-15)
        assert np.allclose(sdf.gravity(q), urdf.gravity(q), rtol=1e-14, atol=1e-14)
        assert np.allclose(sdf.coriolis_matrix(q, v), urdf.coriolis_matrix(q, v),
                           rtol=1e-14, atol=1e-15)
        assert np.allclose(sdf.end_effector_position(q), urdf.end_effector_position(q),
                           rtol=0, atol=1e-15)


def test_a_scenario_on_the_sdformat_arm_gives_the_urdf_result():
    records = {}
    for file in ("package://drake_sdre/spherical_3dof.urdf", "spherical_3dof.sdf"):
        experiment = build_experiment(load_scenario("regulation", {"trials": 1, "file": file}))
        records[file] = experiment.run().records[0]
    urdf, sdf = records.values()
    assert sdf.status == urdf.status == "ok"
    assert sdf.final_ee_error_m == pytest.approx(urdf.final_ee_error_m, rel=1e-9)


def test_a_scenario_naming_a_missing_model_is_refused():
    with pytest.raises(ScenarioError, match=r"model file not found: nowhere\.sdf"):
        load_scenario("regulation", {"file": "nowhere.sdf"})
