"""Sphinx configuration of the drake-sdre site: the guide and docs/method.md (MyST Markdown)
and the API reference of the public face, generated from the docstrings (autodoc,
napoleon for their Args/Returns, autosummary for one page per public name)."""

from __future__ import annotations

import re

import drake_sdre

project = "drake-sdre"
release = drake_sdre.__version__
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.autosummary",
              "sphinx.ext.napoleon"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]
myst_heading_anchors = 3
autosummary_generate = True
autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_typehints = "description"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True
html_theme = "alabaster"

# [E15], [E12–E14], [E18, E27]: the first tag of each links to its label in method.md,
# ``(e15)=``; a tag without one is an undefined label, and so a failed build.
_TAG = re.compile(r"\[E(\d+)((?:[–-]E?\d+)|(?:, E\d+))?\]")


def _link_tags(app, what, name, obj, options, lines):
    """Turns each equation tag of a docstring into a link to docs/method.md; a public name
    without a docstring is a warning (and so, under -W, a failed build)."""
    if not lines and name.startswith("drake_sdre.") and what in {"function", "class", "module"}:
        from sphinx.util import logging

        logging.getLogger(__name__).warning(f"{name} has no docstring")

    def link(match):
        return f":ref:`{match.group(0)} <e{int(match.group(1))}>`"

    lines[:] = [_TAG.sub(link, line) for line in lines]


def setup(app):
    app.connect("autodoc-process-docstring", _link_tags)
