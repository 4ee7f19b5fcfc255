//! DPM's HEV example (`hev.m` on JN1015) with every final-constraint method: each meets the
//! final SOC window, the fuel masses agree within a few per cent, and the DPM preset follows
//! DPM's scheme (its forward pass through the interpolated control map reports the fuel along
//! the simulation, which the backward value at the initial state approximates).

#[path = "../examples/dpm_hev/model.rs"]
#[allow(dead_code)]
mod model;

use lifedrive_dp::{
    BoundaryLine, FinalConstraint, ForwardMode, LineGrid, LineMethod, NoTerminalCost, Settings,
    Solver, Status, Trajectory,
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
    t.final_state().unwrap()[0]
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
            let u = dpm.control(k).unwrap()[0] * 10.0;
            (u - u.round()).abs() > 1e-6
        })
        .count();
    assert!(off_grid > 0);
}

fn boundary(lines: LineMethod, grid: LineGrid) -> FinalConstraint {
    FinalConstraint::BoundaryLine(BoundaryLine {
        lines,
        grid,
        ..BoundaryLine::dpm(target())
    })
}

const DPM_LINES: LineMethod = LineMethod::InvertedModel {
    tolerance: 1e-8,
    max_iterations: 5,
};

#[test]
fn the_boundary_line_meets_the_window_at_the_level_set_fuel_mass() {
    let (ours, _) = run(
        FinalConstraint::LevelSet(target()),
        Settings::default(),
        ForwardMode::ValueBased,
    );
    let reachability = LineMethod::Reachability {
        tolerance: 1e-8,
        max_iterations: 40,
    };
    let cases = [
        (
            DPM_LINES,
            LineGrid::Moving,
            Settings::dpm(1000.0),
            ForwardMode::InterpolatedPolicy,
        ),
        (
            DPM_LINES,
            LineGrid::Fixed,
            Settings::dpm(1000.0),
            ForwardMode::InterpolatedPolicy,
        ),
        (
            DPM_LINES,
            LineGrid::Moving,
            Settings::default(),
            ForwardMode::ValueBased,
        ),
        (
            reachability,
            LineGrid::Fixed,
            Settings::default(),
            ForwardMode::ValueBased,
        ),
    ];
    for (lines, grid, settings, mode) in cases {
        let name = format!("{lines:?} {grid:?} {mode:?}");
        let (t, v0) = run(boundary(lines, grid), settings, mode);
        // DPM's interpolated map may end a round-off below the window, as its basic method does.
        assert!(
            t.status() == Status::Solved
                || matches!(t.status(), Status::TargetMissed { level } if level < 1e-7),
            "{name}: {:?}",
            t.status()
        );
        assert_eq!(t.stages(), 661, "{name}");
        let s = final_soc(&t);
        assert!(
            (0.55 - 1e-7..=0.56 + 1e-7).contains(&s),
            "{name}: final SOC {s}"
        );
        // The lines remove the finite penalty's blending next to the window (DPM's basic
        // method pays about 10 % for it): the fuel mass is the level set's within 3 %.
        let (f, f_ls) = (fuel(&t), fuel(&ours));
        eprintln!("{name}: {:.3} g, J_0 {:.3} g", f * 1e3, v0 * 1e3);
        assert!(
            (f - f_ls).abs() < 0.03 * f_ls,
            "{name}: {f} kg against {f_ls} kg"
        );
        assert!((v0 - f).abs() < 0.02 * f, "{name}: J_0 {v0} against {f}");
    }
}

#[test]
fn the_lines_bracket_every_constraint_meeting_trajectory() {
    let cycle = jn1015();
    let trajectories = [
        run(
            FinalConstraint::LevelSet(target()),
            Settings::default(),
            ForwardMode::ValueBased,
        )
        .0,
        run(
            FinalConstraint::LevelSet(target()),
            Settings::dpm(1000.0),
            ForwardMode::ValueBased,
        )
        .0,
        run(
            boundary(
                LineMethod::Reachability {
                    tolerance: 1e-9,
                    max_iterations: 60,
                },
                LineGrid::Fixed,
            ),
            Settings::default(),
            ForwardMode::ValueBased,
        )
        .0,
    ];
    let mut lines = Vec::new();
    for method in [
        DPM_LINES,
        LineMethod::Reachability {
            tolerance: 1e-9,
            max_iterations: 60,
        },
    ] {
        let p = problem(61, 21)
            .unwrap()
            .with_final_constraint(boundary(method, LineGrid::Fixed))
            .unwrap();
        let mut solver = Solver::<Hev>::new(p, cycle.len()).unwrap();
        let sol = solver.solve(&Hev, &cycle, &NoTerminalCost).unwrap();
        let stage_lines: Vec<_> = (0..=cycle.len())
            .map(|k| sol.boundary_line(k).unwrap())
            .collect();
        lines.push(stage_lines);
    }
    // The reachability lines are the extremes to within their tolerance: every trajectory that
    // meets the window stays between them.
    for t in &trajectories {
        assert_eq!(t.status(), Status::Solved);
        for (k, (lo, hi)) in lines[1].iter().enumerate() {
            let x = t.state(k).unwrap()[0];
            assert!(
                lo.state <= x + 1e-9 && x <= hi.state + 1e-9,
                "stage {k}: {x} {lo:?} {hi:?}"
            );
        }
    }
    // DPM's inversion lies inside them: it drops a control that is infeasible at the next
    // line's state (here the battery's current limit near full charge) though it is feasible
    // a little higher, so its upper line can sit up to 6e-4 (an eighth of a cell) below the
    // true one. Elsewhere both agree to the tolerances.
    let mut apart = 0;
    for (k, ((a_lo, a_hi), (b_lo, b_hi))) in lines[0].iter().zip(&lines[1]).enumerate() {
        assert!(
            a_lo.state >= b_lo.state - 1e-6,
            "stage {k}: {a_lo:?} {b_lo:?}"
        );
        assert!(
            a_hi.state <= b_hi.state + 1e-6,
            "stage {k}: {a_hi:?} {b_hi:?}"
        );
        assert!(
            b_hi.state - a_hi.state < 1e-3,
            "stage {k}: {a_hi:?} {b_hi:?}"
        );
        assert!(
            (a_lo.state - b_lo.state).abs() < 1e-6,
            "stage {k}: {a_lo:?} {b_lo:?}"
        );
        assert!(a_lo.state <= a_hi.state, "stage {k}");
        apart += usize::from(b_hi.state - a_hi.state > 1e-6);
    }
    assert!(apart > 0 && apart < 100, "{apart}");
    let (lo, hi) = lines[0][cycle.len()];
    assert_eq!((lo.state, hi.state), (0.55, 0.56));
    assert!(lines[0][0].0.state < 0.55 && lines[0][0].1.state > 0.56);
}

#[test]
fn the_block_step_equals_the_per_split_step_bit_for_bit() {
    use lifedrive_dp::{ControlBlock, Model};
    let cycle = jn1015();
    let p = problem(61, 21).unwrap();
    let splits: Vec<f64> = p.controls()[0].points().to_vec();
    let mut checked = 0;
    for w in cycle.iter().step_by(37) {
        let mut data = Vec::new();
        let mut values = Vec::new();
        for &u in &splits {
            let mut d = Default::default();
            if Hev.prepare(0, &[u], w, &mut d) {
                data.push(d);
                values.push(u);
            }
        }
        let indices: Vec<u32> = (0..data.len() as u32).collect();
        for soc in [0.40, 0.5123, 0.55, 0.6, 0.7] {
            let mut x_next = vec![f64::NAN; data.len()];
            let mut costs = vec![f64::NAN; data.len()];
            let block = ControlBlock::new(&indices, &values, 1, &data).unwrap();
            Hev.step_block(0, &[soc], w, &block, &mut x_next, &mut costs);
            for (j, d) in data.iter().enumerate() {
                let mut xn = [f64::NAN];
                let want = Hev.step(0, &[soc], &[values[j]], w, d, &mut xn);
                assert_eq!(want.unwrap_or(f64::INFINITY).to_bits(), costs[j].to_bits());
                if want.is_some() {
                    assert_eq!(xn[0].to_bits(), x_next[j].to_bits());
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 100, "{checked}");
}
