"""Standard manoeuvres against IMO MSC.137(76) and the KVLCC2 free-running band."""

import json
import subprocess
import sys

import pytest

from marine_rl.dynamics.maneuvers import imo_zigzag10_limits, turning_circle, zigzag
from marine_rl.dynamics.params import SHIP_CONF_DIR, ShipParams

CLI = [sys.executable, "-m", "marine_rl.dynamics.maneuvers"]


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=120)


def cli_json(*args: str) -> dict:
    out = run_cli(*args)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("ship", ["kvlcc2_l7", "usv7"])
@pytest.mark.parametrize("side", ["starboard", "port"])
def test_turning_circle_meets_imo(ship, side):
    res = cli_json("turning", "--ship", ship, "--rudder", "35", "--side", side, "--json")
    assert res["advance_L"] <= 4.5
    assert res["tactical_diameter_L"] <= 5.0
    assert 0 < res["transfer_L"] < res["tactical_diameter_L"]
    if ship == "kvlcc2_l7":  # published free-running band for the 35° turn (docs/dynamics.md)
        assert 3.0 <= res["advance_L"] <= 3.3
        assert 3.1 <= res["tactical_diameter_L"] <= 3.4


@pytest.mark.parametrize("ship", ["kvlcc2_l7", "usv7"])
def test_zigzag_meets_imo(ship):
    z10 = cli_json("zigzag", "--ship", ship, "--angle", "10", "--json")
    first, second = imo_zigzag10_limits(7.0 / 1.179)
    assert (first, second) == (10.0, 25.0)  # L/V = 5.9 s < 10 s
    assert 0 < z10["overshoot1_deg"] <= first
    assert 0 < z10["overshoot2_deg"] <= second
    z20 = cli_json("zigzag", "--ship", ship, "--angle", "20", "--json")
    assert 0 < z20["overshoot1_deg"] <= 25.0


def test_usv7_turn_times_match_the_spec():
    # At 1.18 m/s a 35° turn through 90° takes ≈ 30 s and through 180° ≈ 57 s.
    res = turning_circle(ShipParams.load("usv7"), 35.0, dt=0.25)
    assert res.time_90_s == pytest.approx(30.0, abs=2.0)
    assert res.time_180_s == pytest.approx(57.0, abs=3.0)


def test_zigzag_reverses_rudder_at_the_heading_angle():
    z = zigzag(ShipParams.load("kvlcc2_l7"), 20.0, dt=0.25)
    cmd, psi = z.trajectory["delta_cmd"], z.trajectory["heading_change"]
    flips = (cmd[1:] * cmd[:-1] < 0).nonzero()[0] + 1
    assert len(flips) == 3
    for i, f in enumerate(flips):
        # each reversal happens on the first sample past ±20°
        sign = 1 if i % 2 == 0 else -1
        assert sign * psi[f] >= 0.349 and sign * psi[f - 1] < 0.349 + 1e-9


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["turning", "--rudder", "40"], "rudder=40.0 is out of range: allowed (0, 35]"),
        (["turning", "--rudder", "0"], "rudder=0.0 is out of range"),
        (["zigzag", "--angle", "-5"], "angle=-5.0 is out of range"),
        (
            ["turning", "--ship", "titanic"],
            "ship='titanic' is unknown: choose one of kvlcc2_l7, usv7",
        ),
        (["turning", "--rudder", "abc"], "argument --rudder: invalid float value"),
    ],
)
def test_cli_bad_input_is_one_line(args, needle):
    out = run_cli(*args)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr
    assert "Traceback" not in out.stderr


def test_cli_bad_ship_file_is_one_line(tmp_path):
    base = (SHIP_CONF_DIR / "usv7.yaml").read_text()
    missing = tmp_path / "missing.yaml"
    missing.write_text("\n".join(ln for ln in base.splitlines() if not ln.startswith("N_vvr_dash")))
    negative = tmp_path / "negative.yaml"
    negative.write_text(base.replace("L: 7.0 ", "L: -7.0 "))
    for path, needle in (
        (missing, "missing coefficient(s) N_vvr_dash"),
        (negative, "L=-7.0 is out of range: allowed (0, 500]"),
    ):
        out = run_cli("turning", "--ship", str(path))
        assert out.returncode != 0 and needle in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1
