//! Woehler (S-N) curves in the form pyLife uses, Miner's rule variants and
//! the life factors `Z_NT` (ISO 6336-2) and `Y_NT` (ISO 6336-3).
//!
//! `N(S) = N_D (S/S_D)^(-k)` with `k = k_1` for `S >= S_D` and `k = k_2`
//! below; `k_2 = infinity` means no damage below the knee. A static limit
//! marks the stress beyond which a cycle is an overload rather than ordinary
//! fatigue.

use std::borrow::Borrow;

use serde::{Deserialize, Serialize};

use crate::error::{Error, in_range, positive};

/// How a Woehler curve continues below its knee `S_D` (Miner's rule variants).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum MinerRule {
    /// Miner original: `k_2 = infinity`, no damage below the knee.
    Original,
    /// Miner elementary: `k_2 = k_1`, the line continues (the default: cycles
    /// below the knee still damage, which an optimiser must see).
    #[default]
    Elementary,
    /// Miner-Haibach: `k_2 = 2 k_1 - 1`.
    Haibach,
    /// The declining long-life line of the standard (ISO 6336-2 `Z_NT` to 0.85
    /// at 1e10 cycles: `k_2 = ln(1e10/N_D)/ln(1/0.85)`, 32.6 for pitting).
    IsoLongLife,
}

impl MinerRule {
    /// `k_2` for slope `k_1`; `long_life_k` is the slope of the standard's
    /// long-life line (needed by [`MinerRule::IsoLongLife`] only).
    pub fn k_2(self, k_1: f64, long_life_k: Option<f64>) -> Option<f64> {
        match self {
            Self::Original => Some(f64::INFINITY),
            Self::Elementary => Some(k_1),
            Self::Haibach => Some(2.0 * k_1 - 1.0),
            Self::IsoLongLife => long_life_k,
        }
    }
}

/// Life-factor lines for pitting, ISO 6336-2 Table 2 (limited pitting not
/// permitted unless named).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PittingLifeLine {
    /// St, V, GGG (pearlitic, bainitic), GTS (pearlitic), Eh (case-hardened),
    /// IF: 1.6 up to 1e5 cycles, 1.0 at 5e7.
    #[default]
    CaseHardened,
    /// The same materials when limited pitting is permitted: 1.6 up to 6e5,
    /// 1.3 at 1e7, 1.0 at 1e9 (three segments; no two-slope curve).
    LimitedPitting,
    /// GG, GGG (ferritic), NT, NV (nitrided): 1.3 up to 1e5, 1.0 at 2e6.
    Nitrided,
    /// NV (nitrocarburised): 1.1 up to 1e5, 1.0 at 2e6.
    Nitrocarburized,
}

impl PittingLifeLine {
    fn points(self) -> &'static [(f64, f64)] {
        match self {
            Self::CaseHardened => &[(1e5, 1.6), (5e7, 1.0)],
            Self::LimitedPitting => &[(6e5, 1.6), (1e7, 1.3), (1e9, 1.0)],
            Self::Nitrided => &[(1e5, 1.3), (2e6, 1.0)],
            Self::Nitrocarburized => &[(1e5, 1.1), (2e6, 1.0)],
        }
    }
}

/// Life-factor lines for tooth-root bending, ISO 6336-3 Table 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum BendingLifeLine {
    /// Eh (case-hardened), IF (root): 2.5 up to 1e3 cycles, 1.0 at 3e6.
    #[default]
    CaseHardened,
    /// St, V, GGG (pearlitic, bainitic), GTS: 2.5 up to 1e4, 1.0 at 3e6.
    ThroughHardened,
    /// GG, GGG (ferritic), NT, NV (nitrided): 1.6 up to 1e3, 1.0 at 3e6.
    Nitrided,
    /// NV (nitrocarburised): 1.1 up to 1e3, 1.0 at 3e6.
    Nitrocarburized,
}

impl BendingLifeLine {
    fn points(self) -> &'static [(f64, f64)] {
        match self {
            Self::CaseHardened => &[(1e3, 2.5), (3e6, 1.0)],
            Self::ThroughHardened => &[(1e4, 2.5), (3e6, 1.0)],
            Self::Nitrided => &[(1e3, 1.6), (3e6, 1.0)],
            Self::Nitrocarburized => &[(1e3, 1.1), (3e6, 1.0)],
        }
    }
}

/// Beyond the knee: flat (endurance) or the declining line to 0.85 at 1e10.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LongLife {
    /// Life factor 1 beyond the knee ("optimum lubrication, material,
    /// manufacturing and experience").
    Endurance,
    /// Declining to 0.85 at 1e10 cycles (and on beyond, same power law). ISO/TR
    /// 6336-30 example 1 uses this line (`Z_NT` = 0.910 at 1.08e9).
    #[default]
    Declining,
}

/// The stress ratio at 1e10 cycles of the declining long-life lines.
const LONG_LIFE_RATIO: f64 = 0.85;
const LONG_LIFE_CYCLES: f64 = 1e10;

fn life_factor(points: &[(f64, f64)], long: LongLife, n: f64) -> f64 {
    let Some(&(n0, y0)) = points.first() else {
        return 1.0;
    };
    if n <= n0 {
        return y0;
    }
    for w in points.windows(2) {
        let (na, ya) = w[0];
        let (nb, yb) = w[1];
        if n <= nb {
            // Power law between the points: straight in log-log.
            let t = (n / na).ln() / (nb / na).ln();
            return (ya.ln() + t * (yb.ln() - ya.ln())).exp();
        }
    }
    // Non-empty: `first()` returned a point above.
    let (n_knee, y_knee) = points[points.len() - 1];
    match long {
        LongLife::Endurance => y_knee,
        LongLife::Declining => {
            let e = (1.0 / LONG_LIFE_RATIO).ln() / (LONG_LIFE_CYCLES / n_knee).ln();
            y_knee * (n_knee / n).powf(e)
        }
    }
}

/// Life factor for pitting `Z_NT` at `n_cycles` load cycles (ISO 6336-2 Table 2).
///
/// Straight lines in log-log between the table's points; the declining line
/// continues its power law beyond 1e10.
pub fn life_factor_z_nt(n_cycles: f64, line: PittingLifeLine, long: LongLife) -> f64 {
    life_factor(line.points(), long, n_cycles)
}

/// Life factor for tooth-root bending `Y_NT` at `n_cycles` load cycles (ISO 6336-3 Table 3).
pub fn life_factor_y_nt(n_cycles: f64, line: BendingLifeLine, long: LongLife) -> f64 {
    life_factor(line.points(), long, n_cycles)
}

/// Where the static limit of a gear S-N curve sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum StaticConvention {
    /// The life factor multiplies the whole endurance strength, influence
    /// factors included: `S_static = Z_NT,stat S_D`, so the finite-life slope
    /// is exactly the life line's, `k_1 = ln(N_D/N_stat)/ln(Z_NT,stat)`
    /// (13.22 for case-hardened flanks). The default.
    #[default]
    ProportionalToEndurance,
    /// The influence factors (`Z_L Z_v Z_R` for flanks; `Y_deltarelT Y_RrelT Y_X`
    /// for roots) are 1 at the static limit, as ISO 6336-2 Method B and DIN
    /// 3990-11 (Glg. 4.03) interpolate: `S_static = Z_NT,stat sigma_lim Z_W`, and
    /// `k_1 = ln(N_D/N_stat)/ln(S_static/S_D)` (11.7 for `Z_LvR` = 0.94).
    UnityInfluenceFactors,
}

/// Options of the gear S-N curve constructors.
///
/// `CurveOptions::default()` takes [`MinerRule::default()`] (elementary), the one default of
/// the crate.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CurveOptions {
    /// Miner variant below the knee.
    pub miner: MinerRule,
    /// Where the static limit sits.
    pub static_convention: StaticConvention,
}

/// One class of a load collective: `cycles` load cycles at stress amplitude `stress_mpa`.
///
/// The damage functions of [`WoehlerCurve`] refuse a class whose stress or cycle count is
/// NaN, infinite or negative, naming its index ([`Error::InvalidClass`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadClass {
    /// Stress amplitude, N/mm^2 (finite, >= 0).
    pub stress_mpa: f64,
    /// Load cycles at that stress (finite, >= 0; fractional cycles are kept).
    pub cycles: f64,
}

impl LoadClass {
    /// `cycles` load cycles at `stress_mpa`.
    pub fn new(stress_mpa: f64, cycles: f64) -> Self {
        Self { stress_mpa, cycles }
    }

    /// This class, or [`Error::InvalidClass`] naming `index` and the bad value.
    ///
    /// # Errors
    /// [`Error::InvalidClass`] for a NaN, infinite or negative stress or cycle count.
    pub fn checked(self, index: Option<usize>) -> Result<Self, Error> {
        check_stress(index, self.stress_mpa)?;
        check_cycles(index, self.cycles)?;
        Ok(self)
    }
}

fn check_stress(index: Option<usize>, stress_mpa: f64) -> Result<f64, Error> {
    finite_non_negative(
        index,
        "stress_mpa",
        stress_mpa,
        "a finite stress amplitude >= 0",
    )
}

fn check_cycles(index: Option<usize>, cycles: f64) -> Result<f64, Error> {
    finite_non_negative(index, "cycles", cycles, "a finite number of cycles >= 0")
}

/// `value` if finite and >= 0, else [`Error::InvalidClass`] naming the class and `field`.
pub(crate) fn finite_non_negative(
    index: Option<usize>,
    field: &'static str,
    value: f64,
    expected: &'static str,
) -> Result<f64, Error> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidClass {
            index,
            field,
            value,
            expected,
        })
    }
}

/// How a Woehler curve continues below its knee, as written in a file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum BelowKnee {
    /// `k_2` by a Miner variant ([`MinerRule::k_2`]).
    Miner(MinerRule),
    /// `k_2` given directly (`inf`: no damage below the knee).
    Slope(f64),
}

/// A Woehler curve as written in a RON file; [`WoehlerCurve`] (de)serialises through it and
/// validates on the way in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WoehlerCurveSpec {
    /// Slope above the knee.
    pub k_1: f64,
    /// Cycles at the knee.
    pub nd_cycles: f64,
    /// Stress at the knee, N/mm^2.
    pub sd_mpa: f64,
    /// The slope below the knee, by Miner variant or given.
    pub below_knee: BelowKnee,
    /// Static limit, N/mm^2 (`None`: no static limit).
    #[serde(default)]
    pub static_limit_mpa: Option<f64>,
    /// Slope of the standard's declining long-life line, if known.
    #[serde(default)]
    pub long_life_slope: Option<f64>,
    /// Scatter in cycles `N_10/N_90` (1: none).
    #[serde(default = "one")]
    pub tn: f64,
    /// Scatter in stress `S_10/S_90` (1: none).
    #[serde(default = "one")]
    pub ts: f64,
    /// The failure probability the curve stands for.
    #[serde(default = "half")]
    pub failure_probability: f64,
}

fn one() -> f64 {
    1.0
}

fn half() -> f64 {
    0.5
}

impl TryFrom<WoehlerCurveSpec> for WoehlerCurve {
    type Error = Error;

    fn try_from(s: WoehlerCurveSpec) -> Result<Self, Error> {
        let mut c = Self::new(s.k_1, s.nd_cycles, s.sd_mpa)?;
        if let Some(k) = s.long_life_slope {
            c = c.with_long_life_slope(k)?;
        }
        c = match s.below_knee {
            BelowKnee::Miner(rule) => c.with_miner(rule)?,
            BelowKnee::Slope(k_2) => c.with_k_2(k_2)?,
        };
        if let Some(limit) = s.static_limit_mpa {
            c = c.with_static_limit(limit)?;
        }
        c.with_scatter(Some(s.tn), Some(s.ts), s.failure_probability)
    }
}

impl From<WoehlerCurve> for WoehlerCurveSpec {
    fn from(c: WoehlerCurve) -> Self {
        Self {
            k_1: c.k_1,
            nd_cycles: c.nd_cycles,
            sd_mpa: c.sd_mpa,
            below_knee: match c.miner {
                Some(rule) => BelowKnee::Miner(rule),
                None => BelowKnee::Slope(c.k_2),
            },
            static_limit_mpa: c.static_mpa.is_finite().then_some(c.static_mpa),
            long_life_slope: c.long_life_k,
            tn: c.tn,
            ts: c.ts,
            failure_probability: c.failure_probability,
        }
    }
}

/// A Woehler curve `N = N_D (S/S_D)^(-k)` (pyLife's `WoehlerCurve`).
///
/// Serialises as a [`WoehlerCurveSpec`] (validated when read back).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "WoehlerCurveSpec", into = "WoehlerCurveSpec")]
pub struct WoehlerCurve {
    k_1: f64,
    k_2: f64,
    /// The Miner variant that set `k_2`; `None` if `k_2` was given directly.
    miner: Option<MinerRule>,
    nd_cycles: f64,
    sd_mpa: f64,
    static_mpa: f64,
    long_life_k: Option<f64>,
    tn: f64,
    ts: f64,
    failure_probability: f64,
}

impl WoehlerCurve {
    /// A curve with slope `k_1` above the knee at (`nd_cycles`, `sd_mpa`), `k_2` by
    /// [`MinerRule::default()`] (elementary: `k_2 = k_1`, the crate's one default; choose
    /// another with [`WoehlerCurve::with_miner`]), no static limit, no scatter, 50 % failure
    /// probability.
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a non-positive or non-finite `k_1`, `nd_cycles`
    /// or `sd_mpa`.
    pub fn new(k_1: f64, nd_cycles: f64, sd_mpa: f64) -> Result<Self, Error> {
        let k_1 = positive("k_1", k_1)?;
        let rule = MinerRule::default();
        Ok(Self {
            k_1,
            // Elementary needs no long-life slope, so the default always has its k_2.
            k_2: rule.k_2(k_1, None).unwrap_or(k_1),
            miner: Some(rule),
            nd_cycles: positive("nd_cycles", nd_cycles)?,
            sd_mpa: positive("sd_mpa", sd_mpa)?,
            static_mpa: f64::INFINITY,
            long_life_k: None,
            tn: 1.0,
            ts: 1.0,
            failure_probability: 0.5,
        })
    }

    /// Sets the slope below the knee (`infinity` allowed); the curve then names no Miner
    /// variant ([`WoehlerCurve::miner`] is `None`).
    ///
    /// # Errors
    /// [`Error::InvalidField`] for `k_2 <= 0` or NaN.
    pub fn with_k_2(mut self, k_2: f64) -> Result<Self, Error> {
        if k_2.is_nan() || k_2 <= 0.0 {
            return Err(Error::InvalidField {
                field: "k_2".to_string(),
                value: k_2,
                expected: "a number > 0 (infinity allowed)",
            });
        }
        self.k_2 = k_2;
        self.miner = None;
        Ok(self)
    }

    /// Sets `k_2` by Miner's rule variant.
    ///
    /// # Errors
    /// [`Error::Infeasible`] for [`MinerRule::IsoLongLife`] on a curve without a
    /// long-life slope (see [`WoehlerCurve::with_long_life_slope`]).
    pub fn with_miner(self, rule: MinerRule) -> Result<Self, Error> {
        let k_2 = rule
            .k_2(self.k_1, self.long_life_k)
            .ok_or_else(|| Error::Infeasible {
                field: "miner".to_string(),
                reason: "IsoLongLife needs the curve's long-life slope; \
                         this curve has none (set it with with_long_life_slope)"
                    .to_string(),
            })?;
        let mut c = self.with_k_2(k_2)?;
        c.miner = Some(rule);
        Ok(c)
    }

    /// Records the slope of the standard's declining long-life line.
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a non-positive or non-finite slope.
    pub fn with_long_life_slope(mut self, k: f64) -> Result<Self, Error> {
        self.long_life_k = Some(positive("long_life_k", k)?);
        // A curve on the long-life line follows its new slope.
        if self.miner == Some(MinerRule::IsoLongLife) {
            self.k_2 = k;
        }
        Ok(self)
    }

    /// Sets the static limit: stresses above it are overloads.
    ///
    /// # Errors
    /// [`Error::InvalidField`] unless `static_mpa` is greater than `S_D` (infinity allowed).
    pub fn with_static_limit(mut self, static_mpa: f64) -> Result<Self, Error> {
        if static_mpa.is_nan() || static_mpa <= self.sd_mpa {
            return Err(Error::InvalidField {
                field: "static_mpa".to_string(),
                value: static_mpa,
                expected: "a static limit above S_D",
            });
        }
        self.static_mpa = static_mpa;
        Ok(self)
    }

    /// Sets the scatter (pyLife's `TN = N_10/N_90`, `TS = S_10/S_90`, each >= 1) and
    /// the failure probability the curve stands for. One scatter given derives
    /// the other: `TS = TN^(1/k_1)`.
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a scatter below 1 or a probability outside (0, 1).
    pub fn with_scatter(
        mut self,
        tn: Option<f64>,
        ts: Option<f64>,
        failure_probability: f64,
    ) -> Result<Self, Error> {
        let check = |name: &str, v: f64| in_range(name, v, 1.0, f64::MAX, "a scatter >= 1");
        let (tn, ts) = match (tn, ts) {
            (None, None) => (1.0, 1.0),
            (Some(tn), None) => {
                let tn = check("tn", tn)?;
                (tn, tn.powf(1.0 / self.k_1))
            }
            (None, Some(ts)) => {
                let ts = check("ts", ts)?;
                (ts.powf(self.k_1), ts)
            }
            (Some(tn), Some(ts)) => (check("tn", tn)?, check("ts", ts)?),
        };
        if !(failure_probability > 0.0 && failure_probability < 1.0) {
            return Err(Error::InvalidField {
                field: "failure_probability".to_string(),
                value: failure_probability,
                expected: "a probability in (0, 1)",
            });
        }
        self.tn = tn;
        self.ts = ts;
        self.failure_probability = failure_probability;
        Ok(self)
    }

    /// The curve for another failure probability (pyLife's
    /// `transform_to_failure_probability`): `S_D' = S_D / 10^((z_native - z_goal) s_TS)`
    /// with `s_T = log10(T) / (2 Phi^-1(0.9))`, `N_D` likewise with `TN`, then
    /// `N_D' *= (S_D'/S_D)^(-k_1)`. The static limit moves with `S_D`.
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a probability outside (0, 1).
    pub fn transform_to_failure_probability(
        &self,
        failure_probability: f64,
    ) -> Result<Self, Error> {
        if !(failure_probability > 0.0 && failure_probability < 1.0) {
            return Err(Error::InvalidField {
                field: "failure_probability".to_string(),
                value: failure_probability,
                expected: "a probability in (0, 1)",
            });
        }
        let dz = normal_quantile(self.failure_probability) - normal_quantile(failure_probability);
        let sd = self.sd_mpa / 10f64.powf(dz * scatter_to_std(self.ts));
        let mut nd = self.nd_cycles / 10f64.powf(dz * scatter_to_std(self.tn));
        nd *= (sd / self.sd_mpa).powf(-self.k_1);
        let mut out = *self;
        out.static_mpa = self.static_mpa * sd / self.sd_mpa;
        out.sd_mpa = sd;
        out.nd_cycles = nd;
        out.failure_probability = failure_probability;
        Ok(out)
    }

    /// A gear S-N curve from a life-factor line through the static point and
    /// the knee, both as (cycles, stress); `long_life_k` is the slope of the
    /// declining long-life line.
    pub(crate) fn from_gear_line(
        n_static: f64,
        s_static: f64,
        n_knee: f64,
        s_knee: f64,
        long_life_k: f64,
        miner: MinerRule,
    ) -> Result<Self, Error> {
        let k_1 = (n_knee / n_static).ln() / (s_static / s_knee).ln();
        Self::new(k_1, n_knee, s_knee)?
            .with_long_life_slope(long_life_k)?
            .with_static_limit(s_static)?
            .with_miner(miner)
    }

    /// The flank-pitting curve of one member for an S-N line of ISO 6336-2:
    /// knee at `S_D` = [`endurance_mpa`](crate::PittingStrength::endurance_mpa)
    /// and `N_D` = 5e7 (case-hardened), static limit per `options`, `k_2` by
    /// Miner's rule.
    ///
    /// # Errors
    /// [`Error::OutOfValidity`] for [`PittingLifeLine::LimitedPitting`] (three
    /// segments), [`Error::InvalidField`] for a bad strength.
    pub fn flank_pitting(
        strength: &crate::PittingStrength,
        line: PittingLifeLine,
        options: CurveOptions,
    ) -> Result<Self, Error> {
        let pts = line.points();
        let (&(n_st, z_st), &(n_d, _)) = match (pts.first(), pts.get(1)) {
            (Some(a), Some(b)) if pts.len() == 2 => (a, b),
            _ => {
                return Err(Error::OutOfValidity {
                    method: "flank pitting S-N curve",
                    reason: format!(
                        "the life line {line:?} has {} segments; a two-slope Woehler curve \
                         represents only a static point and a knee",
                        pts.len().saturating_sub(1)
                    ),
                });
            }
        };
        let sd = positive("sd_mpa", strength.endurance_mpa())?;
        let s_static = match options.static_convention {
            StaticConvention::ProportionalToEndurance => z_st * sd,
            StaticConvention::UnityInfluenceFactors => {
                z_st * strength.sigma_hlim_mpa * strength.z_w * strength.z_x
            }
        };
        let long_k = (LONG_LIFE_CYCLES / n_d).ln() / (1.0 / LONG_LIFE_RATIO).ln();
        Self::from_gear_line(n_st, s_static, n_d, sd, long_k, options.miner)
    }

    /// The tooth-root bending curve for an S-N line of ISO 6336-3: knee at
    /// `S_D` = `sigma_FE Y_deltarelT Y_RrelT Y_X` and `N_D` = 3e6, static limit
    /// per `options` (at 1e3 cycles for case-hardened roots).
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a bad strength.
    pub fn root_bending(
        strength: &crate::BendingStrength,
        line: BendingLifeLine,
        options: CurveOptions,
    ) -> Result<Self, Error> {
        // Every bending line is a static point and a knee (see `points`).
        let pts = line.points();
        let (n_st, y_st) = pts[0];
        let (n_d, _) = pts[1];
        let sd = positive("sd_mpa", strength.endurance_mpa())?;
        let s_static = match options.static_convention {
            StaticConvention::ProportionalToEndurance => y_st * sd,
            StaticConvention::UnityInfluenceFactors => y_st * strength.sigma_fe_mpa(),
        };
        let long_k = (LONG_LIFE_CYCLES / n_d).ln() / (1.0 / LONG_LIFE_RATIO).ln();
        Self::from_gear_line(n_st, s_static, n_d, sd, long_k, options.miner)
    }

    /// Slope above the knee `k_1`.
    pub fn k_1(&self) -> f64 {
        self.k_1
    }

    /// Slope below the knee `k_2` (may be infinite).
    pub fn k_2(&self) -> f64 {
        self.k_2
    }

    /// Cycles at the knee `N_D`.
    pub fn nd_cycles(&self) -> f64 {
        self.nd_cycles
    }

    /// Stress at the knee `S_D` in N/mm^2.
    pub fn sd_mpa(&self) -> f64 {
        self.sd_mpa
    }

    /// Static limit in N/mm^2 (infinite when none is set).
    pub fn static_limit_mpa(&self) -> f64 {
        self.static_mpa
    }

    /// Cycles to failure at the static limit (0 when none is set).
    pub fn static_cycles(&self) -> f64 {
        if self.static_mpa.is_finite() {
            self.cycles_unchecked(self.static_mpa)
        } else {
            0.0
        }
    }

    /// The Miner variant that set `k_2`, or `None` if `k_2` was given directly
    /// ([`WoehlerCurve::with_k_2`]).
    pub fn miner(&self) -> Option<MinerRule> {
        self.miner
    }

    /// Slope of the standard's declining long-life line, when known.
    pub fn long_life_slope(&self) -> Option<f64> {
        self.long_life_k
    }

    /// Scatter in cycles `TN = N_10/N_90`.
    pub fn tn(&self) -> f64 {
        self.tn
    }

    /// Scatter in stress `TS = S_10/S_90`.
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// The failure probability the curve stands for.
    pub fn failure_probability(&self) -> f64 {
        self.failure_probability
    }

    /// Cycles to failure `N(S)` at stress amplitude `S` (infinite at 0 and, with
    /// `k_2 = infinity`, below the knee).
    ///
    /// # Errors
    /// [`Error::InvalidClass`] for a NaN, infinite or negative stress.
    pub fn cycles(&self, stress_mpa: f64) -> Result<f64, Error> {
        Ok(self.cycles_unchecked(check_stress(None, stress_mpa)?))
    }

    /// `N(S)` for a stress validated by the caller (`|S|` is used).
    pub(crate) fn cycles_unchecked(&self, stress_mpa: f64) -> f64 {
        let s = stress_mpa.abs();
        let k = if s >= self.sd_mpa { self.k_1 } else { self.k_2 };
        if k.is_infinite() || s == 0.0 {
            return f64::INFINITY;
        }
        self.nd_cycles * (s / self.sd_mpa).powf(-k)
    }

    /// The stress at which the curve gives `n_cycles` cycles to failure (`S_D` beyond the
    /// knee when `k_2` is infinite; infinite at 0 cycles).
    ///
    /// # Errors
    /// [`Error::InvalidClass`] for a NaN, infinite or negative cycle count.
    pub fn stress_mpa(&self, n_cycles: f64) -> Result<f64, Error> {
        let n_cycles = check_cycles(None, n_cycles)?;
        let k = if n_cycles <= self.nd_cycles {
            self.k_1
        } else {
            self.k_2
        };
        if k.is_infinite() {
            return Ok(self.sd_mpa);
        }
        Ok(self.sd_mpa * (n_cycles / self.nd_cycles).powf(-1.0 / k))
    }

    /// Damage of one load cycle at stress `S`: `1 / N(S)`.
    ///
    /// # Errors
    /// As [`WoehlerCurve::cycles`].
    pub fn damage_per_cycle(&self, stress_mpa: f64) -> Result<f64, Error> {
        Ok(1.0 / self.cycles(stress_mpa)?)
    }

    /// Damage of `n` cycles at stress `S`: `n / N(S)`.
    ///
    /// # Errors
    /// [`Error::InvalidClass`] for a NaN, infinite or negative stress or cycle count.
    pub fn damage(&self, stress_mpa: f64, cycles: f64) -> Result<f64, Error> {
        let c = LoadClass::new(stress_mpa, cycles).checked(None)?;
        Ok(self.damage_unchecked(c.stress_mpa, c.cycles))
    }

    /// `n / N(S)` for inputs validated by the caller.
    pub(crate) fn damage_unchecked(&self, stress_mpa: f64, cycles: f64) -> f64 {
        cycles / self.cycles_unchecked(stress_mpa)
    }

    /// Damage of a load collective: `sum n_i / N(S_i)` (Miner's sum under this curve's `k_2`).
    ///
    /// # Errors
    /// [`Error::InvalidClass`] naming the index and the value of the first class with a NaN,
    /// infinite or negative stress or cycle count.
    pub fn damage_of_classes<I>(&self, classes: I) -> Result<f64, Error>
    where
        I: IntoIterator,
        I::Item: Borrow<LoadClass>,
    {
        let mut sum = 0.0;
        for (i, c) in classes.into_iter().enumerate() {
            let c = c.borrow().checked(Some(i))?;
            sum += self.damage_unchecked(c.stress_mpa, c.cycles);
        }
        Ok(sum)
    }

    /// Fatigue life of a collective that stands for `history_length` (km, hours,
    /// repetitions: the life comes in the same unit): `history_length / D`, infinite for no
    /// damage.
    ///
    /// # Errors
    /// As [`WoehlerCurve::damage_of_classes`] and [`crate::fatigue_life`].
    pub fn life_of_classes<I>(&self, classes: I, history_length: f64) -> Result<f64, Error>
    where
        I: IntoIterator,
        I::Item: Borrow<LoadClass>,
    {
        crate::fatigue_life(history_length, self.damage_of_classes(classes)?)
    }

    /// Whether a stress exceeds the static limit (an overload, not ordinary fatigue).
    pub fn is_overload(&self, stress_mpa: f64) -> bool {
        stress_mpa.abs() > self.static_mpa
    }
}

/// pyLife's `scatteringRange2std`: `log10(T) / (2 Phi^-1(0.9))`.
fn scatter_to_std(t: f64) -> f64 {
    t.log10() / (2.0 * normal_quantile(0.9))
}

/// Quantile function of the standard normal distribution.
///
/// Acklam's rational approximation (relative error below 1.2e-9).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    if !(p > 0.0 && p < 1.0) {
        return if p == 0.0 {
            f64::NEG_INFINITY
        } else if p == 1.0 {
            f64::INFINITY
        } else {
            f64::NAN
        };
    }
    let p_low = 0.024_25;
    if p < p_low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_quantile_known_values() {
        // Phi^-1(0.9) = 1.2815515655446004, Phi^-1(0.99) = 2.3263478740408408.
        assert!((normal_quantile(0.9) - 1.281_551_565_544_600_4).abs() < 1e-8);
        assert!((normal_quantile(0.99) - 2.326_347_874_040_840_8).abs() < 1e-8);
        assert!((normal_quantile(0.01) + 2.326_347_874_040_840_8).abs() < 1e-8);
        assert_eq!(normal_quantile(0.5), 0.0);
        assert!(normal_quantile(f64::NAN).is_nan());
    }
}
