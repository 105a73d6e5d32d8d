//! End-to-end tests of the copy-control pipeline, and the check of our trajectory generator against the official
//! Ruckig (C++, through the `ruckig` crate).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use teleglove_core::limits::JointLimits;
use teleglove_core::pipeline::{Synchronisation, TrajectoryGenerator};

/// Our generator (rsruckig, pure Rust) and the official Ruckig produce the same time-synchronised trajectory for
/// random state-to-state motions of 7 joints away from the position limits: every sampled position, velocity and
/// acceleration agrees within 1e-9.
#[test]
fn trajectory_matches_official_ruckig() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let dt = 1e-3;
    let n = 7;
    let mut worst = [0.0f64; 3];
    for _case in 0..40 {
        let limits: Vec<JointLimits> = (0..n)
            .map(|_| JointLimits {
                min: -10.0,
                max: 10.0,
                max_vel: rng.random_range(0.5..3.0),
                max_acc: rng.random_range(2.0..20.0),
                max_jerk: rng.random_range(20.0..500.0),
            })
            .collect();
        let start: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let target: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();

        let mut ours = TrajectoryGenerator::new(dt, limits.clone(), Synchronisation::Time, &start).unwrap();
        ours.set_target(&target);

        let mut otg = ruckig::Ruckig::new_direct(n, dt);
        let mut input = ruckig::InputParameter::new(n);
        let mut output = ruckig::OutputParameter::new_direct(n);
        input.current_position = start.clone();
        input.current_velocity = vec![0.0; n];
        input.current_acceleration = vec![0.0; n];
        input.target_position = target.clone();
        input.target_velocity = vec![0.0; n];
        input.target_acceleration = vec![0.0; n];
        input.max_velocity = limits.iter().map(|l| l.max_vel).collect();
        input.max_acceleration = limits.iter().map(|l| l.max_acc).collect();
        input.max_jerk = limits.iter().map(|l| l.max_jerk).collect();

        let mut steps = 0;
        loop {
            let res = otg.update(&mut input, &mut output);
            assert!(matches!(res, ruckig::Result::Working | ruckig::Result::Finished), "{res:?}");
            let s = ours.step();
            for j in 0..n {
                worst[0] = worst[0].max((s.pos[j] - output.new_position[j]).abs());
                worst[1] = worst[1].max((s.vel[j] - output.new_velocity[j]).abs());
                worst[2] = worst[2].max((s.acc[j] - output.new_acceleration[j]).abs());
            }
            output.pass_to_input(&mut input);
            steps += 1;
            if res == ruckig::Result::Finished {
                break;
            }
            assert!(steps < 100_000);
        }
        assert!(ours.plan_kind().is_none(), "ours should have arrived when Ruckig did (after {steps} steps)");
    }
    assert!(worst.iter().all(|w| *w < 1e-9), "largest difference in pos, vel, acc: {worst:?}");
}

use teleglove_core::frame::{GloveData, GloveFrame, N_FINGERS, TrackerPose};
use teleglove_core::geometry::pose_from_parts;
use teleglove_core::hand::HandModel;
use teleglove_core::pipeline::invariants::{InvariantChecker, Tolerance};
use teleglove_core::pipeline::{JointFilter, Pipeline, PipelineConfig, fit_bend_calibration};
use teleglove_core::robot::Robot;
use teleglove_glove_emulator::{Emulator, EmulatorConfig, GloveKind, Sample, Scenario, TrackerNoise};

/// What one scenario run measured.
#[derive(Debug)]
pub struct Tracking {
    /// RMS distance between the robot's tool and the scaled operator target at the same instant, m.
    pub rms_m: f64,
    /// The time shift that minimises that RMS (the lag), s.
    pub lag_s: f64,
    /// RMS distance after removing the lag, m.
    pub rms_lag_removed_m: f64,
    /// Share of accepted poses whose target was reachable (IK converged).
    pub reachable: f64,
    /// Largest finger-joint difference to the paper's method applied to the glove's φ (the truth's for the
    /// joint-angle frames, the bend calibration's for bend frames) where the finger limits allow it, rad.
    pub finger_err_rad: f64,
    /// Largest finger-joint difference to the paper's method applied to the true φ, rad (the glove's own error
    /// for bend frames; equal to `finger_err_rad` for the joint-angle frames).
    pub finger_truth_err_rad: f64,
    /// Glove frames rejected.
    pub glove_rejected: u64,
    /// Share of rows (after the first second) in which an arm joint ran at 99 % or more of its velocity or
    /// acceleration limit.
    pub vel_saturated: f64,
    /// Rows checked against the safety invariants.
    pub rows: u64,
    /// What the noise-free target path asks of the arm (exact IK of every target, see [`path_demand`]).
    pub demand: PathDemand,
    /// Runs of consecutive poses whose IK held the closest reachable configuration (not reconfiguring).
    pub holds: Episodes,
    /// Runs of consecutive poses whose IK reconfigured the arm to another branch.
    pub reconfigurations: Episodes,
}

/// Runs of consecutive tracker poses of one kind.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Episodes {
    /// How many runs.
    pub count: u64,
    /// Poses in all runs.
    pub poses: u64,
    /// The longest run, from its first pose to the first pose after it, s.
    pub longest_s: f64,
    /// When the current run started, s.
    open_since: Option<f64>,
}

impl Episodes {
    /// Counts one pose at time `t` (s), in a run of this kind or not.
    fn pose(&mut self, t: f64, in_run: bool) {
        match (in_run, self.open_since) {
            (true, None) => {
                self.open_since = Some(t);
                self.count += 1;
                self.poses += 1;
            }
            (true, Some(_)) => self.poses += 1,
            (false, Some(t0)) => {
                self.longest_s = self.longest_s.max(t - t0);
                self.open_since = None;
            }
            (false, None) => {}
        }
    }

    /// Closes a run still open at the end (`t`, s).
    fn close(&mut self, t: f64) {
        self.pose(t, false);
    }
}

/// What a target path asks of the arm: the exact IK of every noise-free target (the calibrated true hand pose of
/// each sample, 100 Hz), solved continuously from the pipeline's initial configuration with the pipeline's own
/// tracking IK, and the joint motion that path needs (central differences of the solutions).
#[derive(Debug, Clone, Copy, Default)]
pub struct PathDemand {
    /// Share of the targets the IK reached (converged).
    pub converged: f64,
    /// The largest |velocity| over all arm joints and samples, as a share of that joint's limit.
    pub vel: f64,
    /// The largest |acceleration|, as a share of the limit.
    pub acc: f64,
    /// The largest |jerk|, as a share of the limit.
    pub jerk: f64,
}

impl PathDemand {
    /// Whether the limits allow the path: every target reached, and the path's velocity, acceleration and jerk
    /// within `share` of every arm joint's limits (the rest is the trajectory's room to correct errors).
    pub fn allowed(&self, share: f64) -> bool {
        self.converged == 1.0 && self.vel <= share && self.acc <= share && self.jerk <= share
    }
}

/// The exact IK of the target path (see [`PathDemand`]); `q0` is where the arm starts (rad).
pub fn path_demand(p: &Pipeline, samples: &[Sample], q0: &[f64]) -> PathDemand {
    let arm = &p.config().robot.arm;
    let limits = arm.limits();
    // The control loop's own solver (its period, reference posture and clearance term).
    let mut solver = teleglove_core::pipeline::tracking_solver(p.config());
    let mut q = q0.to_vec();
    let mut path: Vec<(f64, Vec<f64>)> = Vec::with_capacity(samples.len());
    let mut n_converged = 0usize;
    for s in samples {
        let pose = pose_from_parts(s.truth.hand_position, s.truth.hand_orientation).unwrap();
        let target = p.calibration().map(&pose);
        let sol = solver.solve(&target, teleglove_core::ik::Seed::Joints(&q));
        n_converged += usize::from(sol.status == teleglove_core::ik::IkStatus::Converged);
        q = sol.q;
        path.push((s.truth.t, q.clone()));
    }
    let mut d = PathDemand { converged: n_converged as f64 / samples.len().max(1) as f64, ..PathDemand::default() };
    for k in 2..path.len().saturating_sub(2) {
        let h = path[k + 1].0 - path[k].0;
        for (j, l) in limits.iter().enumerate() {
            let x = |i: usize| path[i].1[j];
            let vel = (x(k + 1) - x(k - 1)) / (2.0 * h);
            let acc = (x(k + 1) - 2.0 * x(k) + x(k - 1)) / (h * h);
            let jerk = (x(k + 2) - 2.0 * x(k + 1) + 2.0 * x(k - 1) - x(k - 2)) / (2.0 * h * h * h);
            d.vel = d.vel.max(vel.abs() / l.max_vel);
            d.acc = d.acc.max(acc.abs() / l.max_acc);
            d.jerk = d.jerk.max(jerk.abs() / l.max_jerk);
        }
    }
    d
}

/// Runs `scenario` through the emulator and the pipeline on `robot`, checks every row against the safety
/// invariants, and measures the tracking. With `GloveKind::Inertial` the glove data are the ground-truth joint
/// angles (so that the measurement isolates the pipeline from the sensor fusion); with `GloveKind::Bend` they are
/// the emulated bend glove's frames, calibrated by `fit_bend_calibration` on the same glove's calibration
/// recording (the emulator's `calibration` scenario with the true joint angles as the goniometer).
pub fn run_scenario(scenario: Scenario, robot: &str, seconds: f64, glove: GloveKind) -> Tracking {
    run_scenario_with(scenario, robot, seconds, glove, JointFilter::default(), TrackerNoise::default())
}

/// [`run_scenario`] with the given joint filter.
pub fn run_scenario_with(
    scenario: Scenario,
    robot: &str,
    seconds: f64,
    glove: GloveKind,
    filter: JointFilter,
    tracker_noise: TrackerNoise,
) -> Tracking {
    let config = EmulatorConfig { seconds, tracker_noise, ..EmulatorConfig::new(scenario, glove, 1) };
    let hand = HandModel::human(teleglove_glove_emulator::DEFAULT_HAND_LENGTH_M).unwrap();
    let bend = (glove == GloveKind::Bend).then(|| {
        let recording: Vec<_> =
            Emulator::calibration(&config).unwrap().map(|s| (s.frame.clone(), s.truth.joints)).collect();
        fit_bend_calibration(&hand, &recording).unwrap()
    });
    let samples: Vec<Sample> = Emulator::new(config).unwrap().collect();
    let mut cfg = PipelineConfig::calibrated(Robot::preset(robot).unwrap(), hand, None, bend.clone());
    cfg.start_time_s = samples[0].pose.t;
    // Long enough for the fingers to settle on the last frame after the recording ends (checked below).
    cfg.stale_timeout_s = 1.0;
    cfg.joint_filter = filter;
    // The calibration step, as `teleglove plan` does it: the operator's first 0.1 s is the reference pose, and
    // the arm starts at the calibration's reference configuration.
    let reference: Vec<TrackerPose> = samples.iter().take(10).map(|s| s.pose).collect();
    cfg.fit_calibration(&reference).unwrap();
    let p0 = Pipeline::new(cfg.clone()).unwrap();
    let q0 = p0.row().pos[..p0.n_arm_joints()].to_vec();
    let demand = path_demand(&p0, &samples, &q0);
    let mut p = Pipeline::new(cfg).unwrap();

    let mut checker = InvariantChecker::new(p.joint_limits(), p.control_period_s(), Tolerance::default());
    let row = p.row();
    checker.check(row.t, &row.pos, &row.vel, &row.acc).unwrap();
    let n_arm = p.n_arm_joints();
    let robot_model = p.config().robot.clone();
    let finger_limits = robot_model.hand.limits;
    let retargeter = teleglove_core::finger::Retargeter::new(&robot_model.hand.model).unwrap();
    // Targets from the noise-free truth, at the sample times.
    let truth_targets: Vec<(f64, nalgebra::Vector3<f64>)> = samples
        .iter()
        .map(|s| {
            let pose = pose_from_parts(s.truth.hand_position, s.truth.hand_orientation).unwrap();
            (s.truth.t, p.calibration().map(&pose).translation.vector)
        })
        .collect();
    let mut tool_track: Vec<(f64, nalgebra::Vector3<f64>)> = Vec::new();
    let (mut n_reachable, mut n_poses) = (0u64, 0u64);
    let (mut finger_err, mut finger_truth_err, mut glove_rejected) = (0.0f64, 0.0f64, 0u64);
    let (mut n_late_rows, mut n_saturated) = (0u64, 0u64);
    let (mut holds, mut reconfigurations) = (Episodes::default(), Episodes::default());
    let mut next = 0;
    let t_end = samples.last().unwrap().pose.t;
    while p.time_s() < t_end {
        let now = p.time_s() + p.control_period_s();
        while next < samples.len() && samples[next].pose.t <= now + 1e-9 {
            let s = &samples[next];
            let frame = match glove {
                GloveKind::Bend => s.frame.clone(),
                _ => GloveFrame { seq: s.frame.seq, t: s.frame.t, data: GloveData::Joints { angles: s.truth.joints } },
            };
            if p.push_glove(&frame).is_err() {
                glove_rejected += 1;
            }
            let before = p.stats();
            p.push_pose(&s.pose).unwrap();
            let after = p.stats();
            let reconfiguring = after.n_reconfiguring > before.n_reconfiguring;
            holds.pose(s.pose.t, after.n_unreachable > before.n_unreachable && !reconfiguring);
            reconfigurations.pose(s.pose.t, reconfiguring);
            n_poses += 1;
            n_reachable += u64::from(p.ik_residual()[0] < 1e-4);
            next += 1;
        }
        let row = p.step();
        checker.check(row.t, &row.pos, &row.vel, &row.acc).unwrap_or_else(|v| panic!("{scenario:?} on {robot}: {v}"));
        let tool = robot_model.arm.fk(&row.pos[..n_arm]).translation.vector;
        if row.t > samples[0].pose.t + 1.0 {
            n_late_rows += 1;
            let limits = robot_model.arm.limits();
            let at_limit = row.vel[..n_arm].iter().zip(&row.acc[..n_arm]).zip(&limits);
            n_saturated += u64::from(
                at_limit.clone().any(|((v, a), l)| v.abs() >= 0.99 * l.max_vel || a.abs() >= 0.99 * l.max_acc),
            );
        }
        tool_track.push((row.t, tool));
    }
    holds.close(p.time_s());
    reconfigurations.close(p.time_s());
    // Finger check: 0.5 s after the last frame the fingers rest on its equal angles (the paper's method).
    for _ in 0..500 {
        let row = p.step();
        checker.check(row.t, &row.pos, &row.vel, &row.acc).unwrap_or_else(|v| panic!("{scenario:?} on {robot}: {v}"));
    }
    let last = samples.last().unwrap();
    let glove_phi = match (&last.frame.data, &bend) {
        (GloveData::Bend { readings }, Some(bend)) => {
            std::array::from_fn::<_, N_FINGERS, _>(|f| bend.phi[f].eval(readings[f]).unwrap())
        }
        _ => last.truth.phi,
    };
    for (phi, err) in [(glove_phi, &mut finger_err), (last.truth.phi, &mut finger_truth_err)] {
        let angles = retargeter.retarget(phi).unwrap();
        for (f, a) in angles.iter().enumerate() {
            let want = a.theta.clamp(finger_limits.min, finger_limits.max);
            for j in 0..3 {
                *err = err.max((p.row().pos[n_arm + 3 * f + j] - want).abs());
            }
        }
    }

    // Target at time t: linear interpolation of the truth targets.
    let target_at = |t: f64| -> Option<nalgebra::Vector3<f64>> {
        let k = truth_targets.partition_point(|(tk, _)| *tk <= t);
        if k == 0 || k >= truth_targets.len() {
            return None;
        }
        let (t0, p0) = truth_targets[k - 1];
        let (t1, p1) = truth_targets[k];
        let u = (t - t0) / (t1 - t0);
        Some(p0 + (p1 - p0) * u)
    };
    // Skip the first second (the robot settles from home onto the operator).
    let t_skip = samples[0].pose.t + 1.0;
    let rms_at = |lag: f64| -> f64 {
        let (mut sum, mut n) = (0.0, 0usize);
        for (t, tool) in tool_track.iter().filter(|(t, _)| *t > t_skip) {
            if let Some(target) = target_at(t - lag) {
                sum += (tool - target).norm_squared();
                n += 1;
            }
        }
        (sum / n.max(1) as f64).sqrt()
    };
    let rms_m = rms_at(0.0);
    let (lag_s, rms_lag_removed_m) = (0..=100)
        .map(|ms| (ms as f64 * 1e-3, rms_at(ms as f64 * 1e-3)))
        .fold((0.0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    Tracking {
        rms_m,
        lag_s,
        rms_lag_removed_m,
        reachable: n_reachable as f64 / n_poses.max(1) as f64,
        finger_err_rad: finger_err,
        finger_truth_err_rad: finger_truth_err,
        glove_rejected,
        vel_saturated: n_saturated as f64 / n_late_rows.max(1) as f64,
        rows: checker.n_rows(),
        demand,
        holds,
        reconfigurations,
    }
}

/// The share of every arm joint's velocity, acceleration and jerk limit a noise-free target path may need for the
/// limits to allow tracking it (the rest is the trajectory's room to correct errors): see [`PathDemand::allowed`].
pub const PATH_SHARE: f64 = 0.9;

/// The runs whose target path the limits allow (by [`PathDemand::allowed`] with [`PATH_SHARE`]), pinned: the test
/// fails if a run drops out of this list, or joins it unlisted.
pub const QUALIFYING: &[(&str, &str)] = &[
    ("paper", "open-close"),
    ("paper", "pinch"),
    ("iiwa14", "open-close"),
    ("iiwa14", "pinch"),
    ("iiwa14", "point"),
    // iiwa14/random dropped out when the collision guard became the default: the calibration's reference
    // configuration now keeps 45 mm from the table where it can (`calibration::REFERENCE_ROOM_M`), and the random
    // path from that posture needs 1.6 times the acceleration share (7.9 the jerk share) the limits allow.
    ("panda", "open-close"),
    ("panda", "pinch"),
    ("panda", "point"),
    ("panda", "random"),
];

/// The six scenarios, in table order.
pub const SCENARIOS: [Scenario; 6] =
    [Scenario::OpenClose, Scenario::Pinch, Scenario::Point, Scenario::Wave, Scenario::ReachGrasp, Scenario::Random];

/// One table row of a scenario run (the columns of BENCHMARKS.md's tracking table).
pub fn table_row(robot: &str, scenario: Scenario, m: &Tracking) -> String {
    let d = m.demand;
    format!(
        "| {robot} | {} | {:.2} | {:.0} | {:.2} | {:.1} | {} / {:.0} | {} / {:.0} | {:.1} | {:.1e} | {:.1} | {:.2} / {:.2} / {:.2} | {} |\n",
        scenario.name(),
        m.rms_m * 1e3,
        m.lag_s * 1e3,
        m.rms_lag_removed_m * 1e3,
        m.reachable * 100.0,
        m.holds.count,
        m.holds.longest_s * 1e3,
        m.reconfigurations.count,
        m.reconfigurations.longest_s * 1e3,
        m.vel_saturated * 100.0,
        m.finger_err_rad,
        d.converged * 100.0,
        d.vel,
        d.acc,
        d.jerk,
        if d.allowed(PATH_SHARE) { "yes" } else { "no" },
    )
}

/// The header of [`table_row`]'s table.
pub const TABLE_HEADER: &str = "| robot | scenario | RMS mm | lag ms | RMS lag removed mm | reachable % | IK holds / longest ms | reconfigurations / longest ms | joint at velocity or acceleration limit % | finger error rad | target path: IK converged % | target path: velocity / acceleration / jerk, share of the limit | limits allow |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";

/// Every scenario on every preset: the safety invariants hold on every row (checked inside `run_scenario`), the
/// fingers rest on the paper's equal angles, and where the limits allow the noise-free target path (every target
/// reached by the exact IK, and that path within [`PATH_SHARE`] of every arm joint's velocity, acceleration and
/// jerk limits) the tool follows the scaled operator target within 5 mm RMS and 20 ms of lag. Those runs are
/// pinned in [`QUALIFYING`]. The table is printed (`-- --nocapture`) and copied into BENCHMARKS.md.
#[test]
fn scenarios_track_the_operator_safely() {
    let mut report = String::new();
    let mut runs = Vec::new();
    for robot in ["paper", "iiwa14", "panda"] {
        for scenario in SCENARIOS {
            let m = run_scenario(scenario, robot, 6.0, GloveKind::Inertial);
            report.push_str(&table_row(robot, scenario, &m));
            runs.push((robot, scenario, m));
        }
    }
    println!("{TABLE_HEADER}{report}");
    for (robot, scenario, m) in &runs {
        assert!(m.rows > 6000, "{robot} {scenario:?}: only {} rows checked", m.rows);
        assert!(
            m.finger_err_rad < 1e-9,
            "{robot} {scenario:?}: fingers {} rad off the paper's method",
            m.finger_err_rad
        );
        let qualifies = m.demand.allowed(PATH_SHARE);
        let pinned = QUALIFYING.contains(&(*robot, scenario.name()));
        assert_eq!(qualifies, pinned, "{robot} {scenario:?}: limits allow {qualifies}, pinned {pinned}: {m:?}");
        if qualifies {
            assert!(m.rms_m < 5e-3, "{robot} {scenario:?}: {m:?}");
            assert!(m.lag_s <= 0.020, "{robot} {scenario:?}: {m:?}");
            // Every target of a qualifying path is reachable: the IK never holds the arm there for long.
            assert!(m.holds.longest_s <= 0.05, "{robot} {scenario:?}: an IK hold of {} s", m.holds.longest_s);
        }
    }
}

/// The bend glove through the pipeline on every scenario: no frame rejected (the bend calibration fitted on the
/// glove's calibration recording), the safety invariants on every row, and the fingers on the paper's equal
/// angles of the calibrated φ; the difference to the true φ's equal angles (the bend glove's own error) is
/// printed and bounded.
#[test]
fn bend_glove_scenarios_follow_the_paper_method() {
    let mut report = String::new();
    for scenario in
        [Scenario::OpenClose, Scenario::Pinch, Scenario::Point, Scenario::Wave, Scenario::ReachGrasp, Scenario::Random]
    {
        let m = run_scenario(scenario, "iiwa14", 3.0, GloveKind::Bend);
        report.push_str(&format!(
            "| iiwa14 | {} | bend | {:.1e} | {:.1} |\n",
            scenario.name(),
            m.finger_err_rad,
            m.finger_truth_err_rad.to_degrees()
        ));
        assert_eq!(m.glove_rejected, 0, "{scenario:?}");
        assert!(m.rows > 3000, "{scenario:?}: only {} rows checked", m.rows);
        // Settled on the equal angles within 1e-6 rad (another φ would be 1e-3 rad off or more).
        assert!(m.finger_err_rad < 1e-6, "{scenario:?}: {m:?}");
        assert!(m.finger_truth_err_rad < 10f64.to_radians(), "{scenario:?}: {m:?}");
    }
    println!(
        "| robot | scenario | glove | finger error to the paper method on the glove's φ (rad) | to the true φ's (°) |\n|---|---|---|---|---|\n{report}"
    );
}
