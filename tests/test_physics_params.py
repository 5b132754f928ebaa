"""Parameter declarations and config files: bad values are refused with file and key."""

from __future__ import annotations

import pytest
import yaml
from conftest import CONFIG_DIR
from hydraulic_sim_pkg.errors import ConfigError
from hydraulic_sim_pkg.physics.cylinder import CylinderParams
from hydraulic_sim_pkg.physics.params import parse_quantity
from hydraulic_sim_pkg.physics.pump import PumpParams
from hydraulic_sim_pkg.sim.config import load_config
from hydraulic_sim_pkg.sim.rig import build_rig
from hydraulic_sim_pkg.units import P_ATM

RIG = CONFIG_DIR / "thesis_rig.yaml"


def _rig_file(tmp_path, edit) -> str:
    raw = yaml.safe_load(RIG.read_text())
    edit(raw)
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return str(path)


def _build(path: str):
    return build_rig(load_config(path))


def test_negative_area_is_refused_naming_parameter_and_file(tmp_path):
    path = _rig_file(tmp_path, lambda r: r["components"]["cylinder"].update(area_a=-5e-3))
    with pytest.raises(ConfigError) as err:
        _build(path)
    msg = str(err.value)
    assert "components.cylinder.area_a" in msg
    assert path in msg
    assert err.value.source == path
    assert err.value.key == "components.cylinder.area_a"
    assert "out of range" in msg and "-0.005" in msg


def test_zero_bulk_modulus_is_refused(tmp_path):
    path = _rig_file(tmp_path, lambda r: r["fluid"].update(bulk_modulus=0))
    with pytest.raises(ConfigError) as err:
        _build(path)
    assert err.value.key == "fluid.bulk_modulus"
    assert path in str(err.value)
    # the allowed range is stated: strictly positive
    assert "(0.0, inf)" in str(err.value)


def test_zero_bulk_modulus_as_unit_string_is_refused(tmp_path):
    path = _rig_file(tmp_path, lambda r: r["fluid"].update(bulk_modulus="0 MPa"))
    with pytest.raises(ConfigError, match=r"fluid\.bulk_modulus"):
        _build(path)


def test_unknown_parameter_is_refused(tmp_path):
    path = _rig_file(tmp_path, lambda r: r["components"]["pump"].update(displacment=7e-6))
    with pytest.raises(ConfigError) as err:
        _build(path)
    msg = str(err.value)
    assert "displacment" in msg and "components.pump" in msg and path in msg
    assert "displacement" in msg  # the known names are listed


def test_unknown_top_level_key_is_refused(tmp_path):
    path = _rig_file(tmp_path, lambda r: r.update(exchange_stepp=1e-3))
    with pytest.raises(ConfigError, match="exchange_stepp") as err:
        load_config(path)
    assert path in str(err.value)


def test_unknown_effect_is_refused(tmp_path):
    path = _rig_file(tmp_path, lambda r: r["effects"].update(warp_drive={"enabled": True}))
    with pytest.raises(ConfigError, match="warp_drive"):
        _build(path)


def test_unknown_effect_parameter_is_refused(tmp_path):
    path = _rig_file(tmp_path, lambda r: r["effects"]["coulomb_friction"].update(mu=0.1))
    with pytest.raises(ConfigError, match=r"effects\.coulomb_friction.*mu|mu.*coulomb"):
        _build(path)


@pytest.mark.parametrize(("text", "unit", "expected"), [
    ("200 bar gauge", "Pa", 200e5 + P_ATM),
    ("200 bar", "Pa", 200e5),
    ("0 bar gauge", "Pa", P_ATM),
    ("12 mm", "m", 0.012),
    ("1440 rpm", "rad/s", 150.79644737231007),
    ("0.6 L/min", "m^3/s", 1e-5),
    ("900 MPa", "Pa", 9e8),
    ("38 °C", "K", 311.15),
    ("7,5", "1", 7.5),
])
def test_unit_strings_convert(text, unit, expected):
    assert parse_quantity(text, unit) == pytest.approx(expected, rel=1e-12)


def test_unit_strings_convert_in_a_rig_file(tmp_path):
    def edit(r):
        r["components"]["pump"]["relief_pressure"] = "180 bar gauge"
        r["components"]["cylinder"]["stroke"] = "350 mm"
        r["lines"][0]["bore"] = "10 mm"

    rig = _build(_rig_file(tmp_path, edit))
    assert rig.components["pump"].p.relief_pressure == pytest.approx(180e5 + P_ATM)
    assert rig.components["cylinder"].p.stroke == pytest.approx(0.35)
    # the 10 mm hose: Zc = rho a / A
    fl = rig.fluid
    zc = fl.density * fl.speed_of_sound / (3.141592653589793 * 0.01 ** 2 / 4)
    assert rig.connections[0].line.zc == pytest.approx(zc, rel=1e-12)


def test_wrong_unit_is_refused():
    with pytest.raises(ConfigError, match="is in Pa, but this parameter is in m"):
        CylinderParams.from_mapping({"stroke": "12 bar"}, source="x.yaml")
    with pytest.raises(ConfigError, match="gauge"):
        CylinderParams.from_mapping({"stroke": "12 mm gauge"}, source="x.yaml")
    with pytest.raises(ConfigError, match="unknown unit"):
        PumpParams.from_mapping({"relief_pressure": "200 furlongs"})


def test_wrong_unit_in_a_rig_file_names_the_key(tmp_path):
    path = _rig_file(tmp_path, lambda r: r["components"]["cylinder"].update(stroke="12 bar"))
    with pytest.raises(ConfigError) as err:
        _build(path)
    assert err.value.key == "components.cylinder.stroke"
    assert path in str(err.value)


def test_line_bore_with_wrong_unit_is_refused(tmp_path):
    path = _rig_file(tmp_path, lambda r: r["lines"][1].update(bore="12 bar"))
    with pytest.raises(ConfigError, match=r"lines\[1\]\.bore"):
        _build(path)


def test_malformed_yaml_gives_the_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\nexchange_step: 1.0e-3\ncomponents:\n  pump: {type: fixed_pump,\n"
                    "  valve: [unclosed\nlines: []\n")
    with pytest.raises(ConfigError) as err:
        load_config(path)
    msg = str(err.value)
    assert str(path) in msg
    assert "not valid YAML at line" in msg
    line = int(msg.split("at line ")[1].split(",")[0])
    assert 4 <= line <= 6


def test_boolean_and_range_checks():
    with pytest.raises(ConfigError, match="true or false"):
        PumpParams.from_mapping({"variable_displacement": "yes"})
    with pytest.raises(ConfigError, match="out of range"):
        PumpParams.from_mapping({"volumetric_efficiency": 0.0})  # (0, 1]
    with pytest.raises(ConfigError, match="finite"):
        CylinderParams.from_mapping({"mass": float("nan")})
    assert PumpParams.from_mapping({"volumetric_efficiency": 1.0}).volumetric_efficiency == 1.0


def test_missing_file_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="no such config file"):
        load_config(tmp_path / "nope.yaml")
