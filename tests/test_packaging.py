"""What a user installing the package relies on: one version (the package, `--version`, the
citation file, the changelog's latest release), the licence file, `py.typed`."""

from __future__ import annotations

import re
import tomllib
from importlib.metadata import version
from pathlib import Path

import yaml
from typer.testing import CliRunner

import socialdrive
from socialdrive.cli import app

ROOT = Path(__file__).resolve().parents[1]


def test_version_is_one_number_everywhere():
    installed = version("socialdrive")  # the installed metadata, built from pyproject.toml
    assert socialdrive.__version__ == installed
    out = CliRunner().invoke(app, ["--version"])
    assert out.exit_code == 0 and out.output.strip() == f"socialdrive {installed}"
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["version"] == installed
    releases = re.findall(r"^## (\d+\.\d+\.\d+)\b", (ROOT / "CHANGELOG.md").read_text(), re.M)
    assert releases and releases[0] == installed  # the newest release heading


def test_pyproject_takes_the_version_from_the_package():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    attr = project["tool"]["setuptools"]["dynamic"]["version"]["attr"]
    assert attr == "socialdrive.__version__"


def test_citation_names_the_paper_and_the_licence_file_is_the_declared_one():
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    paper = citation["preferred-citation"]
    assert paper["title"].startswith("Socially-Aware Autonomous Driving")
    assert [a["family-names"] for a in paper["authors"]] == [
        "Wang", "Jin", "Taghavifar", "Ding", "Wei"]
    assert any("2504.20004" in i["value"] for i in paper["identifiers"])
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == citation["license"] == "MIT"
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")


def test_the_package_is_typed():
    assert (Path(socialdrive.__file__).parent / "py.typed").is_file()
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "py.typed" in data["package-data"]["socialdrive"]


def _lock() -> dict[str, str]:
    from packaging.utils import canonicalize_name

    pins = {}
    for line in (ROOT / "requirements-lock.txt").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, sep, ver = line.partition("==")
            assert sep, f"requirements-lock.txt: {line!r} is not an exact pin"
            pins[canonicalize_name(name)] = ver
    return pins


def test_the_lock_pins_every_dependency_within_its_range_and_python_is_not_capped():
    """requirements-lock.txt (the set-up's constraints) pins each dependency of pyproject.toml
    (the package's and the dev extra's) exactly, at a version its range admits; the ranges are
    ranges, and requires-python has no upper cap."""
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name
    from packaging.version import Version

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert "<" not in project["requires-python"]
    pins = _lock()
    deps = [Requirement(d) for d in project["dependencies"]
            + project["optional-dependencies"]["dev"]]
    for req in deps:
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name}: not in requirements-lock.txt"
        assert req.specifier.contains(Version(pins[name]), prereleases=True), \
            f"{req.name}: the lock's {pins[name]} is outside pyproject.toml's {req.specifier}"
    exact = [str(r) for r in deps if any(s.operator == "==" for s in r.specifier)]
    assert not exact, f"exact pins belong in the lock, not pyproject.toml: {exact}"
