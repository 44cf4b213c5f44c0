"""The wheel carries every package and the configs (the full wheel check: .ci/wheel_check.sh)."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_directory_is_listed_for_the_wheel():
    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for p in (ROOT / "marine_rl").rglob("__init__.py")
    }
    assert found | {"marine_rl.conf"} == listed


def test_configs_ship_as_package_data():
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert setuptools["package-dir"] == {"marine_rl.conf": "conf"}
    depth = max(len(p.relative_to(ROOT / "conf").parts) for p in (ROOT / "conf").rglob("*.yaml"))
    patterns = setuptools["package-data"]["marine_rl.conf"]
    assert f"{'*/' * (depth - 1)}*.yaml" in patterns
