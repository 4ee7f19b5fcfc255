//! Linear-quadratic regulation of a double integrator: the DP cost converges to the Riccati
//! optimum as the grid is refined.
//!
//! Run with `cargo run --release -p lifedrive-dp-examples --example lq`.

use std::error::Error;

use lifedrive_dp::{Axis, ForwardMode, Model, Problem, Solver};

const DT: f64 = 0.2;
const STAGES: usize = 10;

/// A 2 x 2 matrix, row-major (the example needs no linear-algebra crate).
type M2 = [[f64; 2]; 2];

fn mul(a: &M2, b: &M2) -> M2 {
    let mut c = [[0.0; 2]; 2];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, cij) in row.iter_mut().enumerate() {
            *cij = a[i][0] * b[0][j] + a[i][1] * b[1][j];
        }
    }
    c
}

fn transpose(a: &M2) -> M2 {
    [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
}

/// `x' M x`.
fn quad(m: &M2, x: [f64; 2]) -> f64 {
    let mx = [
        m[0][0] * x[0] + m[0][1] * x[1],
        m[1][0] * x[0] + m[1][1] * x[1],
    ];
    x[0] * mx[0] + x[1] * mx[1]
}

/// `x' = A x + B u` with `A = [1 dt; 0 1]`, `B = [dt²/2; dt]`, cost `(x'Qx + u'Ru) dt`.
struct DoubleIntegrator {
    a: M2,
    b: [f64; 2],
    q: M2,
    r: f64,
    qf: M2,
}

impl DoubleIntegrator {
    fn new() -> Self {
        Self {
            a: [[1.0, DT], [0.0, 1.0]],
            b: [0.5 * DT * DT, DT],
            q: [[DT, 0.0], [0.0, 0.5 * DT]],
            r: 0.1 * DT,
            qf: [[2.0, 0.0], [0.0, 1.0]],
        }
    }

    /// The Riccati recursion backwards from `P_N = Qf`: the optimal cost from `x0` is `x0' P_0 x0`.
    /// With one input, `P <- Q + A'PA - A'Pb (r + b'Pb)^-1 b'PA`.
    fn riccati(&self, stages: usize) -> M2 {
        let (a, b) = (&self.a, self.b);
        let mut p = self.qf;
        for _ in 0..stages {
            let pb = [
                p[0][0] * b[0] + p[0][1] * b[1],
                p[1][0] * b[0] + p[1][1] * b[1],
            ];
            let bpb = self.r + b[0] * pb[0] + b[1] * pb[1];
            // A' P b, a column.
            let apb = [
                a[0][0] * pb[0] + a[1][0] * pb[1],
                a[0][1] * pb[0] + a[1][1] * pb[1],
            ];
            let apa = mul(&transpose(a), &mul(&p, a));
            for i in 0..2 {
                for j in 0..2 {
                    p[i][j] = self.q[i][j] + apa[i][j] - apb[i] * apb[j] / bpb;
                }
            }
        }
        p
    }
}

impl Model for DoubleIntegrator {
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
        let a = &self.a;
        xn[0] = a[0][0] * x[0] + a[0][1] * x[1] + self.b[0] * u[0];
        xn[1] = a[1][0] * x[0] + a[1][1] * x[1] + self.b[1] * u[0];
        Some(quad(&self.q, [x[0], x[1]]) + self.r * u[0] * u[0])
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let model = DoubleIntegrator::new();
    let exact = quad(&model.riccati(STAGES), [1.0, 0.0]);
    println!("Riccati optimum from x0 = (1, 0) over {STAGES} stages: {exact:.6}");
    println!(
        "{:>8} {:>8} {:>12} {:>12} {:>10} {:>12}",
        "states", "controls", "V_0(x0)", "simulated", "error %", "evaluations"
    );
    for (n, m) in [(11, 11), (21, 21), (41, 41), (81, 81), (161, 81)] {
        let problem = Problem::new(
            vec![
                Axis::uniform("position", -1.5, 1.5, n)?,
                Axis::uniform("velocity", -2.0, 2.0, n)?,
            ],
            vec![Axis::uniform("force", -4.0, 4.0, m)?],
        )?;
        let mut solver = Solver::<DoubleIntegrator>::new(problem, STAGES)?;
        let qf = model.qf;
        let terminal = move |x: &[f64]| quad(&qf, [x[0], x[1]]);
        let mut sol = solver.solve(&model, &[(); STAGES], &terminal)?;
        let v0 = sol.value(0, &[1.0, 0.0])?;
        let evaluations = sol.report().evaluations;
        let t = sol.simulate(&[1.0, 0.0], ForwardMode::ValueBased)?;
        let sim = t.total_cost();
        println!(
            "{:>8} {:>8} {v0:>12.6} {sim:>12.6} {:>10.4} {evaluations:>12}",
            format!("{n}x{n}"),
            m,
            100.0 * (sim - exact) / exact,
        );
    }
    Ok(())
}
