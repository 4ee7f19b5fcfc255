//! Several trips as one mix of driving: distances and energies summed, damage summed per part,
//! failure mode and flank, and the service life of that mix; and the gap of one result to a
//! reference (MPC to DP).

use lifedrive_fatigue::FailureMode;
use serde::{Deserialize, Serialize};

use crate::EmsError;
use crate::result::{EmsResult, FlankDamages, PartResult};
use crate::settings::{Conventions, FlankAccounting};

/// One gear part over a mix of trips.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MixPart {
    /// The part's name (`st1_sun`, `st2_pinion`).
    pub name: String,
    /// Pitting damage per flank, summed over the trips.
    pub pitting: FlankDamages,
    /// Root-bending damage per flank, summed over the trips (`None` if the part does not model
    /// it).
    pub bending: Option<FlankDamages>,
    /// The part's life over the mix, km: the summed distance over the summed damage of the
    /// worse failure mode, each accounted as the conventions' flank accounting says (infinite
    /// without damage).
    pub life_km: f64,
    /// The failure mode that sets `life_km`.
    pub limiting_mode: FailureMode,
}

impl MixPart {
    fn new(part: &PartResult) -> Self {
        Self {
            name: part.name.clone(),
            pitting: FlankDamages::default(),
            bending: part.bending.map(|_| FlankDamages::default()),
            life_km: f64::INFINITY,
            limiting_mode: FailureMode::Pitting,
        }
    }

    fn add(&mut self, part: &PartResult) {
        self.pitting.drive += part.pitting.damage.drive;
        self.pitting.coast += part.pitting.damage.coast;
        if let (Some(sum), Some(b)) = (self.bending.as_mut(), part.bending.as_ref()) {
            sum.drive += b.damage.drive;
            sum.coast += b.damage.coast;
        }
    }

    fn finish(&mut self, distance_km: f64, flanks: FlankAccounting) {
        let life = |d: f64| {
            if d > 0.0 {
                distance_km / d
            } else {
                f64::INFINITY
            }
        };
        let pitting = life(self.pitting.accounted(flanks));
        let bending = self.bending.map(|b| life(b.accounted(flanks)));
        (self.life_km, self.limiting_mode) = match bending {
            Some(b) if b < pitting => (b, FailureMode::Bending),
            _ => (pitting, FailureMode::Pitting),
        };
    }
}

/// The results of one strategy on several trips (the same weights and conventions) as one mix
/// of driving: what a car that drives these trips in turn uses and how long its gears live.
///
/// Energies and distances add; the energy per 100 km is distance-weighted (the summed energy
/// over the summed distance); damage adds per part, failure mode and flank (Miner's rule over
/// the whole mix), so the service life is the summed distance over the summed damage, not a mean
/// of the trips' lives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TripMix {
    /// Trips in the mix.
    pub trips: usize,
    /// The fatigue weight `beta` of every trip.
    pub beta: f64,
    /// Summed distance, km.
    pub distance_km: f64,
    /// Summed battery energy (stages plus shifts), kWh.
    pub energy_kwh: f64,
    /// `energy_kwh` per 100 km of `distance_km`.
    pub energy_kwh_per_100km: f64,
    /// The summed stepwise objective `J` (battery energy plus `beta` times the fatigue term), J.
    pub objective_j: f64,
    /// The summed fatigue term of the cost (without `beta`).
    pub fatigue_term: f64,
    /// Summed changes of ST2 position.
    pub shift_count: usize,
    /// Summed steps.
    pub steps: usize,
    /// The ST1 sun over the mix.
    pub sun: MixPart,
    /// The ST2 pinion over the mix.
    pub pinion: MixPart,
    /// The shorter of the two parts' lives, km.
    pub service_life_km: f64,
    /// The part that limits it.
    pub limiting_part: String,
    /// Its failure mode.
    pub limiting_mode: FailureMode,
    /// The fatigue conventions of every trip.
    pub conventions: Conventions,
    /// The trips' shortfalls summed (steps and energy; the largest torque of any trip).
    pub undelivered: crate::Undelivered,
}

impl TripMix {
    /// The mix of `results` (one per trip, in any order: the sums are taken in the order given,
    /// so the same order gives the same bits).
    ///
    /// # Errors
    /// [`EmsError::Setting`] for no result, or a result whose `beta` or conventions differ from
    /// the first one's (naming its cycle).
    pub fn of<'a>(results: impl IntoIterator<Item = &'a EmsResult>) -> Result<Self, EmsError> {
        let mut results = results.into_iter();
        let Some(first) = results.next() else {
            return Err(crate::error::setting(
                "results",
                "[]",
                "at least one trip's result",
            ));
        };
        let mut mix = Self {
            trips: 0,
            beta: first.beta,
            distance_km: 0.0,
            energy_kwh: 0.0,
            energy_kwh_per_100km: 0.0,
            objective_j: 0.0,
            fatigue_term: 0.0,
            shift_count: 0,
            steps: 0,
            sun: MixPart::new(&first.sun),
            pinion: MixPart::new(&first.pinion),
            service_life_km: f64::INFINITY,
            limiting_part: String::new(),
            limiting_mode: FailureMode::Pitting,
            conventions: first.conventions,
            undelivered: crate::Undelivered::default(),
        };
        for r in std::iter::once(first).chain(results) {
            if r.beta.to_bits() != mix.beta.to_bits() || r.conventions != mix.conventions {
                return Err(crate::error::setting(
                    format!("results[{}] ({})", mix.trips, r.cycle),
                    format!("beta {:e}, {:?}", r.beta, r.conventions),
                    format!(
                        "the first trip's beta {:e} and conventions {:?}",
                        mix.beta, mix.conventions
                    ),
                ));
            }
            mix.trips += 1;
            mix.distance_km += r.distance_km;
            mix.energy_kwh += r.energy_kwh;
            mix.objective_j += r.objective_j;
            mix.fatigue_term += r.fatigue_term;
            mix.shift_count += r.shift_count;
            mix.steps += r.steps.len();
            mix.sun.add(&r.sun);
            mix.pinion.add(&r.pinion);
            mix.undelivered.steps += r.undelivered.steps;
            mix.undelivered.energy_j += r.undelivered.energy_j;
            mix.undelivered.max_torque_nm = mix
                .undelivered
                .max_torque_nm
                .max(r.undelivered.max_torque_nm);
        }
        mix.energy_kwh_per_100km = if mix.distance_km > 0.0 {
            mix.energy_kwh / mix.distance_km * 100.0
        } else {
            0.0
        };
        let flanks = mix.conventions.flanks;
        mix.sun.finish(mix.distance_km, flanks);
        mix.pinion.finish(mix.distance_km, flanks);
        let limiting = if mix.pinion.life_km < mix.sun.life_km {
            &mix.pinion
        } else {
            &mix.sun
        };
        mix.service_life_km = limiting.life_km;
        mix.limiting_part = limiting.name.clone();
        mix.limiting_mode = limiting.limiting_mode;
        Ok(mix)
    }
}

/// What a result is worth against a reference (MPC against the DP optimum), as fractions:
/// `(value - reference) / reference` (`0.001` is 0.1 %).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gap {
    /// Of the battery energy (positive: uses more).
    pub energy: f64,
    /// Of the service life (negative: lives shorter; 0 where both are infinite).
    pub service_life: f64,
    /// Of the stepwise objective `J` the controllers minimise (positive: costs more; the DP
    /// optimum is never beaten on it).
    pub objective: f64,
}

impl Gap {
    /// The gap of `(energy, life, J)` to the reference `(energy, life, J)`.
    pub fn of(value: (f64, f64, f64), reference: (f64, f64, f64)) -> Self {
        let rel = |v: f64, r: f64| {
            if v == r { 0.0 } else { (v - r) / r.abs() }
        };
        Self {
            energy: rel(value.0, reference.0),
            service_life: rel(value.1, reference.1),
            objective: rel(value.2, reference.2),
        }
    }

    /// The gap of one trip's result to its reference on the same trip.
    pub fn between(result: &EmsResult, reference: &EmsResult) -> Self {
        Self::of(
            (
                result.energy_kwh,
                result.service_life_km,
                result.objective_j,
            ),
            (
                reference.energy_kwh,
                reference.service_life_km,
                reference.objective_j,
            ),
        )
    }

    /// The gap of a mix to its reference mix (the same trips).
    pub fn between_mixes(mix: &TripMix, reference: &TripMix) -> Self {
        Self::of(
            (mix.energy_kwh, mix.service_life_km, mix.objective_j),
            (
                reference.energy_kwh,
                reference.service_life_km,
                reference.objective_j,
            ),
        )
    }
}
