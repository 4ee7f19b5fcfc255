//! The two-tank benchmark of Elbert et al. (2013): a known constrained optimum of 2 ln 2, which the
//! level-set method approaches on a coarse grid and the penalty methods miss.

use lifedrive_dp::benchmarks::TwoTanks;
use lifedrive_dp::{
    FinalConstraint, ForwardMode, Infeasibility, Settings, Solver, Status, TargetBox,
};

fn solve(
    nx: usize,
    nu: usize,
    constraint: FinalConstraint,
    settings: Settings,
) -> (Status, f64, f64) {
    let problem = TwoTanks::problem(nx, nu)
        .unwrap()
        .with_final_constraint(constraint)
        .unwrap()
        .with_settings(settings)
        .unwrap();
    let mut solver = Solver::<TwoTanks>::new(problem, 200).unwrap();
    let inputs = [(); 200];
    let model = TwoTanks::default();
    let mut sol = solver
        .solve(&model, &inputs, &lifedrive_dp::NoTerminalCost)
        .unwrap();
    let t = sol.simulate(&[0.0, 0.0], ForwardMode::ValueBased).unwrap();
    let last = t.final_state().unwrap();
    let final_min = last[0].min(last[1]);
    (t.status(), t.total_cost(), final_min)
}

fn target() -> TargetBox {
    TwoTanks::target()
}

#[test]
fn level_set_beats_penalties_on_the_coarse_grid() {
    let optimum = TwoTanks::OPTIMUM;
    // Half the benchmark's resolution (26 × 26 states, 11 × 11 controls, 200 stages: 16 million
    // evaluations per method) keeps the test fast; the 51 × 51 / 21 × 21 benchmark grid itself
    // runs in `benches/two_tank.rs` and `examples/two_tank/main.rs`.
    let (n, m) = (26, 11);
    let par = Settings {
        threads: Some(2),
        ..Settings::default()
    };
    let (ls_status, ls, ls_min) = solve(n, m, FinalConstraint::LevelSet(target()), par.clone());
    assert_eq!(ls_status, Status::Solved);
    assert!(
        ls_min >= 0.5 - 1e-9,
        "level set misses the target: {ls_min}"
    );
    let ls_err = (ls - optimum) / optimum;
    // On the benchmark grid the level set gives 1.3949 (DynaProg's regression locks 1.39);
    // on this one 1.4058, within 1.5 % of the analytic 2 ln 2 = 1.3863.
    assert!(
        ls_err.abs() < 0.015,
        "level set cost {ls} vs optimum {optimum}"
    );

    // DPM's default: finite MyInf = 1e4, hard target (`rift`).
    let finite = Settings {
        infeasibility: Infeasibility::Finite { penalty: 1e4 },
        ..par.clone()
    };
    let (pen_status, pen, pen_min) = solve(n, m, FinalConstraint::Hard(target()), finite);
    // True infinity with the hard target.
    let (inf_status, inf, inf_min) = solve(n, m, FinalConstraint::Hard(target()), par);
    // DPM's way lands visibly higher (the interpolation bias of a finite "infinity").
    assert_eq!(pen_status, Status::Solved);
    assert!(
        pen_min >= 0.5 - 1e-9,
        "finite penalty misses the target: {pen_min}"
    );
    let pen_err = (pen - optimum) / optimum;
    assert!(
        pen_err > 2.0 * ls_err.abs(),
        "finite penalty: {pen} is not clearly farther from {optimum} than the level set's {ls}"
    );
    // True infinity never blends, so a coarse grid loses the thin reachable funnel altogether
    // (every cell touching the target's edge is infeasible): no feasible start at all, or a
    // worse cost. Either way the level set is the method that works here.
    match inf_status {
        Status::Solved => {
            assert!(inf_min >= 0.5 - 1e-9);
            assert!((inf - optimum) / optimum > ls_err.abs());
        }
        other => assert_eq!(other, Status::InitialStateInfeasible),
    }
}
