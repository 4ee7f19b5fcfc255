//! The per-step damage increment of the optimiser's inner loop.
//!
//! For a part loaded by input torque `T` at input speed `w` for `dt`:
//!
//! ```text
//! dD = cycles_per_rad |w| dt / N(sigma(T))
//!    = cycles_per_rad |w| dt A_i |T|^(p_i)
//! ```
//!
//! with `sigma = c |T|^q` (`q` = 1/2 for contact, 1 for root bending) and
//! `N = N_D (sigma/S_D)^(-k_i)`, so `p_i = q k_i` and
//! `A_i = (c/S_D)^(k_i) / N_D`, with `i` above or below the knee torque.
//! [`StepDamage`] precomputes all of this and evaluates `|T|^p` without
//! `powf`: the exponent bits of `|T|` index a table of `A 2^(e p)`, and a
//! quadratic table over the mantissa interval `[1, 2)` gives `m^p` to a
//! relative error below [`PowTable::relative_error_bound`].

use crate::cycles::{Flank, FlankDamage};
use crate::error::{Error, positive};
use crate::sn::WoehlerCurve;

/// Mantissa bits that index the table.
const MANTISSA_BITS: u32 = 10;
/// Intervals of the mantissa table.
const INTERVALS: usize = 1 << MANTISSA_BITS;
/// Smallest binary exponent of `|T|` served by the table (2^-40 ~ 9e-13).
const EXP_MIN: i64 = -40;
/// Number of binary exponents served (up to 2^40 ~ 1.1e12).
const EXPONENTS: usize = 81;

/// `A x^p` for `x > 0` by table, exact to [`PowTable::relative_error_bound`].
#[derive(Debug, Clone)]
pub struct PowTable {
    p: f64,
    ln_coef: f64,
    /// Quadratic `c0 + f (c1 + f c2)` for `m^p` on each mantissa interval.
    mant: Box<[[f64; 3]; INTERVALS]>,
    /// `A 2^(e p)` for `e = EXP_MIN ..`.
    scale: [f64; EXPONENTS],
}

impl PowTable {
    /// The table of `A x^p` with `A = exp(ln_coef)` (the log keeps huge and
    /// tiny coefficients representable).
    pub fn new(ln_coef: f64, p: f64) -> Self {
        let h = 1.0 / INTERVALS as f64;
        let mut mant = Box::new([[0.0; 3]; INTERVALS]);
        for (i, c) in mant.iter_mut().enumerate() {
            let m0 = 1.0 + i as f64 * h;
            // Interpolate through the ends and the midpoint of the interval.
            let y0 = m0.powf(p);
            let ym = (m0 + 0.5 * h).powf(p);
            let y1 = (m0 + h).powf(p);
            *c = [
                y0,
                -3.0 * y0 + 4.0 * ym - y1,
                2.0 * y0 - 4.0 * ym + 2.0 * y1,
            ];
        }
        let mut scale = [0.0; EXPONENTS];
        for (j, s) in scale.iter_mut().enumerate() {
            let e = EXP_MIN + j as i64;
            *s = (ln_coef + e as f64 * p * std::f64::consts::LN_2).exp();
        }
        Self {
            p,
            ln_coef,
            mant,
            scale,
        }
    }

    /// The exponent `p`.
    pub fn exponent(&self) -> f64 {
        self.p
    }

    /// The coefficient `A`.
    pub fn coefficient(&self) -> f64 {
        self.ln_coef.exp()
    }

    /// Worst-case relative error of [`PowTable::eval`] against `A x^p` in exact
    /// arithmetic: quadratic interpolation over intervals of width
    /// `h = 1/1024` on `[1, 2)` errs by at most
    /// `|p (p-1) (p-2)| h^3 / (72 sqrt 3)` relative to `m^p`, plus rounding.
    pub fn relative_error_bound(&self) -> f64 {
        let h = 1.0 / INTERVALS as f64;
        let p = self.p;
        let third = (p * (p - 1.0) * (p - 2.0)).abs() * h.powi(3) / (72.0 * 3f64.sqrt());
        // Factor 2: the third derivative at a point of the interval against the
        // value at another, `(1 + h)^|p - 3|`, for any p < 700. The 1e-12 covers
        // rounding: both this table's scale and the `exp(ln A + p ln x)`
        // reference lose a few ulps of an argument of magnitude up to ~1e3.
        2.0 * third + 1e-12
    }

    /// `A x^p` (for `x` >= 0; NaN propagates, `x` = 0 gives 0).
    #[inline(always)]
    pub fn eval(&self, x: f64) -> f64 {
        let bits = x.to_bits();
        let e = ((bits >> 52) & 0x7ff) as i64 - 1023 - EXP_MIN;
        if e < 0 || e >= EXPONENTS as i64 {
            return self.eval_exact(x);
        }
        let frac_bits = 52 - MANTISSA_BITS;
        let mant = bits & ((1u64 << 52) - 1);
        let i = (mant >> frac_bits) as usize & (INTERVALS - 1);
        let f = (mant & ((1u64 << frac_bits) - 1)) as f64 * (1.0 / (1u64 << frac_bits) as f64);
        let [c0, c1, c2] = self.mant[i];
        // `e` is in range by the check above.
        self.scale[e as usize] * (c0 + f * (c1 + f * c2))
    }

    /// `A x^p` by `powf` (the reference; also serves out-of-table arguments).
    pub fn eval_exact(&self, x: f64) -> f64 {
        if x == 0.0 {
            return 0.0;
        }
        (self.ln_coef + self.p * x.ln()).exp()
    }
}

/// How stress follows torque: `sigma = c |T|^q`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StressLaw {
    /// Contact stress: `sigma_H = c sqrt(|T|)`.
    Sqrt {
        /// `c` in N/mm^2 per sqrt(N m).
        coefficient: f64,
    },
    /// Root stress (or bearing load): `sigma = c |T|`.
    Linear {
        /// `c` in N/mm^2 (or N) per N m.
        coefficient: f64,
    },
}

impl StressLaw {
    fn coefficient(self) -> f64 {
        match self {
            Self::Sqrt { coefficient } | Self::Linear { coefficient } => coefficient,
        }
    }

    fn exponent(self) -> f64 {
        match self {
            Self::Sqrt { .. } => 0.5,
            Self::Linear { .. } => 1.0,
        }
    }

    /// The stress at torque `T`.
    #[inline(always)]
    pub fn stress(self, torque_nm: f64) -> f64 {
        match self {
            Self::Sqrt { coefficient } => coefficient * torque_nm.abs().sqrt(),
            Self::Linear { coefficient } => coefficient * torque_nm.abs(),
        }
    }

    /// The torque at which the stress reaches `stress`.
    pub fn torque_for(self, stress: f64) -> f64 {
        match self {
            Self::Sqrt { coefficient } => (stress / coefficient).powi(2),
            Self::Linear { coefficient } => stress / coefficient,
        }
    }
}

#[derive(Debug, Clone)]
enum Below {
    /// The same power law continues (elementary Miner).
    Same,
    /// No damage below the knee (Miner original).
    Zero,
    /// Another power law (Haibach, long-life line).
    Law(Box<PowTable>),
}

/// Precomputed per-step damage of one failure mode of one part.
///
/// Validated at construction; [`StepDamage::increment`] has no error path
/// (NaN in gives NaN out; use [`StepDamage::checked_increment`] for
/// untrusted input).
#[derive(Debug, Clone)]
pub struct StepDamage {
    cycles_per_rad: f64,
    law: StressLaw,
    knee_torque_nm: f64,
    static_torque_nm: f64,
    upper: PowTable,
    below: Below,
    curve: WoehlerCurve,
}

impl StepDamage {
    /// The step damage for `curve`, stress law `law` and `cycles_per_rad`
    /// load cycles per radian of the input member.
    ///
    /// # Errors
    /// [`Error::InvalidField`] for a non-positive stress coefficient or cycle count.
    pub fn new(curve: &WoehlerCurve, law: StressLaw, cycles_per_rad: f64) -> Result<Self, Error> {
        positive("stress_coefficient", law.coefficient())?;
        positive("cycles_per_rad", cycles_per_rad)?;
        let q = law.exponent();
        let ln_ratio = law.coefficient().ln() - curve.sd_mpa().ln();
        let ln_nd = curve.nd_cycles().ln();
        let table = |k: f64| PowTable::new(k * ln_ratio - ln_nd, q * k);
        let upper = table(curve.k_1());
        let below = if curve.k_2().is_infinite() {
            Below::Zero
        } else if curve.k_2() == curve.k_1() {
            Below::Same
        } else {
            Below::Law(Box::new(table(curve.k_2())))
        };
        Ok(Self {
            cycles_per_rad,
            law,
            knee_torque_nm: law.torque_for(curve.sd_mpa()),
            static_torque_nm: law.torque_for(curve.static_limit_mpa()),
            upper,
            below,
            curve: *curve,
        })
    }

    /// Damage increment of the loaded flank (always >= 0) for input torque
    /// `torque_nm` at input speed `speed_rad_s` over `dt_s` seconds.
    #[inline(always)]
    pub fn increment(&self, torque_nm: f64, speed_rad_s: f64, dt_s: f64) -> f64 {
        self.cycles(speed_rad_s, dt_s) * self.cycle_damage(torque_nm)
    }

    /// The damage of one load cycle at input torque `torque_nm` (`1 / N` of its stress, by
    /// the table): [`StepDamage::increment`] is [`StepDamage::cycles`] times this, the same
    /// bits, so a caller evaluating a fixed torque at many speeds computes it once.
    #[inline(always)]
    pub fn cycle_damage(&self, torque_nm: f64) -> f64 {
        let t = torque_nm.abs();
        // Under the elementary rule the knee changes nothing: no comparison with it.
        match &self.below {
            Below::Same => self.upper.eval(t),
            _ if t >= self.knee_torque_nm => self.upper.eval(t),
            Below::Zero => 0.0,
            Below::Law(table) => table.eval(t),
        }
    }

    /// The increment on its flank: drive for positive torque, coast for negative.
    #[inline(always)]
    pub fn flank_increment(&self, torque_nm: f64, speed_rad_s: f64, dt_s: f64) -> FlankDamage {
        let d = self.increment(torque_nm, speed_rad_s, dt_s);
        FlankDamage {
            drive: if torque_nm > 0.0 { d } else { 0.0 },
            coast: if torque_nm < 0.0 { d } else { 0.0 },
        }
    }

    /// Increments for a batch with a common `dt_s`, written to `out`
    /// (shortest of the three slices wins).
    pub fn increments(&self, torques_nm: &[f64], speeds_rad_s: &[f64], dt_s: f64, out: &mut [f64]) {
        for ((o, &t), &w) in out.iter_mut().zip(torques_nm).zip(speeds_rad_s) {
            *o = self.increment(t, w, dt_s);
        }
    }

    /// [`StepDamage::increment`] with the inputs checked; `step` names the
    /// step in errors.
    ///
    /// # Errors
    /// [`Error::InvalidStep`] for a non-finite torque or speed, or a negative
    /// or non-finite `dt_s`.
    pub fn checked_increment(
        &self,
        step: usize,
        torque_nm: f64,
        speed_rad_s: f64,
        dt_s: f64,
    ) -> Result<(Flank, f64), Error> {
        check_step(step, torque_nm, speed_rad_s, dt_s)?;
        let flank = Flank::of_torque(torque_nm).unwrap_or(Flank::Drive);
        Ok((flank, self.increment(torque_nm, speed_rad_s, dt_s)))
    }

    /// The same increment by the exact formula `n / N(sigma)` (with `powf`),
    /// the reference for accuracy tests.
    pub fn exact_increment(&self, torque_nm: f64, speed_rad_s: f64, dt_s: f64) -> f64 {
        let n = self.cycles_per_rad * speed_rad_s.abs() * dt_s;
        self.curve.damage_unchecked(self.law.stress(torque_nm), n)
    }

    /// Worst-case relative error of [`StepDamage::increment`] against
    /// [`StepDamage::exact_increment`].
    pub fn relative_error_bound(&self) -> f64 {
        let below = match &self.below {
            Below::Law(t) => t.relative_error_bound(),
            Below::Same | Below::Zero => 0.0,
        };
        // The product with cycles and the exact formula's own powf add a few ulps.
        self.upper.relative_error_bound().max(below) + 1e-13
    }

    /// Stress at torque `T` in N/mm^2.
    #[inline(always)]
    pub fn stress_mpa(&self, torque_nm: f64) -> f64 {
        self.law.stress(torque_nm)
    }

    /// Load cycles in `dt_s` at `speed_rad_s`.
    #[inline(always)]
    pub fn cycles(&self, speed_rad_s: f64, dt_s: f64) -> f64 {
        self.cycles_per_rad * speed_rad_s.abs() * dt_s
    }

    /// Load cycles per radian of the input member.
    pub fn cycles_per_rad(&self) -> f64 {
        self.cycles_per_rad
    }

    /// The torque at which the stress reaches the knee `S_D`.
    pub fn knee_torque_nm(&self) -> f64 {
        self.knee_torque_nm
    }

    /// The torque at which the stress reaches the static limit (infinite when none).
    pub fn static_torque_nm(&self) -> f64 {
        self.static_torque_nm
    }

    /// Whether torque `T` overloads the part (stress above the static limit).
    pub fn is_overload(&self, torque_nm: f64) -> bool {
        torque_nm.abs() > self.static_torque_nm
    }

    /// The S-N curve.
    pub fn curve(&self) -> &WoehlerCurve {
        &self.curve
    }

    /// The stress law.
    pub fn stress_law(&self) -> StressLaw {
        self.law
    }
}

/// Checks one step of a load history.
pub(crate) fn check_step(
    step: usize,
    torque_nm: f64,
    speed_rad_s: f64,
    dt_s: f64,
) -> Result<(), Error> {
    if !torque_nm.is_finite() {
        return Err(Error::InvalidStep {
            step,
            field: "torque_nm",
            value: torque_nm,
            expected: "a finite torque",
        });
    }
    if !speed_rad_s.is_finite() {
        return Err(Error::InvalidStep {
            step,
            field: "speed_rad_s",
            value: speed_rad_s,
            expected: "a finite speed",
        });
    }
    if !(dt_s.is_finite() && dt_s >= 0.0) {
        return Err(Error::InvalidStep {
            step,
            field: "dt_s",
            value: dt_s,
            expected: "a finite duration >= 0",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pow_table_matches_powf_over_the_range() {
        for p in [0.5, 1.0, 3.0, 10.0 / 3.0, 6.61, 12.7, 16.3, 25.0] {
            let t = PowTable::new(-3.0, p);
            let bound = t.relative_error_bound();
            let mut worst = 0.0_f64;
            let mut x = 1e-9;
            while x < 1e9 {
                let approx = t.eval(x);
                let exact = t.eval_exact(x);
                worst = worst.max(((approx - exact) / exact).abs());
                x *= 1.000_37;
            }
            assert!(worst <= bound, "p = {p}: worst {worst:e} > bound {bound:e}");
        }
    }

    #[test]
    fn pow_table_edges() {
        let t = PowTable::new(0.0, 6.6);
        assert_eq!(t.eval(0.0), 0.0);
        assert!(t.eval(f64::NAN).is_nan());
        assert_eq!(t.eval(f64::INFINITY), f64::INFINITY);
        // Outside the table's exponent range the exact path serves.
        assert_eq!(t.eval(1e-20), t.eval_exact(1e-20));
        assert_eq!(t.eval(1e20), t.eval_exact(1e20));
        assert_eq!(t.eval(1.0), 1.0);
        assert!((t.eval(2.0) / 2f64.powf(6.6) - 1.0).abs() < 1e-15);
        assert!((t.eval(-0.0)).abs() == 0.0);
    }
}
