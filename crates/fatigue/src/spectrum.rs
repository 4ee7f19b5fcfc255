//! Load spectra: load cycles per stress class (a revolutions-at-level count,
//! the load duration distribution of ISO 6336-6), per flank.
//!
//! Classes are `[i w, (i + 1) w)` for class width `w` in N/mm^2; which stress of its
//! class stands for a class's cycles ([`ClassValue`]) is chosen when the histogram is made.
//! Spectra are built incrementally, merge, and can be read with stress as a fraction of a
//! reference (the paper's Fig. 6 "normalised stress").

use serde::{Deserialize, Serialize};

use crate::cycles::Flank;
use crate::error::{Error, positive};
use crate::sn::{LoadClass, WoehlerCurve};

/// Which stress stands for a class when its damage is computed: a convention, chosen at
/// construction ([`StressHistogram::new`]); there is no default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ClassValue {
    /// The upper limit (conservative; pyLife's `use_class_right`).
    Upper,
    /// The middle of the class.
    Middle,
    /// The lower limit (a lower bound of the damage).
    Lower,
}

/// A class of a histogram read with its stress as a fraction of a reference stress.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NormalisedClass {
    /// The class's stress over the reference.
    pub stress_ratio: f64,
    /// Load cycles in the class.
    pub cycles: f64,
}

/// Cycles per stress class for one flank.
#[derive(Debug, Clone, PartialEq)]
pub struct StressHistogram {
    class_width_mpa: f64,
    class_value: ClassValue,
    cycles: Vec<f64>,
}

impl StressHistogram {
    /// An empty histogram with classes `class_width_mpa` wide, each class standing for the
    /// stress `class_value` of its limits in [`StressHistogram::classes`] and the damage.
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a non-positive or non-finite width.
    pub fn new(class_width_mpa: f64, class_value: ClassValue) -> Result<Self, Error> {
        Ok(Self {
            class_width_mpa: positive("class_width_mpa", class_width_mpa)?,
            class_value,
            cycles: Vec::new(),
        })
    }

    /// The class width in N/mm^2.
    pub fn class_width_mpa(&self) -> f64 {
        self.class_width_mpa
    }

    /// Which stress of its limits stands for a class.
    pub fn class_value(&self) -> ClassValue {
        self.class_value
    }

    /// The same counts with another stress standing for each class (to bracket a damage
    /// between the classes' lower and upper limits, say).
    pub fn with_class_value(&self, class_value: ClassValue) -> Self {
        Self {
            class_value,
            ..self.clone()
        }
    }

    /// The class index of `stress_mpa`.
    pub fn class_of(&self, stress_mpa: f64) -> usize {
        // Stress is finite and >= 0 here; the cast saturates anyway.
        (stress_mpa / self.class_width_mpa).floor() as usize
    }

    /// Adds `cycles` at `stress_mpa`.
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a negative or non-finite stress or cycle
    /// count, or a stress beyond ten million classes.
    pub fn add(&mut self, stress_mpa: f64, cycles: f64) -> Result<(), Error> {
        if !(stress_mpa.is_finite() && stress_mpa >= 0.0) {
            return Err(Error::InvalidField {
                field: "stress_mpa".to_string(),
                value: stress_mpa,
                expected: "a finite stress >= 0",
            });
        }
        if !(cycles.is_finite() && cycles >= 0.0) {
            return Err(Error::InvalidField {
                field: "cycles".to_string(),
                value: cycles,
                expected: "a finite number of cycles >= 0",
            });
        }
        let i = self.class_of(stress_mpa);
        if i >= 10_000_000 {
            return Err(Error::InvalidField {
                field: "stress_mpa".to_string(),
                value: stress_mpa,
                expected: "a stress below ten million class widths",
            });
        }
        if i >= self.cycles.len() {
            self.cycles.resize(i + 1, 0.0);
        }
        self.cycles[i] += cycles;
        Ok(())
    }

    /// Adds another histogram's cycles class by class.
    ///
    /// # Errors
    /// [`Error::Incompatible`] when the class widths or class values differ.
    pub fn merge(&mut self, other: &Self) -> Result<(), Error> {
        if self.class_value != other.class_value {
            return Err(Error::Incompatible {
                reason: format!(
                    "class values {:?} and {:?} differ",
                    self.class_value, other.class_value
                ),
            });
        }
        if self.class_width_mpa != other.class_width_mpa {
            return Err(Error::Incompatible {
                reason: format!(
                    "class widths {} and {} N/mm^2 differ",
                    self.class_width_mpa, other.class_width_mpa
                ),
            });
        }
        if other.cycles.len() > self.cycles.len() {
            self.cycles.resize(other.cycles.len(), 0.0);
        }
        for (a, b) in self.cycles.iter_mut().zip(&other.cycles) {
            *a += b;
        }
        Ok(())
    }

    /// Cycles per class, class 0 first.
    pub fn cycles(&self) -> &[f64] {
        &self.cycles
    }

    /// Total cycles.
    pub fn total_cycles(&self) -> f64 {
        self.cycles.iter().sum()
    }

    /// The stress standing for class `i` (by the histogram's [`ClassValue`]).
    pub fn class_stress_mpa(&self, i: usize) -> f64 {
        let lo = i as f64 * self.class_width_mpa;
        match self.class_value {
            ClassValue::Upper => lo + self.class_width_mpa,
            ClassValue::Middle => lo + 0.5 * self.class_width_mpa,
            ClassValue::Lower => lo,
        }
    }

    /// The non-empty classes, each at its class value's stress.
    pub fn classes(&self) -> impl Iterator<Item = LoadClass> + '_ {
        self.cycles
            .iter()
            .enumerate()
            .filter(|(_, n)| **n > 0.0)
            .map(move |(i, &n)| LoadClass::new(self.class_stress_mpa(i), n))
    }

    /// The non-empty classes with the stress as a fraction of `reference_mpa`.
    pub fn normalised(&self, reference_mpa: f64) -> impl Iterator<Item = NormalisedClass> + '_ {
        self.classes().map(move |c| NormalisedClass {
            stress_ratio: c.stress_mpa / reference_mpa,
            cycles: c.cycles,
        })
    }

    /// Damage of the histogram on `curve`, each class at its class value's stress.
    pub fn damage(&self, curve: &WoehlerCurve) -> f64 {
        // Stresses and cycles were checked when added.
        self.classes()
            .map(|c| curve.damage_unchecked(c.stress_mpa, c.cycles))
            .sum()
    }

    /// Damage-equivalent stress `(sum n_i S_i^k / sum n_i)^(1/k)` for slope `k`
    /// (0 for an empty histogram).
    pub fn equivalent_stress_mpa(&self, k: f64) -> f64 {
        let (num, den) = self.classes().fold((0.0, 0.0), |(a, b), c| {
            (a + c.cycles * c.stress_mpa.powf(k), b + c.cycles)
        });
        if den > 0.0 {
            (num / den).powf(1.0 / k)
        } else {
            0.0
        }
    }
}

/// The spectra of the drive and the coast flank of one failure mode.
#[derive(Debug, Clone, PartialEq)]
pub struct FlankSpectrum {
    /// Drive flank (positive torque).
    pub drive: StressHistogram,
    /// Coast flank (negative torque).
    pub coast: StressHistogram,
}

impl FlankSpectrum {
    /// Empty spectra with classes `class_width_mpa` wide, each standing for `class_value`.
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a bad width.
    pub fn new(class_width_mpa: f64, class_value: ClassValue) -> Result<Self, Error> {
        Ok(Self {
            drive: StressHistogram::new(class_width_mpa, class_value)?,
            coast: StressHistogram::new(class_width_mpa, class_value)?,
        })
    }

    /// Empty spectra for a width validated elsewhere.
    pub(crate) fn with_valid_width(class_width_mpa: f64, class_value: ClassValue) -> Self {
        let h = StressHistogram {
            class_width_mpa,
            class_value,
            cycles: Vec::new(),
        };
        Self {
            drive: h.clone(),
            coast: h,
        }
    }

    /// The histogram of `flank`.
    pub fn flank(&self, flank: Flank) -> &StressHistogram {
        match flank {
            Flank::Drive => &self.drive,
            Flank::Coast => &self.coast,
        }
    }

    /// Adds `cycles` at `stress_mpa` on `flank`.
    ///
    /// # Errors
    /// As [`StressHistogram::add`].
    pub fn add(&mut self, flank: Flank, stress_mpa: f64, cycles: f64) -> Result<(), Error> {
        match flank {
            Flank::Drive => self.drive.add(stress_mpa, cycles),
            Flank::Coast => self.coast.add(stress_mpa, cycles),
        }
    }

    /// Merges both flanks of `other`.
    ///
    /// # Errors
    /// [`Error::Incompatible`] when the class widths or values differ.
    pub fn merge(&mut self, other: &Self) -> Result<(), Error> {
        self.drive.merge(&other.drive)?;
        self.coast.merge(&other.coast)
    }
}
