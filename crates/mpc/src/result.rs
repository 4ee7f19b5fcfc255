//! The outcome of a closed-loop run.

use lifedrive_dp::Status;

/// How the control of one closed-loop step was obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum StepStatus {
    /// A horizon problem was solved at this step and its optimal first control applied.
    Solved,
    /// The control is entry `offset` (1..m_c) of the plan of the horizon solved `offset` steps
    /// earlier (control horizon `m_c > 1`).
    Planned {
        /// Steps since that solve.
        offset: usize,
    },
    /// The horizon problem (with a level-set final constraint) cannot reach its target from the
    /// plant's state; the control applied is the engine's closest approach (Elbert et al.'s
    /// fallback), which is feasible.
    TargetMissed {
        /// How far outside the target the predicted final state is (state units).
        level: f64,
    },
    /// The horizon gave no usable control and the one-step [`Fallback`](crate::Fallback) was
    /// applied.
    Fallback {
        /// Why the horizon's control was not used.
        reason: FallbackReason,
    },
}

/// Why a step fell back.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum FallbackReason {
    /// The horizon problem had no feasible control from the plant's state: the DP engine's
    /// status (`Infeasible { stage }`, `InitialStateInfeasible`, `NoFeasibleControl { stage }`,
    /// `TargetMissed` with a hard constraint).
    Horizon(Status),
    /// The plant rejected the control the horizon problem chose (the predicted input differs
    /// from the true one, or the plant differs from the model).
    PlantRejected,
}

/// How a closed-loop run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum RunStatus {
    /// Every step was applied.
    #[default]
    Completed,
    /// At `step` neither the horizon problem nor the fallback gave a control the plant accepts
    /// (or the fallback is [`Fallback::Stop`](crate::Fallback::Stop)); the trajectory ends
    /// there.
    NoFeasibleControl {
        /// The step that could not be applied.
        step: usize,
    },
    /// The plant's state at `step` lies outside the horizon problem's grid, so no horizon
    /// problem can be solved from it.
    StateOutsideGrid {
        /// The step whose initial state is off the grid.
        step: usize,
    },
    /// The observer stopped the run after `step`.
    Cancelled {
        /// The last step applied.
        step: usize,
    },
}

/// Statistics of the controller's computing time per solve.
///
/// Measured around everything the controller does at a step where it solves (prediction, horizon
/// solve, first control or plan, fallback), excluding the plant. Steps that read a stored plan
/// (`m_c > 1`) are not solves; their (tiny) time still counts in the total.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct TimingStats {
    /// Steps at which the controller solved (horizon or fallback).
    pub solves: usize,
    /// Controller time over the whole run, in seconds.
    pub total_s: f64,
    /// Mean over solves, in seconds.
    pub mean_s: f64,
    /// Median over solves (mean of the two middle values for an even count), in seconds.
    pub median_s: f64,
    /// 99th percentile over solves (nearest rank), in seconds.
    pub p99_s: f64,
    /// Slowest solve, in seconds.
    pub max_s: f64,
}

/// A closed-loop run: trajectory, costs, statuses and timing.
///
/// Step `j` (`0..steps()`) applies `control(j)` at `state(j)` and reaches `state(j + 1)`; there
/// are `steps() + 1` states.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClosedLoop {
    pub(crate) status: RunStatus,
    pub(crate) nx: usize,
    pub(crate) nu: usize,
    pub(crate) ns: usize,
    pub(crate) states: Vec<f64>,
    pub(crate) controls: Vec<f64>,
    pub(crate) stage_costs: Vec<f64>,
    pub(crate) signals: Vec<f64>,
    pub(crate) statuses: Vec<StepStatus>,
    pub(crate) horizons: Vec<usize>,
    pub(crate) step_times_s: Vec<f64>,
    pub(crate) solve_times_s: Vec<f64>,
    pub(crate) state_names: Vec<String>,
    pub(crate) control_names: Vec<String>,
    pub(crate) signal_names: Vec<String>,
    pub(crate) terminal_cost: f64,
    pub(crate) evaluations: u64,
    pub(crate) fallbacks: usize,
    pub(crate) step_s: f64,
    pub(crate) timing: TimingStats,
}

/// Row `j` of a row-major buffer of rows of `width` values, `None` past its end.
fn row(values: &[f64], width: usize, j: usize) -> Option<&[f64]> {
    let start = j.checked_mul(width)?;
    values.get(start..start.checked_add(width)?)
}

impl ClosedLoop {
    /// An empty result whose buffers [`Run::execute_into`](crate::Run::execute_into) fills and
    /// reuses.
    pub fn new() -> Self {
        Self::default()
    }

    /// How the run ended.
    pub fn status(&self) -> RunStatus {
        self.status
    }

    /// Steps applied.
    pub fn steps(&self) -> usize {
        self.stage_costs.len()
    }

    /// State at step `j` (`0..=steps()`); `None` out of range (as the DP's
    /// `Trajectory::state`), so a caller's off-by-one is not read as an empty state.
    pub fn state(&self, j: usize) -> Option<&[f64]> {
        (j <= self.steps()).then(|| row(&self.states, self.nx, j))?
    }

    /// Control applied at step `j` (`0..steps()`); `None` out of range.
    pub fn control(&self, j: usize) -> Option<&[f64]> {
        (j < self.steps()).then(|| row(&self.controls, self.nu, j))?
    }

    /// The plant's signals at step `j` (in [`Plant::signal_names`](crate::Plant::signal_names)
    /// order); `None` out of range.
    pub fn signals(&self, j: usize) -> Option<&[f64]> {
        (j < self.steps()).then(|| row(&self.signals, self.ns, j))?
    }

    /// One named signal over all steps, or `None` if the plant has no such signal.
    pub fn signal(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.signal_names.iter().position(|n| n == name)?;
        Some(self.signals.chunks(self.ns).map(|s| s[k]).collect())
    }

    /// One state component over all `steps() + 1` states, by axis name.
    pub fn state_series(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.state_names.iter().position(|n| n == name)?;
        Some(self.states.chunks(self.nx).map(|s| s[k]).collect())
    }

    /// One control component over all steps, by axis name.
    pub fn control_series(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.control_names.iter().position(|n| n == name)?;
        Some(self.controls.chunks(self.nu).map(|s| s[k]).collect())
    }

    /// State axis names.
    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }

    /// Control axis names.
    pub fn control_names(&self) -> &[String] {
        &self.control_names
    }

    /// The plant's signal names.
    pub fn signal_names(&self) -> &[String] {
        &self.signal_names
    }

    /// Realised stage costs (the plant's), one per step.
    pub fn stage_costs(&self) -> &[f64] {
        &self.stage_costs
    }

    /// The terminal schedule's cost at the final state for a horizon ending at the end of the run
    /// ([`TerminalSchedule`](crate::TerminalSchedule)); zero for a run that did not complete.
    pub fn terminal_cost(&self) -> f64 {
        self.terminal_cost
    }

    /// Sum of the stage costs (summed in step order) plus the terminal cost: the closed-loop
    /// cost.
    pub fn total_cost(&self) -> f64 {
        self.stage_costs.iter().sum::<f64>() + self.terminal_cost
    }

    /// How each step's control was obtained.
    pub fn step_statuses(&self) -> &[StepStatus] {
        &self.statuses
    }

    /// The horizon (stages) solved at each step: `min(m_p, steps left)`, 1 for a fallback, 0 for
    /// a step that read a stored plan.
    pub fn horizons(&self) -> &[usize] {
        &self.horizons
    }

    /// Steps that used the fallback.
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }

    /// `(state, control)` evaluations of all backward passes (horizon and fallback solves):
    /// [`SolveReport::evaluations`](lifedrive_dp::SolveReport::evaluations) summed. Each forward
    /// step adds at most one evaluation per control on top.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// The controller's computing time at every step, in seconds (plant excluded).
    pub fn step_times_s(&self) -> &[f64] {
        &self.step_times_s
    }

    /// Statistics of the computing time over the steps that solved.
    pub fn timing(&self) -> &TimingStats {
        &self.timing
    }

    /// The step duration the run was simulated with, in seconds.
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// Simulated time, `steps() * step_s`, in seconds.
    pub fn simulated_s(&self) -> f64 {
        self.steps() as f64 * self.step_s
    }

    /// Computing time over simulated time: below 1 the controller is faster than real time.
    /// NaN for a run of no steps.
    pub fn real_time_factor(&self) -> f64 {
        let sim = self.simulated_s();
        if sim > 0.0 {
            self.timing.total_s / sim
        } else {
            f64::NAN
        }
    }

    /// Empties the buffers (keeping their capacity) and reserves room for `steps` steps.
    pub(crate) fn reset(
        &mut self,
        dims: (usize, usize, usize),
        steps: usize,
        step_s: f64,
        names: (&[lifedrive_dp::Axis], &[lifedrive_dp::Axis], &[&str]),
    ) {
        let (nx, nu, ns) = dims;
        self.status = RunStatus::Completed;
        self.nx = nx;
        self.nu = nu;
        self.ns = ns;
        self.states.clear();
        self.controls.clear();
        self.stage_costs.clear();
        self.signals.clear();
        self.statuses.clear();
        self.horizons.clear();
        self.step_times_s.clear();
        self.solve_times_s.clear();
        self.states.reserve((steps + 1) * nx);
        self.controls.reserve(steps * nu);
        self.stage_costs.reserve(steps);
        self.signals.reserve(steps * ns);
        self.statuses.reserve(steps);
        self.horizons.reserve(steps);
        self.step_times_s.reserve(steps);
        self.solve_times_s.reserve(steps);
        self.terminal_cost = 0.0;
        self.evaluations = 0;
        self.fallbacks = 0;
        self.step_s = step_s;
        self.timing = TimingStats::default();
        sync_names(&mut self.state_names, names.0.iter().map(|a| a.name()));
        sync_names(&mut self.control_names, names.1.iter().map(|a| a.name()));
        sync_names(&mut self.signal_names, names.2.iter().copied());
    }

    /// Computes the timing statistics (sorts the solve times in place: done once, after the run).
    pub(crate) fn finish_timing(&mut self) {
        let total_s = self.step_times_s.iter().sum();
        let t = &mut self.solve_times_s;
        t.sort_unstable_by(f64::total_cmp);
        let n = t.len();
        self.timing = if n == 0 {
            TimingStats {
                total_s,
                ..TimingStats::default()
            }
        } else {
            let median_s = if n % 2 == 1 {
                t[n / 2]
            } else {
                0.5 * (t[n / 2 - 1] + t[n / 2])
            };
            // Nearest rank: the smallest value with at least 99 % of the solves at or below it.
            let rank = (99 * n).div_ceil(100).max(1);
            TimingStats {
                solves: n,
                total_s,
                mean_s: t.iter().sum::<f64>() / n as f64,
                median_s,
                p99_s: t[rank - 1],
                max_s: t[n - 1],
            }
        };
    }
}

/// Replaces `dst` by `src` only if they differ (a reused result allocates nothing).
fn sync_names<'s>(dst: &mut Vec<String>, src: impl Iterator<Item = &'s str> + Clone) {
    if !dst.iter().map(String::as_str).eq(src.clone()) {
        dst.clear();
        dst.extend(src.map(str::to_owned));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_times(times: &[f64]) -> ClosedLoop {
        let mut c = ClosedLoop {
            step_times_s: times.to_vec(),
            solve_times_s: times.to_vec(),
            ..ClosedLoop::default()
        };
        c.finish_timing();
        c
    }

    #[test]
    fn timing_statistics() {
        let c = with_times(&[3.0, 1.0, 2.0, 4.0]);
        let t = c.timing();
        assert_eq!(t.solves, 4);
        assert_eq!(t.total_s, 10.0);
        assert_eq!(t.mean_s, 2.5);
        assert_eq!(t.median_s, 2.5);
        assert_eq!(t.p99_s, 4.0);
        assert_eq!(t.max_s, 4.0);
        let times: Vec<f64> = (1..=200).map(f64::from).collect();
        let t = *with_times(&times).timing();
        assert_eq!(t.median_s, 100.5);
        assert_eq!(t.p99_s, 198.0);
        assert_eq!(t.max_s, 200.0);
        let t = *with_times(&[5.0]).timing();
        assert_eq!((t.median_s, t.p99_s, t.max_s), (5.0, 5.0, 5.0));
        let empty = with_times(&[]);
        assert_eq!(empty.timing().solves, 0);
        assert!(empty.real_time_factor().is_nan());
    }
}
