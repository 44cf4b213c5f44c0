"""Run logging through TorchRL's loggers: TensorBoard (default) and CSV, plus a plain-text log.

Scalars go to every logger of ``experiment.loggers``; histograms and figures to TensorBoard
only. Progress lines (frames, return, success) go to the ``marine_rl`` Python logger and, for a
run, to its ``train.log`` — readable where no terminal is (cluster jobs).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

from torchrl.record.loggers import CSVLogger, TensorboardLogger

LOG = logging.getLogger("marine_rl")


def _flat(prefix: str, values: dict[str, Any]) -> dict[str, float]:
    """Numbers of a nested dict as ``prefix/key[/subkey]`` scalars (intervals and lists dropped)."""
    out: dict[str, float] = {}
    for key, value in values.items():
        if isinstance(value, dict):
            out.update(_flat(f"{prefix}/{key}", value))
        elif isinstance(value, int | float) and not isinstance(value, bool):
            out[f"{prefix}/{key}"] = float(value)
    return out


class RunLogger:
    """The loggers of one run in ``run_dir`` (``tb/`` and ``csv/``)."""

    def __init__(
        self, run_dir: Path, kinds: list[str], hparams: dict[str, Any], text_log: str | None = None
    ):
        self.text = None
        if text_log is not None:  # plain-text progress, appended across resumes
            self.text = logging.FileHandler(run_dir / text_log)
            self.text.setFormatter(logging.Formatter("[%(asctime)s] %(message)s"))
            LOG.addHandler(self.text)
            LOG.setLevel(logging.INFO)
        self.loggers = []
        self.tb: TensorboardLogger | None = None
        if "tensorboard" in kinds:
            self.tb = TensorboardLogger(exp_name="tb", log_dir=str(run_dir))
            self.loggers.append(self.tb)
        if "csv" in kinds:
            self.loggers.append(CSVLogger(exp_name="csv", log_dir=str(run_dir)))
        flat = dict(_leaves(hparams))
        for logger in self.loggers:
            logger.log_hparams(flat)

    def scalars(self, values: dict[str, Any], step: int, prefix: str | None = None) -> None:
        """Log the finite numbers of ``values`` (nested dicts flattened under ``prefix``)."""
        flat = _flat(prefix, values) if prefix else _flat("", values)
        for name, value in flat.items():
            if math.isfinite(value):
                for logger in self.loggers:
                    logger.log_scalar(name.lstrip("/"), value, step=step)

    def histogram(self, name: str, values, step: int) -> None:
        if self.tb is not None and values.numel():
            self.tb.experiment.add_histogram(name, values.detach().float().cpu(), global_step=step)

    def figure(self, name: str, figure, step: int) -> None:
        if self.tb is not None:
            self.tb.experiment.add_figure(name, figure, global_step=step)

    def close(self) -> None:
        if self.text is not None:
            LOG.removeHandler(self.text)
            self.text.close()
        if self.tb is not None:
            self.tb.experiment.flush()
            self.tb.experiment.close()


def _leaves(values: dict[str, Any], prefix: str = ""):
    """``(path, value)`` of a nested dict's leaves; non-scalars as text (the hparams table)."""
    for key, value in values.items():
        if isinstance(value, dict):
            yield from _leaves(value, f"{prefix}{key}/")
        else:
            yield f"{prefix}{key}", value if isinstance(value, int | float | str) else str(value)
