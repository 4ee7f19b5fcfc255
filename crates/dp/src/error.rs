//! The crate's one error type.

/// Everything that can go wrong when building or solving a DP problem.
///
/// Errors are for bad input (an axis, a setting, a bound the model returned, an initial state) and
/// for model bugs (a NaN). An infeasible optimum is not an error: it is a
/// [`Status`](crate::Status) inside `Ok`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DpError {
    /// An axis has no points (or fewer than its role needs).
    #[error("axis `{axis}`: {got} points, at least {min} needed")]
    TooFewPoints {
        /// Axis name.
        axis: String,
        /// Points given.
        got: usize,
        /// Points needed.
        min: usize,
    },
    /// An axis point or bound is NaN or infinite.
    #[error("axis `{axis}`: {field} is not finite ({value})")]
    NonFinite {
        /// Axis name.
        axis: String,
        /// Which value: `lo`, `hi` or `point 3`.
        field: String,
        /// The offending value.
        value: f64,
    },
    /// Axis points do not strictly increase.
    #[error(
        "axis `{axis}`: points must strictly increase, but point {index} ({value}) follows {previous}"
    )]
    NotIncreasing {
        /// Axis name.
        axis: String,
        /// Index of the first point that is not above its predecessor.
        index: usize,
        /// Its value.
        value: f64,
        /// The predecessor's value.
        previous: f64,
    },
    /// Axis bounds in the wrong order (lower above upper, or equal where a span is needed).
    #[error("axis `{axis}`: bounds lo = {lo}, hi = {hi}: {reason}")]
    BadBounds {
        /// Axis name.
        axis: String,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
        /// The rule broken.
        reason: &'static str,
    },
    /// A vector has the wrong length for the problem's dimensions.
    #[error("{field}: {got} values given, {expected} expected")]
    DimensionMismatch {
        /// What was given (`initial state`, `final constraint lo`, `control output`).
        field: String,
        /// Its length.
        got: usize,
        /// The length the problem needs.
        expected: usize,
    },
    /// Two axes share a name, so recorded signals and messages would be ambiguous.
    #[error("axis name `{axis}` is used twice")]
    DuplicateAxis {
        /// The repeated name.
        axis: String,
    },
    /// A horizon of zero stages or above the solver's capacity.
    #[error("horizon of {horizon} stages is outside 1..={capacity} (the solver's capacity)")]
    Horizon {
        /// Requested horizon (the number of exogenous inputs passed).
        horizon: usize,
        /// The capacity the solver was built for.
        capacity: usize,
    },
    /// A setting is out of its range.
    #[error("setting `{field}` = {value}: {reason}")]
    Setting {
        /// Field of [`Settings`](crate::Settings) or [`FinalConstraint`](crate::FinalConstraint).
        field: String,
        /// The value, formatted.
        value: String,
        /// What is allowed.
        reason: &'static str,
    },
    /// The grid has more nodes or controls than the index types hold.
    #[error("{what} has {count} entries, more than the limit of {limit}")]
    TooLarge {
        /// `state grid` or `control grid`.
        what: &'static str,
        /// Number of entries (saturated at `u64::MAX`).
        count: u64,
        /// Largest supported number.
        limit: u64,
    },
    /// The memory estimate exceeds [`Settings::max_memory_bytes`](crate::Settings::max_memory_bytes).
    #[error(
        "the solver needs {required_bytes} bytes, above settings.max_memory_bytes = {limit_bytes}"
    )]
    Memory {
        /// Estimated bytes.
        required_bytes: u64,
        /// The limit.
        limit_bytes: u64,
    },
    /// The rayon thread pool for [`Settings::threads`](crate::Settings::threads) could not be built.
    #[error("thread pool with {threads} threads could not be built: {reason}")]
    ThreadPool {
        /// Requested threads.
        threads: usize,
        /// rayon's message.
        reason: String,
    },
    /// Per-stage bounds written by [`Model::state_bounds`](crate::Model::state_bounds) or
    /// [`Model::control_bounds`](crate::Model::control_bounds) are NaN, infinite or out of order.
    #[error(
        "stage {stage}: {role} axis `{axis}` got bounds lo = {lo}, hi = {hi} from the model ({reason})"
    )]
    StageBounds {
        /// Stage index.
        stage: usize,
        /// `state` or `control`.
        role: &'static str,
        /// Axis name.
        axis: String,
        /// Lower bound written by the model.
        lo: f64,
        /// Upper bound written by the model.
        hi: f64,
        /// What is wrong.
        reason: &'static str,
    },
    /// The model returned NaN (or a cost of minus infinity).
    #[error(
        "stage {stage}, state node {node}, control {control}: the model returned {value} in {output}"
    )]
    ModelNan {
        /// Stage index.
        stage: usize,
        /// Linear index of the state node (first axis fastest).
        node: usize,
        /// Linear index of the control (first control axis fastest).
        control: usize,
        /// `stage cost` or `next state `name``.
        output: String,
        /// The returned value.
        value: f64,
    },
    /// The model (or the terminal cost, at the last stage) returned NaN or minus infinity during
    /// a forward pass from an off-grid state.
    #[error(
        "forward pass at stage {stage}, control {control}: the model returned {value} in {output}"
    )]
    ForwardNan {
        /// Stage index.
        stage: usize,
        /// Linear index of the control.
        control: usize,
        /// `stage cost`, `next state `name`` or `terminal cost`.
        output: String,
        /// The returned value.
        value: f64,
    },
    /// The terminal cost returned NaN or minus infinity at a node of the final stage's grid.
    #[error("terminal cost is {value} at state node {node}")]
    TerminalNan {
        /// Linear index of the state node.
        node: usize,
        /// The returned value.
        value: f64,
    },
    /// A state handed to the solution (an initial state, a query) is outside the stage's grid.
    #[error("stage {stage}: state `{axis}` = {value} is outside the grid [{lo}, {hi}]")]
    StateOutsideGrid {
        /// Stage index.
        stage: usize,
        /// Axis name.
        axis: String,
        /// The value.
        value: f64,
        /// Lower grid bound at this stage.
        lo: f64,
        /// Upper grid bound at this stage.
        hi: f64,
    },
    /// A categorical state value that is not one of the axis values.
    #[error("stage {stage}: categorical state `{axis}` = {value} is not one of the axis values")]
    NotACategory {
        /// Stage index.
        stage: usize,
        /// Axis name.
        axis: String,
        /// The value.
        value: f64,
    },
    /// A stage index outside the solved horizon.
    #[error("stage {stage} is outside the solved horizon 0..={horizon}")]
    StageOutOfRange {
        /// Requested stage.
        stage: usize,
        /// Solved horizon (number of stages).
        horizon: usize,
    },
    /// A state node index beyond the grid.
    #[error("state node {node} is outside the grid of {nodes} nodes")]
    NodeOutOfRange {
        /// Requested node.
        node: usize,
        /// Nodes in the state grid.
        nodes: usize,
    },
    /// The requested table was not kept (low-memory storage, or no level set).
    #[error("{what} of stage {stage} is not stored ({why})")]
    NotStored {
        /// `cost-to-go`, `level-set function` or `policy`.
        what: &'static str,
        /// Stage index.
        stage: usize,
        /// The setting responsible.
        why: &'static str,
    },
    /// The boundary-line method was asked of a problem without exactly one continuous state.
    #[error(
        "the boundary-line method needs exactly one state axis, continuous (DPM's `Line` is for \
         one state); the problem has {states} state axes, {continuous} of them continuous: use \
         FinalConstraint::LevelSet for more"
    )]
    BoundaryLineStates {
        /// State axes of the problem.
        states: usize,
        /// Continuous ones among them.
        continuous: usize,
    },
    /// A state axis index beyond the problem's state axes.
    #[error("state axis {axis} does not exist: the problem has {axes} state axes")]
    AxisOutOfRange {
        /// Requested axis index.
        axis: usize,
        /// State axes of the problem.
        axes: usize,
    },
}
