"""lifedrive.fatigue: Woehler curves, Miner variants, damage and life, gear parts."""

import math

import numpy as np
import pytest

import lifedrive
from lifedrive import fatigue


def test_woehler_cycles_and_miner_variants():
    c = fatigue.WoehlerCurve(k_1=6.6, nd_cycles=5e7, sd_mpa=1500.0, miner="original")
    assert c.cycles(1500.0) == pytest.approx(5e7)
    assert c.cycles(3000.0) == pytest.approx(5e7 * 2.0 ** -6.6)
    assert math.isinf(c.cycles(1000.0))  # no damage below the knee
    e = fatigue.WoehlerCurve(6.6, 5e7, 1500.0, miner="elementary")
    assert e.k_2 == 6.6
    assert e.cycles(1000.0) == pytest.approx(5e7 * 1.5 ** 6.6)
    h = fatigue.WoehlerCurve(6.6, 5e7, 1500.0, miner="haibach")
    assert h.k_2 == pytest.approx(2 * 6.6 - 1)


def test_vectorised_cycles_keep_shape():
    c = fatigue.WoehlerCurve(5.0, 1e6, 100.0)
    s = np.array([[100.0, 200.0], [50.0, 400.0]])
    n = c.cycles(s)
    assert n.shape == (2, 2)
    assert n[0, 1] == pytest.approx(1e6 / 32.0)


def test_damage_and_life_of_a_collective():
    c = fatigue.WoehlerCurve(5.0, 1e6, 100.0)
    d = c.damage([200.0, 100.0], [1e4, 1e5])
    assert d == pytest.approx(1e4 * 32.0 / 1e6 + 1e5 / 1e6)
    assert c.life([200.0, 100.0], [1e4, 1e5], history_length=10.0) == pytest.approx(10.0 / d)
    assert fatigue.fatigue_life(10.0, 0.5) == 20.0
    assert fatigue.service_life({"a": 3.0, "b": 2.0}) == ("b", 2.0)


def test_bad_settings_raise_with_the_rust_message():
    with pytest.raises(lifedrive.errors.InputError, match="k_1"):
        fatigue.WoehlerCurve(-1.0, 1e6, 100.0)
    with pytest.raises(ValueError, match="miner"):
        fatigue.WoehlerCurve(5.0, 1e6, 100.0, miner="bogus")
    with pytest.raises(ValueError, match="long-life slope"):
        fatigue.WoehlerCurve(5.0, 1e6, 100.0, miner="iso_long_life")
    with pytest.raises(ValueError, match=r"cycles`\[0\]"):
        fatigue.WoehlerCurve(5.0, 1e6, 100.0).damage([100.0], [np.nan])
    with pytest.raises(ValueError, match=r"class 1: `cycles` = -1 is invalid"):
        fatigue.WoehlerCurve(5.0, 1e6, 100.0).damage([100.0, 200.0], [1.0, -1.0])
    with pytest.raises(ValueError, match=r"`stress_mpa`\[1\]: `stress_mpa` = -5"):
        fatigue.WoehlerCurve(5.0, 1e6, 100.0).cycles(np.array([100.0, -5.0]))
    with pytest.raises(lifedrive.LifedriveError):
        fatigue.service_life({})


def test_gear_part_from_ron(maps_dir):
    sun = fatigue.GearPart.load(maps_dir / "st1_sun.ron")
    assert sun.name
    s = sun.contact_stress_mpa(28.0)
    assert s > 0.5 * sun.pitting_curve.sd_mpa
    # sigma_H = c sqrt(|T|)
    assert sun.contact_stress_mpa(4 * 28.0) == pytest.approx(2.0 * s, rel=1e-12)
    t = np.array([0.0, 10.0, -10.0])
    np.testing.assert_allclose(sun.contact_stress_mpa(t)[1:], sun.contact_stress_mpa(10.0))
    if sun.has_bending:
        assert sun.root_stress_mpa(28.0) > 0.0
    else:
        assert sun.root_stress_mpa(28.0) is None
    w = 20000.0 * 2 * math.pi / 60
    d = sun.damage([28.0, -15.0], [w, w], [10.0, 5.0])
    assert d["pitting"]["drive"] > d["pitting"]["coast"] > 0.0
    wider = sun.with_face_width(2 * sun_face(maps_dir))
    assert wider.contact_stress_mpa(28.0) < s


def sun_face(maps_dir):
    text = (maps_dir / "st1_sun.ron").read_text()
    import re

    return float(re.search(r"face_width_mm:\s*([0-9.]+)", text).group(1))


def test_gear_part_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.ron"):
        fatigue.GearPart.load(tmp_path / "missing.ron")
    p = tmp_path / "bad.ron"
    p.write_text("(name: 3)")
    with pytest.raises(lifedrive.errors.ParseError, match=r"bad\.ron:1"):
        fatigue.GearPart.load(p)
