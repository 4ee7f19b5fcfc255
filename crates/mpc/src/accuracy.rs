//! Forecast error of a predictor on a recorded series.

use crate::{MpcError, Predictor};

/// The root-mean-square error of a predictor's forecasts on a recorded series, per channel and
/// per step ahead: what [`forecast_error`] measures, to be reported beside a closed-loop result.
#[derive(Debug, Clone, PartialEq)]
pub struct ForecastError {
    channels: Vec<String>,
    max_ahead: usize,
    /// Channel-major: `rmse[c * max_ahead + (i - 1)]`.
    rmse: Vec<f64>,
    /// Forecasts compared at each step ahead.
    samples: Vec<usize>,
}

impl ForecastError {
    /// The channel names, in the order given.
    pub fn channels(&self) -> &[String] {
        &self.channels
    }

    /// The longest step ahead measured (`m_p`).
    pub fn max_ahead(&self) -> usize {
        self.max_ahead
    }

    /// RMSE of channel `channel` at `ahead` steps (`1..=max_ahead()`), `None` out of range or
    /// where the series was too short to compare any forecast.
    pub fn rmse(&self, channel: usize, ahead: usize) -> Option<f64> {
        if channel >= self.channels.len() || ahead == 0 || ahead > self.max_ahead {
            return None;
        }
        let v = self.rmse[channel * self.max_ahead + ahead - 1];
        (self.samples[ahead - 1] > 0).then_some(v)
    }

    /// RMSE of a named channel at every step ahead `1..=max_ahead()` (NaN where nothing was
    /// compared), or `None` for an unknown name.
    pub fn rmse_by_name(&self, name: &str) -> Option<&[f64]> {
        let c = self.channels.iter().position(|n| n == name)?;
        self.rmse.get(c * self.max_ahead..(c + 1) * self.max_ahead)
    }

    /// Forecasts compared at `ahead` steps (`N - ahead` for a series of `N` steps).
    pub fn samples(&self, ahead: usize) -> Option<usize> {
        ahead
            .checked_sub(1)
            .and_then(|i| self.samples.get(i))
            .copied()
    }
}

/// A named scalar read from an input, for [`forecast_error`].
pub type ChannelReader<'a, I> = (&'a str, &'a dyn Fn(&I) -> f64);

/// Replays `series` through `predictor` exactly as a controller would (a causal predictor sees
/// the latest [`Predictor::history`] inputs, an oracle the true future) and compares, at every
/// step `j` and every step ahead `i = 1..=max_ahead` that stays inside the series, the
/// predicted and the true value of each channel: the RMSE per channel and step ahead.
///
/// The predictor is reset first.
///
/// # Errors
/// [`MpcError::EmptyInput`] for an empty series; [`MpcError::Setting`] for `max_ahead = 0` or
/// no channel.
pub fn forecast_error<I: Clone>(
    predictor: &mut dyn Predictor<I>,
    series: &[I],
    max_ahead: usize,
    channels: &[ChannelReader<'_, I>],
) -> Result<ForecastError, MpcError> {
    let Some(first) = series.first() else {
        return Err(MpcError::EmptyInput);
    };
    if max_ahead == 0 {
        return Err(crate::error::setting(
            "max_ahead",
            0,
            "at least one step ahead is needed",
        ));
    }
    if channels.is_empty() {
        return Err(crate::error::setting(
            "channels",
            "[]",
            "at least one channel is needed",
        ));
    }
    let nc = channels.len();
    let mut sq = vec![0.0; nc * max_ahead];
    let mut samples = vec![0usize; max_ahead];
    let mut out = vec![first.clone(); max_ahead + 1];
    predictor.reset();
    let keep = predictor.history().max(1);
    let oracle = predictor.is_oracle();
    let n = series.len();
    for j in 0..n {
        let h = (max_ahead + 1).min(n - j);
        let known = if oracle {
            &series[j..]
        } else {
            &series[(j + 1).saturating_sub(keep)..=j]
        };
        predictor.predict(j, known, &mut out[..h]);
        for i in 1..h {
            samples[i - 1] += 1;
            for (c, (_, read)) in channels.iter().enumerate() {
                let e = read(&out[i]) - read(&series[j + i]);
                sq[c * max_ahead + i - 1] += e * e;
            }
        }
    }
    let rmse = sq
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let m = samples[k % max_ahead];
            if m > 0 {
                (s / m as f64).sqrt()
            } else {
                f64::NAN
            }
        })
        .collect();
    Ok(ForecastError {
        channels: channels
            .iter()
            .map(|(name, _)| (*name).to_owned())
            .collect(),
        max_ahead,
        rmse,
        samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HoldLast, PerfectPreview};

    #[test]
    fn rmse_per_step_ahead() -> Result<(), MpcError> {
        let series = [0.0, 1.0, 2.0, 3.0, 4.0];
        let read: &dyn Fn(&f64) -> f64 = &|w| *w;
        let hold = forecast_error(&mut HoldLast, &series, 2, &[("w", read)])?;
        // Holding a ramp of slope 1 misses by exactly `ahead`.
        assert_eq!(hold.rmse(0, 1), Some(1.0));
        assert_eq!(hold.rmse(0, 2), Some(2.0));
        assert_eq!(hold.samples(1), Some(4));
        assert_eq!(hold.samples(2), Some(3));
        assert_eq!(hold.rmse(0, 3), None);
        assert_eq!(hold.rmse_by_name("w"), Some(&[1.0, 2.0][..]));
        let oracle = forecast_error(&mut PerfectPreview, &series, 2, &[("w", read)])?;
        assert_eq!(oracle.rmse_by_name("w"), Some(&[0.0, 0.0][..]));
        Ok(())
    }
}
