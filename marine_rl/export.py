"""Export a trained run as a small pretrained policy directory (issue 7).

    python -m marine_rl.export <run dir> <out dir>       # e.g. models/collision_maddpg

The export is the run's checkpoint without the replay buffer (which is most of its size: 280 MB
for a 600k-frame collision run, against about 2 MB for the networks, target networks and
optimisers), plus the run's ``config.yaml`` and ``eval.json``. ``python -m marine_rl.evaluate
<out dir>`` loads it like a run directory.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from marine_rl.checkpoint import CHECKPOINT_NAME, load_checkpoint, save_checkpoint
from marine_rl.errors import ConfigError

COPIED = ("config.yaml", "eval.json")


def export_run(run_dir: Path, out_dir: Path) -> Path:
    """Write ``out_dir/checkpoint.pt`` (no replay buffer) and copy the run's config and eval."""
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    ckpt = load_checkpoint(run_dir)
    ckpt.pop("format", None)
    ckpt["buffer"] = None
    out_dir.mkdir(parents=True, exist_ok=True)
    save_checkpoint(out_dir / CHECKPOINT_NAME, ckpt)
    for name in COPIED:
        if (run_dir / name).is_file():
            shutil.copyfile(run_dir / name, out_dir / name)
    return out_dir / CHECKPOINT_NAME


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print("usage: python -m marine_rl.export <run dir> <out dir>", file=sys.stderr)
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
