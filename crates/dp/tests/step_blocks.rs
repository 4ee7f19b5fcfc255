//! A model that opts into [`Model::step_block`] solves to the same bits as the per-control
//! loop: blocks of controls, the feasibility filter and the level set change nothing.

use lifedrive_dp::benchmarks::{Inflow, TwoTanks};
use lifedrive_dp::{
    ControlBlock, FinalConstraint, ForwardMode, Model, NoTerminalCost, Settings, Solver,
};

/// The two tanks, stepped in blocks (the default `step_block`, which calls `step`), with
/// some controls infeasible at some states so that blocks mix feasible and infeasible ones.
struct Blocked(TwoTanks);

/// The two tanks with the same infeasible controls, stepped one control at a time.
struct Single(TwoTanks);

fn cut(x: &[f64], u: &[f64]) -> bool {
    x[0] + u[0] > 1.7
}

impl Model for Single {
    type Input = ();
    type StageData = Inflow;
    fn prepare(&self, k: usize, u: &[f64], w: &(), d: &mut Inflow) -> bool {
        self.0.prepare(k, u, w, d)
    }
    fn step(
        &self,
        k: usize,
        x: &[f64],
        u: &[f64],
        w: &(),
        d: &Inflow,
        xn: &mut [f64],
    ) -> Option<f64> {
        if cut(x, u) {
            return None;
        }
        self.0.step(k, x, u, w, d, xn)
    }
}

impl Model for Blocked {
    type Input = ();
    type StageData = Inflow;
    const STEP_BLOCKS: bool = true;
    fn prepare(&self, k: usize, u: &[f64], w: &(), d: &mut Inflow) -> bool {
        self.0.prepare(k, u, w, d)
    }
    fn step(
        &self,
        k: usize,
        x: &[f64],
        u: &[f64],
        w: &(),
        d: &Inflow,
        xn: &mut [f64],
    ) -> Option<f64> {
        Single(self.0).step(k, x, u, w, d, xn)
    }
}

fn solve<M: Model<Input = ()>>(
    m: &M,
    constraint: FinalConstraint,
    settings: Settings,
) -> (Vec<u64>, Vec<u64>) {
    // 7 x 7 = 49 controls: a full block of 32 and a partial one.
    let problem = TwoTanks::problem(11, 7)
        .unwrap()
        .with_final_constraint(constraint)
        .unwrap()
        .with_settings(settings)
        .unwrap();
    let mut solver = Solver::new(problem, 30).unwrap();
    let mut sol = solver.solve(m, &[(); 30], &NoTerminalCost).unwrap();
    let mut values = Vec::new();
    for k in 0..30 {
        values.extend(sol.values(k).unwrap().iter().map(|v| v.to_bits()));
    }
    let t = sol.simulate(&[0.0, 0.0], ForwardMode::ValueBased).unwrap();
    let mut path: Vec<u64> = (0..=t.stages())
        .flat_map(|k| t.state(k).unwrap().to_vec())
        .map(f64::to_bits)
        .collect();
    path.push(t.total_cost().to_bits());
    (values, path)
}

#[test]
fn blocks_give_the_per_control_bits_for_every_final_constraint() {
    let target = TwoTanks::target();
    for (constraint, settings) in [
        (
            FinalConstraint::LevelSet(target.clone()),
            Settings::default(),
        ),
        (
            FinalConstraint::LevelSet(target.clone()),
            Settings::dpm(2.0),
        ),
        (FinalConstraint::Hard(target.clone()), Settings::dpm(2.0)),
        (
            FinalConstraint::Hard(target.clone()),
            Settings {
                threads: Some(2),
                ..Settings::default()
            },
        ),
    ] {
        let m = TwoTanks::new(0.05);
        let single = solve(&Single(m), constraint.clone(), settings.clone());
        let blocked = solve(&Blocked(m), constraint, settings);
        assert_eq!(single, blocked);
        assert!(single.0.iter().any(|&v| f64::from_bits(v).is_finite()));
    }
}

#[test]
fn a_control_block_checks_its_tables() {
    let data = [Inflow::default(); 3];
    let u = [0.0, 0.5, 1.0];
    assert!(ControlBlock::new(&[0, 2], &u, 1, &data).is_some());
    assert!(ControlBlock::new(&[3], &u, 1, &data).is_none());
    assert!(ControlBlock::new(&[0], &u, 2, &data).is_none());
    let block = ControlBlock::new(&[2, 0], &u, 1, &data).unwrap();
    let values: Vec<f64> = block.iter().map(|(u, _)| u[0]).collect();
    assert_eq!(values, [1.0, 0.0]);
    assert_eq!(block.stage_data().count(), 2);
    assert_eq!(block.len(), 2);
}

/// The two tanks stepped one control at a time: the benchmark's `step` alone, without its own
/// `step_block`.
struct Plain(TwoTanks);

impl Model for Plain {
    type Input = ();
    type StageData = Inflow;
    fn prepare(&self, k: usize, u: &[f64], w: &(), d: &mut Inflow) -> bool {
        self.0.prepare(k, u, w, d)
    }
    fn step(
        &self,
        k: usize,
        x: &[f64],
        u: &[f64],
        w: &(),
        d: &Inflow,
        xn: &mut [f64],
    ) -> Option<f64> {
        self.0.step(k, x, u, w, d, xn)
    }
}

#[test]
fn the_benchmarks_own_blocks_give_its_steps_bits() {
    let target = TwoTanks::target();
    for (constraint, settings) in [
        (
            FinalConstraint::LevelSet(target.clone()),
            Settings::default(),
        ),
        (
            FinalConstraint::LevelSet(target.clone()),
            Settings::dpm(2.0),
        ),
        (FinalConstraint::Hard(target.clone()), Settings::dpm(2.0)),
    ] {
        let m = TwoTanks::new(0.05);
        let plain = solve(&Plain(m), constraint.clone(), settings.clone());
        let own = solve(&m, constraint, settings);
        assert_eq!(plain, own);
        assert!(plain.0.iter().any(|&v| f64::from_bits(v).is_finite()));
    }
    // And directly, at a state off the grid, for every control of a partial block.
    let m = TwoTanks::default();
    let (u, mut data) = ([0.0, 0.3, 0.7, 1.0, 1.0, 0.2], [Inflow::default(); 3]);
    for (c, d) in data.iter_mut().enumerate() {
        assert!(m.prepare(0, &u[2 * c..2 * c + 2], &(), d));
    }
    let block = ControlBlock::new(&[2, 0, 1], &u, 2, &data).unwrap();
    let x = [0.123_456_789, 0.987_654_321];
    let (mut xs, mut costs) = ([0.0; 6], [0.0; 3]);
    m.step_block(0, &x, &(), &block, &mut xs, &mut costs);
    for (j, (uc, d)) in block.iter().enumerate() {
        let mut xn = [0.0; 2];
        let cost = m.step(0, &x, uc, &(), d, &mut xn).unwrap();
        assert_eq!(cost.to_bits(), costs[j].to_bits());
        assert_eq!(
            xn.map(f64::to_bits),
            [xs[2 * j].to_bits(), xs[2 * j + 1].to_bits()]
        );
    }
}
