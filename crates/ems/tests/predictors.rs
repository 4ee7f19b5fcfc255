//! Speed predictors in the Speed4E strategy: the written-down split, trained predictors fitted
//! on the training trips only, and the stepped controller against the replay.

mod common;

use std::collections::BTreeSet;

use common::{ems, root, short_cycle, short_tables};
use lifedrive_ems::{
    MpcOptions, Prediction, Speed4eController, TrainedSpeed, TripSet, Weights, fit_speed_predictor,
    paper_beta, trip_speeds, trip_split,
};
use lifedrive_mpc::{Bounds, PredictorSpec};

fn real() -> String {
    format!("{}/cycles/real", root())
}

#[test]
fn training_and_test_trips_share_no_trip_and_no_vehicle() {
    let split = trip_split(real()).unwrap();
    let of = |set| -> BTreeSet<_> {
        split
            .iter()
            .filter(|(_, s)| *s == set)
            .map(|(p, _)| p.clone())
            .collect()
    };
    let (train, test) = (of(TripSet::Train), of(TripSet::Test));
    assert_eq!((train.len(), test.len()), (35, 20));
    assert!(train.is_disjoint(&test));
    // The file names carry the vehicle: cmap_<vehicle>_<date>_<piece>.csv.
    let vehicle = |p: &std::path::PathBuf| {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        name.rsplitn(3, '_').nth(2).unwrap().to_owned()
    };
    let train_cars: BTreeSet<_> = train.iter().map(vehicle).collect();
    let test_cars: BTreeSet<_> = test.iter().map(vehicle).collect();
    assert!(
        train_cars.is_disjoint(&test_cars),
        "{train_cars:?} {test_cars:?}"
    );
}

/// Steps a controller by hand over the short cycle: its controls.
fn by_hand(weights: &Weights, options: &MpcOptions) -> Vec<usize> {
    let cycle = short_cycle();
    let mut c = Speed4eController::new(ems(), weights, options, cycle.step_s()).unwrap();
    c.start(Some(cycle.step_count())).unwrap();
    cycle.steps().map(|s| c.step(&s).unwrap().control).collect()
}

#[test]
fn speed_predictors_drive_the_strategy_and_step_like_the_replay() {
    let train = trip_speeds(real(), TripSet::Train).unwrap();
    let specs = [
        PredictorSpec::ConstantAcceleration {
            bounds: Bounds::new(0.0, f64::INFINITY),
        },
        PredictorSpec::DecayingAcceleration {
            time_constant_s: 3.0,
            step_s: 1.0,
            bounds: Bounds::new(0.0, f64::INFINITY),
        },
        fit_speed_predictor(TrainedSpeed::Markov, &train).unwrap(),
        fit_speed_predictor(TrainedSpeed::Arx, &train).unwrap(),
    ];
    let weights = Weights::beta(paper_beta(14).unwrap());
    let dp = ems().dp(short_tables(), &weights).unwrap();
    for spec in specs {
        let options = MpcOptions::new(6, 1).with_prediction(Prediction::Speed(spec.clone()));
        let replay = ems().mpc(short_tables(), &weights, &options).unwrap();
        let replayed: Vec<usize> = replay.steps.iter().map(|s| s.control).collect();
        assert_eq!(by_hand(&weights, &options), replayed, "{}", spec.name());
        assert!(replay.objective_j >= dp.objective_j, "{}", spec.name());
    }
}

#[test]
fn a_speed_preview_is_the_perfect_preview() {
    let weights = Weights::default();
    let preview = |p| {
        ems()
            .mpc(
                short_tables(),
                &weights,
                &MpcOptions::new(5, 1).with_prediction(p),
            )
            .unwrap()
            .objective_j
    };
    assert_eq!(
        preview(Prediction::Speed(PredictorSpec::PerfectPreview)),
        preview(Prediction::PerfectPreview)
    );
}

#[test]
fn a_speed_prediction_reads_from_ron() {
    let options: MpcOptions = ron::from_str(
        "(prediction_horizon: 4, prediction: Speed(ConstantAcceleration(bounds: (min: 0.0))))",
    )
    .unwrap();
    assert!(matches!(
        options.prediction,
        Prediction::Speed(PredictorSpec::ConstantAcceleration { .. })
    ));
    options.validate().unwrap();
}

#[test]
fn the_speed_forecast_error_is_zero_for_the_preview_and_grows_ahead_for_hold() {
    let cycle = short_cycle();
    let preview =
        lifedrive_ems::speed_forecast_rmse(&Prediction::PerfectPreview, &cycle, 5).unwrap();
    assert_eq!(preview, Some(vec![0.0; 5]));
    let hold = lifedrive_ems::speed_forecast_rmse(&Prediction::HoldLast, &cycle, 5)
        .unwrap()
        .unwrap();
    assert_eq!(hold.len(), 5);
    assert!(
        hold[0] > 0.0 && hold.windows(2).all(|w| w[0] < w[1]),
        "{hold:?}"
    );
}
