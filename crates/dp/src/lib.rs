#![doc = include_str!("../README.md")]
// `deny`, not `forbid`: one call, into the AVX2 kernel (`simd.rs`), is `unsafe` (the CPU's
// feature is tested first); see docs/ARCHITECTURE.md.
#![deny(unsafe_code)]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::todo,
        clippy::unimplemented,
        clippy::dbg_macro
    )
)]

mod axis;
pub mod benchmarks;
mod error;
mod grid;
mod line;
mod model;
mod policy;
mod problem;
mod simd;
mod solution;
mod solver;

pub use axis::{Axis, AxisKind};
pub use error::DpError;
pub use line::LinePoint;
pub use model::{
    ControlBlock, Model, NoObserver, NoTerminalCost, Observer, Progress, TerminalCost,
};
pub use problem::{
    BoundaryLine, FinalConstraint, Infeasibility, InfiniteCorners, LevelSetVariant, LineGrid,
    LineMethod, MemoryEstimate, Problem, Settings, Storage, TargetBox, TerminalEval,
};
pub use solution::{FirstStep, ForwardMode, Solution, Status, Trajectory, ValueTable};
pub use solver::{SolveReport, Solver};
