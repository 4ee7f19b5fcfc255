//! The crate's one error type.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// What the vehicle lacks at a step it cannot follow.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Shortfall {
    /// The wheels need more torque than both motors can give together in any ST2 position.
    Torque {
        /// Requested wheel torque, N m.
        required_nm: f64,
        /// The most the motors give at this wheel speed (best ST2 position), N m.
        available_nm: f64,
        /// `required_nm - available_nm`, N m.
        shortfall_nm: f64,
    },
    /// Every control that meets the torque asks the battery for more than its discharge limit.
    Power {
        /// The least battery power of those controls, W.
        required_w: f64,
        /// The discharge limit, W.
        available_w: f64,
        /// `required_w - available_w`, W.
        shortfall_w: f64,
    },
    /// The wheel speed turns EM1 (always coupled through ST1) above its maximum speed.
    Speed {
        /// EM1 speed at this wheel speed, rad/s.
        em1_speed_rad_s: f64,
        /// EM1 maximum speed, rad/s.
        max_rad_s: f64,
        /// `em1_speed_rad_s - max_rad_s`, rad/s.
        shortfall_rad_s: f64,
    },
    /// Every control that follows the request loads a gear part past its static strength;
    /// the figures are those of the control of least overload.
    StaticLimit {
        /// Which part of eq. (14): 0 the ST1 sun, 1 the ST2 pinion.
        part: u8,
        /// Flank (pitting) or root (bending).
        mode: lifedrive_fatigue::FailureMode,
        /// Its stress, N/mm^2.
        stress_mpa: f64,
        /// Its static strength, N/mm^2.
        limit_mpa: f64,
    },
}

impl std::fmt::Display for Shortfall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Self::Torque {
                required_nm,
                available_nm,
                shortfall_nm,
            } => write!(
                f,
                "the wheels need {required_nm:.1} N m but the motors give at most \
                 {available_nm:.1} N m (short by {shortfall_nm:.1} N m)"
            ),
            Self::Power {
                required_w,
                available_w,
                shortfall_w,
            } => write!(
                f,
                "the battery would have to deliver {required_w:.0} W, above its limit \
                 {available_w:.0} W (short by {shortfall_w:.0} W)"
            ),
            Self::Speed {
                em1_speed_rad_s,
                max_rad_s,
                shortfall_rad_s,
            } => write!(
                f,
                "EM1 would turn at {em1_speed_rad_s:.1} rad/s, above its maximum \
                 {max_rad_s:.1} rad/s (too fast by {shortfall_rad_s:.1} rad/s)"
            ),
            Self::StaticLimit {
                part,
                mode,
                stress_mpa,
                limit_mpa,
            } => write!(
                f,
                "every control loads the {} past its static strength: at best its {} stress \
                 is {stress_mpa:.1} N/mm^2 against {limit_mpa:.1} N/mm^2 (over by {:.1} %)",
                if part == 0 { "ST1 sun" } else { "ST2 pinion" },
                match mode {
                    lifedrive_fatigue::FailureMode::Pitting => "flank",
                    lifedrive_fatigue::FailureMode::Bending => "root",
                },
                100.0 * (stress_mpa / limit_mpa - 1.0)
            ),
        }
    }
}

/// Everything that can go wrong in this crate.
///
/// Errors name the file, the field or the time step and the bad value. An outcome of an
/// optimisation (a receding-horizon step that fell back) is recorded in the result, not
/// returned as an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EmsError {
    /// A setting or argument is out of its range.
    #[error("`{field}` = {value} is invalid: expected {expected}")]
    Setting {
        /// The field, e.g. `em1_step_nm` or `accumulated.grid_points`.
        field: String,
        /// The offending value, formatted.
        value: String,
        /// The allowed range, in words.
        expected: String,
    },
    /// The cycle asks more than the powertrain can give at one of its steps.
    #[error("step {step} (t = {time_s} s to {end_s} s): the vehicle cannot follow the cycle: {shortfall}", end_s = time_s + dt_s)]
    Unfollowable {
        /// 0-based step of the cycle (from sample `step` to `step + 1`).
        step: usize,
        /// Start time of the step, s.
        time_s: f64,
        /// Duration of the step, s.
        dt_s: f64,
        /// What is missing and by how much.
        shortfall: Shortfall,
    },
    /// A model produced a NaN or an infinity from finite inputs: names the part (and its file,
    /// if it was read from one), the quantity and the input that produced it.
    #[error(
        "{}{part}: {quantity} = {value} at step {step} (t = {time_s} s, dt = {dt_s} s), input \
         torque {torque_nm} N m at {speed_rad_s} rad/s: the model is not finite there (check \
         the part's parameters, e.g. a face width or a factor loaded with --allow-implausible)",
        file.as_ref().map(|f| format!("{}: ", f.display())).unwrap_or_default()
    )]
    NonFinite {
        /// The part (`ST1 sun`, `ST2 pinion`) or component (`battery`).
        part: &'static str,
        /// The file the part was read from, if any.
        file: Option<PathBuf>,
        /// What is not finite: `contact stress`, `root stress`, `pitting damage`,
        /// `root-bending damage` or `battery energy`.
        quantity: &'static str,
        /// The value (NaN or an infinity).
        value: f64,
        /// 0-based step of the cycle.
        step: usize,
        /// Start time of the step, s.
        time_s: f64,
        /// Duration of the step, s.
        dt_s: f64,
        /// The part's input torque (the EM1 torque for the battery), N m.
        torque_nm: f64,
        /// The part's input speed (EM1's for the battery), rad/s.
        speed_rad_s: f64,
    },
    /// The powertrain crate rejected an input (a bad map, cycle or speed).
    #[error(transparent)]
    Powertrain(#[from] lifedrive_powertrain::Error),
    /// The fatigue crate rejected an input (a bad gear part).
    #[error(transparent)]
    Fatigue(#[from] lifedrive_fatigue::Error),
    /// The DP engine rejected the problem or failed (a NaN from the model names its stage).
    #[error("dynamic programming: {0}")]
    Dp(#[from] lifedrive_dp::DpError),
    /// The receding-horizon controller rejected its settings or failed.
    #[error("model predictive control: {0}")]
    Mpc(#[from] lifedrive_mpc::MpcError),
    /// The receding-horizon run stopped before the end of the cycle.
    #[error("model predictive control stopped at step {step}: {reason}")]
    MpcStopped {
        /// The step at which it stopped.
        step: usize,
        /// Why, in words.
        reason: String,
    },
    /// An optimiser found no feasible trajectory although every step has a feasible control
    /// (a bug, reported rather than hidden).
    #[error("{strategy}: no feasible trajectory: {reason}")]
    NoTrajectory {
        /// The strategy.
        strategy: &'static str,
        /// The engine's status, in words.
        reason: String,
    },
    /// A part file could not be read.
    #[error("{}: {source}", path.display())]
    PartFile {
        /// The file.
        path: PathBuf,
        /// The fatigue crate's error.
        source: lifedrive_fatigue::Error,
    },
    /// A settings file does not parse, or a setting in it is invalid: the line and column are
    /// where the parser stopped or, for an invalid setting, the setting's own (1:1 for a
    /// check that spans settings not written in the file).
    #[error("{}:{line}:{column}: {message}", path.display())]
    SettingsFile {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong, naming the setting.
        message: String,
    },
    /// A run would not fit the memory budget ([`crate::EmsSettings::memory_budget_bytes`]):
    /// refused before anything is allocated, with the estimate of the storage that came closest.
    #[error(
        "{what} needs about {} ({storage} storage), above the memory budget of {}: raise \
         `--memory-budget` (`memory_budget_bytes`), or shorten the cycle or the horizon",
        crate::memory::human(*estimate_bytes),
        crate::memory::human(*budget_bytes)
    )]
    MemoryBudget {
        /// The run, e.g. `dp on 1000000 steps`.
        what: String,
        /// The storage estimated (`tables`, `streaming`).
        storage: &'static str,
        /// The estimate, bytes.
        estimate_bytes: u64,
        /// The budget, bytes.
        budget_bytes: u64,
    },
    /// A [`crate::StepSink`] could not take a step's record (a trajectory file that cannot be
    /// written).
    #[error("{reason}")]
    Sink {
        /// What failed, naming the file.
        reason: String,
    },
    /// A calibration knob cannot reach its target within its bracket.
    #[error("calibration of `{knob}`: {reason}")]
    Calibration {
        /// The knob (`mass_kg`, `st1_sun.face_width_mm`, `st2_pinion.face_width_mm`).
        knob: &'static str,
        /// The bracket, the target and what was reached.
        reason: String,
    },
}

/// A [`EmsError::Setting`].
pub(crate) fn setting(
    field: impl Into<String>,
    value: impl std::fmt::Display,
    expected: impl Into<String>,
) -> EmsError {
    EmsError::Setting {
        field: field.into(),
        value: value.to_string(),
        expected: expected.into(),
    }
}
