//! DPM's HEV example (`hev.m` of DPM v1.1.2) as a [`Model`]: a parallel hybrid with a
//! prescribed gear on the JN1015 cycle, state of charge as the state, torque split as the
//! control, fuel mass flow (kg/s) as the stage cost. The equations and tables are DPM's, as
//! written down in the crate's "For DPM users" section; shared by the `dpm_hev` example and the
//! `tests/dpm_hev.rs` integration test.

use lifedrive_dp::{Axis, ControlBlock, DpError, Model, Problem, TargetBox};

/// One sample of the cycle: speed (m/s), acceleration (m/s²) and the prescribed gear (1..5).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Sample {
    pub(crate) speed: f64,
    pub(crate) accel: f64,
    pub(crate) gear: usize,
}

/// The JN1015 cycle of `examples/data/jn1015.csv` (661 samples at 1 s).
pub(crate) fn jn1015() -> Vec<Sample> {
    include_str!("../data/jn1015.csv")
        .lines()
        .skip(1)
        .filter_map(|line| {
            let mut f = line.split(',').skip(1).map(str::trim);
            let speed = f.next()?.parse().ok()?;
            let accel = f.next()?.parse().ok()?;
            let gear = f.next()?.parse().ok()?;
            Some(Sample { speed, accel, gear })
        })
        .collect()
}

/// The problem of `hev_main.m`: SOC on linspace(0.4, 0.7, `soc_points`), split on
/// linspace(-1, 1, `split_points`) (DPM: 61 and 21).
pub(crate) fn problem(soc_points: usize, split_points: usize) -> Result<Problem, DpError> {
    Problem::new(
        vec![Axis::uniform("soc", 0.4, 0.7, soc_points)?],
        vec![Axis::uniform("split", -1.0, 1.0, split_points)?],
    )
}

/// The initial state of charge.
pub(crate) const SOC0: f64 = 0.55;

/// The final constraint, SOC in [0.55, 0.56].
pub(crate) fn target() -> TargetBox {
    TargetBox::new(vec![0.55], vec![0.56])
}

/// The vehicle of `hev.m`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Hev;

/// The state-independent part of one stage and split: fuel rate and the motor's electrical
/// power.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Split {
    pub(crate) fuel_kg_s: f64,
    pub(crate) motor_power_w: f64,
    pub(crate) engine_torque: f64,
    pub(crate) motor_torque: f64,
}

const RATIOS: [f64; 6] = [17.0, 9.6, 6.3, 4.6, 3.7, 3.5];
const WE: [f64; 8] = [112.0, 168.0, 224.0, 280.0, 336.0, 392.0, 447.0, 503.0];
const TE0: [f64; 8] = [22.24, 22.24, 22.47, 23.37, 24.65, 27.27, 29.85, 29.77];
const ETA_E: [f64; 8] = [0.423, 0.420, 0.446, 0.445, 0.446, 0.445, 0.440, 0.423];
const TE_MAX: [f64; 8] = [129.0, 163.0, 190.0, 194.0, 197.0, 199.0, 198.0, 196.0];
const WM: [f64; 13] = [
    0.0, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0, 350.0, 400.0, 450.0, 500.0, 550.0, 600.0,
];
const TM_MAX: [f64; 13] = [
    130.0, 130.0, 130.0, 110.0, 105.0, 95.0, 80.0, 70.0, 59.0, 50.0, 40.0, 32.0, 28.0,
];
/// Motor efficiency in percent: rows ω = 0, 50, …, 600 rad/s, columns |T| = 0, 10, …, 160 N m.
const ETA_M: [[f64; 17]; 13] = [
    [
        50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50., 50.,
    ],
    [
        68., 70., 71., 71., 71., 71., 70., 70., 69., 69., 69., 68., 67., 67., 67., 67., 67.,
    ],
    [
        68., 75., 80., 81., 81., 81., 81., 81., 81., 81., 80., 80., 79., 78., 77., 76., 76.,
    ],
    [
        68., 77., 81., 85., 85., 85., 85., 85., 85., 84., 84., 83., 83., 82., 82., 80., 79.,
    ],
    [
        68., 78., 82., 87., 88., 88., 88., 88., 88., 87., 87., 86., 86., 85., 84., 83., 83.,
    ],
    [
        68., 78., 82., 88., 88., 89., 89., 89., 88., 88., 87., 85., 85., 84., 84., 84., 83.,
    ],
    [
        69., 78., 83., 87., 88., 89., 89., 88., 87., 85., 85., 84., 84., 84., 84., 84., 83.,
    ],
    [
        69., 73., 82., 86., 87., 88., 87., 86., 85., 84., 84., 84., 84., 84., 84., 84., 83.,
    ],
    [
        69., 71., 80., 83., 85., 86., 85., 85., 84., 84., 84., 84., 84., 84., 83., 83., 83.,
    ],
    [
        69., 69., 79., 82., 84., 84., 84., 84., 83., 83., 83., 83., 83., 83., 83., 82., 82.,
    ],
    [
        69., 68., 75., 81., 82., 81., 81., 81., 81., 81., 81., 80., 80., 80., 80., 80., 80.,
    ],
    [
        69., 68., 73., 80., 81., 80., 76., 76., 76., 76., 76., 76., 76., 76., 75., 75., 75.,
    ],
    [
        69., 68., 71., 75., 75., 75., 75., 75., 75., 75., 75., 75., 74., 74., 74., 74., 74.,
    ],
];
const SB: [f64; 6] = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];
const VOC: [f64; 6] = [230.0, 240.0, 245.0, 250.0, 255.0, 257.0];
const R_DIS: [f64; 6] = [1.75, 0.60, 0.40, 0.30, 0.30, 0.30];
const R_CHG: [f64; 6] = [0.35, 0.50, 0.85, 1.00, 2.00, 5.00];
const LHV_J_KG: f64 = 42.5e6;
const CAPACITY_AS: f64 = 6.0 * 3600.0;

/// Piecewise-linear interpolation in `(xs, ys)`, linearly extrapolated outside.
fn lx(xs: &[f64], ys: &[f64], z: f64) -> f64 {
    let n = xs.len();
    let i = xs[1..n - 1].partition_point(|&p| p <= z);
    let (x0, x1, y0, y1) = (xs[i], xs[i + 1], ys[i], ys[i + 1]);
    y0 + (y1 - y0) * (z - x0) / (x1 - x0)
}

/// Bilinear motor efficiency (fraction), `None` outside the table.
fn eta_m(torque_abs: f64, w: f64) -> Option<f64> {
    if !(0.0..=160.0).contains(&torque_abs) || !(0.0..=600.0).contains(&w) {
        return None;
    }
    let (tr, wr) = (torque_abs / 10.0, w / 50.0);
    let (i, j) = ((wr as usize).min(11), (tr as usize).min(15));
    let (fw, ft) = (wr - i as f64, tr - j as f64);
    let row = |r: usize| (1.0 - ft) * ETA_M[r][j] + ft * ETA_M[r][j + 1];
    Some(((1.0 - fw) * row(i) + fw * row(i + 1)) / 100.0)
}

impl Hev {
    /// Fuel rate and motor power of split `u` at sample `w`, or `None` if infeasible.
    pub(crate) fn split(&self, u: f64, w: &Sample) -> Option<Split> {
        let (ww, dww) = (w.speed / 0.3, w.accel / 0.3);
        let tw = (144.0 + 0.48 * w.speed * w.speed + 1800.0 * w.accel) * 0.3;
        let i = RATIOS[w.gear.clamp(1, 6) - 1];
        let (om, dom) = (i * ww, i * dww);
        let tg = if tw > 0.0 {
            tw / (i * 0.95)
        } else {
            tw * 0.95 / i
        };
        // u = 1 exactly (on the grid: within round-off) decouples the engine: no drag.
        let electric = (u - 1.0).abs() < 1e-12;
        let te0 = 0.14 * dom + lx(&WE, &TE0, om.clamp(112.0, 503.0));
        let tm0 = 0.03 * dom;
        let ttot = if electric { 0.0 } else { te0 } + tm0 + tg;
        let (te, tm) = if om > 0.0 {
            let te = if ttot > 0.0 { (1.0 - u) * ttot } else { 0.0 };
            (te, u * ttot)
        } else {
            (0.0, 0.0)
        };
        if (te > 0.0 && om < 100.0) || (ttot < 0.0 && tm > 0.0) {
            return None;
        }
        if te > lx(&WE, &TE_MAX, om) {
            return None;
        }
        let fuel = te * om / (lx(&WE, &ETA_E, om) * LHV_J_KG);
        let eta = if om == 0.0 { 1.0 } else { eta_m(tm.abs(), om)? };
        let tmax = lx(&WM, &TM_MAX, om);
        if (tm < 0.0 && tm < -tmax) || (tm >= 0.0 && tm > tmax) {
            return None;
        }
        let pm = if tm < 0.0 {
            om * tm * eta
        } else {
            om * tm / eta
        };
        Some(Split {
            fuel_kg_s: fuel,
            motor_power_w: pm,
            engine_torque: te,
            motor_torque: tm,
        })
    }

    /// Battery current (A) at state of charge `soc` for the motor's electrical power, or `None`
    /// if the battery cannot deliver it or the current exceeds its limit.
    pub(crate) fn current(&self, soc: f64, pm: f64) -> Option<f64> {
        Battery::at(soc).current(pm)
    }
}

/// The battery's state-of-charge-dependent terms: computed once per state by
/// [`Model::step_block`], for all the splits at that state.
struct Battery {
    voc: f64,
    r_dis: f64,
    r_chg: f64,
}

impl Battery {
    fn at(soc: f64) -> Self {
        Self {
            voc: lx(&SB, &VOC, soc),
            r_dis: lx(&SB, &R_DIS, soc),
            r_chg: lx(&SB, &R_CHG, soc),
        }
    }

    /// [`Hev::current`] at this state of charge.
    fn current(&self, pm: f64) -> Option<f64> {
        let voc = self.voc;
        let (r, eta_c, limit) = if pm > 0.0 {
            (self.r_dis, 1.0, 100.0)
        } else {
            (self.r_chg, 0.9, 125.0)
        };
        let disc = voc * voc - 4.0 * r * pm;
        if disc < 0.0 {
            return None;
        }
        let ib = eta_c * (voc - disc.sqrt()) / (2.0 * r);
        (ib.abs() <= limit).then_some(ib)
    }
}

impl Model for Hev {
    type Input = Sample;
    type StageData = Split;

    fn prepare(&self, _k: usize, u: &[f64], w: &Sample, d: &mut Split) -> bool {
        match self.split(u[0], w) {
            Some(s) => {
                *d = s;
                true
            }
            None => false,
        }
    }

    fn step(
        &self,
        _k: usize,
        x: &[f64],
        _u: &[f64],
        _w: &Sample,
        d: &Split,
        x_next: &mut [f64],
    ) -> Option<f64> {
        self.advance(x[0], d, x_next).map(|(fuel, _)| fuel)
    }

    // The battery's terms depend on the state only: once per state, not once per split.
    const STEP_BLOCKS: bool = true;

    fn step_block(
        &self,
        _k: usize,
        x: &[f64],
        _w: &Sample,
        controls: &ControlBlock<'_, Split>,
        x_next: &mut [f64],
        costs: &mut [f64],
    ) {
        let soc = x[0];
        let battery = Battery::at(soc);
        for ((d, xn), cost) in controls
            .stage_data()
            .zip(x_next.iter_mut())
            .zip(costs.iter_mut())
        {
            *cost = match battery.current(d.motor_power_w) {
                Some(ib) => {
                    *xn = soc - ib / CAPACITY_AS;
                    d.fuel_kg_s
                }
                None => f64::INFINITY,
            };
        }
    }

    fn step_and_record(
        &self,
        _k: usize,
        x: &[f64],
        _u: &[f64],
        _w: &Sample,
        d: &Split,
        x_next: &mut [f64],
        s: &mut [f64],
    ) -> Option<f64> {
        // The battery current of the step is recorded as computed, not computed again.
        let (fuel, ib) = self.advance(x[0], d, x_next)?;
        s[0] = d.engine_torque;
        s[1] = d.motor_torque;
        s[2] = d.motor_power_w;
        s[3] = ib;
        Some(fuel)
    }

    fn signal_names(&self) -> &[&str] {
        &[
            "engine_torque_nm",
            "motor_torque_nm",
            "motor_power_w",
            "battery_current_a",
        ]
    }
}

impl Hev {
    /// The state-coupled part of a step: the next SOC into `x_next`, and the fuel mass flow
    /// (kg/s) with the battery current (A), or `None` if the battery cannot deliver.
    fn advance(&self, soc: f64, d: &Split, x_next: &mut [f64]) -> Option<(f64, f64)> {
        let ib = self.current(soc, d.motor_power_w)?;
        // No Ts: hev.m assumes 1-s steps, and so does its fuel mass (kg/s summed over 1-s steps).
        x_next[0] = soc - ib / CAPACITY_AS;
        Some((d.fuel_kg_s, ib))
    }
}
