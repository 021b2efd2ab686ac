"""The model files shipped with drake-sdre, as the Drake package ``drake_sdre``.

The files live in the installed package (drake_sdre/models, with its package.xml; the
repository's top-level models/ points there), so an installed drake-sdre finds them from
any folder. A model is named by a ``package://drake_sdre/<file>`` URL, a path, or the
file name of a shipped model; Drake's Parser reads URDF, SDFormat (.sdf) and MJCF (.xml).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from pydrake.multibody.parsing import PackageMap

__all__ = [
    "MODELS_DIRECTORY",
    "MODEL_SUFFIXES",
    "PACKAGE_NAME",
    "add_model_package",
    "model_path",
    "resolve_model_file",
    "shipped_models",
]

PACKAGE_NAME = "drake_sdre"
MODELS_DIRECTORY = Path(str(resources.files("drake_sdre") / "models"))
MODEL_SUFFIXES = (".urdf", ".sdf", ".xml", ".yaml")  # .dmd.yaml: model directives


def add_model_package(package_map: PackageMap) -> None:
    """Registers the package ``drake_sdre`` in ``package_map`` (a Parser's
    ``package_map()``), so that ``package://drake_sdre/...`` URLs resolve; a no-op if it
    is there already."""
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(str(MODELS_DIRECTORY / "package.xml"))


def shipped_models() -> list[str]:
    """The file names of the shipped models."""
    return sorted(path.name for path in MODELS_DIRECTORY.iterdir()
                  if path.suffix in MODEL_SUFFIXES and path.name != "package.xml")


def resolve_model_file(reference: str | Path) -> Path:
    """The file a model reference names: a ``package://`` URL (drake_sdre's, or any
    package Drake knows), an existing path, or the file name of a shipped model.

    Raises:
        FileNotFoundError: no such file; the message lists the shipped models.
    """
    text = str(reference)
    if text.startswith("package://"):
        package_map = PackageMap()
        add_model_package(package_map)
        try:
            path = Path(package_map.ResolveUrl(text))
        except RuntimeError as error:
            raise FileNotFoundError(f"model file {text} does not resolve: "
                                    f"{str(error).splitlines()[0]}") from None
    else:
        path = Path(reference)
        if not path.is_file() and path.name == text:
            path = MODELS_DIRECTORY / text
    if path.is_dir():
        raise FileNotFoundError(f"model file {text} is a folder; name a model file in it")
    if not path.is_file():
        raise FileNotFoundError(f"model file not found: {text} (neither a file nor one of the "
                                f"shipped models {shipped_models()})")
    return path


def model_path(name: str) -> Path:
    """Returns the path of a shipped model, e.g. ``model_path("spherical_3dof.urdf")``.

    Raises:
        FileNotFoundError: no such model; the message lists the shipped ones.
    """
    path = MODELS_DIRECTORY / name
    if not path.is_file():
        raise FileNotFoundError(f"no model {name!r} in {MODELS_DIRECTORY}; shipped: "
                                f"{shipped_models()}")
    return path
