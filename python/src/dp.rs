//! `lifedrive.dp`: the generic DP engine for vectorised Python (numpy) models.
//!
//! The model is a Python function `model(k, x, u, w) -> (x_next, cost, infeasible)` called on
//! numpy arrays of the whole state x control grid of stage `k` (DPM's way): `x[i]` has shape
//! `(n_nodes, 1)`, `u[j]` shape `(1, n_controls)`, so numpy broadcasting gives every output the
//! shape `(n_nodes, n_controls)`. [`PyModel::prepare`] calls it once per stage (for the first
//! control the engine prepares) and caches the arrays; the engine's inner loop ([`PyModel::step`])
//! only reads the cache and never calls Python. The forward pass, at off-grid states, calls the
//! model once per stage with one row (`(1, n_controls)` arrays).

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use lifedrive_dp::{
    Axis, BoundaryLine, FinalConstraint, ForwardMode, Infeasibility, InfiniteCorners,
    LevelSetVariant, LineGrid, LineMethod, Model, NoTerminalCost, Problem, Progress, Settings,
    Solver, Status, Storage, TargetBox, TerminalCost, TerminalEval, Trajectory,
};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::{arrays, errors};

// ---------------------------------------------------------------------------------------------
// Axes, constraints, problems

/// One state or control axis: `uniform`, `grid` (any increasing points) or `categorical`.
#[pyclass(module = "lifedrive.dp", name = "Axis", frozen, from_py_object)]
#[derive(Clone)]
pub(crate) struct PyAxis {
    inner: Axis,
}

#[pymethods]
impl PyAxis {
    /// `n` equidistant points from `lo` to `hi` (continuous, interpolated).
    #[staticmethod]
    fn uniform(name: &str, lo: f64, hi: f64, n: usize) -> PyResult<Self> {
        Axis::uniform(name, lo, hi, n)
            .map(|inner| Self { inner })
            .map_err(errors::dp)
    }

    /// Strictly increasing points (continuous, interpolated).
    #[staticmethod]
    fn grid(name: &str, points: &Bound<'_, PyAny>) -> PyResult<Self> {
        let p = arrays::vec_f64(points, "points")?;
        Axis::grid(name, p)
            .map(|inner| Self { inner })
            .map_err(errors::dp)
    }

    /// Exact values (a gear): never interpolated.
    #[staticmethod]
    fn categorical(name: &str, values: &Bound<'_, PyAny>) -> PyResult<Self> {
        let v = arrays::vec_f64(values, "values")?;
        Axis::categorical(name, v)
            .map(|inner| Self { inner })
            .map_err(errors::dp)
    }

    /// The axis' name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// The axis' points.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::to_np(py, self.inner.points())
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Axis(name={:?}, kind={:?}, n={}, lo={}, hi={})",
            self.inner.name(),
            self.inner.kind(),
            self.inner.len(),
            self.inner.lo(),
            self.inner.hi()
        )
    }
}

/// A final-state constraint: `hard`, `penalty` or `level_set` on a target box.
#[pyclass(
    module = "lifedrive.dp",
    name = "FinalConstraint",
    frozen,
    from_py_object
)]
#[derive(Clone)]
pub(crate) struct PyFinalConstraint {
    inner: FinalConstraint,
}

fn target(lo: &Bound<'_, PyAny>, hi: &Bound<'_, PyAny>) -> PyResult<TargetBox> {
    Ok(TargetBox::new(
        arrays::vec_f64(lo, "lo")?,
        arrays::vec_f64(hi, "hi")?,
    ))
}

#[pymethods]
impl PyFinalConstraint {
    /// Final states outside `[lo, hi]` are infeasible (DynaProg's `rift`); `±inf` leaves a
    /// component free.
    #[staticmethod]
    fn hard(lo: &Bound<'_, PyAny>, hi: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self {
            inner: FinalConstraint::Hard(target(lo, hi)?),
        })
    }

    /// A linear penalty `sum_i weights_i * distance_i` outside `[lo, hi]`.
    #[staticmethod]
    fn penalty(
        lo: &Bound<'_, PyAny>,
        hi: &Bound<'_, PyAny>,
        weights: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: FinalConstraint::Penalty {
                target: target(lo, hi)?,
                weights: arrays::vec_f64(weights, "weights")?,
            },
        })
    }

    /// The level-set method (Elbert et al. 2013) for the target `[lo, hi]`.
    #[staticmethod]
    fn level_set(lo: &Bound<'_, PyAny>, hi: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self {
            inner: FinalConstraint::LevelSet(target(lo, hi)?),
        })
    }

    /// The boundary-line method (Sundström, Ambühl & Guzzella 2010; DPM's `Line`) for one
    /// continuous state with final-state bounds `[lo, hi]`: `lines` `"inverted_model"` (DPM's
    /// fixed-point inversion, default `tolerance` 1e-8 and `max_iterations` 5) or
    /// `"reachability"` (bisection, default 1e-8 and 40); `grid` `"moving"` (DPM's default, the
    /// grid of each stage spans its lines) or `"fixed"`. A Python model is called at every
    /// off-grid state the method visits (the lines' states; with a moving grid every node, one
    /// call per node and stage), so it is slower than on a fixed grid.
    #[staticmethod]
    #[pyo3(signature = (lo, hi, *, lines = "inverted_model", tolerance = None,
        max_iterations = None, grid = "moving"))]
    fn boundary_line(
        lo: &Bound<'_, PyAny>,
        hi: &Bound<'_, PyAny>,
        lines: &str,
        tolerance: Option<f64>,
        max_iterations: Option<usize>,
        grid: &str,
    ) -> PyResult<Self> {
        let tolerance = tolerance.unwrap_or(1e-8);
        let lines = match lines {
            "inverted_model" => LineMethod::InvertedModel {
                tolerance,
                max_iterations: max_iterations.unwrap_or(5),
            },
            "reachability" => LineMethod::Reachability {
                tolerance,
                max_iterations: max_iterations.unwrap_or(40),
            },
            other => {
                return Err(errors::input(format!(
                    "`lines` is {other:?}: expected \"inverted_model\" or \"reachability\""
                )));
            }
        };
        let grid = match grid {
            "moving" => LineGrid::Moving,
            "fixed" => LineGrid::Fixed,
            other => {
                return Err(errors::input(format!(
                    "`grid` is {other:?}: expected \"moving\" or \"fixed\""
                )));
            }
        };
        Ok(Self {
            inner: FinalConstraint::BoundaryLine(BoundaryLine {
                target: target(lo, hi)?,
                lines,
                grid,
            }),
        })
    }

    fn __repr__(&self) -> String {
        format!("FinalConstraint({:?})", self.inner)
    }
}

/// The engine settings of `infeasibility_penalty`, `preset`, `terminal` and `level_set_variant`
/// (shared by `Problem` and the Rust reference models).
fn base_settings(
    infeasibility_penalty: Option<f64>,
    preset: Option<&str>,
    terminal: Option<&str>,
    level_set_variant: Option<&str>,
) -> PyResult<Settings> {
    let mut settings = match preset {
        None => Settings {
            infeasibility: match infeasibility_penalty {
                None => Infeasibility::Infinite,
                Some(penalty) => Infeasibility::Finite { penalty },
            },
            ..Settings::default()
        },
        Some("dpm") => match infeasibility_penalty {
            Some(my_inf) => Settings::dpm(my_inf),
            None => {
                return Err(errors::input(
                    "`preset` \"dpm\" needs `infeasibility_penalty` (DPM's MyInf, e.g. 1e4)",
                ));
            }
        },
        Some(other) => {
            return Err(errors::input(format!(
                "`preset` is {other:?}: expected None or \"dpm\""
            )));
        }
    };
    match terminal {
        None => {}
        Some("exact") => settings.terminal = TerminalEval::Exact,
        Some("grid_table") => settings.terminal = TerminalEval::GridTable,
        Some(other) => {
            return Err(errors::input(format!(
                "`terminal` is {other:?}: expected \"exact\" or \"grid_table\""
            )));
        }
    }
    match level_set_variant {
        None => {}
        Some("reachable") => settings.level_set = LevelSetVariant::Reachable,
        Some("dpm") => settings.level_set = LevelSetVariant::Dpm,
        Some(other) => {
            return Err(errors::input(format!(
                "`level_set_variant` is {other:?}: expected \"reachable\" or \"dpm\""
            )));
        }
    }
    Ok(settings)
}

/// States, controls, final constraint and settings, validated once.
#[pyclass(module = "lifedrive.dp", name = "Problem", frozen, from_py_object)]
#[derive(Clone)]
pub(crate) struct PyProblem {
    inner: Problem,
}

#[pymethods]
impl PyProblem {
    /// `infeasibility_penalty`: `None` for true infinity (default), a number for DPM's finite
    /// `MyInf`; `renormalise`: interpolate next to infeasible nodes with the finite corners;
    /// `storage`: `"full"` or `"policy_only"`; `threads`: `None` (all cores) or a count;
    /// `preset="dpm"`: DPM's settings (`Settings::dpm` with `infeasibility_penalty` as MyInf:
    /// the terminal cost tabulated on the grid, DPM's level-set minimisation); `terminal`
    /// (`"exact"`, `"grid_table"`) and `level_set_variant` (`"reachable"`, `"dpm"`) override
    /// the preset's; `target_tolerance`: how far (in the target's units) a final state may lie
    /// outside a hard or level-set target and still count as inside (default 1e-9);
    /// `max_memory_bytes`: the most the solver may allocate (default 8 GiB; a larger problem
    /// raises `DpError` naming the estimate).
    #[new]
    #[pyo3(signature = (states, controls, final_constraint = None, *, infeasibility_penalty = None,
        renormalise = false, storage = "full", threads = None, preset = None, terminal = None,
        level_set_variant = None, target_tolerance = None, max_memory_bytes = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        states: Vec<PyAxis>,
        controls: Vec<PyAxis>,
        final_constraint: Option<PyFinalConstraint>,
        infeasibility_penalty: Option<f64>,
        renormalise: bool,
        storage: &str,
        threads: Option<usize>,
        preset: Option<&str>,
        terminal: Option<&str>,
        level_set_variant: Option<&str>,
        target_tolerance: Option<f64>,
        max_memory_bytes: Option<u64>,
    ) -> PyResult<Self> {
        let storage = match storage {
            "full" => Storage::Full,
            "policy_only" => Storage::PolicyOnly,
            other => {
                return Err(errors::input(format!(
                    "`storage` is {other:?}: expected \"full\" or \"policy_only\""
                )));
            }
        };
        let base = base_settings(infeasibility_penalty, preset, terminal, level_set_variant)?;
        let settings = Settings {
            target_tolerance: target_tolerance.unwrap_or(base.target_tolerance),
            max_memory_bytes: max_memory_bytes.unwrap_or(base.max_memory_bytes),
            infinite_corners: if renormalise {
                InfiniteCorners::Renormalise
            } else {
                InfiniteCorners::Infeasible
            },
            storage,
            threads,
            ..base
        };
        let p = Problem::new(
            states.into_iter().map(|a| a.inner).collect(),
            controls.into_iter().map(|a| a.inner).collect(),
        )
        .and_then(|p| match final_constraint {
            Some(c) => p.with_final_constraint(c.inner),
            None => Ok(p),
        })
        .and_then(|p| p.with_settings(settings))
        .map_err(errors::dp)?;
        Ok(Self { inner: p })
    }

    /// Number of state nodes (product of the state axes' lengths).
    #[getter]
    fn state_nodes(&self) -> usize {
        self.inner.state_nodes()
    }

    /// Number of controls (product of the control axes' lengths).
    #[getter]
    fn control_count(&self) -> usize {
        self.inner.control_count()
    }

    /// The state axes.
    #[getter]
    fn states(&self) -> Vec<PyAxis> {
        self.inner
            .states()
            .iter()
            .map(|a| PyAxis { inner: a.clone() })
            .collect()
    }

    /// The control axes.
    #[getter]
    fn controls(&self) -> Vec<PyAxis> {
        self.inner
            .controls()
            .iter()
            .map(|a| PyAxis { inner: a.clone() })
            .collect()
    }
}

// ---------------------------------------------------------------------------------------------
// The vectorised Python model

/// One model output on `(rows, n_controls)`, kept with its own broadcasting: a `(1, n)` cost
/// is stored as one row (row stride 0), a `(rows, 1)` array as one column (column stride 0).
///
/// The values are either copied into a `Vec` or, when the model hands over a C-contiguous
/// `float64` array that owns its data and that nothing else references (a fresh numpy result),
/// read in place from that array (no copy of the 9 MB tables of a two-tank stage).
struct Out {
    /// The first value, in `owner`'s buffer.
    ptr: *const f64,
    len: usize,
    row_stride: usize,
    col_stride: usize,
    /// What keeps `ptr` alive (never mutated while `Out` lives).
    _owner: Owner,
}

/// The buffer behind an [`Out`].
// The fields are never read: they only keep the buffer alive.
#[allow(dead_code)]
enum Owner {
    Vec(Vec<f64>),
    /// A numpy array only this `Out` references (see [`Out::borrowed`]).
    Array(Py<PyAny>),
}

// SAFETY: `ptr` points into `_owner`'s buffer, which nothing writes while the `Out` lives: an
// owned `Vec` that is never touched again, or a numpy array that owns its data and that only
// this `Out` references (checked in `Out::borrowed`), so no Python code can reach it to write.
// Reading plain `f64`s from several threads is then as sound as sharing a `&[f64]`.
unsafe impl Send for Out {}
// SAFETY: as for `Send`.
unsafe impl Sync for Out {}

impl Out {
    fn owned(data: Vec<f64>, row_stride: usize, col_stride: usize) -> Self {
        Self {
            ptr: data.as_ptr(),
            len: data.len(),
            row_stride,
            col_stride,
            _owner: Owner::Vec(data),
        }
    }

    /// `arr` (a borrow of `obj`) read in place if it is C-contiguous, owns its data and is
    /// referenced only by the model's returned tuple, `obj` and `arr` (`refs`: the references
    /// that are ours besides `arr`'s); `None` otherwise (the caller copies).
    fn borrowed(
        obj: &Bound<'_, PyAny>,
        arr: &PyReadonlyArray2<'_, f64>,
        refs: isize,
        row_stride: usize,
        col_stride: usize,
    ) -> Option<Self> {
        // `arr` holds a reference of its own.
        let shared = refcnt(obj) > refs + 1;
        let view = obj.getattr("base").map_or(true, |b| !b.is_none());
        if shared || view {
            return None;
        }
        let slice = arr.as_slice().ok()?;
        Some(Self {
            ptr: slice.as_ptr(),
            len: slice.len(),
            row_stride,
            col_stride,
            _owner: Owner::Array(obj.clone().unbind()),
        })
    }

    /// The value at state row `row` and control `c` (in range by construction).
    #[inline]
    fn at(&self, row: usize, c: usize) -> f64 {
        let i = row * self.row_stride + c * self.col_stride;
        if i < self.len {
            // SAFETY: `i < len` and `ptr..ptr + len` is the live, unmutated buffer of `_owner`.
            unsafe { *self.ptr.add(i) }
        } else {
            f64::NAN
        }
    }
}

/// One stage's model outputs on the whole grid, row `node`, column `control`.
struct StageTable {
    /// This table's id in the node cache (a stage's grid may differ from another's).
    id: u64,
    stage: usize,
    /// The stage's own state and control lookups where per-stage bounds move its grids.
    states: Option<Vec<Lookup>>,
    controls: Option<Vec<Lookup>>,
    /// The stage cost, `+inf` where infeasible.
    cost: Out,
    /// The next state, one output per state axis.
    next: Vec<Out>,
    /// Whether control `c` is feasible at some node.
    control_ok: Vec<bool>,
}

/// What [`PyModel::prepare`] hands to [`PyModel::step`]: the stage table and the control index,
/// or (forward pass only) a control off the grid.
#[derive(Default)]
pub(crate) struct StageRef {
    table: Option<Arc<StageTable>>,
    control: usize,
    /// A control off the control grid (DPM's interpolated policy); empty for a grid control.
    off_grid_u: Vec<f64>,
}

/// The model outputs at one off-grid state (forward pass): one row of every control, or of the
/// one off-grid control `u`.
struct Row {
    stage: usize,
    x: Vec<f64>,
    /// The off-grid control the row holds; empty: the row holds the whole control grid.
    u: Vec<f64>,
    cost: Out,
    next: Vec<Out>,
    /// The recorded signals (forward pass with `signals`), one per name.
    signals: Vec<Out>,
}

/// Off-grid rows kept per model: the engine's threads (and the boundary line's iterations)
/// interleave their states, so one row would be recomputed at almost every step.
const ROWS_KEPT: usize = 8;

/// The channels to the prefetch thread (see [`PyModel::next_table`]).
struct Prefetch {
    requests: std::sync::mpsc::Sender<usize>,
    results: std::sync::mpsc::Receiver<(usize, PyResult<Arc<StageTable>>)>,
    /// The stage asked for and not yet received.
    pending: Option<usize>,
}

/// The `(lo, hi)` a bounds callback gave, per stage (`None`: not asked, or the axes' own).
type StageBounds = Mutex<Vec<Option<(Vec<f64>, Vec<f64>)>>>;

/// What one model call returns, converted.
struct Outputs {
    cost: Out,
    next: Vec<Out>,
    signals: Vec<Out>,
}

/// A vectorised Python model behind the engine's [`Model`] trait.
struct PyModel {
    fun: Py<PyAny>,
    ns: usize,
    n_nodes: usize,
    n_ctrl: usize,
    states: Vec<Lookup>,
    controls: Vec<Lookup>,
    /// `x[i]`, shape `(n_nodes, 1)`, read-only.
    grid_x: Vec<Py<PyAny>>,
    /// `u[j]`, shape `(1, n_ctrl)`, read-only.
    grid_u: Vec<Py<PyAny>>,
    /// The exogenous inputs of every stage, `[k][i]`.
    inputs: Vec<Vec<f64>>,
    cache: Mutex<Option<Arc<StageTable>>>,
    /// The latest off-grid rows, newest last.
    rows: Mutex<std::collections::VecDeque<Row>>,
    /// The names of the signals the model returns as a fourth output (forward pass).
    signal_names: Vec<&'static str>,
    /// The Python terminal cost, if any (its cache is filled from the last stage's table).
    terminal: Option<Arc<PyTerminal>>,
    /// The prefetch thread's channels while one runs (a solve on more than one thread).
    prefetch: Mutex<Option<Prefetch>>,
    /// The first stage the backward pass computes on the grid (0, or 1 without stage 0).
    first_grid_stage: usize,
    /// Per-stage bounds callbacks (`state_bounds(k)`, `control_bounds(k, w)`), if any.
    state_bounds_fn: Option<Py<PyAny>>,
    control_bounds_fn: Option<Py<PyAny>>,
    state_axes: Vec<Axis>,
    control_axes: Vec<Axis>,
    /// The bounds the callbacks gave, per stage (`None`: the axes' own).
    stage_state_bounds: StageBounds,
    stage_control_bounds: StageBounds,
    error: Mutex<Option<PyErr>>,
    failed: AtomicBool,
    forward: AtomicBool,
    python_calls: AtomicU64,
    /// Nanoseconds spent in the Python model (and converting its arrays).
    python_ns: AtomicU64,
}

/// States of at most this many axes have their node lookup cached ([`PyModel::node_cached`]).
const CACHED_STATES: usize = 4;

thread_local! {
    /// The last `(table id, state, node)` a thread looked up.
    static LAST_NODE: std::cell::Cell<(u64, [f64; CACHED_STATES], Option<usize>)> =
        const { std::cell::Cell::new((0, [f64::NAN; CACHED_STATES], None)) };
}

/// Ids of the stage tables (never 0, the empty cache's), so that a node cache entry of one
/// table (one stage's grid of one solve) is never read for another.
static MODEL_IDS: AtomicU64 = AtomicU64::new(1);

/// How to find a value's index on one axis: O(1) on a uniform axis, binary search otherwise.
struct Lookup {
    points: Vec<f64>,
    /// `(lo, 1 / step)` of a uniform axis.
    uniform: Option<(f64, f64)>,
    stride: usize,
}

impl Lookup {
    fn from_points(points: Vec<f64>, uniform: bool, stride: usize) -> Self {
        let (lo, hi) = (
            points.first().copied().unwrap_or(0.0),
            points.last().copied().unwrap_or(0.0),
        );
        let uniform = (uniform && points.len() > 1 && hi > lo)
            .then(|| (lo, (points.len() - 1) as f64 / (hi - lo)));
        Self {
            points,
            uniform,
            stride,
        }
    }

    /// Index of `x` among the points (exact up to rounding), if it is one.
    #[inline(always)]
    fn index(&self, x: f64) -> Option<usize> {
        if let Some((lo, inv_h)) = self.uniform {
            // `+ 0.5` and truncation, not `f64::round` (a libm call in the hot loop); the hit
            // test below decides anyway.
            let f = (x - lo) * inv_h + 0.5;
            if f >= 0.0
                && let Some(&p) = self.points.get(f as usize)
                && (p - x).abs() <= 1e-12 * (1.0 + x.abs())
            {
                return Some(f as usize);
            }
        }
        self.search(x)
    }

    /// [`Lookup::index`] by binary search (off the uniform fast path).
    #[inline(never)]
    fn search(&self, x: f64) -> Option<usize> {
        let tol = 1e-12 * (1.0 + x.abs());
        let hit = |j: usize| self.points.get(j).is_some_and(|&p| (p - x).abs() <= tol);
        let i = self.points.partition_point(|&p| p < x);
        [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .find(|&j| hit(j))
    }
}

/// The node (`column` true: shape `(n, 1)`) or control (shape `(1, n)`) arrays of a grid with
/// these axis points, the first axis fastest.
fn grid_columns(
    py: Python<'_>,
    points: &[Vec<f64>],
    n: usize,
    column: bool,
) -> PyResult<Vec<Py<PyAny>>> {
    let st = strides(points);
    let mut out = Vec::with_capacity(points.len());
    for (p, &s) in points.iter().zip(&st) {
        let v: Vec<f64> = (0..n).map(|i| p[(i / s) % p.len()]).collect();
        out.push(readonly(py, v, if column { (n, 1) } else { (1, n) })?);
    }
    Ok(out)
}

/// The lookups of axes whose points are `points` (their own, or a stage's).
fn lookups(axes: &[Axis], points: &[Vec<f64>]) -> Vec<Lookup> {
    axes.iter()
        .zip(points)
        .zip(strides(points))
        .map(|((a, p), s)| Lookup::from_points(p.clone(), a.is_uniform(), s))
        .collect()
}

/// The points of `axis` moved to `[lo, hi]` as the engine moves them (same count and relative
/// spacing, both ends exact; a categorical axis keeps its values).
fn stage_points(axis: &Axis, lo: f64, hi: f64) -> Vec<f64> {
    let own = axis.points();
    let (own_lo, own_hi) = (axis.lo(), axis.hi());
    let n = own.len();
    if axis.is_categorical() || (lo == own_lo && hi == own_hi) {
        return own.to_vec();
    }
    if n == 1 {
        return vec![lo];
    }
    let mut out: Vec<f64> = if axis.is_uniform() {
        let last = (n - 1) as f64;
        (0..n)
            .map(|i| {
                let t = i as f64 / last;
                lo * (1.0 - t) + hi * t
            })
            .collect()
    } else {
        let scale = (hi - lo) / (own_hi - own_lo);
        own.iter().map(|&p| lo + (p - own_lo) * scale).collect()
    };
    out[0] = lo;
    out[n - 1] = hi;
    out
}

fn strides(points: &[Vec<f64>]) -> Vec<usize> {
    let mut s = Vec::with_capacity(points.len());
    let mut acc = 1;
    for p in points {
        s.push(acc);
        acc *= p.len();
    }
    s
}

impl PyModel {
    fn new(
        py: Python<'_>,
        fun: Py<PyAny>,
        problem: &Problem,
        inputs: Vec<Vec<f64>>,
        signal_names: Vec<&'static str>,
        terminal: Option<Arc<PyTerminal>>,
        bounds: (Option<Py<PyAny>>, Option<Py<PyAny>>),
    ) -> PyResult<Self> {
        let horizon = inputs.len();
        let state_points: Vec<Vec<f64>> = problem
            .states()
            .iter()
            .map(|a| a.points().to_vec())
            .collect();
        let control_points: Vec<Vec<f64>> = problem
            .controls()
            .iter()
            .map(|a| a.points().to_vec())
            .collect();
        let (n_nodes, n_ctrl) = (problem.state_nodes(), problem.control_count());
        let grid_x = grid_columns(py, &state_points, n_nodes, true)?;
        let grid_u = grid_columns(py, &control_points, n_ctrl, false)?;
        let states = lookups(problem.states(), &state_points);
        let controls = lookups(problem.controls(), &control_points);
        Ok(Self {
            fun,
            ns: state_points.len(),
            n_nodes,
            n_ctrl,
            states,
            controls,
            grid_x,
            grid_u,
            inputs,
            cache: Mutex::new(None),
            rows: Mutex::new(std::collections::VecDeque::with_capacity(ROWS_KEPT)),
            signal_names,
            terminal,
            prefetch: Mutex::new(None),
            first_grid_stage: usize::from(!problem.settings().stage_zero_on_grid),
            state_bounds_fn: bounds.0,
            control_bounds_fn: bounds.1,
            state_axes: problem.states().to_vec(),
            control_axes: problem.controls().to_vec(),
            stage_state_bounds: Mutex::new(vec![None; horizon + 1]),
            stage_control_bounds: Mutex::new(vec![None; horizon]),
            error: Mutex::new(None),
            failed: AtomicBool::new(false),
            forward: AtomicBool::new(false),
            python_calls: AtomicU64::new(0),
            python_ns: AtomicU64::new(0),
        })
    }

    /// Keeps the first error of a callback; the solve is then cancelled after the stage.
    fn fail(&self, err: PyErr) {
        if let Ok(mut slot) = self.error.lock()
            && slot.is_none()
        {
            *slot = Some(err);
        }
        self.failed.store(true, Ordering::SeqCst);
    }

    fn take_error(&self) -> Option<PyErr> {
        self.error.lock().ok().and_then(|mut e| e.take())
    }

    fn control_index(&self, u: &[f64], controls: Option<&[Lookup]>) -> Option<usize> {
        let mut c = 0;
        for (l, &v) in controls.unwrap_or(&self.controls).iter().zip(u) {
            c += l.index(v)? * l.stride;
        }
        Some(c)
    }

    #[inline]
    fn node(states: &[Lookup], x: &[f64]) -> Option<usize> {
        let mut n = 0;
        for (l, &v) in states.iter().zip(x) {
            n += l.index(v)? * l.stride;
        }
        Some(n)
    }

    /// [`PyModel::node`], remembered per thread for the last state: the engine steps every
    /// control of a node in a row, so the lookup runs once per node, not once per evaluation.
    #[inline]
    fn node_cached(&self, x: &[f64], table: &StageTable) -> Option<usize> {
        let states = table.states.as_deref().unwrap_or(&self.states);
        if x.len() > CACHED_STATES {
            return Self::node(states, x);
        }
        LAST_NODE.with(|last| {
            let (id, key, node) = last.get();
            if id == table.id && key.get(..x.len()) == Some(x) {
                return node;
            }
            let node = Self::node(states, x);
            let mut key = [f64::NAN; CACHED_STATES];
            key[..x.len()].copy_from_slice(x);
            last.set((table.id, key, node));
            node
        })
    }

    /// The state (`role` "state") or control bounds the Python callback `fun` gives for
    /// `stage`, written into `lo` and `hi` for the continuous axes, and remembered in `slot`.
    #[allow(clippy::too_many_arguments)]
    fn bounds(
        &self,
        fun: &Py<PyAny>,
        inputs: Option<&[f64]>,
        role: &str,
        axes: &[Axis],
        lo: &mut [f64],
        hi: &mut [f64],
        slot: &StageBounds,
        stage: usize,
    ) {
        let res = Python::attach(|py| -> PyResult<(Vec<f64>, Vec<f64>)> {
            let out = match inputs {
                None => fun.bind(py).call1((stage,))?,
                Some(w) => fun.bind(py).call1((stage, PyTuple::new(py, w)?))?,
            };
            let pair: (Bound<'_, PyAny>, Bound<'_, PyAny>) = out.extract().map_err(|_| {
                errors::input(format!(
                    "`{role}_bounds` at stage {stage} must return a pair (lo, hi)"
                ))
            })?;
            let l = arrays::vec_f64(&pair.0, &format!("{role}_bounds lo"))?;
            let h = arrays::vec_f64(&pair.1, &format!("{role}_bounds hi"))?;
            if l.len() != axes.len() || h.len() != axes.len() {
                return Err(errors::input(format!(
                    "`{role}_bounds` at stage {stage} gave {} and {} values for {} {role} axes",
                    l.len(),
                    h.len(),
                    axes.len()
                )));
            }
            Ok((l, h))
        });
        match res {
            Ok((l, h)) => {
                for (j, a) in axes.iter().enumerate() {
                    if !a.is_categorical() {
                        lo[j] = l[j];
                        hi[j] = h[j];
                    }
                }
                if let Ok(mut v) = slot.lock()
                    && let Some(e) = v.get_mut(stage)
                {
                    *e = Some((lo.to_vec(), hi.to_vec()));
                }
            }
            Err(e) => self.fail(e),
        }
    }

    /// Calls the model on `x` (arrays of `rows` rows) and the control grid; returns the costs
    /// (`+inf` where infeasible) and next states, row-major `[row][control]`.
    /// `u`: `None` for the control grid, or arrays of shape `(1, n_ctrl)` (one off-grid control,
    /// or a stage's own control grid); `n_ctrl` their column count.
    fn call(
        &self,
        py: Python<'_>,
        stage: usize,
        x: Vec<Py<PyAny>>,
        rows: usize,
        u: Option<Vec<Py<PyAny>>>,
        n_ctrl: usize,
    ) -> PyResult<Outputs> {
        self.python_calls.fetch_add(1, Ordering::Relaxed);
        let started = std::time::Instant::now();
        let out = self.call_inner(py, stage, x, rows, u, n_ctrl);
        let ns = u64::try_from(started.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.python_ns.fetch_add(ns, Ordering::Relaxed);
        out
    }

    fn call_inner(
        &self,
        py: Python<'_>,
        stage: usize,
        x: Vec<Py<PyAny>>,
        rows: usize,
        u: Option<Vec<Py<PyAny>>>,
        n_ctrl: usize,
    ) -> PyResult<Outputs> {
        let w = self.inputs.get(stage).cloned().unwrap_or_default();
        let xs = PyTuple::new(py, x)?;
        let us = match u {
            Some(u) => PyTuple::new(py, u)?,
            None => PyTuple::new(py, self.grid_u.iter().map(|a| a.clone_ref(py)))?,
        };
        let ws = PyTuple::new(py, w)?;
        let out = self.fun.bind(py).call1((stage, xs, us, ws))?;
        let context = |what: &str| format!("the model at stage {stage}: {what}");
        let out: Bound<'_, PyTuple> = out.cast_into().map_err(|_| {
            errors::raise(
                py,
                "ModelError",
                context("must return a tuple (x_next, cost, infeasible)"),
            )
        })?;
        // The signals (a fourth output) are read in the forward pass only; the backward pass
        // ignores them, so one model serves both.
        let want_signals = !self.signal_names.is_empty() && self.forward.load(Ordering::Relaxed);
        let accepted = out.len() == 3 || (out.len() == 4 && !self.signal_names.is_empty());
        if !accepted {
            let expected = if self.signal_names.is_empty() {
                "(x_next, cost, infeasible)"
            } else {
                "(x_next, cost, infeasible) or (x_next, cost, infeasible, signals)"
            };
            return Err(errors::raise(
                py,
                "ModelError",
                context(&format!(
                    "returned {} values; expected {expected}",
                    out.len()
                )),
            ));
        }
        if want_signals && out.len() != 4 {
            return Err(errors::raise(
                py,
                "ModelError",
                context(&format!(
                    "returned no signals in the forward pass; expected (x_next, cost, \
                     infeasible, signals) with {} signals {:?}",
                    self.signal_names.len(),
                    self.signal_names
                )),
            ));
        }
        let shape = (rows, n_ctrl);
        // The references to an output that are ours (the returned tuple's and our handle's) if
        // nothing else holds the tuple; an output with more may be written later by whoever
        // holds it, so it is copied (`refs` 0 forces the copy).
        let private = refcnt(&out) == 1;
        let refs = if private { 2 } else { 0 };
        let infeasible = out.get_item(2)?;
        let cost = if infeasible.is_none() {
            table(py, &out.get_item(1)?, refs, shape, "cost", stage)?
        } else {
            let mut cost = full(py, &out.get_item(1)?, shape, "cost", stage)?;
            let inf = full_bool(py, &infeasible, shape, stage)?;
            for (c, &bad) in cost.iter_mut().zip(&inf) {
                if bad {
                    *c = f64::INFINITY;
                }
            }
            Out::owned(cost, n_ctrl, 1)
        };
        let xn_obj = out.get_item(0)?;
        let xn_len = xn_obj.len().map_err(|_| {
            errors::raise(
                py,
                "ModelError",
                context("`x_next` must be a sequence of arrays, one per state"),
            )
        })?;
        if xn_len != self.ns {
            return Err(errors::raise(
                py,
                "ModelError",
                context(&format!(
                    "`x_next` has {xn_len} arrays for {} states",
                    self.ns
                )),
            ));
        }
        // An infeasible entry's next state is never read; NaN there is fine (DPM's way).
        let refs = if private && refcnt(&xn_obj) == 2 {
            2
        } else {
            0
        };
        let mut next = Vec::with_capacity(self.ns);
        for i in 0..self.ns {
            next.push(table(
                py,
                &xn_obj.get_item(i)?,
                refs,
                shape,
                &format!("x_next[{i}]"),
                stage,
            )?);
        }
        let mut signals = Vec::new();
        if want_signals {
            let sig = out.get_item(3)?;
            let n = sig.len().ok();
            if n != Some(self.signal_names.len()) {
                return Err(errors::raise(
                    py,
                    "ModelError",
                    context(&format!(
                        "`signals` must be a sequence of {} arrays, one per name of {:?}",
                        self.signal_names.len(),
                        self.signal_names
                    )),
                ));
            }
            for (i, name) in self.signal_names.iter().enumerate() {
                signals.push(table(
                    py,
                    &sig.get_item(i)?,
                    0,
                    shape,
                    &format!("signals[{i}] ({name})"),
                    stage,
                )?);
            }
        }
        Ok(Outputs {
            cost,
            next,
            signals,
        })
    }

    fn stage_table(&self, stage: usize) -> PyResult<Arc<StageTable>> {
        Python::attach(|py| {
            let (x, states) = match self.stage_grid(py, stage, true)? {
                Some((arrays, lookups)) => (arrays, Some(lookups)),
                None => (self.grid_x.iter().map(|a| a.clone_ref(py)).collect(), None),
            };
            let (u, controls) = match self.stage_grid(py, stage, false)? {
                Some((arrays, lookups)) => (Some(arrays), Some(lookups)),
                None => (None, None),
            };
            let Outputs { cost, next, .. } =
                self.call(py, stage, x, self.n_nodes, u, self.n_ctrl)?;
            if let Some(t) = &self.terminal
                && stage + 1 == self.inputs.len()
            {
                // The last stage's next states are where the backward pass evaluates the
                // terminal cost: one vectorised call for all of them.
                t.fill_from(py, &cost, &next, self.n_nodes, self.n_ctrl)?;
            }
            let mut control_ok = vec![false; self.n_ctrl];
            let rows = if cost.row_stride == 0 {
                1
            } else {
                self.n_nodes
            };
            for row in 0..rows {
                for (c, ok) in control_ok.iter_mut().enumerate() {
                    *ok |= cost.at(row, c) < f64::INFINITY;
                }
            }
            Ok(Arc::new(StageTable {
                id: MODEL_IDS.fetch_add(1, Ordering::Relaxed),
                states,
                controls,
                stage,
                cost,
                next,
                control_ok,
            }))
        })
    }

    /// The arrays and lookups of stage `stage`'s own state (`states` true) or control grid, if
    /// its bounds callback moved it; `None`: the axes' own grid.
    #[allow(clippy::type_complexity)]
    fn stage_grid(
        &self,
        py: Python<'_>,
        stage: usize,
        states: bool,
    ) -> PyResult<Option<(Vec<Py<PyAny>>, Vec<Lookup>)>> {
        let (slot, axes, n) = if states {
            (&self.stage_state_bounds, &self.state_axes, self.n_nodes)
        } else {
            (&self.stage_control_bounds, &self.control_axes, self.n_ctrl)
        };
        let bounds = slot
            .lock()
            .ok()
            .and_then(|v| v.get(stage).cloned().flatten());
        let Some((lo, hi)) = bounds else {
            return Ok(None);
        };
        let points: Vec<Vec<f64>> = axes
            .iter()
            .enumerate()
            .map(|(j, a)| stage_points(a, lo[j], hi[j]))
            .collect();
        let arrays = grid_columns(py, &points, n, states)?;
        Ok(Some((arrays, lookups(axes, &points))))
    }

    /// The table of `stage`: the one the prefetcher computed, if it was asked for this stage, or
    /// a call now; then the prefetcher is asked for `stage - 1`, which the backward pass needs
    /// next, so that the Python call overlaps the engine's work on this stage.
    fn next_table(&self, stage: usize) -> PyResult<Arc<StageTable>> {
        let Ok(mut pf) = self.prefetch.lock() else {
            return self.stage_table(stage);
        };
        let Some(p) = pf.as_mut() else {
            return self.stage_table(stage);
        };
        let table = match p.pending.take() {
            Some(s) if s == stage => match p.results.recv() {
                Ok((_, r)) => r?,
                // The prefetcher is gone (it cannot be while `pf` holds its channel): call now.
                Err(_) => self.stage_table(stage)?,
            },
            Some(_) => {
                // A stage the engine did not ask for next: drop its result, call now.
                let _ = p.results.recv();
                self.stage_table(stage)?
            }
            None => self.stage_table(stage)?,
        };
        if stage > self.first_grid_stage && p.requests.send(stage - 1).is_ok() {
            p.pending = Some(stage - 1);
        }
        Ok(table)
    }

    /// Serves the prefetch requests until the model's request channel closes (see
    /// [`PyModel::next_table`]); run on a thread of its own for the length of a solve.
    fn serve_prefetch(
        &self,
        requests: std::sync::mpsc::Receiver<usize>,
        results: std::sync::mpsc::Sender<(usize, PyResult<Arc<StageTable>>)>,
    ) {
        // Every request gets its answer (the engine may be waiting for it), even after a failure.
        for stage in requests {
            if results.send((stage, self.stage_table(stage))).is_err() {
                break;
            }
        }
    }

    /// The outputs at an off-grid state (forward pass), one model call per stage and state: on
    /// the whole control grid (control `c`), or at the one off-grid control `u` if it is not
    /// empty (DPM's interpolated policy).
    fn off_grid(
        &self,
        stage: usize,
        x: &[f64],
        c: usize,
        u: &[f64],
        x_next: &mut [f64],
        signals: Option<&mut [f64]>,
    ) -> Option<f64> {
        let mut rows = self.rows.lock().ok()?;
        let c = if u.is_empty() { c } else { 0 };
        let found = rows
            .iter()
            .rposition(|r| r.stage == stage && r.x == x && r.u == u);
        let at = match found {
            Some(i) => i,
            None => {
                let res = Python::attach(|py| -> PyResult<Row> {
                    let mut cols = Vec::with_capacity(self.ns);
                    for &xi in x {
                        cols.push(readonly(py, vec![xi; 1], (1, 1))?);
                    }
                    let controls = if u.is_empty() {
                        None
                    } else {
                        let mut us = Vec::with_capacity(u.len());
                        for &uj in u {
                            us.push(readonly(py, vec![uj; 1], (1, 1))?);
                        }
                        Some(us)
                    };
                    let n = if controls.is_some() { 1 } else { self.n_ctrl };
                    let out = self.call(py, stage, cols, 1, controls, n)?;
                    Ok(Row {
                        stage,
                        x: x.to_vec(),
                        u: u.to_vec(),
                        cost: out.cost,
                        next: out.next,
                        signals: out.signals,
                    })
                });
                match res {
                    Ok(r) => {
                        if rows.len() == ROWS_KEPT {
                            rows.pop_front();
                        }
                        rows.push_back(r);
                        rows.len() - 1
                    }
                    Err(e) => {
                        self.fail(e);
                        return None;
                    }
                }
            }
        };
        let r = rows.get(at)?;
        let cost = r.cost.at(0, c);
        if cost == f64::INFINITY {
            return None;
        }
        for (xn, out) in x_next.iter_mut().zip(&r.next) {
            *xn = out.at(0, c);
        }
        if let Some(sig) = signals {
            for (s, out) in sig.iter_mut().zip(&r.signals) {
                *s = out.at(0, c);
            }
        }
        Some(cost)
    }
}

/// The reference count of `obj`.
fn refcnt(obj: &Bound<'_, PyAny>) -> isize {
    // SAFETY: `obj` is a live object (we hold a reference) and the GIL is held (`Bound`).
    unsafe { pyo3::ffi::Py_REFCNT(obj.as_ptr()) }
}

/// A vectorised Python terminal cost `F(x)` behind the engine's [`TerminalCost`]: `x` a tuple of
/// arrays (one per state, all of one shape), the result an array of that shape.
///
/// The engine asks for one state at a time, from several threads; the values are looked up in a
/// table keyed by the state's exact bits, filled by one call on all the states the backward
/// pass will ask for (the grid nodes, the last stage's next states). A state not in the table
/// (the forward pass's final state, a boundary line's end) is one call with one point.
pub(crate) struct PyTerminal {
    fun: Py<PyAny>,
    ns: usize,
    values: std::sync::RwLock<std::collections::HashMap<Key, f64>>,
    error: Mutex<Option<PyErr>>,
    failed: AtomicBool,
    python_calls: AtomicU64,
}

/// A state's bits (states of up to [`CACHED_STATES`] axes; longer ones are not cached).
type Key = [u64; CACHED_STATES];

fn key(x: &[f64]) -> Option<Key> {
    let mut k = [0u64; CACHED_STATES];
    if x.len() > CACHED_STATES {
        return None;
    }
    for (k, &v) in k.iter_mut().zip(x) {
        // -0.0 and 0.0 are one state.
        *k = (v + 0.0).to_bits();
    }
    Some(k)
}

impl PyTerminal {
    fn new(fun: Py<PyAny>, ns: usize) -> Self {
        Self {
            fun,
            ns,
            values: std::sync::RwLock::new(std::collections::HashMap::new()),
            error: Mutex::new(None),
            failed: AtomicBool::new(false),
            python_calls: AtomicU64::new(0),
        }
    }

    fn fail(&self, err: PyErr) {
        if let Ok(mut slot) = self.error.lock()
            && slot.is_none()
        {
            *slot = Some(err);
        }
        self.failed.store(true, Ordering::SeqCst);
    }

    fn take_error(&self) -> Option<PyErr> {
        self.error.lock().ok().and_then(|mut e| e.take())
    }

    /// `F` at `n` states given column-wise (`cols[i][p]`: state `i` of point `p`), one call.
    fn call(&self, py: Python<'_>, cols: Vec<Vec<f64>>, n: usize) -> PyResult<Vec<f64>> {
        self.python_calls.fetch_add(1, Ordering::Relaxed);
        let mut xs = Vec::with_capacity(cols.len());
        for c in cols {
            xs.push(readonly_1d(py, c)?);
        }
        let out = self.fun.bind(py).call1((PyTuple::new(py, xs)?,))?;
        let v = full(py, &out, (1, n), "terminal cost", usize::MAX).map_err(|_| {
            errors::raise(
                py,
                "ModelError",
                format!(
                    "the terminal cost: must return one number per state (an array of the \
                     states' shape ({n},)), got {}",
                    out.getattr("shape")
                        .map(|s| s.to_string())
                        .unwrap_or_else(|_| out.to_string())
                ),
            )
        })?;
        Ok(v)
    }

    /// Evaluates and stores `F` at the given states (`cols[i][p]`).
    fn fill(&self, py: Python<'_>, cols: Vec<Vec<f64>>) -> PyResult<()> {
        let n = cols.first().map_or(0, Vec::len);
        if n == 0 || self.ns > CACHED_STATES {
            return Ok(());
        }
        let keys: Vec<Key> = (0..n)
            .filter_map(|p| {
                let x: Vec<f64> = cols.iter().map(|c| c[p]).collect();
                key(&x)
            })
            .collect();
        let v = self.call(py, cols, n)?;
        let mut map = self
            .values
            .write()
            .map_err(|_| errors::input("the terminal cost's table is poisoned"))?;
        map.reserve(n);
        for (k, f) in keys.into_iter().zip(v) {
            map.insert(k, f);
        }
        Ok(())
    }

    /// Stores `F` at the next states of the feasible entries of the last stage's table.
    fn fill_from(
        &self,
        py: Python<'_>,
        cost: &Out,
        next: &[Out],
        rows: usize,
        n_ctrl: usize,
    ) -> PyResult<()> {
        let mut cols = vec![Vec::new(); next.len()];
        for r in 0..rows {
            for c in 0..n_ctrl {
                if cost.at(r, c) < f64::INFINITY {
                    for (col, out) in cols.iter_mut().zip(next) {
                        col.push(out.at(r, c));
                    }
                }
            }
        }
        self.fill(py, cols)
    }
}

impl TerminalCost for PyTerminal {
    fn terminal_cost(&self, x: &[f64]) -> f64 {
        if self.failed.load(Ordering::Relaxed) {
            return f64::INFINITY;
        }
        let k = key(x);
        if let (Some(k), Ok(map)) = (k, self.values.read())
            && let Some(&f) = map.get(&k)
        {
            return f;
        }
        let res = Python::attach(|py| {
            let v = self.call(py, x.iter().map(|&v| vec![v]).collect(), 1)?;
            Ok::<_, PyErr>(v.first().copied().unwrap_or(f64::NAN))
        });
        match res {
            Ok(f) => {
                if let (Some(k), Ok(mut map)) = (k, self.values.write()) {
                    map.insert(k, f);
                }
                f
            }
            Err(e) => {
                self.fail(e);
                f64::INFINITY
            }
        }
    }
}

/// A read-only one-dimensional numpy array holding `v`.
fn readonly_1d(py: Python<'_>, v: Vec<f64>) -> PyResult<Py<PyAny>> {
    let a = PyArray1::from_vec(py, v);
    a.call_method1("setflags", (false,))?;
    Ok(a.into_any().unbind())
}

/// A read-only numpy array of `shape` holding `v`.
fn readonly(py: Python<'_>, v: Vec<f64>, shape: (usize, usize)) -> PyResult<Py<PyAny>> {
    let a = PyArray1::from_vec(py, v).reshape([shape.0, shape.1])?;
    a.call_method1("setflags", (false,))?;
    Ok(a.into_any().unbind())
}

/// `obj` broadcast to `shape` as a row-major `float64` vector.
fn full(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    shape: (usize, usize),
    what: &str,
    stage: usize,
) -> PyResult<Vec<f64>> {
    let np = py.import("numpy")?;
    let b = np
        .getattr("broadcast_to")?
        .call1((obj, (shape.0, shape.1)))
        .and_then(|b| np.getattr("ascontiguousarray")?.call1((b, "float64")))
        .map_err(|e| {
            let got = obj
                .getattr("shape")
                .map(|s| s.to_string())
                .unwrap_or_else(|_| "a scalar".to_owned());
            errors::raise(
                py,
                "ModelError",
                format!(
                    "the model at stage {stage}: `{what}` of shape {got} does not broadcast to \
                     (n_nodes, n_controls) = ({}, {}): {e}",
                    shape.0, shape.1
                ),
            )
        })?;
    let a: PyReadonlyArray2<'_, f64> = b.extract()?;
    Ok(a.as_slice()
        .map_or_else(|_| a.as_array().iter().copied().collect(), <[f64]>::to_vec))
}

/// `obj` as an [`Out`]: a 2-D array of shape `(1 | rows, 1 | n_controls)` is kept with its own
/// broadcasting (no copy to the full grid); anything else is broadcast to `shape`.
fn table(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    refs: isize,
    shape: (usize, usize),
    what: &str,
    stage: usize,
) -> PyResult<Out> {
    if let Ok(a) = obj.extract::<PyReadonlyArray2<'_, f64>>() {
        let dims = a.as_array().dim();
        if (dims.0 == 1 || dims.0 == shape.0) && (dims.1 == 1 || dims.1 == shape.1) {
            let row_stride = if dims.0 == 1 { 0 } else { dims.1 };
            let col_stride = usize::from(dims.1 != 1);
            if let Some(out) = Out::borrowed(obj, &a, refs, row_stride, col_stride) {
                return Ok(out);
            }
            // A C-contiguous array (numpy's result of broadcasting) is one copy.
            let data = a
                .as_slice()
                .map_or_else(|_| a.as_array().iter().copied().collect(), <[f64]>::to_vec);
            return Ok(Out::owned(data, row_stride, col_stride));
        }
    }
    Ok(Out::owned(full(py, obj, shape, what, stage)?, shape.1, 1))
}

/// `obj` broadcast to `shape` as booleans.
fn full_bool(
    py: Python<'_>,
    obj: &Bound<'_, PyAny>,
    shape: (usize, usize),
    stage: usize,
) -> PyResult<Vec<bool>> {
    Ok(full(py, obj, shape, "infeasible", stage)?
        .into_iter()
        .map(|v| v != 0.0)
        .collect())
}

impl Model for PyModel {
    type Input = ();
    type StageData = StageRef;

    fn prepare(&self, stage: usize, u: &[f64], _input: &(), data: &mut StageRef) -> bool {
        if self.failed.load(Ordering::Relaxed) {
            return false;
        }
        let forward = self.forward.load(Ordering::Relaxed);
        data.off_grid_u.clear();
        if forward {
            // Forward passes evaluate off-grid states only: no whole-grid call. A control off
            // the axes' grid (DPM's interpolated policy, or a grid moved by `control_bounds`)
            // is passed to the model as it is, in `step` (its feasibility is known only with
            // the state).
            data.table = None;
            match self.control_index(u, None) {
                Some(c) if self.control_bounds_fn.is_none() => data.control = c,
                _ => {
                    data.off_grid_u.extend_from_slice(u);
                    data.control = 0;
                }
            }
            return true;
        }
        let Ok(mut cache) = self.cache.lock() else {
            return false;
        };
        let table = match &*cache {
            Some(t) if t.stage == stage => t.clone(),
            _ => match self.next_table(stage) {
                Ok(t) => {
                    *cache = Some(t.clone());
                    t
                }
                Err(e) => {
                    self.fail(e);
                    return false;
                }
            },
        };
        drop(cache);
        let Some(c) = self.control_index(u, table.controls.as_deref()) else {
            self.fail(errors::input(format!(
                "stage {stage}: control {u:?} is not on the stage's control grid"
            )));
            return false;
        };
        data.control = c;
        let ok = table.control_ok.get(c).copied().unwrap_or(false);
        data.table = Some(table);
        ok
    }

    fn state_bounds(&self, stage: usize, lo: &mut [f64], hi: &mut [f64]) {
        if let Some(f) = &self.state_bounds_fn {
            self.bounds(
                f,
                None,
                "state",
                &self.state_axes,
                lo,
                hi,
                &self.stage_state_bounds,
                stage,
            );
        }
    }

    fn control_bounds(&self, stage: usize, _input: &(), lo: &mut [f64], hi: &mut [f64]) {
        if let Some(f) = &self.control_bounds_fn {
            let w = self.inputs.get(stage).map_or(&[][..], Vec::as_slice);
            self.bounds(
                f,
                Some(w),
                "control",
                &self.control_axes,
                lo,
                hi,
                &self.stage_control_bounds,
                stage,
            );
        }
    }

    fn step(
        &self,
        stage: usize,
        x: &[f64],
        _u: &[f64],
        _input: &(),
        data: &StageRef,
        x_next: &mut [f64],
    ) -> Option<f64> {
        let c = data.control;
        if let Some(t) = &data.table
            && let Some(n) = self.node_cached(x, t)
        {
            let cost = t.cost.at(n, c);
            if cost == f64::INFINITY {
                return None;
            }
            for (xn, out) in x_next.iter_mut().zip(&t.next) {
                *xn = out.at(n, c);
            }
            return Some(cost);
        }
        self.off_grid(stage, x, c, &data.off_grid_u, x_next, None)
    }

    fn signal_names(&self) -> &[&str] {
        &self.signal_names
    }

    fn step_and_record(
        &self,
        stage: usize,
        x: &[f64],
        _u: &[f64],
        _input: &(),
        data: &StageRef,
        x_next: &mut [f64],
        signals: &mut [f64],
    ) -> Option<f64> {
        if signals.is_empty() {
            return self.step(stage, x, _u, _input, data, x_next);
        }
        // The forward pass evaluates off-grid states (prepare leaves no table): the row call
        // returns the signals with the step's outputs, so nothing is computed twice.
        self.off_grid(
            stage,
            x,
            data.control,
            &data.off_grid_u,
            x_next,
            Some(signals),
        )
    }
}

// ---------------------------------------------------------------------------------------------
// Results

/// The outcome of a DP solve and its forward simulation, with numpy trajectories.
#[pyclass(module = "lifedrive.dp", name = "DpResult", frozen)]
pub(crate) struct PyDpResult {
    /// `solved`, `infeasible`, `initial_state_infeasible`, `no_feasible_control`,
    /// `target_missed` or `cancelled`.
    #[pyo3(get)]
    status: String,
    /// The stage the status names (`infeasible`, `no_feasible_control`, `cancelled`).
    #[pyo3(get)]
    status_stage: Option<usize>,
    /// Sum of the stage costs and the terminal cost.
    #[pyo3(get)]
    total_cost: f64,
    /// The terminal cost.
    #[pyo3(get)]
    terminal_cost: f64,
    /// The final level-set value (`<= 0`: the target is met).
    #[pyo3(get)]
    final_level: f64,
    states: Vec<f64>,
    controls: Vec<f64>,
    stage_costs: Vec<f64>,
    signals: Vec<f64>,
    ns: usize,
    nu: usize,
    /// The names of the recorded signals (`solve(..., signals=...)`).
    #[pyo3(get)]
    signal_names: Vec<String>,
    /// The state axes' names.
    #[pyo3(get)]
    state_names: Vec<String>,
    /// The control axes' names.
    #[pyo3(get)]
    control_names: Vec<String>,
    /// `(state, control)` evaluations of the backward pass.
    #[pyo3(get)]
    evaluations: u64,
    /// Calls of the Python model (0 for a Rust model).
    #[pyo3(get)]
    python_calls: u64,
    /// Seconds spent in the Python model and converting its arrays (0 for a Rust model).
    #[pyo3(get)]
    python_seconds: f64,
    /// Bytes the solver allocated.
    #[pyo3(get)]
    memory_bytes: u64,
}

fn status_parts(s: Status) -> (String, Option<usize>) {
    match s {
        Status::Solved => ("solved".into(), None),
        Status::Infeasible { stage } => ("infeasible".into(), Some(stage)),
        Status::InitialStateInfeasible => ("initial_state_infeasible".into(), None),
        Status::NoFeasibleControl { stage } => ("no_feasible_control".into(), Some(stage)),
        Status::TargetMissed { .. } => ("target_missed".into(), None),
        Status::Cancelled { stage } => ("cancelled".into(), Some(stage)),
        _ => ("unknown".into(), None),
    }
}

impl PyDpResult {
    fn new(
        t: &Trajectory,
        evaluations: u64,
        (python_calls, python_seconds): (u64, f64),
        memory_bytes: u64,
    ) -> Self {
        let (status, status_stage) = status_parts(t.status());
        let stages = t.stages();
        let mut states = Vec::new();
        let mut controls = Vec::new();
        // Index 0 of the accessors is the first simulated stage.
        for k in 0..=stages {
            states.extend_from_slice(t.state(k).unwrap_or_default());
        }
        let mut signals = Vec::new();
        for k in 0..stages {
            controls.extend_from_slice(t.control(k).unwrap_or_default());
            signals.extend_from_slice(t.signals(k).unwrap_or_default());
        }
        Self {
            status,
            status_stage,
            total_cost: t.total_cost(),
            terminal_cost: t.terminal_cost(),
            final_level: t.final_level(),
            states,
            controls,
            stage_costs: t.stage_costs().to_vec(),
            signals,
            signal_names: t.signal_names().to_vec(),
            ns: t.state_names().len(),
            nu: t.control_names().len(),
            state_names: t.state_names().to_vec(),
            control_names: t.control_names().to_vec(),
            evaluations,
            python_calls,
            python_seconds,
            memory_bytes,
        }
    }
}

fn matrix<'py>(py: Python<'py>, v: &[f64], cols: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = v.len().checked_div(cols).unwrap_or(0);
    PyArray1::from_slice(py, v).reshape([rows, cols])
}

#[pymethods]
impl PyDpResult {
    /// States along the optimum, shape `(stages + 1, n_states)`.
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, &self.states, self.ns)
    }

    /// Controls along the optimum, shape `(stages, n_controls)`.
    #[getter]
    fn controls<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, &self.controls, self.nu)
    }

    /// The recorded signals along the optimum, shape `(stages, n_signals)` (columns in the order
    /// of `signal_names`).
    #[getter]
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        matrix(py, &self.signals, self.signal_names.len())
    }

    /// Stage costs along the optimum, shape `(stages,)`.
    #[getter]
    fn stage_costs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arrays::to_np(py, &self.stage_costs)
    }

    /// Everything as a plain dict (lists, not arrays).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("status", &self.status)?;
        d.set_item("status_stage", self.status_stage)?;
        d.set_item("total_cost", self.total_cost)?;
        d.set_item("terminal_cost", self.terminal_cost)?;
        d.set_item("final_level", self.final_level)?;
        d.set_item("state_names", &self.state_names)?;
        d.set_item("control_names", &self.control_names)?;
        d.set_item("states", self.states(py)?.call_method0("tolist")?)?;
        d.set_item("controls", self.controls(py)?.call_method0("tolist")?)?;
        d.set_item("stage_costs", &self.stage_costs)?;
        d.set_item("signal_names", &self.signal_names)?;
        d.set_item("signals", self.signals(py)?.call_method0("tolist")?)?;
        d.set_item("evaluations", self.evaluations)?;
        d.set_item("python_calls", self.python_calls)?;
        d.set_item("python_seconds", self.python_seconds)?;
        d.set_item("memory_bytes", self.memory_bytes)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "DpResult(status={:?}, total_cost={}, stages={})",
            self.status,
            self.total_cost,
            self.stage_costs.len()
        )
    }
}

fn forward_mode(name: &str) -> PyResult<ForwardMode> {
    match name {
        "value" => Ok(ForwardMode::ValueBased),
        "policy" => Ok(ForwardMode::PolicyBased),
        "interpolated_policy" => Ok(ForwardMode::InterpolatedPolicy),
        other => Err(errors::input(format!(
            "`forward` is {other:?}: expected \"value\", \"policy\" or \"interpolated_policy\""
        ))),
    }
}

/// Names that live as long as the process: the engine's `Model::signal_names` borrows them from
/// the model, so each distinct name is interned once.
fn intern(name: &str) -> &'static str {
    static NAMES: Mutex<Vec<&'static str>> = Mutex::new(Vec::new());
    let Ok(mut names) = NAMES.lock() else {
        return "signal";
    };
    if let Some(&n) = names.iter().find(|&&n| n == name) {
        return n;
    }
    let n: &'static str = Box::leak(name.to_owned().into_boxed_str());
    names.push(n);
    n
}

/// Solves `problem` over `horizon` stages for the vectorised Python `model` and simulates from
/// `x0` (see the module docs of `lifedrive.dp`); `terminal`: a vectorised terminal cost
/// `F(x)`; `signals`: the names of the signals the model returns as a fourth output, recorded
/// along the forward pass; `state_bounds(k)` and `control_bounds(k, w)`: per-stage bounds
/// `(lo, hi)` of the continuous axes.
#[pyfunction]
#[pyo3(signature = (model, problem, horizon, x0, *, inputs = None, forward = "value",
    terminal = None, signals = None, state_bounds = None, control_bounds = None))]
#[allow(clippy::too_many_arguments)]
fn solve(
    py: Python<'_>,
    model: Py<PyAny>,
    problem: &PyProblem,
    horizon: usize,
    x0: &Bound<'_, PyAny>,
    inputs: Option<Vec<Bound<'_, PyAny>>>,
    forward: &str,
    terminal: Option<Py<PyAny>>,
    signals: Option<Vec<String>>,
    state_bounds: Option<Py<PyAny>>,
    control_bounds: Option<Py<PyAny>>,
) -> PyResult<PyDpResult> {
    let mode = forward_mode(forward)?;
    let x0 = arrays::finite_vec(x0, "x0")?;
    if !model.bind(py).is_callable() {
        return Err(errors::input(
            "`model` must be callable as model(k, x, u, w)",
        ));
    }
    if let Some(t) = &terminal
        && !t.bind(py).is_callable()
    {
        return Err(errors::input(
            "`terminal` must be None or callable as terminal(x)",
        ));
    }
    for (name, f) in [
        ("state_bounds", &state_bounds),
        ("control_bounds", &control_bounds),
    ] {
        if let Some(f) = f
            && !f.bind(py).is_callable()
        {
            return Err(errors::input(format!("`{name}` must be None or callable")));
        }
    }
    let signal_names: Vec<&'static str> = signals
        .unwrap_or_default()
        .iter()
        .map(|n| intern(n))
        .collect();
    let ns = problem.inner.states().len();
    let terminal = terminal.map(|f| Arc::new(PyTerminal::new(f, ns)));
    if let Some(t) = &terminal {
        // The grid nodes of the last stage (the level set's and the grid table's points).
        let nodes = problem.inner.state_nodes();
        let pts: Vec<Vec<f64>> = problem
            .inner
            .states()
            .iter()
            .map(|a| a.points().to_vec())
            .collect();
        let st = strides(&pts);
        let cols = pts
            .iter()
            .zip(&st)
            .map(|(p, &s)| (0..nodes).map(|n| p[(n / s) % p.len()]).collect())
            .collect();
        t.fill(py, cols)?;
    }
    let mut w = vec![Vec::new(); horizon];
    for (i, obj) in inputs.unwrap_or_default().iter().enumerate() {
        let v = arrays::finite_vec(obj, &format!("inputs[{i}]"))?;
        if v.len() != horizon {
            return Err(errors::input(format!(
                "`inputs[{i}]` has {} values for a horizon of {horizon} stages",
                v.len()
            )));
        }
        for (row, x) in w.iter_mut().zip(v) {
            row.push(x);
        }
    }
    let has_control_bounds = control_bounds.is_some();
    let pm = PyModel::new(
        py,
        model,
        &problem.inner,
        w,
        signal_names,
        terminal.clone(),
        (state_bounds, control_bounds),
    )?;
    let mut solver = Solver::<PyModel>::new(problem.inner.clone(), horizon).map_err(errors::dp)?;
    let stage_inputs = vec![(); horizon];
    let term: &dyn TerminalCost = match &terminal {
        Some(t) => &**t,
        None => &NoTerminalCost,
    };
    let term_failed = || {
        terminal
            .as_ref()
            .is_some_and(|t| t.failed.load(Ordering::Relaxed))
    };
    // On more than one thread, the model's call for the next stage runs on a thread of its own
    // while the engine works on this one; on one thread the calls stay in line (a sweep's
    // workers keep to their core). Control bounds are asked for stage by stage, just before
    // the stage, so a stage with them cannot be called ahead.
    let prefetch = problem.inner.settings().threads != Some(1) && !has_control_bounds;
    let outcome = py.detach(|| {
        std::thread::scope(|scope| {
            if prefetch {
                let (req_tx, req_rx) = std::sync::mpsc::channel();
                let (res_tx, res_rx) = std::sync::mpsc::channel();
                if let Ok(mut slot) = pm.prefetch.lock() {
                    *slot = Some(Prefetch {
                        requests: req_tx,
                        results: res_rx,
                        pending: None,
                    });
                }
                let pm = &pm;
                scope.spawn(move || pm.serve_prefetch(req_rx, res_tx));
            }
            let mut observer = |_: &Progress| {
                if pm.failed.load(Ordering::Relaxed) || term_failed() {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            };
            let solved = solver.solve_observed(&pm, &stage_inputs, term, &mut observer);
            // Closing the request channel ends the prefetch thread (the scope joins it).
            if let Ok(mut slot) = pm.prefetch.lock() {
                *slot = None;
            }
            let mut solution = solved?;
            let report = *solution.report();
            pm.forward.store(true, Ordering::SeqCst);
            let t = solution.simulate(&x0, mode)?;
            Ok::<_, lifedrive_dp::DpError>((t, report))
        })
    });
    if let Some(e) = pm.take_error() {
        return Err(e);
    }
    if let Some(e) = terminal.as_ref().and_then(|t| t.take_error()) {
        return Err(e);
    }
    let (t, report) = outcome.map_err(errors::dp)?;
    Ok(PyDpResult::new(
        &t,
        report.evaluations,
        (
            pm.python_calls.load(Ordering::Relaxed)
                + terminal
                    .as_ref()
                    .map_or(0, |t| t.python_calls.load(Ordering::Relaxed)),
            pm.python_ns.load(Ordering::Relaxed) as f64 * 1e-9,
        ),
        report.memory_bytes,
    ))
}

/// The Rust two-tank benchmark (`lifedrive_dp::benchmarks::TwoTanks`) on `states^2` nodes and
/// `controls^2` controls over `stages` stages of `ts_s`, with `constraint` `"level_set"`,
/// `"hard"` or `"none"` on the target `[0.5, 1]^2`, from `x(0) = 0`: the reference a numpy
/// model is compared with.
#[pyfunction]
#[pyo3(signature = (states = 51, controls = 21, stages = 200, ts_s = 0.01, constraint = "level_set",
    *, infeasibility_penalty = None, forward = "value", threads = None, preset = None))]
#[allow(clippy::too_many_arguments)]
fn two_tanks_rust(
    py: Python<'_>,
    states: usize,
    controls: usize,
    stages: usize,
    ts_s: f64,
    constraint: &str,
    infeasibility_penalty: Option<f64>,
    forward: &str,
    threads: Option<usize>,
    preset: Option<&str>,
) -> PyResult<PyDpResult> {
    use lifedrive_dp::benchmarks::TwoTanks;
    let mode = forward_mode(forward)?;
    let fc = match constraint {
        "level_set" => FinalConstraint::LevelSet(TwoTanks::target()),
        "hard" => FinalConstraint::Hard(TwoTanks::target()),
        "none" => FinalConstraint::None,
        other => {
            return Err(errors::input(format!(
                "`constraint` is {other:?}: expected \"level_set\", \"hard\" or \"none\""
            )));
        }
    };
    let settings = Settings {
        threads,
        ..base_settings(infeasibility_penalty, preset, None, None)?
    };
    let problem = TwoTanks::problem(states, controls)
        .and_then(|p| p.with_final_constraint(fc))
        .and_then(|p| p.with_settings(settings))
        .map_err(errors::dp)?;
    let model = TwoTanks::new(ts_s);
    let (t, report) = py
        .detach(|| {
            let mut solver = Solver::<TwoTanks>::new(problem, stages)?;
            let inputs = vec![(); stages];
            let mut solution = solver.solve(&model, &inputs, &NoTerminalCost)?;
            let report = *solution.report();
            let t = solution.simulate(&[0.0, 0.0], mode)?;
            Ok::<_, lifedrive_dp::DpError>((t, report))
        })
        .map_err(errors::dp)?;
    Ok(PyDpResult::new(
        &t,
        report.evaluations,
        (0, 0.0),
        report.memory_bytes,
    ))
}

/// DPM's HEV example (`crates/dp/examples/dpm_hev`), compiled in as the Rust reference of the
/// numpy port (python/examples/hev.py).
#[allow(dead_code)]
#[path = "../../crates/dp/examples/dpm_hev/model.rs"]
mod hev_model;

/// The Rust HEV example (`crates/dp/examples/dpm_hev`: DPM's `hev.m` on JN1015, SOC from 0.55
/// into [0.55, 0.56]) over its first `stages` stages (all 661 by default) with `method`, as
/// `python/examples/hev.py` names them: `"level_set"` (renormalised corners),
/// `"level_set_strict"`, `"dpm_myinf"` (hard target, MyInf 1000), `"hard"` (true infinity),
/// `"dpm_preset_level_set"`, `"dpm_preset_hard"` (interpolated policy) and
/// `"dpm_preset_hard_value"` (the DPM preset with MyInf 1000), and the boundary line:
/// `"dpm_preset_boundary_line"` (DPM's: inverted model, moving grid, interpolated policy),
/// `"dpm_preset_boundary_line_fixed"` (the same on the fixed grid),
/// `"boundary_line_reachability"` (lines by reachability, moving grid, true infinity) and
/// `"boundary_line_fixed"` (inverted model, fixed grid, true infinity).
#[pyfunction]
#[pyo3(signature = (method = "level_set", stages = None, soc_points = 61, split_points = 21))]
fn hev_rust(
    py: Python<'_>,
    method: &str,
    stages: Option<usize>,
    soc_points: usize,
    split_points: usize,
) -> PyResult<PyDpResult> {
    use hev_model::{Hev, SOC0, jn1015, problem, target};
    let mut cycle = jn1015();
    if let Some(n) = stages {
        if n == 0 || n > cycle.len() {
            return Err(errors::input(format!(
                "`stages` is {n}: expected 1..={}",
                cycle.len()
            )));
        }
        cycle.truncate(n);
    }
    let level_set = FinalConstraint::LevelSet(target());
    let hard = FinalConstraint::Hard(target());
    let (constraint, settings, mode) = match method {
        "level_set" => (
            level_set,
            Settings {
                infinite_corners: InfiniteCorners::Renormalise,
                ..Settings::default()
            },
            ForwardMode::ValueBased,
        ),
        "level_set_strict" => (level_set, Settings::default(), ForwardMode::ValueBased),
        "dpm_myinf" => (
            hard,
            base_settings(Some(1000.0), None, None, None)?,
            ForwardMode::ValueBased,
        ),
        "hard" => (hard, Settings::default(), ForwardMode::ValueBased),
        "dpm_preset_level_set" => (level_set, Settings::dpm(1000.0), ForwardMode::ValueBased),
        "dpm_preset_hard" => (hard, Settings::dpm(1000.0), ForwardMode::InterpolatedPolicy),
        "dpm_preset_hard_value" => (hard, Settings::dpm(1000.0), ForwardMode::ValueBased),
        "dpm_preset_boundary_line" => (
            FinalConstraint::BoundaryLine(BoundaryLine::dpm(target())),
            Settings::dpm(1000.0),
            ForwardMode::InterpolatedPolicy,
        ),
        "dpm_preset_boundary_line_fixed" => (
            FinalConstraint::BoundaryLine(BoundaryLine {
                grid: LineGrid::Fixed,
                ..BoundaryLine::dpm(target())
            }),
            Settings::dpm(1000.0),
            ForwardMode::InterpolatedPolicy,
        ),
        "boundary_line_reachability" => (
            FinalConstraint::BoundaryLine(BoundaryLine {
                lines: LineMethod::Reachability {
                    tolerance: 1e-8,
                    max_iterations: 40,
                },
                ..BoundaryLine::dpm(target())
            }),
            Settings::default(),
            ForwardMode::ValueBased,
        ),
        "boundary_line_fixed" => (
            FinalConstraint::BoundaryLine(BoundaryLine {
                grid: LineGrid::Fixed,
                ..BoundaryLine::dpm(target())
            }),
            Settings::default(),
            ForwardMode::ValueBased,
        ),
        other => {
            return Err(errors::input(format!(
                "`method` is {other:?}: expected \"level_set\", \"level_set_strict\", \
                 \"dpm_myinf\", \"hard\", \"dpm_preset_level_set\", \"dpm_preset_hard\", \
                 \"dpm_preset_hard_value\", \"dpm_preset_boundary_line\", \
                 \"dpm_preset_boundary_line_fixed\", \"boundary_line_reachability\" or \
                 \"boundary_line_fixed\""
            )));
        }
    };
    let p = problem(soc_points, split_points)
        .and_then(|p| p.with_final_constraint(constraint))
        .and_then(|p| p.with_settings(settings))
        .map_err(errors::dp)?;
    let n = cycle.len();
    let (t, report) = py
        .detach(|| {
            let mut solver = Solver::<Hev>::new(p, n)?;
            let mut solution = solver.solve(&Hev, &cycle, &NoTerminalCost)?;
            let report = *solution.report();
            let t = solution.simulate(&[SOC0], mode)?;
            Ok::<_, lifedrive_dp::DpError>((t, report))
        })
        .map_err(errors::dp)?;
    Ok(PyDpResult::new(
        &t,
        report.evaluations,
        (0, 0.0),
        report.memory_bytes,
    ))
}

/// Adds the DP classes and functions.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyAxis>()?;
    m.add_class::<PyFinalConstraint>()?;
    m.add_class::<PyProblem>()?;
    m.add_class::<PyDpResult>()?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(two_tanks_rust, m)?)?;
    m.add_function(wrap_pyfunction!(hev_rust, m)?)?;
    Ok(())
}
