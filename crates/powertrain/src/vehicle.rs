//! The vehicle and its road load, eqs. (1) and (2) of the paper.
//!
//! For a step with mean speed `v`, acceleration `a` and grade `tan(theta)`:
//!
//! `F = e_i m a + c_roll(v) m g cos(theta) + 1/2 rho c_aero A_f v^2 + m g sin(theta)`,
//!
//! the wheel speed is `w = v / r`, the wheel torque `M_req = F r` and the power
//! `P_req = F v = M_req w`. A vehicle at rest (`v = 0`) is held by its brakes
//! and requests nothing. Positive values drive the vehicle, negative values
//! must be braked or recuperated.

use serde::{Deserialize, Serialize};

use crate::cycle::DriveCycle;
use crate::error::{check, name_axes, plausible};
use crate::grid::Curve1dRaw;
use crate::plausible as range;
use crate::{Battery, Curve1d, Error};

/// Standard gravity, m/s^2 (the default of [`Vehicle::gravity_m_s2`]).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.806_65;

fn standard_gravity() -> f64 {
    STANDARD_GRAVITY_M_S2
}

/// The rolling-resistance coefficient against vehicle speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RollingResistance {
    /// `c_roll(v) = c0 + c1 v + c2 v^2` with `v` in m/s.
    Polynomial {
        /// Constant term (dimensionless).
        c0: f64,
        /// Linear term, s/m.
        c1_s_per_m: f64,
        /// Quadratic term, s^2/m^2.
        c2_s2_per_m2: f64,
    },
    /// A table of `c_roll` against speed in m/s.
    Table(Curve1d),
}

impl RollingResistance {
    /// The coefficient at `speed_m_s`.
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] for a table evaluated outside its speed range.
    #[inline]
    pub fn coefficient(&self, speed_m_s: f64) -> Result<f64, Error> {
        match self {
            Self::Polynomial {
                c0,
                c1_s_per_m,
                c2_s2_per_m2,
            } => Ok(c0 + speed_m_s * (c1_s_per_m + speed_m_s * c2_s2_per_m2)),
            Self::Table(curve) => curve
                .eval(speed_m_s)
                .map_err(|e| name_axes(e, "speed_m_s", "speed_m_s")),
        }
    }

    fn validate(&self) -> Result<(), Error> {
        match self {
            Self::Polynomial {
                c0,
                c1_s_per_m,
                c2_s2_per_m2,
            } => {
                check("rolling_resistance.c0", *c0, "finite and >= 0", |v| {
                    v >= 0.0
                })?;
                check(
                    "rolling_resistance.c1_s_per_m",
                    *c1_s_per_m,
                    "finite and >= 0",
                    |v| v >= 0.0,
                )?;
                check(
                    "rolling_resistance.c2_s2_per_m2",
                    *c2_s2_per_m2,
                    "finite and >= 0",
                    |v| v >= 0.0,
                )
            }
            Self::Table(curve) => {
                if let Some(k) = curve.y().iter().position(|&v| v < 0.0) {
                    return Err(Error::InvalidValue {
                        field: format!("rolling_resistance.y[{k}]"),
                        value: curve.y()[k],
                        allowed: ">= 0",
                    });
                }
                if !curve.covers(0.0, 0.0) {
                    return Err(crate::machine::uncovered(
                        "rolling_resistance.x",
                        "speed",
                        0.0,
                        0.0,
                        curve.x(),
                    ));
                }
                Ok(())
            }
        }
    }
}

/// The vehicle: everything eq. (1) needs, the wheel radius of eq. (2), the
/// auxiliary power and the battery of eq. (4).
///
/// A plain description: build it in code or load it from RON (unknown fields
/// are errors), then [`Vehicle::validate`] (done by [`Vehicle::from_ron_file`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vehicle {
    /// Test mass, kg.
    pub mass_kg: f64,
    /// Mass factor `e_i >= 1`: the equivalent mass of the rotating parts as a
    /// multiple of the mass (see [`mass_factor_from_inertia`]).
    pub mass_factor: f64,
    /// Aerodynamic drag coefficient `c_aero`.
    pub drag_coefficient: f64,
    /// Frontal area `A_f`, m^2.
    pub frontal_area_m2: f64,
    /// Air density, kg/m^3.
    pub air_density_kg_m3: f64,
    /// Rolling-resistance coefficient against speed.
    pub rolling_resistance: RollingResistance,
    /// Dynamic wheel radius, m.
    pub wheel_radius_m: f64,
    /// Auxiliary (low-voltage and comfort) electric power drawn from the battery, W.
    pub auxiliary_power_w: f64,
    /// Gravitational acceleration, m/s^2 (default [`STANDARD_GRAVITY_M_S2`]).
    #[serde(default = "standard_gravity")]
    pub gravity_m_s2: f64,
    /// The traction battery.
    pub battery: Battery,
}

/// The file form of a [`Vehicle`]: its fields, with a rolling-resistance table kept
/// unvalidated until the whole file is read, so that a bad table value is reported at its own
/// line and column (`rolling_resistance.y[2]`) rather than where the parser stood.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct VehicleFile {
    mass_kg: f64,
    mass_factor: f64,
    drag_coefficient: f64,
    frontal_area_m2: f64,
    air_density_kg_m3: f64,
    rolling_resistance: RollingResistanceFile,
    wheel_radius_m: f64,
    auxiliary_power_w: f64,
    #[serde(default = "standard_gravity")]
    gravity_m_s2: f64,
    battery: Battery,
}

/// The file form of a [`RollingResistance`].
#[derive(Deserialize)]
enum RollingResistanceFile {
    Polynomial {
        c0: f64,
        c1_s_per_m: f64,
        c2_s2_per_m2: f64,
    },
    Table(Curve1dRaw),
}

impl TryFrom<VehicleFile> for Vehicle {
    type Error = Error;
    fn try_from(file: VehicleFile) -> Result<Self, Error> {
        let rolling_resistance = match file.rolling_resistance {
            RollingResistanceFile::Polynomial {
                c0,
                c1_s_per_m,
                c2_s2_per_m2,
            } => RollingResistance::Polynomial {
                c0,
                c1_s_per_m,
                c2_s2_per_m2,
            },
            RollingResistanceFile::Table(raw) => {
                RollingResistance::Table(raw.validate_as("rolling_resistance")?)
            }
        };
        let vehicle = Self {
            mass_kg: file.mass_kg,
            mass_factor: file.mass_factor,
            drag_coefficient: file.drag_coefficient,
            frontal_area_m2: file.frontal_area_m2,
            air_density_kg_m3: file.air_density_kg_m3,
            rolling_resistance,
            wheel_radius_m: file.wheel_radius_m,
            auxiliary_power_w: file.auxiliary_power_w,
            gravity_m_s2: file.gravity_m_s2,
            battery: file.battery,
        };
        vehicle.validate().map(|()| vehicle)
    }
}

/// The wheel-side request of one step (eq. (2)).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelRequest {
    /// Wheel speed, rad/s (`>= 0`).
    pub speed_rad_s: f64,
    /// Requested torque at the wheels (all wheels together), N m.
    pub torque_nm: f64,
    /// Requested power, W.
    pub power_w: f64,
    /// Requested tractive force, N.
    pub force_n: f64,
}

/// The wheel requests of every step of a cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadLoad {
    requests: Vec<WheelRequest>,
    step_s: f64,
}

impl RoadLoad {
    /// One request per cycle step.
    #[must_use]
    pub fn requests(&self) -> &[WheelRequest] {
        &self.requests
    }

    /// The step duration, s.
    #[must_use]
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// Energy of the steps with positive power (traction), J.
    #[must_use]
    pub fn positive_energy_j(&self) -> f64 {
        self.requests
            .iter()
            .map(|r| r.power_w.max(0.0))
            .sum::<f64>()
            * self.step_s
    }

    /// Energy of the steps with negative power (braking or recuperation), J, `<= 0`.
    #[must_use]
    pub fn negative_energy_j(&self) -> f64 {
        self.requests
            .iter()
            .map(|r| r.power_w.min(0.0))
            .sum::<f64>()
            * self.step_s
    }
}

/// `e_i = 1 + J / (m r^2)`, for a total rotating inertia `J` referred to the
/// wheels (each inertia times its squared ratio to the wheel), kg m^2.
#[must_use]
pub fn mass_factor_from_inertia(
    mass_kg: f64,
    wheel_radius_m: f64,
    inertia_at_wheel_kg_m2: f64,
) -> f64 {
    1.0 + inertia_at_wheel_kg_m2 / (mass_kg * wheel_radius_m * wheel_radius_m)
}

impl Vehicle {
    crate::error::ron_loaders!("a vehicle", VehicleFile);

    /// The parameters outside their plausible ranges ([`crate::plausible`]), each an
    /// [`Error::Implausible`] naming the field; empty for a plausible vehicle.
    #[must_use]
    pub fn implausible(&self) -> Vec<Error> {
        let mut out = Vec::new();
        let o = &mut out;
        plausible(o, "mass_kg", self.mass_kg, range::MASS_KG);
        plausible(o, "mass_factor", self.mass_factor, range::MASS_FACTOR);
        plausible(
            o,
            "drag_coefficient",
            self.drag_coefficient,
            range::DRAG_COEFFICIENT,
        );
        plausible(
            o,
            "frontal_area_m2",
            self.frontal_area_m2,
            range::FRONTAL_AREA_M2,
        );
        plausible(
            o,
            "air_density_kg_m3",
            self.air_density_kg_m3,
            range::AIR_DENSITY_KG_M3,
        );
        match &self.rolling_resistance {
            RollingResistance::Polynomial {
                c0,
                c1_s_per_m,
                c2_s2_per_m2,
            } => {
                plausible(o, "rolling_resistance.c0", *c0, range::ROLLING_RESISTANCE);
                plausible(
                    o,
                    "rolling_resistance.c1_s_per_m",
                    *c1_s_per_m,
                    range::ROLLING_RESISTANCE_C1_S_PER_M,
                );
                plausible(
                    o,
                    "rolling_resistance.c2_s2_per_m2",
                    *c2_s2_per_m2,
                    range::ROLLING_RESISTANCE_C2_S2_PER_M2,
                );
            }
            RollingResistance::Table(curve) => {
                for (k, &c) in curve.y().iter().enumerate() {
                    plausible(
                        o,
                        &format!("rolling_resistance.y[{k}]"),
                        c,
                        range::ROLLING_RESISTANCE,
                    );
                }
            }
        }
        plausible(
            o,
            "wheel_radius_m",
            self.wheel_radius_m,
            range::WHEEL_RADIUS_M,
        );
        plausible(
            o,
            "auxiliary_power_w",
            self.auxiliary_power_w,
            range::AUXILIARY_POWER_W,
        );
        plausible(o, "gravity_m_s2", self.gravity_m_s2, range::GRAVITY_M_S2);
        let b = &self.battery;
        plausible(
            o,
            "battery.max_discharge_power_w",
            b.max_discharge_power_w,
            range::BATTERY_POWER_W,
        );
        plausible(
            o,
            "battery.max_charge_power_w",
            b.max_charge_power_w,
            range::BATTERY_POWER_W,
        );
        if let Some(cell) = &b.internal_resistance {
            plausible(
                o,
                "battery.internal_resistance.open_circuit_voltage_v",
                cell.open_circuit_voltage_v,
                range::OPEN_CIRCUIT_VOLTAGE_V,
            );
            plausible(
                o,
                "battery.internal_resistance.resistance_ohm",
                cell.resistance_ohm,
                range::RESISTANCE_OHM,
            );
        }
        out
    }

    /// Checks every parameter, naming the first bad field.
    ///
    /// # Errors
    /// [`Error::InvalidValue`] naming the field and value.
    pub fn validate(&self) -> Result<(), Error> {
        let positive = |v: f64| v > 0.0;
        check("mass_kg", self.mass_kg, "finite and > 0", positive)?;
        check("mass_factor", self.mass_factor, "finite and >= 1", |v| {
            v >= 1.0
        })?;
        check(
            "drag_coefficient",
            self.drag_coefficient,
            "finite and >= 0",
            |v| v >= 0.0,
        )?;
        check(
            "frontal_area_m2",
            self.frontal_area_m2,
            "finite and > 0",
            positive,
        )?;
        check(
            "air_density_kg_m3",
            self.air_density_kg_m3,
            "finite and > 0",
            positive,
        )?;
        check(
            "wheel_radius_m",
            self.wheel_radius_m,
            "finite and > 0",
            positive,
        )?;
        check(
            "auxiliary_power_w",
            self.auxiliary_power_w,
            "finite and >= 0",
            |v| v >= 0.0,
        )?;
        check(
            "gravity_m_s2",
            self.gravity_m_s2,
            "finite and > 0",
            positive,
        )?;
        self.rolling_resistance.validate()?;
        self.battery.validate().map_err(|e| e.within("battery"))
    }

    /// Eqs. (1)-(2): the wheel request for a (mean) speed, acceleration and grade.
    ///
    /// # Errors
    /// [`Error::InvalidValue`] for a negative or non-finite speed or a
    /// non-finite acceleration or grade; [`Error::OutOfGrid`] from a rolling-resistance table.
    pub fn wheel_request(
        &self,
        speed_m_s: f64,
        acceleration_m_s2: f64,
        grade: f64,
    ) -> Result<WheelRequest, Error> {
        check("speed_m_s", speed_m_s, "finite and >= 0", |v| v >= 0.0)?;
        check("acceleration_m_s2", acceleration_m_s2, "finite", |_| true)?;
        check("grade", grade, "finite", |_| true)?;
        if speed_m_s == 0.0 {
            return Ok(WheelRequest::default());
        }
        let c_roll = self.rolling_resistance.coefficient(speed_m_s)?;
        // grade = tan(theta): cos and sin from it without the angle.
        let secant = (1.0 + grade * grade).sqrt();
        let (cos_theta, sin_theta) = (1.0 / secant, grade / secant);
        let m = self.mass_kg;
        let g = self.gravity_m_s2;
        let force_n = self.mass_factor * m * acceleration_m_s2
            + c_roll * m * g * cos_theta
            + 0.5
                * self.drag_coefficient
                * self.air_density_kg_m3
                * self.frontal_area_m2
                * speed_m_s
                * speed_m_s
            + m * g * sin_theta;
        Ok(WheelRequest {
            speed_rad_s: speed_m_s / self.wheel_radius_m,
            torque_nm: force_n * self.wheel_radius_m,
            power_w: force_n * speed_m_s,
            force_n,
        })
    }

    /// The wheel request of every step of a cycle (per-step convention of [`crate::cycle`]).
    ///
    /// # Errors
    /// [`Error::OutOfGrid`] from a rolling-resistance table that does not cover the cycle's speeds.
    pub fn road_load(&self, cycle: &DriveCycle) -> Result<RoadLoad, Error> {
        let requests = cycle
            .steps()
            .map(|s| self.wheel_request(s.speed_m_s, s.acceleration_m_s2, s.grade))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(RoadLoad {
            requests,
            step_s: cycle.step_s(),
        })
    }
}
