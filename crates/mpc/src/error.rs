//! The crate's one error type.

use lifedrive_dp::DpError;

/// Everything that can go wrong when building or running a receding-horizon controller.
///
/// Errors are for bad input (a setting, an empty input sequence, an initial state off the grid,
/// a terminal schedule with a gap) and for bugs in user code (a NaN from the model or the plant).
/// An infeasible horizon problem is not an error: it is a
/// [`StepStatus`](crate::StepStatus) or a [`RunStatus`](crate::RunStatus) inside `Ok`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MpcError {
    /// A setting is out of its range.
    #[error("setting `{field}` = {value}: {reason}")]
    Setting {
        /// The field, e.g. `prediction_horizon` or `decay.time_constants_s[1]`.
        field: String,
        /// The value, formatted.
        value: String,
        /// What is allowed.
        reason: String,
    },
    /// The true input sequence has no steps.
    #[error("the input sequence is empty: a closed-loop run needs at least one step")]
    EmptyInput,
    /// A vector has the wrong length for the problem's dimensions.
    #[error("{field}: {got} values given, {expected} expected")]
    DimensionMismatch {
        /// What was given (`initial state`).
        field: &'static str,
        /// Its length.
        got: usize,
        /// The length the problem needs.
        expected: usize,
    },
    /// The initial state is not a state of the horizon problem's grid at stage 0.
    #[error("initial state: {source}")]
    InitialState {
        /// The DP engine's description (axis, value, grid range).
        source: DpError,
    },
    /// The DP engine refused the problem (memory limit, thread pool).
    #[error("building the horizon solver: {source}")]
    Solver {
        /// The DP engine's error.
        source: DpError,
    },
    /// A horizon solve or its forward pass failed (a NaN from the model, bad per-stage bounds).
    #[error("step {step}: {what}: {source}")]
    Solve {
        /// The closed-loop step at which it happened.
        step: usize,
        /// `horizon solve`, `first control`, `control-horizon plan`, `control-horizon step` or
        /// `fallback solve`.
        what: &'static str,
        /// The DP engine's error.
        source: DpError,
    },
    /// The plant returned NaN (or a cost of minus infinity).
    #[error("step {step}: the plant returned {value} as its {output}")]
    PlantNan {
        /// The closed-loop step.
        step: usize,
        /// `stage cost` or `next state `name``.
        output: String,
        /// The returned value.
        value: f64,
    },
    /// The terminal cost of the run (the schedule's cost for a horizon ending at the last step)
    /// is NaN or minus infinity at the plant's final state.
    #[error("the terminal cost of the run is {value} at the final state {state:?}")]
    TerminalNan {
        /// The returned value.
        value: f64,
        /// The final state.
        state: Vec<f64>,
    },
    /// A controller started for a run of `steps` steps was asked for step `step`.
    #[error("step {step} asked of a controller started for a run of {steps} steps")]
    RunOver {
        /// The step asked for.
        step: usize,
        /// The run's length given to `Mpc::start`.
        steps: usize,
    },
    /// An oracle predictor was stepped without the preview of the horizon it predicts.
    #[error(
        "step {step}: the oracle predictor needs a preview of {needed} inputs (this step's and \
         the next ones), {got} given; pass them to `Mpc::step_with`"
    )]
    NoPreview {
        /// The closed-loop step.
        step: usize,
        /// Inputs the horizon needs.
        needed: usize,
        /// Inputs given.
        got: usize,
    },
    /// `Mpc::reject` was called before any step was decided.
    #[error("no step has been decided since the controller started: nothing to reject")]
    NothingToReject,
    /// A predictor was asked to fit, or was built from, data it cannot use.
    #[error("{what}: {reason}")]
    Training {
        /// What was being fitted or built (`markov chain`, `series[2]`).
        what: String,
        /// What is wrong.
        reason: String,
    },
    /// The terminal schedule has no terminal cost for a horizon that ends at `end_step`.
    #[error(
        "the terminal schedule has no terminal cost for a horizon ending at step {end_step} (it covers {covered})"
    )]
    MissingTerminal {
        /// The absolute step at which the horizon ends.
        end_step: usize,
        /// What the schedule covers, e.g. `end steps 0..=10`.
        covered: String,
    },
}

pub(crate) fn setting(
    field: impl Into<String>,
    value: impl std::fmt::Display,
    reason: impl Into<String>,
) -> MpcError {
    MpcError::Setting {
        field: field.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}
