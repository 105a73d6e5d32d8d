//! Tests of the trajectory generator and the pipeline.

use proptest::prelude::*;

use super::invariants::{InvariantChecker, Tolerance};
use super::trajectory::{PlanKind, Synchronisation, TrajectoryGenerator};
use crate::limits::JointLimits;

const DT: f64 = 1e-3;

fn limits(min: f64, max: f64, vel: f64, acc: f64, jerk: f64) -> JointLimits {
    JointLimits { min, max, max_vel: vel, max_acc: acc, max_jerk: jerk }
}

fn arm_limits() -> Vec<JointLimits> {
    (0..7).map(|i| limits(-2.0 - 0.1 * i as f64, 2.0, 1.5 + 0.1 * i as f64, 8.0, 80.0)).collect()
}

/// Steps `generator` `n` times, checking every row; returns the rows' final time.
#[track_caller]
fn run_checked(generator: &mut TrajectoryGenerator, checker: &mut InvariantChecker, t: &mut f64, n: usize) {
    for _ in 0..n {
        *t += DT;
        let s = generator.step();
        if let Err(v) = checker.check(*t, &s.pos, &s.vel, &s.acc) {
            panic!("{v}");
        }
    }
}

#[test]
fn reaches_target_time_synchronised() {
    let lim = arm_limits();
    let mut g = TrajectoryGenerator::new(DT, lim.clone(), Synchronisation::Time, &[0.0; 7]).unwrap();
    let target = [1.0, -0.5, 0.2, 0.0, 1.5, -1.9, 0.3];
    let outcome = g.set_target(&target);
    assert!(outcome.replanned && !outcome.clamped && !outcome.refused);
    let mut checker = InvariantChecker::new(lim, DT, Tolerance::default());
    let mut t = 0.0;
    checker.check(t, &g.state().pos, &g.state().vel, &g.state().acc).unwrap();
    let mut arrival = [None; 7];
    for k in 1..5000 {
        run_checked(&mut g, &mut checker, &mut t, 1);
        for (idx, a) in arrival.iter_mut().enumerate() {
            if a.is_none() && (g.state().pos[idx] - target[idx]).abs() < 1e-9 && g.state().vel[idx] == 0.0 {
                *a = Some(k);
            }
        }
    }
    assert_eq!(g.plan_kind(), None);
    for (idx, q) in target.iter().enumerate() {
        assert!((g.state().pos[idx] - q).abs() < 1e-9, "joint {idx}");
    }
    // Time synchronisation: every moving joint arrives in the same control period.
    let moving: Vec<usize> = (0..7).filter(|i| target[*i] != 0.0).map(|i| arrival[i].unwrap()).collect();
    assert!(moving.iter().all(|k| *k == moving[0]), "{moving:?}");
}

#[test]
fn target_beyond_limit_at_speed_stops_inside() {
    let lim = vec![limits(-1.0, 1.0, 2.0, 5.0, 50.0)];
    let mut g = TrajectoryGenerator::new(DT, lim.clone(), Synchronisation::Time, &[-1.0]).unwrap();
    let mut checker = InvariantChecker::new(lim, DT, Tolerance::default());
    let mut t = 0.0;
    // A target far beyond the upper limit: clamped, and the motion must brake in time.
    assert!(g.set_target(&[50.0]).clamped);
    run_checked(&mut g, &mut checker, &mut t, 700);
    assert!(g.state().vel[0] > 1.5, "should be fast by now: {:?}", g.state());
    // Keep pushing the target towards and past the limit while moving at speed.
    for k in 0..3000 {
        g.set_target(&[0.9 + 1e-3 * k as f64]);
        run_checked(&mut g, &mut checker, &mut t, 1);
    }
    assert!(g.state().pos[0] <= 1.0);
    assert!((g.state().pos[0] - 1.0).abs() < 1e-6);
}

#[test]
fn stop_is_smooth_and_at_rest() {
    let lim = arm_limits();
    let mut g = TrajectoryGenerator::new(DT, lim.clone(), Synchronisation::Time, &[0.0; 7]).unwrap();
    let mut checker = InvariantChecker::new(lim, DT, Tolerance::default());
    let mut t = 0.0;
    g.set_target(&[1.9; 7]);
    run_checked(&mut g, &mut checker, &mut t, 400);
    assert!(g.stop());
    assert_eq!(g.plan_kind(), Some(PlanKind::Stop));
    run_checked(&mut g, &mut checker, &mut t, 2000);
    assert!(g.state().is_at_rest());
    assert!(g.state().pos.iter().all(|q| *q < 1.9), "stopped before the old target: {:?}", g.state().pos);
    // Resume from rest without a jump.
    g.set_target(&[0.0; 7]);
    run_checked(&mut g, &mut checker, &mut t, 4000);
    assert!(g.state().pos.iter().all(|q| q.abs() < 1e-9));
}

#[test]
fn serde_round_trip_continues_bit_for_bit() {
    let lim = arm_limits();
    let mut g = TrajectoryGenerator::new(DT, lim, Synchronisation::Time, &[0.0; 7]).unwrap();
    g.set_target(&[1.0, -1.0, 0.5, 0.3, -0.2, 0.1, 1.2]);
    for _ in 0..123 {
        g.step();
    }
    let json = serde_json::to_string(&g).unwrap();
    let mut restored: TrajectoryGenerator = serde_json::from_str(&json).unwrap();
    let mut cloned = g.clone();
    for _ in 0..2000 {
        let a = g.step().clone();
        assert_eq!(&a, restored.step());
        assert_eq!(&a, cloned.step());
    }
}

#[test]
fn rejects_bad_construction() {
    let lim = arm_limits();
    assert!(TrajectoryGenerator::new(0.0, lim.clone(), Synchronisation::Time, &[0.0; 7]).is_err());
    assert!(TrajectoryGenerator::new(DT, lim.clone(), Synchronisation::Time, &[0.0; 6]).is_err());
    assert!(TrajectoryGenerator::new(DT, lim, Synchronisation::Time, &[f64::NAN; 7]).is_err());
    assert!(
        TrajectoryGenerator::new(DT, vec![limits(1.0, -1.0, 1.0, 1.0, 1.0)], Synchronisation::Time, &[0.0]).is_err()
    );
}

/// One command of a random stream fed to a generator.
#[derive(Debug, Clone)]
enum Command {
    Target(Vec<f64>),
    TargetVel(Vec<f64>, Vec<f64>),
    Track(Vec<f64>, Vec<f64>),
    Stop,
    Steps(usize),
}

fn garbage_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -3.0..3.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => -1e9..1e9f64,
        1 => Just(f64::MAX),
    ]
}

fn command(n: usize) -> impl Strategy<Value = Command> {
    prop_oneof![
        4 => proptest::collection::vec(garbage_value(), n).prop_map(Command::Target),
        4 => (proptest::collection::vec(garbage_value(), n), proptest::collection::vec(garbage_value(), n))
            .prop_map(|(q, v)| Command::TargetVel(q, v)),
        4 => (proptest::collection::vec(garbage_value(), n), proptest::collection::vec(garbage_value(), n))
            .prop_map(|(q, v)| Command::Track(q, v)),
        1 => Just(Command::Stop),
        4 => (1usize..60).prop_map(Command::Steps),
    ]
}

fn joint_limits() -> impl Strategy<Value = JointLimits> {
    (-3.0..0.5f64, 0.01..4.0f64, 0.1..5.0f64, 0.5..50.0f64, 5.0..2000.0f64)
        .prop_map(|(min, span, vel, acc, jerk)| limits(min, min + span, vel, acc, jerk))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, rng_seed: proptest::test_runner::RngSeed::Fixed(5), ..ProptestConfig::default() })]

    /// The safety invariants hold for any stream of targets, including garbage, for either synchronisation.
    #[test]
    fn invariants_hold_for_any_target_stream(
        lim in proptest::collection::vec(joint_limits(), 1..8),
        sync in prop_oneof![Just(Synchronisation::Time), Just(Synchronisation::Independent)],
        commands in proptest::collection::vec(command(8), 1..60),
        coast in prop_oneof![Just(0.0), 0.0..0.05f64],
        horizon in prop_oneof![Just(0.0), 0.0..0.05f64],
    ) {
        let n = lim.len();
        let initial: Vec<f64> = lim.iter().map(|l| l.mid()).collect();
        let mut g = TrajectoryGenerator::new(DT, lim.clone(), sync, &initial).unwrap();
        g.set_coast_s(coast);
        let mut checker = InvariantChecker::new(lim, DT, Tolerance::default());
        let mut t = 0.0;
        checker.check(t, &g.state().pos, &g.state().vel, &g.state().acc).unwrap();
        for c in commands {
            match c {
                Command::Target(v) => { g.set_target(&v[..n]); }
                Command::TargetVel(q, v) => { g.set_target_with_velocity(&q[..n], &v[..n]); }
                Command::Track(q, v) => { g.track(&q[..n], &v[..n], horizon); }
                Command::Stop => { g.stop(); }
                Command::Steps(k) => {
                    for _ in 0..k {
                        t += DT;
                        let s = g.step();
                        if let Err(v) = checker.check(t, &s.pos, &s.vel, &s.acc) {
                            return Err(TestCaseError::fail(v.to_string()));
                        }
                    }
                }
            }
            // One step after every command, so that retargeting every period is covered too.
            t += DT;
            let s = g.step();
            if let Err(v) = checker.check(t, &s.pos, &s.vel, &s.acc) {
                return Err(TestCaseError::fail(v.to_string()));
            }
        }
    }
}

#[test]
fn velocity_target_passes_through_and_then_stops() {
    let lim = vec![limits(-1.0, 1.0, 2.0, 10.0, 200.0)];
    let mut g = TrajectoryGenerator::new(DT, lim.clone(), Synchronisation::Time, &[0.0]).unwrap();
    g.set_coast_s(0.015);
    let mut checker = InvariantChecker::new(lim, DT, Tolerance::default());
    let mut t = 0.0;
    // A ramp target q = 0.5·t, sent at 100 Hz with its velocity, from rest: the generator catches up, then
    // follows it closely.
    let mut worst_late = 0.0f64;
    for k in 0..100 {
        let tk = k as f64 * 0.01;
        g.track(&[0.5 * tk], &[0.5], 0.01);
        for i in 0..10 {
            run_checked(&mut g, &mut checker, &mut t, 1);
            if k > 80 {
                let truth = 0.5 * (tk + (i + 1) as f64 * DT);
                worst_late = worst_late.max((g.state().pos[0] - truth).abs());
            }
        }
    }
    // After the start-up transient the lag is about a millisecond (measured 0.6 mrad at 0.5 rad/s).
    assert!(worst_late < 1.5e-3, "tracking error on a ramp {worst_late}");
    // No more targets: it stops, inside the limits, and comes to rest.
    run_checked(&mut g, &mut checker, &mut t, 2000);
    assert!(g.state().is_at_rest());
    // A fast target velocity towards a near limit is reduced so that the stop stays inside.
    g.set_target_with_velocity(&[0.99], &[2.0]);
    run_checked(&mut g, &mut checker, &mut t, 3000);
    assert!(g.state().is_at_rest() && g.state().pos[0] <= 1.0);
}
