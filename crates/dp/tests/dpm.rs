//! DPM's own numbers on its two-tank benchmark (`twostatesys.m`, Elbert et al. 2013), with the
//! DPM-compatible preset on the benchmark's 51 × 51 state and 21 × 21 control grid over 200
//! stages: the basic method (MyInf = 2, the interpolated final-cost table, DPM's forward pass
//! through the interpolated control map) gives 1.5708, the level set 1.39.

use lifedrive_dp::benchmarks::TwoTanks;
use lifedrive_dp::{
    FinalConstraint, ForwardMode, NoTerminalCost, Settings, Solver, Status, TerminalCost,
    Trajectory,
};

const STAGES: usize = 200;

fn solve(
    constraint: FinalConstraint,
    settings: Settings,
    terminal: &dyn TerminalCost,
    mode: ForwardMode,
) -> Trajectory {
    let problem = TwoTanks::problem(51, 21)
        .unwrap()
        .with_final_constraint(constraint)
        .unwrap()
        .with_settings(Settings {
            threads: Some(2),
            ..settings
        })
        .unwrap();
    let mut solver = Solver::<TwoTanks>::new(problem, STAGES).unwrap();
    let model = TwoTanks::default();
    let mut sol = solver.solve(&model, &[(); STAGES], terminal).unwrap();
    sol.simulate(&[0.0, 0.0], mode).unwrap()
}

/// DPM's level-set final cost on the two-tank grid: `gN = sum_i max(0.5 - x_i, 0)`.
fn gn(x: &[f64]) -> f64 {
    (0.5 - x[0]).max(0.0) + (0.5 - x[1]).max(0.0)
}

/// DPM's published cost of its basic method with MyInf = 2 (close to, but not, pi / 2).
#[allow(clippy::approx_constant)]
const DPM_BASIC: f64 = 1.5708;

#[test]
fn dpm_basic_with_my_inf_2_gives_1_5708() {
    let t = solve(
        FinalConstraint::Hard(TwoTanks::target()),
        Settings::dpm(2.0),
        &NoTerminalCost,
        ForwardMode::InterpolatedPolicy,
    );
    let cost = t.total_cost();
    // DPM prints 1.5708; this engine gives 1.5708307 (DPM snaps interpolation indices at 1e-8
    // of a cell, this engine at 1e-9; its further digits are not published).
    assert!((cost - DPM_BASIC).abs() < 5e-5, "DPM basic cost {cost:.9}");
    assert!(
        (cost - 1.570_830_745).abs() < 1e-6,
        "DPM basic cost {cost:.9}"
    );
}

#[test]
fn dpm_level_set_gives_1_39() {
    let t = solve(
        FinalConstraint::LevelSet(TwoTanks::target()),
        Settings::dpm(2.0),
        &gn,
        ForwardMode::ValueBased,
    );
    assert_eq!(t.status(), Status::Solved);
    let cost = t.total_cost() - t.terminal_cost();
    assert!((cost - 1.39).abs() < 1e-6, "DPM level-set cost {cost:.9}");
}
