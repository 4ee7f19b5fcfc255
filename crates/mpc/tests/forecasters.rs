//! Properties of the trained forecasters on random data: the Markov chain's rows are
//! distributions and its paths on a constant signal are constant; an ARX model of a noiseless
//! AR process is recovered; a RON spec builds the same forecaster as the code.

use lifedrive_mpc::{
    Arx, ArxSignal, Bounds, Classes, Forecaster, HoldLast, MarkovChain, MarkovPath, PredictorSpec,
    Scalar, forecast_error,
};
use proptest::prelude::*;

proptest! {
    #[test]
    fn markov_rows_sum_to_one_and_constants_stay(
        series in prop::collection::vec(prop::collection::vec(-5.0f64..30.0, 3..40), 1..4),
        bins in 1usize..12,
        inc_bins in 1usize..8,
        level in 0.0f64..25.0,
    ) {
        let refs: Vec<&[f64]> = series.iter().map(Vec::as_slice).collect();
        let values = Classes::new(0.0, 25.0, bins);
        let incs = Classes::new(-4.0, 4.0, inc_bins);
        let chain = MarkovChain::fit(values, incs, MarkovPath::Expected, Bounds::default(), &refs)
            .unwrap();
        let n = chain.classes();
        for (s, row) in chain.transition().chunks(n).enumerate() {
            let sum: f64 = row.iter().sum();
            prop_assert!((sum - 1.0).abs() < 1e-12, "row {} sums to {}", s, sum);
        }
        prop_assert!(chain.validate().is_ok());
        // Trained on a constant signal, both paths from that signal stay on it.
        let flat = vec![level; 30];
        for path in [MarkovPath::Expected, MarkovPath::MostLikely] {
            let mut c = MarkovChain::fit(values, incs, path, Bounds::default(), &[&flat]).unwrap();
            let mut out = [f64::NAN; 10];
            c.forecast(&[level, level], &mut out);
            prop_assert_eq!(out, [level; 10]);
        }
    }

    #[test]
    fn arx_recovers_a_noiseless_process(
        a1 in -0.8f64..0.8,
        c in -2.0f64..2.0,
        offset in prop_oneof![-5.0f64..-0.5, 0.5f64..5.0],
    ) {
        // Started away from its fixed point, an exact AR(1) determines its two parameters.
        let mut y = vec![c / (1.0 - a1) + offset];
        for t in 0..15 {
            y.push(c + a1 * y[t]);
        }
        let m = Arx::fit(ArxSignal::Level, 1, Bounds::default(), &[&y]).unwrap();
        prop_assert!((m.coefficients()[0] - a1).abs() < 1e-6, "{:?} vs a1 {}", m, a1);
        prop_assert!((m.intercept() - c).abs() < 1e-6, "{:?} vs c {}", m, c);
    }
}

#[test]
fn ron_spec_builds_the_fitted_model() {
    let train: Vec<f64> = (0..300)
        .map(|k| 10.0 + 5.0 * (k as f64 * 0.2).sin() + ((k * 7) % 5) as f64 * 0.1)
        .collect();
    let arx = Arx::fit(ArxSignal::Increment, 2, Bounds::new(0.0, 50.0), &[&train]).unwrap();
    let spec = PredictorSpec::Arx(arx.clone());
    let text = ron::to_string(&spec).unwrap();
    let back: PredictorSpec = ron::from_str(&text).unwrap();
    assert_eq!(back, spec);
    let mut built = back.build().unwrap();
    let mut direct = arx;
    let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
    built.forecast(&train[..3], &mut a);
    direct.forecast(&train[..3], &mut b);
    assert_eq!(a, b);
    // On its own training signal the ARX forecast beats holding the value at every step ahead.
    let read: &dyn Fn(&f64) -> f64 = &|w| *w;
    let mut p = back.on(Scalar).unwrap();
    let arx_err = forecast_error(&mut p, &train, 5, &[("v", read)]).unwrap();
    let hold_err = forecast_error(&mut HoldLast, &train, 5, &[("v", read)]).unwrap();
    for ahead in 1..=5 {
        assert!(
            arx_err.rmse(0, ahead) < hold_err.rmse(0, ahead),
            "ahead {ahead}: {:?} vs {:?}",
            arx_err.rmse(0, ahead),
            hold_err.rmse(0, ahead)
        );
    }
}
