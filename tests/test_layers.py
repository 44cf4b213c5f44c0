"""The import graph keeps its layers: an import only points down, never up, and never in a cycle.

Lowest first: errors / resources / accel / config / analysis, then dynamics and comm, maritime
and viz (which draw from rollouts), envs, algos, experiment, and the command lines on top.
"""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "marine_rl"
LAYERS = [
    (
        "marine_rl.errors",
        "marine_rl.resources",
        "marine_rl.accel",
        "marine_rl.config",
        "marine_rl.analysis",
    ),
    ("marine_rl.dynamics", "marine_rl.comm"),
    ("marine_rl.maritime", "marine_rl.viz"),
    ("marine_rl.envs",),
    ("marine_rl.algos",),
    ("marine_rl.experiment",),
    ("marine_rl.train", "marine_rl.evaluate", "marine_rl.export", "marine_rl"),
]


def layer(module: str) -> int:
    for level, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes if p != "marine_rl"):
            return level
    return len(LAYERS) - 1  # the package root (its lazy public names) sits with the CLIs


def modules():
    for path in sorted(ROOT.rglob("*.py")):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        yield ".".join(parts[:-1] if parts[-1] == "__init__" else parts), path


def test_imports_point_down_the_layers():
    upward = []
    for name, path in modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("marine_rl"):
                targets = [node.module]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names if a.name.startswith("marine_rl")]
            else:
                continue
            for target in targets:
                if target != "marine_rl" and layer(target) > layer(name):
                    upward.append(f"{name} -> {target}")
    assert upward == []
