//! Recorded trips for the speed predictors: the written-down split into training and test trips,
//! and the predictors fitted on the training trips only.

use std::path::{Path, PathBuf};

use lifedrive_mpc::{Arx, ArxSignal, Bounds, Classes, MarkovChain, MarkovPath, PredictorSpec};
use lifedrive_powertrain::DriveCycle;

use crate::EmsError;

/// Which set a recorded trip belongs to (`SPLIT.tsv`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TripSet {
    /// Predictors are fitted on it.
    Train,
    /// Predictors are judged on it, never fitted.
    Test,
}

/// The trips of `dir/SPLIT.tsv` (a header `file  vehicle  set`, then one tab-separated line per
/// trip with the set `train` or `test`): each file's path in `dir` and its set.
///
/// # Errors
/// [`EmsError::SettingsFile`] naming the file for an I/O error (line 0), and naming the line and
/// column of a malformed line (missing column, unknown set).
pub fn trip_split(dir: impl AsRef<Path>) -> Result<Vec<(PathBuf, TripSet)>, EmsError> {
    let dir = dir.as_ref();
    let path = dir.join("SPLIT.tsv");
    let bad = |line: usize, column: usize, message: String| EmsError::SettingsFile {
        path: path.clone(),
        line,
        column,
        message,
    };
    let text = std::fs::read_to_string(&path).map_err(|e| bad(0, 0, e.to_string()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split('\t').collect();
        let (Some(file), Some(set)) = (fields.first(), fields.get(2)) else {
            return Err(bad(
                i + 1,
                1,
                "expected `file<TAB>vehicle<TAB>set`".to_owned(),
            ));
        };
        let set = match set.trim() {
            "train" => TripSet::Train,
            "test" => TripSet::Test,
            other => {
                let column = fields.iter().take(2).map(|f| f.len() + 1).sum::<usize>() + 1;
                return Err(bad(
                    i + 1,
                    column,
                    format!("`set` = `{other}`: expected `train` or `test`"),
                ));
            }
        };
        out.push((dir.join(file.trim()), set));
    }
    Ok(out)
}

/// The mean speed of every step of `cycle`, m/s: the signal the speed predictors of
/// [`crate::Prediction::Speed`] forecast.
pub fn step_speeds(cycle: &DriveCycle) -> Vec<f64> {
    cycle.steps().map(|s| s.speed_m_s).collect()
}

/// The step speeds of the trips of one set of `dir/SPLIT.tsv`.
///
/// # Errors
/// As [`trip_split`], and [`EmsError::Powertrain`] for a trip that does not load.
pub fn trip_speeds(dir: impl AsRef<Path>, set: TripSet) -> Result<Vec<Vec<f64>>, EmsError> {
    trip_split(dir)?
        .into_iter()
        .filter(|(_, s)| *s == set)
        .map(|(path, _)| Ok(step_speeds(&DriveCycle::from_csv_file(path)?)))
        .collect()
}

/// The sampled speeds of the trips of one set of `dir/SPLIT.tsv` (the speeds of the cycle
/// files, one more per trip than its steps), for a [`crate::Prediction::SampleSpeed`] forecast.
///
/// # Errors
/// As [`trip_speeds`].
pub fn trip_sample_speeds(dir: impl AsRef<Path>, set: TripSet) -> Result<Vec<Vec<f64>>, EmsError> {
    trip_split(dir)?
        .into_iter()
        .filter(|(_, s)| *s == set)
        .map(|(path, _)| Ok(DriveCycle::from_csv_file(path)?.speed_m_s().to_vec()))
        .collect()
}

/// The trained speed predictors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrainedSpeed {
    /// A Markov chain over (speed, acceleration) classes: 0..40 m/s in 2 m/s bins, -4..4 m/s^2
    /// in 0.5 m/s^2 bins, the expected path.
    Markov,
    /// An AR(3) model of the speed increments with intercept.
    Arx,
    /// An AR(p) model of the speed increments with intercept, of the given order `p`.
    ArxOrder(usize),
}

/// `kind` fitted on `series` (step speeds, e.g. [`trip_speeds`] of the training trips), kept at
/// or above 0 m/s.
///
/// # Errors
/// [`EmsError::Mpc`] from the fit (too little or degenerate data).
pub fn fit_speed_predictor(
    kind: TrainedSpeed,
    series: &[Vec<f64>],
) -> Result<PredictorSpec, EmsError> {
    let series: Vec<&[f64]> = series.iter().map(Vec::as_slice).collect();
    let bounds = Bounds::new(0.0, f64::INFINITY);
    Ok(match kind {
        TrainedSpeed::Markov => PredictorSpec::Markov(MarkovChain::fit(
            Classes::new(0.0, 40.0, 20),
            Classes::new(-4.0, 4.0, 16),
            MarkovPath::Expected,
            bounds,
            &series,
        )?),
        TrainedSpeed::Arx => {
            PredictorSpec::Arx(Arx::fit(ArxSignal::Increment, 3, bounds, &series)?)
        }
        TrainedSpeed::ArxOrder(order) => {
            PredictorSpec::Arx(Arx::fit(ArxSignal::Increment, order, bounds, &series)?)
        }
    })
}

/// The root-mean-square error of the speed forecast of `prediction` on `cycle`'s step speeds,
/// m/s, for `1..=max_ahead` steps ahead (entry `i` is `i + 1` steps ahead; horizons longer than
/// the cycle are left out), replayed as the controller calls it. The request predictors that hold
/// the speed (exp-decay with [`crate::SpeedPrediction::Hold`], hold-last) are judged as a held
/// speed, the perfect preview is exact; `None` for exp-decay with
/// [`crate::SpeedPrediction::Dynamics`], whose speed follows from the predicted torque.
///
/// # Errors
/// [`EmsError::Mpc`] for a predictor that does not build or `max_ahead = 0`.
pub fn speed_forecast_rmse(
    prediction: &crate::Prediction,
    cycle: &DriveCycle,
    max_ahead: usize,
) -> Result<Option<Vec<f64>>, EmsError> {
    use crate::{Prediction, SpeedPrediction};
    let spec = match prediction {
        Prediction::Speed(spec) => spec.clone(),
        Prediction::SampleSpeed(spec)
        | Prediction::SampleSpeedScenarios { spec, .. }
        | Prediction::SampleSpeedPaths { spec, .. }
        | Prediction::SampleSpeedEmpiricalPaths { spec, .. } => {
            return Ok(Some(sample_forecast_rmse(spec, cycle, max_ahead)?));
        }
        Prediction::ExpDecay {
            speed: SpeedPrediction::Dynamics,
            ..
        } => return Ok(None),
        Prediction::PerfectPreview => PredictorSpec::PerfectPreview,
        _ => PredictorSpec::Hold,
    };
    let speeds = step_speeds(cycle);
    let mut predictor = spec.on(lifedrive_mpc::Scalar)?;
    let speed = |v: &f64| *v;
    let error =
        lifedrive_mpc::forecast_error(&mut predictor, &speeds, max_ahead, &[("speed", &speed)])?;
    Ok(Some(
        (1..=max_ahead)
            .map_while(|ahead| error.rmse(0, ahead))
            .collect(),
    ))
}

/// The RMSE of a sampled-speed forecast on `cycle`'s samples, the mean speed of the step `i`
/// steps ahead compared (the mean of two predicted samples), as [`speed_forecast_rmse`].
fn sample_forecast_rmse(
    spec: &PredictorSpec,
    cycle: &DriveCycle,
    max_ahead: usize,
) -> Result<Vec<f64>, EmsError> {
    let samples = cycle.speed_m_s();
    let means = step_speeds(cycle);
    let mut forecaster = spec.build()?;
    let history = forecaster.history().max(1);
    let mut out = vec![0.0; max_ahead + 1];
    let (mut sum, mut count) = (vec![0.0; max_ahead], vec![0usize; max_ahead]);
    for k in 0..means.len() {
        // Measured: the samples up to the end of step k; forecast: the samples after it.
        let from = (k + 1).saturating_sub(history);
        let recent = samples.get(from..=k + 1).unwrap_or_default();
        if forecaster.is_oracle() {
            for (o, v) in out.iter_mut().zip(samples.iter().skip(k + 1)) {
                *o = *v;
            }
        } else {
            forecaster.forecast(recent, &mut out);
        }
        for ahead in 1..=max_ahead {
            let Some(truth) = means.get(k + ahead) else {
                break;
            };
            let predicted = 0.5 * (out[ahead - 1].max(0.0) + out[ahead].max(0.0));
            sum[ahead - 1] += (predicted - truth).powi(2);
            count[ahead - 1] += 1;
        }
    }
    Ok(sum
        .iter()
        .zip(&count)
        .take_while(|(_, n)| **n > 0)
        .map(|(s, n)| (s / *n as f64).sqrt())
        .collect())
}
