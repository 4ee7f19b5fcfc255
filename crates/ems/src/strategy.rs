//! The strategies by name: [`Strategy`] and [`Ems::run`], which dispatches to each strategy's
//! own module.

use crate::EmsError;
use crate::ems::Ems;
use crate::result::EmsResult;
use crate::settings::{AccumulatedSettings, MpcOptions, Weights};
use crate::tables::StageTables;

/// A strategy, for [`Ems::run`].
// A strategy is made once per run and moved a few times: boxing the MPC's options to shrink
// the enum would only make it clumsier to build.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Strategy {
    /// DP over the whole cycle with the stepwise fatigue cost (eqs. 11-16).
    Dp,
    /// DP over the whole cycle with the accumulated damage difference as a state.
    DpAccumulated(AccumulatedSettings),
    /// Receding horizon with DP inside.
    Mpc(MpcOptions),
    /// The instantaneous optimum of the same stage cost (shift cost included).
    Greedy,
    /// EM2 always in neutral.
    Em1Only,
}

impl Ems {
    /// Runs a strategy.
    ///
    /// # Errors
    /// As the strategy's own method.
    pub fn run(
        &self,
        tables: &StageTables,
        weights: &Weights,
        strategy: &Strategy,
    ) -> Result<EmsResult, EmsError> {
        match strategy {
            Strategy::Dp => self.dp(tables, weights),
            Strategy::DpAccumulated(s) => self.dp_accumulated(tables, weights, s),
            Strategy::Mpc(o) => self.mpc(tables, weights, o),
            Strategy::Greedy => self.greedy(tables, weights),
            Strategy::Em1Only => self.em1_only(tables, weights),
        }
    }
}
