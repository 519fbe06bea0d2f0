"""Vehicle presets: they load, every number carries a unit and a source, they are physical,
and the truth vehicle hovers at the stated hover command."""

import re
from importlib import resources

import numpy as np
import pytest

from imuguard import _core
from imuguard.vehicles import VEHICLES, load_preset
from imuguard.layout import TRUTH, first

Z = TRUTH.p.start + 2  # the truth's down position (NED)

NUMBER = re.compile(r"^\s*([a-z_0-9]+)\s*=\s*([-+0-9.eE]+)\s*(#.*)?$")


@pytest.mark.parametrize("name", VEHICLES)
def test_every_number_has_a_unit_and_a_source(name):
    text = resources.files("imuguard.vehicles").joinpath("presets", f"{name}.toml").read_text()
    n = 0
    for line in text.splitlines():
        m = NUMBER.match(line)
        if m:
            n += 1
            comment = m.group(3) or ""
            assert ";" in comment and len(comment.split(";", 1)[1].strip()) > 3, line
    assert n >= 25


@pytest.mark.parametrize("name", VEHICLES)
def test_preset_is_physical_and_hovers(name):
    p = load_preset(name)
    model = p.model_params()
    assert 0.35 < model.hover_command() < 0.75
    assert model.hover_command() == pytest.approx(p.vehicle["hover_command"], rel=1e-3)
    assert model.jz <= model.jx + model.jy
    f = _core.Fleet([p.truth_spec()])
    x = np.zeros((1, TRUTH.width))
    x[0, Z] = -1.0
    x[0, TRUTH.q] = (1.0, 0.0, 0.0, 0.0)
    n = p.rotor_count
    x[0, first(TRUTH.rotors, n)] = f.hover_commands()[0]
    u = np.full((1, n), f.hover_commands()[0])
    sf, g, imp = np.zeros((1, 3)), np.zeros(1, bool), np.zeros(1)
    for _ in range(1000):
        f.step(x, u, np.zeros((1, 3)), 1e-3, sf, g, imp)
    assert abs(x[0, Z] + 1.0) < 1e-9
    assert p.sensors["position"]["rate_hz"] == 50.0 and p.sensors["gyro"]["rate_hz"] == 1000.0


def test_paper_preset_matches_the_paper():
    p = load_preset("paper")
    assert p.vehicle["mass"] == 0.125 and p.vehicle["arm_length"] == 0.05
    s = p.sensors
    assert (s["attitude"]["rate_hz"], s["heading"]["rate_hz"], s["position"]["delay_s"]) == (400.0, 100.0, 0.025)
    # MPU-6050 full scale: +-2000 deg/s, +-16 g.
    assert s["gyro"]["full_scale"] == pytest.approx(np.deg2rad(2000), rel=1e-5)
    assert s["accel"]["full_scale"] == pytest.approx(16 * 9.80665, rel=1e-5)


def test_user_file_and_errors(tmp_path):
    bad = tmp_path / "v.toml"
    bad.write_text("[vehicle]\nmass = 1.0\n")
    with pytest.raises(ValueError, match="lacks"):
        load_preset(bad)
    with pytest.raises(ValueError, match="unknown vehicle"):
        load_preset("nope")
    good = tmp_path / "mine.toml"
    src = resources.files("imuguard.vehicles").joinpath("presets", "paper.toml").read_text()
    good.write_text(src.replace("mass = 0.125", "mass = -1"))
    with pytest.raises(ValueError, match="mass"):
        load_preset(good)
    with pytest.raises(ValueError, match="unknown truth parameter"):
        load_preset("paper").truth_spec(wings=2)
