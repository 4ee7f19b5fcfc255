//! A gear part: one member of a mesh with its failure modes, validated from
//! a plain specification (RON), and the recorder of its load history.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::bending::{BendingSpec, BendingStrength, RootFactors};
use crate::contact::{
    ContactFactors, ContactStress, DesignConditions, InfluenceFactors, LoadFactors, LoadSharing,
    PittingStrength, ZBetaConvention,
};
use crate::cycles::{Flank, FlankDamage, LoadCycles};
use lifedrive_load::{LoadOptions, Plausibility, PlausibleRange};

use crate::error::{Error, factor_at_least_one, plausible, positive};
use crate::geometry::{GearPair, MeshGeometry};
use crate::life::fatigue_life;
use crate::material::PairMaterials;
use crate::sn::{CurveOptions, PittingLifeLine, WoehlerCurve};
use crate::spectrum::{ClassValue, FlankSpectrum};
use crate::step::{StepDamage, StressLaw, check_step};

/// Which member of the mesh the part is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Member {
    /// The input member: the pinion of a parallel stage, the sun of a planetary one.
    #[default]
    Pinion,
    /// The mating member of a parallel stage (planets are not supported).
    Wheel,
}

impl Member {
    /// 0 for the pinion, 1 for the wheel.
    pub fn index(self) -> usize {
        match self {
            Self::Pinion => 0,
            Self::Wheel => 1,
        }
    }
}

fn one() -> u32 {
    1
}

/// How the mesh sits in its stage: this fixes load sharing and cycle counting.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Arrangement {
    /// A parallel-axis stage: the pinion drives the wheel.
    Parallel {
        /// Gears the member meshes with (1; 2 for an idler).
        #[serde(default = "one")]
        partners: u32,
    },
    /// A planetary stage with the sun as input, the ring fixed and the
    /// carrier as output. The mesh is sun (pinion) and planet (wheel).
    PlanetarySun {
        /// Number of planets `N_p`.
        planets: u32,
        /// Teeth of the ring `z_r` (coaxiality: `z_r = z_s + 2 z_p`).
        ring_teeth: u32,
        /// Mesh load factor `K_gamma` (>= 1) for unequal load sharing.
        load_sharing_k_gamma: f64,
    },
}

/// The operating point at which speed-dependent constant factors (`K_v` by
/// DIN 3990, `Z_v`) are evaluated: rated conditions, usually.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignPoint {
    /// Speed of the stage's input member in rad/s.
    pub speed_rad_s: f64,
    /// Torque of the stage's input member in N m.
    pub torque_nm: f64,
}

/// The pitting data of a part.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PittingSpec {
    /// Lubricant, velocity, roughness, work-hardening and size factors.
    pub influence: InfluenceFactors,
    /// The ISO 6336-2 life line.
    pub line: PittingLifeLine,
    /// Miner variant and static convention.
    pub curve: CurveOptions,
}

fn default_class_width() -> f64 {
    10.0
}

/// A file without `spectrum_class_value` reads its recorded spectra at the classes' upper
/// limits (conservative), as files did before the field existed.
fn default_class_value() -> ClassValue {
    ClassValue::Upper
}

/// A gear part as written in a RON file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearPartSpec {
    /// Name of the part (names the limiting part of a set).
    pub name: String,
    /// Which member of the mesh the part is.
    #[serde(default)]
    pub member: Member,
    /// The mesh geometry.
    pub mesh: GearPair,
    /// Parallel or planetary.
    pub arrangement: Arrangement,
    /// Materials of pinion and wheel.
    #[serde(default)]
    pub materials: PairMaterials,
    /// `K_A`, `K_v`, `K_Hbeta`, `K_Halpha`.
    #[serde(default)]
    pub load_factors: LoadFactors,
    /// Helix factor convention.
    #[serde(default)]
    pub z_beta: ZBetaConvention,
    /// Design point for speed-dependent factors.
    #[serde(default)]
    pub design_point: Option<DesignPoint>,
    /// Pitting strength and curve.
    #[serde(default)]
    pub pitting: PittingSpec,
    /// Tooth-root bending (a second failure mode), if wanted.
    #[serde(default)]
    pub bending: Option<BendingSpec>,
    /// Class width of the recorded stress spectra in N/mm^2.
    #[serde(default = "default_class_width")]
    pub spectrum_class_width_mpa: f64,
    /// Which stress of its limits stands for a class of the recorded spectra (`Upper` if the
    /// file leaves it out).
    #[serde(default = "default_class_value")]
    pub spectrum_class_value: ClassValue,
}

impl GearPartSpec {
    /// Parses a specification from RON text without validating it; `file` names the source.
    ///
    /// # Errors
    /// [`Error::Parse`] with line and column (naming an unknown or missing field).
    pub fn from_ron_str(text: &str, file: &Path) -> Result<Self, Error> {
        let options = ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
        options.from_str(text).map_err(|e| Error::Parse {
            file: file.to_path_buf(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: lower_first(&e.code.to_string()),
        })
    }

    /// The parameters outside their plausible ranges (docs/fatigue.md, "Plausible ranges"),
    /// each an [`Error::Implausible`] naming the field; empty for a plausible part.
    pub fn implausible(&self) -> Vec<Error> {
        let mut out = Vec::new();
        let o = &mut out;
        let m = &self.mesh;
        plausible(
            o,
            "mesh.normal_module_mm",
            m.normal_module_mm,
            NORMAL_MODULE_MM,
        );
        plausible(o, "mesh.face_width_mm", m.face_width_mm, FACE_WIDTH_MM);
        for (field, teeth) in [
            ("mesh.teeth_pinion", m.teeth_pinion),
            ("mesh.teeth_wheel", m.teeth_wheel),
        ] {
            plausible(o, field, f64::from(teeth), TEETH);
        }
        if let Some(d) = &self.design_point {
            plausible(
                o,
                "design_point.speed_rad_s",
                d.speed_rad_s,
                DESIGN_SPEED_RAD_S,
            );
            plausible(o, "design_point.torque_nm", d.torque_nm, DESIGN_TORQUE_NM);
        }
        for (name, mat) in [
            ("materials.pinion", &self.materials.pinion),
            ("materials.wheel", &self.materials.wheel),
        ] {
            plausible(
                o,
                &format!("{name}.youngs_modulus_mpa"),
                mat.youngs_modulus_mpa,
                YOUNGS_MODULUS_MPA,
            );
            plausible(
                o,
                &format!("{name}.sigma_hlim_mpa"),
                mat.sigma_hlim_mpa,
                SIGMA_HLIM_MPA,
            );
            plausible(
                o,
                &format!("{name}.sigma_flim_mpa"),
                mat.sigma_flim_mpa,
                SIGMA_FLIM_MPA,
            );
        }
        out
    }
}

const fn range(min: f64, max: f64, unit: &'static str) -> PlausibleRange {
    PlausibleRange { min, max, unit }
}

/// Plausible normal module: instrument gears to mill drives.
pub const NORMAL_MODULE_MM: PlausibleRange = range(0.2, 50.0, "mm");
/// Plausible face width: a watch-sized gear to a heavy industrial gear.
pub const FACE_WIDTH_MM: PlausibleRange = range(0.5, 1000.0, "mm");
/// Plausible number of teeth of a member.
pub const TEETH: PlausibleRange = range(5.0, 1000.0, "");
/// Plausible design-point speed of the input member: up to about 100 000 rpm.
pub const DESIGN_SPEED_RAD_S: PlausibleRange = range(0.0, 1.1e4, "rad/s");
/// Plausible design-point torque of the input member, either sign.
pub const DESIGN_TORQUE_NM: PlausibleRange = range(-1e5, 1e5, "N m");
/// Plausible Young's modulus: polymers (POM, PA) to tungsten carbide.
pub const YOUNGS_MODULUS_MPA: PlausibleRange = range(1e3, 7e5, "N/mm^2");
/// Plausible contact endurance limit `sigma_Hlim` (ISO 6336-5: plastics to nitrided and
/// case-hardened steels at ME).
pub const SIGMA_HLIM_MPA: PlausibleRange = range(20.0, 2000.0, "N/mm^2");
/// Plausible bending endurance limit `sigma_Flim` (ISO 6336-5).
pub const SIGMA_FLIM_MPA: PlausibleRange = range(10.0, 800.0, "N/mm^2");

/// Failure modes of a gear part.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum FailureMode {
    /// Flank pitting (contact stress).
    Pitting,
    /// Tooth-root bending fatigue.
    Bending,
}

/// Tooth-root bending of a part, precomputed.
#[derive(Debug, Clone)]
pub struct RootMode {
    factors: RootFactors,
    strength: BendingStrength,
    coefficient: f64,
    step: StepDamage,
}

impl RootMode {
    /// The root factors (`Y_F`, `Y_S`, `Y_beta`, `K_Fbeta`, ...).
    pub fn factors(&self) -> &RootFactors {
        &self.factors
    }

    /// The bending strength.
    pub fn strength(&self) -> &BendingStrength {
        &self.strength
    }

    /// `c_F` of `sigma_F = c_F |T_1|`.
    pub fn stress_coefficient(&self) -> f64 {
        self.coefficient
    }

    /// The per-step damage of the root.
    pub fn step(&self) -> &StepDamage {
        &self.step
    }

    /// The bending S-N curve.
    pub fn curve(&self) -> &WoehlerCurve {
        self.step.curve()
    }
}

/// A validated gear part with everything precomputed.
#[derive(Debug, Clone)]
pub struct GearPart {
    name: String,
    member: Member,
    spec: GearPartSpec,
    geometry: MeshGeometry,
    contact: ContactFactors,
    stress: ContactStress,
    strength: PittingStrength,
    cycles: LoadCycles,
    pitting: StepDamage,
    bending: Option<RootMode>,
    class_width_mpa: f64,
    /// The file the part was read from, if any (names it in a model's errors).
    source_file: Option<PathBuf>,
}

impl GearPart {
    /// Validates a specification and precomputes the part.
    ///
    /// # Errors
    /// [`Error::InvalidField`], [`Error::Infeasible`] or
    /// [`Error::OutOfValidity`] naming the field (dotted path) at fault.
    pub fn from_spec(spec: &GearPartSpec) -> Result<Self, Error> {
        if spec.name.trim().is_empty() {
            return Err(Error::Infeasible {
                field: "name".to_string(),
                reason: "the part needs a non-empty name".to_string(),
            });
        }
        let geometry = spec.mesh.derive("mesh")?;
        spec.materials.pinion.validate("materials.pinion")?;
        spec.materials.wheel.validate("materials.wheel")?;
        let member = spec.member;
        let (sharing, cycles, rel_speed_factor) = match spec.arrangement {
            Arrangement::Parallel { partners } => {
                if partners == 0 {
                    return Err(Error::InvalidField {
                        field: "arrangement.partners".to_string(),
                        value: 0.0,
                        expected: "at least one mating gear",
                    });
                }
                (
                    LoadSharing::default(),
                    LoadCycles::parallel(
                        member.index(),
                        spec.mesh.teeth_pinion,
                        spec.mesh.teeth_wheel,
                        partners,
                    ),
                    1.0,
                )
            }
            Arrangement::PlanetarySun {
                planets,
                ring_teeth,
                load_sharing_k_gamma,
            } => {
                if member != Member::Pinion {
                    return Err(Error::Infeasible {
                        field: "member".to_string(),
                        reason: "in a planetary stage only the sun (Pinion) is supported as a \
                                 part; a planet's two flanks mesh with sun and ring"
                            .to_string(),
                    });
                }
                if !(1..=32).contains(&planets) {
                    return Err(Error::InvalidField {
                        field: "arrangement.planets".to_string(),
                        value: f64::from(planets),
                        expected: "a number of planets in [1, 32]",
                    });
                }
                let (zs, zp) = (spec.mesh.teeth_pinion, spec.mesh.teeth_wheel);
                if ring_teeth != zs + 2 * zp {
                    return Err(Error::Infeasible {
                        field: "arrangement.ring_teeth".to_string(),
                        reason: format!(
                            "ring_teeth = {ring_teeth} breaks coaxiality z_r = z_s + 2 z_p = {}",
                            zs + 2 * zp
                        ),
                    });
                }
                if (zs + ring_teeth) % planets != 0 {
                    return Err(Error::Infeasible {
                        field: "arrangement.planets".to_string(),
                        reason: format!(
                            "equally spaced planets need (z_s + z_r)/N_p integral: \
                             ({zs} + {ring_teeth})/{planets} is not"
                        ),
                    });
                }
                let k_gamma =
                    factor_at_least_one("arrangement.load_sharing_k_gamma", load_sharing_k_gamma)?;
                (
                    LoadSharing {
                        meshes: planets,
                        k_gamma,
                    },
                    LoadCycles::planetary_sun(planets, zs, ring_teeth),
                    f64::from(ring_teeth) / f64::from(zs + ring_teeth),
                )
            }
        };
        let design = match spec.design_point {
            None => None,
            Some(d) => {
                if !(d.speed_rad_s.is_finite() && d.speed_rad_s >= 0.0) {
                    return Err(Error::InvalidField {
                        field: "design_point.speed_rad_s".to_string(),
                        value: d.speed_rad_s,
                        expected: "a finite speed >= 0",
                    });
                }
                if !d.torque_nm.is_finite() {
                    return Err(Error::InvalidField {
                        field: "design_point.torque_nm".to_string(),
                        value: d.torque_nm,
                        expected: "a finite torque",
                    });
                }
                // Pitch-line velocity of the mesh, relative to the carrier for a sun.
                let v = d.speed_rad_s * rel_speed_factor * 0.5 * geometry.reference_diameter_mm[0]
                    / 1000.0;
                Some(DesignConditions {
                    pitch_line_velocity_m_s: v,
                    torque_nm: d.torque_nm,
                })
            }
        };
        let contact = ContactFactors::new(
            &geometry,
            &spec.materials,
            &spec.load_factors,
            sharing,
            spec.z_beta,
            design,
            "load_factors",
        )?;
        let stress = ContactStress::new(&geometry, &contact);
        let i = member.index();
        let strength = PittingStrength::new(
            &geometry,
            &spec.materials,
            i,
            &spec.pitting.influence,
            design,
            "pitting.influence",
        )?;
        let curve = WoehlerCurve::flank_pitting(&strength, spec.pitting.line, spec.pitting.curve)?;
        let pitting = StepDamage::new(
            &curve,
            StressLaw::Sqrt {
                coefficient: stress.coefficient(i),
            },
            cycles.per_input_radian(),
        )?;
        let bending = match &spec.bending {
            None => None,
            Some(b) => {
                let factors = RootFactors::new(&geometry, &contact, i)?;
                let strength =
                    BendingStrength::new(spec.materials.member(i).sigma_flim_mpa, b, "bending")?;
                let curve = WoehlerCurve::root_bending(&strength, b.line, b.curve)?;
                let coefficient = factors.stress_coefficient(&geometry, &contact);
                let step = StepDamage::new(
                    &curve,
                    StressLaw::Linear { coefficient },
                    cycles.per_input_radian(),
                )?;
                Some(RootMode {
                    factors,
                    strength,
                    coefficient,
                    step,
                })
            }
        };
        let class_width_mpa = positive("spectrum_class_width_mpa", spec.spectrum_class_width_mpa)?;
        Ok(Self {
            name: spec.name.clone(),
            member,
            spec: spec.clone(),
            geometry,
            contact,
            stress,
            strength,
            cycles,
            pitting,
            bending,
            class_width_mpa,
            source_file: None,
        })
    }

    /// Parses and validates a part from RON text; `file` names the source in errors.
    /// Implausible values ([`GearPartSpec::implausible`]) are errors.
    ///
    /// # Errors
    /// [`Error::Parse`] with line and column (naming an unknown or missing
    /// field), [`Error::InFileAt`] with the line and column of the bad or implausible value,
    /// or [`Error::InFile`] for a validation error that names no field of the file.
    pub fn from_ron_str(text: &str, file: &Path) -> Result<Self, Error> {
        Self::from_ron_str_with(text, file, LoadOptions::default()).map(|(p, _)| p)
    }

    /// As [`GearPart::from_ron_str`], with load options; returns the warnings (implausible
    /// values under [`Plausibility::Warn`]).
    ///
    /// # Errors
    /// As [`GearPart::from_ron_str`].
    pub fn from_ron_str_with(
        text: &str,
        file: &Path,
        options: LoadOptions,
    ) -> Result<(Self, Vec<Error>), Error> {
        let spec = GearPartSpec::from_ron_str(text, file)?;
        let mut part = Self::from_spec(&spec).map_err(|e| e.in_text(text, file))?;
        part.source_file = Some(file.to_path_buf());
        let mut warnings = spec
            .implausible()
            .into_iter()
            .map(|e| e.in_text(text, file));
        match options.plausibility {
            Plausibility::Enforce => match warnings.next() {
                Some(first) => Err(first),
                None => Ok((part, Vec::new())),
            },
            Plausibility::Warn => Ok((part, warnings.collect())),
        }
    }

    /// Loads a part from a RON file.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, otherwise as
    /// [`GearPart::from_ron_str`].
    pub fn load_ron(path: impl AsRef<Path>) -> Result<Self, Error> {
        Self::load_ron_with(path, LoadOptions::default()).map(|(p, _)| p)
    }

    /// As [`GearPart::load_ron`], with load options; returns the warnings.
    ///
    /// # Errors
    /// As [`GearPart::load_ron`].
    pub fn load_ron_with(
        path: impl AsRef<Path>,
        options: LoadOptions,
    ) -> Result<(Self, Vec<Error>), Error> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_ron_str_with(&text, path, options)
    }

    /// The same part with another face width (the calibration knob).
    ///
    /// # Errors
    /// As [`GearPart::from_spec`].
    pub fn with_face_width(&self, face_width_mm: f64) -> Result<Self, Error> {
        let mut spec = self.spec.clone();
        spec.mesh.face_width_mm = face_width_mm;
        self.respecified(&spec)
    }

    /// A part from `spec` that keeps this part's source file.
    fn respecified(&self, spec: &GearPartSpec) -> Result<Self, Error> {
        let mut part = Self::from_spec(spec)?;
        part.source_file.clone_from(&self.source_file);
        Ok(part)
    }

    /// The file the part was read from ([`GearPart::load_ron`], or the name given to
    /// [`GearPart::from_ron_str`]); `None` for a part built from a spec in code. Parts derived
    /// from it ([`GearPart::with_face_width`], [`GearPart::with_curve_options`]) keep it.
    pub fn source_file(&self) -> Option<&Path> {
        self.source_file.as_deref()
    }

    /// The part's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Which member of the mesh it is.
    pub fn member(&self) -> Member {
        self.member
    }

    /// The specification it was built from.
    pub fn spec(&self) -> &GearPartSpec {
        &self.spec
    }

    /// The derived mesh geometry.
    pub fn geometry(&self) -> &MeshGeometry {
        &self.geometry
    }

    /// Every factor of the contact stress.
    pub fn contact_factors(&self) -> &ContactFactors {
        &self.contact
    }

    /// Contact stress of both members as a function of the input torque.
    pub fn contact_stress(&self) -> &ContactStress {
        &self.stress
    }

    /// The pitting strength (`sigma_Hlim`, `Z_L`, `Z_v`, `Z_R`, `Z_W`, `Z_X`) of the part.
    pub fn pitting_strength(&self) -> &PittingStrength {
        &self.strength
    }

    /// `sigma_H` of this part in N/mm^2 at input torque `T_1`.
    #[inline]
    pub fn contact_stress_mpa(&self, torque_nm: f64) -> f64 {
        self.pitting.stress_mpa(torque_nm)
    }

    /// `sigma_F` of this part in N/mm^2 at input torque `T_1` (if bending is modelled).
    #[inline]
    pub fn root_stress_mpa(&self, torque_nm: f64) -> Option<f64> {
        self.bending.as_ref().map(|b| b.step.stress_mpa(torque_nm))
    }

    /// The pitting S-N curve.
    pub fn pitting_curve(&self) -> &WoehlerCurve {
        self.pitting.curve()
    }

    /// The per-step pitting damage (the optimiser's hot path).
    pub fn pitting_step(&self) -> &StepDamage {
        &self.pitting
    }

    /// Tooth-root bending, if modelled.
    pub fn bending(&self) -> Option<&RootMode> {
        self.bending.as_ref()
    }

    /// Load cycles per input revolution.
    pub fn load_cycles(&self) -> &LoadCycles {
        &self.cycles
    }

    /// Class width of recorded spectra in N/mm^2.
    pub fn spectrum_class_width_mpa(&self) -> f64 {
        self.class_width_mpa
    }

    /// Which stress of its limits stands for a class of the recorded spectra.
    pub fn spectrum_class_value(&self) -> ClassValue {
        self.spec.spectrum_class_value
    }

    /// Input torque at the pitting knee (stress `S_D`).
    pub fn knee_torque_nm(&self) -> f64 {
        self.pitting.knee_torque_nm()
    }

    /// Input torque at the pitting static limit.
    pub fn static_torque_nm(&self) -> f64 {
        self.pitting.static_torque_nm()
    }

    /// Pitting damage increment of one step on its flank (hot path).
    #[inline]
    pub fn step_damage(&self, torque_nm: f64, speed_rad_s: f64, dt_s: f64) -> FlankDamage {
        self.pitting.flank_increment(torque_nm, speed_rad_s, dt_s)
    }

    /// A recorder of this part's load history.
    pub fn recorder(&self) -> PartRecorder<'_> {
        PartRecorder::new(self)
    }

    /// The same part with the Miner variant and static convention of `options` for both
    /// failure modes (pitting and, if modelled, root bending): a study's convention applied to
    /// the part as specified.
    ///
    /// # Errors
    /// As [`GearPart::from_spec`].
    pub fn with_curve_options(&self, options: CurveOptions) -> Result<Self, Error> {
        let mut spec = self.spec.clone();
        spec.pitting.curve = options;
        if let Some(b) = spec.bending.as_mut() {
            b.curve = options;
        }
        self.respecified(&spec)
    }
}

/// What one failure mode of a part has accumulated.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeRecord {
    /// Damage per flank, by the exact formula.
    pub damage: FlankDamage,
    /// Cycles per stress class per flank.
    pub spectrum: FlankSpectrum,
    /// Cycles above the static limit per flank (overloads; also in `damage`).
    pub overload_cycles: FlankDamage,
    /// Highest stress seen per flank in N/mm^2.
    pub max_stress_mpa: FlankDamage,
}

impl ModeRecord {
    /// `class_width_mpa` was validated with the part.
    fn new(class_width_mpa: f64, class_value: ClassValue) -> Self {
        Self {
            damage: FlankDamage::default(),
            spectrum: FlankSpectrum::with_valid_width(class_width_mpa, class_value),
            overload_cycles: FlankDamage::default(),
            max_stress_mpa: FlankDamage::default(),
        }
    }

    fn add(
        &mut self,
        step: &StepDamage,
        flank: Flank,
        torque_nm: f64,
        cycles: f64,
    ) -> Result<(), Error> {
        let stress = step.stress_mpa(torque_nm);
        // Stress and cycles come from a checked step.
        let d = step.curve().damage_unchecked(stress, cycles);
        self.damage += FlankDamage::on(flank, d);
        if step.curve().is_overload(stress) {
            self.overload_cycles += FlankDamage::on(flank, cycles);
        }
        let max = match flank {
            Flank::Drive => &mut self.max_stress_mpa.drive,
            Flank::Coast => &mut self.max_stress_mpa.coast,
        };
        *max = max.max(stress);
        self.spectrum.add(flank, stress, cycles)
    }

    fn merge(&mut self, other: &Self) -> Result<(), Error> {
        self.spectrum.merge(&other.spectrum)?;
        self.damage += other.damage;
        self.overload_cycles += other.overload_cycles;
        self.max_stress_mpa = FlankDamage {
            drive: self.max_stress_mpa.drive.max(other.max_stress_mpa.drive),
            coast: self.max_stress_mpa.coast.max(other.max_stress_mpa.coast),
        };
        Ok(())
    }
}

/// Damage of a part per failure mode and flank.
#[derive(Debug, Clone, PartialEq)]
pub struct PartDamage {
    /// The part's name.
    pub name: String,
    /// Pitting damage per flank.
    pub pitting: FlankDamage,
    /// Root bending damage per fillet, if modelled.
    pub bending: Option<FlankDamage>,
}

impl PartDamage {
    /// The governing failure mode and flank, and its damage.
    pub fn governing(&self) -> (FailureMode, Flank, f64) {
        let (f, d) = self.pitting.worst();
        let mut out = (FailureMode::Pitting, f, d);
        if let Some(b) = self.bending {
            let (fb, db) = b.worst();
            if db > out.2 {
                out = (FailureMode::Bending, fb, db);
            }
        }
        out
    }

    /// Fatigue life `L / D` of the part with its worst flank and mode, for a
    /// history of length `history_length`.
    ///
    /// # Errors
    /// As [`fatigue_life`].
    pub fn life(&self, history_length: f64) -> Result<f64, Error> {
        fatigue_life(history_length, self.governing().2)
    }
}

/// Records a part's load history step by step: exact damage per flank and
/// mode, stress spectra, overloads.
#[derive(Debug, Clone)]
pub struct PartRecorder<'a> {
    part: &'a GearPart,
    steps: usize,
    duration_s: f64,
    cycles: f64,
    unloaded_cycles: f64,
    pitting: ModeRecord,
    bending: Option<ModeRecord>,
}

impl<'a> PartRecorder<'a> {
    /// An empty recorder for `part`.
    pub fn new(part: &'a GearPart) -> Self {
        let record = || ModeRecord::new(part.class_width_mpa, part.spec.spectrum_class_value);
        Self {
            part,
            steps: 0,
            duration_s: 0.0,
            cycles: 0.0,
            unloaded_cycles: 0.0,
            pitting: record(),
            bending: part.bending.as_ref().map(|_| record()),
        }
    }

    /// Records one step: input torque (positive motoring), input speed, duration.
    ///
    /// # Errors
    /// [`Error::InvalidStep`] naming the step and the field for a non-finite
    /// torque or speed or a negative duration.
    pub fn record(&mut self, torque_nm: f64, speed_rad_s: f64, dt_s: f64) -> Result<(), Error> {
        check_step(self.steps, torque_nm, speed_rad_s, dt_s)?;
        let n = self.part.cycles.cycles(speed_rad_s, dt_s);
        match Flank::of_torque(torque_nm) {
            None => self.unloaded_cycles += n,
            Some(flank) => {
                self.pitting.add(&self.part.pitting, flank, torque_nm, n)?;
                if let (Some(rec), Some(mode)) = (self.bending.as_mut(), self.part.bending.as_ref())
                {
                    rec.add(&mode.step, flank, torque_nm, n)?;
                }
            }
        }
        self.steps += 1;
        self.duration_s += dt_s;
        self.cycles += n;
        Ok(())
    }

    /// Records a whole series of `(torque_nm, speed_rad_s, dt_s)`.
    ///
    /// # Errors
    /// As [`PartRecorder::record`], at the first bad step.
    pub fn record_series<I>(&mut self, steps: I) -> Result<(), Error>
    where
        I: IntoIterator<Item = (f64, f64, f64)>,
    {
        for (t, w, dt) in steps {
            self.record(t, w, dt)?;
        }
        Ok(())
    }

    /// Adds another recorder's history of the same part (as if recorded after this one).
    ///
    /// # Errors
    /// [`Error::Incompatible`] when the recorders belong to different parts.
    pub fn merge(&mut self, other: &PartRecorder<'_>) -> Result<(), Error> {
        if !std::ptr::eq(self.part, other.part) && self.part.name != other.part.name {
            return Err(Error::Incompatible {
                reason: format!(
                    "recorders of different parts `{}` and `{}`",
                    self.part.name, other.part.name
                ),
            });
        }
        self.pitting.merge(&other.pitting)?;
        match (self.bending.as_mut(), other.bending.as_ref()) {
            (Some(a), Some(b)) => a.merge(b)?,
            (None, None) => {}
            _ => {
                return Err(Error::Incompatible {
                    reason: "one recorder models root bending, the other does not".to_string(),
                });
            }
        }
        self.steps += other.steps;
        self.duration_s += other.duration_s;
        self.cycles += other.cycles;
        self.unloaded_cycles += other.unloaded_cycles;
        Ok(())
    }

    /// The part.
    pub fn part(&self) -> &GearPart {
        self.part
    }

    /// Steps recorded.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Total duration in s.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Total load cycles (loaded or not).
    pub fn cycles(&self) -> f64 {
        self.cycles
    }

    /// Cycles at zero torque (no flank loaded).
    pub fn unloaded_cycles(&self) -> f64 {
        self.unloaded_cycles
    }

    /// The pitting record.
    pub fn pitting(&self) -> &ModeRecord {
        &self.pitting
    }

    /// The bending record, if modelled.
    pub fn bending(&self) -> Option<&ModeRecord> {
        self.bending.as_ref()
    }

    /// Damage per mode and flank.
    pub fn damage(&self) -> PartDamage {
        PartDamage {
            name: self.part.name.clone(),
            pitting: self.pitting.damage,
            bending: self.bending.as_ref().map(|b| b.damage),
        }
    }
}

/// The parser's message with a lower-case first letter, as this crate writes its own.
fn lower_first(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_lowercase().chain(c).collect(),
        None => String::new(),
    }
}
