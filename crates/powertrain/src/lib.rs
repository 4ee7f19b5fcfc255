#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]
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

pub mod battery;
pub mod cycle;
mod error;
pub mod grid;
mod infeasible;
pub mod machine;
pub mod plausible;
pub mod speed4e;
pub mod synth;
pub mod transmission;
pub mod vehicle;

pub use battery::{Battery, BatteryDraw, InternalResistance};
pub use cycle::{CycleStep, DriveCycle};
pub use error::Error;
pub use grid::{Curve1d, CurveView, Map2d, OutOfGrid};
pub use infeasible::Infeasible;
pub use lifedrive_load::{LoadOptions, Plausibility, PlausibleRange};
pub use machine::{ElectricMachine, ElectricMachineSpec, MachineEfficiency, MachineKind};
pub use speed4e::{
    Em1Place, Em1Side, Em2Draw, Em2Range, Em2Screen, MachinePoint, OperatingPoint, Speed4e,
    Speed4eAtSpeed, St2Gear,
};
pub use transmission::{Gear, Transmission};
pub use vehicle::{RoadLoad, RollingResistance, Vehicle, WheelRequest};
