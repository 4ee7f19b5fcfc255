//! An electric machine together with its inverter (power electronics).

use serde::{Deserialize, Serialize};

use crate::Error;
use crate::error::{check, name_axes, plausible};
use crate::grid::{Curve1d, Curve1dRaw, Map2d, Map2dRaw};
use crate::plausible as range;

/// The machine technology (informative; the physics is all in the maps).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MachineKind {
    /// Asynchronous (induction) machine, EM1 of Speed4E.
    Induction,
    /// Permanent-magnet synchronous machine, EM2 of Speed4E.
    PermanentMagnet,
}

/// An electric machine with its inverter: torque limits against speed and
/// loss maps for the machine and for the power electronics.
///
/// The electric power drawn at the DC link is, motoring and generating alike,
/// `P_el = T * w + machine_loss(w, T) + inverter_loss(w, T)`, with both losses
/// `>= 0`. The efficiencies of eq. (4) follow from it ([`ElectricMachine::efficiency`]).
///
/// Validated at construction and on loading: `max_speed_rad_s > 0`,
/// `rotor_inertia_kg_m2 >= 0`, `max_torque_nm >= 0`, `min_torque_nm <= 0`,
/// losses `>= 0`, and every curve and map covers speeds `[0, max_speed_rad_s]`
/// and the loss maps cover the torque envelope, unless its policy is
/// [`crate::OutOfGrid::Clamp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ElectricMachineFile")]
pub struct ElectricMachine {
    name: String,
    kind: MachineKind,
    max_speed_rad_s: f64,
    rotor_inertia_kg_m2: f64,
    max_torque_nm: Curve1d,
    min_torque_nm: Curve1d,
    machine_loss_w: Map2d,
    inverter_loss_w: Map2d,
}

/// The parts of an [`ElectricMachine`], for building one in code.
#[derive(Debug, Clone, PartialEq)]
pub struct ElectricMachineSpec {
    /// A name for messages and reports.
    pub name: String,
    /// The machine technology.
    pub kind: MachineKind,
    /// Highest shaft speed, rad/s.
    pub max_speed_rad_s: f64,
    /// Rotor inertia, kg m^2.
    pub rotor_inertia_kg_m2: f64,
    /// Highest (motoring) shaft torque against speed in rad/s, N m, `>= 0`.
    pub max_torque_nm: Curve1d,
    /// Lowest (generating) shaft torque against speed in rad/s, N m, `<= 0`.
    pub min_torque_nm: Curve1d,
    /// Machine loss, W, over x = speed rad/s and y = shaft torque N m.
    pub machine_loss_w: Map2d,
    /// Inverter loss, W, over the same quantities.
    pub inverter_loss_w: Map2d,
}

/// The file form: raw grids, so errors can name the field they sit in.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ElectricMachineFile {
    name: String,
    kind: MachineKind,
    max_speed_rad_s: f64,
    rotor_inertia_kg_m2: f64,
    max_torque_nm: Curve1dRaw,
    min_torque_nm: Curve1dRaw,
    machine_loss_w: Map2dRaw,
    inverter_loss_w: Map2dRaw,
}

impl TryFrom<ElectricMachineFile> for ElectricMachine {
    type Error = Error;
    fn try_from(f: ElectricMachineFile) -> Result<Self, Error> {
        Self::new(ElectricMachineSpec {
            name: f.name,
            kind: f.kind,
            max_speed_rad_s: f.max_speed_rad_s,
            rotor_inertia_kg_m2: f.rotor_inertia_kg_m2,
            max_torque_nm: f.max_torque_nm.validate_as("max_torque_nm")?,
            min_torque_nm: f.min_torque_nm.validate_as("min_torque_nm")?,
            machine_loss_w: f.machine_loss_w.validate_as("machine_loss_w")?,
            inverter_loss_w: f.inverter_loss_w.validate_as("inverter_loss_w")?,
        })
    }
}

/// The two efficiencies of eq. (4) at one operating point, each in `(0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MachineEfficiency {
    /// Machine efficiency: mechanical over air-gap-side electric power when
    /// motoring, its inverse when generating.
    pub machine: f64,
    /// Inverter efficiency, likewise between the machine terminals and the DC link.
    pub inverter: f64,
}

impl ElectricMachine {
    /// Validates the parts and builds the machine.
    ///
    /// # Errors
    /// [`Error::InvalidValue`] naming the field and the bad value, or
    /// [`Error::InvalidComponent`] when a curve or map does not cover the
    /// speed range or torque envelope.
    pub fn new(spec: ElectricMachineSpec) -> Result<Self, Error> {
        let ElectricMachineSpec {
            name,
            kind,
            max_speed_rad_s,
            rotor_inertia_kg_m2,
            max_torque_nm,
            min_torque_nm,
            machine_loss_w,
            inverter_loss_w,
        } = spec;
        check("max_speed_rad_s", max_speed_rad_s, "finite and > 0", |v| {
            v > 0.0
        })?;
        check(
            "rotor_inertia_kg_m2",
            rotor_inertia_kg_m2,
            "finite and >= 0",
            |v| v >= 0.0,
        )?;
        for (field, curve, allowed, ok) in [
            (
                "max_torque_nm",
                &max_torque_nm,
                ">= 0",
                (|v| v >= 0.0) as fn(f64) -> bool,
            ),
            ("min_torque_nm", &min_torque_nm, "<= 0", |v| v <= 0.0),
        ] {
            if let Some(k) = curve.y().iter().position(|&v| !ok(v)) {
                return Err(Error::InvalidValue {
                    field: format!("{field}.y[{k}]"),
                    value: curve.y()[k],
                    allowed,
                });
            }
            if !curve.covers(0.0, max_speed_rad_s) {
                return Err(uncovered(field, "speeds", 0.0, max_speed_rad_s, curve.x()));
            }
        }
        let (torque_lo, torque_hi) = (min_torque_nm.min_y(), max_torque_nm.max_y());
        for (field, map) in [
            ("machine_loss_w", &machine_loss_w),
            ("inverter_loss_w", &inverter_loss_w),
        ] {
            map.check_non_negative(field)?;
            if !map.covers_x(0.0, max_speed_rad_s) {
                return Err(uncovered(
                    &format!("{field}.x"),
                    "speeds",
                    0.0,
                    max_speed_rad_s,
                    map.x(),
                ));
            }
            if !map.covers_y(torque_lo, torque_hi) {
                return Err(uncovered(
                    &format!("{field}.y"),
                    "torques",
                    torque_lo,
                    torque_hi,
                    map.y(),
                ));
            }
        }
        Ok(Self {
            name,
            kind,
            max_speed_rad_s,
            rotor_inertia_kg_m2,
            max_torque_nm,
            min_torque_nm,
            machine_loss_w,
            inverter_loss_w,
        })
    }

    crate::error::ron_loaders!("a machine", ElectricMachineFile);

    /// The parameters outside their plausible ranges ([`crate::plausible`]): speed limit,
    /// inertia, torque limits and loss-map torque axes.
    #[must_use]
    pub fn implausible(&self) -> Vec<Error> {
        let mut out = Vec::new();
        let o = &mut out;
        plausible(
            o,
            "max_speed_rad_s",
            self.max_speed_rad_s,
            range::MACHINE_SPEED_RAD_S,
        );
        plausible(
            o,
            "rotor_inertia_kg_m2",
            self.rotor_inertia_kg_m2,
            range::ROTOR_INERTIA_KG_M2,
        );
        for (field, values) in [
            ("max_torque_nm.y", self.max_torque_nm.y()),
            ("min_torque_nm.y", self.min_torque_nm.y()),
            ("machine_loss_w.y", self.machine_loss_w.y()),
            ("inverter_loss_w.y", self.inverter_loss_w.y()),
        ] {
            for (k, &t) in values.iter().enumerate() {
                plausible(o, &format!("{field}[{k}]"), t, range::MACHINE_TORQUE_NM);
            }
        }
        out
    }

    /// The name.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The technology.
    #[must_use]
    pub fn kind(&self) -> MachineKind {
        self.kind
    }

    /// Highest shaft speed, rad/s.
    #[must_use]
    pub fn max_speed_rad_s(&self) -> f64 {
        self.max_speed_rad_s
    }

    /// Rotor inertia, kg m^2.
    #[must_use]
    pub fn rotor_inertia_kg_m2(&self) -> f64 {
        self.rotor_inertia_kg_m2
    }

    /// The motoring torque limit against speed.
    #[must_use]
    pub fn max_torque_nm(&self) -> &Curve1d {
        &self.max_torque_nm
    }

    /// The generating torque limit against speed.
    #[must_use]
    pub fn min_torque_nm(&self) -> &Curve1d {
        &self.min_torque_nm
    }

    /// The machine loss map.
    #[must_use]
    pub fn machine_loss_w(&self) -> &Map2d {
        &self.machine_loss_w
    }

    /// The inverter loss map.
    #[must_use]
    pub fn inverter_loss_w(&self) -> &Map2d {
        &self.inverter_loss_w
    }

    /// The torque limits `(min, max)` at a shaft speed, N m.
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] outside the curves' speed range.
    pub fn torque_limits_nm(&self, speed_rad_s: f64) -> Result<(f64, f64), Error> {
        let named = |e| name_axes(e, "speed_rad_s", "speed_rad_s");
        Ok((
            self.min_torque_nm.eval(speed_rad_s).map_err(named)?,
            self.max_torque_nm.eval(speed_rad_s).map_err(named)?,
        ))
    }

    /// The machine and inverter losses `(machine, inverter)` at an operating point, W.
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] outside a map.
    pub fn losses_w(&self, speed_rad_s: f64, torque_nm: f64) -> Result<(f64, f64), Error> {
        let named = |e| name_axes(e, "speed_rad_s", "torque_nm");
        Ok((
            self.machine_loss_w
                .eval(speed_rad_s, torque_nm)
                .map_err(named)?,
            self.inverter_loss_w
                .eval(speed_rad_s, torque_nm)
                .map_err(named)?,
        ))
    }

    /// Electric power drawn at the DC link, W: `T w + machine loss + inverter loss`
    /// (negative when generating more than the losses).
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] outside a map.
    pub fn electric_power_w(&self, speed_rad_s: f64, torque_nm: f64) -> Result<f64, Error> {
        let (machine, inverter) = self.losses_w(speed_rad_s, torque_nm)?;
        Ok(torque_nm * speed_rad_s + machine + inverter)
    }

    /// The machine and inverter efficiencies of eq. (4) at an operating point.
    ///
    /// Motoring (`P_m = T w > 0`): `eta_machine = P_m / (P_m + L_m)` and
    /// `eta_inverter = (P_m + L_m) / (P_m + L_m + L_i)`, so
    /// `P_el = P_m / (eta_machine eta_inverter)`. Generating (`P_m < 0`):
    /// `eta_machine = (|P_m| - L_m) / |P_m|` and
    /// `eta_inverter = (|P_m| - L_m - L_i) / (|P_m| - L_m)`, so
    /// `P_el = P_m eta_machine eta_inverter`. `None` where an efficiency is not
    /// defined: at zero mechanical power, or when generating no more than the losses.
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] outside a map.
    pub fn efficiency(
        &self,
        speed_rad_s: f64,
        torque_nm: f64,
    ) -> Result<Option<MachineEfficiency>, Error> {
        let (lm, li) = self.losses_w(speed_rad_s, torque_nm)?;
        let pm = torque_nm * speed_rad_s;
        Ok(if pm > 0.0 {
            Some(MachineEfficiency {
                machine: pm / (pm + lm),
                inverter: (pm + lm) / (pm + lm + li),
            })
        } else if pm < 0.0 && -pm > lm + li {
            Some(MachineEfficiency {
                machine: (-pm - lm) / -pm,
                inverter: (-pm - lm - li) / (-pm - lm),
            })
        } else {
            None
        })
    }
}

/// The error for a curve or map that does not span a required range.
pub(crate) fn uncovered(field: &str, what: &str, lo: f64, hi: f64, axis: &[f64]) -> Error {
    Error::InvalidComponent {
        field: field.to_owned(),
        problem: format!(
            "axis [{}, {}] does not cover the {what} [{lo}, {hi}] and `out_of_grid` is `Error`",
            axis.first().copied().unwrap_or(f64::NAN),
            axis.last().copied().unwrap_or(f64::NAN),
        ),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::OutOfGrid;

    /// A small machine: 100 N m up to 100 rad/s, then constant power to 400 rad/s;
    /// loss `0.01 T^2 + 0.1 w + 5` (machine) and `0.002 |T w| + 2` (inverter).
    pub(crate) fn spec() -> ElectricMachineSpec {
        let speeds = vec![0.0, 100.0, 200.0, 400.0];
        let torques = vec![-120.0, -60.0, 0.0, 60.0, 120.0];
        ElectricMachineSpec {
            name: "test".into(),
            kind: MachineKind::PermanentMagnet,
            max_speed_rad_s: 400.0,
            rotor_inertia_kg_m2: 0.01,
            max_torque_nm: Curve1d::new(
                speeds.clone(),
                vec![100.0, 100.0, 50.0, 25.0],
                OutOfGrid::Error,
            )
            .unwrap(),
            min_torque_nm: Curve1d::new(
                speeds.clone(),
                vec![-100.0, -100.0, -50.0, -25.0],
                OutOfGrid::Error,
            )
            .unwrap(),
            machine_loss_w: Map2d::from_fn(
                speeds.clone(),
                torques.clone(),
                OutOfGrid::Error,
                |w, t| 0.01 * t * t + 0.1 * w + 5.0,
            )
            .unwrap(),
            inverter_loss_w: Map2d::from_fn(speeds, torques, OutOfGrid::Error, |w, t| {
                0.002 * (t * w).abs() + 2.0
            })
            .unwrap(),
        }
    }

    #[test]
    fn electric_power_adds_losses_both_ways() {
        let m = ElectricMachine::new(spec()).unwrap();
        let p = m.electric_power_w(100.0, 60.0).unwrap();
        assert!((p - (6000.0 + 36.0 + 10.0 + 5.0 + 12.0 + 2.0)).abs() < 1e-9);
        let p = m.electric_power_w(100.0, -60.0).unwrap();
        assert!((p - (-6000.0 + 36.0 + 10.0 + 5.0 + 12.0 + 2.0)).abs() < 1e-9);
    }

    #[test]
    fn efficiencies_reproduce_electric_power() {
        let m = ElectricMachine::new(spec()).unwrap();
        for (w, t) in [(100.0, 60.0), (150.0, -40.0)] {
            let e = m.efficiency(w, t).unwrap().unwrap();
            assert!(e.machine > 0.0 && e.machine <= 1.0 && e.inverter > 0.0 && e.inverter <= 1.0);
            let pm = w * t;
            let pel = if pm > 0.0 {
                pm / (e.machine * e.inverter)
            } else {
                pm * e.machine * e.inverter
            };
            assert!((pel - m.electric_power_w(w, t).unwrap()).abs() < 1e-9);
        }
        assert_eq!(m.efficiency(0.0, 50.0).unwrap(), None);
        assert_eq!(m.efficiency(1.0, -1.0).unwrap(), None);
    }

    #[test]
    fn rejects_bad_parameters() {
        let mut s = spec();
        s.max_speed_rad_s = -1.0;
        let e = ElectricMachine::new(s).unwrap_err();
        assert_eq!(
            e.to_string(),
            "`max_speed_rad_s`: -1 is not allowed, must be finite and > 0"
        );
        let mut s = spec();
        s.max_speed_rad_s = 500.0;
        let e = ElectricMachine::new(s).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("`max_torque_nm`: axis [0, 400] does not cover"),
            "{e}"
        );
        let mut s = spec();
        s.min_torque_nm = Curve1d::new(vec![0.0, 400.0], vec![1.0, 0.0], OutOfGrid::Error).unwrap();
        let e = ElectricMachine::new(s).unwrap_err();
        assert!(
            matches!(e, Error::InvalidValue { ref field, .. } if field == "min_torque_nm.y[0]")
        );
        let mut s = spec();
        s.machine_loss_w = Map2d::from_fn(
            vec![0.0, 400.0],
            vec![-120.0, 120.0],
            OutOfGrid::Error,
            |_, t| t,
        )
        .unwrap();
        let e = ElectricMachine::new(s).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("`machine_loss_w.z[0] (x = 0, y = -120)`"),
            "{e}"
        );
        let mut s = spec();
        s.inverter_loss_w = Map2d::from_fn(
            vec![0.0, 400.0],
            vec![-50.0, 120.0],
            OutOfGrid::Error,
            |_, _| 1.0,
        )
        .unwrap();
        let e = ElectricMachine::new(s).unwrap_err();
        assert!(e.to_string().starts_with("`inverter_loss_w.y`"), "{e}");
    }

    #[test]
    fn ron_round_trip_and_field_in_errors() {
        let m = ElectricMachine::new(spec()).unwrap();
        let text = ron::ser::to_string_pretty(&m, ron::ser::PrettyConfig::new()).unwrap();
        assert!(text.contains("machine_loss_w") && text.contains("PermanentMagnet"));
        let back: ElectricMachine = ron::from_str(&text).unwrap();
        assert_eq!(back, m);
        let broken = text.replacen(
            "max_speed_rad_s: 400.0",
            "max_speed_rad_s: 400.0, colour: 1",
            1,
        );
        let e = ron::from_str::<ElectricMachine>(&broken).unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
    }

    #[test]
    fn out_of_grid_names_the_quantity() {
        let m = ElectricMachine::new(spec()).unwrap();
        let e = m.losses_w(500.0, 0.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "speed_rad_s = 500 is outside the grid range [0, 400]"
        );
        let e = m.electric_power_w(100.0, 130.0).unwrap_err();
        assert!(matches!(
            e,
            Error::OutOfGrid {
                axis: "torque_nm",
                ..
            }
        ));
    }
}
