"""The ship-profile schema."""

import dataclasses

import pytest
import yaml

from marine_rl.dynamics.params import SHIP_CONF_DIR, ShipParams, available_profiles
from marine_rl.errors import ConfigError


def _raw(name: str = "usv7") -> dict:
    return yaml.safe_load((SHIP_CONF_DIR / f"{name}.yaml").read_text())


def test_shipped_profiles_load():
    assert {"usv7", "kvlcc2_l7"} <= set(available_profiles())
    usv, l7 = ShipParams.load("usv7"), ShipParams.load("kvlcc2_l7")
    # usv7 is the KVLCC2 L7 hull with the paper's propeller and revolution limit (docs/dynamics.md)
    assert (usv.D_p, usv.n_max_rpm, usv.eta) == (0.4, 320.0, 1.0)
    assert l7.D_p == 0.216 and l7.eta == pytest.approx(0.216 / 0.345)
    differing = {
        f.name
        for f in dataclasses.fields(ShipParams)
        if getattr(usv, f.name) != getattr(l7, f.name)
    }
    assert differing == {"name", "D_p", "n_max_rpm"}
    assert usv.B == 1.27 and usv.C_b == 0.81


def test_load_from_path_equals_load_by_name():
    assert ShipParams.load(SHIP_CONF_DIR / "usv7.yaml") == ShipParams.load("usv7")


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("L", -7.0, "L=-7.0 is out of range: allowed (0, 500]"),
        ("L", 1e300, "L=1e+300 is out of range: allowed (0, 500]"),
        ("rho", 0.0, "rho=0.0 is out of range"),
        ("t_P", 1.2, "t_P=1.2 is out of range: allowed [0, 1)"),
        ("delta_max_deg", 120.0, "delta_max_deg=120.0 is out of range: allowed (0, 90)"),
        ("T_n_s", -1.0, "T_n_s=-1.0 is out of range: allowed [0, inf)"),
        ("Y_v_dash", "abc", "Y_v_dash='abc' must be a number"),
        ("N_r_dash", float("nan"), "N_r_dash=nan must be finite"),
    ],
)
def test_bad_values_name_the_field(field, value, needle):
    data = _raw()
    data[field] = value
    with pytest.raises(ConfigError) as err:
        ShipParams.from_dict(data, source="ship")
    assert needle in str(err.value)
    assert "\n" not in str(err.value)


def test_missing_and_unknown_keys():
    data = _raw()
    del data["N_vvr_dash"], data["k_2"]
    with pytest.raises(ConfigError, match=r"missing coefficient\(s\) N_vvr_dash, k_2"):
        ShipParams.from_dict(data)
    data = _raw()
    data["Y_vv_dash"] = 0.1
    with pytest.raises(ConfigError, match=r"unknown key\(s\) Y_vv_dash"):
        ShipParams.from_dict(data)


def test_unknown_profile_lists_choices():
    with pytest.raises(ConfigError, match="choose one of kvlcc2_l7, usv7"):
        ShipParams.load("queen_mary")
