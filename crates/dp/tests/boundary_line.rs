//! The boundary-line method on a problem whose lines are known exactly: `x' = x + u` with
//! `u` in [-1, 1] and the target [9.5, 10.5] after 10 stages, so the lower line of stage `k` is
//! `9.5 - (10 - k)` (full throttle all the way) and the upper `10.5 + (10 - k)`, with the cost
//! `u^2 = 1` per stage along either.

use lifedrive_dp::benchmarks::TwoTanks;
use lifedrive_dp::{
    Axis, BoundaryLine, DpError, FinalConstraint, ForwardMode, LineGrid, LineMethod, Model,
    NoTerminalCost, Problem, Solver, Status, TargetBox,
};

const N: usize = 10;

struct Walk;

impl Model for Walk {
    type Input = ();
    type StageData = ();
    fn step(
        &self,
        _k: usize,
        x: &[f64],
        u: &[f64],
        _w: &(),
        _d: &(),
        xn: &mut [f64],
    ) -> Option<f64> {
        xn[0] = x[0] + u[0];
        Some(u[0] * u[0])
    }
}

fn line(lines: LineMethod, grid: LineGrid) -> FinalConstraint {
    FinalConstraint::BoundaryLine(BoundaryLine {
        target: TargetBox::new(vec![9.5], vec![10.5]),
        lines,
        grid,
    })
}

const INVERTED: LineMethod = LineMethod::InvertedModel {
    tolerance: 1e-9,
    max_iterations: 5,
};
const BISECTION: LineMethod = LineMethod::Reachability {
    tolerance: 1e-9,
    max_iterations: 60,
};

fn problem(constraint: FinalConstraint) -> Problem {
    Problem::new(
        vec![Axis::uniform("x", 0.0, 20.0, 41).unwrap()],
        vec![Axis::uniform("u", -1.0, 1.0, 5).unwrap()],
    )
    .unwrap()
    .with_final_constraint(constraint)
    .unwrap()
}

#[test]
fn the_lines_are_the_exact_extremes_with_their_costs() {
    for method in [INVERTED, BISECTION] {
        for grid in [LineGrid::Fixed, LineGrid::Moving] {
            let mut solver = Solver::<Walk>::new(problem(line(method, grid)), N).unwrap();
            let sol = solver.solve(&Walk, &[(); N], &NoTerminalCost).unwrap();
            assert_eq!(sol.report().line_unconverged, 0);
            for k in 0..=N {
                let (lo, hi) = sol.boundary_line(k).unwrap();
                let left = (N - k) as f64;
                let (want_lo, want_hi) = (9.5 - left, 10.5 + left);
                // Inside the grid [0, 20] a line is active and exact; outside, the grid's
                // bound takes over.
                assert_eq!(lo.active, want_lo > 0.0, "{method:?} stage {k}");
                assert_eq!(hi.active, want_hi < 20.0, "{method:?} stage {k}");
                if lo.active {
                    assert!((lo.state - want_lo).abs() < 1e-6, "{method:?} {k}: {lo:?}");
                    assert!((lo.cost - left).abs() < 1e-9, "{method:?} {k}: {lo:?}");
                    // Full throttle: the last control of the grid.
                    assert_eq!(lo.control, (k < N).then_some(4));
                } else {
                    assert_eq!(lo.state, 0.0);
                }
                if hi.active {
                    assert!((hi.state - want_hi).abs() < 1e-6, "{method:?} {k}: {hi:?}");
                    assert!((hi.cost - left).abs() < 1e-9, "{method:?} {k}: {hi:?}");
                    assert_eq!(hi.control, (k < N).then_some(0));
                }
                if grid == LineGrid::Moving {
                    // The grid spans the lines, widened by the line tolerance.
                    let pts = sol.grid_points(k, 0).unwrap();
                    assert!((pts[0] - lo.state).abs() <= 1e-9 + 1e-12, "stage {k}");
                    assert!((pts[40] - hi.state).abs() <= 1e-9 + 1e-12, "stage {k}");
                }
            }
            assert!(sol.boundary_line(N + 1).is_none());
        }
    }
}

#[test]
fn the_optimum_meets_the_target_on_fixed_and_moving_grids() {
    // From 0: nine full steps and one half step, cost 9.25, the exact optimum on this grid.
    for method in [INVERTED, BISECTION] {
        for grid in [LineGrid::Fixed, LineGrid::Moving] {
            for mode in [ForwardMode::ValueBased, ForwardMode::InterpolatedPolicy] {
                let mut solver = Solver::<Walk>::new(problem(line(method, grid)), N).unwrap();
                let mut sol = solver.solve(&Walk, &[(); N], &NoTerminalCost).unwrap();
                let t = sol.simulate(&[0.0], mode).unwrap();
                assert_eq!(t.status(), Status::Solved, "{method:?} {grid:?} {mode:?}");
                let x = t.final_state().unwrap()[0];
                assert!(
                    (9.5 - 1e-9..=10.5 + 1e-9).contains(&x),
                    "{grid:?} {mode:?}: {x}"
                );
                if grid == LineGrid::Fixed {
                    assert!((t.total_cost() - 9.25).abs() < 1e-9, "{mode:?}");
                } else {
                    // The moving grid's nodes are off the lattice the optimum walks on; its
                    // interpolated cost-to-go can pick a worse split, never a better one.
                    assert!(
                        t.total_cost() >= 9.25 - 1e-9,
                        "{mode:?}: {}",
                        t.total_cost()
                    );
                    assert!(
                        t.total_cost() <= 10.0 + 1e-9,
                        "{mode:?}: {}",
                        t.total_cost()
                    );
                }
                // Every state of the trajectory lies between the lines of its stage.
                for k in 0..=N {
                    let (lo, hi) = sol.boundary_line(k).unwrap();
                    let x = t.state(k).unwrap()[0];
                    assert!(
                        x >= lo.state - 1e-9 && x <= hi.state + 1e-9,
                        "stage {k}: {x}"
                    );
                }
            }
        }
    }
}

#[test]
fn a_state_below_the_lower_line_cannot_reach_the_target() {
    let mut solver = Solver::<Walk>::new(problem(line(INVERTED, LineGrid::Fixed)), N).unwrap();
    let mut sol = solver.solve(&Walk, &[(); N], &NoTerminalCost).unwrap();
    // Stage 1's lower line is 0.5: from 0.25, nine stages of full throttle end at 9.25.
    assert_eq!(sol.value(1, &[0.25]).unwrap(), f64::INFINITY);
    assert_eq!(sol.value(1, &[0.5]).unwrap(), 9.0);
    let mut t = lifedrive_dp::Trajectory::new();
    sol.simulate_from(1, &[0.25], ForwardMode::ValueBased, usize::MAX, &mut t)
        .unwrap();
    assert_eq!(t.status(), Status::InitialStateInfeasible);
}

#[test]
fn more_than_one_continuous_state_is_refused() {
    let two = TwoTanks::problem(5, 3).unwrap();
    let err = two
        .with_final_constraint(FinalConstraint::BoundaryLine(BoundaryLine::dpm(
            TwoTanks::target(),
        )))
        .unwrap_err();
    assert_eq!(
        err,
        DpError::BoundaryLineStates {
            states: 2,
            continuous: 2
        }
    );
    assert!(err.to_string().contains("LevelSet"), "{err}");
    let gear = Problem::new(
        vec![Axis::categorical("gear", vec![0.0, 1.0]).unwrap()],
        vec![Axis::uniform("u", 0.0, 1.0, 2).unwrap()],
    )
    .unwrap();
    let err = gear
        .with_final_constraint(FinalConstraint::BoundaryLine(BoundaryLine::dpm(
            TargetBox::new(vec![1.0], vec![1.0]),
        )))
        .unwrap_err();
    assert!(matches!(
        err,
        DpError::BoundaryLineStates { continuous: 0, .. }
    ));
    let bad = FinalConstraint::BoundaryLine(BoundaryLine {
        lines: LineMethod::InvertedModel {
            tolerance: 0.0,
            max_iterations: 5,
        },
        ..BoundaryLine::dpm(TargetBox::new(vec![9.5], vec![10.5]))
    });
    let err = Problem::new(
        vec![Axis::uniform("x", 0.0, 20.0, 41).unwrap()],
        vec![Axis::uniform("u", -1.0, 1.0, 5).unwrap()],
    )
    .unwrap()
    .with_final_constraint(bad)
    .unwrap_err();
    assert!(matches!(err, DpError::Setting { .. }), "{err}");
}

#[test]
fn next_to_a_line_the_cost_to_go_is_interpolated_towards_its_cost() {
    // A grid of step 1: stage 1's lower line, 0.5, lies between the infeasible node 0 and
    // node 1. Between them the value is blended with the line's cost, never with node 0's
    // infinity.
    let problem = Problem::new(
        vec![Axis::uniform("x", 0.0, 20.0, 21).unwrap()],
        vec![Axis::uniform("u", -1.0, 1.0, 5).unwrap()],
    )
    .unwrap()
    .with_final_constraint(line(INVERTED, LineGrid::Fixed))
    .unwrap();
    let mut solver = Solver::<Walk>::new(problem, N).unwrap();
    let sol = solver.solve(&Walk, &[(); N], &NoTerminalCost).unwrap();
    let (lo, _) = sol.boundary_line(1).unwrap();
    assert!((lo.state - 0.5).abs() < 1e-12 && (lo.cost - 9.0).abs() < 1e-12);
    assert_eq!(sol.values(1).unwrap()[0], f64::INFINITY);
    let v1 = sol.value(1, &[1.0]).unwrap();
    assert!(v1.is_finite());
    for (x, w) in [(0.5, 0.0), (0.6, 0.2), (0.75, 0.5)] {
        let v = sol.value(1, &[x]).unwrap();
        assert!((v - ((1.0 - w) * 9.0 + w * v1)).abs() < 1e-12, "{x}: {v}");
    }
    assert_eq!(sol.value(1, &[0.4]).unwrap(), f64::INFINITY);
}
