//! The two DP models over the stage tables: the paper's stepwise fatigue cost and the
//! accumulated damage difference as a continuous state.

use lifedrive_dp::{Axis, Model, Problem, Settings, Storage};

use crate::EmsError;
use crate::settings::ShiftCost;
use crate::tables::{ControlLayout, Stage};

/// What [`Model::prepare`] keeps of one (stage, control).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Prepared {
    /// State-independent stage cost, J.
    cost: f64,
    /// ST2 position index of the control.
    gear: usize,
    /// `gear` as the state axis' value (converted once per stage, not per state).
    gear_x: f64,
    /// EM2's kinetic energy in that position, J.
    kinetic_j: f64,
    /// Change of the continuous state (accumulated model only).
    ds: f64,
}

/// The control index encoded in `u[0]` (a categorical axis of exact integers).
#[inline(always)]
fn control_index(u: &[f64]) -> usize {
    // The axis holds 0.0, 1.0, ...: the cast is exact.
    u.first().map_or(usize::MAX, |&v| v as usize)
}

/// The ST2 position index of a gear-axis value: `(x as usize).min(2)` for every `x` (NaN and
/// negatives give 0), by two compares instead of a saturating float-to-integer conversion.
#[inline(always)]
fn position_index(x: f64) -> usize {
    if x >= 2.0 {
        2
    } else if x >= 1.0 {
        1
    } else {
        0
    }
}

/// State axis 0: the engaged ST2 position.
pub(crate) fn gear_axis() -> Result<Axis, EmsError> {
    Ok(Axis::categorical("gear", vec![0.0, 1.0, 2.0])?)
}

/// The control axis: one categorical value per control of the layout.
pub(crate) fn control_axis(layout: ControlLayout) -> Result<Axis, EmsError> {
    Ok(Axis::categorical(
        "control",
        (0..layout.count()).map(|c| c as f64).collect(),
    )?)
}

/// DP settings: the given storage and threads (`EmsSettings::threads`; results do not depend
/// on them).
pub(crate) fn dp_settings(storage: Storage, threads: Option<usize>) -> Settings {
    Settings {
        threads,
        storage,
        ..Settings::default()
    }
}

/// The problem of the stepwise model: state = gear, control = table index.
pub(crate) fn stepwise_problem(
    layout: ControlLayout,
    storage: Storage,
    threads: Option<usize>,
) -> Result<Problem, EmsError> {
    Ok(
        Problem::new(vec![gear_axis()?], vec![control_axis(layout)?])?
            .with_settings(dp_settings(storage, threads))?,
    )
}

/// Eq. (11) with eq. (14) per step (the entries' `fatigue_sq`, under the settings' flank
/// accounting and `beta` scaling), plus the shift cost: state = engaged ST2 position.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stepwise {
    pub(crate) beta: f64,
    pub(crate) shift: ShiftCost,
    pub(crate) layout: ControlLayout,
}

impl Model for Stepwise {
    type Input = Stage;
    type StageData = Prepared;

    #[inline]
    fn prepare(&self, _stage: usize, u: &[f64], w: &Stage, d: &mut Prepared) -> bool {
        let c = control_index(u);
        let Some(e) = w.entries.get(c) else {
            return false;
        };
        if !e.pareto {
            return false;
        }
        let gear = self.layout.gear_index(c);
        *d = Prepared {
            cost: e.energy_j + self.beta * e.fatigue_sq,
            gear,
            gear_x: gear as f64,
            kinetic_j: w.em2_kinetic_j[gear],
            ds: 0.0,
        };
        true
    }

    /// The stage's Pareto controls, the only ones `prepare` accepts (the control index is the
    /// categorical axis' position).
    #[inline]
    fn candidate_controls<'a>(&self, _stage: usize, w: &'a Stage) -> Option<&'a [u32]> {
        let front = w.pareto_controls();
        debug_assert!(front.is_none_or(|f| {
            f.iter()
                .copied()
                .eq((0..w.entries.len() as u32).filter(|&c| w.entries[c as usize].pareto))
        }));
        front
    }

    #[inline]
    fn step(
        &self,
        _stage: usize,
        x: &[f64],
        _u: &[f64],
        w: &Stage,
        d: &Prepared,
        x_next: &mut [f64],
    ) -> Option<f64> {
        // The gear axis holds 0.0, 1.0, 2.0 exactly.
        let old = position_index(x[0]);
        x_next[0] = d.gear_x;
        Some(
            d.cost
                + self
                    .shift
                    .cost_j(old == d.gear, w.em2_kinetic_j[old], d.kinetic_j),
        )
    }
}

/// The accumulated formulation: state = (gear, `s = Delta / scale`), stage cost = battery
/// energy plus shift cost, terminal cost `beta (scale s)^2`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Accumulated {
    pub(crate) shift: ShiftCost,
    pub(crate) layout: ControlLayout,
    pub(crate) inverse_scale: f64,
    pub(crate) measure: crate::DamageMeasure,
}

impl Model for Accumulated {
    type Input = Stage;
    type StageData = Prepared;

    #[inline]
    fn prepare(&self, _stage: usize, u: &[f64], w: &Stage, d: &mut Prepared) -> bool {
        let c = control_index(u);
        let Some(e) = w.entries.get(c) else {
            return false;
        };
        if !e.is_feasible() {
            return false;
        }
        let gear = self.layout.gear_index(c);
        *d = Prepared {
            cost: e.energy_j,
            gear,
            gear_x: gear as f64,
            kinetic_j: w.em2_kinetic_j[gear],
            ds: e.difference(self.measure) * self.inverse_scale,
        };
        true
    }

    #[inline]
    fn step(
        &self,
        _stage: usize,
        x: &[f64],
        _u: &[f64],
        w: &Stage,
        d: &Prepared,
        x_next: &mut [f64],
    ) -> Option<f64> {
        let old = position_index(x[0]);
        x_next[0] = d.gear_x;
        x_next[1] = x[1] + d.ds;
        Some(
            d.cost
                + self
                    .shift
                    .cost_j(old == d.gear, w.em2_kinetic_j[old], d.kinetic_j),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::position_index;

    #[test]
    fn position_index_is_the_saturating_cast() {
        for x in [
            f64::NAN,
            f64::NEG_INFINITY,
            -1.0,
            -0.0,
            0.0,
            0.5,
            1.0,
            1.999,
            2.0,
            2.5,
            3.0,
            1e300,
            f64::INFINITY,
        ] {
            assert_eq!(position_index(x), (x as usize).min(2), "x = {x}");
        }
    }
}
