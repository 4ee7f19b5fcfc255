//! A Markov chain over (value, increment) classes of a signal.

use serde::{Deserialize, Serialize};

use crate::error::setting;
use crate::forecast::{Bounds, Scratch};
use crate::{Forecaster, MpcError};

/// Uniform classes of a scalar: `count` bins of equal width over `min..max`; values outside
/// fall in the first or last bin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Classes {
    /// Lower edge of the first bin.
    pub min: f64,
    /// Upper edge of the last bin.
    pub max: f64,
    /// Number of bins (at least 1).
    pub count: usize,
}

impl Classes {
    /// `count` bins over `min..max`.
    pub fn new(min: f64, max: f64, count: usize) -> Self {
        Self { min, max, count }
    }

    fn validate(&self, what: &str) -> Result<(), MpcError> {
        if self.count == 0 {
            return Err(setting(
                format!("{what}.count"),
                0,
                "at least one class is needed",
            ));
        }
        if !(self.min.is_finite() && self.max.is_finite() && self.min < self.max) {
            return Err(setting(
                format!("{what}.min"),
                format!("{}..{}", self.min, self.max),
                "the range must be finite with min < max",
            ));
        }
        Ok(())
    }

    /// The bin of `v` (clamped to the range).
    pub fn bin(&self, v: f64) -> usize {
        let t = (v - self.min) / (self.max - self.min) * self.count as f64;
        if t.is_nan() || t < 0.0 {
            0
        } else {
            (t as usize).min(self.count - 1)
        }
    }

    /// The centre of bin `b`.
    pub fn centre(&self, b: usize) -> f64 {
        self.min + (b as f64 + 0.5) * (self.max - self.min) / self.count as f64
    }
}

/// Which path over the horizon the chain forecasts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum MarkovPath {
    /// The expected path (the default): the class distribution is propagated through the
    /// transition matrix and each step adds the expected increment.
    #[default]
    Expected,
    /// The most likely path: from the current class, the most probable next class at each step
    /// (the first of equals), adding its increment.
    MostLikely,
}

/// A Markov chain over the classes `(value, increment)` of a signal (Sun, Hu, Moura & Sun 2015,
/// with speed and acceleration), fitted on recorded series by counting transitions.
///
/// At a step the signal is in class `s = (bin of v(t), bin of v(t) - v(t - 1))`. The fitted
/// [`MarkovChain::transition`] matrix holds `P[s][s']`, the observed frequency of `s -> s'`;
/// a class never left in the training data stays where it is (`P[s][s] = 1`), so every row sums
/// to 1. Each class carries the mean increment observed in it (the bin centre where it was never
/// observed). The forecast starts from the measured value and adds, at each step ahead, the
/// increment of the predicted class ([`MarkovPath`]), kept in the bounds.
///
/// The fitted chain serialises (serde), so it is trained once and loaded from RON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarkovChain {
    values: Classes,
    increments: Classes,
    path: MarkovPath,
    bounds: Bounds,
    /// `P[s][s']`, row-major, `n x n` with `n = values.count * increments.count`.
    transition: Vec<f64>,
    /// Mean increment observed in each class.
    mean_increment: Vec<f64>,
    /// The two class distributions of an expected-path forecast.
    #[serde(skip)]
    scratch: Scratch<(Vec<f64>, Vec<f64>)>,
    /// The nonzero entries of `transition`, built on the first forecast (boxed: a chain sits
    /// inside the settings' predictor enums, which stay small).
    #[serde(skip)]
    sparse: Scratch<Box<SparseRows>>,
    /// The increments of the forecast path from each start class, filled a class at a time.
    #[serde(skip)]
    paths: Scratch<Paths>,
}

/// The increments a forecast adds from each start class, `steps` per class: they depend on
/// the start class alone (the value only accumulates them, clamped), so each class's are
/// computed once, on its first forecast, and a step only sums them.
#[derive(Debug, Clone, Default)]
struct Paths {
    /// Increments per class (the longest horizon asked so far, less the measured value).
    steps: usize,
    /// The path they were computed for.
    path: MarkovPath,
    /// Row `s` is `increments[s * steps..(s + 1) * steps]`, valid where `known[s]`.
    increments: Vec<f64>,
    known: Vec<bool>,
}

/// The nonzero entries of a row-major square matrix, row by row (compressed sparse rows).
///
/// A class moves only to its neighbouring classes, so a row holds a few nonzero entries among
/// hundreds: the expected path's vector-matrix product visits only those. Skipping an exact
/// zero `p * 0.0 = 0.0` changes no sum (the distributions are non-negative), so the product is
/// the dense one bit for bit.
#[derive(Debug, Clone, Default)]
struct SparseRows {
    /// Row `s` is `columns[starts[s]..starts[s + 1]]` (and the same range of `values`).
    starts: Vec<usize>,
    columns: Vec<usize>,
    values: Vec<f64>,
    /// The number of entries of the matrix it was built from (`n * n`).
    built_from: usize,
}

impl SparseRows {
    /// Rebuilds the rows of `matrix` (`n x n`, row-major) unless they are built already.
    fn ensure(&mut self, matrix: &[f64], n: usize) {
        if self.built_from == matrix.len() && self.starts.len() == n + 1 {
            return;
        }
        self.starts.clear();
        self.columns.clear();
        self.values.clear();
        self.starts.push(0);
        for row in matrix.chunks(n.max(1)).take(n) {
            for (c, &p) in row.iter().enumerate() {
                if p != 0.0 {
                    self.columns.push(c);
                    self.values.push(p);
                }
            }
            self.starts.push(self.columns.len());
        }
        while self.starts.len() < n + 1 {
            self.starts.push(self.columns.len());
        }
        self.built_from = matrix.len();
    }

    /// The nonzero entries of row `s`: columns and values.
    fn row(&self, s: usize) -> (&[usize], &[f64]) {
        let (a, b) = match (self.starts.get(s), self.starts.get(s + 1)) {
            (Some(&a), Some(&b)) => (a, b),
            _ => (0, 0),
        };
        (
            self.columns.get(a..b).unwrap_or(&[]),
            self.values.get(a..b).unwrap_or(&[]),
        )
    }
}

impl MarkovChain {
    /// Fits the chain on `series` (each a recorded signal, one value per step) with the given
    /// classes; forecasts follow `path` and stay in `bounds`.
    ///
    /// # Errors
    /// [`MpcError::Setting`] for bad classes or bounds; [`MpcError::Training`] for a
    /// non-finite value (naming `series[k][t]`) or no transition at all (every series shorter
    /// than 3 values).
    pub fn fit(
        values: Classes,
        increments: Classes,
        path: MarkovPath,
        bounds: Bounds,
        series: &[&[f64]],
    ) -> Result<Self, MpcError> {
        values.validate("markov.values")?;
        increments.validate("markov.increments")?;
        bounds.validate("markov")?;
        let n = values.count * increments.count;
        let mut counts = vec![0.0; n * n];
        let mut inc_sum = vec![0.0; n];
        let mut inc_n = vec![0usize; n];
        let class = |v: f64, dv: f64| values.bin(v) * increments.count + increments.bin(dv);
        let mut transitions = 0usize;
        for (k, s) in series.iter().enumerate() {
            if let Some(t) = s.iter().position(|v| !v.is_finite()) {
                return Err(MpcError::Training {
                    what: format!("markov chain: series[{k}][{t}]"),
                    reason: format!("the value {} is not finite", s[t]),
                });
            }
            let mut previous: Option<usize> = None;
            for t in 1..s.len() {
                let dv = s[t] - s[t - 1];
                let c = class(s[t], dv);
                inc_sum[c] += dv;
                inc_n[c] += 1;
                if let Some(p) = previous {
                    counts[p * n + c] += 1.0;
                    transitions += 1;
                }
                previous = Some(c);
            }
        }
        if transitions == 0 {
            return Err(MpcError::Training {
                what: "markov chain".to_owned(),
                reason: "no transition in the training series (each needs at least 3 values)"
                    .to_owned(),
            });
        }
        for (s, row) in counts.chunks_mut(n).enumerate() {
            let total: f64 = row.iter().sum();
            if total > 0.0 {
                row.iter_mut().for_each(|p| *p /= total);
            } else {
                row[s] = 1.0;
            }
        }
        let mean_increment = (0..n)
            .map(|s| {
                if inc_n[s] > 0 {
                    inc_sum[s] / inc_n[s] as f64
                } else {
                    increments.centre(s % increments.count)
                }
            })
            .collect();
        Ok(Self {
            values,
            increments,
            path,
            bounds,
            transition: counts,
            mean_increment,
            scratch: Scratch::default(),
            sparse: Scratch::default(),
            paths: Scratch::default(),
        })
    }

    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.values.count * self.increments.count
    }

    /// The transition matrix, row-major (`classes() x classes()`).
    pub fn transition(&self) -> &[f64] {
        &self.transition
    }

    /// The mean increment of each class.
    pub fn mean_increments(&self) -> &[f64] {
        &self.mean_increment
    }

    /// The same chain forecasting along `path`.
    pub fn with_path(mut self, path: MarkovPath) -> Self {
        self.path = path;
        self
    }

    /// The class of the value `v` reached with increment `dv`.
    pub fn class(&self, v: f64, dv: f64) -> usize {
        self.values.bin(v) * self.increments.count + self.increments.bin(dv)
    }

    /// The first `steps` increments of the forecast path from class `start` (fewer if the
    /// class is out of range): computed on the class's first forecast, for the longest horizon
    /// asked so far (a longer one recomputes the table once; a shorter one reads a prefix, the
    /// same values, as a path's increments do not depend on its length).
    fn increments_from(&mut self, start: usize, steps: usize) -> &[f64] {
        let n = self.classes();
        let paths = &mut self.paths.0;
        if steps > paths.steps || paths.path != self.path || paths.known.len() != n {
            paths.steps = steps.max(paths.steps);
            paths.path = self.path;
            paths.increments.clear();
            paths.increments.resize(n * paths.steps, 0.0);
            paths.known.clear();
            paths.known.resize(n, false);
        }
        let width = paths.steps;
        let row = start * width..(start + 1) * width;
        if paths.known.get(start) == Some(&false)
            && let Some(incs) = paths.increments.get_mut(row.clone())
        {
            match self.path {
                MarkovPath::MostLikely => {
                    most_likely_increments(&self.transition, &self.mean_increment, n, start, incs);
                }
                MarkovPath::Expected => {
                    let sparse = &mut self.sparse.0;
                    sparse.ensure(&self.transition, n);
                    expected_increments(
                        sparse,
                        &mut self.scratch.0,
                        &self.mean_increment,
                        n,
                        start,
                        incs,
                    );
                }
            }
            paths.known[start] = true;
        }
        paths
            .increments
            .get(row.start..row.start + steps)
            .unwrap_or(&[])
    }

    /// Checks a deserialised chain: classes, sizes, and rows that are probability
    /// distributions.
    ///
    /// # Errors
    /// [`MpcError::Setting`] or [`MpcError::Training`] naming the entry.
    pub fn validate(&self) -> Result<(), MpcError> {
        self.values.validate("markov.values")?;
        self.increments.validate("markov.increments")?;
        self.bounds.validate("markov")?;
        let n = self.classes();
        let bad = |reason: String| MpcError::Training {
            what: "markov chain".to_owned(),
            reason,
        };
        if self.transition.len() != n * n || self.mean_increment.len() != n {
            return Err(bad(format!(
                "{n} classes need {} transition entries and {n} mean increments, got {} and {}",
                n * n,
                self.transition.len(),
                self.mean_increment.len()
            )));
        }
        for (s, row) in self.transition.chunks(n).enumerate() {
            let sum: f64 = row.iter().sum();
            if row.iter().any(|p| !(0.0..=1.0).contains(p)) || (sum - 1.0).abs() > 1e-9 {
                return Err(bad(format!(
                    "row {s} of the transition matrix is not a distribution (sums to {sum})"
                )));
            }
        }
        if let Some(s) = self.mean_increment.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!(
                "the mean increment of class {s} is not finite"
            )));
        }
        Ok(())
    }
}

impl Forecaster for MarkovChain {
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]) {
        let Some(&v0) = recent.last() else {
            return;
        };
        let dv = match recent {
            [.., before, now] => now - before,
            _ => 0.0,
        };
        let start = self.class(v0, dv);
        let bounds = self.bounds;
        let steps = out.len().saturating_sub(1);
        let increments = self.increments_from(start, steps);
        let mut value = v0;
        for (i, o) in out.iter_mut().enumerate() {
            if let Some(dv) = i.checked_sub(1).and_then(|k| increments.get(k)) {
                value = bounds.clamp(value + dv);
            }
            *o = value;
        }
    }

    fn history(&self) -> usize {
        2
    }
}

/// The increments of the most likely path from class `start` (`transition` row-major, `n`
/// classes), into `out`: at each step the most probable next class (the first of equals) and
/// its mean increment.
fn most_likely_increments(
    transition: &[f64],
    mean_increment: &[f64],
    n: usize,
    start: usize,
    out: &mut [f64],
) {
    let mut s = start;
    for o in out.iter_mut() {
        let row = transition.get(s * n..(s + 1) * n).unwrap_or(&[]);
        // The first of the most probable classes (rows are distributions).
        let mut best = s;
        let mut p_best = -1.0;
        for (c, &p) in row.iter().enumerate() {
            if p > p_best {
                best = c;
                p_best = p;
            }
        }
        s = best;
        *o = mean_increment.get(s).copied().unwrap_or(0.0);
    }
}

/// The increments of the expected path from class `start`, into `out`: the class
/// distribution propagated through the chain (`sparse`, its nonzero entries) and, at each
/// step, its expected increment (`n` classes). `scratch` holds the two distributions.
fn expected_increments(
    sparse: &SparseRows,
    (p, q): &mut (Vec<f64>, Vec<f64>),
    mean_increment: &[f64],
    n: usize,
    start: usize,
    out: &mut [f64],
) {
    p.clear();
    p.resize(n, 0.0);
    q.clear();
    q.resize(n, 0.0);
    if let Some(p0) = p.get_mut(start) {
        *p0 = 1.0;
    }
    // Where `p` and `q` may be nonzero (both are exactly 0 outside): the product and the
    // expected increment visit only that range.
    let mut p_range = start..(start + 1).min(n);
    let mut q_range = 0..0;
    for o in out.iter_mut() {
        q.get_mut(q_range.clone())
            .into_iter()
            .for_each(|q| q.fill(0.0));
        let (mut lo, mut hi) = (n, 0);
        let support = p.get(p_range.clone()).unwrap_or(&[]);
        for (s, &ps) in (p_range.start..).zip(support) {
            if ps == 0.0 {
                continue;
            }
            // Only the row's nonzero entries: the same sums as the dense product (see
            // `SparseRows`).
            let (columns, values) = sparse.row(s);
            if let (Some(&first), Some(&last)) = (columns.first(), columns.last()) {
                lo = lo.min(first);
                hi = hi.max(last + 1);
            }
            for (&c, &pc) in columns.iter().zip(values) {
                if let Some(qc) = q.get_mut(c) {
                    *qc += ps * pc;
                }
            }
        }
        std::mem::swap(p, q);
        q_range = p_range;
        p_range = lo.min(hi)..hi;
        let dot = |r: std::ops::Range<usize>| -> f64 {
            let (a, b) = (p.get(r.clone()), mean_increment.get(r));
            a.zip(b)
                .map_or(0.0, |(a, b)| a.iter().zip(b).map(|(a, b)| a * b).sum())
        };
        // The terms outside the range are zeros, which change no sum but an all-zero one's
        // sign: then the whole sum, as the dense product.
        let mut expected = dot(p_range.clone());
        if expected == 0.0 {
            expected = dot(0..n);
        }
        *o = expected;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trip(n: usize) -> Vec<f64> {
        // Accelerate, cruise, brake, stop: a speed-like series.
        (0..n)
            .map(|t| {
                let t = t as f64;
                (t * 1.5).min(20.0).min((n as f64 - t) * 2.0).max(0.0)
            })
            .collect()
    }

    #[test]
    fn rows_are_distributions_and_round_trip() -> Result<(), MpcError> {
        let a = trip(60);
        let b = trip(35);
        let chain = MarkovChain::fit(
            Classes::new(0.0, 25.0, 10),
            Classes::new(-3.0, 3.0, 6),
            MarkovPath::Expected,
            Bounds::new(0.0, f64::INFINITY),
            &[&a, &b],
        )?;
        let n = chain.classes();
        for row in chain.transition().chunks(n) {
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        chain.validate()?;
        let text = ron::to_string(&chain).map_err(|e| setting("ron", e, "serialise"))?;
        let back: MarkovChain = ron::from_str(&text).map_err(|e| setting("ron", e, "parse"))?;
        assert_eq!(back, chain);
        Ok(())
    }

    #[test]
    fn constant_series_gives_a_constant_path() -> Result<(), MpcError> {
        let flat = vec![12.0; 50];
        for path in [MarkovPath::Expected, MarkovPath::MostLikely] {
            let mut chain = MarkovChain::fit(
                Classes::new(0.0, 25.0, 10),
                Classes::new(-3.0, 3.0, 7),
                path,
                Bounds::default(),
                &[&flat],
            )?;
            let mut out = [0.0; 8];
            chain.forecast(&[12.0, 12.0], &mut out);
            assert_eq!(out, [12.0; 8], "{path:?}");
        }
        Ok(())
    }

    /// The expected path as the dense vector x matrix product over every entry.
    fn dense_expected(chain: &MarkovChain, recent: &[f64], out: &mut [f64]) {
        let n = chain.classes();
        let (v0, dv) = (
            recent[recent.len() - 1],
            recent[recent.len() - 1] - recent[recent.len() - 2],
        );
        let mut p = vec![0.0; n];
        p[chain.class(v0, dv)] = 1.0;
        let mut value = v0;
        for (i, o) in out.iter_mut().enumerate() {
            if i > 0 {
                let mut q = vec![0.0; n];
                for (s, &ps) in p.iter().enumerate() {
                    for (qc, &pc) in q.iter_mut().zip(&chain.transition()[s * n..(s + 1) * n]) {
                        *qc += ps * pc;
                    }
                }
                p = q;
                let expected: f64 = p
                    .iter()
                    .zip(chain.mean_increments())
                    .map(|(a, b)| a * b)
                    .sum();
                value = chain.bounds.clamp(value + expected);
            }
            *o = value;
        }
    }

    #[test]
    fn the_sparse_product_gives_the_dense_forecast_bit_for_bit() -> Result<(), MpcError> {
        // Irregular trips, so that distributions spread over many classes with inexact sums.
        let trips: Vec<Vec<f64>> = (0..4)
            .map(|k| {
                (0..400)
                    .map(|t| {
                        let t = f64::from(t);
                        (12.0 + 9.0 * (t / (7.0 + f64::from(k))).sin() + 3.0 * (t / 2.3).cos())
                            .max(0.0)
                    })
                    .collect()
            })
            .collect();
        let series: Vec<&[f64]> = trips.iter().map(Vec::as_slice).collect();
        let mut chain = MarkovChain::fit(
            Classes::new(0.0, 25.0, 20),
            Classes::new(-4.0, 4.0, 9),
            MarkovPath::Expected,
            Bounds::new(0.0, f64::INFINITY),
            &series,
        )?;
        let zeros = chain.transition().iter().filter(|&&p| p == 0.0).count();
        assert!(zeros > chain.transition().len() / 2, "{zeros}");
        for t in 1..trips[0].len() {
            let recent = &trips[0][t - 1..=t];
            let mut sparse = [0.0; 15];
            let mut dense = [0.0; 15];
            chain.forecast(recent, &mut sparse);
            dense_expected(&chain, recent, &mut dense);
            assert_eq!(sparse.map(f64::to_bits), dense.map(f64::to_bits), "t = {t}");
        }
        Ok(())
    }

    /// The forecast as it was computed before the per-class paths: every step propagates the
    /// distribution (or walks the most likely classes) from the start class.
    fn stepwise_forecast(chain: &mut MarkovChain, recent: &[f64], out: &mut [f64]) {
        let Some(&v0) = recent.last() else {
            return;
        };
        let dv = match recent {
            [.., before, now] => now - before,
            _ => 0.0,
        };
        let n = chain.classes();
        let start = chain.class(v0, dv);
        let mut increments = vec![0.0; out.len().saturating_sub(1)];
        match chain.path {
            MarkovPath::MostLikely => {
                most_likely_increments(
                    &chain.transition,
                    &chain.mean_increment,
                    n,
                    start,
                    &mut increments,
                );
            }
            MarkovPath::Expected => {
                let mut sparse = SparseRows::default();
                sparse.ensure(&chain.transition, n);
                expected_increments(
                    &sparse,
                    &mut (Vec::new(), Vec::new()),
                    &chain.mean_increment,
                    n,
                    start,
                    &mut increments,
                );
            }
        }
        let mut value = v0;
        for (i, o) in out.iter_mut().enumerate() {
            if let Some(dv) = i.checked_sub(1).and_then(|k| increments.get(k)) {
                value = chain.bounds.clamp(value + dv);
            }
            *o = value;
        }
    }

    #[test]
    fn the_per_class_paths_give_the_stepwise_forecast_bit_for_bit() -> Result<(), MpcError> {
        let trips: Vec<Vec<f64>> = (0..3)
            .map(|k| {
                (0..300)
                    .map(|t| {
                        let t = f64::from(t);
                        (10.0 + 8.0 * (t / (5.0 + f64::from(k))).sin() + 2.5 * (t / 1.7).cos())
                            .max(0.0)
                    })
                    .collect()
            })
            .collect();
        let series: Vec<&[f64]> = trips.iter().map(Vec::as_slice).collect();
        for path in [MarkovPath::Expected, MarkovPath::MostLikely] {
            let fitted = MarkovChain::fit(
                Classes::new(0.0, 20.0, 12),
                Classes::new(-3.0, 3.0, 7),
                path,
                Bounds::new(0.0, 18.0),
                &series,
            )?;
            let mut chain = fitted.clone();
            let mut reference = fitted;
            // Horizons that shrink and grow (a longer one rebuilds the table), over every
            // sample of a trip, so that classes are met first and again.
            for (t, len) in (1..trips[1].len()).zip([9, 9, 4, 12, 1, 0, 9].into_iter().cycle()) {
                let recent = &trips[1][t - 1..=t];
                let mut new = vec![0.0; len];
                let mut old = vec![0.0; len];
                chain.forecast(recent, &mut new);
                stepwise_forecast(&mut reference, recent, &mut old);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&new), bits(&old), "{path:?}, t = {t}, {len} steps");
            }
            // A path changed after forecasts: the table follows it.
            let mut other = chain.clone().with_path(match path {
                MarkovPath::Expected => MarkovPath::MostLikely,
                _ => MarkovPath::Expected,
            });
            let mut reference = other.clone();
            let (mut new, mut old) = ([0.0; 9], [0.0; 9]);
            other.forecast(&trips[0][10..=11], &mut new);
            stepwise_forecast(&mut reference, &trips[0][10..=11], &mut old);
            assert_eq!(
                new.map(f64::to_bits),
                old.map(f64::to_bits),
                "{path:?} switched"
            );
        }
        Ok(())
    }

    #[test]
    fn training_errors_name_the_sample() {
        let bad = [1.0, f64::NAN];
        let e = MarkovChain::fit(
            Classes::new(0.0, 1.0, 2),
            Classes::new(-1.0, 1.0, 2),
            MarkovPath::Expected,
            Bounds::default(),
            &[&[1.0, 2.0, 3.0], &bad],
        )
        .err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some("markov chain: series[1][1]: the value NaN is not finite")
        );
        let e = MarkovChain::fit(
            Classes::new(0.0, 1.0, 0),
            Classes::new(-1.0, 1.0, 2),
            MarkovPath::Expected,
            Bounds::default(),
            &[&[1.0, 2.0, 3.0]],
        )
        .err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some("setting `markov.values.count` = 0: at least one class is needed")
        );
    }
}
