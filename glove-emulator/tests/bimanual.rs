//! The two-handed scenarios (issue 19) end to end through the core: both hands of one emulated operator
//! ([`TwoHands`], one seed) drive both arms of the `ar601` humanoid through [`Bimanual`] (one pipeline per arm, one
//! shared collision world, one shared calibration). Per scenario: every row of each arm inside its limits and
//! continuous, no pair of rows under the margin (between the arms, or with the torso, head, pelvis), each arm's
//! tool tracking its hand's target (RMS and lag against the ground truth), and both arms ending near their
//! targets (the crossing: neither stuck once the hands uncross).

use nalgebra::Vector3;
use teleglove_core::collision::DEFAULT_SAFETY_MARGIN_M;
use teleglove_core::frame::TrackerPose;
use teleglove_core::pipeline::bimanual::{SharedIk, SharedWorld};
use teleglove_core::pipeline::invariants::{InvariantChecker, Tolerance};
use teleglove_core::pipeline::{Bimanual, RowStatus};
use teleglove_core::robot::Body;
use teleglove_glove_emulator::{EmulatorConfig, GloveKind, Scenario, TwoHands};

/// What one scenario measured, per arm where it says so.
#[derive(Debug)]
struct Outcome {
    /// The smallest distance of the shared world over every pair of rows of one period, m.
    min_distance_m: f64,
    /// The smallest distance between the two arms, m.
    min_arm_distance_m: f64,
    /// RMS of the tool's distance to its hand's target over the rows after the first second, mm.
    rms_mm: [f64; 2],
    /// The delay of the truth that best explains the tool's motion (0 to 100 ms, 1 ms steps), ms, and the RMS
    /// there, mm.
    lag_ms: [f64; 2],
    rms_at_lag_mm: [f64; 2],
    /// The tool's distance to its target at the end, mm.
    final_error_mm: [f64; 2],
    /// Rows with status `collision_guard`.
    guard_rows: [usize; 2],
    n_rows: usize,
}

const SEED: u64 = 19;

fn run(scenario: Scenario) -> Outcome {
    let config = EmulatorConfig::new(scenario, GloveKind::Inertial, SEED).noiseless();
    let hands = TwoHands::new(config.clone()).unwrap();
    let operator_hands = [hands.hands()[0].config().operator_hand(), hands.hands()[1].config().operator_hand()];
    let body = Body::preset("ar601").unwrap();
    let mut bi = Bimanual::from_body(&body, ["left", "right"], operator_hands).unwrap();
    if let Ok(v) = std::env::var("BIMANUAL_IK") {
        // `rate,weight`: the shared IK settings to measure with (rad per solve, per m).
        let v: Vec<f64> = v.split(',').map(|x| x.parse().unwrap()).collect();
        let shared = SharedIk { redundancy_rate_rad: v[0], clearance_weight: v[1] };
        (0..2).for_each(|i| bi.with_arm(i, |p| p.set_shared_ik(Some(shared))));
    }
    let robots = [bi.arm(0).config().robot.clone(), bi.arm(1).config().robot.clone()];
    let mut world = SharedWorld::new([&robots[0], &robots[1]]).unwrap();
    let mut checkers = [0, 1].map(|i| {
        let p = bi.arm(i);
        InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default())
    });
    // Per row: time, and per arm the tool position (body frame, m).
    let mut rows: Vec<(f64, [Vector3<f64>; 2])> = Vec::new();
    let mut out = Outcome {
        min_distance_m: f64::INFINITY,
        min_arm_distance_m: f64::INFINITY,
        rms_mm: [0.0; 2],
        lag_ms: [0.0; 2],
        rms_at_lag_mm: [0.0; 2],
        final_error_mm: [0.0; 2],
        guard_rows: [0; 2],
        n_rows: 0,
    };
    let truth = TwoHands::new(config).unwrap();
    let trace = std::env::var("BIMANUAL_TRACE").is_ok_and(|v| v == scenario.name());
    for pair in hands {
        let [Some(l), Some(r)] = pair else { panic!("{scenario}: a lost sample in a noiseless run") };
        let _ = bi.push_poses([&l.pose, &r.pose]);
        for _ in 0..10 {
            let stepped = bi.step();
            let stepped = [stepped[0].clone(), stepped[1].clone()];
            let mut tools = [Vector3::zeros(); 2];
            for (i, row) in stepped.iter().enumerate() {
                out.guard_rows[i] += usize::from(row.status == RowStatus::CollisionGuard);
                if let Err(v) = checkers[i].check(row.t, &row.pos, &row.vel, &row.acc) {
                    panic!("{scenario} arm {i}: {v}");
                }
                tools[i] = robots[i].arm.fk(&row.pos[..7]).translation.vector;
            }
            let (q0, q1) = (&stepped[0].pos[..7], &stepped[1].pos[..7]);
            out.min_distance_m = out.min_distance_m.min(world.distances(q0, q1).distance_m);
            out.min_arm_distance_m = out.min_arm_distance_m.min(world.arm_distance(q0, q1));
            out.n_rows += 1;
            if trace && out.n_rows.is_multiple_of(250) {
                let d = world.distances(q0, q1);
                let err: Vec<f64> = (0..2)
                    .map(|i| {
                        let g = &truth.truth_at(stepped[0].t, 0)[i];
                        let pose =
                            TrackerPose { seq: 0, t: 0.0, position: g.hand_position, orientation: g.hand_orientation };
                        (bi.arm(i).target_pose(&pose).unwrap().translation.vector - tools[i]).norm() * 1e3
                    })
                    .collect();
                let views: Vec<String> = (0..2)
                    .map(|i| {
                        let q = if i == 0 { q0.to_vec() } else { q1.to_vec() };
                        bi.with_arm(i, |p| {
                            p.collision_model().map_or(String::new(), |m| {
                                let d = m.distances(&q);
                                let name = |b| m.body_name(b).to_string();
                                format!("{:.4} {:?}", d.distance_m, d.pair.map(|(a, b)| (name(a), name(b))))
                            })
                        })
                    })
                    .collect();
                eprintln!("   guard views: {views:?}");
                eprintln!(
                    "{:.2} err {:.1} {:.1} mm, d {:.4} {:?} arms {:.4} {:?} {:?}",
                    stepped[0].t,
                    err[0],
                    err[1],
                    d.distance_m,
                    d.pair,
                    world.arm_distance(q0, q1),
                    stepped[0].status,
                    stepped[1].status
                );
            }
            rows.push((stepped[0].t, tools));
        }
    }
    // The target of each arm at time t: the ground-truth hand through the arm's calibration.
    let target = |i: usize, t: f64| -> Vector3<f64> {
        let g = &truth.truth_at(t.max(0.0), 0)[i];
        let pose = TrackerPose { seq: 0, t, position: g.hand_position, orientation: g.hand_orientation };
        bi.arm(i).target_pose(&pose).unwrap().translation.vector
    };
    for i in 0..2 {
        let rms = |lag_s: f64| {
            let e: Vec<f64> = rows
                .iter()
                .filter(|(t, _)| *t > 1.0)
                .map(|(t, tools)| (tools[i] - target(i, t - lag_s)).norm_squared())
                .collect();
            (e.iter().sum::<f64>() / e.len() as f64).sqrt() * 1e3
        };
        out.rms_mm[i] = rms(0.0);
        let (best, at) = (0..=100)
            .map(|ms| (ms, rms(f64::from(ms) * 1e-3)))
            .fold((0, f64::INFINITY), |b, x| if x.1 < b.1 { x } else { b });
        out.lag_ms[i] = f64::from(best);
        out.rms_at_lag_mm[i] = at;
        let (t_end, tools) = rows.last().unwrap();
        out.final_error_mm[i] = (tools[i] - target(i, *t_end)).norm() * 1e3;
    }
    out
}

/// Every two-handed scenario on `ar601`, as a table: the scenario, the RMS tracking error each arm must stay
/// within (mm) and how far from its target each arm may end (mm). Safety is the hard goal: no pair of rows under
/// the margin. The tracking goals of issue 19 (the single-arm ones, 5 mm RMS and 20 ms lag) are NOT met yet but
/// for the hand-over's left arm; the bounds below are the figures measured (seed 19, noiseless) rounded up, so that
/// a regression fails. Measured (session 9: each arm's IK objective sees the other arm, the redundancy resolution
/// on for the bimanual arms, the envelope's stop sweep from the configuration's lever arms): handover 3.9/9.1 mm
/// RMS, both-reach 29.7/24.4 mm, cross 51.3/84.1 mm, every arm ending within 5 µm of its target (none stuck).
/// Before (session 8): 9.2/24.1, 14.0/75.6 (the right arm stuck 183 mm away), 160/26.7 mm.
/// `BIMANUAL_TRACE=<scenario>` prints both arms' errors, the closest pair and the statuses every 0.25 s;
/// `BIMANUAL_IK=<rate>,<weight>` measures with other shared IK settings ([`SharedIk`]).
#[test]
fn two_handed_scenarios_keep_the_arms_apart_and_track_as_measured() {
    let table: [(Scenario, [f64; 2], [f64; 2]); 3] = [
        (Scenario::Handover, [4.0, 10.0], [1.0, 1.0]),
        (Scenario::BothReach, [30.0, 25.0], [1.0, 1.0]),
        (Scenario::Cross, [52.0, 85.0], [1.0, 1.0]),
    ];
    let outcomes: Vec<_> = table.iter().map(|(s, _, _)| run(*s)).collect();
    for ((scenario, _, _), o) in table.iter().zip(&outcomes) {
        eprintln!("{scenario}: {o:?}");
    }
    for ((scenario, rms_bound_mm, end_bound_mm), o) in table.into_iter().zip(&outcomes) {
        assert!(o.min_distance_m >= DEFAULT_SAFETY_MARGIN_M, "{scenario}: {o:?}");
        for i in 0..2 {
            assert!(o.rms_mm[i] <= rms_bound_mm[i], "{scenario} arm {i}: {o:?}");
            assert!(o.final_error_mm[i] <= end_bound_mm[i], "{scenario} arm {i}: {o:?}");
        }
        // Both arms come near each other (the scenarios do bring the hands together: 78, 77 and 20 mm measured).
        assert!(o.min_arm_distance_m < 0.08, "{scenario}: {o:?}");
    }
}

/// Where the targets of the two-handed scenarios land (issue 19 diagnosis): per scenario and arm, over the
/// ground truth every 50 ms after the first second, the tool target's smallest distance to the torso box (m), the
/// smallest distance between the two tool targets, and the best clearance (own links and body, m) of an in-limit
/// IK answer at the target (a cold solve maximising the clearance), and the distance between the arms when each
/// takes its own best answer. Prints the figures; asserts the measured bounds (every target reachable, far from
/// the torso, with room for the margin).
#[test]
fn targets_of_the_two_handed_scenarios_against_the_body() {
    use std::sync::Arc;
    use teleglove_core::ik::{RedundancyObjective, Seed, Solver};
    let body = Body::preset("ar601").unwrap();
    for scenario in Scenario::TWO_HANDED {
        let config = EmulatorConfig::new(scenario, GloveKind::Inertial, SEED).noiseless();
        let hands = TwoHands::new(config.clone()).unwrap();
        let operator_hands = [hands.hands()[0].config().operator_hand(), hands.hands()[1].config().operator_hand()];
        let bi = Bimanual::from_body(&body, ["left", "right"], operator_hands).unwrap();
        let robots = [bi.arm(0).config().robot.clone(), bi.arm(1).config().robot.clone()];
        let models =
            robots.clone().map(|r| Arc::new(r.collision_model(&teleglove_core::collision::Scene::empty()).unwrap()));
        let mut solvers = [0, 1].map(|i| {
            let mut s = Solver::new(&robots[i].arm);
            let m = models[i].clone();
            s.set_objective(RedundancyObjective {
                clearance: Some(Arc::new(move |q: &[f64]| m.min_distance(q))),
                clearance_weight: 100.0,
                ..RedundancyObjective::default()
            });
            s
        });
        let torso = |p: &Vector3<f64>| {
            let c = Vector3::new(0.0, 0.0, -0.30);
            let h = Vector3::new(0.09, 0.085, 0.20);
            let d = (p - c).abs() - h;
            d.map(|v| v.max(0.0)).norm()
        };
        let (mut torso_min, mut clear_min, mut pos_max) = ([f64::INFINITY; 2], [f64::INFINITY; 2], [0.0f64; 2]);
        let mut between_min = f64::INFINITY;
        let mut world = SharedWorld::new([&robots[0], &robots[1]]).unwrap();
        let mut world_min = f64::INFINITY;
        // Coordinated answers: one arm takes its own best answer, the other the best with that answer as an
        // obstacle (both orders; the better one counts), and how much of the time the own best answers overlap.
        let others = [0, 1].map(|i| {
            let mut m = (*models[i]).clone();
            m.add_other_arm(&models[1 - i], "other");
            m
        });
        let (mut coordinated_min, mut overlap, mut samples) = (f64::INFINITY, 0usize, 0usize);
        let mut coordinated_under = 0usize;
        let mut t = 1.0;
        while t < scenario.default_seconds() {
            let g = hands.truth_at(t, 0);
            let mut tools = [Vector3::zeros(); 2];
            let mut qs = [Vec::new(), Vec::new()];
            for i in 0..2 {
                let pose = TrackerPose { seq: 0, t, position: g[i].hand_position, orientation: g[i].hand_orientation };
                let target = bi.arm(i).target_pose(&pose).unwrap();
                tools[i] = target.translation.vector;
                torso_min[i] = torso_min[i].min(torso(&tools[i]));
                let sol = solvers[i].solve(&target, Seed::Mid);
                pos_max[i] = pos_max[i].max(sol.pos_residual_m);
                clear_min[i] = clear_min[i].min(models[i].min_distance(&sol.q));
                qs[i] = sol.q;
            }
            let own = world.distances(&qs[0], &qs[1]).distance_m;
            world_min = world_min.min(own);
            overlap += usize::from(own < DEFAULT_SAFETY_MARGIN_M);
            samples += 1;
            let mut best = f64::NEG_INFINITY;
            for first in 0..2 {
                let second = 1 - first;
                let mut m = others[second].clone();
                let none = vec![0.0; models[first].n_bodies()];
                assert!(m.place_other_arm(&models[first], &qs[first], &none));
                let m = Arc::new(m);
                let mut s = Solver::new(&robots[second].arm);
                s.set_objective(RedundancyObjective {
                    clearance: Some(Arc::new(move |q: &[f64]| m.min_distance(q))),
                    clearance_weight: 100.0,
                    ..RedundancyObjective::default()
                });
                let pose = TrackerPose {
                    seq: 0,
                    t,
                    position: g[second].hand_position,
                    orientation: g[second].hand_orientation,
                };
                let sol = s.solve(&bi.arm(second).target_pose(&pose).unwrap(), Seed::Mid);
                let q = [if first == 0 { &qs[0] } else { &sol.q }, if first == 0 { &sol.q } else { &qs[1] }];
                if sol.pos_residual_m < 1e-6 {
                    best = best.max(world.distances(q[0], q[1]).distance_m);
                }
            }
            coordinated_min = coordinated_min.min(best);
            coordinated_under += usize::from(best < DEFAULT_SAFETY_MARGIN_M);
            between_min = between_min.min((tools[0] - tools[1]).norm());
            t += 0.05;
        }
        eprintln!(
            "{scenario}: tool target to torso box min {:.3} / {:.3} m; between the targets min {:.3} m; \
             best IK clearance at the target min {:.4} / {:.4} m; IK position residual max {:.2e} / {:.2e} m; both answers together min {:.4} m \
             (under the margin at {overlap} of {samples} samples); coordinated answers min {coordinated_min:.4} m \
             (under the margin at {coordinated_under}); reference q {:?} / {:?}",
            torso_min[0],
            torso_min[1],
            between_min,
            clear_min[0],
            clear_min[1],
            pos_max[0],
            pos_max[1],
            world_min,
            bi.arm(0).config().calibration.as_ref().and_then(|c| c.reference_q.clone()),
            bi.arm(1).config().calibration.as_ref().and_then(|c| c.reference_q.clone()),
        );
        assert!(pos_max.iter().all(|r| *r < 1e-3), "{scenario}: unreachable target {pos_max:?}");
        // Measured (seed 19): every target at least 0.215 m in front of / beside the torso box, and each arm alone
        // has an answer at every target at least 63 mm from its own links and the body: the map does not put the
        // hands into the body; what the arms miss is on the way, not at the targets.
        assert!(torso_min.iter().all(|d| *d >= 0.2), "{scenario}: a target near the torso {torso_min:?}");
        assert!(clear_min.iter().all(|d| *d >= 0.06), "{scenario}: a target without clearance {clear_min:?}");
        // Measured (issue 19, session 9): the hand-over's and both-reach's targets have answers that keep the
        // margin together at every sample (78 mm); the crossing's do not: its own best answers overlap at 51 of
        // 161 samples, and even with one arm solving around the other's answer (both orders) they come under the
        // margin at 47 (by up to 4.6 mm of overlap): there, tracking both hands exactly is not possible with these
        // answers, and one arm must leave its target.
        if scenario == Scenario::Cross {
            assert!(coordinated_under > 0 && coordinated_min < DEFAULT_SAFETY_MARGIN_M, "{scenario}: now feasible");
        } else {
            assert!(coordinated_under == 0 && overlap == 0, "{scenario}: targets that collide");
        }
    }
}
