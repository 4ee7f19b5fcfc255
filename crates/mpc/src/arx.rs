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
        let mut regressor: Vec<Vec<f64>> = Vec::with_capacity(series.len());
        for (k, s) in series.iter().enumerate() {
            if let Some(t) = s.iter().position(|v| !v.is_finite()) {
                return Err(MpcError::Training {
                    what: format!("arx: series[{k}][{t}]"),
                    reason: format!("the value {} is not finite", s[t]),
                });
            }
            regressor.push(match signal {
                ArxSignal::Level => s.to_vec(),
                ArxSignal::Increment => s.windows(2).map(|w| w[1] - w[0]).collect(),
            });
        }
        // Samples: (series, t) with the target r[t] and the regressors r[t-1], ..., r[t-order].
        let samples: Vec<(usize, usize)> = regressor
            .iter()
            .enumerate()
            .flat_map(|(k, r)| (order..r.len()).map(move |t| (k, t)))
            .collect();
        let params = order + 1;
        if samples.len() < params {
            return Err(MpcError::Training {
                what: "arx".to_owned(),
                reason: format!(
                    "{} samples for {params} parameters (order {order} and an intercept)",
                    samples.len()
                ),
            });
        }
        let a = Mat::from_fn(samples.len(), params, |i, c| {
            let (k, t) = samples[i];
            if c == 0 { 1.0 } else { regressor[k][t - c] }
        });
        let b = Mat::from_fn(samples.len(), 1, |i, _| {
            let (k, t) = samples[i];
            regressor[k][t]
        });
        let qr = a.qr();
        // Rank check on R's diagonal: a (near) zero pivot leaves a coefficient undetermined.
        let r = qr.thin_R();
        let pivots: Vec<f64> = (0..params).map(|i| r[(i, i)].abs()).collect();
        let largest = pivots.iter().copied().fold(0.0, f64::max);
        let x = qr.solve_lstsq(&b);
        let singular = pivots.iter().any(|&d| d <= 1e-10 * largest);
        let intercept = x[(0, 0)];
        let coefficients: Vec<f64> = (1..params).map(|c| x[(c, 0)]).collect();
        if singular || !intercept.is_finite() || coefficients.iter().any(|v| !v.is_finite()) {
            return Err(MpcError::Training {
                what: "arx".to_owned(),
                reason: "the least-squares problem is singular: the regressors do not vary \
                         enough to determine the coefficients (a constant series?)"
                    .to_owned(),
            });
        }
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

impl Forecaster for Arx {
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]) {
        let Some(&v0) = recent.last() else {
            return;
        };
        let p = self.coefficients.len();
        // The window of regressor values, oldest first; missing history repeats the oldest
        // known value (for increments: zero, the signal at rest before the run).
        let window = &mut self.scratch.0;
        window.clear();
        match self.signal {
            ArxSignal::Level => window.extend_from_slice(recent),
            ArxSignal::Increment => window.extend(recent.windows(2).map(|w| w[1] - w[0])),
        }
        let pad = match self.signal {
            ArxSignal::Level => v0,
            ArxSignal::Increment => 0.0,
        };
        let first = window.first().copied().unwrap_or(pad);
        while window.len() < p {
            window.insert(0, first);
        }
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
