//! The Speed4E two-motor topology: EM1 through ST1 (fixed ratio) and EM2
//! through ST2 (two gears and neutral) both drive the wheels.
//!
//! For a wheel request (speed, torque) and a control (EM1 torque, ST2 gear)
//! the whole operating point follows:
//!
//! 1. EM1 turns at `w_EM1 = i_ST1 w_wheel` and gives `T_ST1 = i_ST1 (T_EM1 - T_loss,ST1)`
//!    at the wheel (see [`crate::transmission`] for the loss convention).
//! 2. In gear 1 or 2, EM2 turns at `w_EM2 = i_ST2(G) w_wheel` and its torque
//!    closes eq. (3), `T_req = T_ST1 + T_ST2 + T_brake`, solved exactly on the
//!    piecewise-linear loss row of ST2 at that speed. If EM2 would have to go
//!    below its generating limit, it sits at the limit and the friction brake
//!    takes the rest (`T_brake <= 0`). Above its motoring limit the point is infeasible.
//! 3. In neutral EM2 is decoupled and off (speed, torque and losses 0), ST2's
//!    output drags with `T_drag(w_wheel)`, and `T_req = T_ST1 - T_drag + T_brake`.
//! 4. At rest (`w_wheel = 0`) the gear loss torques and the neutral drag,
//!    which oppose motion, are zero (friction at rest is static and held by
//!    the brake); no power is lost either way.
//! 5. Eq. (4): `P_batt = P_el,EM1 + P_el,EM2 + P_aux` with `P_el = T w + machine
//!    loss + inverter loss`; then the battery limits.
//!
//! Every point satisfies the energy balance `P_batt = T_req w_wheel + losses of
//! EM1, PE1, ST1, EM2, PE2, ST2, neutral drag, brake + P_aux` (see [`OperatingPoint`]).
//!
//! The wheel speed is constant within a stage of an optimiser, so
//! [`Speed4e::at_wheel_speed`] resolves every map's speed dependence once into
//! 1-D torque rows; [`Speed4eAtSpeed::operating_point`] then costs a few
//! table look-ups and allocates nothing.

use lifedrive_load::LoadOptions;
use std::path::{Path, PathBuf};

use crate::grid::{Map2d, lerp, segment};
use crate::machine::uncovered;
use crate::transmission::invert_loss_row;
use crate::{Battery, BatteryDraw, ElectricMachine, Error, Infeasible, Transmission, Vehicle};

/// The position of ST2: neutral or one of its two gears (the paper's `G in {0, 1, 2}`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum St2Gear {
    /// No gear engaged: EM2 decoupled (index 0).
    Neutral,
    /// First gear, the high ratio (index 1).
    First,
    /// Second gear, the low ratio (index 2).
    Second,
}

impl St2Gear {
    /// All positions in index order.
    pub const ALL: [Self; 3] = [Self::Neutral, Self::First, Self::Second];

    /// The paper's index: 0 neutral, 1 first, 2 second.
    #[must_use]
    pub fn index(self) -> u8 {
        match self {
            Self::Neutral => 0,
            Self::First => 1,
            Self::Second => 2,
        }
    }

    /// The position for a paper index, `None` above 2.
    #[must_use]
    pub fn from_index(index: u8) -> Option<Self> {
        Self::ALL.get(usize::from(index)).copied()
    }
}

/// One machine at an operating point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MachinePoint {
    /// Shaft speed, rad/s.
    pub speed_rad_s: f64,
    /// Shaft torque, N m (positive motoring).
    pub torque_nm: f64,
    /// Machine loss, W.
    pub machine_loss_w: f64,
    /// Inverter loss, W.
    pub inverter_loss_w: f64,
    /// Electric power drawn at the DC link, `T w + losses`, W.
    pub electric_power_w: f64,
}

impl MachinePoint {
    /// Mechanical shaft power `T w`, W.
    #[must_use]
    pub fn shaft_power_w(&self) -> f64 {
        self.torque_nm * self.speed_rad_s
    }
}

/// The EM1 half of an operating point at one speed ([`Speed4eAtSpeed::em1_side`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Em1Side {
    /// EM1 with inverter 1.
    pub point: MachinePoint,
    /// ST1's loss torque at EM1, N m.
    pub st1_loss_nm: f64,
    /// ST1's torque at the wheel, N m.
    pub st1_output_torque_nm: f64,
}

impl Em1Side {
    /// The torque ST2 must deliver at the wheel in gear for a wheel torque: the request less
    /// ST1's output. Two wheel torques with the same value here give the same in-gear
    /// operating point, bit for bit (a tiny request vanishes in the subtraction).
    #[must_use]
    #[inline]
    pub fn st2_needed_nm(&self, wheel_torque_nm: f64) -> f64 {
        Self::needed(wheel_torque_nm, self.st1_output_torque_nm)
    }

    #[inline(always)]
    fn needed(wheel_torque_nm: f64, st1_output_torque_nm: f64) -> f64 {
        wheel_torque_nm - st1_output_torque_nm
    }
}

/// Where an EM1 torque lies on the torque axes of EM1's and ST1's maps
/// ([`Speed4eAtSpeed::em1_place`]): it depends on the torque alone, not on the speed, so a
/// caller evaluating a fixed grid of torques at many speeds finds it once per torque
/// ([`Speed4eAtSpeed::em1_side_at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Em1Place {
    torque_nm: f64,
    machine: (usize, f64),
    inverter: (usize, f64),
    gear: (usize, f64),
}

impl Em1Place {
    /// The torque placed, N m.
    #[must_use]
    pub fn torque_nm(&self) -> f64 {
        self.torque_nm
    }
}

/// What a stage table reads of an in-gear operating point ([`Speed4eAtSpeed::complete_draw`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Em2Draw {
    /// EM2's torque, N m.
    pub em2_torque_nm: f64,
    /// EM2's speed, rad/s.
    pub em2_speed_rad_s: f64,
    /// The battery's terminal power, eq. (4), W.
    pub battery_power_w: f64,
}

/// Where ST2's needed wheel torque puts EM2 in one gear ([`Em2Screen::range`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Em2Range {
    /// Past EM2's motoring limit: [`Speed4eAtSpeed::complete`] gives
    /// [`Infeasible::Em2TorqueAboveMax`].
    PastMax,
    /// Below EM2's generating limit: EM2 sits at the limit and the brake takes the rest
    /// ([`Speed4eAtSpeed::complete_at_em2_min`] is `complete`'s point).
    AtMin,
    /// Neither is certain without solving ST2's loss row: call `complete`.
    Solve,
}

/// Bounds of one gear at one speed on ST2's needed wheel torque
/// ([`Em1Side::st2_needed_nm`]) that tell, without solving ST2's loss row, whether EM2 is past
/// its motoring limit or at its generating limit, and EM2's point at that limit
/// ([`Speed4eAtSpeed::em2_screen`]).
///
/// The bounds are node values of the row (a solution in a segment lies between the segment's
/// torques), so the verdicts are certain, not approximations: a needed torque near a limit is
/// [`Em2Range::Solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Em2Screen {
    /// Whether the gear is the second.
    second: bool,
    ratio: f64,
    /// `needed / ratio` at or above: past the motoring limit.
    past_max: f64,
    /// `needed / ratio` below: under the generating limit.
    below_min: f64,
    /// EM2 at its generating limit.
    at_min: MachinePoint,
}

impl Em2Screen {
    /// Where `needed_nm` (ST2's needed wheel torque) puts EM2; a NaN is [`Em2Range::Solve`].
    #[must_use]
    #[inline(always)]
    pub fn range(&self, needed_nm: f64) -> Em2Range {
        // The argument of `PathAtSpeed::invert` in `complete`, the same bits.
        self.range_of(needed_nm / self.ratio)
    }

    /// [`Em2Screen::range`] of `u`, the needed torque over the ratio.
    #[inline(always)]
    fn range_of(&self, u: f64) -> Em2Range {
        if u >= self.past_max {
            Em2Range::PastMax
        } else if u < self.below_min {
            Em2Range::AtMin
        } else {
            Em2Range::Solve
        }
    }

    /// EM2's point at its generating limit ([`Em2Range::AtMin`]'s EM2 point).
    #[must_use]
    pub fn at_min(&self) -> &MachinePoint {
        &self.at_min
    }
}

/// A feasible operating point with every power and loss (all in W, losses `>= 0`).
///
/// Energy balance: `battery.terminal_power_w == wheel_power_w() + total_loss_w()
/// + auxiliary_power_w`, and with a cell model `battery.chemical_power_w` adds
/// `battery.resistive_loss_w`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatingPoint {
    /// The ST2 position.
    pub gear: St2Gear,
    /// Wheel speed, rad/s.
    pub wheel_speed_rad_s: f64,
    /// Requested wheel torque, N m.
    pub wheel_torque_nm: f64,
    /// EM1 with inverter 1.
    pub em1: MachinePoint,
    /// EM2 with inverter 2 (all zero in neutral).
    pub em2: MachinePoint,
    /// ST1's torque at the wheel, N m.
    pub st1_output_torque_nm: f64,
    /// ST1's mesh and no-load loss, W.
    pub st1_loss_w: f64,
    /// ST2's torque at the wheel in gear, N m (0 in neutral).
    pub st2_output_torque_nm: f64,
    /// ST2's loss in gear, W.
    pub st2_loss_w: f64,
    /// Neutral drag torque opposing motion at the wheel, N m (`>= 0`, 0 in gear).
    pub neutral_drag_torque_nm: f64,
    /// Neutral drag loss, W.
    pub neutral_drag_loss_w: f64,
    /// Friction-brake torque at the wheel, N m (`<= 0`).
    pub brake_torque_nm: f64,
    /// Friction-brake loss, W.
    pub brake_loss_w: f64,
    /// Auxiliary power, W.
    pub auxiliary_power_w: f64,
    /// What the battery delivers.
    pub battery: BatteryDraw,
}

impl OperatingPoint {
    /// Requested wheel power `T_req w_wheel`, W.
    #[must_use]
    pub fn wheel_power_w(&self) -> f64 {
        self.wheel_torque_nm * self.wheel_speed_rad_s
    }

    /// Battery terminal power, eq. (4), W.
    #[must_use]
    pub fn battery_power_w(&self) -> f64 {
        self.battery.terminal_power_w
    }

    /// Sum of all powertrain losses between the battery terminals and the
    /// wheel (machines, inverters, gears, neutral drag, brake), W.
    #[must_use]
    pub fn total_loss_w(&self) -> f64 {
        self.em1.machine_loss_w
            + self.em1.inverter_loss_w
            + self.em2.machine_loss_w
            + self.em2.inverter_loss_w
            + self.st1_loss_w
            + self.st2_loss_w
            + self.neutral_drag_loss_w
            + self.brake_loss_w
    }
}

/// The Speed4E powertrain: vehicle (with battery), two machines and two transmissions.
#[derive(Debug, Clone, PartialEq)]
pub struct Speed4e {
    vehicle: Vehicle,
    em1: ElectricMachine,
    em2: ElectricMachine,
    st1: Transmission,
    st2: Transmission,
    max_wheel_speed_rad_s: f64,
}

/// File names inside a model directory.
const FILES: [&str; 5] = ["vehicle.ron", "em1.ron", "em2.ron", "st1.ron", "st2.ron"];

impl Speed4e {
    /// Checks that the parts fit together and builds the model.
    ///
    /// ST1 must have exactly one gear and ST2 exactly two (`gears[0]` first).
    /// Each gear's loss map must cover its machine's torque envelope and the
    /// input speeds it can see (EM1 always; EM2 up to its maximum or the
    /// highest wheel speed EM1 allows, whichever is lower), and the neutral
    /// drag the wheel speeds up to EM1's limit, unless its policy is
    /// [`crate::OutOfGrid::Clamp`].
    ///
    /// # Errors
    /// [`Error::InvalidComponent`] naming the part (`st1`, `st2.gears[1]`, ...)
    /// and what does not fit; the vehicle's validation errors.
    pub fn new(
        vehicle: Vehicle,
        em1: ElectricMachine,
        em2: ElectricMachine,
        st1: Transmission,
        st2: Transmission,
    ) -> Result<Self, Error> {
        vehicle.validate()?;
        let count = |name: &str, t: &Transmission, n: usize| {
            if t.gears().len() == n {
                Ok(())
            } else {
                Err(Error::InvalidComponent {
                    field: format!("{name}.gears"),
                    problem: format!("Speed4E needs {n} gear(s) here, found {}", t.gears().len()),
                })
            }
        };
        count("st1", &st1, 1)?;
        count("st2", &st2, 2)?;
        let st1_ratio = st1.gears()[0].ratio();
        let max_wheel_speed_rad_s = em1.max_speed_rad_s() / st1_ratio;
        let cover = |name: String, map: &Map2d, machine: &ElectricMachine, max_speed: f64| {
            let (lo, hi) = (
                machine.min_torque_nm().min_y(),
                machine.max_torque_nm().max_y(),
            );
            if !map.covers_x(0.0, max_speed) {
                return Err(uncovered(
                    &format!("{name}.x"),
                    "input speeds",
                    0.0,
                    max_speed,
                    map.x(),
                ));
            }
            if !map.covers_y(lo, hi) {
                return Err(uncovered(
                    &format!("{name}.y"),
                    "machine torques",
                    lo,
                    hi,
                    map.y(),
                ));
            }
            Ok(())
        };
        cover(
            "st1.gears[0].loss_torque_nm".to_owned(),
            st1.gears()[0].loss_torque_nm(),
            &em1,
            em1.max_speed_rad_s(),
        )?;
        for (k, gear) in st2.gears().iter().enumerate() {
            let reachable = em2
                .max_speed_rad_s()
                .min(max_wheel_speed_rad_s * gear.ratio());
            cover(
                format!("st2.gears[{k}].loss_torque_nm"),
                gear.loss_torque_nm(),
                &em2,
                reachable,
            )?;
        }
        if let Some(drag) = st2.neutral_drag_torque_nm()
            && !drag.covers(0.0, max_wheel_speed_rad_s)
        {
            return Err(uncovered(
                "st2.neutral_drag_torque_nm.x",
                "wheel speeds",
                0.0,
                max_wheel_speed_rad_s,
                drag.x(),
            ));
        }
        Ok(Self {
            vehicle,
            em1,
            em2,
            st1,
            st2,
            max_wheel_speed_rad_s,
        })
    }

    /// Loads `vehicle.ron`, `em1.ron`, `em2.ron`, `st1.ron` and `st2.ron` from
    /// a directory (such as `maps/speed4e`) and builds the model; implausible values are errors.
    ///
    /// # Errors
    /// Any loading error naming its file; [`Error::InFile`] naming the
    /// transmission file when the parts do not fit together.
    pub fn from_dir(dir: impl AsRef<Path>) -> Result<Self, Error> {
        Self::from_dir_with(dir, LoadOptions::default()).map(|(m, _)| m)
    }

    /// As [`Speed4e::from_dir`], with load options; returns the warnings of every file.
    ///
    /// # Errors
    /// As [`Speed4e::from_dir`].
    pub fn from_dir_with(
        dir: impl AsRef<Path>,
        options: LoadOptions,
    ) -> Result<(Self, Vec<Error>), Error> {
        let dir = dir.as_ref();
        let [vehicle, em1, em2, st1, st2] = FILES.map(|f| dir.join(f));
        let (v, mut warnings) = Vehicle::from_ron_file_with(&vehicle, options)?;
        let (m1, w1) = ElectricMachine::from_ron_file_with(&em1, options)?;
        let (m2, w2) = ElectricMachine::from_ron_file_with(&em2, options)?;
        let (t1, w3) = Transmission::from_ron_file_with(&st1, options)?;
        let (t2, w4) = Transmission::from_ron_file_with(&st2, options)?;
        warnings.extend([w1, w2, w3, w4].into_iter().flatten());
        let model = Self::new(v, m1, m2, t1, t2);
        let model = model.map_err(|e| {
            let path: PathBuf = match &e {
                Error::InvalidComponent { field, .. } if field.starts_with("st1") => st1,
                Error::InvalidComponent { field, .. } if field.starts_with("st2") => st2,
                _ => vehicle,
            };
            Error::InFile {
                path,
                error: Box::new(e),
            }
        })?;
        Ok((model, warnings))
    }

    /// The vehicle.
    #[must_use]
    pub fn vehicle(&self) -> &Vehicle {
        &self.vehicle
    }

    /// The battery (part of the vehicle description).
    #[must_use]
    pub fn battery(&self) -> &Battery {
        &self.vehicle.battery
    }

    /// EM1 (with inverter 1), coupled through ST1.
    #[must_use]
    pub fn em1(&self) -> &ElectricMachine {
        &self.em1
    }

    /// EM2 (with inverter 2), coupled through ST2.
    #[must_use]
    pub fn em2(&self) -> &ElectricMachine {
        &self.em2
    }

    /// ST1, the fixed-ratio transmission.
    #[must_use]
    pub fn st1(&self) -> &Transmission {
        &self.st1
    }

    /// ST2, the two-speed transmission with neutral.
    #[must_use]
    pub fn st2(&self) -> &Transmission {
        &self.st2
    }

    /// Highest wheel speed EM1 allows (`max_speed / i_ST1`), rad/s.
    #[must_use]
    pub fn max_wheel_speed_rad_s(&self) -> f64 {
        self.max_wheel_speed_rad_s
    }

    /// The overall ratio of an ST2 position (`None` for neutral).
    #[must_use]
    pub fn st2_ratio(&self, gear: St2Gear) -> Option<f64> {
        match gear {
            St2Gear::Neutral => None,
            St2Gear::First => self.st2.gears().first().map(crate::Gear::ratio),
            St2Gear::Second => self.st2.gears().get(1).map(crate::Gear::ratio),
        }
    }

    /// Resolves every map at one wheel speed, for fast repeated operating points.
    ///
    /// Over-speed is not an error here: the slice reports it from every
    /// [`Speed4eAtSpeed::operating_point`] that would need it.
    ///
    /// # Errors
    /// [`Error::InvalidValue`] for a negative or non-finite wheel speed.
    pub fn at_wheel_speed(&self, wheel_speed_rad_s: f64) -> Result<Speed4eAtSpeed<'_>, Error> {
        let mut slice = Speed4eAtSpeed::empty(self);
        slice.set_wheel_speed(wheel_speed_rad_s)?;
        Ok(slice)
    }

    /// One operating point without keeping a slice (convenient, slower).
    ///
    /// The outer `Result` is bad input, the inner one the outcome.
    ///
    /// # Errors
    /// As [`Speed4e::at_wheel_speed`].
    pub fn operating_point(
        &self,
        wheel_speed_rad_s: f64,
        wheel_torque_nm: f64,
        em1_torque_nm: f64,
        gear: St2Gear,
    ) -> Result<Result<OperatingPoint, Infeasible>, Error> {
        Ok(self.at_wheel_speed(wheel_speed_rad_s)?.operating_point(
            wheel_torque_nm,
            em1_torque_nm,
            gear,
        ))
    }
}

/// A validated axis and, when its nodes are evenly spaced, the reciprocal of
/// the spacing, so the segment is found by arithmetic instead of a search.
#[derive(Debug, Clone, Copy)]
struct Axis<'a> {
    nodes: &'a [f64],
    inverse_step: Option<f64>,
}

impl<'a> Axis<'a> {
    fn new(nodes: &'a [f64]) -> Self {
        let n = nodes.len();
        let step = (nodes[n - 1] - nodes[0]) / (n - 1) as f64;
        let uniform = nodes
            .iter()
            .enumerate()
            .all(|(k, &v)| (v - (nodes[0] + k as f64 * step)).abs() <= 1e-9 * step);
        Self {
            nodes,
            inverse_step: uniform.then(|| 1.0 / step),
        }
    }

    /// Segment index and weight for `v` clamped to the axis: the same segment
    /// as the binary search of [`crate::grid`] (the guess is corrected by one
    /// where rounding puts it next to the right one).
    #[inline]
    fn locate(&self, v: f64) -> (usize, f64) {
        let a = self.nodes;
        let last = a.len() - 1;
        let v = v.clamp(a[0], a[last]);
        let j = match self.inverse_step {
            Some(inv) => {
                // v >= a[0] so the cast is of a non-negative finite number.
                let mut j = (((v - a[0]) * inv) as usize).min(last - 1);
                if j > 0 && v < a[j] {
                    j -= 1;
                } else if j + 1 < last && v >= a[j + 1] {
                    j += 1;
                }
                j
            }
            None => segment(a, v),
        };
        (j, (v - a[j]) / (a[j + 1] - a[j]))
    }
}

/// The hot-path interpolation of losses on a resolved row: exact at nodes; an
/// ulp of rounding beyond the neighbours is irrelevant for a loss, so the
/// clamp of [`crate::grid`]'s interpolation (which matters for limits) is left out.
#[inline]
fn lerp_at(values: &[f64], (j, t): (usize, f64)) -> f64 {
    (1.0 - t) * values[j] + t * values[j + 1]
}

/// [`lerp`] with comparisons instead of `f64::max` and `f64::min` (whose NaN handling costs
/// more than the interpolation) where that gives the same bits: nodes ordered `y0 < y1` and
/// neither zero (a tie of the sum with a node is then never between signed zeros, the one case
/// where `max` and `min` may pick either) and a sum that is not NaN; else `lerp` itself.
#[inline(always)]
fn lerp_rising(y0: f64, y1: f64, t: f64) -> f64 {
    let r = (1.0 - t) * y0 + t * y1;
    if y0 < y1 && y0 != 0.0 && y1 != 0.0 && !r.is_nan() {
        let r = if r < y0 { y0 } else { r };
        if r > y1 { y1 } else { r }
    } else {
        lerp(y0, y1, t)
    }
}

/// One machine and its gear resolved at one speed.
#[derive(Debug, Clone)]
struct PathAtSpeed<'a> {
    /// Over-speed of the machine at this wheel speed, if any.
    over_speed: Option<Infeasible>,
    speed_rad_s: f64,
    ratio: f64,
    min_torque_nm: f64,
    max_torque_nm: f64,
    machine_axis: Axis<'a>,
    machine_loss_w: Vec<f64>,
    inverter_axis: Axis<'a>,
    inverter_loss_w: Vec<f64>,
    /// Whether the machine and inverter maps share their torque axis (one look-up for both).
    shared_axis: bool,
    /// Whether the gear map has the machine map's torque axis (one look-up for all three).
    gear_shares_machine_axis: bool,
    gear_axis: Axis<'a>,
    gear_loss_nm: Vec<f64>,
    /// `y_j - T_loss,j` on the gear axis, strictly increasing (validated).
    gear_net_nm: Vec<f64>,
    /// Segments per N m of `gear_net_nm`'s span: [`PathAtSpeed::invert`]'s first guess.
    gear_net_density: f64,
    /// The speed axis of the machine's loss map, and whether the inverter's and the gear's
    /// loss maps have it too (then one speed is placed once for the three rows).
    speed_axis: Axis<'a>,
    rows_share_speed_axis: bool,
    /// The speed axis of the machine's maximum torque curve, and whether its minimum has it.
    limit_axis: Axis<'a>,
    limits_share_axis: bool,
}

impl<'a> PathAtSpeed<'a> {
    fn new(machine: &'a ElectricMachine, gear: &'a crate::Gear) -> Self {
        let machine_axis = Axis::new(machine.machine_loss_w().y());
        let inverter_axis = Axis::new(machine.inverter_loss_w().y());
        Self {
            over_speed: None,
            speed_rad_s: 0.0,
            ratio: gear.ratio(),
            min_torque_nm: 0.0,
            max_torque_nm: 0.0,
            shared_axis: machine.machine_loss_w().y() == machine.inverter_loss_w().y(),
            gear_shares_machine_axis: machine.machine_loss_w().y() == gear.loss_torque_nm().y(),
            machine_axis,
            machine_loss_w: Vec::new(),
            inverter_axis,
            inverter_loss_w: Vec::new(),
            gear_axis: Axis::new(gear.loss_torque_nm().y()),
            gear_loss_nm: Vec::new(),
            gear_net_nm: Vec::new(),
            gear_net_density: 0.0,
            speed_axis: Axis::new(machine.machine_loss_w().x()),
            rows_share_speed_axis: machine.machine_loss_w().x() == machine.inverter_loss_w().x()
                && machine.machine_loss_w().x() == gear.loss_torque_nm().x(),
            limit_axis: Axis::new(machine.max_torque_nm().x()),
            limits_share_axis: machine.min_torque_nm().x() == machine.max_torque_nm().x(),
        }
    }

    /// Resolves the rows at `speed_rad_s`, a speed within the machine's range.
    /// [`Speed4e::new`] checked that every map covers the speeds it can see
    /// (up to a rounding slack) or clamps, so evaluating clamped is exact here
    /// and cannot fail.
    fn fill(
        &mut self,
        machine: &ElectricMachine,
        gear: &crate::Gear,
        speed_rad_s: f64,
        over_speed: Option<Infeasible>,
    ) {
        self.speed_rad_s = speed_rad_s;
        self.over_speed = over_speed;
        if over_speed.is_some() {
            return;
        }
        // Where the axes are shared the speed is placed once: `Axis::locate` is the clamp,
        // segment and weight that `eval_clamped` and `fill_row_at_x_clamped` find (the same
        // bits).
        let (min, max) = (machine.min_torque_nm(), machine.max_torque_nm());
        if self.limits_share_axis {
            let (j, t) = self.limit_axis.locate(speed_rad_s);
            let (lo, hi) = (min.y(), max.y());
            self.min_torque_nm = lerp(lo[j], lo[j + 1], t);
            self.max_torque_nm = lerp(hi[j], hi[j + 1], t);
        } else {
            self.min_torque_nm = min.eval_clamped(speed_rad_s);
            self.max_torque_nm = max.eval_clamped(speed_rad_s);
        }
        let map = gear.loss_torque_nm();
        // At rest there is no loss torque, as in `Gear::loss_torque_at`.
        let at_rest = speed_rad_s == 0.0;
        if self.rows_share_speed_axis {
            let (i, t) = self.speed_axis.locate(speed_rad_s);
            if self.shared_axis {
                // The same axes: both machine rows in one pass.
                machine.machine_loss_w().fill_rows_in_segment(
                    machine.inverter_loss_w(),
                    i,
                    t,
                    &mut self.machine_loss_w,
                    &mut self.inverter_loss_w,
                );
            } else {
                machine
                    .machine_loss_w()
                    .fill_row_in_segment(i, t, &mut self.machine_loss_w);
                machine
                    .inverter_loss_w()
                    .fill_row_in_segment(i, t, &mut self.inverter_loss_w);
            }
            // The loss row and the net row `y_j - T_loss,j` in one pass.
            map.fill_row_and_net_in_segment(
                i,
                t,
                at_rest,
                &mut self.gear_loss_nm,
                &mut self.gear_net_nm,
            );
        } else {
            machine
                .machine_loss_w()
                .fill_row_at_x_clamped(speed_rad_s, &mut self.machine_loss_w);
            machine
                .inverter_loss_w()
                .fill_row_at_x_clamped(speed_rad_s, &mut self.inverter_loss_w);
            map.fill_row_at_x_clamped(speed_rad_s, &mut self.gear_loss_nm);
            if at_rest {
                self.gear_loss_nm.iter_mut().for_each(|l| *l = 0.0);
            }
            self.gear_net_nm.clear();
            self.gear_net_nm
                .extend(map.y().iter().zip(&self.gear_loss_nm).map(|(t, l)| t - l));
        }
        let g = &self.gear_net_nm;
        // A strictly increasing row of at least two nodes (validated): a positive span.
        self.gear_net_density = match (g.first(), g.last()) {
            (Some(&first), Some(&last)) if last > first => (g.len() - 1) as f64 / (last - first),
            _ => 0.0,
        };
    }

    /// The machine point for `torque_nm`, whose place on the machine map's
    /// torque axis is `at`.
    #[inline]
    fn machine_point(&self, torque_nm: f64, at: (usize, f64)) -> MachinePoint {
        let at_inverter = if self.shared_axis {
            at
        } else {
            self.inverter_axis.locate(torque_nm)
        };
        self.machine_point_at(torque_nm, at, at_inverter)
    }

    /// The machine point for `torque_nm`, whose places on the machine and
    /// inverter maps' torque axes are `at` and `at_inverter`.
    #[inline]
    fn machine_point_at(
        &self,
        torque_nm: f64,
        at: (usize, f64),
        at_inverter: (usize, f64),
    ) -> MachinePoint {
        let machine_loss_w = lerp_at(&self.machine_loss_w, at);
        let inverter_loss_w = lerp_at(&self.inverter_loss_w, at_inverter);
        MachinePoint {
            speed_rad_s: self.speed_rad_s,
            torque_nm,
            machine_loss_w,
            inverter_loss_w,
            electric_power_w: torque_nm * self.speed_rad_s + machine_loss_w + inverter_loss_w,
        }
    }

    /// The place of `torque_nm` on the machine axis, reusing its place `at_gear`
    /// on the gear axis when the axes are the same.
    #[inline]
    fn machine_place(&self, torque_nm: f64, at_gear: (usize, f64)) -> (usize, f64) {
        if self.gear_shares_machine_axis {
            at_gear
        } else {
            self.machine_axis.locate(torque_nm)
        }
    }

    /// EM2's torque closing eq. (3) for ST2's needed wheel torque (this path in gear), its
    /// place on the gear axis and ST2's output: at the generating limit if the solution is
    /// below it (the brake takes the rest).
    ///
    /// # Errors
    /// [`Infeasible::Em2TorqueAboveMax`] past the motoring limit (or for a NaN).
    #[inline(always)]
    fn close(&self, needed_nm: f64) -> Result<(f64, (usize, f64), f64), Infeasible> {
        let (torque_nm, at_gear) = self.invert(needed_nm / self.ratio);
        if torque_nm.is_nan() || torque_nm > self.max_torque_nm {
            return Err(Infeasible::Em2TorqueAboveMax {
                torque_nm,
                max_nm: self.max_torque_nm,
            });
        }
        Ok(if torque_nm < self.min_torque_nm {
            // EM2 at its generating limit; the brake takes the rest.
            let t = self.min_torque_nm;
            let at = self.gear_axis.locate(t);
            (t, at, self.ratio * (t - lerp_at(&self.gear_loss_nm, at)))
        } else {
            (torque_nm, at_gear, needed_nm)
        })
    }

    /// Solves `T - T_loss(T) = u` on the gear row (see
    /// [`crate::transmission`]); returns the torque and its place on the gear
    /// axis. Beyond the row the loss is the edge loss, as when clamped.
    // Inlined: the stage tables call it once per control, and the call and its returned tuple
    // cost about a sixth of it.
    #[inline(always)]
    fn invert(&self, u: f64) -> (f64, (usize, f64)) {
        let (y, g) = (self.gear_axis.nodes, &self.gear_net_nm[..]);
        let n = y.len();
        if u < g[0] {
            return (u + (y[0] - g[0]), (0, 0.0));
        }
        if u > g[n - 1] {
            return (u + (y[n - 1] - g[n - 1]), (n - 2, 1.0));
        }
        let j = self.net_segment(u);
        let t = (u - g[j]) / (g[j + 1] - g[j]);
        (lerp_rising(y[j], y[j + 1], t), (j, t))
    }

    /// [`segment`] of `u` on `gear_net_nm` (the same index): a guess from the row's mean node
    /// spacing, corrected by walking (a row of nearly uniform spacing, as a gear's net torque
    /// is, needs a step or two).
    #[inline]
    fn net_segment(&self, u: f64) -> usize {
        let g = &self.gear_net_nm[..];
        let last = g.len() - 2;
        // A saturating cast: a NaN or negative guess is 0, as `segment` gives for NaN.
        let mut j = (((u - g[0]) * self.gear_net_density) as usize).min(last);
        while j < last && g[j + 1] <= u {
            j += 1;
        }
        while j > 0 && g[j] > u {
            j -= 1;
        }
        debug_assert_eq!(j, segment(g, u));
        j
    }
}

/// The Speed4E model at one wheel speed: every map reduced to 1-D torque rows.
///
/// Built by [`Speed4e::at_wheel_speed`]; [`Speed4eAtSpeed::set_wheel_speed`]
/// moves it to another speed reusing its buffers (no allocation after the first).
#[derive(Debug, Clone)]
pub struct Speed4eAtSpeed<'a> {
    model: &'a Speed4e,
    wheel_speed_rad_s: f64,
    em1: PathAtSpeed<'a>,
    em2: [PathAtSpeed<'a>; 2],
    neutral_drag_nm: f64,
}

impl<'a> Speed4eAtSpeed<'a> {
    fn empty(model: &'a Speed4e) -> Self {
        // Speed4e::new checked the gear counts (1 and 2), so the indexing holds.
        let st2 = model.st2.gears();
        Self {
            model,
            wheel_speed_rad_s: 0.0,
            em1: PathAtSpeed::new(&model.em1, &model.st1.gears()[0]),
            em2: [
                PathAtSpeed::new(&model.em2, &st2[0]),
                PathAtSpeed::new(&model.em2, &st2[1]),
            ],
            neutral_drag_nm: 0.0,
        }
    }

    /// Re-resolves the maps at another wheel speed, reusing the buffers.
    ///
    /// # Errors
    /// [`Error::InvalidValue`] for a negative or non-finite wheel speed.
    pub fn set_wheel_speed(&mut self, wheel_speed_rad_s: f64) -> Result<(), Error> {
        crate::error::check(
            "wheel_speed_rad_s",
            wheel_speed_rad_s,
            "finite and >= 0",
            |v| v >= 0.0,
        )?;
        let model = self.model;
        self.wheel_speed_rad_s = wheel_speed_rad_s;
        let over = |speed_rad_s: f64, machine: &ElectricMachine, em1: bool| {
            let max_rad_s = machine.max_speed_rad_s();
            (speed_rad_s > max_rad_s).then_some(if em1 {
                Infeasible::Em1OverSpeed {
                    speed_rad_s,
                    max_rad_s,
                }
            } else {
                Infeasible::Em2OverSpeed {
                    speed_rad_s,
                    max_rad_s,
                }
            })
        };
        let w1 = wheel_speed_rad_s * self.em1.ratio;
        self.em1.fill(
            &model.em1,
            &model.st1.gears()[0],
            w1,
            over(w1, &model.em1, true),
        );
        for (path, gear) in self.em2.iter_mut().zip(model.st2.gears()) {
            let w2 = wheel_speed_rad_s * path.ratio;
            path.fill(&model.em2, gear, w2, over(w2, &model.em2, false));
        }
        // The drag opposes motion, so it vanishes at rest (as the gear losses do).
        self.neutral_drag_nm = match model.st2.neutral_drag_torque_nm() {
            Some(drag) if wheel_speed_rad_s > 0.0 => drag.eval_clamped(wheel_speed_rad_s),
            _ => 0.0,
        };
        Ok(())
    }

    /// The wheel speed this slice is resolved at, rad/s.
    #[must_use]
    pub fn wheel_speed_rad_s(&self) -> f64 {
        self.wheel_speed_rad_s
    }

    /// The drag opposing motion at the wheel when ST2 is in neutral, N m (`>= 0`).
    #[must_use]
    pub fn neutral_drag_torque_nm(&self) -> f64 {
        self.neutral_drag_nm
    }

    /// EM1's torque limits `(min, max)` at this speed, N m, or its over-speed.
    ///
    /// # Errors
    /// [`Infeasible::Em1OverSpeed`] when EM1 cannot turn this fast.
    pub fn em1_torque_limits_nm(&self) -> Result<(f64, f64), Infeasible> {
        match self.em1.over_speed {
            Some(over) => Err(over),
            None => Ok((self.em1.min_torque_nm, self.em1.max_torque_nm)),
        }
    }

    /// EM2's torque limits `(min, max)` in a gear at this speed, N m, or its
    /// over-speed; `(0, 0)` in neutral.
    ///
    /// # Errors
    /// [`Infeasible::Em2OverSpeed`] when EM2 cannot turn this fast in that gear.
    pub fn em2_torque_limits_nm(&self, gear: St2Gear) -> Result<(f64, f64), Infeasible> {
        let Some(path) = self.em2_path(gear) else {
            return Ok((0.0, 0.0));
        };
        match path.over_speed {
            Some(over) => Err(over),
            None => Ok((path.min_torque_nm, path.max_torque_nm)),
        }
    }

    /// The EM1 torque whose ST1 output at the wheel is exactly `wheel_torque_nm`
    /// (the exact inverse of ST1 at this speed; limits are not checked).
    #[must_use]
    pub fn em1_torque_for_wheel_torque(&self, wheel_torque_nm: f64) -> f64 {
        let path = &self.em1;
        invert_loss_row(
            path.gear_axis.nodes,
            &path.gear_net_nm,
            wheel_torque_nm / path.ratio,
        )
    }

    /// The EM2 torque whose ST2 output at the wheel in `gear` is exactly
    /// `wheel_torque_nm` (the exact inverse of eq. (3)'s ST2 term; limits are
    /// not checked); `None` in neutral.
    #[must_use]
    pub fn em2_torque_for_wheel_torque(&self, gear: St2Gear, wheel_torque_nm: f64) -> Option<f64> {
        let path = self.em2_path(gear)?;
        Some(invert_loss_row(
            path.gear_axis.nodes,
            &path.gear_net_nm,
            wheel_torque_nm / path.ratio,
        ))
    }

    fn em2_path(&self, gear: St2Gear) -> Option<&PathAtSpeed<'a>> {
        match gear {
            St2Gear::Neutral => None,
            St2Gear::First => Some(&self.em2[0]),
            St2Gear::Second => Some(&self.em2[1]),
        }
    }

    /// The whole operating point for a requested wheel torque, an EM1 torque
    /// and an ST2 position, or the first limit of eq. (10) it violates.
    ///
    /// Checks, in order: EM1 over-speed, EM1 torque limits, EM2 over-speed
    /// (in gear), EM2 motoring limit (or, in neutral, whether EM1 alone
    /// suffices), battery limits. Allocation-free. The same as
    /// [`Speed4eAtSpeed::em1_side`] then [`Speed4eAtSpeed::complete`].
    ///
    /// # Errors
    /// The violated limit as an [`Infeasible`].
    // Inlined as both halves are: the stage tables' loop over a grid is where it runs.
    #[inline(always)]
    pub fn operating_point(
        &self,
        wheel_torque_nm: f64,
        em1_torque_nm: f64,
        gear: St2Gear,
    ) -> Result<OperatingPoint, Infeasible> {
        let em1 = self.em1_side(em1_torque_nm)?;
        self.complete(wheel_torque_nm, &em1, gear)
    }

    /// The part of an operating point that depends on the EM1 torque alone (at
    /// this speed): EM1's limits, its machine point and ST1's output. A caller
    /// that evaluates one EM1 torque for several wheel torques (the predicted
    /// stages of a receding horizon at one speed) computes it once.
    ///
    /// # Errors
    /// EM1's over-speed or torque limit as an [`Infeasible`].
    #[inline(always)]
    pub fn em1_side(&self, em1_torque_nm: f64) -> Result<Em1Side, Infeasible> {
        self.check_em1(em1_torque_nm)?;
        Ok(self.em1_side_unchecked(&self.em1_place(em1_torque_nm)))
    }

    /// EM1's over-speed and torque limits for `em1_torque_nm`.
    #[inline(always)]
    fn check_em1(&self, em1_torque_nm: f64) -> Result<(), Infeasible> {
        let em1 = &self.em1;
        if let Some(over) = em1.over_speed {
            return Err(over);
        }
        // A NaN torque fails too (here, or via NaN results below).
        if em1_torque_nm.is_nan() || em1_torque_nm > em1.max_torque_nm {
            return Err(Infeasible::Em1TorqueAboveMax {
                torque_nm: em1_torque_nm,
                max_nm: em1.max_torque_nm,
            });
        }
        if em1_torque_nm < em1.min_torque_nm {
            return Err(Infeasible::Em1TorqueBelowMin {
                torque_nm: em1_torque_nm,
                min_nm: em1.min_torque_nm,
            });
        }
        Ok(())
    }

    /// Where `em1_torque_nm` lies on EM1's map axes, for [`Speed4eAtSpeed::em1_side_at`]:
    /// the same at every speed of this model.
    #[must_use]
    #[inline]
    pub fn em1_place(&self, em1_torque_nm: f64) -> Em1Place {
        let em1 = &self.em1;
        let machine = em1.machine_axis.locate(em1_torque_nm);
        let gear = if em1.gear_shares_machine_axis {
            machine
        } else {
            em1.gear_axis.locate(em1_torque_nm)
        };
        let inverter = if em1.shared_axis {
            machine
        } else {
            em1.inverter_axis.locate(em1_torque_nm)
        };
        Em1Place {
            torque_nm: em1_torque_nm,
            machine,
            inverter,
            gear,
        }
    }

    /// [`Speed4eAtSpeed::em1_side`] of the torque `place` was found for (by
    /// [`Speed4eAtSpeed::em1_place`] of a slice of the same model): the same value, bit for
    /// bit, without locating the torque again.
    ///
    /// # Errors
    /// As [`Speed4eAtSpeed::em1_side`].
    #[inline(always)]
    pub fn em1_side_at(&self, place: &Em1Place) -> Result<Em1Side, Infeasible> {
        self.check_em1(place.torque_nm)?;
        Ok(self.em1_side_unchecked(place))
    }

    /// EM1's side at a placed torque within its limits.
    #[inline(always)]
    fn em1_side_unchecked(&self, place: &Em1Place) -> Em1Side {
        let em1 = &self.em1;
        let t = place.torque_nm;
        let st1_loss_nm = lerp_at(&em1.gear_loss_nm, place.gear);
        Em1Side {
            st1_output_torque_nm: em1.ratio * (t - st1_loss_nm),
            st1_loss_nm,
            point: em1.machine_point_at(t, place.machine, place.inverter),
        }
    }

    /// The operating point of `em1` (from [`Speed4eAtSpeed::em1_side`] at this
    /// speed) for a wheel torque and an ST2 position: EM2 closes eq. (3) in
    /// gear, EM1 alone in neutral. In gear the result depends on the wheel
    /// torque only through [`Em1Side::st2_needed_nm`].
    ///
    /// # Errors
    /// The violated limit as an [`Infeasible`] (the checks of
    /// [`Speed4eAtSpeed::operating_point`] after EM1's).
    // Inlined so that a caller needing a few fields (the stage tables: EM2's torque and the
    // battery power) does not build the whole point.
    #[inline(always)]
    pub fn complete(
        &self,
        wheel_torque_nm: f64,
        em1: &Em1Side,
        gear: St2Gear,
    ) -> Result<OperatingPoint, Infeasible> {
        let w = self.wheel_speed_rad_s;
        let (st1_loss_nm, st1_output_torque_nm, em1_point) =
            (em1.st1_loss_nm, em1.st1_output_torque_nm, em1.point);
        let em1 = &self.em1;
        let mut st2_output_torque_nm = 0.0;
        let mut st2_loss_w = 0.0;
        let mut em2_point = MachinePoint::default();
        let mut neutral_drag_torque_nm = 0.0;
        let brake_torque_nm;
        match self.em2_path(gear) {
            None => {
                neutral_drag_torque_nm = self.neutral_drag_nm;
                let required_nm = wheel_torque_nm + neutral_drag_torque_nm;
                let brake = wheel_torque_nm - st1_output_torque_nm + neutral_drag_torque_nm;
                // A rounding-level excess (from an exact inverse) is no shortfall.
                let slack = 1e-12 * (required_nm.abs() + st1_output_torque_nm.abs());
                if brake.is_nan() || brake > slack {
                    return Err(Infeasible::NeutralShortfall {
                        required_nm,
                        available_nm: st1_output_torque_nm,
                    });
                }
                brake_torque_nm = brake.min(0.0);
            }
            Some(path) => {
                if let Some(over) = path.over_speed {
                    return Err(over);
                }
                let needed_nm = Em1Side::needed(wheel_torque_nm, st1_output_torque_nm);
                let (em2_torque_nm, at_gear, output_nm) = path.close(needed_nm)?;
                st2_output_torque_nm = output_nm;
                st2_loss_w = lerp_at(&path.gear_loss_nm, at_gear) * path.speed_rad_s;
                brake_torque_nm = (needed_nm - output_nm).min(0.0);
                em2_point =
                    path.machine_point(em2_torque_nm, path.machine_place(em2_torque_nm, at_gear));
            }
        }
        let auxiliary_power_w = self.model.vehicle.auxiliary_power_w;
        let terminal_power_w =
            em1_point.electric_power_w + em2_point.electric_power_w + auxiliary_power_w;
        let battery = self.model.vehicle.battery.draw(terminal_power_w)?;
        Ok(OperatingPoint {
            gear,
            wheel_speed_rad_s: w,
            wheel_torque_nm,
            em1: em1_point,
            em2: em2_point,
            st1_output_torque_nm,
            st1_loss_w: st1_loss_nm * em1.speed_rad_s,
            st2_output_torque_nm,
            st2_loss_w,
            neutral_drag_torque_nm,
            neutral_drag_loss_w: neutral_drag_torque_nm * w,
            brake_torque_nm,
            brake_loss_w: if brake_torque_nm < 0.0 {
                -brake_torque_nm * w
            } else {
                0.0
            },
            auxiliary_power_w,
            battery,
        })
    }
}

impl Speed4eAtSpeed<'_> {
    /// The bounds of [`Em2Screen`] for `gear` at this speed; `None` in neutral or at EM2's
    /// over-speed.
    #[must_use]
    pub fn em2_screen(&self, gear: St2Gear) -> Option<Em2Screen> {
        let path = self.em2_path(gear)?;
        if path.over_speed.is_some() {
            return None;
        }
        let (y, g) = (path.gear_axis.nodes, &path.gear_net_nm[..]);
        let n = y.len().min(g.len());
        let (lo, hi) = (path.min_torque_nm, path.max_torque_nm);
        let (&y0, &g0, &y_end, &g_end) = (y.first()?, g.first()?, y.get(n - 1)?, g.get(n - 1)?);
        // `invert` beyond the row adds the edge's offset, `u + c`, monotone in `u`: every `u`
        // from `above` on is past the motoring limit, every `u` below `below` under the
        // generating limit.
        let above = first_sum_above(y_end - g_end, hi).max(g_end.next_up());
        let below = first_sum_not_below(y0 - g0, lo).min(g0);
        // In segment `j` (`g[j] <= u`, `j <= n - 2`) the solution lies in `[y[j], y[j + 1]]`
        // (`lerp` is clamped to the segment): from the first node `k <= n - 2` above the
        // motoring limit every `u >= g[k]` is past it, and below the last node `m >= 1` under
        // the generating limit every `u < g[m]` is under it.
        let past_max = match (0..n.saturating_sub(1)).find(|&k| y[k] > hi) {
            Some(k) if above <= g_end.next_up() => g[k],
            _ => above,
        };
        // (Only where the limits are ordered: under a limit above the other, EM2 may be past
        // both.)
        let below_min = match (1..n).rev().find(|&m| y[m] < lo) {
            Some(m) if lo <= hi && below >= g0 => g[m],
            _ if lo <= hi => below,
            _ => f64::NEG_INFINITY,
        };
        // `complete`'s clamped branch.
        let at = path.gear_axis.locate(lo);
        Some(Em2Screen {
            second: gear == St2Gear::Second,
            ratio: path.ratio,
            past_max,
            below_min,
            at_min: path.machine_point(lo, path.machine_place(lo, at)),
        })
    }

    /// [`Speed4eAtSpeed::complete`] in `screen`'s gear (from [`Speed4eAtSpeed::em2_screen`]
    /// at this speed) reduced to what a stage table reads: EM2's torque and speed and the
    /// battery's terminal power, the same bits, by the same functions, without building the
    /// whole point.
    ///
    /// # Errors
    /// As [`Speed4eAtSpeed::complete`] in that gear.
    #[inline(always)]
    pub fn complete_draw(
        &self,
        wheel_torque_nm: f64,
        em1: &Em1Side,
        screen: &Em2Screen,
    ) -> Result<Em2Draw, Infeasible> {
        let path = &self.em2[usize::from(screen.second)];
        if let Some(over) = path.over_speed {
            return Err(over);
        }
        let needed_nm = Em1Side::needed(wheel_torque_nm, em1.st1_output_torque_nm);
        let (em2_torque_nm, at_gear, _) = path.close(needed_nm)?;
        let em2 = path.machine_point(em2_torque_nm, path.machine_place(em2_torque_nm, at_gear));
        let terminal_power_w = em1.point.electric_power_w
            + em2.electric_power_w
            + self.model.vehicle.auxiliary_power_w;
        Ok(Em2Draw {
            em2_torque_nm,
            em2_speed_rad_s: em2.speed_rad_s,
            battery_power_w: self
                .model
                .vehicle
                .battery
                .draw(terminal_power_w)?
                .terminal_power_w,
        })
    }

    /// The battery's terminal power of `em1` (from [`Speed4eAtSpeed::em1_side`] at this
    /// speed) with EM2 at its generating limit (`screen` from [`Speed4eAtSpeed::em2_screen`]
    /// at this speed): [`Speed4eAtSpeed::complete`]'s battery power, the same bits, for a needed
    /// torque whose [`Em2Screen::range`] is [`Em2Range::AtMin`].
    ///
    /// # Errors
    /// The battery's limit as an [`Infeasible`].
    #[inline(always)]
    pub fn complete_at_em2_min(
        &self,
        em1: &Em1Side,
        screen: &Em2Screen,
    ) -> Result<f64, Infeasible> {
        let terminal_power_w = em1.point.electric_power_w
            + screen.at_min.electric_power_w
            + self.model.vehicle.auxiliary_power_w;
        Ok(self
            .model
            .vehicle
            .battery
            .draw(terminal_power_w)?
            .terminal_power_w)
    }
}

/// The least `x` with `x + c > bound` in floating point (the sum is monotone in `x`);
/// infinity if none is found.
fn first_sum_above(c: f64, bound: f64) -> f64 {
    first_where(bound - c, |x| x + c > bound)
}

/// The least `x` with `x + c >= bound` in floating point; every smaller `x` gives a sum below
/// `bound`. Negative infinity if none is found (no `x` is then certain to be below).
fn first_sum_not_below(c: f64, bound: f64) -> f64 {
    match first_where(bound - c, |x| x + c >= bound) {
        f64::INFINITY => f64::NEG_INFINITY,
        x => x,
    }
}

/// The least float at which the monotone predicate `holds` turns true, searched by ulps from
/// a `guess` within a few ulps of it; infinity when the guess is not finite or the search does
/// not settle.
fn first_where(guess: f64, holds: impl Fn(f64) -> bool) -> f64 {
    if !guess.is_finite() {
        return f64::INFINITY;
    }
    let mut x = guess;
    for _ in 0..64 {
        if holds(x) {
            break;
        }
        x = x.next_up();
    }
    for _ in 0..64 {
        if !holds(x) {
            return f64::INFINITY;
        }
        if !holds(x.next_down()) {
            return x;
        }
        x = x.next_down();
    }
    f64::INFINITY
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gear_indices_round_trip() {
        for g in St2Gear::ALL {
            assert_eq!(St2Gear::from_index(g.index()), Some(g));
        }
        assert_eq!(St2Gear::from_index(3), None);
    }

    /// `lerp_rising` is `lerp`, bit for bit, on nodes and weights of every kind (zeros of both
    /// signs, equal or falling nodes, NaN and weights outside `[0, 1]`).
    #[test]
    fn lerp_rising_is_lerp() {
        let values = [
            -43.0,
            -1.075,
            -0.0,
            0.0,
            1e-300,
            0.3,
            1.075,
            43.0,
            f64::INFINITY,
            f64::NAN,
        ];
        let mut weights = vec![-0.5, -0.0, 0.0, 1.0, 1.5, f64::NAN, f64::INFINITY];
        weights.extend((1..64).map(|k| f64::from(k) / 64.0));
        weights.extend((1..32).map(|k| (f64::from(k) * 0.7311).fract()));
        for &y0 in &values {
            for &y1 in &values {
                for &t in &weights {
                    let (a, b) = (lerp(y0, y1, t), lerp_rising(y0, y1, t));
                    assert_eq!(a.to_bits(), b.to_bits(), "{y0} {y1} {t}");
                }
            }
        }
        // On a row's segments, at weights from every place in them.
        let nodes: Vec<f64> = (0..=80).map(|k| -43.0 + 1.075 * f64::from(k)).collect();
        for pair in nodes.windows(2) {
            for k in 0..=1000 {
                let t = f64::from(k) / 1000.0;
                let (a, b) = (lerp(pair[0], pair[1], t), lerp_rising(pair[0], pair[1], t));
                assert_eq!(a.to_bits(), b.to_bits(), "{pair:?} {t}");
            }
        }
    }

    /// At and around the screen's bounds (where rounding decides) and across the rows, its
    /// verdicts are those of `invert` and the limits, at every speed of the committed maps.
    #[test]
    fn the_em2_screens_bounds_are_certain() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../maps/speed4e");
        let model = Speed4e::from_dir(dir).unwrap();
        let mut slice = model.at_wheel_speed(0.0).unwrap();
        let mut decided = 0;
        for k in 0..=240 {
            slice.set_wheel_speed(0.5 * f64::from(k)).unwrap();
            for (g, gear) in [St2Gear::First, St2Gear::Second].into_iter().enumerate() {
                let Some(screen) = slice.em2_screen(gear) else {
                    continue;
                };
                let path = &slice.em2[g];
                let (first, last) = (
                    path.gear_net_nm[0],
                    path.gear_net_nm[path.gear_net_nm.len() - 1],
                );
                let mut probes = vec![screen.past_max, screen.below_min];
                probes.extend(
                    (0..=400).map(|i| first - 5.0 + (last - first + 10.0) * f64::from(i) / 400.0),
                );
                for p in probes.into_iter().filter(|p| p.is_finite()) {
                    let mut u = p;
                    for _ in 0..4 {
                        u = u.next_down();
                    }
                    for _ in 0..9 {
                        let (t, _) = path.invert(u);
                        match screen.range_of(u) {
                            Em2Range::PastMax => assert!(t > path.max_torque_nm, "{u} {t}"),
                            Em2Range::AtMin => assert!(
                                t < path.min_torque_nm && path.min_torque_nm <= path.max_torque_nm,
                                "{u} {t}"
                            ),
                            Em2Range::Solve => decided -= 1,
                        }
                        decided += 1;
                        u = u.next_up();
                    }
                }
            }
        }
        assert!(decided > 0, "{decided}");
    }

    #[test]
    fn uniform_axis_locates_like_binary_search() {
        let nodes: Vec<f64> = (0..=80)
            .map(|k| -43.0 + 86.0 * f64::from(k) / 80.0)
            .collect();
        let axis = Axis::new(&nodes);
        assert!(axis.inverse_step.is_some());
        let mut v = -50.0;
        while v < 50.0 {
            let (j, t) = axis.locate(v);
            let clamped = v.clamp(-43.0, 43.0);
            assert_eq!(j, segment(&nodes, clamped), "{v}");
            assert!((0.0..=1.0).contains(&t), "{v}: {t}");
            v += 0.0137;
        }
        for (k, &node) in nodes.iter().enumerate() {
            let (j, t) = axis.locate(node);
            let values: Vec<f64> = (0..nodes.len()).map(|i| (i * i) as f64).collect();
            assert_eq!(lerp_at(&values, (j, t)), (k * k) as f64);
        }
    }
}
