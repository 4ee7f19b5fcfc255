//! Transmissions: gears with torque-loss maps, and the drag of an idling (neutral) transmission.
//!
//! # The loss-torque convention
//!
//! A gear's loss is a torque referred to its input, `T_loss(w_in, T_in) >= 0`,
//! and for every input speed, motoring and recuperating alike,
//!
//! `T_out = ratio * (T_in - T_loss(w_in, T_in))`,
//!
//! so `P_out = T_out * w_out = P_in - T_loss * w_in` with `w_out = w_in / ratio`:
//! the loss power is never negative. Motoring, the wheel gets less than
//! `ratio * T_in`; recuperating (`T_in < 0`), the wheel must give more braking
//! torque than the machine receives. The efficiency of eq. (3) is
//! `(T_in - T_loss) / T_in` motoring and `T_in / (T_in - T_loss)` recuperating.
//!
//! The convention holds for `w_in > 0`. At rest (`w_in = 0`) the loss torque,
//! which opposes motion, is taken as zero: friction at rest is static and is
//! held by the brakes, and no power is lost either way. The map's column at
//! speed 0 then only serves as the limit `w_in -> 0+`.
//!
//! Each gear is validated so that `T_in - T_loss(w, T_in)` strictly increases
//! with `T_in` at every speed node. Between nodes the bilinear map is a convex
//! combination of two such rows, so this holds at every speed, and the output
//! torque has a unique inverse, found exactly on the piecewise-linear row
//! ([`Gear::input_torque_nm`]).

use serde::{Deserialize, Serialize};

use crate::Error;
use crate::error::{check, name_axes, plausible};
use crate::grid::{Curve1d, Curve1dRaw, Map2d, Map2dRaw, OutOfGrid, lerp, segment};
use crate::plausible as range;

/// One gear: its overall ratio and its torque-loss map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GearFile")]
pub struct Gear {
    ratio: f64,
    loss_torque_nm: Map2d,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GearFile {
    ratio: f64,
    loss_torque_nm: Map2dRaw,
}

impl TryFrom<GearFile> for Gear {
    type Error = Error;
    fn try_from(f: GearFile) -> Result<Self, Error> {
        Self::new(f.ratio, f.loss_torque_nm.validate_as("loss_torque_nm")?)
    }
}

/// Solves `y - L(y) = u` on a row with `g[j] = y[j] - L[j]` strictly increasing.
/// Outside the row the loss is extended as a constant (slope-1 extension of
/// `g`), which matches clamped evaluation of the map.
#[inline]
pub(crate) fn invert_loss_row(y: &[f64], g: &[f64], u: f64) -> f64 {
    let n = y.len();
    if u < g[0] {
        return u + (y[0] - g[0]);
    }
    if u > g[n - 1] {
        return u + (y[n - 1] - g[n - 1]);
    }
    let j = segment(g, u);
    let t = (u - g[j]) / (g[j + 1] - g[j]);
    lerp(y[j], y[j + 1], t)
}

impl Gear {
    /// Validates and builds a gear.
    ///
    /// `ratio` is input speed over output speed (overall, motor to wheel);
    /// `loss_torque_nm` has x = input speed rad/s, y = input torque N m and
    /// z = loss torque referred to the input, N m, `>= 0`.
    ///
    /// # Errors
    /// [`Error::InvalidValue`] for a ratio that is not finite and positive or a
    /// negative loss; [`Error::InvalidComponent`] if `T_in - T_loss` does not
    /// strictly increase with `T_in` at some speed node.
    pub fn new(ratio: f64, loss_torque_nm: Map2d) -> Result<Self, Error> {
        check("ratio", ratio, "finite and > 0", |v| v > 0.0)?;
        loss_torque_nm.check_non_negative("loss_torque_nm")?;
        let y = loss_torque_nm.y();
        for (i, &speed) in loss_torque_nm.x().iter().enumerate() {
            let Some(row) = loss_torque_nm.row(i) else {
                continue;
            };
            let losses = row.y();
            for j in 1..y.len() {
                let (a, b) = (y[j - 1] - losses[j - 1], y[j] - losses[j]);
                if b <= a {
                    return Err(Error::InvalidComponent {
                        field: "loss_torque_nm".to_owned(),
                        problem: format!(
                            "input torque minus loss torque must increase strictly with input \
                             torque, but at x[{i}] = {speed} it is {a} at y[{}] = {} and {b} at \
                             y[{j}] = {}",
                            j - 1,
                            y[j - 1],
                            y[j]
                        ),
                    });
                }
            }
        }
        Ok(Self {
            ratio,
            loss_torque_nm,
        })
    }

    /// Input speed over output speed.
    #[must_use]
    pub fn ratio(&self) -> f64 {
        self.ratio
    }

    /// The loss-torque map (x input speed rad/s, y input torque N m, z loss N m at the input).
    #[must_use]
    pub fn loss_torque_nm(&self) -> &Map2d {
        &self.loss_torque_nm
    }

    /// Loss torque referred to the input, N m.
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] outside the map.
    pub fn loss_torque_at(
        &self,
        input_speed_rad_s: f64,
        input_torque_nm: f64,
    ) -> Result<f64, Error> {
        let loss = self
            .loss_torque_nm
            .eval(input_speed_rad_s, input_torque_nm)
            .map_err(|e| name_axes(e, "input_speed_rad_s", "input_torque_nm"))?;
        // At rest there is no loss torque (see the module docs).
        Ok(if input_speed_rad_s == 0.0 { 0.0 } else { loss })
    }

    /// Output torque `ratio * (T_in - T_loss(w_in, T_in))`, N m.
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] outside the map.
    pub fn output_torque_nm(
        &self,
        input_speed_rad_s: f64,
        input_torque_nm: f64,
    ) -> Result<f64, Error> {
        let loss = self.loss_torque_at(input_speed_rad_s, input_torque_nm)?;
        Ok(self.ratio * (input_torque_nm - loss))
    }

    /// The input torque that gives `output_torque_nm` at `input_speed_rad_s`:
    /// the exact inverse of [`Gear::output_torque_nm`], solved on the
    /// piecewise-linear torque row of the map at that speed (no iteration).
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] if the speed, or under [`OutOfGrid::Error`] the
    /// solution, lies outside the map.
    pub fn input_torque_nm(
        &self,
        input_speed_rad_s: f64,
        output_torque_nm: f64,
    ) -> Result<f64, Error> {
        let mut losses = Vec::new();
        self.loss_torque_nm
            .fill_row_at_x(input_speed_rad_s, &mut losses)
            .map_err(|e| name_axes(e, "input_speed_rad_s", "input_torque_nm"))?;
        if input_speed_rad_s == 0.0 {
            losses.iter_mut().for_each(|l| *l = 0.0);
        }
        let y = self.loss_torque_nm.y();
        let g: Vec<f64> = y.iter().zip(&losses).map(|(t, l)| t - l).collect();
        let torque = invert_loss_row(y, &g, output_torque_nm / self.ratio);
        let (min, max) = (y[0], y[y.len() - 1]);
        if self.loss_torque_nm.out_of_grid() == OutOfGrid::Error && !(min..=max).contains(&torque) {
            return Err(Error::OutOfGrid {
                axis: "input_torque_nm",
                value: torque,
                min,
                max,
            });
        }
        Ok(torque)
    }

    /// Efficiency of eq. (3): `(T_in - T_loss) / T_in` motoring, `T_in / (T_in - T_loss)`
    /// recuperating; `None` where no power flows (zero input speed or torque)
    /// or where the output does not have the sign of the input (the loss
    /// exceeds the motoring torque).
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] outside the map.
    pub fn efficiency(
        &self,
        input_speed_rad_s: f64,
        input_torque_nm: f64,
    ) -> Result<Option<f64>, Error> {
        let loss = self.loss_torque_at(input_speed_rad_s, input_torque_nm)?;
        let net = input_torque_nm - loss;
        Ok(if input_speed_rad_s == 0.0 {
            None
        } else if input_torque_nm > 0.0 && net > 0.0 {
            Some(net / input_torque_nm)
        } else if input_torque_nm < 0.0 {
            Some(input_torque_nm / net)
        } else {
            None
        })
    }
}

/// A transmission: one or more gears and, optionally, the drag at the output
/// when no gear is engaged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TransmissionFile")]
pub struct Transmission {
    name: String,
    gears: Vec<Gear>,
    neutral_drag_torque_nm: Option<Curve1d>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TransmissionFile {
    name: String,
    gears: Vec<GearFile>,
    #[serde(default)]
    neutral_drag_torque_nm: Option<Curve1dRaw>,
}

impl TryFrom<TransmissionFile> for Transmission {
    type Error = Error;
    fn try_from(f: TransmissionFile) -> Result<Self, Error> {
        let gears = f
            .gears
            .into_iter()
            .enumerate()
            .map(|(k, g)| Gear::try_from(g).map_err(|e| e.within(&format!("gears[{k}]"))))
            .collect::<Result<Vec<_>, _>>()?;
        let drag = f
            .neutral_drag_torque_nm
            .map(|c| c.validate_as("neutral_drag_torque_nm"))
            .transpose()?;
        Self::new(f.name, gears, drag)
    }
}

impl Transmission {
    /// Validates and builds a transmission. `gears[0]` is the first gear.
    /// `neutral_drag_torque_nm` is against output (wheel) speed rad/s: the
    /// torque, `>= 0`, that opposes motion at the output when no gear is engaged.
    ///
    /// # Errors
    /// [`Error::InvalidComponent`] with no gears; [`Error::InvalidValue`] for a negative drag.
    pub fn new(
        name: String,
        gears: Vec<Gear>,
        neutral_drag_torque_nm: Option<Curve1d>,
    ) -> Result<Self, Error> {
        if gears.is_empty() {
            return Err(Error::InvalidComponent {
                field: "gears".to_owned(),
                problem: "needs at least one gear".to_owned(),
            });
        }
        if let Some(drag) = &neutral_drag_torque_nm
            && let Some(k) = drag.y().iter().position(|&v| v < 0.0)
        {
            return Err(Error::InvalidValue {
                field: format!("neutral_drag_torque_nm.y[{k}]"),
                value: drag.y()[k],
                allowed: ">= 0 (a magnitude opposing motion)",
            });
        }
        Ok(Self {
            name,
            gears,
            neutral_drag_torque_nm,
        })
    }

    crate::error::ron_loaders!("a transmission", TransmissionFile);

    /// The parameters outside their plausible ranges ([`crate::plausible`]): ratios, loss
    /// torques and the neutral drag.
    #[must_use]
    pub fn implausible(&self) -> Vec<Error> {
        let mut out = Vec::new();
        for (g, gear) in self.gears.iter().enumerate() {
            plausible(
                &mut out,
                &format!("gears[{g}].ratio"),
                gear.ratio,
                range::GEAR_RATIO,
            );
            if let Some(k) = gear
                .loss_torque_nm
                .z()
                .iter()
                .position(|&l| !range::LOSS_TORQUE_NM.contains(l))
            {
                plausible(
                    &mut out,
                    &format!("gears[{g}].loss_torque_nm.z[{k}]"),
                    gear.loss_torque_nm.z()[k],
                    range::LOSS_TORQUE_NM,
                );
            }
        }
        if let Some(drag) = &self.neutral_drag_torque_nm {
            for (k, &d) in drag.y().iter().enumerate() {
                plausible(
                    &mut out,
                    &format!("neutral_drag_torque_nm.y[{k}]"),
                    d,
                    range::LOSS_TORQUE_NM,
                );
            }
        }
        out
    }

    /// The name.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The gears; `gears()[0]` is the first gear.
    #[must_use]
    pub fn gears(&self) -> &[Gear] {
        &self.gears
    }

    /// The neutral drag curve, if any.
    #[must_use]
    pub fn neutral_drag_torque_nm(&self) -> Option<&Curve1d> {
        self.neutral_drag_torque_nm.as_ref()
    }

    /// Drag torque magnitude at the output in neutral, N m (0 without a drag curve).
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] outside the curve.
    pub fn neutral_drag_at(&self, output_speed_rad_s: f64) -> Result<f64, Error> {
        self.neutral_drag_torque_nm
            .as_ref()
            .map_or(Ok(0.0), |c| c.eval(output_speed_rad_s))
            .map_err(|e| name_axes(e, "output_speed_rad_s", "output_speed_rad_s"))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// Loss `0.5 + 0.002 w + 0.02 |T|` N m at the input.
    pub(crate) fn loss_map(max_speed: f64, max_torque: f64) -> Map2d {
        Map2d::from_fn(
            vec![0.0, max_speed / 2.0, max_speed],
            vec![
                -max_torque,
                -max_torque / 2.0,
                0.0,
                max_torque / 2.0,
                max_torque,
            ],
            OutOfGrid::Error,
            |w, t| 0.5 + 0.002 * w + 0.02 * t.abs(),
        )
        .unwrap()
    }

    #[test]
    fn loss_power_is_never_negative() {
        let g = Gear::new(10.0, loss_map(400.0, 120.0)).unwrap();
        for t in [-100.0, -10.0, 0.0, 10.0, 100.0] {
            let w = 200.0;
            let out = g.output_torque_nm(w, t).unwrap();
            let loss_power = t * w - out * w / 10.0;
            assert!(loss_power >= 0.0, "{t}: {loss_power}");
        }
    }

    #[test]
    fn inverse_round_trips() {
        let g = Gear::new(10.0, loss_map(400.0, 120.0)).unwrap();
        for (w, t) in [(0.0, 5.0), (123.0, -77.0), (399.0, 119.0), (50.0, 0.0)] {
            let out = g.output_torque_nm(w, t).unwrap();
            let back = g.input_torque_nm(w, out).unwrap();
            assert!((back - t).abs() < 1e-12, "{w} {t} {back}");
        }
        let e = g.input_torque_nm(100.0, 1300.0).unwrap_err();
        assert!(matches!(
            e,
            Error::OutOfGrid {
                axis: "input_torque_nm",
                ..
            }
        ));
    }

    #[test]
    fn efficiencies_are_in_unit_interval() {
        let g = Gear::new(10.0, loss_map(400.0, 120.0)).unwrap();
        let m = g.efficiency(100.0, 50.0).unwrap().unwrap();
        let r = g.efficiency(100.0, -50.0).unwrap().unwrap();
        assert!(m > 0.9 && m < 1.0 && r > 0.9 && r < 1.0);
        assert_eq!(g.efficiency(100.0, 0.0).unwrap(), None);
        assert_eq!(g.efficiency(0.0, 50.0).unwrap(), None);
    }

    #[test]
    fn rejects_non_invertible_loss() {
        let map = Map2d::from_fn(
            vec![0.0, 1.0],
            vec![0.0, 1.0, 2.0],
            OutOfGrid::Error,
            |_, t| {
                if t > 1.5 { 2.0 } else { 0.0 }
            },
        )
        .unwrap();
        let e = Gear::new(5.0, map).unwrap_err();
        assert!(
            e.to_string()
                .contains("at x[0] = 0 it is 1 at y[1] = 1 and 0 at y[2] = 2"),
            "{e}"
        );
        let e = Gear::new(0.0, loss_map(1.0, 1.0)).unwrap_err();
        assert!(matches!(e, Error::InvalidValue { ref field, .. } if field == "ratio"));
    }

    #[test]
    fn transmission_from_ron_names_gear_field() {
        let text = "(name: \"t\", gears: [(ratio: 20.0, loss_torque_nm: \
                    (x: [0.0, 1.0], y: [0.0, 0.0], z: [0.0, 0.0, 0.0, 0.0]))])";
        let e = ron::from_str::<Transmission>(text).unwrap_err();
        assert!(
            e.to_string().contains("`gears[0].loss_torque_nm.y`[1]"),
            "{e}"
        );
        let ok = "(name: \"t\", gears: [(ratio: 20.0, loss_torque_nm: \
                  (x: [0.0, 1.0], y: [-1.0, 1.0], z: [0.0, 0.0, 0.0, 0.0]))], \
                  neutral_drag_torque_nm: Some((x: [0.0, 10.0], y: [1.0, 2.0])))";
        let t: Transmission = ron::from_str(ok).unwrap();
        assert_eq!(t.neutral_drag_at(5.0).unwrap(), 1.5);
        let back: Transmission = ron::from_str(&ron::to_string(&t).unwrap()).unwrap();
        assert_eq!(back, t);
        let e = Transmission::new("t".into(), vec![], None).unwrap_err();
        assert_eq!(e.to_string(), "`gears`: needs at least one gear");
    }
}
