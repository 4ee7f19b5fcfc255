//! [`Model::candidate_controls`]: a list holding every control `prepare` accepts gives the solve
//! without the list, bit for bit, with `prepare` called for the listed controls only; a list that
//! is not strictly increasing or names a control past the grid is ignored.

use lifedrive_dp::{Axis, ForwardMode, Model, Problem, Solver};

/// One stage's input: which controls `prepare` accepts, and the list the model hands over.
struct Stage {
    accepted: Vec<bool>,
    list: Vec<u32>,
}

/// A walk on a line: the control moves the state by `(u - 3) / 2`, at a cost growing with the
/// move and the state.
struct Walk {
    /// Whether the model hands its stages' lists to the engine.
    lists: bool,
}

impl Model for Walk {
    type Input = Stage;
    type StageData = f64;

    fn prepare(&self, _k: usize, u: &[f64], w: &Stage, d: &mut f64) -> bool {
        let c = u[0] as usize;
        *d = (u[0] - 3.0).powi(2) + 0.1 * u[0];
        w.accepted.get(c).copied().unwrap_or(false)
    }

    fn candidate_controls<'a>(&self, _k: usize, w: &'a Stage) -> Option<&'a [u32]> {
        self.lists.then_some(&w.list[..])
    }

    fn step(
        &self,
        _k: usize,
        x: &[f64],
        u: &[f64],
        _w: &Stage,
        d: &f64,
        xn: &mut [f64],
    ) -> Option<f64> {
        xn[0] = x[0] + 0.5 * (u[0] - 3.0);
        Some(d + 0.2 * x[0] * x[0])
    }
}

/// The stages of a horizon of 6: controls `k % 3`, `k % 3 + 3`, ... accepted, and the list
/// `list(k, accepted)`.
fn stages(list: impl Fn(usize, &[bool]) -> Vec<u32>) -> Vec<Stage> {
    (0..6)
        .map(|k| {
            let accepted: Vec<bool> = (0..8).map(|c| c % 3 == k % 3 || c == 3).collect();
            Stage {
                list: list(k, &accepted),
                accepted,
            }
        })
        .collect()
}

/// Every value of the solve and the simulated path as bits, and the `prepare` calls.
fn solve(model: &Walk, inputs: &[Stage]) -> (Vec<u64>, u64) {
    let problem = Problem::new(
        vec![Axis::uniform("x", -4.0, 4.0, 17).unwrap()],
        vec![Axis::categorical("u", (0..8).map(f64::from).collect()).unwrap()],
    )
    .unwrap();
    let mut solver = Solver::new(problem, inputs.len()).unwrap();
    let terminal = |x: &[f64]| x[0].abs();
    let mut sol = solver.solve(model, inputs, &terminal).unwrap();
    let calls = sol.report().prepare_calls;
    let mut bits = Vec::new();
    for k in 0..inputs.len() {
        bits.extend(sol.values(k).unwrap().iter().map(|v| v.to_bits()));
    }
    let t = sol.simulate(&[2.0], ForwardMode::ValueBased).unwrap();
    bits.extend((0..=t.stages()).map(|k| t.state(k).unwrap()[0].to_bits()));
    bits.push(t.total_cost().to_bits());
    (bits, calls)
}

fn accepted_list(accepted: &[bool]) -> Vec<u32> {
    (0..accepted.len() as u32)
        .filter(|&c| accepted[c as usize])
        .collect()
}

#[test]
fn a_complete_list_gives_the_same_solve_with_fewer_prepare_calls() {
    let (all, all_calls) = solve(&Walk { lists: false }, &stages(|_, a| accepted_list(a)));
    assert_eq!(all_calls, 6 * 8);
    assert!(all.iter().any(|&v| f64::from_bits(v).is_finite() && v != 0));
    // The accepted controls only, and a superset with refused ones in it.
    let exact = stages(|_, a| accepted_list(a));
    let listed = solve(&Walk { lists: true }, &exact);
    assert_eq!(listed.0, all);
    let expected: usize = exact.iter().map(|s| s.list.len()).sum();
    assert_eq!(listed.1, expected as u64);
    assert!(listed.1 < all_calls);
    let superset = solve(
        &Walk { lists: true },
        &stages(|_, a| {
            let mut l = accepted_list(a);
            l.push(7);
            l.sort_unstable();
            l.dedup();
            l
        }),
    );
    assert_eq!(superset.0, all);
}

#[test]
fn a_list_out_of_order_or_past_the_grid_is_ignored() {
    let (all, _) = solve(&Walk { lists: false }, &stages(|_, a| accepted_list(a)));
    // Out of order (and missing controls): ignored, so every control is prepared.
    let reversed = solve(
        &Walk { lists: true },
        &stages(|_, a| accepted_list(a).into_iter().rev().collect()),
    );
    assert_eq!(reversed, (all.clone(), 6 * 8));
    let past = solve(&Walk { lists: true }, &stages(|_, _| vec![3, 8]));
    assert_eq!(past, (all.clone(), 6 * 8));
    // An incomplete list in order is used: control 3 alone is a different solve.
    let only_three = solve(&Walk { lists: true }, &stages(|_, _| vec![3]));
    assert_eq!(only_three.1, 6);
    assert_ne!(only_three.0, all);
}
