//! A linear autoregressive model of a signal, fitted by least squares (faer's QR).

use faer::Mat;
use faer::linalg::solvers::SolveLstsq;
use serde::{Deserialize, Serialize};

use crate::error::setting;
use crate::forecast::{Bounds, Scratch};
use crate::{Forecaster, MpcError};

/// What the autoregression is written on.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ArxSignal {
    /// The signal itself: `y(t + 1) = c + a_1 y(t) + ... + a_p y(t + 1 - p)`.
    Level,
    /// Its increments (the default, for a speed: an acceleration model),
    /// `d(t) = y(t) - y(t - 1)`, `d(t + 1) = c + a_1 d(t) + ... + a_p d(t + 1 - p)`, the forecast
    /// summing the predicted increments onto the measured value.
    #[default]
    Increment,
}

/// A linear autoregressive model of order `p` with an intercept, fitted by ordinary least
/// squares on recorded series, forecast recursively over the horizon (each prediction feeds the
/// next) and kept in the bounds.
///
/// No exogenous regressor enters: the other channels of the input are derived from the forecast
/// one by the [`Channel`](crate::Channel). The fitted model serialises (serde).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Arx {
    signal: ArxSignal,
    /// `a_1..a_p`: the weight of the latest value first.
    coefficients: Vec<f64>,
    intercept: f64,
    #[serde(default)]
    bounds: Bounds,
    /// The recursion's window.
    #[serde(skip)]
    scratch: Scratch<Vec<f64>>,
}

impl Arx {
    /// A model with known coefficients (`a_1` first) and intercept.
    ///
    /// # Errors
    /// As [`Arx::validate`].
    pub fn new(
        signal: ArxSignal,
        coefficients: Vec<f64>,
        intercept: f64,
        bounds: Bounds,
    ) -> Result<Self, MpcError> {
        let model = Self {
            signal,
            coefficients,
            intercept,
            bounds,
            scratch: Scratch::default(),
        };
        model.validate()?;
        Ok(model)
    }

    /// Fits a model of `order` on `series` by least squares: every window of `order + 1`
    /// consecutive regressor values (levels or increments) inside one series is a sample.
    ///
    /// # Errors
    /// [`MpcError::Setting`] for order 0 or bad bounds; [`MpcError::Training`] for a
    /// non-finite value (naming `series[k][t]`), fewer samples than parameters, or regressors
    /// that do not determine the coefficients (a constant series, say).
    pub fn fit(
        signal: ArxSignal,
        order: usize,
        bounds: Bounds,
        series: &[&[f64]],
    ) -> Result<Self, MpcError> {
        if order == 0 {
            return Err(setting("arx.order", 0, "the order must be at least 1"));
        }
        bounds.validate("arx")?;
        let regressor = regressor_series("arx", signal, series)?;
        // Samples: (series, t) with the target r[t] and the regressors r[t-1], ..., r[t-order].
        let (samples, a) = design("arx", &regressor, order, 1, "")?;
        let params = order + 1;
        let b = Mat::from_fn(samples.len(), 1, |i, _| {
            let (k, t) = samples[i];
            regressor[k][t]
        });
        let x = least_squares("arx", &a, &b)?;
        let intercept = x[(0, 0)];
        let coefficients: Vec<f64> = (1..params).map(|c| x[(c, 0)]).collect();
        Ok(Self {
            signal,
            coefficients,
            intercept,
            bounds,
            scratch: Scratch::default(),
        })
    }

    /// `a_1..a_p`, the weight of the latest value first.
    pub fn coefficients(&self) -> &[f64] {
        &self.coefficients
    }

    /// The intercept `c`.
    pub fn intercept(&self) -> f64 {
        self.intercept
    }

    /// What the model is written on.
    pub fn signal(&self) -> ArxSignal {
        self.signal
    }

    /// Checks the model: at least one coefficient, all finite, valid bounds.
    ///
    /// # Errors
    /// [`MpcError::Setting`] naming the field.
    pub fn validate(&self) -> Result<(), MpcError> {
        if self.coefficients.is_empty() {
            return Err(setting("arx.coefficients", "[]", "at least one is needed"));
        }
        if let Some(i) = self.coefficients.iter().position(|v| !v.is_finite()) {
            return Err(setting(
                format!("arx.coefficients[{i}]"),
                self.coefficients[i],
                "coefficients must be finite",
            ));
        }
        if !self.intercept.is_finite() {
            return Err(setting(
                "arx.intercept",
                self.intercept,
                "the intercept must be finite",
            ));
        }
        self.bounds.validate("arx")
    }
}

/// The series a model of `signal` regresses on (the levels, or their increments), each value
/// checked finite.
///
/// # Errors
/// [`MpcError::Training`] naming `{what}: series[k][t]` for a non-finite value.
pub(crate) fn regressor_series(
    what: &str,
    signal: ArxSignal,
    series: &[&[f64]],
) -> Result<Vec<Vec<f64>>, MpcError> {
    let mut regressor: Vec<Vec<f64>> = Vec::with_capacity(series.len());
    for (k, s) in series.iter().enumerate() {
        if let Some(t) = s.iter().position(|v| !v.is_finite()) {
            return Err(MpcError::Training {
                what: format!("{what}: series[{k}][{t}]"),
                reason: format!("the value {} is not finite", s[t]),
            });
        }
        regressor.push(match signal {
            ArxSignal::Level => s.to_vec(),
            ArxSignal::Increment => s.windows(2).map(|w| w[1] - w[0]).collect(),
        });
    }
    Ok(regressor)
}

/// A sample of a regression: series `k`, time `t`.
pub(crate) type Sample = (usize, usize);

/// The samples `(k, t)` of a regression on `regressor` (every series `k`, every `t` with the
/// `order` values `r[t-1], ..., r[t-order]` before it and `steps` targets `r[t..t+steps]` inside
/// it) and their design matrix `[1, r[t-1], ..., r[t-order]]`, one row per sample.
///
/// # Errors
/// [`MpcError::Training`] naming `what` for fewer samples than parameters (`context` ends the
/// reason).
pub(crate) fn design(
    what: &str,
    regressor: &[Vec<f64>],
    order: usize,
    steps: usize,
    context: &str,
) -> Result<(Vec<Sample>, Mat<f64>), MpcError> {
    let samples: Vec<Sample> = regressor
        .iter()
        .enumerate()
        .flat_map(|(k, r)| (order..(r.len() + 1).saturating_sub(steps)).map(move |t| (k, t)))
        .collect();
    let params = order + 1;
    if samples.len() < params {
        return Err(MpcError::Training {
            what: what.to_owned(),
            reason: format!(
                "{} samples for {params} parameters (order {order} and an intercept){context}",
                samples.len()
            ),
        });
    }
    let a = Mat::from_fn(samples.len(), params, |i, c| {
        let (k, t) = samples[i];
        if c == 0 { 1.0 } else { regressor[k][t - c] }
    });
    Ok((samples, a))
}

/// The least-squares solution of `a x = b` (one column of `x` per column of `b`) by faer's QR.
///
/// # Errors
/// [`MpcError::Training`] naming `what` when the columns of `a` do not determine `x` (a (near)
/// zero pivot of R, relative to the largest) or the solution is not finite.
pub(crate) fn least_squares(what: &str, a: &Mat<f64>, b: &Mat<f64>) -> Result<Mat<f64>, MpcError> {
    let params = a.ncols();
    let qr = a.qr();
    // Rank check on R's diagonal: a (near) zero pivot leaves a coefficient undetermined.
    let r = qr.thin_R();
    let pivots: Vec<f64> = (0..params).map(|i| r[(i, i)].abs()).collect();
    let largest = pivots.iter().copied().fold(0.0, f64::max);
    let x = qr.solve_lstsq(b);
    let singular = pivots.iter().any(|&d| d <= 1e-10 * largest);
    let finite = (0..x.nrows()).all(|i| (0..x.ncols()).all(|j| x[(i, j)].is_finite()));
    if singular || !finite {
        return Err(MpcError::Training {
            what: what.to_owned(),
            reason: "the least-squares problem is singular: the regressors do not vary \
                     enough to determine the coefficients (a constant series?)"
                .to_owned(),
        });
    }
    Ok(x)
}

/// The window of the latest `order` regressor values of `recent` (levels or increments), oldest
/// first, into `window`: missing history repeats the oldest known value (for increments: zero,
/// the signal at rest before the run). Allocates only while `window` grows.
pub(crate) fn fill_window(signal: ArxSignal, recent: &[f64], order: usize, window: &mut Vec<f64>) {
    window.clear();
    match signal {
        ArxSignal::Level => window.extend_from_slice(recent),
        ArxSignal::Increment => window.extend(recent.windows(2).map(|w| w[1] - w[0])),
    }
    let pad = match signal {
        ArxSignal::Level => recent.last().copied().unwrap_or(0.0),
        ArxSignal::Increment => 0.0,
    };
    let first = window.first().copied().unwrap_or(pad);
    while window.len() < order {
        window.insert(0, first);
    }
}

impl Forecaster for Arx {
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]) {
        let Some(&v0) = recent.last() else {
            return;
        };
        let window = &mut self.scratch.0;
        fill_window(self.signal, recent, self.coefficients.len(), window);
        let mut value = v0;
        for (i, o) in out.iter_mut().enumerate() {
            if i > 0 {
                let next = self.intercept
                    + self
                        .coefficients
                        .iter()
                        .zip(window.iter().rev())
                        .map(|(a, r)| a * r)
                        .sum::<f64>();
                value = self.bounds.clamp(match self.signal {
                    ArxSignal::Level => next,
                    ArxSignal::Increment => value + next,
                });
                // Slide the window (p values: a rotation, no allocation).
                let len = window.len();
                if len > 0 {
                    window.rotate_left(1);
                    window[len - 1] = match self.signal {
                        ArxSignal::Level => value,
                        ArxSignal::Increment => next,
                    };
                }
            }
            *o = value;
        }
    }

    fn history(&self) -> usize {
        match self.signal {
            ArxSignal::Level => self.coefficients.len(),
            ArxSignal::Increment => self.coefficients.len() + 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random sequence in [-0.5, 0.5).
    fn noise(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect()
    }

    #[test]
    fn recovers_a_known_ar_process() -> Result<(), MpcError> {
        let (a1, a2, c) = (0.6, -0.25, 1.0);
        let series: Vec<Vec<f64>> = (0..3)
            .map(|seed| {
                let e = noise(400, seed + 1);
                let mut y = vec![0.0, 0.0];
                for t in 2..400 {
                    y.push(c + a1 * y[t - 1] + a2 * y[t - 2] + 0.2 * e[t]);
                }
                y
            })
            .collect();
        let refs: Vec<&[f64]> = series.iter().map(Vec::as_slice).collect();
        let m = Arx::fit(ArxSignal::Level, 2, Bounds::default(), &refs)?;
        assert!((m.coefficients()[0] - a1).abs() < 0.05, "{m:?}");
        assert!((m.coefficients()[1] - a2).abs() < 0.05, "{m:?}");
        assert!((m.intercept() - c).abs() < 0.1, "{m:?}");
        let text = ron::to_string(&m).map_err(|e| setting("ron", e, "serialise"))?;
        let back: Arx = ron::from_str(&text).map_err(|e| setting("ron", e, "parse"))?;
        assert_eq!(back, m);
        Ok(())
    }

    #[test]
    fn forecasts_recursively() -> Result<(), MpcError> {
        let mut m = Arx::new(ArxSignal::Level, vec![0.5], 1.0, Bounds::default())?;
        let mut out = [0.0; 4];
        m.forecast(&[4.0], &mut out);
        assert_eq!(out, [4.0, 3.0, 2.5, 2.25]);
        let mut d = Arx::new(
            ArxSignal::Increment,
            vec![0.5],
            0.0,
            Bounds::new(0.0, 100.0),
        )?;
        d.forecast(&[10.0, 12.0], &mut out);
        assert_eq!(out, [12.0, 13.0, 13.5, 13.75]);
        Ok(())
    }

    #[test]
    fn singular_and_short_data_are_errors() {
        let flat = [3.0; 20];
        let e = Arx::fit(ArxSignal::Level, 1, Bounds::default(), &[&flat]).err();
        assert!(matches!(e, Some(MpcError::Training { .. })), "{e:?}");
        let e = Arx::fit(ArxSignal::Level, 3, Bounds::default(), &[&[1.0, 2.0, 3.0]]).err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some("arx: 0 samples for 4 parameters (order 3 and an intercept)")
        );
    }
}
