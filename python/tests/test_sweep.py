"""lifedrive.sweep: a local process pool gives the serial table to the last digit, one job equals
the CLI's JSON, and the Ray path (marker `ray`, skipped without Ray) gives the same table.

The Ray test runs on its own with a local Ray runtime:
``pip install ./python[ray] && (cd python && pytest -q -m ray tests/test_sweep.py)``.
"""

import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from lifedrive import cycles, ems, sweep


@pytest.fixture(scope="module")
def short_cycles(tmp_path_factory):
    d = tmp_path_factory.mktemp("cycles")
    v = [1.4 * k for k in range(11)] + [14.0] * 8 + [2.0 * k for k in range(7, -1, -1)]
    a = d / "short.csv"
    cycles.from_arrays(np.array(v), step_s=1.0, name="short").save(a)
    b = d / "hill.csv"
    cycles.from_arrays(np.array(v[:20] + [10.0] * 5 + v[20:]), np.full(len(v) + 5, 0.02),
                       step_s=1.0, name="hill").save(b)
    return [str(a), str(b)]


@pytest.fixture(scope="module")
def maps_dir(request):
    return request.config.rootpath.parent / "maps" / "speed4e"


def points(short_cycles):
    dp = sweep.grid(sun_face_width_mm=[10.0, 12.5], mass_kg=[None, 1900.0], cycle=short_cycles,
                    beta=[ems.paper_beta(1), ems.paper_beta(14)])
    mpc = sweep.grid(pinion_face_width_mm=[6.5], cycle=short_cycles[:1], strategy="mpc",
                     beta=ems.paper_beta(14), predictor=["exp-decay", "hold"], m_p=[3, 5])
    return dp + mpc


def test_local_pool_equals_serial_to_the_last_digit(short_cycles, maps_dir, tmp_path):
    pts = points(short_cycles)
    assert len(sweep.jobs(pts)) == 2 * 2 * 2 + 1
    serial = sweep.run(pts, maps_dir, workers=1, progress=False)
    pooled = sweep.run(pts, maps_dir, workers=2, out=tmp_path / "sweep.csv")
    assert len(serial) == len(pts)
    assert serial == pooled  # every float equal, in the order of the points
    for p, row in zip(pts, serial):
        assert all(row[k] == v for k, v in p.items())
    # The CSV gives the same numbers back.
    assert sweep.read_csv(tmp_path / "sweep.csv") == serial
    # A design changes the life, a weight the energy.
    by = {(r["sun_face_width_mm"], r["mass_kg"], r["cycle"], r["beta"]): r for r in serial[:16]}
    c, b = short_cycles[0], ems.paper_beta(1)
    assert by[(12.5, None, c, b)]["fatigue_life_km.st1_sun"] > by[(10.0, None, c, b)]["fatigue_life_km.st1_sun"]
    assert by[(10.0, 1900.0, c, b)]["energy_kwh"] < by[(10.0, None, c, b)]["energy_kwh"]


def test_worker_threads_are_a_setting_that_does_not_change_the_results(short_cycles, maps_dir):
    pts = sweep.grid(sun_face_width_mm=[10.0, 12.5], cycle=short_cycles[:1],
                     beta=[ems.paper_beta(1), ems.paper_beta(14)])
    # Serial on all cores (the default), serial on one thread, two workers of two threads.
    default = sweep.run(pts, maps_dir, workers=1, progress=False)
    one = sweep.run(pts, maps_dir, workers=1, threads=1, progress=False)
    two = sweep.run(pts, maps_dir, workers=2, threads=2, progress=False)
    assert default == one == two
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="threads"):
            sweep.run(pts, maps_dir, workers=1, threads=bad, progress=False)


def cli(root, *args):
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "speed4e", "--"] + list(args)
    out = subprocess.run(cmd, cwd=root, check=True, capture_output=True, text=True, env=os.environ)
    return json.loads(out.stdout)


def test_one_job_equals_the_cli_json(short_cycles, maps_dir, tmp_path):
    # The design as files: the maps with the mass and the sun's face width changed.
    d = tmp_path / "design"
    shutil.copytree(maps_dir, d)
    for name, field, value in [("vehicle.ron", "mass_kg", "1900.0"),
                               ("st1_sun.ron", "face_width_mm", "12.5")]:
        text = (d / name).read_text()
        text, n = re.subn(rf"(\n\s*{field}:\s*)[0-9.]+", rf"\g<1>{value}", text, count=1)
        assert n == 1
        (d / name).write_text(text)
    root = maps_dir.parents[1]
    pts = sweep.grid(sun_face_width_mm=12.5, mass_kg=1900.0, cycle=short_cycles[0],
                     beta=[ems.paper_beta(p) for p in (1, 14)])
    rows = sweep.run(pts, maps_dir, workers=1, progress=False)
    for p, row in zip((1, 14), rows):
        want = cli(root, "dp", "--json", "--p", str(p), "--cycle", short_cycles[0],
                   "--vehicle", str(d / "vehicle.ron"))
        for k in ["distance_km", "energy_kwh", "energy_kwh_per_100km", "service_life_km",
                  "limiting_part", "shifts", "fatigue_deviation_sq", "fatigue_term",
                  "damage_ratio", "overload_steps"]:
            assert row[k] == want[k], k
        for part in ("st1_sun", "st2_pinion"):
            assert row["fatigue_life_km." + part] == want["fatigue_life_km"][part]
            assert row["damage_per_cycle." + part] == want["damage_per_cycle"][part]


def test_bad_sweeps_raise(short_cycles, maps_dir, tmp_path):
    with pytest.raises(ValueError, match="unknown sweep parameters"):
        sweep.grid(cycle=short_cycles, beta=1.0, gear_ratio=[3.0])
    with pytest.raises(ValueError, match="cycle"):
        sweep.grid(beta=1.0)
    with pytest.raises(ValueError, match="strategy"):
        sweep.grid(cycle=short_cycles, beta=1.0, strategy="greedy")
    with pytest.raises(FileNotFoundError):
        sweep.run(sweep.grid(cycle=str(tmp_path / "none.csv"), beta=1.0), maps_dir, workers=1)
    with pytest.raises(FileNotFoundError):
        sweep.run(sweep.grid(cycle=short_cycles, beta=1.0), tmp_path / "nothing", workers=1)
    with pytest.raises(ValueError, match="face_width"):
        sweep.run(sweep.grid(cycle=short_cycles[0], beta=1.0, sun_face_width_mm=-3.0), maps_dir,
                  workers=1, progress=False)
    # A design that cannot follow the cycle (a steep start up a 5 % grade on a narrow pinion):
    # an error, or rows that say so.
    hard = tmp_path / "hard.csv"
    v = [3.0 * k for k in range(7)] + [18.0] * 3
    cycles.from_arrays(np.array(v), np.full(len(v), 0.05), step_s=1.0, name="hard").save(hard)
    narrow = sweep.grid(pinion_face_width_mm=[0.5, 6.187], cycle=hard, beta=[1.0, 2.0])
    with pytest.raises(ValueError, match="static strength"):
        sweep.run(narrow, maps_dir, workers=1, progress=False)
    rows = sweep.run(narrow, maps_dir, workers=1, progress=False, on_error="record")
    assert [r["error"] is None for r in rows] == [False, False, True, True]
    assert "static strength" in rows[0]["error"] and rows[0]["energy_kwh"] is None
    assert rows[2]["energy_kwh"] > 0.0
    with pytest.raises(ValueError, match="on_error"):
        sweep.run(narrow, maps_dir, on_error="ignore")
    with pytest.raises(ValueError, match="trips_dir"):
        sweep.run(sweep.grid(cycle=short_cycles[0], beta=1.0, strategy="mpc", predictor="markov"),
                  maps_dir, workers=1, progress=False)


def test_trip_sets_are_sweep_cycles(maps_dir):
    trips = maps_dir.parents[1] / "cycles" / "real"
    train, test = sweep.trip_set(trips, "train"), sweep.trip_set(trips, "test")
    assert train and test and not set(train) & set(test)
    assert all(os.path.isfile(p) for p in train + test)
    with pytest.raises(ValueError):
        sweep.trip_set(trips, "validation")


@pytest.mark.ray
def test_ray_equals_the_local_pool(short_cycles, maps_dir, tmp_path, monkeypatch):
    pytest.importorskip("ray")
    pts = points(short_cycles)
    serial = sweep.run(pts, maps_dir, workers=1, progress=False)
    # Ray's workers import from the driver's working directory first: not python/ (the source
    # package without its native module).
    monkeypatch.chdir(tmp_path)
    assert sweep.run(pts, maps_dir, address="local", progress=False) == serial
