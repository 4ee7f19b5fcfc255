"""lifedrive.dp: the vectorised numpy model against the Rust model, options, and errors."""

import sys
import pathlib

import numpy as np
import pytest

import lifedrive
from lifedrive import dp

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "examples"))
import two_tanks  # noqa: E402  (python/examples/two_tanks.py)


@pytest.mark.parametrize(
    "constraint, final",
    [
        ("level_set", dp.level_set([0.5, 0.5], [1.0, 1.0])),
        ("hard", dp.hard([0.5, 0.5], [1.0, 1.0])),
    ],
)
@pytest.mark.parametrize("forward", ["value", "policy"])
def test_numpy_two_tanks_gives_the_rust_cost(constraint, final, forward):
    # A small grid over the full 2 s; the same problem as the Rust benchmark model.
    problem = dp.Problem(
        states=[dp.Axis.uniform("x1", 0.0, 1.0, 11), dp.Axis.uniform("x2", 0.0, 1.0, 11)],
        controls=[dp.Axis.uniform("u1", 0.0, 1.0, 5), dp.Axis.uniform("u2", 0.0, 1.0, 5)],
        final_constraint=final,
    )
    res = dp.solve(two_tanks.two_tanks, problem, horizon=200, x0=[0.0, 0.0], forward=forward)
    ref = dp.two_tanks_rust(11, 5, 200, two_tanks.TS, constraint, forward=forward)
    assert res.status == ref.status
    assert res.total_cost == ref.total_cost  # to the last digit
    np.testing.assert_array_equal(res.states, ref.states)
    np.testing.assert_array_equal(res.controls, ref.controls)
    assert res.evaluations == ref.evaluations
    # Once per backward stage on the grid, once per forward stage at the actual state.
    assert res.python_calls <= 2 * 200


def test_finite_penalty_matches_rust():
    problem = dp.Problem(
        states=[dp.Axis.uniform("x1", 0.0, 1.0, 11), dp.Axis.uniform("x2", 0.0, 1.0, 11)],
        controls=[dp.Axis.uniform("u1", 0.0, 1.0, 5), dp.Axis.uniform("u2", 0.0, 1.0, 5)],
        final_constraint=dp.hard([0.5, 0.5], [1.0, 1.0]),
        infeasibility_penalty=1e4,
    )
    res = dp.solve(two_tanks.two_tanks, problem, horizon=50, x0=[0.0, 0.0])
    ref = dp.two_tanks_rust(11, 5, 50, two_tanks.TS, "hard", infeasibility_penalty=1e4)
    assert res.total_cost == ref.total_cost
    assert res.status == ref.status


def integrator_problem(**kw):
    return dp.Problem([dp.Axis.uniform("x", -2.0, 2.0, 41)], [dp.Axis.uniform("u", -1.0, 1.0, 21)], **kw)


def test_scalar_integrator_with_inputs_and_infeasibility():
    # x' = x + u - w, cost u^2 + x^2, u > 0.5 forbidden at even stages.
    w = np.linspace(0.0, 0.1, 10)

    def model(k, x, u, w):
        assert x[0].shape == (41, 1) or x[0].shape == (1, 1)
        assert u[0].shape == (1, 21)
        bad = (u[0] > 0.5) & (k % 2 == 0)
        return (x[0] + u[0] - w[0],), u[0] ** 2 + x[0] ** 2, np.broadcast_to(bad, (x[0].shape[0], 21))

    res = dp.solve(model, integrator_problem(), horizon=10, x0=[1.0], inputs=[w])
    assert res.status == "solved"
    assert res.states.shape == (11, 1) and res.controls.shape == (10, 1)
    assert all(res.controls[k, 0] <= 0.5 for k in range(0, 10, 2))
    np.testing.assert_allclose(res.states[1:, 0], res.states[:-1, 0] + res.controls[:, 0] - w)
    d = res.to_dict()
    assert d["status"] == "solved" and len(d["stage_costs"]) == 10
    assert d["total_cost"] == pytest.approx(sum(d["stage_costs"]) + d["terminal_cost"])


def test_model_exception_propagates():
    def model(k, x, u, w):
        if k == 3:
            raise RuntimeError("boom at three")
        return (x[0] + u[0],), u[0] ** 2, None

    with pytest.raises(RuntimeError, match="boom at three"):
        dp.solve(model, integrator_problem(), horizon=6, x0=[0.0])


def test_model_nan_is_a_model_error_naming_the_stage():
    def model(k, x, u, w):
        cost = np.where(u[0] > 0.9, np.nan, u[0] ** 2) + 0 * x[0]
        return (x[0] + u[0],), cost, None

    with pytest.raises(lifedrive.errors.ModelError, match="stage"):
        dp.solve(model, integrator_problem(), horizon=4, x0=[0.0])


def test_model_wrong_shape_is_a_model_error():
    def model(k, x, u, w):
        return (x[0] + u[0],), np.zeros(7), None

    with pytest.raises(lifedrive.errors.ModelError, match=r"does not broadcast"):
        dp.solve(model, integrator_problem(), horizon=4, x0=[0.0])


def test_model_wrong_state_count():
    def model(k, x, u, w):
        return (x[0] + u[0], x[0]), u[0] ** 2, None

    with pytest.raises(ValueError, match="2 arrays for 1 states"):
        dp.solve(model, integrator_problem(), horizon=4, x0=[0.0])


def test_bad_input_from_python():
    with pytest.raises(ValueError, match="x0"):
        dp.solve(lambda *a: None, integrator_problem(), horizon=4, x0=[np.nan])
    with pytest.raises(ValueError, match="forward"):
        dp.solve(lambda *a: None, integrator_problem(), horizon=4, x0=[0.0], forward="sideways")
    with pytest.raises(ValueError, match=r"inputs\[0\]"):
        dp.solve(lambda *a: None, integrator_problem(), horizon=4, x0=[0.0], inputs=[np.zeros(3)])
    with pytest.raises(lifedrive.errors.InputError):
        dp.Axis.uniform("x", 1.0, 0.0, 5)
    with pytest.raises(ValueError):
        dp.Problem([dp.Axis.uniform("x", 0, 1, 3)], [], final_constraint=dp.hard([0, 0], [1, 1]))
    with pytest.raises(ValueError, match="storage"):
        integrator_problem(storage="tape")


def test_categorical_state_and_policy_only_storage():
    # A gear state 0/1/2 following a gear command, shift cost 1, target gear 2 at the end.
    def model(k, x, u, w):
        shift = np.where(x[0] == u[0], 0.0, 1.0)
        return (np.broadcast_to(u[0], shift.shape),), shift + 0.1 * u[0], None

    problem = dp.Problem(
        [dp.Axis.categorical("gear", [0.0, 1.0, 2.0])],
        [dp.Axis.categorical("cmd", [0.0, 1.0, 2.0])],
        final_constraint=dp.hard([2.0], [2.0]),
        storage="policy_only",
    )
    res = dp.solve(model, problem, horizon=5, x0=[0.0], forward="policy")
    assert res.status == "solved"
    assert res.states[-1, 0] == 2.0
    # Stay in gear 0 for free, shift once at the last stage: 1 + 0.1 * 2.
    np.testing.assert_array_equal(res.controls[:, 0], [0.0, 0.0, 0.0, 0.0, 2.0])
    assert res.total_cost == pytest.approx(1.2)


def test_dpm_hev_example_runs_and_keeps_its_constraints():
    import hev  # python/examples/hev.py

    v, a, g = hev.cycle()
    assert len(v) == 661
    n = 161  # up to the second stop
    assert v[n - 1] == 0.0
    problem = dp.Problem(
        [dp.Axis.uniform("soc", 0.4, 0.7, 61)],
        [dp.Axis.uniform("split", -1.0, 1.0, 21)],
        final_constraint=dp.level_set([0.55], [0.56]),
        renormalise=True,
    )
    res = dp.solve(hev.hev, problem, horizon=n, x0=[0.55], inputs=[v[:n], a[:n], g[:n]])
    assert res.status == "solved"
    assert 0.55 - 1e-9 <= res.states[-1, 0] <= 0.56 + 1e-9
    assert res.total_cost > 0.0  # some fuel is burnt
    assert res.total_cost == pytest.approx(res.stage_costs.sum(), rel=1e-12)
    # Every applied step is feasible at the actual state and reproduces the model's next state.
    for k in range(n):
        (xn,), cost, bad = hev.hev(k, (res.states[k:k + 1, :1],), (res.controls[k:k + 1, :1],), (v[k], a[k], g[k]))
        assert not bad.any()
        assert xn[0, 0] == res.states[k + 1, 0]
        assert cost[0, 0] == res.stage_costs[k]


@pytest.mark.parametrize(
    "constraint, final, forward",
    [
        # DPM's `none` (MyInf outside the target) value-based and with DPM's interpolated
        # policy (controls off the grid, the model called at them), and its `LevelSet`.
        ("hard", dp.hard([0.5, 0.5], [1.0, 1.0]), "value"),
        ("hard", dp.hard([0.5, 0.5], [1.0, 1.0]), "interpolated_policy"),
        ("level_set", dp.level_set([0.5, 0.5], [1.0, 1.0]), "value"),
    ],
)
def test_numpy_two_tanks_with_the_dpm_preset_gives_the_rust_preset_cost(constraint, final, forward):
    problem = dp.Problem(
        states=[dp.Axis.uniform("x1", 0.0, 1.0, 11), dp.Axis.uniform("x2", 0.0, 1.0, 11)],
        controls=[dp.Axis.uniform("u1", 0.0, 1.0, 5), dp.Axis.uniform("u2", 0.0, 1.0, 5)],
        final_constraint=final,
        infeasibility_penalty=1e4,
        preset="dpm",
    )
    res = dp.solve(two_tanks.two_tanks, problem, horizon=200, x0=[0.0, 0.0], forward=forward)
    ref = dp.two_tanks_rust(
        11, 5, 200, two_tanks.TS, constraint, infeasibility_penalty=1e4, forward=forward, preset="dpm"
    )
    assert res.status == ref.status
    assert res.total_cost == ref.total_cost  # to the last digit
    np.testing.assert_array_equal(res.states, ref.states)
    np.testing.assert_array_equal(res.controls, ref.controls)


def test_level_set_and_terminal_overrides():
    final = dp.level_set([0.5, 0.5], [1.0, 1.0])
    axes = dict(
        states=[dp.Axis.uniform("x1", 0.0, 1.0, 11), dp.Axis.uniform("x2", 0.0, 1.0, 11)],
        controls=[dp.Axis.uniform("u1", 0.0, 1.0, 5), dp.Axis.uniform("u2", 0.0, 1.0, 5)],
        final_constraint=final,
    )
    ours = dp.solve(two_tanks.two_tanks, dp.Problem(**axes), horizon=50, x0=[0.0, 0.0])
    dpm_ls = dp.solve(
        two_tanks.two_tanks,
        dp.Problem(**axes, level_set_variant="dpm", terminal="grid_table", infeasibility_penalty=1e4),
        horizon=50, x0=[0.0, 0.0],
    )
    assert np.isfinite(ours.total_cost) and np.isfinite(dpm_ls.total_cost)
    with pytest.raises(lifedrive.errors.InputError, match="level_set_variant"):
        dp.Problem(**axes, level_set_variant="dynaprog")
    with pytest.raises(lifedrive.errors.InputError, match="terminal"):
        dp.Problem(**axes, terminal="somewhere")
    with pytest.raises(lifedrive.errors.InputError, match="MyInf"):
        dp.Problem(**axes, preset="dpm")
    with pytest.raises(lifedrive.errors.InputError, match="forward"):
        dp.solve(two_tanks.two_tanks, dp.Problem(**axes), horizon=5, x0=[0.0, 0.0], forward="sideways")
    # The Rust reference runs DPM's interpolated policy: a forward pass of its own (on the
    # full JN1015 it misses the target by interpolation, as DPM's basic method can).
    interpolated = dp.hev_rust("dpm_preset_hard")
    value = dp.hev_rust("dpm_preset_hard_value")
    assert value.status == "solved"
    assert interpolated.total_cost != value.total_cost


@pytest.mark.parametrize("method", [
    "level_set", "level_set_strict", "dpm_myinf", "hard",
    "dpm_preset_level_set", "dpm_preset_hard", "dpm_preset_hard_value",
])
def test_numpy_hev_gives_the_rust_hev_example_cost(method):
    import hev  # python/examples/hev.py

    v, a, g = hev.cycle()
    n = 161  # up to the second stop: short enough for CI
    res = dp.solve(hev.hev, hev.problem(method), horizon=n, x0=[0.55],
                   inputs=[v[:n], a[:n], g[:n]], forward=hev.FORWARD[method])
    ref = dp.hev_rust(method, stages=n)
    assert res.status == ref.status
    assert res.total_cost == pytest.approx(ref.total_cost, rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(res.states, ref.states, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("method", [
    "dpm_preset_boundary_line", "dpm_preset_boundary_line_fixed",
    "boundary_line_reachability", "boundary_line_fixed",
])
def test_numpy_hev_boundary_line_gives_the_rust_hev_example_cost(method):
    import hev  # python/examples/hev.py

    v, a, g = hev.cycle()
    # The boundary line calls the model at every line state (and, on a moving grid, at every
    # node): a shorter stretch than the other methods keeps CI's time.
    n = 61
    res = dp.solve(hev.hev, hev.problem(method), horizon=n, x0=[0.55],
                   inputs=[v[:n], a[:n], g[:n]], forward=hev.FORWARD[method])
    ref = dp.hev_rust(method, stages=n)
    assert res.status == ref.status == "solved"
    assert res.total_cost == pytest.approx(ref.total_cost, rel=1e-9, abs=1e-12)
    np.testing.assert_allclose(res.states, ref.states, rtol=1e-9, atol=1e-12)


def test_boundary_line_options_are_checked():
    with pytest.raises(lifedrive.errors.InputError, match="lines"):
        dp.FinalConstraint.boundary_line([0.55], [0.56], lines="guess")
    with pytest.raises(lifedrive.errors.InputError, match="grid"):
        dp.FinalConstraint.boundary_line([0.55], [0.56], grid="wobbly")
    # Two states: the method is for one state only (the Rust crate's error).
    with pytest.raises(lifedrive.errors.InputError, match="one"):
        dp.Problem([dp.Axis.uniform("a", 0, 1, 3), dp.Axis.uniform("b", 0, 1, 3)],
                   [dp.Axis.uniform("u", 0, 1, 3)],
                   final_constraint=dp.FinalConstraint.boundary_line([0.5, 0.5], [1, 1]))


def _small_tanks(final=None, **kw):
    return dp.Problem(
        states=[dp.Axis.uniform("x1", 0.0, 1.0, 11), dp.Axis.uniform("x2", 0.0, 1.0, 11)],
        controls=[dp.Axis.uniform("u1", 0.0, 1.0, 5), dp.Axis.uniform("u2", 0.0, 1.0, 5)],
        final_constraint=final, **kw,
    )


def test_terminal_cost_callback_equals_the_cost_folded_into_the_last_stage():
    h = 60

    def terminal(x):
        return 2.0 * (x[0] - 0.8) ** 2 + np.abs(x[1] - 0.6)

    def folded(k, x, u, w):
        xn, cost, bad = two_tanks.two_tanks(k, x, u, w)
        return xn, cost + terminal(xn) if k == h - 1 else cost, bad

    res = dp.solve(two_tanks.two_tanks, _small_tanks(), horizon=h, x0=[0.0, 0.0], terminal=terminal)
    ref = dp.solve(folded, _small_tanks(), horizon=h, x0=[0.0, 0.0])
    assert res.status == ref.status == "solved"
    # The controls are used (the terminal cost pulls the tanks up), and the terminal cost is
    # reported apart from the stage costs.
    assert res.controls.max() > 0
    assert res.terminal_cost == pytest.approx(terminal(res.states[-1]), rel=1e-12)
    assert res.total_cost == pytest.approx(ref.total_cost, rel=1e-12)
    np.testing.assert_allclose(res.states, ref.states, rtol=0, atol=1e-12)
    # A bad terminal callback raises with its own message.
    with pytest.raises(lifedrive.errors.ModelError, match="terminal"):
        dp.solve(two_tanks.two_tanks, _small_tanks(), horizon=3, x0=[0.0, 0.0],
                 terminal=lambda x: np.zeros(3))
    with pytest.raises(ZeroDivisionError):
        dp.solve(two_tanks.two_tanks, _small_tanks(), horizon=3, x0=[0.0, 0.0],
                 terminal=lambda x: 1 / 0)


def test_recorded_signals_follow_the_forward_pass():
    def model(k, x, u, w):
        xn, cost, bad = two_tanks.two_tanks(k, x, u, w)
        return xn, cost, bad, (u[0] * u[1] + 0.0 * x[0], xn[0] - x[0])

    res = dp.solve(model, _small_tanks(dp.level_set([0.5, 0.5], [1.0, 1.0])), horizon=200,
                   x0=[0.0, 0.0], signals=["inflow_1", "rise_1"])
    assert res.status == "solved"
    assert res.signal_names == ["inflow_1", "rise_1"]
    assert res.signals.shape == (200, 2)
    np.testing.assert_allclose(res.signals[:, 0], res.controls[:, 0] * res.controls[:, 1], atol=1e-15)
    np.testing.assert_allclose(res.signals[:, 1], np.diff(res.states[:, 0]), atol=1e-12)
    assert res.to_dict()["signal_names"] == ["inflow_1", "rise_1"]
    # Without signals a model returns three outputs; asked for signals it must return them.
    with pytest.raises(lifedrive.errors.ModelError, match="signals"):
        dp.solve(two_tanks.two_tanks, _small_tanks(), horizon=3, x0=[0.0, 0.0], signals=["s"])


def test_target_tolerance_and_memory_limit_are_settings():
    final = dp.hard([0.5, 0.5], [1.0, 1.0])
    with pytest.raises(lifedrive.errors.InputError, match="max_memory_bytes|memory"):
        dp.solve(two_tanks.two_tanks, _small_tanks(final, max_memory_bytes=1000), horizon=200,
                 x0=[0.0, 0.0])
    with pytest.raises(lifedrive.errors.InputError, match="target_tolerance"):
        _small_tanks(final, target_tolerance=-1.0)

    def integrator(k, x, u, w):
        return (x[0] + u[0],), u[0] + 0.0 * x[0], None

    def problem(**kw):
        # Three steps of at most 0.15 end at 0.45 at best: 0.05 short of the target.
        return dp.Problem([dp.Axis.uniform("x", 0.0, 1.0, 21)], [dp.Axis.uniform("u", 0.0, 0.15, 4)],
                          final_constraint=dp.hard([0.5], [1.0]), **kw)

    strict = dp.solve(integrator, problem(), horizon=3, x0=[0.0])
    loose = dp.solve(integrator, problem(target_tolerance=0.06), horizon=3, x0=[0.0])
    assert strict.status != "solved"
    assert loose.status == "solved"
    assert loose.states[-1, 0] == pytest.approx(0.45)


def test_per_stage_bounds_move_the_grids_as_an_axis_of_those_bounds_would():
    def integrator(k, x, u, w):
        return (x[0] + u[0],), (u[0] - w[0]) ** 2 + 0.1 * x[0] ** 2, None

    h = 12
    w = np.linspace(0.0, 0.3, h)

    def problem(x_lo, x_hi, u_lo, u_hi):
        return dp.Problem([dp.Axis.uniform("x", x_lo, x_hi, 41)], [dp.Axis.uniform("u", u_lo, u_hi, 9)],
                          final_constraint=dp.level_set([0.5], [0.7]))

    # Constant bounds inside the axes equal axes of those bounds, to the last digit.
    moved = dp.solve(integrator, problem(-1.0, 2.0, -1.0, 1.0), horizon=h, x0=[0.0], inputs=[w],
                     state_bounds=lambda k: ([-0.5], [1.5]),
                     control_bounds=lambda k, w: ([-0.2], [0.4]))
    plain = dp.solve(integrator, problem(-0.5, 1.5, -0.2, 0.4), horizon=h, x0=[0.0], inputs=[w])
    assert moved.status == plain.status == "solved"
    assert moved.total_cost == plain.total_cost
    np.testing.assert_array_equal(moved.states, plain.states)
    np.testing.assert_array_equal(moved.controls, plain.controls)

    # Bounds that vary per stage (the control bound reads the stage's input): every control
    # lies in its stage's bounds.
    def u_bounds(k, w):
        return [0.0], [0.05 + w[0]]

    varying = dp.solve(integrator, problem(-0.5, 1.5, -1.0, 1.0), horizon=h, x0=[0.0], inputs=[w],
                       control_bounds=u_bounds)
    assert varying.status == "solved"
    assert np.all(varying.controls[:, 0] >= -1e-12)
    assert np.all(varying.controls[:, 0] <= 0.05 + w + 1e-12)

    # A bad bounds callback raises with the stage named.
    with pytest.raises(lifedrive.errors.InputError, match="control_bounds"):
        dp.solve(integrator, problem(-0.5, 1.5, -1.0, 1.0), horizon=h, x0=[0.0], inputs=[w],
                 control_bounds=lambda k, w: 0.3)
