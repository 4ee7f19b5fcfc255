//! The counterparts of the paper's Figs. 4-9, each an SVG with the CSV of the series it plots.

use std::path::Path;

use anyhow::{Context, Result};
use lifedrive_ems::EmsResult;
use lifedrive_fatigue::GearPart;
use plotters::chart::SeriesLabelPosition::{MiddleRight, UpperLeft, UpperRight};
use plotters::style::RGBColor;

use crate::plot::{Axis, Series, Style, chart, figure};
use crate::reproduce::{Study, write};

/// A figure written: its files (relative to the output directory) and what it shows.
#[derive(Debug, Clone)]
pub(crate) struct Written {
    pub(crate) svg: String,
    pub(crate) csv: String,
    pub(crate) what: String,
}

const RED: RGBColor = RGBColor(214, 39, 40);
const BLUE: RGBColor = RGBColor(31, 119, 180);
const GREEN: RGBColor = RGBColor(44, 160, 44);
const ORANGE: RGBColor = RGBColor(255, 127, 14);
const PURPLE: RGBColor = RGBColor(148, 103, 189);
const GREY: RGBColor = RGBColor(110, 110, 110);
const BLACK: RGBColor = RGBColor(0, 0, 0);

/// A CSV table: header and rows of numbers or words.
struct Table {
    header: Vec<&'static str>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn new(header: &[&'static str]) -> Self {
        Self {
            header: header.to_vec(),
            rows: Vec::new(),
        }
    }

    fn push(&mut self, row: Vec<String>) {
        self.rows.push(row);
    }

    fn write(&self, path: &Path) -> Result<()> {
        let mut w = csv::Writer::from_path(path)
            .with_context(|| format!("{}: cannot create", path.display()))?;
        w.write_record(&self.header)
            .and_then(|()| self.rows.iter().try_for_each(|r| w.write_record(r)))
            .and_then(|()| w.flush().map_err(csv::Error::from))
            .with_context(|| format!("{}: cannot write", path.display()))
    }
}

fn s(v: f64) -> String {
    v.to_string()
}

fn save(out: &Path, name: &str, svg: &str, table: &Table, what: &str) -> Result<Written> {
    let (svg_name, csv_name) = (format!("{name}.svg"), format!("{name}.csv"));
    write(&out.join(&svg_name), svg)?;
    table.write(&out.join(&csv_name))?;
    Ok(Written {
        svg: svg_name,
        csv: csv_name,
        what: what.to_owned(),
    })
}

/// Every figure.
pub(crate) fn all(study: &Study, out: &Path) -> Result<Vec<Written>> {
    Ok(vec![
        fig4(study, out)?,
        fig5(study, out)?,
        fig6(study, out)?,
        fig7(study, out)?,
        fig8(study, out)?,
        fig9(study, out)?,
        sensitivity_figure(study, out)?,
    ])
}

/// The sensitivity study: life gain against energy cost at `beta_14`, one point per convention
/// set, the paper's point marked.
fn sensitivity_figure(study: &Study, out: &Path) -> Result<Written> {
    let mut t = Table::new(&[
        "set",
        "conventions",
        "beta14_life_gain_pct",
        "beta14_energy_cost_pct",
        "best_p",
        "best_life_gain_pct",
        "best_energy_cost_pct",
        "onset_p",
        "calibrated",
    ]);
    let mut worse = Vec::new();
    let mut summed = Vec::new();
    for (i, o) in study.sensitivity.outcomes.iter().enumerate() {
        let point = (o.beta14.energy_cost_pct, o.beta14.life_gain_pct.max(1e-3));
        if o.conventions.flanks.life_sums_flanks() {
            summed.push(point);
        } else {
            worse.push(point);
        }
        t.push(vec![
            i.to_string(),
            o.conventions.label(),
            s(o.beta14.life_gain_pct),
            s(o.beta14.energy_cost_pct),
            o.best.p.to_string(),
            s(o.best.life_gain_pct),
            s(o.best.energy_cost_pct),
            o.onset_p.map_or_else(String::new, |p| p.to_string()),
            o.calibration.reached.to_string(),
        ]);
    }
    let (pl, pe) = lifedrive_ems::PAPER_BETA14_GAIN_PCT;
    let svg = figure((720, 520), 1, 1, |_, area| {
        chart(
            area,
            "beta_14 against beta_1, one point per convention set",
            &Axis::linear("energy cost, %"),
            &Axis::log("service-life gain, %"),
            &[
                Series::new("worse flank", worse.clone(), BLUE, Style::Points),
                Series::new("summed flanks", summed.clone(), ORANGE, Style::Points),
                Series::new(
                    "the paper (+13.6 % / +1.7 %)",
                    vec![(pe, pl)],
                    RED,
                    Style::Points,
                ),
            ],
            plotters::chart::SeriesLabelPosition::LowerLeft,
        )
    })?;
    save(
        out,
        "sensitivity",
        &svg,
        &t,
        "life gain against energy cost at beta_14 per convention set, the paper's point in red",
    )
}

/// Fig. 4: squared fatigue deviation and the damage of both parts against the energy, per beta.
fn fig4(study: &Study, out: &Path) -> Result<Written> {
    let mut t = Table::new(&[
        "p",
        "beta",
        "energy_kwh_per_100km",
        "fatigue_deviation_sq",
        "st1_sun_damage",
        "st2_pinion_damage",
        "service_life_km",
    ]);
    let (mut dev, mut sun, mut pin) = (Vec::new(), Vec::new(), Vec::new());
    for (p, (r, _)) in study.sweep.iter().enumerate() {
        let e = r.energy_kwh_per_100km;
        dev.push((e, r.fatigue_deviation_sq));
        sun.push((e, r.sun.damage.accounted(r.conventions.flanks)));
        pin.push((e, r.pinion.damage.accounted(r.conventions.flanks)));
        t.push(vec![
            p.to_string(),
            s(r.beta),
            s(e),
            s(r.fatigue_deviation_sq),
            s(r.sun.damage.accounted(r.conventions.flanks)),
            s(r.pinion.damage.accounted(r.conventions.flanks)),
            s(r.service_life_km),
        ]);
    }
    let x = Axis::linear("energy consumption, kWh/100 km");
    let svg = figure((1100, 460), 1, 2, |i, area| match i {
        0 => chart(
            area,
            "(a) squared fatigue deviation per beta_p",
            &x,
            &Axis::log("sum_k (dD_sun - dD_pinion)^2"),
            &[Series::new(
                "beta_0 .. beta_19",
                dev.clone(),
                GREEN,
                Style::Points,
            )],
            UpperRight,
        ),
        _ => chart(
            area,
            "(b) fatigue per cycle per beta_p",
            &x,
            &Axis::log("pitting damage per cycle (worse flank)"),
            &[
                Series::new("ST1 sun", sun.clone(), RED, Style::Points),
                Series::new("ST2 pinion", pin.clone(), BLUE, Style::Points),
            ],
            UpperRight,
        ),
    })?;
    save(
        out,
        "fig4_beta_sweep",
        &svg,
        &t,
        "Fig. 4: DP at the 20 weights of eq. (20), fatigue deviation and damage against energy",
    )
}

/// Fig. 5: gear selection in the speed / battery power plane at beta_1 and the best beta.
fn fig5(study: &Study, out: &Path) -> Result<Written> {
    let mut t = Table::new(&[
        "p",
        "beta",
        "time_s",
        "speed_kmh",
        "battery_power_kw",
        "gear",
    ]);
    let cases = [1, study.best_p];
    let mut panels = Vec::new();
    for &p in &cases {
        let r = study.dp(p);
        let mut by_gear = [Vec::new(), Vec::new(), Vec::new()];
        for st in &r.steps {
            let pt = (st.speed_m_s * 3.6, st.battery_power_w / 1e3);
            if let Some(g) = by_gear.get_mut(usize::from(st.gear)) {
                g.push(pt);
            }
            t.push(vec![
                p.to_string(),
                s(r.beta),
                s(st.time_s),
                s(pt.0),
                s(pt.1),
                st.gear.to_string(),
            ]);
        }
        panels.push((p, r.beta, by_gear));
    }
    let svg = figure((1100, 460), 1, 2, |i, area| {
        let (p, beta, by_gear) = &panels[i.min(panels.len() - 1)];
        chart(
            area,
            &format!("({}) DP, beta_{p} = {beta:.1e}", ['a', 'b'][i.min(1)]),
            &Axis::linear("vehicle speed, km/h"),
            &Axis::linear("battery power, kW"),
            &[
                Series::new("ST2 neutral", by_gear[0].clone(), GREY, Style::Points),
                Series::new("ST2 first", by_gear[1].clone(), ORANGE, Style::Points),
                Series::new("ST2 second", by_gear[2].clone(), PURPLE, Style::Points),
            ],
            UpperLeft,
        )
    })?;
    save(
        out,
        "fig5_gear_selection",
        &svg,
        &t,
        "Fig. 5: ST2 position chosen by DP against speed and battery power, beta_1 and the best beta",
    )
}

/// The load spectrum of a part: cycles at or above each stress (descending stress).
fn spectrum(part: &GearPart, r: &EmsResult, dt_s: f64, sun: bool) -> Vec<(f64, f64)> {
    let mut loads: Vec<(f64, f64)> = r
        .steps
        .iter()
        .map(|st| {
            let (stress, speed) = if sun {
                (st.sun_stress_mpa, st.em1_speed_rad_s)
            } else {
                (st.pinion_stress_mpa, st.em2_speed_rad_s)
            };
            (stress.abs(), part.load_cycles().cycles(speed, dt_s))
        })
        .filter(|&(stress, n)| stress > 0.0 && n > 0.0)
        .collect();
    loads.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut cum = 0.0;
    loads
        .into_iter()
        .map(|(stress, n)| {
            cum += n;
            (cum, stress)
        })
        .collect()
}

/// Fig. 6: load spectra of the ST1 sun and the ST2 pinion on S-N axes, beta_1 and the best.
fn fig6(study: &Study, out: &Path) -> Result<Written> {
    let mut t = Table::new(&["part", "series", "cumulative_cycles", "stress_mpa"]);
    let ems = &study.loaded.ems;
    let dt = study.loaded.tables.step_s();
    let mut panels = Vec::new();
    for (name, part, sun) in [
        ("st1_sun", ems.sun(), true),
        ("st2_pinion", ems.pinion(), false),
    ] {
        let mut series = Vec::new();
        let mut max_n: f64 = 1e3;
        for (p, color) in [(1, BLUE), (study.best_p, RED)] {
            let r = study.dp(p);
            let sp = spectrum(part, r, dt, sun);
            for &(n, stress) in &sp {
                max_n = max_n.max(n);
                t.push(vec![name.to_owned(), format!("beta_{p}"), s(n), s(stress)]);
            }
            series.push(Series::new(
                &format!("beta_{p} = {:.0e}", r.beta),
                sp,
                color,
                Style::Line,
            ));
        }
        let curve = part.pitting_curve();
        let lo = 1e2_f64.min(max_n);
        let sn: Vec<(f64, f64)> = (0..=60)
            .map(|k| {
                let n = lo * (max_n * 1e3 / lo).powf(f64::from(k) / 60.0);
                Ok((n, curve.stress_mpa(n)?))
            })
            .collect::<Result<_, lifedrive_fatigue::Error>>()?;
        for &(n, stress) in &sn {
            t.push(vec![
                name.to_owned(),
                "sn_curve".to_owned(),
                s(n),
                s(stress),
            ]);
        }
        series.push(Series::new("S-N curve (pitting)", sn, BLACK, Style::Line));
        panels.push((name, series));
    }
    let svg = figure((1100, 460), 1, 2, |i, area| {
        let (name, series) = &panels[i.min(panels.len() - 1)];
        chart(
            area,
            &format!("({}) load spectrum of {name}", ['a', 'b'][i.min(1)]),
            &Axis::log("load cycles at or above the stress"),
            &Axis::linear("contact stress, N/mm^2"),
            series,
            UpperRight,
        )
    })?;
    save(
        out,
        "fig6_load_spectra",
        &svg,
        &t,
        "Fig. 6: load spectra of ST1 sun and ST2 pinion with the pitting S-N curves, beta_1 and the best beta",
    )
}

fn cumulative(r: &EmsResult, f: impl Fn(&lifedrive_ems::StepRecord) -> f64) -> Vec<(f64, f64)> {
    let mut acc = 0.0;
    r.steps
        .iter()
        .map(|st| {
            acc += f(st);
            (st.time_s, acc)
        })
        .collect()
}

/// Fig. 7: MPC (m_p = 5) against DP at beta_14 over the cycle.
fn fig7(study: &Study, out: &Path) -> Result<Written> {
    let dp = study.dp(14);
    let mpc = &study.mpc_beta14.0;
    let dt = study.loaded.tables.step_s();
    let mut t = Table::new(&[
        "time_s",
        "speed_kmh",
        "dp_gear",
        "mpc_gear",
        "dp_energy_kwh",
        "mpc_energy_kwh",
        "dp_sun_damage",
        "mpc_sun_damage",
        "dp_pinion_damage",
        "mpc_pinion_damage",
    ]);
    let energy =
        |st: &lifedrive_ems::StepRecord| (st.battery_power_w * dt + st.shift_energy_j) / 3.6e6;
    let series = [
        cumulative(dp, energy),
        cumulative(mpc, energy),
        cumulative(dp, |st| st.sun_damage),
        cumulative(mpc, |st| st.sun_damage),
        cumulative(dp, |st| st.pinion_damage),
        cumulative(mpc, |st| st.pinion_damage),
    ];
    for (k, (a, b)) in dp.steps.iter().zip(&mpc.steps).enumerate() {
        let mut row = vec![
            s(a.time_s),
            s(a.speed_m_s * 3.6),
            a.gear.to_string(),
            b.gear.to_string(),
        ];
        row.extend(series.iter().map(|c| s(c.get(k).map_or(0.0, |p| p.1))));
        t.push(row);
    }
    let speed: Vec<(f64, f64)> = dp
        .steps
        .iter()
        .map(|st| (st.time_s, st.speed_m_s * 3.6))
        .collect();
    let gear = |r: &EmsResult, off: f64| -> Vec<(f64, f64)> {
        r.steps
            .iter()
            .map(|st| (st.time_s, f64::from(st.gear) + off))
            .collect()
    };
    let time = Axis::linear("time, s");
    let svg = figure((1100, 760), 2, 2, |i, area| match i {
        0 => chart(
            area,
            "(a) vehicle speed",
            &time,
            &Axis::linear("speed, km/h"),
            &[Series::new("", speed.clone(), BLACK, Style::Line)],
            UpperLeft,
        ),
        1 => chart(
            area,
            "(b) ST2 position (0 neutral, 1 first, 2 second)",
            &time,
            &Axis::linear("ST2 position").with_range(-0.2, 2.6),
            &[
                Series::new("DP", gear(dp, 0.0), BLUE, Style::Steps),
                Series::new("MPC (drawn +0.15)", gear(mpc, 0.15), RED, Style::Steps),
            ],
            UpperRight,
        ),
        2 => chart(
            area,
            "(c) battery energy",
            &time,
            &Axis::linear("cumulative energy, kWh"),
            &[
                Series::new("DP", series[0].clone(), BLUE, Style::Line),
                Series::new("MPC m_p = 5", series[1].clone(), RED, Style::Line),
            ],
            UpperLeft,
        ),
        _ => chart(
            area,
            "(d) pitting damage, both flanks",
            &time,
            &Axis::linear("cumulative damage"),
            &[
                Series::new("ST1 sun, DP", series[2].clone(), BLUE, Style::Line),
                Series::new("ST1 sun, MPC", series[3].clone(), RED, Style::Line),
                Series::new("ST2 pinion, DP", series[4].clone(), GREEN, Style::Line),
                Series::new("ST2 pinion, MPC", series[5].clone(), ORANGE, Style::Line),
            ],
            UpperLeft,
        ),
    })?;
    save(
        out,
        "fig7_mpc_vs_dp",
        &svg,
        &t,
        "Fig. 7: MPC (m_p = 5, exp-decay) against DP at beta_14 over the cycle",
    )
}

const PREDICTOR_COLORS: [RGBColor; 3] = [RED, ORANGE, GREEN];

/// Fig. 8: energy and service life against m_p, per predictor, with DP.
fn fig8(study: &Study, out: &Path) -> Result<Written> {
    let mut t = Table::new(&[
        "predictor",
        "m_p",
        "energy_kwh_per_100km",
        "service_life_km",
        "runtime_s",
    ]);
    let dp = study.dp(14);
    let (mut energy, mut life) = (Vec::new(), Vec::new());
    let m_max = crate::reproduce::HORIZONS
        .iter()
        .copied()
        .max()
        .unwrap_or(1) as f64;
    for ((pred, runs), color) in study.horizons.iter().zip(PREDICTOR_COLORS) {
        let mut e = Vec::new();
        let mut l = Vec::new();
        for (_, x) in runs {
            let m = x.horizon as f64;
            e.push((m, x.base.energy_kwh_per_100km));
            l.push((m, x.base.service_life_km));
            t.push(vec![
                pred.name().to_owned(),
                x.horizon.to_string(),
                s(x.base.energy_kwh_per_100km),
                s(x.base.service_life_km),
                s(x.base.runtime_s),
            ]);
        }
        energy.push(Series::new(
            &format!("MPC, {}", pred.name()),
            e,
            color,
            Style::Line,
        ));
        life.push(Series::new(
            &format!("MPC, {}", pred.name()),
            l,
            color,
            Style::Line,
        ));
    }
    t.push(vec![
        "dp".to_owned(),
        String::new(),
        s(dp.energy_kwh_per_100km),
        s(dp.service_life_km),
        s(dp.runtime_s),
    ]);
    energy.push(Series::new(
        "DP",
        vec![
            (1.0, dp.energy_kwh_per_100km),
            (m_max, dp.energy_kwh_per_100km),
        ],
        BLUE,
        Style::Line,
    ));
    life.push(Series::new(
        "DP",
        vec![(1.0, dp.service_life_km), (m_max, dp.service_life_km)],
        BLUE,
        Style::Line,
    ));
    let x = Axis::linear("prediction horizon m_p");
    let svg = figure((1100, 460), 1, 2, |i, area| match i {
        0 => chart(
            area,
            "(a) energy consumption, beta_14",
            &x,
            &Axis::linear("kWh/100 km"),
            &energy,
            MiddleRight,
        ),
        _ => chart(
            area,
            "(b) powertrain service life, beta_14",
            &x,
            &Axis::linear("service life, km"),
            &life,
            MiddleRight,
        ),
    })?;
    save(
        out,
        "fig8_horizon",
        &svg,
        &t,
        "Fig. 8: MPC energy and service life against the prediction horizon, three predictors, with DP",
    )
}

/// Fig. 9: computation time of the exp-decay MPC against m_p, with the least-squares line.
fn fig9(study: &Study, out: &Path) -> Result<Written> {
    let mut t = Table::new(&["m_p", "runtime_s", "fit_runtime_s"]);
    let runs = study
        .horizons
        .first()
        .map(|(_, r)| r.as_slice())
        .unwrap_or(&[]);
    let pts: Vec<(f64, f64)> = runs
        .iter()
        .map(|(_, x)| (x.horizon as f64, x.base.runtime_s))
        .collect();
    for &(m, rt) in &pts {
        t.push(vec![m.to_string(), s(rt), s(study.fit.at(m))]);
    }
    let line: Vec<(f64, f64)> = pts.iter().map(|&(m, _)| (m, study.fit.at(m))).collect();
    let f = study.fit;
    let svg = figure((640, 460), 1, 1, |_, area| {
        chart(
            area,
            &format!(
                "MPC over the cycle: {:.2e} s + {:.2e} s x m_p, R^2 = {:.3}",
                f.intercept, f.slope, f.r2
            ),
            &Axis::linear("prediction horizon m_p"),
            &Axis::linear("computation time, s"),
            &[
                Series::new("measured (exp-decay)", pts.clone(), RED, Style::Points),
                Series::new("least squares (faer)", line.clone(), BLUE, Style::Line),
            ],
            UpperLeft,
        )
    })?;
    save(
        out,
        "fig9_runtime",
        &svg,
        &t,
        "Fig. 9: MPC computation time against m_p with the least-squares line and R^2",
    )
}
