//! DP, the beta sweep, the accumulated DP and MPC give the same bits on 1, 2 and 4 threads
//! (`EmsSettings::threads`), and every result records the count it ran with.

mod common;

use common::{ems, short_tables};
use lifedrive_ems::{
    AccumulatedSettings, DpSweep, Ems, EmsResult, EmsSettings, MpcOptions, Weights, paper_beta,
};

/// Everything a run computes, without what depends on the clock or the thread count.
fn computed(r: &EmsResult) -> EmsResult {
    EmsResult {
        runtime_s: 0.0,
        tables_s: 0.0,
        solve_times: None,
        threads: 0,
        ..r.clone()
    }
}

/// Every strategy with a DP inside, on `threads` threads.
fn runs(threads: usize) -> Vec<EmsResult> {
    let e: Ems = ems()
        .with_settings(EmsSettings {
            threads: Some(threads),
            ..EmsSettings::default()
        })
        .unwrap();
    let tables = short_tables();
    let betas = [0.0, paper_beta(1).unwrap(), paper_beta(14).unwrap()];
    let mut out = e.dp_sweep(tables, &betas, &Weights::default()).unwrap();
    let mut sweep = DpSweep::with_threads(tables, Some(threads)).unwrap();
    assert_eq!(sweep.threads(), threads);
    for &beta in &betas {
        out.push(sweep.solve(&e, &Weights::beta(beta)).unwrap());
    }
    let w14 = Weights::beta(paper_beta(14).unwrap());
    out.push(e.dp(tables, &w14).unwrap());
    let accumulated = AccumulatedSettings {
        grid_points: 61,
        ..AccumulatedSettings::default()
    };
    out.push(e.dp_accumulated(tables, &w14, &accumulated).unwrap());
    for (m_p, m_c) in [(1, 1), (5, 1), (9, 2)] {
        out.push(e.mpc(tables, &w14, &MpcOptions::new(m_p, m_c)).unwrap());
    }
    for r in &out {
        assert_eq!(r.threads, threads, "{:?} records its threads", r.strategy);
    }
    out
}

#[test]
fn one_two_and_four_threads_give_the_same_bits() {
    let serial: Vec<EmsResult> = runs(1).iter().map(computed).collect();
    for threads in [2, 4] {
        let parallel: Vec<EmsResult> = runs(threads).iter().map(computed).collect();
        assert_eq!(serial.len(), parallel.len());
        for (s, p) in serial.iter().zip(&parallel) {
            assert_eq!(
                s.objective_j.to_bits(),
                p.objective_j.to_bits(),
                "{:?} beta {} on {threads} threads",
                s.strategy,
                s.beta
            );
            assert_eq!(
                s, p,
                "{:?} beta {} on {threads} threads",
                s.strategy, s.beta
            );
        }
    }
}

/// The stage tables of 600 s of WLTC (three chunks of 200 stages on 4 threads, two on 2) are
/// the same bits on any thread count, and so is a sweep with more weights than threads.
#[test]
fn stage_tables_and_sweeps_split_over_threads_give_the_same_bits() {
    let cycle = common::wltc_head(600);
    let betas: Vec<f64> = (0..7).map(|p| paper_beta(p * 3).unwrap()).collect();
    let on = |threads: usize| {
        ems()
            .with_settings(EmsSettings {
                threads: Some(threads),
                ..EmsSettings::default()
            })
            .unwrap()
    };
    let at = |threads: usize| {
        let e = on(threads);
        let tables = e.stage_tables(&cycle).unwrap();
        let sweep: Vec<EmsResult> = e
            .dp_sweep(&tables, &betas, &Weights::default())
            .unwrap()
            .iter()
            .map(computed)
            .collect();
        (tables, sweep)
    };
    let (t1, s1) = at(1);
    assert_eq!(t1.len(), 600);
    for threads in [2, 4] {
        let (t, s) = at(threads);
        assert_eq!(t.operating_points(), t1.operating_points());
        assert_eq!(t.stages(), t1.stages(), "tables on {threads} threads");
        assert_eq!(s, s1, "sweep on {threads} threads");
    }
    // An error is the first step's, whatever the split: two steps no motor can follow, in
    // different chunks on 2 and 4 threads.
    let mut v = cycle.speed_m_s().to_vec();
    for k in [250, 450] {
        v[k + 1] = v[k] + 9.0;
    }
    let bad = lifedrive_powertrain::DriveCycle::from_samples("bad", 1.0, v, cycle.grade().to_vec())
        .unwrap();
    for threads in [1, 2, 4] {
        let err = on(threads).stage_tables(&bad).unwrap_err();
        assert!(
            matches!(err, lifedrive_ems::EmsError::Unfollowable { step: 250, .. }),
            "{threads} threads: {err:?}"
        );
    }
}

#[test]
fn zero_threads_is_refused_naming_the_field() {
    let bad = EmsSettings {
        threads: Some(0),
        ..EmsSettings::default()
    };
    let e = ems().with_settings(bad).map(|_| ()).unwrap_err();
    assert!(e.to_string().contains("`threads` = 0"), "{e}");
    let e = DpSweep::with_threads(short_tables(), Some(0))
        .map(|_| ())
        .unwrap_err();
    assert!(e.to_string().contains("`threads` = 0"), "{e}");
    let text = "(em1_step_nm: 4.0, threads: Some(0))";
    let e = EmsSettings::from_ron_str(text, std::path::Path::new("s.ron")).unwrap_err();
    assert!(e.to_string().contains("s.ron:1:"), "{e}");
}

#[test]
fn threads_are_read_from_ron_and_default_to_the_ambient_pool() {
    let s = EmsSettings::from_ron_str("(threads: Some(3))", std::path::Path::new("s.ron")).unwrap();
    assert_eq!(s.threads, Some(3));
    assert_eq!(s.resolved_threads(), 3);
    let d = EmsSettings::from_ron_str("()", std::path::Path::new("s.ron")).unwrap();
    assert_eq!(d.threads, None);
    assert!(d.resolved_threads() >= 1);
}

#[test]
fn the_sensitivity_study_gives_the_same_outcomes_in_order_on_one_and_two_threads() {
    use lifedrive_ems::{SensitivityOptions, convention_sets, sensitivity, sensitivity_threads};
    // Three sets on the short cycle: the second thread takes the middle one.
    let sets: Vec<_> = convention_sets().into_iter().step_by(5).take(3).collect();
    let cycle = common::short_cycle();
    let options = SensitivityOptions::default();
    let on = |threads: usize| {
        let e = ems()
            .with_settings(EmsSettings {
                threads: Some(threads),
                ..EmsSettings::default()
            })
            .unwrap();
        assert_eq!(sensitivity_threads(&e, sets.len()), threads);
        sensitivity(&e, &cycle, &sets, &options).unwrap()
    };
    let serial = on(1);
    let parallel = on(2);
    assert_eq!(serial.len(), sets.len());
    for ((s, p), c) in serial.iter().zip(&parallel).zip(&sets) {
        assert_eq!(s.conventions, *c, "in the order of the sets");
        // Debug text, so that a NaN gain (an infinite life at both weights) compares equal.
        assert_eq!(format!("{s:?}"), format!("{p:?}"), "{}", c.label());
    }
}
