"""Standard manoeuvres (IMO MSC.137(76)): turning circle and zig-zag, as a library API and a CLI.

    python -m marine_rl.dynamics.maneuvers turning --ship kvlcc2_l7 --rudder 35 --json
    python -m marine_rl.dynamics.maneuvers zigzag  --ship kvlcc2_l7 --angle 10 --json

Each command prints a short summary and, on its last line, one JSON object. The approach is a
straight run at ``--speed`` (default 1.179 m/s, the KVLCC2 model's Fn 0.142) with the propeller
held at the self-propulsion revolutions for that speed; the rudder moves at the profile's rate.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field

import numpy as np
import torch

from marine_rl.dynamics.mmg import (
    DELTA,
    MMG,
    PSI,
    U,
    X,
    Y,
    initial_state,
    max_speed,
    self_propulsion_revolutions,
)
from marine_rl.dynamics.params import ShipParams
from marine_rl.errors import ConfigError, check_range

APPROACH_SPEED = 1.179  # m/s: KVLCC2 L7 at Fn 0.142 (SIMMAN 2020 case 1.2)
REFERENCE_DT = 0.05  # s: validation runs integrate finer than training does

# IMO MSC.137(76) limits, in ship lengths or degrees.
IMO_ADVANCE_L = 4.5
IMO_TACTICAL_DIAMETER_L = 5.0
IMO_ZIGZAG20_FIRST_DEG = 25.0


def imo_zigzag10_limits(length_over_speed_s: float) -> tuple[float, float]:
    """First and second overshoot limits [deg] of the 10°/10° zig-zag for L/V [s]."""
    lv = length_over_speed_s
    first = 10.0 if lv < 10 else 20.0 if lv >= 30 else 5.0 + 0.5 * lv
    second = 25.0 if lv < 10 else 40.0 if lv >= 30 else 17.5 + 0.75 * lv
    return first, second


@dataclass
class TurningCircleResult:
    """A turning circle; distances of the midship point in ship lengths, measured from the order."""

    ship: str
    rudder_deg: float
    side: str
    approach_speed: float
    advance_L: float
    transfer_L: float
    tactical_diameter_L: float
    time_90_s: float
    time_180_s: float
    trajectory: dict[str, np.ndarray] = field(repr=False)

    def summary(self) -> dict[str, float | str]:
        """JSON-ready scalars."""
        return {
            "manoeuvre": "turning",
            "ship": self.ship,
            "rudder_deg": self.rudder_deg,
            "side": self.side,
            "approach_speed_m_s": self.approach_speed,
            "advance_L": round(self.advance_L, 4),
            "transfer_L": round(self.transfer_L, 4),
            "tactical_diameter_L": round(self.tactical_diameter_L, 4),
            "time_90_s": round(self.time_90_s, 2),
            "time_180_s": round(self.time_180_s, 2),
            "imo_advance_ok": bool(self.advance_L <= IMO_ADVANCE_L),
            "imo_tactical_diameter_ok": bool(self.tactical_diameter_L <= IMO_TACTICAL_DIAMETER_L),
        }


@dataclass
class ZigzagResult:
    """A zig-zag manoeuvre: overshoot angles [deg] and the time series."""

    ship: str
    angle_deg: float
    approach_speed: float
    overshoot1_deg: float
    overshoot2_deg: float
    limits_deg: tuple[float, float]
    trajectory: dict[str, np.ndarray] = field(repr=False)

    def summary(self) -> dict[str, float | str | bool]:
        """JSON-ready scalars; ``limits_deg`` are the IMO limits that apply to this angle."""
        out: dict[str, float | str | bool] = {
            "manoeuvre": "zigzag",
            "ship": self.ship,
            "angle_deg": self.angle_deg,
            "approach_speed_m_s": self.approach_speed,
            "overshoot1_deg": round(self.overshoot1_deg, 3),
            "overshoot2_deg": round(self.overshoot2_deg, 3),
            "imo_overshoot1_limit_deg": self.limits_deg[0],
            "imo_overshoot1_ok": bool(self.overshoot1_deg <= self.limits_deg[0]),
        }
        if not math.isnan(self.limits_deg[1]):
            out["imo_overshoot2_limit_deg"] = self.limits_deg[1]
            out["imo_overshoot2_ok"] = bool(self.overshoot2_deg <= self.limits_deg[1])
        return out


def _heading_change(before: torch.Tensor, after: torch.Tensor) -> float:
    """Heading change [rad, + starboard] from state ``before`` to ``after`` (one ship)."""
    return float(torch.remainder(after[0, PSI] - before[0, PSI] + math.pi, 2 * math.pi) - math.pi)


def _simulate(
    params: ShipParams,
    approach_speed: float,
    dt: float,
    max_time: float,
    dtype: torch.dtype,
    rudder: float,
    done,
    reverse_at: float | None = None,
) -> dict[str, np.ndarray]:
    """Run one ship from a straight run with rudder command ``rudder`` [rad], one RK4 step per
    ``dt`` [s].

    ``reverse_at`` [rad]: the command reverses each time the heading change reaches
    ±``reverse_at`` on the side the rudder is turning to (the zig-zag). The reversal is located
    inside the step (the step is re-integrated up to the linearly interpolated crossing), so the
    result measures the integrator, not the sampling. ``done(turned, reversals)`` ends the run.

    Returns the time series ``t`` [s], ``x``, ``y`` [m], ``heading_change`` [rad, unwrapped],
    ``u`` [m/s], ``delta`` and ``delta_cmd`` [rad].
    """
    model = MMG(params, dt=dt)
    n_sp = self_propulsion_revolutions(params, approach_speed)
    state = initial_state((1,), u=approach_speed, n=n_sp, dtype=dtype)
    n_cmd = torch.full((1,), n_sp, dtype=dtype)
    turned, cmd, reversals, t = 0.0, rudder, 0, 0.0
    log = {k: [] for k in ("t", "x", "y", "heading_change", "u", "delta", "delta_cmd")}
    while True:
        s = state[0]
        for key, value in (
            ("t", t),
            ("x", float(s[X])),
            ("y", float(s[Y])),
            ("heading_change", turned),
            ("u", float(s[U])),
            ("delta", float(s[DELTA])),
            ("delta_cmd", cmd),
        ):
            log[key].append(value)
        if done(turned, reversals) or t >= max_time:
            break
        command = torch.full((1,), cmd, dtype=dtype)
        new, step_t = model.step(state, command, n_cmd, dt), dt
        turn = _heading_change(state, new)
        level = None if reverse_at is None else math.copysign(reverse_at, cmd)
        if level is not None and (turned + turn - level) * math.copysign(1.0, cmd) >= 0:
            frac = min(1.0, max(0.0, (level - turned) / turn)) if turn else 1.0
            if frac < 1.0:
                step_t = frac * dt
                new = model.step(state, command, n_cmd, step_t) if step_t > 0 else state
                turn = _heading_change(state, new)
            cmd, reversals = -cmd, reversals + 1
        turned += turn
        state, t = new, t + step_t
    return {k: np.asarray(v) for k, v in log.items()}


def _crossing(t: np.ndarray, values: np.ndarray, level: float, series: np.ndarray) -> float:
    """Linear interpolation of ``series`` at the first time ``values`` reaches ``level``."""
    idx = int(np.argmax(values >= level))
    if values[idx] < level:
        return math.nan
    if idx == 0:
        return float(series[0])
    w = (level - values[idx - 1]) / (values[idx] - values[idx - 1])
    return float(series[idx - 1] + w * (series[idx] - series[idx - 1]))


def turning_circle(
    params: ShipParams,
    rudder_deg: float = 35.0,
    side: str = "starboard",
    approach_speed: float = APPROACH_SPEED,
    dt: float = REFERENCE_DT,
    max_time: float = 900.0,
    dtype: torch.dtype = torch.float64,
) -> TurningCircleResult:
    """Turn with ``rudder_deg`` to ``side`` from a straight run until the heading has changed 360°.

    Advance: distance along the approach course when the heading has changed 90°; transfer: the
    lateral distance then; tactical diameter: the lateral distance at 180°.
    """
    if side not in ("starboard", "port"):
        raise ConfigError(f"side={side!r} is unknown: choose starboard or port")
    check_range("rudder", rudder_deg, 0.0, params.delta_max_deg, low_inclusive=False)
    sign = 1.0 if side == "starboard" else -1.0
    order = sign * math.radians(rudder_deg)
    traj = _simulate(
        params,
        approach_speed,
        dt,
        max_time,
        dtype,
        rudder=order,
        done=lambda turned, reversals: sign * turned >= 2 * math.pi,
    )
    turned = sign * traj["heading_change"]
    t, lateral = traj["t"], sign * traj["y"]
    if turned[-1] < math.pi:
        raise ConfigError(
            f"rudder={rudder_deg:g}: the ship did not turn 180 degrees within {max_time:g} s"
        )
    L = params.L
    return TurningCircleResult(
        ship=params.name,
        rudder_deg=rudder_deg,
        side=side,
        approach_speed=approach_speed,
        advance_L=_crossing(t, turned, math.pi / 2, traj["x"]) / L,
        transfer_L=_crossing(t, turned, math.pi / 2, lateral) / L,
        tactical_diameter_L=_crossing(t, turned, math.pi, lateral) / L,
        time_90_s=_crossing(t, turned, math.pi / 2, t),
        time_180_s=_crossing(t, turned, math.pi, t),
        trajectory=traj,
    )


def zigzag(
    params: ShipParams,
    angle_deg: float = 10.0,
    approach_speed: float = APPROACH_SPEED,
    dt: float = REFERENCE_DT,
    max_time: float = 900.0,
    dtype: torch.dtype = torch.float64,
) -> ZigzagResult:
    """Zig-zag ``angle_deg``/``angle_deg``, first rudder to starboard.

    The rudder is reversed each time the heading change reaches ±``angle_deg``. First overshoot:
    the heading excursion beyond +angle after the first reversal; second: beyond −angle after the
    second reversal. The run ends at the third reversal.
    """
    check_range("angle", angle_deg, 0.0, params.delta_max_deg, low_inclusive=False)
    a = math.radians(angle_deg)
    traj = _simulate(
        params,
        approach_speed,
        dt,
        max_time,
        dtype,
        rudder=a,
        done=lambda turned, reversals: reversals >= 3,
        reverse_at=a,
    )
    if np.count_nonzero(np.diff(np.sign(traj["delta_cmd"]))) < 3:
        raise ConfigError(
            f"angle={angle_deg:g}: fewer than three rudder reversals in {max_time:g} s"
        )
    switch = np.flatnonzero(np.diff(np.sign(traj["delta_cmd"])) != 0) + 1
    psi = np.degrees(traj["heading_change"])
    overshoot1 = float(psi[switch[0] : switch[1]].max() - angle_deg)
    overshoot2 = float(-psi[switch[1] : switch[2]].min() - angle_deg)
    if math.isclose(angle_deg, 10.0):
        limits = imo_zigzag10_limits(params.L / approach_speed)
    elif math.isclose(angle_deg, 20.0):
        limits = (IMO_ZIGZAG20_FIRST_DEG, math.nan)
    else:
        limits = (math.nan, math.nan)
    return ZigzagResult(
        ship=params.name,
        angle_deg=angle_deg,
        approach_speed=approach_speed,
        overshoot1_deg=overshoot1,
        overshoot2_deg=overshoot2,
        limits_deg=limits,
        trajectory=traj,
    )


class _OneLineParser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line instead of usage + message."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog="python -m marine_rl.dynamics.maneuvers",
        description="Standard manoeuvres of a ship profile (IMO MSC.137(76)).",
    )
    sub = parser.add_subparsers(dest="manoeuvre", required=True, parser_class=_OneLineParser)
    common = _OneLineParser(add_help=False)
    common.add_argument("--ship", default="usv7", help="profile name or .yaml path (default usv7)")
    common.add_argument("--speed", type=float, default=APPROACH_SPEED, help="approach speed [m/s]")
    common.add_argument("--dt", type=float, default=REFERENCE_DT, help="RK4 step [s]")
    common.add_argument("--json", action="store_true", help="print only the JSON line")
    turning = sub.add_parser("turning", parents=[common], help="turning circle")
    turning.add_argument("--rudder", type=float, default=35.0, help="rudder angle (0, 35] [deg]")
    turning.add_argument("--side", choices=("starboard", "port"), default="starboard")
    zz = sub.add_parser("zigzag", parents=[common], help="zig-zag test, first to starboard")
    zz.add_argument(
        "--angle", type=float, default=10.0, help="rudder and heading angle (0, 35] [deg]"
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        params = ShipParams.load(args.ship)
        top = max_speed(params)  # the hull's range: what its propeller can hold
        if not math.isfinite(args.speed) or not 0.0 < args.speed <= top:
            raise ConfigError(
                f"--speed={args.speed!r} is out of range for ship {params.name!r}: "
                f"allowed (0, {top:.3f}] m/s (the speed its propeller holds at n_max)"
            )
        check_range("dt", args.dt, 0.0, 1.0, low_inclusive=False)
        if args.manoeuvre == "turning":
            result = turning_circle(params, args.rudder, args.side, args.speed, args.dt)
        else:
            result = zigzag(params, args.angle, args.speed, args.dt)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    summary = result.summary()
    bad = [k for k, v in summary.items() if isinstance(v, float) and not math.isfinite(v)]
    if bad:
        print(f"error: the manoeuvre gave non-finite {', '.join(bad)}: no result", file=sys.stderr)
        return 1
    if not args.json:
        for key, value in summary.items():
            print(f"{key:>28}: {value}")
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
