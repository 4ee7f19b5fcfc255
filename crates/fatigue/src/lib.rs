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

pub mod bearing;
pub mod bending;
pub mod contact;
pub mod cycles;
mod error;
pub mod geometry;
pub mod life;
pub mod material;
pub mod part;
pub mod sn;
pub mod spectrum;
pub mod step;

pub use bearing::{Bearing, BearingKind, BearingLoadSpectrum};
pub use bending::{BendingSpec, BendingStrength, RootFactors};
pub use contact::{
    ContactFactors, ContactStress, DynamicFactor, FaceLoadFactor, InfluenceFactors, LoadFactors,
    PittingStrength, TransverseLoadFactor, ZBetaConvention,
};
pub use cycles::{Flank, FlankDamage, LoadCycles};
pub use error::Error;
pub use geometry::{BasicRack, GearPair, MeshGeometry};
pub use life::{ServiceLife, fatigue_life};
pub use material::{Material, PairMaterials};
pub use part::{
    Arrangement, DesignPoint, FailureMode, GearPart, GearPartSpec, Member, PartDamage,
    PartRecorder, PittingSpec,
};
pub use sn::{
    BelowKnee, BendingLifeLine, CurveOptions, LoadClass, LongLife, MinerRule, PittingLifeLine,
    StaticConvention, WoehlerCurve, WoehlerCurveSpec, life_factor_y_nt, life_factor_z_nt,
};
pub use spectrum::{ClassValue, FlankSpectrum, NormalisedClass, StressHistogram};
pub use step::{StepDamage, StressLaw};
