//! Tests of the clutch: its transitions, the fist gesture, and a pipeline through it (re-anchoring, the hold, the
//! latched stop).

use super::*;
use crate::frame::{GloveData, N_FINGERS};
use crate::hand::HandModel;
use crate::pipeline::calibration::{NOMINAL_HAND_ORIENTATION, NOMINAL_OPERATOR_ARM_M, NOMINAL_OPERATOR_SHOULDER};
use crate::pipeline::invariants::{InvariantChecker, Tolerance};
use crate::pipeline::{PipelineConfig, RowStatus};
use crate::robot::Robot;

#[derive(Debug, Clone, Copy)]
enum Input {
    Engage(bool),
    Stop,
    Reset,
}

#[test]
fn transitions_follow_the_table() {
    use EngageState::*;
    use Input::*;
    // (inputs, the transition of each, the state after each).
    let cases: &[(&[Input], &[Transition], &[EngageState])] = &[
        (&[Engage(true)], &[Transition::None], &[Engaged]),
        (&[Engage(false), Engage(false)], &[Transition::Disengaged, Transition::None], &[Disengaged, Disengaged]),
        (&[Engage(false), Engage(true)], &[Transition::Disengaged, Transition::Engaged], &[Disengaged, Engaged]),
        (
            &[Stop, Engage(true), Engage(false)],
            &[Transition::Stopped, Transition::Refused, Transition::Refused],
            &[Stopped, Stopped, Stopped],
        ),
        (
            &[Stop, Stop, Reset, Reset],
            &[Transition::Stopped, Transition::None, Transition::Reset, Transition::None],
            &[Stopped, Stopped, Disengaged, Disengaged],
        ),
        (&[Reset], &[Transition::None], &[Engaged]),
        (
            &[Stop, Reset, Engage(true)],
            &[Transition::Stopped, Transition::Reset, Transition::Engaged],
            &[Stopped, Disengaged, Engaged],
        ),
        (
            &[Engage(false), Stop, Reset],
            &[Transition::Disengaged, Transition::Stopped, Transition::Reset],
            &[Disengaged, Stopped, Disengaged],
        ),
    ];
    for (inputs, transitions, states) in cases {
        let mut c = Clutch::default();
        for (i, input) in inputs.iter().enumerate() {
            let t = match input {
                Engage(e) => c.set_engaged(*e),
                Stop => c.latch_stop(),
                Reset => c.reset(),
            };
            assert_eq!((t, c.state()), (transitions[i], states[i]), "{inputs:?}, input {i}");
        }
    }
}

#[test]
fn an_engage_after_a_disengage_or_a_reset_reanchors_the_next_pose() {
    let cal = nominal_calibration();
    let tool = Pose::from_parts(nalgebra::Translation3::new(0.4, 0.1, 0.5), UnitQuaternion::identity());
    let pose = hand(0, 0.0, [0.05, 0.0, 0.0]);
    let mut c = Clutch::default();
    // Engaged from the start: no offset.
    assert_eq!(c.map_pose(&pose, &cal, &tool), Ok(Some(pose)));
    c.set_engaged(false);
    assert_eq!(c.map_pose(&pose, &cal, &tool), Ok(None));
    c.set_engaged(true);
    let shifted = c.map_pose(&pose, &cal, &tool).unwrap().unwrap();
    let mapped = cal.map(&pose_from_parts(shifted.position, shifted.orientation).unwrap());
    assert!((mapped.translation.vector - tool.translation.vector).norm() < 1e-12);
    // Position mode keeps the hand's orientation.
    assert_eq!(shifted.orientation, pose.orientation);
    c.latch_stop();
    assert_eq!(c.map_pose(&pose, &cal, &tool), Err(Rejected::Stopped));
}

#[test]
fn pose_mode_maps_the_hand_onto_the_tool_orientation_too() {
    let cal = nominal_calibration();
    let tool = Pose::from_parts(
        nalgebra::Translation3::new(0.4, -0.1, 0.6),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1),
    );
    let mut pose = hand(0, 0.0, [0.0, 0.1, -0.05]);
    let turn = UnitQuaternion::from_euler_angles(0.0, 0.4, 0.2) * quat(pose.orientation);
    pose.orientation = [turn.w, turn.i, turn.j, turn.k];
    let mut c = Clutch::new(ClutchConfig { anchor: AnchorMode::Pose, gesture: None });
    c.set_engaged(false);
    c.set_engaged(true);
    let shifted = c.map_pose(&pose, &cal, &tool).unwrap().unwrap();
    let mapped = cal.map(&pose_from_parts(shifted.position, shifted.orientation).unwrap());
    assert!((mapped.translation.vector - tool.translation.vector).norm() < 1e-12);
    assert!(mapped.rotation.angle_to(&tool.rotation) < 1e-12);
}

#[test]
fn a_fist_held_for_the_hold_time_toggles_once() {
    let g = FistGesture::default();
    let mut c = Clutch::new(ClutchConfig { anchor: AnchorMode::Position, gesture: Some(g) });
    let at = |c: &mut Clutch, from: f64, to: f64, flexion: f64| {
        // 100 Hz glove time, in whole centiseconds.
        let (from, to) = ((from * 100.0_f64).round() as i64, (to * 100.0_f64).round() as i64);
        let mut out = Vec::new();
        for k in from..to {
            let t = k as f64 / 100.0;
            let tr = c.gesture(t, flexion);
            if tr != Transition::None {
                out.push((t, tr));
            }
        }
        out
    };
    // A fist held 0.4 s toggles nothing, nor does a half-closed hand.
    assert!(at(&mut c, 0.0, 0.41, 1.2).is_empty());
    assert!(at(&mut c, 0.41, 0.5, 0.2).is_empty());
    assert!(at(&mut c, 0.5, 2.0, 0.8).is_empty());
    // Held 0.5 s: one toggle, at 0.5 s of fist, however long it is held.
    let fired = at(&mut c, 2.0, 4.0, 1.2);
    assert_eq!(fired.len(), 1, "{fired:?}");
    assert_eq!(fired, vec![(2.5, Transition::Disengaged)]);
    // Between the thresholds the fist is not released: no new toggle.
    assert!(at(&mut c, 4.0, 5.0, 0.8).is_empty());
    assert!(at(&mut c, 5.0, 6.0, 1.2).is_empty());
    // Opened, then a fist again: engaged.
    assert!(at(&mut c, 6.0, 6.1, 0.3).is_empty());
    assert_eq!(at(&mut c, 6.1, 7.0, 1.2), vec![(6.6, Transition::Engaged)]);
    // Stopped: the gesture does nothing.
    c.latch_stop();
    assert!(at(&mut c, 7.0, 7.1, 0.3).is_empty() && at(&mut c, 7.1, 8.0, 1.2).is_empty());
}

/// The nominal reference hand pose moved by `offset` (m).
fn hand(seq: u64, t: f64, offset: [f64; 3]) -> TrackerPose {
    let s = NOMINAL_OPERATOR_SHOULDER;
    let arm = 0.8 * NOMINAL_OPERATOR_ARM_M;
    TrackerPose {
        seq,
        t,
        position: [s[0] + arm + offset[0], s[1] + offset[1], s[2] + offset[2]],
        orientation: NOMINAL_HAND_ORIENTATION,
    }
}

fn glove(seq: u64, t: f64, flex: f64) -> GloveFrame {
    GloveFrame { seq, t, data: GloveData::Joints { angles: [[flex, flex, flex]; N_FINGERS] } }
}

/// The paper arm without the collision guard: these tests measure the clutch alone (with the guard, the raw
/// re-engage's rush 20 cm down is held at the humanoid's body, which is the guard's job, not the clutch's).
fn pipeline() -> Pipeline {
    let config = PipelineConfig::new(Robot::preset("paper").unwrap(), HandModel::human(0.19).unwrap());
    Pipeline::new(PipelineConfig { safety: None, ..config }).unwrap()
}

fn nominal_calibration() -> Calibration {
    pipeline().calibration().clone()
}

/// The operator's scenario: the hand moves along +y at 0.1 m/s; from 1 s to 2 s (disengaged) it moves 20 cm
/// more, along −z; then on at 0.1 m/s along +y. Hand offset (m) at time `t` (s).
fn scenario(t: f64) -> [f64; 3] {
    let y = 0.1 * t.min(1.0) + 0.1 * (t - 2.0).max(0.0);
    let z = -0.2 * (t - 1.0).clamp(0.0, 1.0);
    [0.0, y, z]
}

/// What a run of the scenario showed.
#[derive(Debug)]
struct Run {
    /// How far the tool moved in the 200 ms after the re-engage, m.
    tool_after_engage: f64,
    /// How far the hand's mapped position moved in that time, m.
    hand_after_engage: f64,
    /// How far the tool moved in the last 0.5 s of the disengaged second, m.
    tool_while_held: f64,
    /// The tool's distance, 1 s after the re-engage, from where the re-anchored mapping puts the hand, m.
    lag_after_1s: f64,
}

/// Runs the scenario through a clutch (or, with `reanchor` false, with the same hold but the raw poses after the
/// re-engage, as without a clutch), checking every row's limits and continuity.
fn run(reanchor: bool) -> Run {
    let mapped = |c: &Clutch, p: &Pipeline, pose: &TrackerPose| {
        let shifted = c.anchor().apply(pose);
        p.calibration().map(&pose_from_parts(shifted.position, shifted.orientation).unwrap()).translation.vector
    };
    let mut p = pipeline();
    let mut c = Clutch::default();
    let mut checker = InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default());
    let row = p.row();
    checker.check(row.t, &row.pos, &row.vel, &row.acc).unwrap();
    let fk = |p: &Pipeline| p.config().robot.arm.fk(&p.row().pos[..p.n_arm_joints()]).translation.vector;
    let (mut at_engage, mut at_held, mut hand_at_engage) = (None, None, None);
    let mut out = Run { tool_after_engage: 0.0, hand_after_engage: 0.0, tool_while_held: 0.0, lag_after_1s: 0.0 };
    // 100 Hz inputs, 1 kHz control, 3.2 s.
    for k in 0..320u64 {
        let t = k as f64 * 0.01;
        if (t - 1.0).abs() < 1e-9 {
            assert_eq!(c.engage(&mut p, false), Transition::Disengaged);
        }
        if (t - 2.0).abs() < 1e-9 {
            assert_eq!(c.set_engaged(true), Transition::Engaged);
            at_engage = Some(fk(&p));
        }
        let pose = hand(k, t, scenario(t));
        c.push_glove(&mut p, &glove(k, t, 0.3)).unwrap();
        if reanchor || c.state() == EngageState::Disengaged {
            c.push_pose(&mut p, &pose).unwrap();
        } else {
            p.push_pose(&pose).unwrap();
        }
        if (t - 2.0).abs() < 1e-9 {
            hand_at_engage = Some(mapped(&c, &p, &pose));
        }
        for _ in 0..10 {
            let row = p.step();
            if let Err(v) = checker.check(row.t, &row.pos, &row.vel, &row.acc) {
                panic!("reanchor {reanchor}: {v}");
            }
            assert!(row.status != RowStatus::Stale, "t = {}", row.t);
        }
        let now = p.row().t;
        if (now - 1.5).abs() < 1e-9 {
            at_held = Some(fk(&p));
        }
        if (now - 2.0).abs() < 1e-9 {
            out.tool_while_held = (fk(&p) - at_held.unwrap()).norm();
        }
        if (now - 2.2).abs() < 1e-9 {
            out.tool_after_engage = (fk(&p) - at_engage.unwrap()).norm();
            out.hand_after_engage = (mapped(&c, &p, &pose) - hand_at_engage.unwrap()).norm();
        }
        if (now - 3.0).abs() < 1e-9 {
            out.lag_after_1s = (fk(&p) - mapped(&c, &p, &pose)).norm();
        }
    }
    out
}

/// The measure: a disengage, a 20 cm hand move, a re-engage; in the 200 ms after it the tool moves no more
/// than the hand's mapped position does, plus the trajectory's tolerance (1 mm: the lead the jerk-limited
/// tracking plan takes on a moving target), and it then follows the re-anchored hand. Limits and continuity hold
/// on every row (`run`). Without the re-anchoring the same hold and re-engage rush the tool towards the hand.
#[test]
fn a_reengage_after_a_20_cm_move_continues_from_where_the_tool_stands() {
    const TOLERANCE_M: f64 = 1e-3;
    let r = run(true);
    eprintln!("re-anchored: {r:?}");
    assert!(r.tool_while_held < 1e-6, "the arm holds while disengaged: {r:?}");
    assert!(r.hand_after_engage > 0.01, "{r:?}");
    assert!(r.tool_after_engage <= r.hand_after_engage + TOLERANCE_M, "{r:?}");
    assert!(r.lag_after_1s < 0.01, "the tool follows the re-anchored hand: {r:?}");
    let raw = run(false);
    eprintln!("raw: {raw:?}");
    assert!(raw.tool_after_engage > 2.0 * raw.hand_after_engage, "without re-anchoring the tool rushes: {raw:?}");
}

/// The latched stop: the arm and fingers come to rest within their stopping time and stay there whatever the
/// inputs say; a reset leaves the clutch disengaged, and the next engage continues from the stop without a jump.
#[test]
fn the_latched_stop_holds_until_a_reset_and_resumes_reanchored() {
    let mut p = pipeline();
    let mut c = Clutch::default();
    let mut checker = InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default());
    let mut step = |p: &mut Pipeline, n: usize| {
        for _ in 0..n {
            let row = p.step();
            checker.check(row.t, &row.pos, &row.vel, &row.acc).unwrap_or_else(|v| panic!("{v}"));
        }
    };
    let mut k = 0u64;
    let mut push = |c: &mut Clutch, p: &mut Pipeline, flex: f64| {
        let t = k as f64 * 0.01;
        k += 1;
        (c.push_glove(p, &glove(k, t, flex)), c.push_pose(p, &hand(k, t, [0.0, 0.3 * t, 0.0])))
    };
    for i in 0..50 {
        assert_eq!(push(&mut c, &mut p, 0.2 + 0.002 * i as f64), (Ok(Transition::None), Ok(())));
        step(&mut p, 10);
    }
    assert!(p.row().vel.iter().any(|v| v.abs() > 0.01), "moving before the stop");
    assert_eq!(c.stop(&mut p), Transition::Stopped);
    let mut at_rest = None;
    for i in 0..100 {
        assert_eq!(push(&mut c, &mut p, 1.0), (Err(Rejected::Stopped), Err(Rejected::Stopped)));
        assert_eq!(c.engage(&mut p, true), Transition::Refused);
        step(&mut p, 10);
        if at_rest.is_none() && p.row().vel.iter().all(|v| *v == 0.0) {
            at_rest = Some(i);
        }
    }
    let at_rest = at_rest.expect("at rest");
    assert!(at_rest < 30, "stopped within 0.3 s: {at_rest}");
    let held = p.row().pos.clone();
    assert!(p.row().vel.iter().all(|v| *v == 0.0));
    assert_eq!(c.reset(), Transition::Reset);
    assert_eq!(c.state(), EngageState::Disengaged);
    // Disengaged after the reset: poses taken, not used; then the engage continues from the stop.
    assert_eq!(push(&mut c, &mut p, 0.2), (Ok(Transition::None), Ok(())));
    step(&mut p, 10);
    let n_arm = p.n_arm_joints();
    assert_eq!(p.row().pos[..n_arm], held[..n_arm]);
    assert_eq!(c.engage(&mut p, true), Transition::Engaged);
    assert_eq!(push(&mut c, &mut p, 0.2), (Ok(Transition::None), Ok(())));
    step(&mut p, 10);
    let moved: f64 = p.row().pos[..n_arm].iter().zip(&held).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(moved < 0.01, "no jump after the re-engage: {moved} rad");
}

/// The gesture through a pipeline: a fist held 0.5 s on the glove disengages (the arm holds), another engages.
#[test]
fn a_fist_on_the_glove_toggles_the_clutch_through_the_pipeline() {
    let mut p = pipeline();
    let mut c = Clutch::new(ClutchConfig { anchor: AnchorMode::Position, gesture: Some(FistGesture::default()) });
    let mut changes = Vec::new();
    // Open 0.5 s, fist 1 s, open 0.5 s, fist 1 s (glove at 100 Hz).
    for k in 0..300u64 {
        let t = k as f64 * 0.01;
        let fist = (0.5..1.5).contains(&t) || (2.0..3.0).contains(&t);
        let tr = c.push_glove(&mut p, &glove(k, t, if fist { 1.4 } else { 0.1 })).unwrap();
        if tr != Transition::None {
            changes.push((k, tr));
        }
        for _ in 0..10 {
            p.step();
        }
    }
    // The fingers' targets lag no frame behind the glove: each fist toggles 0.5 s after it closed.
    assert_eq!(changes, vec![(100, Transition::Disengaged), (250, Transition::Engaged)]);
}

/// Disengaged, the fingers hold whatever the glove does: the fist that re-engages does not close the robot's
/// hand while the clutch is open, and engaged again the fingers follow the glove from where they stand.
#[test]
fn disengaged_the_fingers_hold_and_follow_again_after_the_engage() {
    let mut p = pipeline();
    let mut c = Clutch::new(ClutchConfig { anchor: AnchorMode::Position, gesture: Some(FistGesture::default()) });
    let n_arm = p.n_arm_joints();
    // Glove at 100 Hz: open 0.5 s, fist 1 s (disengages at 1.0 s), open 1 s, fist 1 s (engages at 3.0 s), open.
    let flex = |t: f64| if (0.5..1.5).contains(&t) || (2.5..3.5).contains(&t) { 1.4 } else { 0.1 };
    let mut rows: Vec<(f64, EngageState, Vec<f64>)> = Vec::new();
    for k in 0..450u64 {
        let t = k as f64 * 0.01;
        c.push_glove(&mut p, &glove(k, t, flex(t))).unwrap();
        for _ in 0..10 {
            rows.push((t, c.state(), p.step().pos[n_arm..].to_vec()));
        }
    }
    let spread = |from: f64, to: f64| {
        let w: Vec<&Vec<f64>> = rows.iter().filter(|r| r.0 >= from && r.0 < to).map(|r| &r.2).collect();
        w.iter().flat_map(|q| q.iter().zip(w[0]).map(|(a, b)| (a - b).abs())).fold(0.0, f64::max)
    };
    let state_at = |t: f64| rows.iter().find(|r| r.0 >= t).unwrap().1;
    assert_eq!((state_at(0.9), state_at(1.1), state_at(2.9), state_at(3.1)), {
        use EngageState::*;
        (Engaged, Disengaged, Disengaged, Engaged)
    });
    // The fingers had closed with the fist while it was held engaged; after their smooth stop they stay there
    // through the opening (1.5 s) and the closing (2.5 s) of the glove.
    assert!(spread(0.5, 1.0) > 0.5, "the fingers follow the glove while engaged");
    assert_eq!(spread(1.3, 3.0), 0.0, "disengaged, the fingers hold");
    // Engaged again: they follow the glove's opening at 3.5 s.
    assert!(spread(3.0, 4.5) > 0.5, "engaged again, the fingers follow");
}
