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

from marine_rl.errors import ConfigError, check_output_dir
from marine_rl.experiment.checkpoint import (
    BEST_NAME,
    CHECKPOINT_NAME,
    load_checkpoint,
    save_checkpoint,
)


def export_run(source: Path, out_dir: Path, force: bool = False) -> Path:
    """Write ``out_dir/checkpoint.pt`` (no replay buffer) and copy the run's config and eval.

    ``source``: a run directory (its final checkpoint) or a checkpoint file in one. The export
    never writes into its source, and replaces an existing export only with ``force``.
    """
    source, out_dir = Path(source), Path(out_dir)
    run_dir = source if source.is_dir() else source.parent
    ckpt = load_checkpoint(source)
    if out_dir.resolve() == run_dir.resolve():
        raise ConfigError(f"out dir {str(out_dir)!r} is the run itself: export to another one")
    if (out_dir / CHECKPOINT_NAME).exists() and not force:
        raise ConfigError(
            f"out dir {str(out_dir)!r} already holds a model: add --force to replace it"
        )
    check_output_dir("out dir", out_dir)
    ckpt.pop("format", None)
    ckpt["buffer"] = None
    save_checkpoint(out_dir / CHECKPOINT_NAME, ckpt)
    scores = "eval_best.json" if source.name == BEST_NAME else "eval.json"
    for name, target in (("config.yaml", "config.yaml"), (scores, "eval.json")):
        if (run_dir / name).is_file():
            shutil.copyfile(run_dir / name, out_dir / target)
    return out_dir / CHECKPOINT_NAME


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    force = "--force" in argv
    args = [a for a in argv if a != "--force"]
    if len(args) != 2 or any(a.startswith("-") for a in args):
        print(
            "usage: python -m marine_rl.export <run dir | checkpoint> <out dir> [--force]",
            file=sys.stderr,
        )
        return 2
    try:
        path = export_run(Path(args[0]), Path(args[1]), force)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
