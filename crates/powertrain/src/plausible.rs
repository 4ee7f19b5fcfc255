//! The plausible ranges of the physical parameters, checked when a file is loaded.
//!
//! A value outside its range is valid arithmetic but no real road vehicle has it: almost
//! surely a typo or a wrong unit (grams for kilograms, millimetres for metres). Loading
//! refuses it with [`crate::Error::Implausible`] at the value's line and column, unless the
//! load option [`lifedrive_load::Plausibility::Warn`] turns it into a warning. The reasons for
//! each bound are in docs/powertrain.md, "Plausible ranges". Components built in code are
//! not checked (a calibration may explore beyond them on purpose).

use lifedrive_load::PlausibleRange;

const fn range(min: f64, max: f64, unit: &'static str) -> PlausibleRange {
    PlausibleRange { min, max, unit }
}

/// Vehicle test mass: a light quadricycle with its driver to a fully loaded heavy truck.
pub const MASS_KG: PlausibleRange = range(100.0, 60_000.0, "kg");
/// Mass factor `e_i`: rotating parts add 2 to 15 % for cars, up to about 2 for a truck in a
/// low gear.
pub const MASS_FACTOR: PlausibleRange = range(1.0, 2.5, "");
/// Aerodynamic drag coefficient `c_aero`.
pub const DRAG_COEFFICIENT: PlausibleRange = range(0.0, 2.0, "");
/// Frontal area.
pub const FRONTAL_AREA_M2: PlausibleRange = range(0.3, 15.0, "m^2");
/// Air density: 5000 m altitude in summer to sea level at -50 degC.
pub const AIR_DENSITY_KG_M3: PlausibleRange = range(0.5, 1.6, "kg/m^3");
/// Rolling-resistance coefficient at any speed (each polynomial term alone, every table
/// value): 0.002 is a rail-like low, 0.3 loose sand.
pub const ROLLING_RESISTANCE: PlausibleRange = range(0.0, 0.3, "");
/// Linear rolling-resistance term, s/m: at most 0.3 added at 70 m/s.
pub const ROLLING_RESISTANCE_C1_S_PER_M: PlausibleRange = range(0.0, 0.3 / 70.0, "s/m");
/// Quadratic rolling-resistance term, s^2/m^2: at most 0.3 added at 70 m/s.
pub const ROLLING_RESISTANCE_C2_S2_PER_M2: PlausibleRange = range(0.0, 0.3 / 4900.0, "s^2/m^2");
/// Dynamic wheel radius: a 10-inch scooter wheel to a mining-truck tyre.
pub const WHEEL_RADIUS_M: PlausibleRange = range(0.1, 1.5, "m");
/// Auxiliary electric power.
pub const AUXILIARY_POWER_W: PlausibleRange = range(0.0, 50e3, "W");
/// Gravitational acceleration on the Earth's surface (poles, equator, mountains).
pub const GRAVITY_M_S2: PlausibleRange = range(9.76, 9.84, "m/s^2");
/// Battery power limits (each direction).
pub const BATTERY_POWER_W: PlausibleRange = range(0.0, 5e6, "W");
/// Battery open-circuit voltage.
pub const OPEN_CIRCUIT_VOLTAGE_V: PlausibleRange = range(10.0, 2000.0, "V");
/// Battery series resistance.
pub const RESISTANCE_OHM: PlausibleRange = range(0.0, 10.0, "ohm");
/// Machine speed limit: up to about 100 000 rpm.
pub const MACHINE_SPEED_RAD_S: PlausibleRange = range(1.0, 1.1e4, "rad/s");
/// Machine shaft torque, either sign (limit curves and loss-map torque axes).
pub const MACHINE_TORQUE_NM: PlausibleRange = range(-2e4, 2e4, "N m");
/// Rotor inertia.
pub const ROTOR_INERTIA_KG_M2: PlausibleRange = range(0.0, 20.0, "kg m^2");
/// Overall gear ratio, motor to wheel (an overdrive 0.1 to a two-stage hub reduction).
pub const GEAR_RATIO: PlausibleRange = range(0.1, 100.0, "");
/// Loss torque of a gear at its input, and neutral drag at the output.
pub const LOSS_TORQUE_NM: PlausibleRange = range(0.0, 2e3, "N m");
