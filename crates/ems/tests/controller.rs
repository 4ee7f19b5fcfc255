//! The Speed4E controller stepped by hand against the replay of `Ems::mpc`.

mod common;

use common::{ems, short_cycle, short_tables};
use lifedrive_ems::{
    EmsError, EmsResult, MpcOptions, Prediction, Speed4eController, SpeedPrediction, StrategyKind,
    Weights, paper_beta,
};

/// The result without what depends on the clock (runtime, solve times).
fn untimed(mut r: EmsResult) -> EmsResult {
    r.runtime_s = 0.0;
    r.solve_times = None;
    r
}

/// Drives a controller over the short cycle by hand: one step per cycle step, the measured
/// step only. The controls and the evaluated result.
fn by_hand(weights: &Weights, options: &MpcOptions) -> (Vec<usize>, EmsResult, u64) {
    let cycle = short_cycle();
    let e = ems();
    let mut controller = Speed4eController::new(e, weights, options, cycle.step_s()).unwrap();
    controller.start(Some(cycle.step_count())).unwrap();
    let mut controls = Vec::new();
    let mut evaluations = 0;
    let mut fallbacks = 0;
    for (k, step) in cycle.steps().enumerate() {
        let command = controller.step(&step).unwrap();
        assert_eq!(command.step, k);
        assert_eq!(command.gear, controller.gear());
        let layout = controller.layout();
        assert_eq!(command.gear, layout.gear(command.control));
        controls.push(command.control);
        evaluations += command.evaluations;
        fallbacks += usize::from(command.fallback().is_some());
    }
    let tables = short_tables();
    let mut result = e
        .evaluate(tables, &controls, weights, StrategyKind::Mpc, 0.0, 0)
        .unwrap();
    result.fallbacks = fallbacks;
    (controls, result, evaluations)
}

#[test]
fn stepping_by_hand_equals_the_replay_bit_for_bit() {
    let weights = Weights::beta(paper_beta(14).unwrap());
    for options in [
        MpcOptions::new(9, 1),
        MpcOptions::new(5, 2),
        MpcOptions::new(4, 1).with_prediction(Prediction::HoldLast),
        MpcOptions::new(6, 1).with_prediction(Prediction::ExpDecay {
            table: lifedrive_ems::DecayTable::paper(),
            speed: SpeedPrediction::Dynamics,
        }),
    ] {
        let replay = ems().mpc(short_tables(), &weights, &options).unwrap();
        let (controls, result, _) = by_hand(&weights, &options);
        let replayed: Vec<usize> = replay.steps.iter().map(|s| s.control).collect();
        assert_eq!(controls, replayed, "{options:?}");
        let mut expected = untimed(replay);
        expected.evaluations = 0;
        assert_eq!(untimed(result), expected, "{options:?}");
    }
}

#[test]
fn the_em1_torque_command_is_the_tables_entry() {
    let weights = Weights::default();
    let cycle = short_cycle();
    let tables = short_tables();
    let mut controller =
        Speed4eController::new(ems(), &weights, &MpcOptions::new(3, 1), cycle.step_s()).unwrap();
    controller.start(None).unwrap();
    for (step, stage) in cycle.steps().zip(tables.stages()) {
        let command = controller.step(&step).unwrap();
        assert_eq!(
            command.em1_torque_nm,
            stage.entries[command.control].em1_torque_nm
        );
        assert!(command.solve_s >= 0.0);
        assert!(command.horizon >= 1);
    }
}

#[test]
fn a_perfect_preview_controller_cannot_be_stepped_causally() {
    let cycle = short_cycle();
    let options = MpcOptions::new(3, 1).with_prediction(Prediction::PerfectPreview);
    let mut controller =
        Speed4eController::new(ems(), &Weights::default(), &options, cycle.step_s()).unwrap();
    controller.start(None).unwrap();
    let first = cycle.step(0).unwrap();
    assert!(matches!(controller.step(&first), Err(EmsError::Mpc(_))));
}

#[test]
fn an_unfollowable_step_names_the_step() {
    let cycle = short_cycle();
    let mut controller =
        Speed4eController::new(ems(), &Weights::default(), &MpcOptions::new(3, 1), 1.0).unwrap();
    controller.start(None).unwrap();
    controller.step(&cycle.step(0).unwrap()).unwrap();
    let mut impossible = cycle.step(20).unwrap();
    impossible.acceleration_m_s2 = 40.0;
    let message = controller.step(&impossible).unwrap_err().to_string();
    assert!(message.starts_with("step 1 "), "{message}");
}
