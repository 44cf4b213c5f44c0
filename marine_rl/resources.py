"""Where the package finds its data: the configs shipped as ``marine_rl.conf`` and the models.

``conf/`` sits at the top of the repository and is installed as the package data
``marine_rl.conf`` (a package-dir mapping in ``pyproject.toml``), so an editable install, a wheel
and a checkout all read the same files through :mod:`importlib.resources`.
"""

from __future__ import annotations

import os
from importlib.resources import files
from pathlib import Path
from typing import Any

import yaml

from marine_rl.errors import ConfigError

#: The Hydra config tree (``config.yaml``, ``scenario/``, ``algo/``, ``channel/``, ``ship/``, …).
CONF_DIR = Path(str(files("marine_rl.conf")))
#: Hydra's name for it.
CONF_PACKAGE = "pkg://marine_rl.conf"


def choices(group: str) -> list[str]:
    """Names of the YAML files of a config group (``conf/<group>/<name>.yaml``)."""
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def load_conf(group: str, name: str) -> dict[str, Any]:
    """The mapping of ``conf/<group>/<name>.yaml`` without its Hydra ``defaults`` list."""
    path = CONF_DIR / group / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError(f"{group}={name!r} is unknown: choose one of {', '.join(choices(group))}")
    data = yaml.safe_load(path.read_text()) or {}
    data.pop("defaults", None)
    return data


def discard_if_empty(folder: Path) -> None:
    """Remove ``folder`` (and its empty parents up to the first non-empty one) if it is empty:
    what a refused start leaves of the directory Hydra made for it."""
    for path in (folder, *folder.parents):
        try:
            path.rmdir()
        except OSError:
            return


def model_search_path() -> list[Path]:
    """Where a model given by name is looked for: ``$MARINE_RL_MODELS`` (``:``-separated), then
    ``./models``, then the checkout's ``models/`` (beside ``conf/``)."""
    extra = [Path(p) for p in os.environ.get("MARINE_RL_MODELS", "").split(os.pathsep) if p]
    return list(dict.fromkeys([*extra, Path.cwd() / "models", CONF_DIR.parent / "models"]))


def find_model(name_or_path: str | Path) -> Path:
    """A model's directory or checkpoint: a path, or a name under :func:`model_search_path`."""
    path = Path(name_or_path)
    if path.exists():
        return path
    for folder in model_search_path():
        if (folder / str(name_or_path)).exists():
            return folder / str(name_or_path)
    known = sorted({p.name for d in model_search_path() if d.is_dir() for p in d.iterdir()})
    raise ConfigError(
        f"model {str(name_or_path)!r} is neither a path nor a shipped model: "
        f"choose one of {', '.join(known) or '(none found)'} or give a run directory"
    )
