"""The installed distribution holds every package of the source tree (pyproject lists them by hand)."""

from __future__ import annotations

import pathlib
import tomllib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_every_source_package_is_listed_in_pyproject():
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    found = set()
    for name, folder in setuptools["package-dir"].items():
        base = ROOT / folder
        for init in base.rglob("__init__.py"):
            relative = init.parent.relative_to(base).parts
            found.add(".".join((name, *relative)))
    assert found - listed == set(), "add these packages to [tool.setuptools] packages in pyproject.toml"
    assert listed - found == set(), "pyproject.toml lists packages that do not exist"


def test_building_the_metadata_warns_of_no_setuptools_deprecation(tmp_path, monkeypatch):
    """Issue 14: the install printed setuptools' deprecation of the TOML-table ``project.license``
    (it is an SPDX string now); any deprecation setuptools warns of while it reads pyproject.toml fails."""
    import warnings

    import setuptools.build_meta

    monkeypatch.chdir(ROOT)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        setuptools.build_meta.prepare_metadata_for_build_wheel(str(tmp_path))
    assert [str(w.message).splitlines()[0] for w in caught if "Deprecation" in w.category.__name__] == []
