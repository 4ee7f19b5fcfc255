//! Every final-constraint method DPM's HEV example is solved with, in one list: the `dpm_hev`
//! example prints them all, the `dpm_hev` benchmark times those marked `benched`, and the
//! `profile` example runs one by its key (`profile hev KEY`) and hashes them all (`digest`).

use lifedrive_dp::{
    BoundaryLine, FinalConstraint, ForwardMode, InfiniteCorners, LineGrid, LineMethod, Settings,
};

use crate::model::target;

/// One way to solve the example: the final constraint, the engine's settings and the forward
/// pass that simulates the result.
#[derive(Debug, Clone)]
pub(crate) struct Method {
    /// Short name: the benchmark's id and `profile hev KEY`.
    pub(crate) key: &'static str,
    /// What the example prints.
    pub(crate) label: &'static str,
    /// The final constraint.
    pub(crate) constraint: FinalConstraint,
    /// The engine's settings (threads are set by the caller).
    pub(crate) settings: Settings,
    /// The forward pass.
    pub(crate) forward: ForwardMode,
    /// Timed by the benchmark (issue 12's "every method under 10 ms"); a method whose backward
    /// pass is another's, with only the forward pass changed, is not.
    pub(crate) benched: bool,
}

/// The reachability lines of the boundary-line method: DPM's tolerance and iteration cap.
const REACHABILITY: LineMethod = LineMethod::Reachability {
    tolerance: 1e-8,
    max_iterations: 40,
};

/// Every method, in the order the example prints them.
pub(crate) fn methods() -> Vec<Method> {
    let dpm = || Settings::dpm(1000.0);
    let fixed = BoundaryLine {
        grid: LineGrid::Fixed,
        ..BoundaryLine::dpm(target())
    };
    let method = |key, label, constraint, settings, forward, benched| Method {
        key,
        label,
        constraint,
        settings,
        forward,
        benched,
    };
    let (vb, ip) = (ForwardMode::ValueBased, ForwardMode::InterpolatedPolicy);
    vec![
        method(
            "level_set",
            "level set, ours (U^R), value-based",
            FinalConstraint::LevelSet(target()),
            Settings::default(),
            vb,
            true,
        ),
        method(
            "level_set_renormalised",
            "level set, ours, renormalised corners",
            FinalConstraint::LevelSet(target()),
            Settings {
                infinite_corners: InfiniteCorners::Renormalise,
                ..Settings::default()
            },
            vb,
            false,
        ),
        method(
            "dpm_level_set",
            "DPM preset, level set (DPM's variant)",
            FinalConstraint::LevelSet(target()),
            dpm(),
            vb,
            true,
        ),
        method(
            "dpm_basic",
            "DPM preset, basic (MyInf 1000), interpolated map",
            FinalConstraint::Hard(target()),
            dpm(),
            ip,
            true,
        ),
        method(
            "dpm_basic_value_based",
            "DPM preset, basic, value-based",
            FinalConstraint::Hard(target()),
            dpm(),
            vb,
            false,
        ),
        method(
            "dpm_boundary_line_moving",
            "DPM preset, boundary line (DPM's: inverted, moving grid)",
            FinalConstraint::BoundaryLine(BoundaryLine::dpm(target())),
            dpm(),
            ip,
            true,
        ),
        method(
            "dpm_boundary_line_fixed",
            "DPM preset, boundary line, fixed grid",
            FinalConstraint::BoundaryLine(fixed.clone()),
            dpm(),
            ip,
            true,
        ),
        method(
            "boundary_line_reachability_moving",
            "boundary line, reachability, moving grid, true inf",
            FinalConstraint::BoundaryLine(BoundaryLine {
                lines: REACHABILITY,
                ..BoundaryLine::dpm(target())
            }),
            Settings::default(),
            vb,
            true,
        ),
        method(
            "boundary_line_fixed",
            "boundary line, inverted, fixed grid, true inf",
            FinalConstraint::BoundaryLine(fixed),
            Settings::default(),
            vb,
            true,
        ),
        method(
            "hard",
            "hard target, true infinity",
            FinalConstraint::Hard(target()),
            Settings::default(),
            vb,
            false,
        ),
    ]
}
