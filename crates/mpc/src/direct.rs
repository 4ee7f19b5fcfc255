//! Direct multi-step autoregression: one least-squares model per step ahead.

use faer::Mat;
use serde::{Deserialize, Serialize};

use crate::arx::{design, fill_window, least_squares, regressor_series};
use crate::error::setting;
use crate::forecast::{Bounds, Scratch};
use crate::{ArxSignal, Forecaster, MpcError};

/// A direct multi-step autoregressive model: for every step ahead `h = 1..=H` its own linear
/// model of the latest `p` regressor values (levels or increments) with an intercept, fitted by
/// ordinary least squares on recorded series with the value `h` steps ahead as the target.
///
/// Where [`Arx`](crate::Arx) iterates one one-step model over the horizon (each prediction a
/// regressor of the next, so its errors compound and its fit minimises only the one-step
/// error), each step ahead here is fitted to minimise that step's own squared error:
///
/// - [`ArxSignal::Increment`]: `y(t + h) - y(t) = c_h + sum_j a_{h,j} d(t + 1 - j)`, the forecast
///   `y(t) + c_h + a_h . d`, with `d(t) = y(t) - y(t - 1)`;
/// - [`ArxSignal::Level`]: `y(t + h) = c_h + sum_j a_{h,j} y(t + 1 - j)`.
///
/// Each forecast is kept in the bounds. Beyond the fitted `H` steps the forecast holds the value
/// at `H` (a convention: [`DirectArx::steps_ahead`] says how far the model reaches; fit it at
/// least as far as the longest horizon). The fitted model serialises (serde).
///
/// ```
/// use lifedrive_mpc::{ArxSignal, Bounds, DirectArx, Forecaster};
///
/// // Two runs of y(t + 1) = 0.5 y(t) + 1: fitted directly, y(t + 2) = 0.25 y(t) + 1.5.
/// let (mut a, mut b) = (vec![8.0], vec![-4.0]);
/// for _ in 0..9 {
///     a.push(0.5 * a[a.len() - 1] + 1.0);
///     b.push(0.5 * b[b.len() - 1] + 1.0);
/// }
/// let mut m = DirectArx::fit(ArxSignal::Level, 1, 2, Bounds::default(), &[&a, &b])?;
/// let mut out = [0.0; 4];
/// m.forecast(&[6.0], &mut out);
/// assert!((out[1] - 4.0).abs() < 1e-9 && (out[2] - 3.0).abs() < 1e-9, "{out:?}");
/// assert_eq!(out[3], out[2]); // beyond the fitted steps the forecast holds
/// # Ok::<(), lifedrive_mpc::MpcError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DirectArx {
    signal: ArxSignal,
    /// `coefficients[h - 1]`: `a_{h,1}..a_{h,p}` of step `h` ahead, the latest value's first.
    coefficients: Vec<Vec<f64>>,
    /// `intercepts[h - 1]`: `c_h`.
    intercepts: Vec<f64>,
    #[serde(default)]
    bounds: Bounds,
    /// The regressor window.
    #[serde(skip)]
    scratch: Scratch<Vec<f64>>,
}

impl DirectArx {
    /// A model with known coefficients (`coefficients[h - 1]` of step `h` ahead, `a_{h,1}`
    /// first) and intercepts.
    ///
    /// # Errors
    /// As [`DirectArx::validate`].
    pub fn new(
        signal: ArxSignal,
        coefficients: Vec<Vec<f64>>,
        intercepts: Vec<f64>,
        bounds: Bounds,
    ) -> Result<Self, MpcError> {
        let model = Self {
            signal,
            coefficients,
            intercepts,
            bounds,
            scratch: Scratch::default(),
        };
        model.validate()?;
        Ok(model)
    }

    /// Fits the models of `1..=steps_ahead` steps ahead, each of `order` lags, on `series` by
    /// least squares. A sample is a time `t` of one series with `order` regressor values up to
    /// `t` and the value `steps_ahead` steps later inside the series, so that every step ahead
    /// is fitted on the same samples (one QR, one right-hand side per step ahead).
    ///
    /// # Errors
    /// [`MpcError::Setting`] for `order` or `steps_ahead` 0 or bad bounds;
    /// [`MpcError::Training`] for a non-finite value (naming `series[k][t]`), fewer samples
    /// than parameters, or regressors that do not determine the coefficients.
    pub fn fit(
        signal: ArxSignal,
        order: usize,
        steps_ahead: usize,
        bounds: Bounds,
        series: &[&[f64]],
    ) -> Result<Self, MpcError> {
        if order == 0 {
            return Err(setting(
                "direct_arx.order",
                0,
                "the order must be at least 1",
            ));
        }
        if steps_ahead == 0 {
            return Err(setting(
                "direct_arx.steps_ahead",
                0,
                "at least one step ahead is needed",
            ));
        }
        bounds.validate("direct_arx")?;
        let regressor = regressor_series("direct_arx", signal, series)?;
        // Sample (k, t): the regressors r[t-1], ..., r[t-order] (the latest first) and, for
        // step h ahead, the target r[t+h-1] (levels) or r[t] + ... + r[t+h-1] (increments:
        // the change of the signal over h steps).
        let context = format!(" with {steps_ahead} steps ahead");
        let (samples, a) = design("direct_arx", &regressor, order, steps_ahead, &context)?;
        let params = order + 1;
        let b = Mat::from_fn(samples.len(), steps_ahead, |i, h| {
            let (k, t) = samples[i];
            match signal {
                ArxSignal::Level => regressor[k][t + h],
                ArxSignal::Increment => regressor[k][t..=t + h].iter().sum(),
            }
        });
        let x = least_squares("direct_arx", &a, &b)?;
        Ok(Self {
            signal,
            coefficients: (0..steps_ahead)
                .map(|h| (1..params).map(|c| x[(c, h)]).collect())
                .collect(),
            intercepts: (0..steps_ahead).map(|h| x[(0, h)]).collect(),
            bounds,
            scratch: Scratch::default(),
        })
    }

    /// How many steps ahead the model was fitted for (`H`).
    pub fn steps_ahead(&self) -> usize {
        self.intercepts.len()
    }

    /// The number of lags `p`.
    pub fn order(&self) -> usize {
        self.coefficients.first().map_or(0, Vec::len)
    }

    /// `a_{h,1}..a_{h,p}` of step `h` ahead (`1..=H`), the weight of the latest value first.
    pub fn coefficients(&self, h: usize) -> Option<&[f64]> {
        h.checked_sub(1)
            .and_then(|i| self.coefficients.get(i))
            .map(Vec::as_slice)
    }

    /// The intercept `c_h` of step `h` ahead (`1..=H`).
    pub fn intercept(&self, h: usize) -> Option<f64> {
        h.checked_sub(1)
            .and_then(|i| self.intercepts.get(i))
            .copied()
    }

    /// What the model is written on.
    pub fn signal(&self) -> ArxSignal {
        self.signal
    }

    /// Checks the model: at least one step ahead, as many intercepts as steps, the same number
    /// (at least one) of finite coefficients at every step, valid bounds.
    ///
    /// # Errors
    /// [`MpcError::Setting`] naming the field.
    pub fn validate(&self) -> Result<(), MpcError> {
        let order = self.order();
        if order == 0 {
            return Err(setting(
                "direct_arx.coefficients",
                format!("{:?}", self.coefficients),
                "at least one step ahead with at least one coefficient is needed",
            ));
        }
        if self.intercepts.len() != self.coefficients.len() {
            return Err(setting(
                "direct_arx.intercepts",
                self.intercepts.len(),
                format!(
                    "one intercept per step ahead is needed ({} steps of coefficients)",
                    self.coefficients.len()
                ),
            ));
        }
        for (h, row) in self.coefficients.iter().enumerate() {
            if row.len() != order {
                return Err(setting(
                    format!("direct_arx.coefficients[{h}]"),
                    row.len(),
                    format!("every step ahead needs {order} coefficients, as the first"),
                ));
            }
            if let Some(i) = row.iter().position(|v| !v.is_finite()) {
                return Err(setting(
                    format!("direct_arx.coefficients[{h}][{i}]"),
                    row[i],
                    "coefficients must be finite",
                ));
            }
        }
        if let Some(h) = self.intercepts.iter().position(|v| !v.is_finite()) {
            return Err(setting(
                format!("direct_arx.intercepts[{h}]"),
                self.intercepts[h],
                "intercepts must be finite",
            ));
        }
        self.bounds.validate("direct_arx")
    }
}

impl Forecaster for DirectArx {
    fn forecast(&mut self, recent: &[f64], out: &mut [f64]) {
        let Some(&v0) = recent.last() else {
            return;
        };
        let order = self.order();
        let window = &mut self.scratch.0;
        fill_window(self.signal, recent, order, window);
        let base = match self.signal {
            ArxSignal::Level => 0.0,
            ArxSignal::Increment => v0,
        };
        let mut value = v0;
        for (i, o) in out.iter_mut().enumerate() {
            if let (Some(a), Some(c)) = (
                i.checked_sub(1).and_then(|h| self.coefficients.get(h)),
                i.checked_sub(1).and_then(|h| self.intercepts.get(h)),
            ) {
                let change = c + a
                    .iter()
                    .zip(window.iter().rev())
                    .map(|(a, r)| a * r)
                    .sum::<f64>();
                value = self.bounds.clamp(base + change);
            }
            // Step 0 is the measured value; beyond the fitted steps the last forecast holds.
            *o = value;
        }
    }

    fn history(&self) -> usize {
        match self.signal {
            ArxSignal::Level => self.order(),
            ArxSignal::Increment => self.order() + 1,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Arx;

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

    /// An AR(2) process `y(t) = c + a1 y(t-1) + a2 y(t-2) + e(t)`.
    fn ar2(a1: f64, a2: f64, c: f64, seeds: u64) -> Vec<Vec<f64>> {
        (0..seeds)
            .map(|seed| {
                let e = noise(2000, seed + 1);
                let mut y = vec![0.0, 0.0];
                for t in 2..2000 {
                    y.push(c + a1 * y[t - 1] + a2 * y[t - 2] + 0.2 * e[t]);
                }
                y
            })
            .collect()
    }

    #[test]
    fn recovers_the_multi_step_coefficients_of_a_known_process() -> Result<(), MpcError> {
        // For an AR(2) the best h-step predictor is linear in the last two values:
        // E[y(t + h)] = alpha_h y(t) + beta_h y(t - 1) + gamma_h, with the recursion
        // step(h) = c + a1 step(h - 1) + a2 step(h - 2) from step(0) = y(t), step(-1) = y(t - 1).
        let (a1, a2, c) = (0.6, -0.25, 1.0);
        let series = ar2(a1, a2, c, 3);
        let refs: Vec<&[f64]> = series.iter().map(Vec::as_slice).collect();
        let m = DirectArx::fit(ArxSignal::Level, 2, 4, Bounds::default(), &refs)?;
        assert_eq!((m.steps_ahead(), m.order()), (4, 2));
        let (mut before, mut now) = ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
        for h in 1..=4 {
            let next = [
                a1 * now[0] + a2 * before[0],
                a1 * now[1] + a2 * before[1],
                c + a1 * now[2] + a2 * before[2],
            ];
            (before, now) = (now, next);
            let got = m.coefficients(h).unwrap_or_default();
            assert!((got[0] - now[0]).abs() < 0.05, "h {h}: {got:?} vs {now:?}");
            assert!((got[1] - now[1]).abs() < 0.05, "h {h}: {got:?} vs {now:?}");
            let ci = m.intercept(h).unwrap_or(f64::NAN);
            assert!((ci - now[2]).abs() < 0.1, "h {h}: {ci} vs {now:?}");
        }
        let text = ron::to_string(&m).map_err(|e| setting("ron", e, "serialise"))?;
        let back: DirectArx = ron::from_str(&text).map_err(|e| setting("ron", e, "parse"))?;
        assert_eq!(back, m);
        Ok(())
    }

    #[test]
    fn one_step_ahead_is_the_one_step_fit() -> Result<(), MpcError> {
        let series = ar2(0.5, 0.2, 0.3, 2);
        let refs: Vec<&[f64]> = series.iter().map(Vec::as_slice).collect();
        let direct = DirectArx::fit(ArxSignal::Increment, 3, 1, Bounds::default(), &refs)?;
        let arx = Arx::fit(ArxSignal::Increment, 3, Bounds::default(), &refs)?;
        let got = direct.coefficients(1).unwrap_or_default();
        for (d, a) in got.iter().zip(arx.coefficients()) {
            assert!((d - a).abs() < 1e-9, "{got:?} vs {:?}", arx.coefficients());
        }
        assert!((direct.intercept(1).unwrap_or(f64::NAN) - arx.intercept()).abs() < 1e-9);
        Ok(())
    }

    #[test]
    fn forecasts_each_step_from_the_measured_window_and_holds_beyond() -> Result<(), MpcError> {
        let mut m = DirectArx::new(
            ArxSignal::Increment,
            vec![vec![1.0], vec![1.5]],
            vec![0.0, 0.5],
            Bounds::new(0.0, 100.0),
        )?;
        let mut out = [0.0; 4];
        m.forecast(&[10.0, 12.0], &mut out);
        // d = 2: step 1 is 12 + 2, step 2 is 12 + 0.5 + 3, then held.
        assert_eq!(out, [12.0, 14.0, 15.5, 15.5]);
        m.forecast(&[3.0, 1.0], &mut out);
        assert_eq!(out, [1.0, 0.0, 0.0, 0.0]);
        Ok(())
    }

    #[test]
    fn bad_models_and_data_are_errors() {
        let e = DirectArx::new(
            ArxSignal::Level,
            vec![vec![1.0], vec![1.0, 2.0]],
            vec![0.0, 0.0],
            Bounds::default(),
        )
        .err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some(
                "setting `direct_arx.coefficients[1]` = 2: every step ahead needs 1 \
                 coefficients, as the first"
            )
        );
        let flat = [3.0; 20];
        let e = DirectArx::fit(ArxSignal::Level, 1, 2, Bounds::default(), &[&flat]).err();
        assert!(matches!(e, Some(MpcError::Training { .. })), "{e:?}");
        let e = DirectArx::fit(
            ArxSignal::Level,
            2,
            3,
            Bounds::default(),
            &[&[1.0, 2.0, 3.0, 4.0]],
        )
        .err();
        assert_eq!(
            e.map(|e| e.to_string()).as_deref(),
            Some(
                "direct_arx: 0 samples for 3 parameters (order 2 and an intercept) with 3 \
                 steps ahead"
            )
        );
    }
}
