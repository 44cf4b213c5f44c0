"""What every benchmark script shares: arguments, timing, machine info and result files.

The scripts run as ``python benchmarks/<script>.py`` and import this module from their folder.
Times are in seconds unless a name says otherwise.
"""

from __future__ import annotations

import argparse
import datetime as dt_
import importlib.metadata as md
import json
import math
import os
import platform
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import torch

from marine_rl.config.run import cpu_flags
from marine_rl.errors import ConfigError, check_device, check_output_dir

RESULTS_DIR = Path(__file__).resolve().parent / "results"
CONTENDED_CORES = 0.3  # cores used by other processes that mark a block as contended
WARMUP_STEPS = 3  # Timer: warm-up lasts at least this many steps ...
WARMUP_S = 0.3  # ... and at least this many seconds
MAX_ROUNDED_BLOCK_S = 4.0  # Timer: longest block rounded up to whole episodes

Call = Callable[[], object]


# --------------------------------------------------------------------------------------------
# Arguments


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line instead of usage + message."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def benchmark_parser(script: str, description: str) -> OneLineParser:
    """Parser of ``python benchmarks/<script>`` with ``--out`` (default ``benchmarks/results``)."""
    parser = OneLineParser(prog=f"python benchmarks/{script}", description=description)
    parser.add_argument(
        "--out", type=Path, default=RESULTS_DIR, help="output directory (benchmarks/results)"
    )
    return parser


def add_run_args(parser: argparse.ArgumentParser, threads: int | None = None) -> None:
    """``--device`` and ``--seed``; also ``--threads`` (torch CPU threads) given its default."""
    parser.add_argument("--device", default="cpu", help="cpu (default), cuda or cuda:<i>")
    parser.add_argument("--seed", type=int, default=0)
    if threads is not None:
        parser.add_argument(
            "--threads", type=int, default=threads, help=f"torch CPU threads (default {threads})"
        )


def add_block_args(parser: argparse.ArgumentParser, blocks: int, block_time: float | None) -> None:
    """``--blocks`` (timing blocks per point) and ``--block-time`` (min seconds per block)."""
    parser.add_argument(
        "--blocks", type=int, default=blocks, help=f"timing blocks per point (default {blocks})"
    )
    parser.add_argument(
        "--block-time", type=float, default=block_time, help="min seconds per block (> 0)"
    )


def add_int_list(
    parser: argparse.ArgumentParser, flag: str, default: list[int] | None, help: str
) -> None:
    """``flag`` taking comma-separated integers >= 1 (see ``int_list``)."""
    parser.add_argument(flag, type=int_list, default=default, help=help)


def int_list(text: str) -> list[int]:
    """argparse type: comma-separated integers >= 1; an empty string gives ``[]``."""
    try:
        values = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} must be a comma-separated list of integers >= 1"
        ) from None
    if any(v < 1 for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: every size must be an integer >= 1")
    return values


def name_list(choices: Iterable[str]) -> Callable[[str], list[str]]:
    """argparse type: comma-separated names, each one of ``choices``."""
    allowed = list(choices)

    def parse(text: str) -> list[str]:
        names = [s.strip() for s in text.split(",") if s.strip()]
        if not names:
            raise argparse.ArgumentTypeError(f"{text!r}: give one or more of {', '.join(allowed)}")
        for name in names:
            if name not in allowed:
                raise argparse.ArgumentTypeError(
                    f"{name!r} is unknown: choose from {', '.join(allowed)}"
                )
        return names

    return parse


def check_min(flag: str, value: float, low: float) -> None:
    """ConfigError unless ``value >= low`` (and finite)."""
    if not (value >= low and math.isfinite(value)):
        raise ConfigError(f"{flag}={value} is out of range: allowed >= {low:g}")


def check_positive(flag: str, value: float) -> None:
    """ConfigError unless ``value > 0`` (and finite)."""
    if not (value > 0 and math.isfinite(value)):
        raise ConfigError(f"{flag}={value} is out of range: allowed > 0")


def parse_checked(
    parser: argparse.ArgumentParser,
    argv: list[str] | None,
    check: Callable[[argparse.Namespace], None] | None = None,
) -> tuple[argparse.Namespace, torch.device | None]:
    """Parse and validate before any work; a bad value exits with status 2 and one line.

    ``check`` (defaults, script-specific ranges) runs first, then the shared flags present:
    ``--threads``, ``--blocks``, ``--block-time``, ``--device`` (returned as a torch.device,
    None without the flag) and last ``--out`` (created if missing).
    """
    args = parser.parse_args(argv)
    try:
        if check is not None:
            check(args)
        for flag in ("threads", "blocks"):
            if hasattr(args, flag):
                check_min(f"--{flag}", getattr(args, flag), 1)
        if hasattr(args, "block_time"):
            check_positive("--block-time", args.block_time)
        device = check_device("--device", args.device) if hasattr(args, "device") else None
        check_output_dir("--out", args.out)
    except ConfigError as err:
        parser.exit(2, f"error: {err}\n")
    return args, device


# --------------------------------------------------------------------------------------------
# Timing


def sync(device: torch.device | None) -> None:
    """Wait for the kernels queued on a CUDA device; nothing to wait for on CPU."""
    if device is not None and device.type == "cuda":
        torch.cuda.synchronize(device)


def warm_up(call: Call, min_calls: int, min_s: float, device: torch.device | None) -> int:
    """Call until both ``min_calls`` calls and ``min_s`` seconds are done; return the calls."""
    t0, calls = time.perf_counter(), 0
    while calls < min_calls or time.perf_counter() - t0 < min_s:
        call()
        calls += 1
    sync(device)
    return calls


def time_block(call: Call, calls: int, device: torch.device | None) -> tuple[float, float]:
    """(wall s, this process's CPU s) per call over ``calls`` consecutive calls."""
    c0, t0 = time.process_time(), time.perf_counter()
    for _ in range(calls):
        call()
    sync(device)
    return (time.perf_counter() - t0) / calls, (time.process_time() - c0) / calls


_HZ = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def _cpu_ticks() -> tuple[int, int] | None:
    """(busy ticks of the whole machine, ticks of this process) from /proc; None elsewhere."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]
        v = [int(x) for x in fields]
        busy = v[0] + v[1] + v[2] + v[5] + v[6] + (v[7] if len(v) > 7 else 0)
        own = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
        return busy, int(own[11]) + int(own[12])  # utime + stime
    except (OSError, ValueError, IndexError):
        return None


def _others_cores(t0: tuple[int, int] | None, t1: tuple[int, int] | None, wall: float) -> float:
    """Cores used by OTHER processes between two ``_cpu_ticks`` samples (-1: unknown)."""
    if t0 is None or t1 is None or wall <= 0:
        return -1.0
    return max(0.0, ((t1[0] - t0[0]) - (t1[1] - t0[1])) / _HZ / wall)


@dataclass
class Block:
    """One timing block: wall and CPU s per step, cores other processes used, reruns."""

    wall_s: float
    others_cores: float
    reruns: int
    cpu_s: float


@dataclass
class Timing:
    """The blocks of one point, their length in steps and the idle wait before them [s]."""

    blocks: list[Block]
    steps: int
    idle_wait_s: float


class Timer:
    """Warm-up, block calibration and timing, with a guard against other processes' load.

    The machine may be shared: before each point it waits (up to ``idle_wait`` s) until other
    processes use under ``busy_cores`` cores, and a block during which they used more is
    retried (up to ``retries`` times), all within ``patience`` s per run. Each block records
    the cores other processes used.
    """

    def __init__(
        self,
        device: torch.device,
        blocks: int,
        block_time: float,
        min_steps: int,
        *,
        idle_wait: float,
        retries: int,
        patience: float,
        busy_cores: float = CONTENDED_CORES,
    ):
        self.device, self.blocks, self.block_time = device, blocks, block_time
        self.min_steps = min_steps
        self.busy_cores, self.idle_wait, self.retries = busy_cores, idle_wait, retries
        self.patience_left = patience  # idle waits and reruns of a run together, seconds

    def wait_idle(self) -> float:
        """Sleep until other processes use < ``busy_cores`` cores; return the seconds waited."""
        t_start = time.perf_counter()
        while True:
            a, t0 = _cpu_ticks(), time.perf_counter()
            time.sleep(0.25)
            others = _others_cores(a, _cpu_ticks(), time.perf_counter() - t0)
            waited = time.perf_counter() - t_start
            if others < self.busy_cores or waited >= min(self.idle_wait, self.patience_left):
                self.patience_left = max(0.0, self.patience_left - waited)
                return waited

    def warm(self, step: Call) -> float:
        """Warm-up; return the estimated seconds per step."""
        calls = warm_up(step, WARMUP_STEPS, WARMUP_S, self.device)
        # Re-estimate on a short clean run (the first warm-up steps carry one-off costs).
        return time_block(step, max(1, calls // 2), self.device)[0]

    def steps_per_block(self, per_step: float, episode: int | None) -> int:
        """Steps per block: >= ``block_time`` s and >= ``min_steps``, whole episodes if cheap."""
        steps = max(self.min_steps, math.ceil(self.block_time / max(per_step, 1e-9)))
        if episode:
            rounded = math.ceil(steps / episode) * episode
            if rounded * per_step <= max(MAX_ROUNDED_BLOCK_S, self.block_time):
                steps = rounded
        return steps

    def block(self, step: Call, steps: int) -> Block:
        """One block of ``steps`` steps, rerun while others contend it (within patience)."""
        attempt = 0
        for attempt in range(self.retries + 1):  # noqa: B007 (returned below)
            a = _cpu_ticks()
            wall, cpu = time_block(step, steps, self.device)
            others = _others_cores(a, _cpu_ticks(), wall * steps)
            if others < self.busy_cores or self.patience_left <= 0:
                break
            self.patience_left = max(0.0, self.patience_left - wall * steps)
        return Block(wall, others, attempt, cpu)

    def time_one(self, step: Call, episode: int | None) -> Timing:
        """Wait for idle, warm up, then ``blocks`` equal blocks (``episode``: steps to round to)."""
        waited = self.wait_idle()
        steps = self.steps_per_block(self.warm(step), episode)
        return Timing([self.block(step, steps) for _ in range(self.blocks)], steps, waited)

    def time_interleaved(self, steps_by_name: dict[str, Call], episode: int | None):
        """One block of each stepper per round, equal block lengths; a Timing per stepper."""
        waited = self.wait_idle()
        pers = {name: self.warm(step) for name, step in steps_by_name.items()}
        steps = self.steps_per_block(max(pers.values()), episode)
        blocks: dict[str, list[Block]] = {name: [] for name in steps_by_name}
        for _ in range(self.blocks):
            for name, step in steps_by_name.items():
                blocks[name].append(self.block(step, steps))
        return {name: Timing(b, steps, waited) for name, b in blocks.items()}


# --------------------------------------------------------------------------------------------
# Machine info and result files


#: /proc/cpuinfo flags recorded beside the CPU model: AVX2 / AVX-512 widths, bf16 dot products, AMX
VECTOR_FLAGS = frozenset({"avx2", "avx512f", "avx512_bf16", "avx512_vnni", "amx_tile", "amx_bf16"})


def cpu_vector_flags() -> list[str]:
    """The CPU's :data:`VECTOR_FLAGS`: the units that set float32 / bf16 matrix-product speed
    (``algo.autocast: auto`` reads ``amx_tile``)."""
    return sorted(cpu_flags() & VECTOR_FLAGS)


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, else ``platform.processor()``."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def package_version(dist: str) -> str | None:
    """Installed version of distribution ``dist``; None if it is not installed."""
    try:
        return md.version(dist)
    except md.PackageNotFoundError:
        return None


def machine_info(device: torch.device, dtype: str, **extra: object) -> dict[str, object]:
    """Date, Python, platform, CPU, load, torch threads, device and dtype, then ``extra``."""
    info: dict[str, object] = {
        "date_utc": dt_.datetime.now(dt_.UTC).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_model": cpu_model(),
        "cpu_count": os.cpu_count(),
        "cpu_vector_flags": cpu_vector_flags(),
        "load_average_1min_at_start": round(os.getloadavg()[0], 2),
        "torch_threads": torch.get_num_threads(),
        "device": str(device),
        "dtype": dtype,
        **extra,
    }
    if device.type == "cuda":
        info["gpu"] = torch.cuda.get_device_name(device)
        info["cuda"] = torch.version.cuda
    return info


def md_table(columns: Sequence[str], align: str, rows: Iterable[Sequence[object]]) -> list[str]:
    """Lines of a markdown table; ``align`` has one letter per column, ``l`` or ``r``."""
    sep = {"l": "---", "r": "---:"}

    def line(cells: Iterable[object]) -> str:
        return "| " + " | ".join(str(c) for c in cells) + " |"

    return [line(columns), "|" + "".join(sep[a] + "|" for a in align), *map(line, rows)]


def write_results(out: Path, name: str, data: object, markdown: str) -> tuple[Path, Path]:
    """Write ``<out>/<name>.json`` (indented) and ``<out>/<name>.md``; return both paths."""
    json_path, md_path = out / f"{name}.json", out / f"{name}.md"
    json_path.write_text(json.dumps(data, indent=2) + "\n")
    md_path.write_text(markdown)
    return json_path, md_path
