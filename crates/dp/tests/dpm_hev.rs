//! DPM's HEV example (`hev.m` on JN1015) with every final-constraint method: each meets the
//! final SOC window, the fuel masses agree within a few per cent, and the DPM preset follows
//! DPM's scheme (its forward pass through the interpolated control map reports the fuel along
//! the simulation, which the backward value at the initial state approximates).

#[path = "../examples/dpm_hev/model.rs"]
#[allow(dead_code)]
mod model;

use lifedrive_dp::{
    FinalConstraint, ForwardMode, NoTerminalCost, Settings, Solver, Status, Trajectory,
};
use model::{Hev, SOC0, jn1015, problem, target};

fn run(constraint: FinalConstraint, settings: Settings, mode: ForwardMode) -> (Trajectory, f64) {
    let cycle = jn1015();
    let p = problem(61, 21)
        .unwrap()
        .with_final_constraint(constraint)
        .unwrap()
        .with_settings(settings)
        .unwrap();
    let mut solver = Solver::<Hev>::new(p, cycle.len()).unwrap();
    let mut sol = solver.solve(&Hev, &cycle, &NoTerminalCost).unwrap();
    let v0 = sol.value(0, &[SOC0]).unwrap();
    (sol.simulate(&[SOC0], mode).unwrap(), v0)
}

fn fuel(t: &Trajectory) -> f64 {
    t.stage_costs().iter().sum()
}

fn final_soc(t: &Trajectory) -> f64 {
    t.state(t.stages())[0]
}

#[test]
fn a_hard_target_with_true_infinity_names_the_level_set() {
    let cycle = jn1015();
    let p = problem(61, 21)
        .unwrap()
        .with_final_constraint(FinalConstraint::Hard(target()))
        .unwrap();
    let mut solver = Solver::<Hev>::new(p, cycle.len()).unwrap();
    let mut sol = solver.solve(&Hev, &cycle, &NoTerminalCost).unwrap();
    assert!(sol.report().dead_stage.is_some());
    assert!(sol.report().hint.is_some_and(|h| h.contains("LevelSet")));
    let t = sol.simulate(&[SOC0], ForwardMode::ValueBased).unwrap();
    assert!(matches!(t.status(), Status::Infeasible { .. }));
    assert_eq!(t.total_cost().to_bits(), 0.0f64.to_bits(), "0, not -0");
}

#[test]
fn the_cycle_is_dpms() {
    let c = jn1015();
    assert_eq!(c.len(), 661);
    let distance: f64 = c.iter().map(|s| s.speed).sum();
    assert!((distance - 4163.58).abs() < 0.01, "{distance}");
    assert_eq!(c.iter().filter(|s| s.gear == 1).count(), 264);
    assert_eq!(c.iter().filter(|s| s.speed == 0.0).count(), 208);
}

#[test]
fn every_method_meets_the_soc_window_at_a_similar_fuel_mass() {
    let (ours, v_ours) = run(
        FinalConstraint::LevelSet(target()),
        Settings::default(),
        ForwardMode::ValueBased,
    );
    let (dpm_ls, _) = run(
        FinalConstraint::LevelSet(target()),
        Settings::dpm(1000.0),
        ForwardMode::ValueBased,
    );
    let (dpm, v_dpm) = run(
        FinalConstraint::Hard(target()),
        Settings::dpm(1000.0),
        ForwardMode::InterpolatedPolicy,
    );
    // DPM's forward pass through the interpolated map does not enforce the target: it lands
    // a few 1e-9 below 0.55 here, as DPM's would.
    assert!(
        matches!(dpm.status(), Status::Solved)
            || matches!(dpm.status(), Status::TargetMissed { level } if level < 1e-7),
        "{:?}",
        dpm.status()
    );
    for (name, t) in [
        ("ours", &ours),
        ("DPM level set", &dpm_ls),
        ("DPM basic", &dpm),
    ] {
        if name != "DPM basic" {
            assert_eq!(t.status(), Status::Solved, "{name}");
        }
        assert_eq!(t.stages(), 661, "{name}");
        let s = final_soc(t);
        assert!(
            (0.55 - 1e-7..=0.56 + 1e-9).contains(&s),
            "{name}: final SOC {s}"
        );
        let f = fuel(t);
        // A small hybrid on the 4.16 km of JN1015: 120 to 140 g of fuel.
        assert!((0.1..0.15).contains(&f), "{name}: fuel {f} kg");
    }
    // The two level sets agree within 1 %; DPM's basic method pays for MyInf's blending next to
    // the narrow final window (its finite-penalty bias) with about 10 % more fuel.
    assert!((fuel(&dpm_ls) - fuel(&ours)).abs() < 0.01 * fuel(&ours));
    assert!(fuel(&dpm) > fuel(&ours) && fuel(&dpm) < 1.2 * fuel(&ours));
    // The backward values at the initial state predict the simulated fuel closely.
    assert!((v_ours - fuel(&ours)).abs() < 0.02 * fuel(&ours));
    assert!((v_dpm - fuel(&dpm)).abs() < 0.03 * fuel(&dpm));
    // DPM's map is interpolated: some applied splits lie between the grid's (step 0.1).
    let off_grid = (0..dpm.stages())
        .filter(|&k| {
            let u = dpm.control(k)[0] * 10.0;
            (u - u.round()).abs() > 1e-6
        })
        .count();
    assert!(off_grid > 0);
}
