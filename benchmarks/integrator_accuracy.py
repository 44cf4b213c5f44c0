"""Accuracy of the training integrator against the fine validation reference.

The scenarios integrate the MMG model with RK4 in the fewest equal substeps no longer than
``physics_dt`` that fill one control step (navigation: 3 s → 2 × 1.5 s; collision: 4 s →
3 × 1.33 s). This script runs the 35° turning circle and the 10°/10° zig-zag with those substeps
in float32 (the training dtype) and compares them with the float64 reference at dt = 0.05 s:
advance and tactical diameter (both sides), first and second overshoot. Zig-zag reversals are
located inside a step (``maneuvers._simulate``), so the error is the integrator's, not the
sampling's. The acceptance bound is 2% on every quantity.

Along an episode: 256 ships from 1 m/s under random rudder and revolution commands held for one
control step, 40 steps; position error [m] against the same run at 0.05 s in float64.

    python benchmarks/integrator_accuracy.py            # -> results/integrator_accuracy.{json,md}
"""

from __future__ import annotations

import math

import torch
from _harness import benchmark_parser, md_table, parse_checked, write_results

from marine_rl.dynamics.maneuvers import REFERENCE_DT, turning_circle, zigzag
from marine_rl.dynamics.mmg import MMG, initial_state, self_propulsion_revolutions
from marine_rl.dynamics.params import ShipParams
from marine_rl.envs.factory import scenario_config

BOUND = 0.02  # relative error allowed on every quantity


def substep(control_dt: float, physics_dt: float) -> float:
    """The RK4 substep [s] that ``MMG.step`` uses for one control step."""
    return control_dt / max(1, math.ceil(control_dt / physics_dt - 1e-9))


def quantities(params: ShipParams, dt: float, dtype: torch.dtype) -> dict[str, float]:
    """Turning-circle and zig-zag figures of one ship at integration step ``dt``."""
    out = {}
    for side in ("starboard", "port"):
        tc = turning_circle(params, 35.0, side, dt=dt, dtype=dtype)
        out[f"advance_L_{side}"] = tc.advance_L
        out[f"tactical_diameter_L_{side}"] = tc.tactical_diameter_L
    z = zigzag(params, 10.0, dt=dt, dtype=dtype)
    out["zigzag10_overshoot1_deg"] = z.overshoot1_deg
    out["zigzag10_overshoot2_deg"] = z.overshoot2_deg
    return out


def episode_error(params: ShipParams, control_dt: float, dt: float) -> dict[str, float]:
    """Mean and worst position error [m] over random 40-step episodes of 256 ships."""
    g = torch.Generator().manual_seed(0)
    ships, steps = 256, 40
    delta = (torch.rand(steps, ships, generator=g, dtype=torch.float64) * 2 - 1) * params.delta_max
    revs = torch.rand(steps, ships, generator=g, dtype=torch.float64) * params.n_max
    n0 = self_propulsion_revolutions(params, 1.0)

    def run(step: float, dtype: torch.dtype) -> torch.Tensor:
        model, state, out = (
            MMG(params, dt=step),
            initial_state((ships,), u=1.0, n=n0, dtype=dtype),
            [],
        )
        for k in range(steps):
            state = model.step(state, delta[k].to(dtype), revs[k].to(dtype), control_dt)
            out.append(state[..., :2].double())
        return torch.stack(out)

    err = (run(dt, torch.float32) - run(REFERENCE_DT, torch.float64)).norm(dim=-1)
    return {"mean_m": float(err.mean()), "max_m": float(err.max())}


def _markdown(rows: list[dict]) -> str:
    """One line per scenario: the relative error of each figure and the episode error."""
    names = list(rows[0]["relative_error"])
    columns = [
        "scenario",
        "ship",
        "integrator",
        *names,
        "max",
        "episode position error mean / worst [m]",
    ]
    cells = [
        (
            r["scenario"],
            r["ship"],
            r["integrator"],
            *(f"{100 * e:+.2f}%" for e in r["relative_error"].values()),
            f"{100 * r['max_abs_relative_error']:.2f}%",
            f"{r['episode_position_error']['mean_m']:.3f} / "
            f"{r['episode_position_error']['max_m']:.2f}",
        )
        for r in rows
    ]
    lines = [
        "# Training integrator vs the fine reference",
        "",
        f"Relative error of each figure (bound {BOUND:.0%}); reference: RK4 dt {REFERENCE_DT} s "
        "float64. `python benchmarks/integrator_accuracy.py`.",
        "",
        *md_table(columns, "l" * len(columns), cells),
    ]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    args, _ = parse_checked(
        benchmark_parser("integrator_accuracy.py", __doc__.splitlines()[0]), argv
    )
    rows = []
    for scenario in ("navigation", "collision"):
        conf = scenario_config({"name": scenario})
        params = ShipParams.load(conf.ship)
        h = substep(conf.control_dt, conf.physics_dt)
        ref = quantities(params, REFERENCE_DT, torch.float64)
        got = quantities(params, h, torch.float32)
        errors = {k: got[k] / ref[k] - 1.0 for k in ref}
        rows.append(
            {
                "scenario": scenario,
                "ship": params.name,
                "integrator": f"RK4, {conf.control_dt / h:.0f} x {h:.3f} s, float32",
                "reference": f"RK4, dt {REFERENCE_DT} s, float64",
                "reference_values": ref,
                "values": got,
                "relative_error": errors,
                "max_abs_relative_error": max(abs(e) for e in errors.values()),
                "episode_position_error": episode_error(params, conf.control_dt, h),
                "within_bound": all(abs(e) <= BOUND for e in errors.values()),
            }
        )
    markdown = _markdown(rows)
    write_results(args.out, "integrator_accuracy", rows, markdown)
    print(markdown, end="")
    return 0 if all(r["within_bound"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
