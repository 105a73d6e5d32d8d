//! Tests of the IK solvers: round trips, completeness against a brute-force search, bad inputs, tracking.

use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;

use super::{analytic::Analytic, numeric::SplitMix, *};
use crate::{kinematics::Chain, robot::Robot};

const PRESETS: [&str; 3] = ["paper", "iiwa14", "panda"];

fn chain(name: &str) -> Chain {
    Robot::preset(name).unwrap().arm
}

fn random_q(rng: &mut SplitMix, chain: &Chain, widen: f64) -> Vec<f64> {
    chain
        .joints()
        .iter()
        .map(|j| {
            let (mid, half) = (j.limits.mid(), 0.5 * (j.limits.max - j.limits.min) * widen);
            mid - half + rng.next_f64() * 2.0 * half
        })
        .collect()
}

#[track_caller]
fn check_solution(chain: &Chain, target: &Pose, sol: &IkSolution, tol: f64) {
    assert_eq!(sol.status, IkStatus::Converged, "{sol:?}");
    assert!(chain.within_limits(&sol.q, 0.0), "out of limits: {:?}", sol.q);
    let reached = chain.fk(&sol.q);
    let ep = (reached.translation.vector - target.translation.vector).norm();
    let er = reached.rotation.angle_to(&target.rotation);
    assert!(ep <= tol && er <= tol, "residuals {ep:e} m, {er:e} rad");
    assert!((sol.pos_residual_m - ep).abs() < 1e-12 && sol.rot_residual_rad <= tol);
}

#[test]
fn cold_round_trip_on_every_preset() {
    for name in PRESETS {
        let chain = chain(name);
        let mut solver = Solver::new(&chain);
        assert_eq!(solver.is_analytic(), name != "panda");
        let mut rng = SplitMix(11);
        for _ in 0..300 {
            let q = random_q(&mut rng, &chain, 1.0);
            let target = chain.fk(&q);
            let sol = solver.solve(&target, Seed::Mid);
            check_solution(&chain, &target, &sol, 1e-9);
            assert_eq!(sol.branch.is_some(), name != "panda");
        }
    }
}

#[test]
fn tracking_from_the_answer_returns_it() {
    // With no push from the limits and no redundancy resolution, the seed's own branch and arm angle reproduce the
    // seed exactly.
    for name in ["paper", "iiwa14"] {
        let chain = chain(name);
        let cfg = SolverConfig { limit_push: 0.0, redundancy_rate_rad: 0.0, ..SolverConfig::default() };
        let mut solver = Solver::with_config(&chain, cfg);
        let mut rng = SplitMix(12);
        for _ in 0..300 {
            let q = random_q(&mut rng, &chain, 1.0);
            let sol = solver.solve(&chain.fk(&q), Seed::Joints(&q));
            let dq = sol.q.iter().zip(&q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(dq < 1e-7, "{name}: moved by {dq} rad from {q:?} to {:?}", sol.q);
            assert_eq!(sol.iterations, 0, "the analytic answer needed no polishing");
        }
    }
}

/// Whether an in-limit solution exists, by brute force: every branch on a fine grid of arm angles.
fn brute_force_exists(an: &Analytic, target: &Tf) -> bool {
    (0..8u8).any(|branch| {
        (0..7200).any(|k| {
            let psi = -std::f64::consts::PI + k as f64 * std::f64::consts::TAU / 7200.0;
            an.solve_at(target, branch, psi).is_some_and(|q| an.within_limits(&q))
        })
    })
}

#[test]
fn analytic_solver_is_complete() {
    // Targets from configurations up to 40 % outside the limits: some have in-limit solutions, some do not.
    // The solver must find one exactly when the brute-force search does (up to grid resolution: a solution the
    // grid misses is allowed to be found, never the other way round).
    for name in ["paper", "iiwa14"] {
        let chain = chain(name);
        let an = Analytic::new(&chain).unwrap();
        let mut solver = Solver::new(&chain);
        let mut rng = SplitMix(13);
        let (mut found, mut none) = (0, 0);
        for _ in 0..150 {
            let q = random_q(&mut rng, &chain, 1.4);
            let target = chain.fk(&q);
            let tf = Tf::from_pose(&target);
            let exists = brute_force_exists(&an, &tf);
            let sol = solver.solve(&target, Seed::Mid);
            if exists {
                check_solution(&chain, &target, &sol, 1e-9);
                found += 1;
            } else if sol.status != IkStatus::Converged {
                none += 1;
            }
            assert!(chain.within_limits(&sol.q, 0.0));
        }
        assert!(found > 20 && none > 5, "{name}: the sample should hold both kinds ({found} found, {none} none)");
    }
}

#[test]
fn every_branch_reproduces_the_pose() {
    let chain = chain("iiwa14");
    let an = Analytic::new(&chain).unwrap();
    let mut rng = SplitMix(14);
    let mut n = 0;
    for _ in 0..100 {
        let q = random_q(&mut rng, &chain, 1.0);
        let target = Tf::from_pose(&chain.fk(&q));
        for branch in 0..8 {
            for k in 0..12 {
                let psi = -3.0 + 0.5 * k as f64;
                // Outside the limits too: the closed form holds for every branch and arm angle.
                if let Some(q) = an.solve_at(&target, branch, psi) {
                    let (ep, er) = residuals(&Tf::from_pose(&chain.fk(&q)), &target);
                    assert!(ep < 1e-12 && er < 1e-12, "branch {branch} ψ {psi}: {ep:e} m {er:e} rad");
                    n += 1;
                }
            }
        }
    }
    assert!(n > 8000, "only {n} branch solutions");
}

#[test]
fn bad_targets_fail_cleanly() {
    for name in PRESETS {
        let chain = chain(name);
        let mut solver = Solver::new(&chain);
        let bad = [
            Pose::from_parts(Translation3::new(f64::NAN, 0.0, 0.5), UnitQuaternion::identity()),
            Pose::from_parts(Translation3::new(f64::INFINITY, 0.0, 0.5), UnitQuaternion::identity()),
            Pose::from_parts(
                Translation3::new(0.3, 0.0, 0.5),
                UnitQuaternion::new_unchecked(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0)),
            ),
            Pose::from_parts(
                Translation3::new(0.3, 0.0, 0.5),
                UnitQuaternion::new_unchecked(Quaternion::new(0.0, 0.0, 0.0, 0.0)),
            ),
        ];
        for target in bad {
            let sol = solver.solve(&target, Seed::Previous);
            assert_eq!(sol.status, IkStatus::Failed);
            assert!(chain.within_limits(&sol.q, 0.0));
            assert!(!sol.pos_residual_m.is_nan() && !sol.rot_residual_rad.is_nan());
        }
        // Out of reach: the closest pose, finite and in limits.
        for target in [
            Pose::from_parts(Translation3::new(5.0, 0.0, 0.5), UnitQuaternion::identity()),
            Pose::from_parts(Translation3::new(0.0, 0.0, -1.2), UnitQuaternion::identity()),
            Pose::from_parts(Translation3::new(1e9, -1e9, 1e9), UnitQuaternion::from_euler_angles(1.0, 2.0, 3.0)),
        ] {
            let sol = solver.solve(&target, Seed::Mid);
            assert_eq!(sol.status, IkStatus::ClosestReachable, "{name}: {target:?}");
            assert!(chain.within_limits(&sol.q, 0.0));
            assert!(sol.pos_residual_m.is_finite() && sol.rot_residual_rad.is_finite());
        }
        // Seeds of the wrong length or with NaN are repaired, not trusted.
        let q = chain.mid();
        let sol = solver.solve(&chain.fk(&q), Seed::Joints(&[f64::NAN, 1.0]));
        assert!(chain.within_limits(&sol.q, 0.0));
    }
}

#[test]
fn out_of_reach_gets_closer_than_the_seed() {
    // A target 10 % beyond full stretch: the closest pose lies near the stretched arm, far better than the seed.
    for name in PRESETS {
        let chain = chain(name);
        let mut solver = Solver::new(&chain);
        let reach_dir = Vector3::new(0.6, 0.3, 0.5).normalize();
        let target = Pose::from_parts(Translation3::from(reach_dir * 1.6), UnitQuaternion::identity());
        let seed_err = (chain.fk(&chain.mid()).translation.vector - target.translation.vector).norm();
        let sol = solver.solve(&target, Seed::Mid);
        assert_eq!(sol.status, IkStatus::ClosestReachable);
        assert!(sol.pos_residual_m < seed_err, "{name}: {} vs seed {seed_err}", sol.pos_residual_m);
    }
}

/// A smooth joint path: a random walk with bounded, smoothly varying speed, reflected inside the limits.
fn smooth_path(rng: &mut SplitMix, chain: &Chain, steps: usize, max_step: &[f64]) -> Vec<Vec<f64>> {
    let n = chain.dof();
    let mut q: Vec<f64> = chain
        .joints()
        .iter()
        .map(|j| {
            let (lo, hi) = (j.limits.min + 0.4, j.limits.max - 0.4);
            lo + rng.next_f64() * (hi - lo)
        })
        .collect();
    let mut v: Vec<f64> = (0..n).map(|i| (rng.next_f64() * 2.0 - 1.0) * max_step[i]).collect();
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        out.push(q.clone());
        for i in 0..n {
            let lim = chain.joint_limits(i);
            v[i] = (v[i] + (rng.next_f64() * 2.0 - 1.0) * 0.1 * max_step[i]).clamp(-max_step[i], max_step[i]);
            if q[i] + v[i] > lim.max - 0.3 || q[i] + v[i] < lim.min + 0.3 {
                v[i] = -v[i];
            }
            q[i] += v[i];
        }
    }
    out
}

/// Control period of the tracking tests, s.
const DT: f64 = 0.01;

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x1C0FFEE),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn fk_ik_fk_round_trip(preset in 0usize..3, seed in any::<u64>(), tracking in any::<bool>()) {
        let chain = chain(PRESETS[preset]);
        let mut solver = Solver::new(&chain);
        let mut rng = SplitMix(seed);
        let q = random_q(&mut rng, &chain, 1.0);
        let target = chain.fk(&q);
        let near: Vec<f64> = q.iter().map(|v| v + 0.01).collect();
        let sol = if tracking { solver.solve(&target, Seed::Joints(&near)) } else { solver.solve(&target, Seed::Mid) };
        prop_assert_eq!(sol.status, IkStatus::Converged);
        prop_assert!(chain.within_limits(&sol.q, 0.0));
        let reached = chain.fk(&sol.q);
        prop_assert!((reached.translation.vector - target.translation.vector).norm() <= 1e-9);
        prop_assert!(reached.rotation.angle_to(&target.rotation) <= 1e-9);
    }

    #[test]
    fn any_target_gives_finite_in_limit_joints(
        preset in 0usize..3,
        x in -3.0f64..3.0, y in -3.0f64..3.0, z in -3.0f64..3.0,
        w in -1.0f64..1.0, i in -1.0f64..1.0, j in -1.0f64..1.0, k in -1.0f64..1.0,
    ) {
        let chain = chain(PRESETS[preset]);
        let mut solver = Solver::new(&chain);
        let rot = UnitQuaternion::new_unchecked(Quaternion::new(w, i, j, k));
        let sol = solver.solve(&Pose::from_parts(Translation3::new(x, y, z), rot), Seed::Mid);
        prop_assert!(chain.within_limits(&sol.q, 0.0));
        prop_assert!(!sol.pos_residual_m.is_nan() && !sol.rot_residual_rad.is_nan());
        prop_assert!(sol.arm_angle.is_none_or(|a| a.is_finite()));
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 12,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn tracking_never_jumps(preset in 0usize..3, seed in any::<u64>()) {
        tracking_never_jumps_on(preset, seed)?;
    }
}

/// The body of `tracking_never_jumps` for one preset.
fn tracking_never_jumps_on(preset: usize, seed: u64) -> Result<(), TestCaseError> {
    {
        // The operator's path moves every joint at up to a quarter of its velocity limit; the solver, seeded with
        // its previous answer, must never need more than the full limit between two periods.
        // Paths keep 0.3 rad from the limits (the solver's answer differs from the path by self-motion, which must
        // have room) and away from singularities (S-R-S arms: a middle joint or the elbow within about 15° of its
        // singular value, the Panda's shoulder likewise; every arm: the Jacobian's smallest singular value below 0.05),
        // where following a Cartesian
        // path exactly needs unbounded joint speed whatever the solver.
        let chain = chain(PRESETS[preset]);
        let max_step: Vec<f64> = chain.joints().iter().map(|j| 0.25 * j.limits.max_vel * DT).collect();
        let mut rng = SplitMix(seed);
        let an = Analytic::new(&chain);
        let sigma_min = |q: &[f64]| chain.jacobian(q).svd(false, false).singular_values.min();
        // The Panda (not S-R-S): its shoulder singularity, joint 2 within about 15° of 0, by the same measure.
        let shoulder = |q: &[f64]| an.is_some() || q[1].sin().abs() >= 0.25;
        let regular = |p: &[Vec<f64>]| {
            p.iter().all(|q| an.as_ref().is_none_or(|an| !an.near_singular(q)) && shoulder(q) && sigma_min(q) >= 0.05)
        };
        let mut path = smooth_path(&mut rng, &chain, 200, &max_step);
        for _ in 0..200 {
            if regular(&path) {
                break;
            }
            path = smooth_path(&mut rng, &chain, 200, &max_step);
        }
        prop_assume!(regular(&path));
        let mut solver = Solver::new(&chain);
        solver.set_previous(Some(&path[0]));
        let mut prev = path[0].clone();
        for q in &path {
            let sol = solver.solve(&chain.fk(q), Seed::Previous);
            prop_assert_eq!(sol.status, IkStatus::Converged);
            prop_assert!(chain.within_limits(&sol.q, 0.0));
            // (The answer differs from the path by self-motion; where the answer itself is near the Panda's
            // shoulder singularity the same exclusion applies.)
            if !shoulder(&sol.q) || !shoulder(&prev) {
                prev = sol.q;
                continue;
            }
            for (i, (a, b)) in sol.q.iter().zip(&prev).enumerate() {
                let limit = chain.joint_limits(i).max_vel * DT;
                prop_assert!(
                    (a - b).abs() <= limit,
                    "joint {} jumped {} rad > {} rad; singular {:?}; q {:?} prev {:?}",
                    i,
                    (a - b).abs(),
                    limit,
                    an.as_ref().map(|an| an.near_singular(&sol.q)),
                    sol.q,
                    prev
                );
            }
            prev = sol.q;
        }
    }
    Ok(())
}

/// The tracking paths of `core/examples/ik_bench.rs` (the same generator and seed): path `index` of robot number
/// `robot_index` (0 iiwa14, 1 panda, 2 paper).
fn bench_path(chain: &Chain, robot_index: u64, index: usize) -> Vec<Vec<f64>> {
    let mut rng = SplitMix(0xC01D + robot_index);
    for _ in 0..10_000 * chain.dof() {
        rng.next_f64();
    }
    let mut out = Vec::new();
    for _ in 0..=index {
        out.clear();
        let mut q: Vec<f64> = chain
            .joints()
            .iter()
            .map(|j| j.limits.min + 0.2 + rng.next_f64() * (j.limits.max - j.limits.min - 0.4))
            .collect();
        let mut v: Vec<f64> = (0..7).map(|_| (rng.next_f64() * 2.0 - 1.0) * 0.01).collect();
        for _ in 0..200 {
            out.push(q.clone());
            for i in 0..7 {
                let l = chain.joint_limits(i);
                v[i] = (v[i] + (rng.next_f64() * 2.0 - 1.0) * 0.2 * 0.01).clamp(-0.01, 0.01);
                if q[i] + v[i] > l.max - 0.05 || q[i] + v[i] < l.min + 0.05 {
                    v[i] = -v[i];
                }
                q[i] += v[i];
            }
        }
    }
    out
}

/// Tracks one path of the bench from its first configuration and returns the largest joint step, rad, after
/// checking that every answer reaches its target inside the limits. Both with the default configuration
/// (continuity first) and with the nearest answer however far (`track_max_jump_rad` `None`): the larger step.
fn track_bench_path(name: &str, robot_index: u64, index: usize) -> (f64, usize) {
    let a = track_bench_path_with(name, robot_index, index, SolverConfig::default());
    let b = track_bench_path_with(
        name,
        robot_index,
        index,
        SolverConfig { track_max_jump_rad: None, ..SolverConfig::default() },
    );
    if a.0 >= b.0 { a } else { b }
}

fn track_bench_path_with(name: &str, robot_index: u64, index: usize, config: SolverConfig) -> (f64, usize) {
    let chain = chain(name);
    let path = bench_path(&chain, robot_index, index);
    let mut solver = Solver::with_config(&chain, config);
    solver.set_previous(Some(&path[0]));
    let mut prev = path[0].clone();
    let (mut largest, mut at) = (0.0f64, 0);
    for (k, q) in path.iter().enumerate() {
        let target = chain.fk(q);
        let sol = solver.solve(&target, Seed::Previous);
        check_solution(&chain, &target, &sol, 1e-9);
        let step = sol.q.iter().zip(&prev).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        if step > largest {
            (largest, at) = (step, k);
        }
        prev = sol.q;
    }
    (largest, at)
}

#[test]
fn tracking_rides_the_end_of_a_shrinking_arm_angle_interval() {
    // The paper arm's bench path 15: from step 195 the answer's arm angle sits at the upper end of its branch's
    // feasible interval (joint 6 at its limit) while the interval shrinks. At step 198 the closed-form joint 6 at
    // that end came out 4.4e-16 rad above its limit, the branch was rejected and tracking jumped 3.15 rad to
    // another branch. The generator's own path stays inside the same interval, so the answer must stay continuous.
    // (Without redundancy resolution: the answer stays on the generator's own arm angle, which rides the end.)
    let still = |c: SolverConfig| SolverConfig { redundancy_rate_rad: 0.0, ..c };
    let a = track_bench_path_with("paper", 2, 15, still(SolverConfig::default()));
    let b = track_bench_path_with(
        "paper",
        2,
        15,
        still(SolverConfig { track_max_jump_rad: None, ..SolverConfig::default() }),
    );
    let (largest, at) = if a.0 >= b.0 { a } else { b };
    assert!(largest < 0.2, "paper path 15: a {largest:.3} rad jump at step {at}");
    // The analytic tracking step itself, from the old answer at step 197 (the upper end of that step's interval):
    // the seed's arm angle lies beyond the shrunk interval of step 198, so the answer is that interval's end.
    let chain = chain("paper");
    let an = Analytic::new(&chain).unwrap();
    let path = bench_path(&chain, 2, 15);
    let end = |k: usize| {
        let tf = Tf::from_pose(&chain.fk(&path[k]));
        let &(_, hi) = an.feasible_arcs(&tf, 2).iter().find(|a| a.0 < 0.3 && a.1 > 0.3).unwrap();
        (tf, hi, an.solve_at(&tf, 2, hi).unwrap())
    };
    let (_, _, mut seed) = end(197);
    seed[5] = seed[5].min(chain.joint_limits(5).max);
    let (tf, hi, q) = end(198);
    assert!(q[5] > chain.joint_limits(5).max, "the end's closed form overshoots (the case this test guards)");
    let sol = an.solve(&tf, &seed, 0.2, 0.0).expect("an answer");
    let step = sol.q.iter().zip(&seed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(
        sol.branch == 2 && (sol.psi - hi).abs() < 1e-9,
        "branch {} ψ {} at a {step:.3} rad step",
        sol.branch,
        sol.psi
    );
    assert!(step < 0.1 && chain.within_limits(&sol.q, 0.0));
}

#[test]
fn tracking_locks_a_joint_that_reaches_its_limit() {
    // The Panda's bench path 3: the answer's joint 3 reaches its limit (2.8973 rad) at step 178 while the pose
    // moves on. Damped least squares kept proposing steps through the limit, clamped them, stalled, and the
    // semi-analytic fallback jumped 3.13 rad to the shoulder's other branch; with the joint locked at its limit
    // the other six follow the pose.
    let (largest, at) = track_bench_path("panda", 1, 3);
    assert!(largest < 0.2, "panda path 3: a {largest:.3} rad jump at step {at}");
}

#[test]
fn continuity_first_never_steps_further_than_its_bound() {
    // From a seed far from every answer of the target (another random configuration), a tracking solve moves no
    // joint more than `track_max_jump_rad` and stays inside the limits. Solving again from each answer (the
    // pipeline holding one target) gets there continuously when the limits leave a way; otherwise the answer holds
    // as ClosestReachable, and a cold solve (the deliberate re-configuration) reaches the target.
    for name in PRESETS {
        let chain = chain(name);
        let mut solver = Solver::new(&chain);
        let bound = solver.config.track_max_jump_rad.expect("continuity first by default");
        let mut rng = SplitMix(21);
        let (mut cut, mut reached) = (0, 0);
        for _ in 0..40 {
            let start = random_q(&mut rng, &chain, 0.9);
            let goal = random_q(&mut rng, &chain, 0.9);
            let target = chain.fk(&goal);
            solver.set_previous(Some(&start));
            let mut prev = start.clone();
            let mut converged = false;
            for k in 0..200 {
                let sol = solver.solve(&target, Seed::Previous);
                let step = sol.q.iter().zip(&prev).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                assert!(step <= bound, "{name}: a {step} rad step");
                assert!(chain.within_limits(&sol.q, 0.0));
                if k == 0 && sol.status != IkStatus::Converged {
                    cut += 1;
                }
                if sol.status == IkStatus::Converged {
                    check_solution(&chain, &target, &sol, 1e-9);
                    converged = true;
                    break;
                }
                prev = sol.q;
            }
            if converged {
                reached += 1;
            } else {
                check_solution(&chain, &target, &solver.solve(&target, Seed::Mid), 1e-9);
            }
        }
        assert!(cut > 30, "{name}: most first solves are far ({cut} of 40 were cut)");
        assert!(reached > 20, "{name}: only {reached} of 40 targets reached continuously");
    }
}

/// Solves `target` from `seed` `n` times in a row (a still target at 1 kHz for `n` ms), checking every answer
/// (converged, inside the limits, the tool on target: the self-motion never moves it), and returns the answers.
fn rest(solver: &mut Solver, chain: &Chain, target: &Pose, seed: &[f64], n: usize) -> Vec<Vec<f64>> {
    solver.set_previous(Some(seed));
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let sol = solver.solve(target, Seed::Previous);
        check_solution(chain, target, &sol, 1e-9);
        out.push(sol.q);
    }
    out
}

#[test]
fn at_rest_it_converges_and_stops() {
    // A still target from a seed on its self-motion: after 1 s at 1 kHz no joint moves more than 1e-6 rad per
    // solve (in fact not at all: the free parameter lands on the objective's best and the deadband holds it).
    for name in PRESETS {
        let chain = chain(name);
        let mut solver = Solver::new(&chain);
        let mut rng = SplitMix(31);
        let mut moved = 0;
        for _ in 0..20 {
            let q0 = random_q(&mut rng, &chain, 0.8);
            let target = chain.fk(&q0);
            let qs = rest(&mut solver, &chain, &target, &q0, 1100);
            for w in qs[1000..].windows(2) {
                let d = step(&w[1], &w[0]);
                assert!(d <= 1e-6, "{name}: still moving {d:e} rad per solve after 1 s from {q0:?}");
            }
            moved += usize::from(step(&qs[1099], &q0) > 1e-3);
        }
        // The test must be able to fail: most seeds are not already at the objective's best.
        assert!(moved >= 10, "{name}: only {moved} of 20 rests moved away from their seed");
    }
}

#[test]
fn at_rest_the_configuration_does_not_depend_on_the_path() {
    // A still target reached from different arm angles of one arc of one branch, and by a moving target that
    // ends there, comes to rest at one configuration (the objective's best on that arc) within 1e-6 rad.
    for name in ["paper", "iiwa14"] {
        let chain = chain(name);
        let an = Analytic::new(&chain).unwrap();
        let mut solver = Solver::new(&chain);
        let mut rng = SplitMix(32);
        let mut compared = 0;
        for _ in 0..20 {
            let q0 = random_q(&mut rng, &chain, 0.8);
            let target = chain.fk(&q0);
            let tf = Tf::from_pose(&target);
            let (branch, psi0) = an.describe(&tf, &q0).unwrap();
            let Some(&(lo, hi)) = an.feasible_arcs(&tf, branch).iter().find(|(lo, hi)| {
                let p = psi0 + std::f64::consts::TAU * ((0.5 * (lo + hi) - psi0) / std::f64::consts::TAU).round();
                p >= *lo && p <= *hi
            }) else {
                continue;
            };
            let starts: Vec<Vec<f64>> = [0.2, 0.5, 0.8]
                .iter()
                .filter_map(|f| an.solve_at(&tf, branch, lo + f * (hi - lo)).map(|q| q.to_vec()))
                .filter(|q| chain.within_limits(q, 0.0))
                .collect();
            let rests: Vec<Vec<f64>> =
                starts.iter().map(|s| rest(&mut solver, &chain, &target, s, 3000).pop().unwrap()).collect();
            // A moving approach: the target moves to `target` over 100 solves from a pose 0.05 rad away.
            let q1: Vec<f64> = q0.iter().map(|v| v + 0.05).collect();
            solver.set_previous(Some(&q1));
            for k in 0..100 {
                let f = k as f64 / 100.0;
                let qk: Vec<f64> = q1.iter().zip(&q0).map(|(a, b)| a + (b - a) * f).collect();
                solver.solve(&chain.fk(&qk), Seed::Previous);
            }
            let end = solver.previous().unwrap().to_vec();
            let approach = rest(&mut solver, &chain, &target, &end, 3000).pop();
            let in_arc = |q: &[f64]| {
                let (b, p) = an.describe(&tf, q).unwrap();
                let p = p + std::f64::consts::TAU * ((0.5 * (lo + hi) - p) / std::f64::consts::TAU).round();
                b == branch && p >= lo && p <= hi
            };
            for (k, r) in rests.iter().chain(approach.iter()).enumerate() {
                if !in_arc(r) {
                    continue;
                }
                let d = step(r, &rests[0]);
                let psi = |q: &[f64]| an.describe(&tf, q).unwrap().1;
                assert!(
                    d <= 1e-6,
                    "{name}: rest {k} differs by {d:e} rad (ψ {} vs {}, arc {lo}..{hi}, objective {} vs {})",
                    psi(r),
                    psi(&rests[0]),
                    solver.score(&r[..].try_into().unwrap()),
                    solver.score(&rests[0][..].try_into().unwrap())
                );
                compared += 1;
            }
        }
        assert!(compared >= 40, "{name}: only {compared} rests compared");
    }
}

/// What a table case expects of the answer's branch.
#[derive(Debug, Clone, Copy)]
enum Branch {
    /// None (numeric answers, not converged).
    None,
    /// The seed's own branch.
    OfSeed,
    /// The branch with the best objective over all branches (cold).
    Best,
    /// Some branch (the Panda: none reported).
    Any,
}

#[test]
fn the_selection_policy_by_table() {
    // (robot, target configuration (None: out of reach), seed, config, expected status, expected branch).
    let far = |rng: &mut SplitMix, chain: &Chain| random_q(rng, chain, 0.9);
    let mut rng = SplitMix(41);
    let unbounded = SolverConfig { track_max_jump_rad: None, ..SolverConfig::default() };
    struct Case {
        robot: &'static str,
        target: Option<Vec<f64>>,
        seed: Option<Vec<f64>>,
        config: SolverConfig,
        status: IkStatus,
        branch: Branch,
    }
    let mut cases = Vec::new();
    for robot in PRESETS {
        let chain = chain(robot);
        let srs = robot != "panda";
        let q = random_q(&mut rng, &chain, 0.8);
        let (cfg, b) = (SolverConfig::default(), if srs { Branch::OfSeed } else { Branch::None });
        // Cold: the best branch by the objective.
        let best = if srs { Branch::Best } else { Branch::None };
        cases.push(Case {
            robot,
            target: Some(q.clone()),
            seed: None,
            config: cfg,
            status: IkStatus::Converged,
            branch: best,
        });
        // Tracking from the answer itself: converged on the seed's branch.
        cases.push(Case {
            robot,
            target: Some(q.clone()),
            seed: Some(q.clone()),
            config: cfg,
            status: IkStatus::Converged,
            branch: b,
        });
        // Out of reach: the closest pose, no branch.
        cases.push(Case {
            robot,
            target: None,
            seed: Some(q.clone()),
            config: cfg,
            status: IkStatus::ClosestReachable,
            branch: Branch::None,
        });
        // A far target: reconfiguring (bounded step), or with no bound the nearest answer at once.
        let g = far(&mut rng, &chain);
        cases.push(Case {
            robot,
            target: Some(g.clone()),
            seed: Some(q.clone()),
            config: cfg,
            status: IkStatus::Reconfiguring,
            branch: Branch::None,
        });
        let any = if srs { Branch::Any } else { Branch::None };
        cases.push(Case {
            robot,
            target: Some(g),
            seed: Some(q),
            config: unbounded,
            status: IkStatus::Converged,
            branch: any,
        });
    }
    for (k, c) in cases.iter().enumerate() {
        let chain = chain(c.robot);
        let mut solver = Solver::with_config(&chain, c.config);
        let target = match &c.target {
            Some(q) => chain.fk(q),
            None => Pose::from_parts(Translation3::new(2.0, 1.0, 1.5), UnitQuaternion::identity()),
        };
        let sol = match &c.seed {
            Some(s) => solver.solve(&target, Seed::Joints(s)),
            None => solver.solve(&target, Seed::Mid),
        };
        assert_eq!(sol.status, c.status, "case {k} ({}): {sol:?}", c.robot);
        assert!(chain.within_limits(&sol.q, 0.0), "case {k}");
        if let Some(s) = &c.seed
            && c.config.track_max_jump_rad.is_some()
        {
            assert!(step(&sol.q, s) <= DEFAULT_TRACK_MAX_JUMP_RAD, "case {k}: a jump");
        }
        let tf = Tf::from_pose(&target);
        match c.branch {
            Branch::None => assert_eq!(sol.branch, None, "case {k}"),
            Branch::Any => assert!(sol.branch.is_some(), "case {k}"),
            Branch::OfSeed => {
                let an = Analytic::new(&chain).unwrap();
                let seed_branch = an.describe(&tf, c.seed.as_ref().unwrap()).map(|d| d.0);
                assert_eq!(sol.branch, seed_branch, "case {k}");
            }
            Branch::Best => {
                let an = Analytic::new(&chain).unwrap();
                let mine = solver.score(&sol.q[..].try_into().unwrap());
                let best = (0..8u8).map(|b| grid_best(&solver, &an, &tf, b)).fold(f64::NEG_INFINITY, f64::max);
                assert!(mine >= best - 1e-6, "case {k}: cold objective {mine} < best branch's {best}");
            }
        }
    }
}

/// The best objective of one branch's in-limit answers on a grid of 3600 arm angles.
fn grid_best(solver: &Solver, an: &Analytic, tf: &Tf, branch: u8) -> f64 {
    (0..3600)
        .filter_map(|k| {
            let psi = -std::f64::consts::PI + k as f64 * std::f64::consts::TAU / 3600.0;
            an.solve_at(tf, branch, psi).filter(|q| an.within_limits(q))
        })
        .map(|q| solver.score(&q))
        .fold(f64::NEG_INFINITY, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x7ED0),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn a_cold_answer_is_at_least_as_good_as_every_branch(preset in 0usize..2, seed in any::<u64>()) {
        let chain = chain(PRESETS[preset]);
        let an = Analytic::new(&chain).unwrap();
        let mut solver = Solver::new(&chain);
        let q = random_q(&mut SplitMix(seed), &chain, 1.0);
        let target = chain.fk(&q);
        let sol = solver.solve(&target, Seed::Mid);
        prop_assert_eq!(sol.status, IkStatus::Converged);
        let mine = solver.score(&sol.q[..].try_into().unwrap());
        let tf = Tf::from_pose(&target);
        for b in 0..8u8 {
            let other = grid_best(&solver, &an, &tf, b);
            prop_assert!(mine >= other - 1e-3, "branch {}: {} > cold {}", b, other, mine);
        }
    }

    #[test]
    fn every_tracking_answer_is_inside_the_limits_and_a_self_motion_keeps_the_tool(
        preset in 0usize..3, seed in any::<u64>(),
    ) {
        // From a seed on the target's self-motion, every solve moves only along it: the tool stays on target (within
        // the 1e-9 tolerance), every answer inside the limits.
        let chain = chain(PRESETS[preset]);
        let mut solver = Solver::new(&chain);
        let q = random_q(&mut SplitMix(seed), &chain, 1.0);
        let target = chain.fk(&q);
        solver.set_previous(Some(&q));
        for _ in 0..50 {
            let sol = solver.solve(&target, Seed::Previous);
            prop_assert_eq!(sol.status, IkStatus::Converged);
            prop_assert!(chain.within_limits(&sol.q, 0.0));
            prop_assert!(sol.pos_residual_m <= 1e-9 && sol.rot_residual_rad <= 1e-9);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 16,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x6EA1),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn a_reconfiguration_goal_is_no_farther_than_the_rotation_rule(preset in 0usize..2, seed in any::<u64>()) {
        // The goal of a reconfiguration (S-R-S) is an in-limit answer, no farther from the seed (largest joint
        // change) than the previous rule's (each branch at the arm angle nearest the seed's shoulder rotation), and
        // no nearer than the nearest answer on a grid of 3600 arm angles of every branch allows (less 1e-6 rad).
        let chain = chain(PRESETS[preset]);
        let an = Analytic::new(&chain).unwrap();
        let mut rng = SplitMix(seed);
        let target_q = random_q(&mut rng, &chain, 1.0);
        let seed_q = random_q(&mut rng, &chain, 1.0);
        let tf = Tf::from_pose(&chain.fk(&target_q));
        let goal = an.nearest(&tf, &seed_q).expect("the target's own configuration is an answer");
        prop_assert!(an.within_limits(&goal.q));
        let fk = Tf::from_pose(&chain.fk(&goal.q));
        let (ep, er) = residuals(&fk, &tf);
        prop_assert!(ep < 1e-9 && er < 1e-9);
        let mine = step(&goal.q, &seed_q);
        let old = step(&an.nearest_by_rotation(&tf, &seed_q).unwrap(), &seed_q);
        prop_assert!(mine <= old + 1e-12, "goal {} rad from the seed, the rotation rule's {}", mine, old);
        let mut grid = f64::INFINITY;
        for b in 0..8u8 {
            for k in 0..3600 {
                let psi = -std::f64::consts::PI + k as f64 * std::f64::consts::TAU / 3600.0;
                if let Some(q) = an.solve_at(&tf, b, psi).filter(|q| an.within_limits(q)) {
                    grid = grid.min(step(&q, &seed_q));
                }
            }
        }
        prop_assert!(mine >= grid - 1e-3, "goal {} rad nearer than the grid's nearest {}", mine, grid);
    }
}

#[test]
fn parabolic_refinement_finds_a_smooth_maximum() {
    // Data-driven: (function, bracket, inner point, maximum).
    type Case = (fn(f64) -> f64, f64, f64, f64, f64);
    let cases: [Case; 3] = [
        (|x| -(x - 0.3) * (x - 0.3), -1.0, 0.0, 1.0, 0.3),
        (|x| (x - 1.0).cos(), 0.0, 0.2, 2.5, 1.0),
        (|x| -(x - 0.9).powi(4) - 0.1 * x, 0.0, 0.5, 1.0, 0.9 - (0.025f64).cbrt()),
    ];
    for (k, (f, a, b, c, best)) in cases.into_iter().enumerate() {
        let (x, v) = analytic::parabolic_max(a, b, c, f(b), 30, f);
        assert!((x - best).abs() < 2e-3, "case {k}: {x} instead of {best}");
        assert!(v >= f(best) - 1e-6 && v == f(x), "case {k}");
    }
}

/// The control loop's rest (issue 15, the FMU's `arm.q` at constant inputs): a pipeline with the FMU's defaults
/// (fitted calibration from the first 0.1 s of poses, the preset's collision guard, 1 kHz control) held at one
/// tracker pose, poses every `h_s` seconds; the arm's position after `seconds`, and its largest joint change over
/// the last 0.1 s, rad.
fn pipeline_rest(preset: &str, position: [f64; 3], h_s: f64, seconds: f64) -> (Vec<f64>, f64) {
    use crate::{
        frame::TrackerPose,
        hand::HandModel,
        pipeline::{Pipeline, PipelineConfig, calibration::NOMINAL_HAND_ORIENTATION},
    };
    let config = PipelineConfig::new(Robot::preset(preset).unwrap(), HandModel::human(0.19).unwrap());
    let mut p = Pipeline::new(config).unwrap();
    let pose = |k: u64| TrackerPose { seq: k, t: k as f64 * h_s, position, orientation: NOMINAL_HAND_ORIENTATION };
    let window = (0.1 / h_s).round() as u64 + 1;
    let reference: Vec<TrackerPose> = (0..window).map(pose).collect();
    for _ in 0..window {
        for _ in 0..(h_s / 1e-3).round() as usize {
            p.step();
        }
    }
    p.calibrate(&reference).unwrap();
    let ticks = (h_s / 1e-3).round() as usize;
    let n = (seconds / h_s).round() as u64;
    let tail = (0.1 / h_s).round() as u64;
    let (mut moved, mut last) = (0.0f64, None::<Vec<f64>>);
    for k in window..window + n {
        p.push_pose(&pose(k)).unwrap();
        for _ in 0..ticks {
            p.step();
        }
        let q = p.row().pos[..7].to_vec();
        if k + tail >= window + n
            && let Some(l) = &last
        {
            moved = moved.max(step(&q, l));
        }
        last = Some(q);
    }
    (last.unwrap(), moved)
}

/// The pipeline of [`pipeline_rest`] calibrated at `start` (m), the hand then moved to `via` and on to `end` (two
/// legs of 0.5 s each, smooth at both ends), then held at `end` for `seconds` with poses every `h_s` seconds:
/// the arm's position at the end (rad) and the largest joint change between two poses over the last 0.1 s.
fn pipeline_rest_via(
    preset: &str,
    start: [f64; 3],
    via: [f64; 3],
    end: [f64; 3],
    h_s: f64,
    seconds: f64,
) -> (Vec<f64>, f64) {
    use crate::{
        frame::TrackerPose,
        hand::HandModel,
        pipeline::{Pipeline, PipelineConfig, calibration::NOMINAL_HAND_ORIENTATION},
    };
    let config = PipelineConfig::new(Robot::preset(preset).unwrap(), HandModel::human(0.19).unwrap());
    let mut p = Pipeline::new(config).unwrap();
    let pose = |k: u64, position: [f64; 3]| TrackerPose {
        seq: k,
        t: k as f64 * h_s,
        position,
        orientation: NOMINAL_HAND_ORIENTATION,
    };
    let window = (0.1 / h_s).round() as u64 + 1;
    let reference: Vec<TrackerPose> = (0..window).map(|k| pose(k, start)).collect();
    let ticks = (h_s / 1e-3).round() as usize;
    for _ in 0..window as usize * ticks {
        p.step();
    }
    p.calibrate(&reference).unwrap();
    let leg = (0.5 / h_s).round() as u64;
    let n = 2 * leg + (seconds / h_s).round() as u64;
    let tail = (0.1 / h_s).round() as u64;
    let (mut moved, mut last) = (0.0f64, None::<Vec<f64>>);
    for j in 0..n {
        // Smoothstep blends: start → via, then via → end, then held.
        let blend = |a: [f64; 3], b: [f64; 3], u: f64| {
            let w = u * u * (3.0 - 2.0 * u);
            std::array::from_fn(|i| a[i] + (b[i] - a[i]) * w)
        };
        let position = if j < leg {
            blend(start, via, (j + 1) as f64 / leg as f64)
        } else if j < 2 * leg {
            blend(via, end, (j + 1 - leg) as f64 / leg as f64)
        } else {
            end
        };
        p.push_pose(&pose(window + j, position)).unwrap();
        for _ in 0..ticks {
            p.step();
        }
        let q = p.row().pos[..7].to_vec();
        if j + tail >= n
            && let Some(l) = &last
        {
            moved = moved.max(step(&q, l));
        }
        last = Some(q);
    }
    (last.unwrap(), moved)
}

#[test]
fn a_still_hand_reached_along_different_paths_rests_at_one_configuration() {
    // The contract with the loop's redundancy resolution on: a still target reached along different paths
    // (directly, or by 6 cm detours up or sideways) and with poses every 1, 2 and 10 ms rests within 1e-6 rad of
    // one configuration (the reference posture term makes the objective's best unique), and no joint moves more
    // than 1e-9 rad between two poses over the last 0.1 s of 3 s held.
    const { assert!(crate::pipeline::LOOP_REDUNDANCY_RATE_RAD > 0.0, "the loop's redundancy resolution is off") };
    let start = [0.45, 0.1, -0.3];
    let end = [0.48, 0.07, -0.28];
    // The presets whose loop has the redundancy on (`pipeline::loop_redundancy_rate`).
    for preset in
        PRESETS.into_iter().filter(|p| crate::pipeline::loop_redundancy_rate(&Robot::preset(p).unwrap()) > 0.0)
    {
        let mut rests: Vec<(String, Vec<f64>)> = Vec::new();
        for (name, via) in [("direct", end), ("up", [0.46, 0.09, -0.22]), ("side", [0.46, 0.16, -0.3])] {
            for h in [1e-3, 2e-3, 1e-2] {
                if name != "direct" && h == 2e-3 {
                    continue;
                }
                let (q, moved) = pipeline_rest_via(preset, start, via, end, h, 3.0);
                assert!(moved <= 1e-9, "{preset} {name} h = {h} s: still moving {moved:e} rad");
                rests.push((format!("{name} h = {h} s"), q));
            }
        }
        for (what, q) in &rests {
            let d = step(q, &rests[0].1);
            eprintln!("{preset} {what}: {d:e} rad from {}", rests[0].0);
            assert!(d <= 1e-6, "{preset} {what} rests {d:e} rad from {}: {q:?} vs {:?}", rests[0].0, rests[0].1);
        }
    }
}

#[test]
fn the_control_loop_rests_where_it_rests_whatever_the_input_rate() {
    // Constant inputs with poses every 1, 2 and 10 ms: one rest configuration within the 1e-6 rad (measured:
    // bit for bit; the rest is the fitted calibration's reference configuration, and before the calibration's mean
    // was exact for identical poses the 101, 51 and 11 copies of one pose gave means a few ulps apart and rests up to
    // 2.3e-2 rad apart), reached and kept (no joint moves more than 1e-9 rad over the last 0.1 s of 4 s).
    for preset in PRESETS {
        for position in [[0.45, 0.1, -0.3], [0.35, 0.15, -0.3]] {
            let rests: Vec<(f64, Vec<f64>, f64)> = [1e-3, 2e-3, 1e-2]
                .iter()
                .map(|&h| {
                    let (q, moved) = pipeline_rest(preset, position, h, 4.0);
                    (h, q, moved)
                })
                .collect();
            for (h, q, moved) in &rests {
                eprintln!(
                    "{preset} {position:?} h = {h} s: moved {moved:e} rad, {:e} rad from h = 1 ms",
                    step(q, &rests[0].1)
                );
            }
            for (h, q, moved) in &rests {
                assert!(*moved <= 1e-9, "{preset} {position:?}: still moving {moved:e} rad at h = {h} s");
                let d = step(q, &rests[0].1);
                assert!(
                    d <= 1e-6,
                    "{preset} {position:?}: h = {h} s rests {d:e} rad from h = 1 ms: {q:?} vs {:?}",
                    rests[0].1
                );
            }
        }
    }
}

#[test]
fn the_diagnosis_finds_an_open_continuation_and_none_within_a_zero_bound() {
    use super::diagnosis::EndCause;
    // From an answer q0 to the target of q1 = q0 + 0.01 rad per joint: the dense search finds an answer in q0's own
    // branch no farther than q1 (up to the Panda's joint-7 grid), so the arc is open (c); with a bound of 0 no
    // answer fits (the target moved), so the diagnosis must not say the arc was open.
    for name in PRESETS {
        let chain = chain(name);
        let solver = Solver::new(&chain);
        let mut rng = SplitMix(77);
        for _ in 0..10 {
            let q0 = random_q(&mut rng, &chain, 0.8);
            let q1: Vec<f64> = q0.iter().map(|v| v + 0.01).collect();
            let (t0, t1) = (chain.fk(&q0), chain.fk(&q1));
            let path: [&[f64]; 2] = [&q0, &q1];
            let d = solver.diagnose_end(&t0, &t1, &q0, &path, 0.2);
            assert_eq!(d.cause, EndCause::ArcStillOpen, "{name}: {d:?} from {q0:?}");
            assert!(d.same_branch_step <= 0.02, "{name}: {d:?}");
            assert!(d.any_branch_step <= d.same_branch_step, "{name}: {d:?}");
            let d0 = solver.diagnose_end(&t0, &t1, &q0, &path, 0.0);
            assert_ne!(d0.cause, EndCause::ArcStillOpen, "{name}: {d0:?}");
        }
    }
}

#[test]
fn the_placement_tells_branch_and_arc_and_the_oracle_stays_on_the_component() {
    use super::diagnosis::Placement;
    // S-R-S: for a random in-limit q0 and its target, every branch's every arc's middle is placed against q0 by
    // the definition (another branch; the same branch on the arc holding q0's arm angle; another arc), and the
    // oracle's nearest answer on q0's component reaches the target, is on it, and is no farther than q0 itself.
    let step = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let mut seen = std::collections::BTreeSet::new();
    for name in ["paper", "iiwa14"] {
        let chain = chain(name);
        let solver = Solver::new(&chain);
        let an = Analytic::new(&chain).unwrap();
        let mut rng = SplitMix(0x91AC);
        for _ in 0..20 {
            let q0 = random_q(&mut rng, &chain, 0.8);
            let target = chain.fk(&q0);
            let tf = usable_target(&target).unwrap();
            let (b0, psi0) = an.describe(&tf, &q0).unwrap();
            assert_eq!(solver.branch_label(&q0), Some(b0));
            assert_eq!(solver.placement(&target, &q0, &q0), Placement::SameArc, "{name} {q0:?}");
            let arc0 = an.arc_holding(&tf, b0, psi0).map(|a| a.0);
            for branch in 0..8u8 {
                for (lo, hi) in an.feasible_arcs(&tf, branch) {
                    let Some(q) = an.solve_at(&tf, branch, 0.5 * (lo + hi)) else { continue };
                    if !chain.within_limits(&q, 0.0) {
                        continue;
                    }
                    let expected = if branch != b0 {
                        Placement::OtherBranch
                    } else if arc0 == Some((lo, hi)) {
                        Placement::SameArc
                    } else {
                        Placement::OtherArc
                    };
                    assert_eq!(solver.placement(&target, &q, &q0), expected, "{name} branch {branch} arc {lo}..{hi}");
                    seen.insert(expected);
                    let near = solver.nearest_on_component(&target, &q, &q0).expect("q0's component holds q0");
                    assert!(chain.within_limits(&near, 0.0), "{name}: {near:?}");
                    let reached = chain.fk(&near);
                    assert!((reached.translation.vector - target.translation.vector).norm() < 1e-9);
                    assert!(reached.rotation.angle_to(&target.rotation) < 1e-9);
                    assert_eq!(solver.placement(&target, &near, &q0), Placement::SameArc, "{name}: {near:?}");
                    assert!(step(&near, &q) <= step(&q0, &q) + 1e-6, "{name}: farther than q0 itself");
                }
            }
        }
    }
    assert!(seen.contains(&Placement::OtherBranch) && seen.contains(&Placement::SameArc), "{seen:?}");
    // The Panda: the same configuration is on its own component; a numeric chain has no placement.
    let panda = chain("panda");
    let solver = Solver::new(&panda);
    let q0 = random_q(&mut SplitMix(5), &panda, 0.8);
    assert_eq!(solver.placement(&panda.fk(&q0), &q0, &q0), Placement::SameArc);
    assert!(solver.nearest_on_component(&panda.fk(&q0), &q0, &q0).is_none());
    let numeric = Solver::numeric_only(&panda);
    assert_eq!(numeric.placement(&panda.fk(&q0), &q0, &q0), Placement::Unknown);
    assert_eq!(numeric.branch_label(&q0), None);
}

#[test]
fn the_boundary_sine_is_zero_at_a_singularity_and_positive_away_from_one() {
    // The stretched, upright arm (every joint 0) is at the shoulder, elbow and wrist singularities of the S-R-S
    // presets; a random in-limit configuration is almost surely away from every one.
    for name in ["paper", "iiwa14"] {
        let chain = chain(name);
        let solver = Solver::new(&chain);
        let s0 = solver.boundary_sin(&[0.0; 7]).unwrap();
        assert!(s0 < 1e-9, "{name}: {s0}");
        let q = random_q(&mut SplitMix(11), &chain, 0.8);
        let s = solver.boundary_sin(&q).unwrap();
        assert!(s > 1e-3 && s <= 1.0, "{name}: {s} at {q:?}");
    }
    assert_eq!(Solver::numeric_only(&chain("paper")).boundary_sin(&[0.0; 7]), None);
}

/// The rate (rad per solve) the control loop's redundancy resolution was measured with on.
const LOOP_ON_RATE_RAD: f64 = 0.02;

/// The control loop's redundancy settings turned on (`pipeline::loop_ik_config` with a 10 ms tracker period, the
/// reference posture `reference`, rad, at the loop's weight), for a bare chain.
fn loop_solver(chain: &Chain, reference: &[f64]) -> Solver {
    let config = crate::pipeline::loop_ik_config(0.01, LOOP_ON_RATE_RAD);
    let mut solver = Solver::with_config(chain, config);
    solver.set_objective(RedundancyObjective {
        reference: Some(std::sync::Arc::from(reference)),
        reference_weight: crate::pipeline::LOOP_REFERENCE_WEIGHT,
        ..RedundancyObjective::default()
    });
    solver
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 12,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x100F),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn the_loops_self_motion_keeps_the_tool_stays_within_its_budget_and_stops(
        preset in 0usize..3, seed in any::<u64>(),
    ) {
        // A still target from a seed on its self-motion, the reference posture a little away along it: every solve
        // keeps the tool within the loop's tolerance (10 µm, 0.1 mrad); the joints' motion, sampled every solve
        // period T, keeps the self-motion's budget (second differences / T² within the acceleration share
        // s·a_max, third differences / T³ within the jerk share s·j_max, up to 5 % for the joints' curvature
        // along the arm angle); the profile lands: after 2 s no joint moves at all.
        let chain = chain(PRESETS[preset]);
        let mut rng = SplitMix(seed);
        let q0 = random_q(&mut rng, &chain, 0.8);
        let reference: Vec<f64> = q0.iter().map(|v| v + 0.02 * (rng.next_f64() - 0.5)).collect();
        let mut solver = loop_solver(&chain, &reference);
        let target = chain.fk(&q0);
        let limits = chain.limits();
        let cfg = *solver.config();
        let (t, s) = (cfg.solve_period_s, cfg.self_motion_limit_share);
        // The joint positions of the last four solves, newest last (the seed repeated: at rest before).
        let mut hist = vec![q0.clone(); 4];
        let mut moved = 0.0f64;
        let mut last_moves = 0.0f64;
        for k in 0..300 {
            let q = hist[3].clone();
            let sol = solver.solve(&target, Seed::Joints(&q));
            prop_assert_eq!(sol.status, IkStatus::Converged);
            prop_assert!(chain.within_limits(&sol.q, 0.0));
            prop_assert!(sol.pos_residual_m <= cfg.accept_pos_m && sol.rot_residual_rad <= cfg.accept_rot_rad);
            hist.remove(0);
            hist.push(sol.q.clone());
            for (i, l) in limits.iter().enumerate() {
                let p: Vec<f64> = hist.iter().map(|q| q[i]).collect();
                let acc = (p[3] - 2.0 * p[2] + p[1]) / (t * t);
                let jerk = (p[3] - 3.0 * p[2] + 3.0 * p[1] - p[0]) / (t * t * t);
                prop_assert!(acc.abs() <= 1.05 * s * l.max_acc + 1e-3, "joint {} acceleration {} rad/s² at solve {}", i, acc, k);
                prop_assert!(jerk.abs() <= 1.05 * s * l.max_jerk + 1e-1, "joint {} jerk {} rad/s³ at solve {}", i, jerk, k);
            }
            moved = moved.max(step(&sol.q, &q0));
            if k >= 200 {
                last_moves = last_moves.max(step(&sol.q, &q));
            }
        }
        prop_assert!(last_moves == 0.0, "still moving {:e} rad per solve after 2 s", last_moves);
        // The test must be able to fail: the self-motion moved the arm towards the reference posture.
        prop_assert!(moved > 1e-4, "the arm moved only {:e} rad", moved);
    }
}

#[test]
fn the_loops_solver_takes_the_calibrations_reference_posture_and_the_tracker_period() {
    use crate::{hand::HandModel, pipeline::PipelineConfig};
    // A fitted calibration's reference configuration is the loop objective's reference posture, at the loop's
    // weight; the tracker period is the solve period; without a reference configuration there is no reference.
    for preset in PRESETS {
        let mut config = PipelineConfig::new(Robot::preset(preset).unwrap(), HandModel::human(0.19).unwrap());
        config.input_period_s = 0.02;
        let reference: Vec<crate::frame::TrackerPose> = (0..11)
            .map(|k| crate::frame::TrackerPose {
                seq: k,
                t: k as f64 * 0.01,
                position: [0.4, 0.1, -0.3],
                orientation: crate::pipeline::calibration::NOMINAL_HAND_ORIENTATION,
            })
            .collect();
        config.fit_calibration(&reference).unwrap();
        let q_ref = config.calibration.as_ref().unwrap().reference_q.clone().unwrap();
        let solver = crate::pipeline::tracking_solver(&config);
        assert_eq!(solver.objective().reference.as_deref(), Some(&q_ref[..]), "{preset}");
        assert_eq!(solver.objective().reference_weight, crate::pipeline::LOOP_REFERENCE_WEIGHT);
        assert_eq!(solver.config().solve_period_s, 0.02);
        assert_eq!(solver.config().redundancy_rate_rad, crate::pipeline::loop_redundancy_rate(&config.robot));
        config.calibration.as_mut().unwrap().reference_q = None;
        assert!(crate::pipeline::tracking_solver(&config).objective().reference.is_none(), "{preset}");
    }
}

/// Rows of an elbow-crossing path (10 ms apart; the crossing halfway).
const CROSSING_ROWS: usize = 60;

/// An iiwa14 path through the elbow singularity: joint 4 passes 0 halfway at a steady `speed` (rad/s, signed),
/// the other joints move slowly (0.2 rad/s at most) inside their limits, the shoulder's and the wrist's middle
/// joints at least 0.5 rad from their singular 0.
fn elbow_crossing_path(rng: &mut SplitMix, chain: &Chain, speed: f64) -> Vec<Vec<f64>> {
    // The crossing between two rows, never on one (where both sides are the same answer).
    let t_mid = (0.5 * CROSSING_ROWS as f64 + 0.2 + 0.6 * rng.next_f64()) * 0.01;
    let joints: Vec<(f64, f64, f64)> = (0..7)
        .map(|i| {
            let l = chain.joint_limits(i);
            let centre = match i {
                1 | 5 => (0.6 + 0.5 * rng.next_f64()) * if rng.next_f64() < 0.5 { -1.0 } else { 1.0 },
                _ => l.mid() + (rng.next_f64() - 0.5) * 0.5 * (l.max - l.min),
            };
            (centre, (rng.next_f64() - 0.5) * 0.4, rng.next_f64() * std::f64::consts::TAU)
        })
        .collect();
    (0..CROSSING_ROWS)
        .map(|k| {
            let t = k as f64 * 0.01;
            (0..7)
                .map(|i| {
                    if i == 3 {
                        return speed * (t - t_mid);
                    }
                    let (c, v, ph) = joints[i];
                    // A slow wave: velocity at most |v| ≤ 0.2 rad/s, 0.1 rad of travel.
                    c + 0.1 * (ph + v * t * 10.0).sin()
                })
                .collect()
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 32,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0xC7055),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn a_crossing_of_the_elbow_singularity_stays_continuous_on_target_and_keeps_the_elbows_velocity(
        seed in any::<u64>(), speed in 0.3f64..2.0, negative in any::<bool>(),
    ) {
        // The elbow angle is a function of the target alone (the shoulder-wrist distance), so at the crossing the
        // solver is at the singularity too: the continuation nearest the previous answer turns joint 4 back (a
        // bounce, a reversal of its velocity in one period); the one nearest the prediction goes through with the
        // path. Started on the path's own configuration, joint 4 must equal the path's at every row.
        let chain = chain("iiwa14");
        let speed = if negative { -speed } else { speed };
        let path = elbow_crossing_path(&mut SplitMix(seed), &chain, speed);
        let mut solver = Solver::new(&chain);
        let mut prev = path[0].clone();
        for (k, q) in path.iter().enumerate() {
            let target = chain.fk(q);
            let sol = solver.solve(&target, if k == 0 { Seed::Joints(q) } else { Seed::Previous });
            check_solution(&chain, &target, &sol, 1e-8);
            prop_assert!(step(&sol.q, &prev) <= DEFAULT_TRACK_MAX_JUMP_RAD, "row {}: a jump", k);
            prop_assert!(
                (sol.q[3] - q[3]).abs() < 1e-6,
                "row {}: joint 4 at {} where the path is at {} (it bounced)", k, sol.q[3], q[3]
            );
            if k > 0 {
                prop_assert!((sol.q[3] - prev[3]) * speed > 0.0, "row {}: joint 4's velocity turned", k);
            }
            prev = sol.q;
        }
    }
}
