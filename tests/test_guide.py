"""The documentation's snippets, run as a user would: each page of the guide (and README)
has at least one, and every fenced ``console`` command and ``python`` block of a page runs,
in the page's order, in a fresh folder of its own; the API reference lists every public
name."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import drake_sdre

REPOSITORY = Path(__file__).resolve().parents[1]
GUIDE = sorted((REPOSITORY / "docs" / "guide").glob("*.md"))
PAGES = [REPOSITORY / "README.md", *GUIDE]
FENCE = re.compile(r"^```(console|python)\n(.*?)^```$", re.M | re.S)
TOPICS = ("getting-started", "scenarios", "own-robot", "wire", "learning", "sweeps",
          "results", "performance", "reproducing", "command-line")


def snippets(page: Path) -> list[tuple[str, str]]:
    """The page's runnable snippets in order: ("console", one command) or ("python", a
    block)."""
    found = []
    for kind, body in FENCE.findall(page.read_text()):
        if kind == "python":
            found.append((kind, body))
        else:
            found += [(kind, line[2:]) for line in body.splitlines() if line.startswith("$ ")]
    return found


def test_the_guide_has_a_page_per_topic_each_with_a_snippet():
    assert [page.stem for page in GUIDE] == sorted(TOPICS)
    assert [page.name for page in PAGES if not snippets(page)] == []
    assert len((REPOSITORY / "README.md").read_text().splitlines()) <= 150


def test_the_api_reference_lists_every_public_name_once():
    listed = re.findall(r"^   drake_sdre\.(\w+)$", (REPOSITORY / "docs" / "api.md").read_text(),
                        re.M)
    assert sorted(listed) == sorted(drake_sdre.__all__)


@pytest.mark.parametrize("page", PAGES, ids=lambda page: page.stem)
def test_every_snippet_of_the_page_runs(page, tmp_path):
    environment = {**os.environ, "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}"}
    for kind, code in snippets(page):
        command = ([sys.executable, "-c", code] if kind == "python"
                   else ["bash", "-c", f"set -o pipefail; {code}"])
        result = subprocess.run(command, cwd=tmp_path, env=environment, capture_output=True,
                                text=True, timeout=600)
        assert result.returncode == 0, f"{page.name}: {code}\n{result.stdout}{result.stderr}"


def test_the_site_builds_without_a_warning_and_links_the_equation_tags(tmp_path):
    """The build of ``make docs`` (every warning an error), into a scratch folder: each
    public name has its page, and a docstring's [E15] links to its label in method.md."""
    build = tmp_path / "html"
    result = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q",
                             "-b", "html", "-d", str(tmp_path / "doctrees"),
                             str(REPOSITORY / "docs"), str(build)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    pages = {path.stem for path in (build / "generated").glob("drake_sdre.*.html")}
    assert pages == {f"drake_sdre.{name}" for name in drake_sdre.__all__}
    controller = (build / "generated" / "drake_sdre.SDDREController.html").read_text()
    assert ('href="../method.html#e15"><span class="std std-ref">[E15]</span>'
            in controller)
    assert 'id="e15"' in (build / "method.html").read_text()
