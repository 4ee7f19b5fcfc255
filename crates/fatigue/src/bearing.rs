//! Rolling bearings: ISO 281 basic rating life and Palmgren-Miner damage
//! over a varying load spectrum.
//!
//! `L_10 = (C/P)^p` million revolutions with `p = 3` for ball and `10/3`
//! for roller bearings (10 % failure probability). Over a varying load the
//! revolution-weighted equivalent load is `P_m = (sum P_i^p N_i / sum N_i)^(1/p)`
//! and the damage `D = sum N_i / (1e6 (C/P_i)^p)`.

use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

use crate::error::{Error, non_negative, positive};
use crate::sn::WoehlerCurve;
use crate::step::{StepDamage, StressLaw, check_step};

/// Ball or roller bearing (fixes the life exponent).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BearingKind {
    /// Ball bearing: `p = 3`.
    Ball,
    /// Roller bearing: `p = 10/3`.
    Roller,
}

impl BearingKind {
    /// The life exponent `p`.
    pub fn exponent(self) -> f64 {
        match self {
            Self::Ball => 3.0,
            Self::Roller => 10.0 / 3.0,
        }
    }
}

/// A rolling bearing with its basic dynamic load rating.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bearing {
    /// Ball or roller.
    pub kind: BearingKind,
    /// Basic dynamic load rating `C` in N.
    pub dynamic_load_rating_n: f64,
}

impl Bearing {
    /// A validated bearing.
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a non-positive rating.
    pub fn new(kind: BearingKind, dynamic_load_rating_n: f64) -> Result<Self, Error> {
        Ok(Self {
            kind,
            dynamic_load_rating_n: positive("dynamic_load_rating_n", dynamic_load_rating_n)?,
        })
    }

    /// Basic rating life `L_10 = (C/P)^p` in millions of revolutions
    /// (infinite for no load).
    ///
    /// # Errors
    /// [`Error::InvalidClass`] for a NaN, infinite or negative load.
    pub fn l10_mrev(&self, equivalent_load_n: f64) -> Result<f64, Error> {
        Ok(self.l10_unchecked(check_value("load_n", equivalent_load_n)?))
    }

    fn l10_unchecked(&self, p: f64) -> f64 {
        if p == 0.0 {
            return f64::INFINITY;
        }
        (self.dynamic_load_rating_n / p).powf(self.kind.exponent())
    }

    /// Basic rating life in hours at `speed_rad_s`: `L_10h = 1e6 L_10 / (3600 n)`
    /// with `n` in revolutions per second (either sign).
    ///
    /// # Errors
    /// [`Error::InvalidClass`] for a NaN, infinite or negative load or a non-finite speed.
    pub fn l10_hours(&self, equivalent_load_n: f64, speed_rad_s: f64) -> Result<f64, Error> {
        let rev_s = check_value("speed_rad_s", speed_rad_s.abs())? / TAU;
        Ok(1e6 * self.l10_mrev(equivalent_load_n)? / (3600.0 * rev_s))
    }

    /// Damage of `revolutions` at equivalent load `P`: `N / (1e6 L_10)`.
    ///
    /// # Errors
    /// [`Error::InvalidClass`] for a NaN, infinite or negative load or revolution count.
    pub fn damage(&self, equivalent_load_n: f64, revolutions: f64) -> Result<f64, Error> {
        let n = check_value("revolutions", revolutions)?;
        Ok(n / (1e6 * self.l10_mrev(equivalent_load_n)?))
    }

    /// The same law as a Woehler curve in load: `N = 1e6 (P/C)^(-p)` with no knee.
    ///
    /// # Errors
    /// Never for a validated bearing; kept fallible for the curve's checks.
    pub fn as_curve(&self) -> Result<WoehlerCurve, Error> {
        WoehlerCurve::new(self.kind.exponent(), 1e6, self.dynamic_load_rating_n)?
            .with_k_2(self.kind.exponent())
    }

    /// Per-step damage with a load proportional to the input torque:
    /// `P = load_per_torque |T|` (N per N m), `revolutions_per_input_revolution`
    /// bearing revolutions per input revolution (relative ring speed). Same
    /// hot-path API as the gear parts.
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a non-positive factor.
    pub fn step_damage(
        &self,
        load_per_torque_n_per_nm: f64,
        revolutions_per_input_revolution: f64,
    ) -> Result<StepDamage, Error> {
        positive("load_per_torque_n_per_nm", load_per_torque_n_per_nm)?;
        let rev = positive(
            "revolutions_per_input_revolution",
            revolutions_per_input_revolution,
        )?;
        StepDamage::new(
            &self.as_curve()?,
            StressLaw::Linear {
                coefficient: load_per_torque_n_per_nm,
            },
            rev / TAU,
        )
    }
}

/// Dynamic equivalent load `P = X F_r + Y F_a` in N (`X`, `Y` from the catalogue).
pub fn equivalent_load_n(x: f64, y: f64, radial_n: f64, axial_n: f64) -> f64 {
    x * radial_n.abs() + y * axial_n.abs()
}

/// Radial and axial mesh force components `(F_r, F_a)` in N of a helical
/// mesh with tangential load `F_t`: `F_r = F_t tan(alpha_n)/cos(beta)`,
/// `F_a = F_t tan(beta)`.
pub fn mesh_force_components_n(
    tangential_n: f64,
    normal_pressure_angle_rad: f64,
    helix_angle_rad: f64,
) -> (f64, f64) {
    (
        tangential_n * normal_pressure_angle_rad.tan() / helix_angle_rad.cos(),
        tangential_n * helix_angle_rad.tan(),
    )
}

/// Accumulates a bearing's varying load: revolution-weighted equivalent load,
/// mean speed and damage.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingLoadSpectrum {
    bearing: Bearing,
    steps: usize,
    revolutions: f64,
    weighted_load_p: f64,
    duration_s: f64,
    damage: f64,
}

impl BearingLoadSpectrum {
    /// An empty spectrum for `bearing`.
    pub fn new(bearing: Bearing) -> Self {
        Self {
            bearing,
            steps: 0,
            revolutions: 0.0,
            weighted_load_p: 0.0,
            duration_s: 0.0,
            damage: 0.0,
        }
    }

    /// Adds a step at equivalent load `load_n`, bearing speed `speed_rad_s` for `dt_s`.
    ///
    /// # Errors
    /// [`Error::InvalidStep`] for a non-finite load or speed, or a negative
    /// duration; [`Error::InvalidField`] for a negative load.
    pub fn add(&mut self, load_n: f64, speed_rad_s: f64, dt_s: f64) -> Result<(), Error> {
        if !load_n.is_finite() {
            return Err(Error::InvalidStep {
                step: self.steps,
                field: "load_n",
                value: load_n,
                expected: "a finite load >= 0",
            });
        }
        check_step(self.steps, 0.0, speed_rad_s, dt_s)?;
        let load = non_negative(format!("step {}: load_n", self.steps), load_n)?;
        let n = speed_rad_s.abs() * dt_s / TAU;
        self.revolutions += n;
        self.weighted_load_p += load.powf(self.bearing.kind.exponent()) * n;
        self.duration_s += dt_s;
        // Both were checked above.
        self.damage += n / (1e6 * self.bearing.l10_unchecked(load));
        self.steps += 1;
        Ok(())
    }

    /// Revolution-weighted equivalent load `P_m` in N (0 before any revolution).
    pub fn equivalent_load_n(&self) -> f64 {
        if self.revolutions == 0.0 {
            return 0.0;
        }
        (self.weighted_load_p / self.revolutions).powf(1.0 / self.bearing.kind.exponent())
    }

    /// Mean speed `sum n_i t_i / sum t_i` in rad/s.
    pub fn mean_speed_rad_s(&self) -> f64 {
        if self.duration_s == 0.0 {
            return 0.0;
        }
        self.revolutions * TAU / self.duration_s
    }

    /// Total revolutions.
    pub fn revolutions(&self) -> f64 {
        self.revolutions
    }

    /// Damage so far (1 at `L_10`).
    pub fn damage(&self) -> f64 {
        self.damage
    }
}

/// `value` if finite and >= 0, else [`Error::InvalidClass`] naming `field`.
fn check_value(field: &'static str, value: f64) -> Result<f64, Error> {
    crate::sn::finite_non_negative(None, field, value, "a finite number >= 0")
}
