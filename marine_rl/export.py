"""Export a trained run as a small pretrained policy directory (also ``marine-rl-export``).

    python -m marine_rl.export <run dir> <out dir>       # e.g. models/collision_maddpg
    python -m marine_rl.export <run dir>/best.pt <out dir>   # the best-evaluated policy

The export is the run's checkpoint without the replay buffer (which is most of its size; sizes:
docs/training.md, Checkpoints and resume), plus the run's ``config.yaml`` and ``eval.json``.
``python -m marine_rl.evaluate <out dir>`` loads it like a run directory. From ``best.pt``
(``experiment.keep_best``) the export takes that policy and its score, ``eval_best.json``, as the
model's ``eval.json``.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from marine_rl.errors import ConfigError
from marine_rl.experiment.checkpoint import (
    BEST_NAME,
    CHECKPOINT_NAME,
    load_checkpoint,
    save_checkpoint,
)


def export_run(source: Path, out_dir: Path) -> Path:
    """Write ``out_dir/checkpoint.pt`` (no replay buffer) and copy the run's config and eval.

    ``source``: a run directory (its final checkpoint) or a checkpoint file in one.
    """
    source, out_dir = Path(source), Path(out_dir)
    run_dir = source if source.is_dir() else source.parent
    ckpt = load_checkpoint(source)
    ckpt.pop("format", None)
    ckpt["buffer"] = None
    out_dir.mkdir(parents=True, exist_ok=True)
    save_checkpoint(out_dir / CHECKPOINT_NAME, ckpt)
    scores = "eval_best.json" if source.name == BEST_NAME else "eval.json"
    for name, target in (("config.yaml", "config.yaml"), (scores, "eval.json")):
        if (run_dir / name).is_file():
            shutil.copyfile(run_dir / name, out_dir / target)
    return out_dir / CHECKPOINT_NAME


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m marine_rl.export <run dir | checkpoint> <out dir>", file=sys.stderr)
        return 2
    try:
        path = export_run(Path(argv[0]), Path(argv[1]))
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
