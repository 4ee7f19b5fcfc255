//! The boundary-line method (Sundström, Ambühl & Guzzella 2010; DPM's `Line`): the lines of one
//! continuous state, their computation stage by stage, and the next-stage evaluator that
//! interpolates towards them.

use crate::grid::{AxisLoc, Cell};
use crate::solver::{BLOCK, Controls, Next, NextValue};
use crate::{ControlBlock, LineMethod, Model};

/// One side of the boundary line at one stage.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub struct LinePoint {
    /// The line's state: the lowest (lower line) or highest (upper line) state from which the
    /// target's bound can still be reached; the grid's bound where the side is inactive.
    pub state: f64,
    /// The cost of following the line from here to the target's bound (the terminal cost at
    /// the bound included); the cap (`+inf` or `MyInf`) where it is not known.
    pub cost: f64,
    /// The control (linear index on the stage's control grid) that follows the line to the
    /// next stage's line; `None` at the final stage and where the side is inactive.
    pub control: Option<usize>,
    /// Whether the line lies inside the stage's grid. An inactive side leaves the grid's own
    /// bound in force (the target's bound on that side is free, or reachable from the whole
    /// grid at this stage).
    pub active: bool,
}

impl LinePoint {
    fn inactive(bound: f64, cap: f64) -> Self {
        Self {
            state: bound,
            cost: cap,
            control: None,
            active: false,
        }
    }
}

/// Both lines of one stage and the grid nodes next to them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct LineStage {
    pub(crate) lower: LinePoint,
    pub(crate) upper: LinePoint,
    /// The first and last grid node between the lines (index, coordinate); `None` if no node
    /// lies between them.
    pub(crate) lo_node: Option<(usize, f64)>,
    pub(crate) hi_node: Option<(usize, f64)>,
    /// How far (state units) a state may lie outside a line and still count as on it.
    pub(crate) tol: f64,
    /// States strictly between these two take the ordinary interpolation (the common case,
    /// decided by two compares): set by [`LineStage::set_nodes`]; an empty interval before.
    pub(crate) inner: (f64, f64),
}

impl LineStage {
    /// Finds the grid nodes between the lines on a one-axis stage grid.
    pub(crate) fn set_nodes(&mut self, loc: &AxisLoc, coords: &[f64]) {
        let pts = &coords[loc.off..loc.off + loc.n];
        // Nodes within the tolerance outside a line (the widened ends of a moving grid) are
        // left out: between the line and the first node on or inside it, the line's cost rules.
        let lo = if self.lower.active {
            pts.partition_point(|&p| p < self.lower.state)
        } else {
            0
        };
        let hi = if self.upper.active {
            pts.partition_point(|&p| p <= self.upper.state)
        } else {
            pts.len()
        };
        if lo < hi {
            self.lo_node = Some((lo, pts[lo]));
            self.hi_node = Some((hi - 1, pts[hi - 1]));
            // Strictly above the lower line and its first node inside, strictly below the
            // upper line and its last node inside: [`LineStage::corners`] is `None` there.
            self.inner = (
                if self.lower.active {
                    self.lower.state.max(pts[lo])
                } else {
                    f64::NEG_INFINITY
                },
                if self.upper.active {
                    self.upper.state.min(pts[hi - 1])
                } else {
                    f64::INFINITY
                },
            );
        } else {
            self.lo_node = None;
            self.hi_node = None;
            self.inner = (0.0, 0.0);
        }
    }

    /// Where a state of this stage lies relative to the lines: the corners (weight, line or
    /// node) that interpolate towards a line, or `None` if the state lies between the first and
    /// last node inside (ordinary interpolation). States outside the lines take the line alone.
    pub(crate) fn corners(&self, x: f64) -> Option<[(f64, Corner); 2]> {
        let (lo, hi) = (&self.lower, &self.upper);
        if lo.active && x <= lo.state {
            return Some([(1.0, Corner::Lower), (0.0, Corner::Lower)]);
        }
        if hi.active && x >= hi.state {
            return Some([(1.0, Corner::Upper), (0.0, Corner::Upper)]);
        }
        match (self.lo_node, self.hi_node) {
            (Some((i, xi)), _) if lo.active && x < xi => {
                let w = weight(lo.state, xi, x);
                Some([(1.0 - w, Corner::Lower), (w, Corner::Node(i))])
            }
            (_, Some((i, xi))) if hi.active && x > xi => {
                let w = weight(hi.state, xi, x);
                Some([(1.0 - w, Corner::Upper), (w, Corner::Node(i))])
            }
            (None, _) | (_, None) => {
                // No node between the lines: straight from one line to the other.
                let w = weight(lo.state, hi.state, x);
                Some([(1.0 - w, Corner::Lower), (w, Corner::Upper)])
            }
            _ => None,
        }
    }
}

impl LineStage {
    /// The cost-to-go at state `x` of this stage under the lines, with `v` the stage's table:
    /// `Err(())` beyond a line (infeasible), `Ok(Some(value))` towards a line, `Ok(None)` where
    /// the ordinary interpolation between nodes inside applies.
    #[inline(always)]
    pub(crate) fn value(&self, v: &[f64], x: f64) -> Result<Option<f64>, ()> {
        if x > self.inner.0 && x < self.inner.1 {
            return Ok(None);
        }
        self.value_near_lines(v, x)
    }

    /// [`LineStage::value`] outside its inner interval (and for NaN).
    #[inline(never)]
    fn value_near_lines(&self, v: &[f64], x: f64) -> Result<Option<f64>, ()> {
        if (self.lower.active && x < self.lower.state - self.tol)
            || (self.upper.active && x > self.upper.state + self.tol)
        {
            return Err(());
        }
        Ok(self.corners(x).map(|corners| {
            // A zero weight never touches its corner (no 0 · inf).
            let mut acc = 0.0;
            for (w, c) in corners {
                if w > 0.0 {
                    acc += w * match c {
                        Corner::Lower => self.lower.cost,
                        Corner::Upper => self.upper.cost,
                        Corner::Node(i) => v[i],
                    };
                }
            }
            acc
        }))
    }
}

/// One end of an interpolation towards a line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Corner {
    Lower,
    Upper,
    Node(usize),
}

/// The weight of the far end `to` for `x` between `from` and `to` (1 if they coincide).
#[inline]
fn weight(from: f64, to: f64, x: f64) -> f64 {
    let span = to - from;
    if span.abs() > 0.0 {
        ((x - from) / span).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// The lines of every stage of a solve.
#[derive(Debug, Clone, Default)]
pub(crate) struct Lines {
    pub(crate) stages: Vec<LineStage>,
    /// Fixed-point iterations stopped by the cap above the tolerance in the last solve.
    pub(crate) unconverged: u64,
}

/// What the line computation of one stage needs.
pub(crate) struct LineEnv<'a, M: Model> {
    pub(crate) model: &'a M,
    pub(crate) stage: usize,
    pub(crate) input: &'a M::Input,
    pub(crate) controls: &'a Controls<M::StageData>,
    pub(crate) nu: usize,
    pub(crate) method: LineMethod,
    pub(crate) cap: f64,
    /// The model's grid bounds of the stage.
    pub(crate) glo: f64,
    pub(crate) ghi: f64,
}

impl<M: Model> LineEnv<'_, M> {
    /// The stage's point of one line, from the next stage's (`lower`: the lower line).
    pub(crate) fn point(&self, next: &LinePoint, lower: bool, unconverged: &mut u64) -> LinePoint {
        let bound = if lower { self.glo } else { self.ghi };
        if !next.active {
            return LinePoint::inactive(bound, self.cap);
        }
        let found = match self.method {
            LineMethod::InvertedModel {
                tolerance,
                max_iterations,
            } => self.inverted(next.state, lower, tolerance, max_iterations, unconverged),
            LineMethod::Reachability {
                tolerance,
                max_iterations,
            } => self.bisection(next.state, lower, tolerance, max_iterations),
        };
        let Some((x, ci, g)) = found else {
            // Nothing follows the line from here: leave this side to the grid.
            return LinePoint::inactive(bound, self.cap);
        };
        let inside = if lower { x > self.glo } else { x < self.ghi };
        if !inside {
            return LinePoint::inactive(bound, self.cap);
        }
        LinePoint {
            state: x.clamp(self.glo, self.ghi),
            cost: (g + next.cost).min(self.cap),
            control: Some(ci),
            active: true,
        }
    }

    /// One model step at state `x` with control `ci`: the next state and the cost, if feasible.
    #[inline]
    fn step(&self, x: f64, ci: usize) -> Option<(f64, f64)> {
        let u = &self.controls.u[ci * self.nu..(ci + 1) * self.nu];
        let mut xn = [f64::NAN];
        let g = self.model.step(
            self.stage,
            &[x],
            u,
            self.input,
            &self.controls.data[ci],
            &mut xn,
        )?;
        (g.is_finite() && xn[0].is_finite()).then_some((xn[0], g))
    }

    /// DPM's inversion: per control, `x <- x + (target - f(x, u))`; the lowest (highest)
    /// solution over the controls, first control on ties.
    fn inverted(
        &self,
        target: f64,
        lower: bool,
        tol: f64,
        max_iterations: usize,
        unconverged: &mut u64,
    ) -> Option<(f64, usize, f64)> {
        let mut best: Option<(f64, usize, f64)> = None;
        for &c in &self.controls.feasible {
            let ci = c as usize;
            let mut x = target;
            let mut found = None;
            for it in 0..=max_iterations {
                let Some((xn, g)) = self.step(x, ci) else {
                    break;
                };
                let r = target - xn;
                if r.abs() <= tol || it == max_iterations {
                    if r.abs() > tol {
                        *unconverged += 1;
                    }
                    found = Some((x, g));
                    break;
                }
                x += r;
            }
            let Some((x, g)) = found else {
                continue;
            };
            let better = best.is_none_or(|(bx, _, _)| if lower { x < bx } else { x > bx });
            if better {
                best = Some((x, ci, g));
            }
        }
        best
    }

    /// The control that moves the state furthest towards the line's side (largest next state
    /// for the lower line, smallest for the upper), with its next state and cost.
    fn extreme(&self, x: f64, lower: bool) -> Option<(f64, usize, f64)> {
        let mut best: Option<(f64, usize, f64)> = None;
        let mut take = |xn: f64, ci: usize, g: f64| {
            let better = best.is_none_or(|(bn, _, _)| if lower { xn > bn } else { xn < bn });
            if better {
                best = Some((xn, ci, g));
            }
        };
        if M::STEP_BLOCKS {
            // The model's blocks share its state-only terms between the controls (the same
            // bits as `step`, by the contract of `step_block`); the reachability lines call
            // this some 30 times per line and stage.
            let (mut xs, mut costs) = ([f64::NAN; BLOCK], [f64::INFINITY; BLOCK]);
            for controls in self.controls.feasible.chunks(BLOCK) {
                let n = controls.len();
                let (Some(xs), Some(costs)) = (xs.get_mut(..n), costs.get_mut(..n)) else {
                    break;
                };
                let block = ControlBlock::of_stage(
                    controls,
                    &self.controls.u,
                    self.nu,
                    &self.controls.data,
                );
                self.model
                    .step_block(self.stage, &[x], self.input, &block, xs, costs);
                for ((&c, &xn), &g) in controls.iter().zip(xs.iter()).zip(costs.iter()) {
                    // As `step`: a feasible control has a finite cost and next state.
                    if g.is_finite() && xn.is_finite() {
                        take(xn, c as usize, g);
                    }
                }
            }
        } else {
            for &c in &self.controls.feasible {
                let ci = c as usize;
                if let Some((xn, g)) = self.step(x, ci) {
                    take(xn, ci, g);
                }
            }
        }
        best
    }

    /// Reachability by bisection: the lowest (highest) state of the grid range from which some
    /// control reaches the next line (within `tol`).
    fn bisection(
        &self,
        target: f64,
        lower: bool,
        tol: f64,
        max_iterations: usize,
    ) -> Option<(f64, usize, f64)> {
        let reaches = |x: f64| {
            self.extreme(x, lower).is_some_and(|(xn, _, _)| {
                if lower {
                    xn >= target - tol
                } else {
                    xn <= target + tol
                }
            })
        };
        // `inner` reaches, `outer` does not; the line lies between them.
        let (mut inner, mut outer) = if lower {
            (self.ghi, self.glo)
        } else {
            (self.glo, self.ghi)
        };
        if reaches(outer) {
            // Reachable from the whole range: the grid's bound is the line.
            return self.extreme(outer, lower).map(|(_, ci, g)| (outer, ci, g));
        }
        if !reaches(inner) {
            return None;
        }
        for _ in 0..max_iterations {
            if (inner - outer).abs() <= tol {
                break;
            }
            let mid = 0.5 * (inner + outer);
            if reaches(mid) {
                inner = mid;
            } else {
                outer = mid;
            }
        }
        self.extreme(inner, lower).map(|(_, ci, g)| (inner, ci, g))
    }
}

/// The next stage's cost-to-go under the boundary-line method: infeasible outside the lines,
/// interpolated towards a line's cost between the line and the first grid node inside, and the
/// ordinary interpolation in between.
pub(crate) struct BoundaryNext<'a, N> {
    pub(crate) inner: N,
    pub(crate) v: &'a [f64],
    pub(crate) line: &'a LineStage,
}

impl<N: NextValue> NextValue for BoundaryNext<'_, N> {
    #[inline(always)]
    fn block_pass<const LS: bool>(&self, dpm: bool) -> bool {
        self.inner.block_pass::<LS>(dpm)
    }

    #[inline(always)]
    fn eval_raw<const LS: bool>(&self, xn: &[f64], cell: &mut Cell) -> Next {
        match self.line.value(self.v, xn[0]) {
            Err(()) => Next::Outside,
            Ok(Some(v)) => Next::Value(v, 0.0),
            Ok(None) => self.inner.eval_raw::<LS>(xn, cell),
        }
    }

    #[inline(always)]
    fn eval<const LS: bool>(&self, xn: &[f64], cell: &mut Cell) -> Next {
        match self.line.value(self.v, xn[0]) {
            Err(()) => Next::Outside,
            Ok(Some(v)) => Next::Value(v, 0.0),
            Ok(None) => self.inner.eval::<LS>(xn, cell),
        }
    }

    #[inline(always)]
    fn settles(&self, v: f64, l: f64) -> bool {
        self.inner.settles(v, l)
    }

    #[inline(always)]
    fn settle<const LS: bool>(&self, raw: Next, xn: &[f64], cell: &mut Cell) -> Next {
        // Only the inner interpolation has a fallback; a line's own value is final.
        match raw {
            Next::Value(v, l)
                if (v == f64::INFINITY || l == f64::INFINITY)
                    && matches!(self.line.value(self.v, xn[0]), Ok(None)) =>
            {
                self.inner.settle::<LS>(raw, xn, cell)
            }
            raw => raw,
        }
    }

    fn eval_clamped(&self, xn: &mut [f64], cell: &mut Cell) -> Option<(f64, f64)> {
        self.inner.eval_clamped(xn, cell)
    }
}
