//! The fatigue conventions as settings, the parts' static limits in the problem, root bending
//! and the Cauchy-Schwarz bound of docs/calibration.md.

mod common;

use common::{ems, rel, short_cycle, wltc_head};
use lifedrive_ems::{
    BetaScaling, Brackets, CalibrationTargets, CauchySchwarz, Conventions, Ems, EmsError,
    EmsResult, EmsSettings, FailureMode, FlankAccounting, Knobs, MinerRule, MpcOptions,
    SensitivityOptions, Shortfall, StaticConvention, StaticLimits, Weights, convention_sets, dp_on,
    sensitivity_set, with_knobs,
};
use lifedrive_powertrain::DriveCycle;
use proptest::prelude::*;

const MINERS: [MinerRule; 4] = [
    MinerRule::Original,
    MinerRule::Elementary,
    MinerRule::Haibach,
    MinerRule::IsoLongLife,
];
const STATICS: [StaticConvention; 2] = [
    StaticConvention::ProportionalToEndurance,
    StaticConvention::UnityInfluenceFactors,
];
const FLANKS: [FlankAccounting; 3] = [
    FlankAccounting::WorseFlankLife,
    FlankAccounting::WorseFlank,
    FlankAccounting::SummedFlanks,
];

fn with(conventions: Conventions, limits: StaticLimits) -> Ems {
    ems()
        .with_settings(EmsSettings {
            conventions,
            static_limits: limits,
            ..EmsSettings::default()
        })
        .unwrap()
}

/// The committed problem with a narrow pinion, so that EM2's peaks pass its static strength.
fn narrow_pinion(limits: StaticLimits) -> Ems {
    let e = with(Conventions::default(), limits);
    let k = Knobs {
        mass_kg: 2100.0,
        sun_face_width_mm: 11.177,
        pinion_face_width_mm: 2.0,
    };
    with_knobs(&e, &k).unwrap()
}

/// A hard 26-s launch (2.4 m/s^2 to 19.2 m/s): EM2 must help.
fn launch() -> DriveCycle {
    let mut v: Vec<f64> = vec![0.0, 0.0];
    v.extend((1..=8).map(|k| 2.4 * f64::from(k)));
    v.extend([19.2; 6]);
    v.extend((0..=8).rev().map(|k| 2.4 * f64::from(k)));
    let grade = vec![0.0; v.len()];
    DriveCycle::from_samples("launch", 1.0, v, grade).unwrap()
}

fn assert_within_limits(e: &Ems, r: &EmsResult) {
    for (k, s) in r.steps.iter().enumerate() {
        for (part, t) in [(e.sun(), s.em1_torque_nm), (e.pinion(), s.em2_torque_nm)] {
            let flank = part.pitting_step();
            assert!(
                flank.stress_mpa(t) <= flank.curve().static_limit_mpa(),
                "{:?} step {k}: {} flank {} > {}",
                r.strategy,
                part.name(),
                flank.stress_mpa(t),
                flank.curve().static_limit_mpa()
            );
            if let Some(root) = part.bending() {
                let st = root.step();
                assert!(
                    st.stress_mpa(t) <= st.curve().static_limit_mpa(),
                    "{:?} step {k}: {} root",
                    r.strategy,
                    part.name()
                );
            }
        }
    }
}

#[test]
fn defaults_are_the_behaviour_before_the_settings() {
    let s = EmsSettings::default();
    assert_eq!(s.conventions.miner, MinerRule::Elementary);
    assert_eq!(
        s.conventions.static_convention,
        StaticConvention::ProportionalToEndurance
    );
    assert_eq!(s.conventions.flanks, FlankAccounting::WorseFlankLife);
    assert_eq!(s.conventions.beta_scaling, BetaScaling::Raw);
    assert_eq!(s.static_limits, StaticLimits::Enforce);
    // RON: a missing field keeps its default, a given one is read.
    let s: EmsSettings = ron::from_str("(conventions: (miner: Original))").unwrap();
    assert_eq!(s.conventions.miner, MinerRule::Original);
    assert_eq!(s.em1_step_nm, 4.0);
    // Every result says which conventions it was computed under.
    let e = with(
        Conventions {
            miner: MinerRule::Haibach,
            flanks: FlankAccounting::SummedFlanks,
            ..Conventions::default()
        },
        StaticLimits::Ignore,
    );
    let t = e.stage_tables(&short_cycle()).unwrap();
    let r = e.dp(&t, &Weights::default()).unwrap();
    assert_eq!(r.conventions, e.settings().conventions);
    assert_eq!(r.static_limits, StaticLimits::Ignore);
    assert_eq!(
        e.sun().pitting_curve().k_2(),
        2.0 * e.sun().pitting_curve().k_1() - 1.0
    );
}

#[test]
fn under_miner_original_stresses_below_the_knee_add_no_damage() {
    for s in STATICS {
        let e = with(
            Conventions {
                miner: MinerRule::Original,
                static_convention: s,
                ..Conventions::default()
            },
            StaticLimits::Enforce,
        );
        let t = e.stage_tables(&wltc_head(300)).unwrap();
        let r = e.dp(&t, &Weights::beta(1e16)).unwrap();
        let mut below = 0;
        for st in &r.steps {
            if st.sun_stress_mpa < e.sun().pitting_curve().sd_mpa() {
                assert_eq!(st.sun_damage, 0.0);
                below += 1;
            }
            if st.pinion_stress_mpa < e.pinion().pitting_curve().sd_mpa() {
                assert_eq!(st.pinion_damage, 0.0);
            }
        }
        assert!(below > 100, "{below}");
        for part in [&r.sun, &r.pinion] {
            assert_eq!(part.pitting.below_knee_share, 0.0);
        }
        // Elementary Miner, same tables otherwise: damage below the knee.
        let el = with(
            Conventions {
                static_convention: s,
                ..Conventions::default()
            },
            StaticLimits::Enforce,
        );
        let t = el.stage_tables(&wltc_head(300)).unwrap();
        let r = el.dp(&t, &Weights::beta(1e16)).unwrap();
        assert!(
            r.sun.pitting.below_knee_share > 0.5,
            "{}",
            r.sun.pitting.below_knee_share
        );
    }
}

#[test]
fn no_strategy_chooses_a_control_past_a_static_limit() {
    let cycle = launch();
    let free = narrow_pinion(StaticLimits::Ignore);
    let t = free.stage_tables(&cycle).unwrap();
    let unbounded = free.dp(&t, &Weights::beta(1e2)).unwrap();
    // Without the limits the energy optimum passes the pinion's static strength: the test
    // below can fail.
    let over = unbounded
        .steps
        .iter()
        .filter(|s| free.pinion().pitting_step().is_overload(s.em2_torque_nm))
        .count();
    assert!(over > 0);
    let e = narrow_pinion(StaticLimits::Enforce);
    let t = e.stage_tables(&cycle).unwrap();
    let bound: usize = t.stages().iter().filter(|s| s.limit_bound != 0).count();
    assert!(bound > 0);
    for beta in [1e2, 1e16, 1e18] {
        let w = Weights::beta(beta);
        let runs = [
            e.dp(&t, &w).unwrap(),
            e.greedy(&t, &w).unwrap(),
            e.mpc(&t, &w, &MpcOptions::new(5, 1)).unwrap(),
        ];
        for r in &runs {
            assert_within_limits(&e, r);
            assert_eq!(r.overload_steps, 0);
            let counted = r.pinion.pitting.steps_limit_bound
                + r.pinion.bending.map_or(0, |b| b.steps_limit_bound);
            assert!(counted > 0, "{:?}", r.strategy);
        }
        // EM1 alone cannot follow the launch at all; the error names the step.
        assert!(matches!(
            e.em1_only(&t, &w),
            Err(EmsError::Unfollowable { .. })
        ));
    }
}

#[test]
fn a_cycle_that_needs_an_overload_is_an_error_or_driven_at_the_least_overload() {
    // A pinion so narrow that the launch's peak cannot be met within its strength.
    let k = Knobs {
        mass_kg: 2100.0,
        sun_face_width_mm: 3.0,
        pinion_face_width_mm: 1.0,
    };
    let strict = with_knobs(&narrow_pinion(StaticLimits::Enforce), &k).unwrap();
    match strict.stage_tables(&launch()) {
        Err(EmsError::Unfollowable {
            step,
            shortfall:
                Shortfall::StaticLimit {
                    stress_mpa,
                    limit_mpa,
                    ..
                },
            ..
        }) => {
            assert!(step > 0);
            assert!(stress_mpa > limit_mpa);
            let msg = strict.stage_tables(&launch()).unwrap_err().to_string();
            assert!(msg.starts_with(&format!("step {step} ")), "{msg}");
            assert!(msg.contains("past its static strength"), "{msg}");
        }
        other => panic!("expected a static-limit error, got {other:?}"),
    }
    let lenient = with_knobs(&narrow_pinion(StaticLimits::BestAdmissible), &k).unwrap();
    let t = lenient.stage_tables(&launch()).unwrap();
    let r = lenient.dp(&t, &Weights::beta(1e2)).unwrap();
    assert!(r.overload_steps > 0);
    assert!(r.max_overload > 1.0);
}

#[test]
fn bending_damage_matches_the_fatigue_crate() {
    let e = with(Conventions::default(), StaticLimits::Enforce);
    let t = e.stage_tables(&wltc_head(400)).unwrap();
    let r = e.dp(&t, &Weights::beta(1e16)).unwrap();
    for (part, res, sel) in [(e.sun(), &r.sun, 0usize), (e.pinion(), &r.pinion, 1usize)] {
        let mut rec = part.recorder();
        for s in &r.steps {
            let (tq, w) = if sel == 0 {
                (s.em1_torque_nm, s.em1_speed_rad_s)
            } else {
                (s.em2_torque_nm, s.em2_speed_rad_s)
            };
            rec.record(tq, w, 1.0).unwrap();
        }
        let standalone = rec.damage().bending.unwrap();
        let ours = res.bending.unwrap().damage;
        assert!(standalone.drive + standalone.coast > 0.0);
        assert!(
            rel(ours.drive, standalone.drive) < 1e-6,
            "{ours:?} {standalone:?}"
        );
        assert!(
            rel(ours.coast, standalone.coast) < 1e-6,
            "{ours:?} {standalone:?}"
        );
        let pit = rec.damage().pitting;
        assert!(rel(res.pitting.damage.drive, pit.drive) < 1e-6);
        // The part's life is the shorter of its two modes.
        let b = res.bending.unwrap();
        assert_eq!(res.life_km, res.pitting.life_km.min(b.life_km));
        let mode = if b.life_km < res.pitting.life_km {
            FailureMode::Bending
        } else {
            FailureMode::Pitting
        };
        assert_eq!(res.limiting_mode, mode);
    }
}

#[test]
fn summed_flanks_and_the_per_second_beta() {
    let cycle = short_cycle();
    let worse = with(Conventions::default(), StaticLimits::Enforce);
    let summed = with(
        Conventions {
            flanks: FlankAccounting::SummedFlanks,
            ..Conventions::default()
        },
        StaticLimits::Enforce,
    );
    let w = Weights::beta(1e2);
    let a = dp_on(&worse, &cycle, &w).unwrap();
    let b = dp_on(&summed, &cycle, &w).unwrap();
    // Same optimum at a negligible beta: the summed life is shorter.
    assert_eq!(a.battery_energy_j, b.battery_energy_j);
    assert!(rel(b.sun.life_km, a.distance_km / a.sun.damage.total()) < 1e-12);
    assert!(b.sun.life_km < a.sun.life_km);
    // On 1 s steps the per-second beta is the raw one.
    let per_s = with(
        Conventions {
            beta_scaling: BetaScaling::PerSecond,
            ..Conventions::default()
        },
        StaticLimits::Enforce,
    );
    let w = Weights::beta(1e17);
    let raw = dp_on(&worse, &cycle, &w).unwrap();
    let scaled = dp_on(&per_s, &cycle, &w).unwrap();
    assert_eq!(raw.fatigue_term, scaled.fatigue_term);
    assert_eq!(raw.objective_j, scaled.objective_j);
}

#[test]
fn the_worse_flank_cost_balances_flank_by_flank() {
    let f = FlankAccounting::WorseFlank;
    assert_eq!(f.step_term(3.0, 1.0, 1.0, 1.0), 4.0);
    assert_eq!(f.step_term(3.0, 1.0, 1.0, -1.0), 10.0);
    assert_eq!(
        FlankAccounting::SummedFlanks.step_term(3.0, 1.0, 1.0, -1.0),
        4.0
    );
    assert_eq!(
        FlankAccounting::WorseFlankLife.step_term(3.0, -1.0, 1.0, 1.0),
        4.0
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, .. ProptestConfig::default() })]

    /// Cauchy-Schwarz over the moving steps: sum_k dd_k^2 >= (sum_k dd_k)^2 / n, for every DP
    /// result, any beta, cycle and conventions.
    #[test]
    fn cauchy_schwarz_bound_holds_for_every_dp_result(
        log_beta in 0.0f64..21.0,
        head in 30usize..120,
        miner in 0usize..4,
        stat in 0usize..2,
        flanks in 0usize..3,
    ) {
        let e = with(
            Conventions {
                miner: MINERS[miner],
                static_convention: STATICS[stat],
                flanks: FLANKS[flanks],
                ..Conventions::default()
            },
            StaticLimits::Enforce,
        );
        let t = e.stage_tables(&wltc_head(head)).unwrap();
        let r = e.dp(&t, &Weights::beta(10f64.powf(log_beta))).unwrap();
        let cs = CauchySchwarz::of(&r);
        prop_assert!(cs.moving_steps <= head);
        prop_assert!(cs.holds(), "{cs:?}");
    }
}

#[test]
fn recalibration_under_each_set_hits_its_targets_or_names_the_reason() {
    // Targets from known knobs on a short cycle under each set (reachable by construction),
    // and one set of targets out of reach (a life no face width in the bracket gives).
    let cycle = short_cycle();
    let truth = Knobs {
        mass_kg: 1800.0,
        sun_face_width_mm: 10.0,
        pinion_face_width_mm: 8.0,
    };
    for (i, c) in convention_sets().into_iter().enumerate() {
        let e = with(c, StaticLimits::Enforce);
        let r = dp_on(
            &with_knobs(&e, &truth).unwrap(),
            &cycle,
            &Weights::beta(1e2),
        )
        .unwrap();
        let options = SensitivityOptions {
            targets: CalibrationTargets {
                beta: 1e2,
                energy_kwh_per_100km: r.energy_kwh_per_100km,
                service_life_km: r.sun.life_km,
                damage_ratio: r.damage_ratio,
                relative_tolerance: 1e-4,
            },
            brackets: Brackets::default(),
            ..SensitivityOptions::default()
        };
        let o = sensitivity_set(&e, &cycle, c, &options).unwrap();
        let finite = r.damage_ratio.is_finite() && r.sun.life_km.is_finite();
        if finite {
            assert!(
                o.calibration.reached,
                "{}: {:?}",
                c.label(),
                o.calibration.misses
            );
            assert!(
                rel(o.calibration.knobs.sun_face_width_mm, 10.0) < 1e-2,
                "{}: {:?}",
                c.label(),
                o.calibration.knobs
            );
        } else {
            assert!(!o.calibration.misses.is_empty(), "{}", c.label());
        }
        assert!(o.cauchy_schwarz_holds);
        if i % 4 != 0 {
            // The unreachable target once per Miner variant.
            continue;
        }
        let mut far = options.clone();
        far.targets.service_life_km = 1e30;
        let o = sensitivity_set(&e, &cycle, c, &far).unwrap();
        assert!(!o.calibration.reached);
        assert!(
            o.calibration
                .misses
                .iter()
                .any(|m| m.contains("st1_sun.face_width_mm") || m.contains("service life")),
            "{}: {:?}",
            c.label(),
            o.calibration.misses
        );
    }
}

/// The stage tables with their build bookkeeping cleared, for comparing how they were made.
fn contents(t: &lifedrive_ems::StageTables) -> Vec<lifedrive_ems::Stage> {
    t.stages().to_vec()
}

#[test]
fn reassessed_operating_tables_equal_tables_built_afresh() {
    // One map evaluation serves other face widths, conventions and limit settings, bit for bit.
    let base = narrow_pinion(StaticLimits::Ignore);
    let points = base.operating_tables(&launch()).unwrap();
    let mut compared = 0;
    for limits in [
        StaticLimits::Ignore,
        StaticLimits::Enforce,
        StaticLimits::BestAdmissible,
    ] {
        for (miner, flanks) in [
            (MinerRule::Elementary, FlankAccounting::WorseFlankLife),
            (MinerRule::Original, FlankAccounting::SummedFlanks),
        ] {
            for (sun, pinion) in [(11.177, 2.0), (3.0, 1.0), (11.177, 6.187)] {
                let conventions = Conventions {
                    miner,
                    flanks,
                    ..Conventions::default()
                };
                let e = with_knobs(
                    &with(conventions, limits),
                    &Knobs {
                        mass_kg: 2100.0,
                        sun_face_width_mm: sun,
                        pinion_face_width_mm: pinion,
                    },
                )
                .unwrap();
                match (e.stage_tables(&launch()), e.assess(&points)) {
                    (Ok(fresh), Ok(again)) => {
                        assert_eq!(
                            contents(&fresh),
                            contents(&again),
                            "{limits:?} {sun} {pinion}"
                        );
                        assert_eq!(again.layout(), fresh.layout());
                        compared += 1;
                    }
                    (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
                    (a, b) => panic!("built afresh: {a:?}; reassessed: {b:?}"),
                }
            }
        }
    }
    assert!(compared >= 12, "{compared}");
    // Operating tables of another mass are refused, not silently reused.
    let heavier = with_knobs(
        &base,
        &Knobs {
            mass_kg: 2300.0,
            sun_face_width_mm: 11.177,
            pinion_face_width_mm: 2.0,
        },
    )
    .unwrap();
    let err = heavier.assess(&points).unwrap_err().to_string();
    assert!(err.contains("another powertrain"), "{err}");
}
