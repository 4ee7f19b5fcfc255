//! Every method the two-tank benchmark is solved with, in one list: the `two_tank` example
//! prints them all and the `profile` example hashes them all (`digest`).

use lifedrive_dp::benchmarks::TwoTanks;
use lifedrive_dp::{
    FinalConstraint, ForwardMode, Infeasibility, InfiniteCorners, NoTerminalCost, Settings,
    TerminalCost,
};

/// One way to solve the benchmark.
#[derive(Debug, Clone)]
pub(crate) struct Case {
    /// Short name (`profile digest` prints it).
    pub(crate) key: &'static str,
    /// What the example prints.
    pub(crate) label: &'static str,
    /// The final constraint.
    pub(crate) constraint: FinalConstraint,
    /// The engine's settings.
    pub(crate) settings: Settings,
    /// With DPM's final cost `gN` (see [`dpm_final_cost`]) instead of none.
    pub(crate) dpm_final_cost: bool,
    /// The forward pass.
    pub(crate) forward: ForwardMode,
}

impl Case {
    /// The terminal cost the case is solved with.
    pub(crate) fn terminal(&self) -> &'static dyn TerminalCost {
        if self.dpm_final_cost {
            &dpm_final_cost
        } else {
            &NoTerminalCost
        }
    }
}

/// DPM's level set carries the final cost `gN = sum_i max(0.5 - x_i, 0)` on the grid.
pub(crate) fn dpm_final_cost(x: &[f64]) -> f64 {
    (0.5 - x[0]).max(0.0) + (0.5 - x[1]).max(0.0)
}

/// Every case, in the order the example prints them.
pub(crate) fn cases() -> Vec<Case> {
    let target = TwoTanks::target;
    let renormalise = || Settings {
        infinite_corners: InfiniteCorners::Renormalise,
        ..Settings::default()
    };
    let case = |key, label, constraint, settings, dpm_final_cost, forward| Case {
        key,
        label,
        constraint,
        settings,
        dpm_final_cost,
        forward,
    };
    let (vb, ip) = (ForwardMode::ValueBased, ForwardMode::InterpolatedPolicy);
    let penalty = || FinalConstraint::Penalty {
        target: target(),
        weights: vec![10.0, 10.0],
    };
    vec![
        case(
            "level_set",
            "level set (ours)",
            FinalConstraint::LevelSet(target()),
            Settings::default(),
            false,
            vb,
        ),
        case(
            "dpm_level_set",
            "DPM preset, level set, gN (DPM: 1.39)",
            FinalConstraint::LevelSet(target()),
            Settings::dpm(2.0),
            true,
            vb,
        ),
        case(
            "dpm_basic",
            "DPM preset, basic, MyInf 2 (DPM: 1.5708)",
            FinalConstraint::Hard(target()),
            Settings::dpm(2.0),
            false,
            ip,
        ),
        case(
            "hard_finite",
            "hard, finite penalty 1e4, value-based",
            FinalConstraint::Hard(target()),
            Settings {
                infeasibility: Infeasibility::Finite { penalty: 1e4 },
                ..Settings::default()
            },
            false,
            vb,
        ),
        case(
            "hard",
            "hard, infinite, strict",
            FinalConstraint::Hard(target()),
            Settings::default(),
            false,
            vb,
        ),
        case(
            "hard_renormalised",
            "hard, infinite, renormalised corners",
            FinalConstraint::Hard(target()),
            renormalise(),
            false,
            vb,
        ),
        case(
            "penalty",
            "linear penalty 10 per unit",
            penalty(),
            Settings::default(),
            false,
            vb,
        ),
        case(
            "penalty_policy_based",
            "linear penalty 10 per unit, policy-based",
            penalty(),
            Settings::default(),
            false,
            ForwardMode::PolicyBased,
        ),
        case(
            "level_set_renormalised",
            "level set, renormalised",
            FinalConstraint::LevelSet(target()),
            renormalise(),
            false,
            vb,
        ),
    ]
}
