"""lifedrive.ems: the Python DP and MPC equal `speed4e dp --json` / `speed4e mpc --json` to the
last digit on a short cycle (the CLI is run from the test through cargo)."""

import json
import os
import subprocess

import numpy as np
import pytest

import lifedrive
from lifedrive import cycles, ems

KEYS = [
    "strategy", "cycle", "beta", "distance_km", "energy_kwh", "energy_kwh_per_100km",
    "damage_per_cycle", "fatigue_life_km", "service_life_km", "limiting_part", "shifts",
    "fatigue_deviation_sq", "damage_ratio",
]


@pytest.fixture(scope="module")
def short_cycle(tmp_path_factory):
    # Accelerate to 50 km/h, cruise, brake to rest (the ems crate's README cycle), 1-s samples.
    v = [1.4 * k for k in range(11)] + [14.0] * 8 + [2.0 * k for k in range(7, -1, -1)]
    c = cycles.from_arrays(np.array(v), step_s=1.0, name="short")
    path = tmp_path_factory.mktemp("cycle") / "short.csv"
    c.save(path)
    return path


@pytest.fixture(scope="module")
def study(request):
    root = request.config.rootpath.parent
    return root, ems.Ems.load(root / "maps" / "speed4e")


def cli(root, *args):
    cmd = ["cargo", "run", "--quiet", "--release", "-p", "speed4e", "--"] + list(args)
    out = subprocess.run(cmd, cwd=root, check=True, capture_output=True, text=True, env=os.environ)
    return json.loads(out.stdout)


def test_dp_equals_the_cli_json(study, short_cycle):
    root, s = study
    tables = s.stage_tables(cycles.load(short_cycle))
    for p in (1, 14):
        r = s.dp(tables, ems.paper_beta(p))
        want = cli(root, "dp", "--json", "--p", str(p), "--cycle", str(short_cycle))
        got = r.to_dict()
        for k in KEYS:
            assert got[k] == want[k], k
        traj = r.trajectory()
        assert traj["gear"].shape == (len(tables),)
        assert traj["battery_power_w"].dtype == np.float64


# Every summary key of `speed4e dp --json` but the wall-clock times and the memory plan (its
# budget depends on the machine).
TIMES = {"runtime_s", "tables_s", "memory"}

CONVENTIONS = [
    {},
    {"miner": "haibach", "static": "iso-method-b", "flanks": "summed-flanks",
     "beta_scaling": "per-second", "static_limits": "best-admissible"},
    {"miner": "original", "flanks": "worse-flank", "static_limits": "ignore"},
]


def flags(settings):
    out = []
    for k, v in settings.items():
        out += ["--" + k.replace("_", "-"), v]
    return out


@pytest.mark.parametrize("settings", CONVENTIONS, ids=["default", "haibach-b-summed", "original-worse"])
def test_conventions_equal_the_cli_json(study, short_cycle, settings):
    root, _ = study
    s = ems.Ems.load(root / "maps" / "speed4e", **settings)
    r = s.dp(s.stage_tables(cycles.load(short_cycle)), ems.paper_beta(14))
    want = cli(root, "dp", "--json", "--p", "14", "--cycle", str(short_cycle), *flags(settings))
    got = r.to_dict()
    for k in set(want) - TIMES:
        assert got[k] == want[k], k
    assert got["conventions"] == s.settings["conventions"]
    assert set(got["parts"]["st1_sun"]) >= {"pitting", "bending", "limiting_mode"}


def test_bad_convention_names_the_flag(maps_dir):
    with pytest.raises(lifedrive.errors.InputError, match="`miner` is \"palmgren\""):
        ems.Ems.load(maps_dir, miner="palmgren")
    with pytest.raises(lifedrive.errors.InputError, match="static_limits"):
        ems.Ems.load(maps_dir, static_limits="sometimes")
    with pytest.raises(ValueError, match="em1_step_nm"):
        ems.Ems.load(maps_dir, em1_step_nm=0.0)


def test_dp_sweep_equals_single_solves(study, short_cycle):
    _, s = study
    tables = s.stage_tables(cycles.load(short_cycle))
    betas = [ems.paper_beta(1), ems.paper_beta(14)]
    sweep = s.dp_sweep(tables, betas)
    for b, r in zip(betas, sweep):
        one = s.dp(tables, b)
        assert r.beta == b
        assert r.energy_kwh == one.energy_kwh
        assert r.service_life_km == one.service_life_km


@pytest.mark.parametrize("predictor", ["exp-decay", "hold", "perfect"])
def test_mpc_equals_the_cli_json(study, short_cycle, predictor):
    root, s = study
    tables = s.stage_tables(cycles.load(short_cycle))
    r = s.mpc(tables, ems.paper_beta(14), prediction_horizon=5, predictor=predictor)
    want = cli(
        root, "mpc", "--json", "--p", "14", "--horizon", "5", "--predictor", predictor,
        "--cycle", str(short_cycle),
    )
    got = r.to_dict()
    for k in KEYS + ["fallbacks"]:
        assert got[k] == want[k], k


def test_ems_errors(study, tmp_path):
    _, s = study
    with pytest.raises(FileNotFoundError):
        ems.Ems.load(tmp_path)
    with pytest.raises(lifedrive.errors.InputError, match="predictor"):
        s.mpc(s.stage_tables(cycles.from_arrays(np.zeros(5))), 1.0, predictor="crystal-ball")
    with pytest.raises(ValueError, match="beta"):
        s.dp(s.stage_tables(cycles.from_arrays(np.zeros(5))), float("nan"))
    with pytest.raises(ValueError):
        ems.paper_beta(99)


def replay_and_loop(s, cycle, beta, **options):
    """`Ems.mpc` (the Rust controller replaying the cycle) and a Python plant loop stepping
    `Speed4eController` over the cycle's measured steps."""
    replay = s.mpc(s.stage_tables(cycle), beta, **options).trajectory()
    steps = cycle.steps()
    n = len(steps["speed_m_s"])
    ctrl = ems.Speed4eController(s, beta, step_s=cycle.step_s, steps=n, **options)
    commands = []
    for k in range(n):
        cmd = ctrl.step(steps["speed_m_s"][k], steps["acceleration_m_s2"][k], steps["grade"][k])
        assert cmd.step == k and ctrl.next_step == k + 1
        assert ctrl.gear == cmd.gear
        commands.append(cmd)
    return replay, commands


@pytest.mark.parametrize("predictor, m_c", [
    ("exp-decay", 1), ("hold", 3), ("constant-acceleration", 1), ("decaying-acceleration", 2),
])
def test_python_plant_loop_gives_the_rust_controller_commands(study, short_cycle, predictor, m_c):
    _, s = study
    replay, commands = replay_and_loop(
        s, cycles.load(short_cycle), ems.paper_beta(14),
        prediction_horizon=5, control_horizon=m_c, predictor=predictor,
    )
    assert [c.control for c in commands] == replay["control"].astype(int).tolist()
    assert [c.gear for c in commands] == replay["gear"].astype(int).tolist()
    np.testing.assert_array_equal([c.em1_torque_nm for c in commands], replay["em1_torque_nm"])
    statuses = {c.status for c in commands}
    assert statuses <= {"solved", "planned", "fallback", "target_missed"}
    if m_c > 1:
        assert "planned" in statuses
        assert all(c.horizon == 0 for c in commands if c.status == "planned")
    assert all(c.solve_s >= 0.0 and c.to_dict()["control"] == c.control for c in commands)


def test_python_plant_loop_gives_the_cli_trajectory(study, short_cycle, tmp_path):
    root, s = study
    _, commands = replay_and_loop(s, cycles.load(short_cycle), ems.paper_beta(14), prediction_horizon=5)
    path = tmp_path / "mpc.csv"
    cli(root, "mpc", "--json", "--p", "14", "--horizon", "5", "--cycle", str(short_cycle),
        "--trajectory", str(path))
    import csv

    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(commands)
    assert [int(r["control"]) for r in rows] == [c.control for c in commands]
    assert [float(r["em1_torque_nm"]) for r in rows] == [c.em1_torque_nm for c in commands]


def test_controller_errors(study):
    _, s = study
    with pytest.raises(lifedrive.errors.InputError, match="predictor"):
        ems.Speed4eController(s, 1.0, predictor="crystal-ball")
    with pytest.raises(ValueError, match="trips_dir"):
        ems.Speed4eController(s, 1.0, predictor="markov")
    with pytest.raises(ValueError, match="beta"):
        ems.Speed4eController(s, float("nan"))
    with pytest.raises(ValueError):
        ems.Speed4eController(s, 1.0, prediction_horizon=0)
    ctrl = ems.Speed4eController(s, 1.0, prediction_horizon=3)
    with pytest.raises(ValueError):
        ctrl.step(float("nan"), 0.0)
    # The controller goes on after a refused step.
    assert ctrl.step(5.0, 0.5).step == 0
    # A perfect preview needs the future: its step is refused with the engine's message.
    with pytest.raises(lifedrive.errors.LifedriveError):
        ems.Speed4eController(s, 1.0, predictor="perfect").step(5.0, 0.5)
    ctrl.start(steps=1)
    ctrl.step(5.0, 0.5)
    with pytest.raises(lifedrive.errors.LifedriveError):
        ctrl.step(5.0, 0.5)  # past the run's length


def test_trained_predictors_equal_the_cli_json(study, short_cycle):
    root, s = study
    tables = s.stage_tables(cycles.load(short_cycle))
    r = s.mpc(tables, ems.paper_beta(14), prediction_horizon=5, predictor="arx",
              trips_dir=root / "cycles" / "real")
    want = cli(root, "mpc", "--json", "--p", "14", "--horizon", "5", "--predictor", "arx",
               "--cycle", str(short_cycle))
    got = r.to_dict()
    for k in KEYS + ["fallbacks"]:
        assert got[k] == want[k], k


def test_sensitivity_equals_the_cli_json(study, short_cycle):
    root, s = study
    got = s.sensitivity(cycles.load(short_cycle))
    want = cli(root, "sensitivity", "--json", "--cycle", str(short_cycle))
    assert len(got["sets"]) == 16
    assert got["sets"] == want["sets"]
    assert got["closest_to_paper"] == want["closest_to_paper"]
    assert got["threads"] >= 1 and got["seconds"] > 0.0


def test_knobs_change_the_design(study, short_cycle):
    _, s = study
    k = s.knobs
    assert set(k) == {"mass_kg", "sun_face_width_mm", "pinion_face_width_mm"}
    wider = s.with_knobs(sun_face_width_mm=k["sun_face_width_mm"] * 1.2)
    assert wider.knobs["sun_face_width_mm"] == k["sun_face_width_mm"] * 1.2
    assert wider.knobs["mass_kg"] == k["mass_kg"]
    tables = s.stage_tables(cycles.load(short_cycle))
    wide_tables = wider.stage_tables(cycles.load(short_cycle))
    b = ems.paper_beta(1)
    assert wider.dp(wide_tables, b).to_dict()["fatigue_life_km"]["st1_sun"] > \
        s.dp(tables, b).to_dict()["fatigue_life_km"]["st1_sun"]
    with pytest.raises(ValueError):
        s.with_knobs(mass_kg=-1.0)


def test_an_unfollowable_step_is_an_error_or_driven_and_counted(maps_dir):
    # 6 m/s to 14 m/s in one second at step 4: more wheel torque than the motors give.
    speeds = np.array([0.0, 0.0, 2.0, 4.0, 6.0, 14.0, 14.0, 14.0, 14.0])
    launch = cycles.Cycle.from_arrays(speeds, name="launch")
    strict = ems.Ems.load(maps_dir)
    with pytest.raises(lifedrive.errors.LifedriveError, match="step 4"):
        strict.stage_tables(launch)
    driving = ems.Ems.load(maps_dir, on_unfollowable="drive")
    r = driving.dp(driving.stage_tables(launch), ems.paper_beta(14))
    d = r.to_dict()
    assert d["on_unfollowable"] == "Drive"
    assert d["undelivered"]["steps"] == 1
    assert d["undelivered"]["max_torque_nm"] > 0.0 and d["undelivered"]["energy_j"] > 0.0
    with pytest.raises(lifedrive.errors.InputError, match="on_unfollowable"):
        ems.Ems.load(maps_dir, on_unfollowable="skip")
