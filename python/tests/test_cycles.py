"""lifedrive.cycles: FASTSim CSV round trip, numpy construction, errors with the Rust message."""

import numpy as np
import pytest

import lifedrive
from lifedrive import cycles


def test_load_wltc(root):
    c = cycles.load(root / "cycles" / "wltc_class3b.csv")
    assert c.name == "wltc_class3b"
    assert len(c) == 1801
    assert c.step_s == 1.0
    assert isinstance(c.speed_m_s, np.ndarray) and c.speed_m_s.shape == (1801,)
    assert 23.0e3 < c.distance_m < 23.5e3


def test_save_load_round_trip_is_exact(tmp_path, root):
    c = cycles.load(root / "cycles" / "udds.csv")
    path = tmp_path / "udds_copy.csv"
    c.save(path)
    d = cycles.load(path)
    assert d.name == "udds_copy"
    np.testing.assert_array_equal(d.speed_m_s, c.speed_m_s)
    np.testing.assert_array_equal(d.grade, c.grade)
    np.testing.assert_array_equal(d.time_s, c.time_s)


def test_from_arrays():
    v = np.array([0.0, 2.0, 4.0, 4.0, 0.0])
    c = cycles.from_arrays(v, step_s=0.5, name="short")
    assert c.name == "short"
    np.testing.assert_array_equal(c.time_s, [0.0, 0.5, 1.0, 1.5, 2.0])
    np.testing.assert_array_equal(c.grade, np.zeros(5))
    assert c.duration_s == 2.0


def test_nan_speed_is_a_value_error_naming_the_sample():
    with pytest.raises(lifedrive.errors.InputError) as e:
        cycles.from_arrays(np.array([0.0, np.nan, 1.0]))
    assert isinstance(e.value, ValueError)
    assert "<memory>" in str(e.value)


def test_wrong_shape_is_a_value_error():
    with pytest.raises(ValueError, match="one-dimensional"):
        cycles.from_arrays(np.zeros((3, 2)))


def test_grade_length_mismatch():
    with pytest.raises(ValueError, match="grade"):
        cycles.from_arrays(np.zeros(4), grade=np.zeros(3))


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        cycles.load(tmp_path / "nope.csv")
    assert isinstance(e.value, lifedrive.LifedriveError)
    assert "nope.csv" in str(e.value)


def test_bad_file_names_line(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("time_seconds,speed_meters_per_second,grade\n0,0,0\n1,abc,0\n")
    with pytest.raises(lifedrive.errors.ParseError, match=r"bad\.csv:3"):
        cycles.load(p)
