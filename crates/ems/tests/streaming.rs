//! Streamed stage tables give the numbers of kept tables, bit for bit, for DP and MPC, across
//! block boundaries; the memory budget picks the storage, and a run that cannot fit is refused
//! before it starts.

mod common;

use common::{ems, short_cycle, wltc_head};
use lifedrive_ems::{
    Ems, EmsError, EmsResult, EmsSettings, MpcOptions, Prediction, StepRecord, StorageChoice,
    Strategy, TableStorage, Weights, paper_beta,
};

fn with(storage: StorageChoice, block: usize, budget: Option<u64>) -> Ems {
    ems()
        .with_settings(EmsSettings {
            storage,
            streaming_block_steps: block,
            memory_budget_bytes: budget,
            threads: Some(1),
            ..EmsSettings::default()
        })
        .unwrap()
}

/// Everything but the clock, the storage and the per-step records.
fn computed(r: &EmsResult) -> EmsResult {
    EmsResult {
        runtime_s: 0.0,
        tables_s: 0.0,
        steps: Vec::new(),
        storage: TableStorage::Tables,
        solve_times: r.solve_times.map(|t| lifedrive_ems::SolveTimes {
            mean_s: 0.0,
            median_s: 0.0,
            p99_s: 0.0,
            max_s: 0.0,
            ..t
        }),
        ..r.clone()
    }
}

/// Runs `strategy` in both storages (blocks of `block` steps when streaming); returns both
/// results and the streamed records.
fn both(
    strategy: &Strategy,
    weights: &Weights,
    block: usize,
    cycle: &lifedrive_powertrain::DriveCycle,
) -> (EmsResult, EmsResult, Vec<StepRecord>) {
    let kept = with(StorageChoice::Tables, block, None)
        .run_cycle(cycle, weights, strategy, None)
        .unwrap();
    let mut records = Vec::new();
    let mut sink = |r: &StepRecord| -> Result<(), EmsError> {
        records.push(*r);
        Ok(())
    };
    let streamed = with(StorageChoice::Streaming, block, None)
        .run_cycle(cycle, weights, strategy, Some(&mut sink))
        .unwrap();
    (kept, streamed, records)
}

#[test]
fn streamed_dp_is_the_kept_tables_dp_bit_for_bit() {
    let cycle = wltc_head(400);
    for beta in [0.0, paper_beta(14).unwrap()] {
        let w = Weights::beta(beta);
        // Blocks of 7 steps: 58 boundaries, the last block short.
        let (kept, streamed, records) = both(&Strategy::Dp, &w, 7, &cycle);
        assert_eq!(kept.storage, TableStorage::Tables);
        assert_eq!(streamed.storage, TableStorage::Streaming);
        assert!(streamed.steps.is_empty());
        assert_eq!(records, kept.steps);
        assert_eq!(computed(&streamed), computed(&kept));
        // And the tables path agrees with the engine's whole-cycle solve.
        let tables = ems().stage_tables(&cycle).unwrap();
        let direct = ems().dp(&tables, &w).unwrap();
        assert_eq!(direct.steps, kept.steps);
    }
}

#[test]
fn streamed_mpc_is_the_kept_tables_mpc_bit_for_bit() {
    let cycle = wltc_head(300);
    let w = Weights::beta(paper_beta(14).unwrap());
    for options in [
        MpcOptions::new(9, 1),
        MpcOptions::new(6, 3),
        MpcOptions::new(12, 1).with_prediction(Prediction::PerfectPreview),
    ] {
        // Blocks shorter and longer than the horizon.
        for block in [5, 64] {
            let (kept, streamed, records) =
                both(&Strategy::Mpc(options.clone()), &w, block, &cycle);
            assert_eq!(records, kept.steps, "{options:?}, block {block}");
            assert_eq!(computed(&streamed), computed(&kept), "{options:?}");
        }
    }
}

#[test]
fn the_budget_chooses_the_storage_and_refuses_what_cannot_fit() {
    let cycle = short_cycle();
    let plan =
        |budget| with(StorageChoice::Auto, 16, Some(budget)).memory_plan(&cycle, &Strategy::Dp);
    let roomy = plan(1 << 30).unwrap();
    assert_eq!(roomy.storage, TableStorage::Tables);
    assert!(roomy.streaming_bytes < roomy.tables_bytes);
    let tight = plan(roomy.tables_bytes - 1).unwrap();
    assert_eq!(tight.storage, TableStorage::Streaming);
    assert_eq!(tight.estimate_bytes, tight.streaming_bytes);
    match plan(tight.streaming_bytes - 1) {
        Err(EmsError::MemoryBudget {
            estimate_bytes,
            budget_bytes,
            ..
        }) => {
            assert_eq!(estimate_bytes, tight.streaming_bytes);
            assert_eq!(budget_bytes, tight.streaming_bytes - 1);
        }
        other => panic!("{other:?}"),
    }
    // The refusal comes before any work: the same error from the run.
    let e = with(StorageChoice::Auto, 16, Some(1000))
        .run_cycle(&cycle, &Weights::default(), &Strategy::Dp, None)
        .unwrap_err();
    assert!(
        e.to_string().starts_with("dp on 60 steps needs about"),
        "{e}"
    );
}

#[test]
fn a_horizon_longer_than_the_cycle_is_the_cycle_long_horizon() {
    let tables = ems().stage_tables(&short_cycle()).unwrap();
    let w = Weights::default();
    let n = tables.len();
    let long = ems()
        .mpc(&tables, &w, &MpcOptions::new(1_000_000, 1))
        .unwrap();
    let exact = ems().mpc(&tables, &w, &MpcOptions::new(n, 1)).unwrap();
    assert_eq!(computed(&long), computed(&exact));
    // A controller that cannot know the run's length refuses such a horizon up front.
    let small = with(StorageChoice::Auto, 16, Some(256 << 20));
    let e = lifedrive_ems::Speed4eController::new(&small, &w, &MpcOptions::new(1_000_000, 1), 1.0)
        .err()
        .unwrap();
    assert!(matches!(e, EmsError::MemoryBudget { .. }), "{e}");
}

#[test]
fn the_same_unfollowable_step_is_named_in_both_storages() {
    // A sprint no powertrain follows, late in the cycle, after a followable start.
    let mut v = vec![0.0; 30];
    v.extend((0..10).map(|k| 10.0 * f64::from(k)));
    v.extend([0.0; 30]);
    let grade = vec![0.0; v.len()];
    let cycle = lifedrive_powertrain::DriveCycle::from_samples("sprint", 1.0, v, grade).unwrap();
    let err = |storage| {
        with(storage, 8, None)
            .run_cycle(&cycle, &Weights::default(), &Strategy::Dp, None)
            .unwrap_err()
            .to_string()
    };
    let kept = err(StorageChoice::Tables);
    assert!(kept.contains("cannot follow"), "{kept}");
    assert_eq!(err(StorageChoice::Streaming), kept);
}
