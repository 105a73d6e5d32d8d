//! The simulated robot: follows joint commands, publishes its joint state, and rejects every command that fails its
//! own checks, holding the last valid target (it never follows what it flags).
//!
//! The robot keeps its own copy of its limits and, when given, of its collision model (it does not trust the
//! bridge): a command closer than the margin is rejected. A command breaks the limits when it has
//! the wrong number of joints, a non-finite value, a position outside `[min, max]`, a velocity above `max_vel`,
//! or a position step from the previous command that needs more than `max_vel` (all with a small tolerance for
//! rounding). The simulated joints move towards the newest command no faster than `max_vel`; the robot starts
//! where its first command puts it (it has no other idea of its posture), so joining late is not a violation.
//!
//! Second sources: the bridge names its command publisher in every sample's source info (zenoh's entity global
//! id: the session's zenoh id and the publisher's entity id). The robot takes the first command that names a
//! source as its commander's, and counts every command from any other publisher, or naming none, as
//! `second_source` (with the first offender's id); such a command is still checked and, if it fails the checks,
//! rejected as any other. This is a diagnostic, not a protection: any session may write any source info. The
//! real protection is the access control of the secure configurations (only the bridge may put on the command
//! key). A restarted bridge is a new publisher: its commands count as a second source's.

use std::{
    sync::{
        Arc, Mutex,
        atomic::{AtomicBool, Ordering},
    },
    thread::JoinHandle,
    time::{Duration, Instant},
};

use teleglove_core::{collision::CollisionModel, limits::JointLimits};
use zenoh::{
    Session, Wait,
    qos::{CongestionControl, Priority},
    session::EntityGlobalId,
};

use crate::{
    Error,
    keys::RobotArm,
    stats::{RateLimited, SeqCounts, SeqFate, SeqTracker},
    wire::{self, Body, Command, Kind, Message, RobotState},
};

/// Relative and absolute slack on every limit check (rounding in the trajectory generator).
pub const LIMIT_TOLERANCE: f64 = 1e-6;

/// The robot's settings.
#[derive(Debug, Clone)]
pub struct RobotConfig {
    pub arm: RobotArm,
    /// The robot's own joint limits, in command order.
    pub limits: Vec<JointLimits>,
    /// Simulation rate, Hz.
    pub sim_rate_hz: f64,
    /// Rate of the published joint state, Hz.
    pub state_rate_hz: f64,
    /// The robot's own copy of its collision model and the margin every command must keep, m (arm joints first
    /// in command order); `None`: limits only.
    pub collision: Option<(Arc<CollisionModel>, f64)>,
    /// Where the arm stands before the first command (rad, command order), publishing its state from the start;
    /// `None`: it starts where its first command puts it.
    pub start: Option<Vec<f64>>,
    /// Also publish the joint state as ROS 2 `sensor_msgs/msg/JointState` ([`crate::ros2::robot`]).
    pub ros2: Option<crate::ros2::robot::StateOptions>,
}

/// What the robot saw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RobotStats {
    /// Commands received (valid payloads).
    pub commands: u64,
    /// Commands that broke a limit (rejected).
    pub limit_violations: u64,
    /// Commands closer than the collision margin by the robot's own model (rejected).
    pub collision_violations: u64,
    /// The smallest collision distance of an accepted command, m (`None` without a model or a command).
    pub min_distance_m: Option<f64>,
    /// Commands rejected by the robot's own checks (limits, step, sequence number, collision margin), not followed.
    pub rejected: u64,
    /// The first rejection's reason.
    pub first_rejection: Option<String>,
    /// How the command sequence numbers arrived (duplicates, reordered, out of range, resynchronisations).
    pub sequence: SeqCounts,
    /// Payloads that failed verification.
    pub bad_messages: u64,
    /// Command sequence numbers missing (commands may be dropped under congestion by design; counted, not hidden).
    pub missing_commands: u64,
    /// The newest command.
    pub last_command: Option<Command>,
    /// Simulated positions, rad.
    pub positions: Vec<f64>,
    /// The monitor of the executed motion (the simulated joints, every simulation step): steps whose positions or
    /// velocities left the limits, or whose arm came closer than the collision margin by the robot's own model.
    pub executed_breaches: u64,
    /// The first breach of the executed motion, for the report.
    pub first_breach: Option<String>,
    /// The smallest collision distance of the executed motion, m (`None` without a model or a motion).
    pub executed_min_distance_m: Option<f64>,
    /// First violation seen, for the report.
    pub first_violation: Option<String>,
    /// The publisher the robot takes its commands from (`<zenoh id>/<entity id>`): the source of the first command
    /// that named one in its source info.
    pub commander: Option<String>,
    /// Commands from any other publisher, or naming none (see the module documentation).
    pub second_source: u64,
    /// The first such command's source (`<zenoh id>/<entity id>`, or `unnamed`).
    pub first_second_source: Option<String>,
}

#[derive(Debug, Default)]
struct Shared {
    stats: RobotStats,
    seq: SeqTracker,
    /// The glove frames whose first command arrived since the last published state (`glove_seq`, wall clock ns),
    /// for the bridge's last latency stage; and the newest `glove_seq` seen.
    glove_received: Vec<(u64, u64)>,
    last_glove_seq: Option<u64>,
    /// The commander's publisher (see [`RobotStats::commander`]).
    commander: Option<EntityGlobalId>,
}

/// Glove frames a state message reports at most (the newest are kept).
const MAX_GLOVE_REPORTS: usize = 64;

impl Shared {
    /// A command reflecting glove frame `glove_seq` arrived at `now_ns`: the first one for that frame is noted.
    fn note_arrival(&mut self, glove_seq: u64, now_ns: u64) {
        if self.last_glove_seq != Some(glove_seq) {
            self.last_glove_seq = Some(glove_seq);
            if self.glove_received.len() == MAX_GLOVE_REPORTS {
                self.glove_received.remove(0);
            }
            self.glove_received.push((glove_seq, now_ns));
        }
    }
}

impl Shared {
    /// Counts a command from `source` (the sample's source info, if any) apart unless it is the commander's; the
    /// first named source becomes the commander.
    fn note_source(&mut self, source: Option<EntityGlobalId>) {
        let describe = |id: &EntityGlobalId| format!("{}/{}", id.zid(), id.eid());
        match (source, self.commander) {
            (Some(id), None) => {
                self.commander = Some(id);
                self.stats.commander = Some(describe(&id));
            }
            (Some(id), Some(c)) if id == c => {}
            (other, _) => {
                self.stats.second_source += 1;
                self.stats
                    .first_second_source
                    .get_or_insert_with(|| other.map_or("unnamed".into(), |id| describe(&id)));
            }
        }
    }

    /// Takes `cmd` as the target if it passes the robot's own checks (its sequence number, its limits, and the
    /// step from the last accepted command); otherwise holds the last valid target, counts the rejection and
    /// says why. The robot does not trust the bridge: it never follows what it flags.
    fn accept(
        &mut self,
        limits: &[JointLimits],
        collision: Option<&(Arc<CollisionModel>, f64)>,
        cmd: Command,
    ) -> Result<(), String> {
        let previous = match self.seq.classify(cmd.seq) {
            SeqFate::InOrder { gap } => {
                self.stats.missing_commands += gap;
                self.stats.last_command.as_ref()
            }
            // A new stream: no step to check against.
            SeqFate::Resynchronised => None,
            fate => return Err(self.reject(format!("sequence number {} is {fate:?}", cmd.seq))),
        };
        if let Some(why) = check_command(limits, &cmd, previous) {
            self.stats.limit_violations += 1;
            self.stats.first_violation.get_or_insert_with(|| why.clone());
            return Err(self.reject(why));
        }
        if let Some((model, margin)) = collision {
            let arm = &cmd.positions[..model.dof().min(cmd.positions.len())];
            let d = model.distances(arm);
            if d.distance_m < *margin {
                self.stats.collision_violations += 1;
                let why = format!(
                    "{:.1} mm between {:?}, under the {:.1} mm margin",
                    d.distance_m * 1e3,
                    d.pair,
                    margin * 1e3
                );
                return Err(self.reject(why));
            }
            self.stats.min_distance_m = Some(self.stats.min_distance_m.map_or(d.distance_m, |m| m.min(d.distance_m)));
        }
        self.stats.last_command = Some(cmd);
        self.stats.sequence = SeqCounts::of(&self.seq);
        Ok(())
    }

    fn reject(&mut self, why: String) -> String {
        self.stats.sequence = SeqCounts::of(&self.seq);
        self.stats.rejected += 1;
        self.stats.first_rejection.get_or_insert_with(|| why.clone());
        why
    }
}

/// A running simulated robot.
#[derive(Debug)]
pub struct SimulatedRobot {
    stop: Arc<AtomicBool>,
    shared: Arc<Mutex<Shared>>,
    thread: Option<JoinHandle<()>>,
}

fn lock(shared: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    shared.lock().unwrap_or_else(|e| e.into_inner())
}

/// Why a command breaks the limits, if it does.
pub fn check_command(limits: &[JointLimits], cmd: &Command, previous: Option<&Command>) -> Option<String> {
    let n = limits.len();
    if cmd.positions.len() != n || cmd.velocities.len() != n {
        return Some(format!(
            "command has {} positions and {} velocities for {n} joints",
            cmd.positions.len(),
            cmd.velocities.len()
        ));
    }
    let slack = |v: f64| v.abs() * LIMIT_TOLERANCE + LIMIT_TOLERANCE;
    for (j, l) in limits.iter().enumerate() {
        let (q, v) = (cmd.positions[j], cmd.velocities[j]);
        if !q.is_finite() || !v.is_finite() {
            return Some(format!("joint {j}: non-finite command"));
        }
        if q < l.min - slack(l.min) || q > l.max + slack(l.max) {
            return Some(format!("joint {j}: position {q} rad outside [{}, {}]", l.min, l.max));
        }
        if v.abs() > l.max_vel + slack(l.max_vel) {
            return Some(format!("joint {j}: velocity {v} rad/s above {}", l.max_vel));
        }
        if let Some(prev) = previous
            && cmd.t > prev.t
            && prev.positions.len() == n
        {
            let implied = (q - prev.positions[j]).abs() / (cmd.t - prev.t);
            // The trajectory is sampled, so the mean speed between samples may not exceed the limit either.
            if implied > l.max_vel * (1.0 + 1e-3) + slack(l.max_vel) {
                return Some(format!("joint {j}: step of {implied} rad/s mean speed above {}", l.max_vel));
            }
        }
    }
    None
}

impl SimulatedRobot {
    /// Subscribes to the arm's commands and starts the simulation.
    pub fn start(session: &Session, cfg: RobotConfig) -> Result<SimulatedRobot, Error> {
        for l in &cfg.limits {
            l.validate()?;
        }
        let shared = Arc::new(Mutex::new(Shared::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let limits = cfg.limits.clone();
        let collision = cfg.collision.clone();
        let sub = {
            let shared = shared.clone();
            let mut log = RateLimited::new(Duration::from_secs(1));
            let key = cfg.arm.command();
            session
                .declare_subscriber(cfg.arm.command())
                .callback_mut(move |sample| {
                    let arrived_ns = wire::now_ns();
                    let payload = sample.payload().to_bytes();
                    let mut s = lock(&shared);
                    match wire::decode_kind(&payload, Kind::Command) {
                        Ok(Message { body: Body::Command(cmd), .. }) => {
                            s.stats.commands += 1;
                            s.note_source(sample.source_info().map(|i| *i.source_id()));
                            s.note_arrival(cmd.glove_seq, arrived_ns);
                            if let Err(why) = s.accept(&limits, collision.as_ref(), cmd) {
                                log.log(
                                    |held| tracing::error!(key = %key, held_back = held, "command rejected: {why}"),
                                );
                            }
                        }
                        Ok(_) => {}
                        Err(e) => {
                            s.stats.bad_messages += 1;
                            log.log(|held| tracing::warn!(key = %key, held_back = held, "dropped a bad message: {e}"));
                        }
                    }
                })
                .wait()?
        };
        // Joint state is feedback: newest wins, so Drop; above bulk data but below the commands.
        let publisher = session
            .declare_publisher(cfg.arm.state())
            .congestion_control(CongestionControl::Drop)
            .priority(Priority::InteractiveHigh)
            .express(true)
            .wait()?;
        let token = session.liveliness().declare_token(cfg.arm.alive()).wait()?;
        let mut ros2 = match &cfg.ros2 {
            Some(opts) => Some(
                crate::ros2::robot::StatePublisher::declare(session, opts)
                    .map_err(|source| Error::Ros2 { pair: cfg.arm.to_string(), source })?,
            ),
            None => None,
        };
        let thread = {
            let shared = shared.clone();
            let stop = stop.clone();
            std::thread::Builder::new()
                .name(format!("robot {}", cfg.arm))
                .spawn(move || {
                    let _keep = (sub, token);
                    simulate(&cfg, &shared, &stop, &publisher, ros2.as_mut());
                })
                .map_err(|source| Error::Start { what: "robot thread", source })?
        };
        Ok(SimulatedRobot { stop, shared, thread: Some(thread) })
    }

    /// What the robot saw so far.
    pub fn stats(&self) -> RobotStats {
        lock(&self.shared).stats.clone()
    }

    /// Stops the simulation and returns the final statistics.
    pub fn stop(mut self) -> RobotStats {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        self.stats()
    }
}

/// What the monitor found at one simulation step.
struct Monitored {
    /// The arm's collision distance, m (with a model).
    distance_m: Option<f64>,
    /// Why the step breaches the limits or the margin.
    why: Option<String>,
}

/// Checks one step of the executed motion (positions `p`, rad; velocities `vel`, rad/s) against the joint limits
/// and, with a model, the collision margin: an independent check of what the robot does, not of what it was told.
fn monitor(cfg: &RobotConfig, p: &[f64], vel: &[f64]) -> Monitored {
    let mut why = None;
    for (j, l) in cfg.limits.iter().enumerate() {
        let (q, v) = (p[j], vel[j]);
        if !(q.is_finite() && q >= l.min && q <= l.max && v.abs() <= l.max_vel * (1.0 + 1e-9)) {
            why.get_or_insert_with(|| format!("joint {j} executed at {q} rad, {v} rad/s, outside its limits"));
        }
    }
    let distance_m = cfg.collision.as_ref().map(|(model, margin)| {
        let d = model.distances(&p[..model.dof().min(p.len())]);
        if d.distance_m < *margin {
            why.get_or_insert_with(|| {
                format!(
                    "executed {:.1} mm between {:?}, under the {:.1} mm margin",
                    d.distance_m * 1e3,
                    d.pair,
                    margin * 1e3
                )
            });
        }
        d.distance_m
    });
    Monitored { distance_m, why }
}

fn simulate(
    cfg: &RobotConfig,
    shared: &Mutex<Shared>,
    stop: &AtomicBool,
    publisher: &zenoh::pubsub::Publisher<'_>,
    mut ros2: Option<&mut crate::ros2::robot::StatePublisher>,
) {
    let dt = 1.0 / cfg.sim_rate_hz.max(1.0);
    let state_every = ((cfg.sim_rate_hz / cfg.state_rate_hz.max(0.1)).round() as u64).max(1);
    let n = cfg.limits.len();
    let mut pos: Option<Vec<f64>> = cfg.start.clone().filter(|q| q.len() == n);
    let mut vel = vec![0.0; n];
    let start = Instant::now();
    let mut k: u64 = 0;
    let mut seq = 0;
    while !stop.load(Ordering::Relaxed) {
        k += 1;
        let due = start + Duration::from_secs_f64(dt * k as f64);
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
        let (target, commands, violations) = {
            let s = lock(shared);
            let target = s.stats.last_command.as_ref().filter(|c| c.positions.len() == n).map(|c| c.positions.clone());
            (target, s.stats.commands, s.stats.limit_violations)
        };
        // With a start posture the arm holds it until the first command.
        let Some(target) = target.or_else(|| pos.clone()) else { continue };
        let p = pos.get_or_insert_with(|| target.clone());
        for j in 0..n {
            let l = &cfg.limits[j];
            let max_step = l.max_vel * dt;
            let step = (target[j] - p[j]).clamp(-max_step, max_step);
            p[j] = l.clamp(p[j] + step);
            vel[j] = step / dt;
        }
        let breach = monitor(cfg, p, &vel);
        {
            let mut s = lock(shared);
            s.stats.positions.clone_from(p);
            if let Some(d) = breach.distance_m {
                s.stats.executed_min_distance_m = Some(s.stats.executed_min_distance_m.map_or(d, |m| m.min(d)));
            }
            if let Some(why) = breach.why {
                s.stats.executed_breaches += 1;
                s.stats.first_breach.get_or_insert(why);
            }
        }
        if k.is_multiple_of(state_every) {
            let glove_received = std::mem::take(&mut lock(shared).glove_received);
            let msg = Message {
                sent_ns: wire::now_ns(),
                body: Body::State(RobotState {
                    seq,
                    t: start.elapsed().as_secs_f64(),
                    positions: p.clone(),
                    velocities: vel.clone(),
                    commands,
                    limit_violations: violations,
                    glove_received,
                }),
            };
            seq += 1;
            if let Err(e) = publisher.put(wire::encode(&msg)).wait() {
                tracing::debug!("state put failed: {e}");
            }
            if let Some(r) = ros2.as_deref_mut()
                && let Err(e) = r.publish(i64::try_from(wire::now_ns()).unwrap_or(i64::MAX), p, &vel)
            {
                tracing::debug!("ROS 2 joint state put failed: {e}");
            }
        }
    }
}

/// The robot's own copy of the collision model its pipeline guards with (its preset's scene), and the margin, m.
pub fn command_collision(robot: &teleglove_core::robot::Robot) -> Option<(Arc<CollisionModel>, f64)> {
    command_collision_in(robot, None)
}

/// As [`command_collision`], with the obstacles of `scene` (robot base frame) instead of the preset's scene.
pub fn command_collision_in(
    robot: &teleglove_core::robot::Robot,
    scene: Option<&teleglove_core::collision::Scene>,
) -> Option<(Arc<CollisionModel>, f64)> {
    let safety = match scene {
        Some(scene) => teleglove_core::pipeline::SafetyConfig::new(scene.clone()),
        None => teleglove_core::pipeline::guard_of_preset(robot)?,
    };
    let model = robot.collision_model(&safety.scene).ok()?;
    Some((Arc::new(model), safety.safety_margin_m))
}

/// The limits of every joint a command for `robot` carries: the arm's joints, then the 15 finger flexion joints
/// (thumb CMC, MCP, IP, then MCP, PIP, DIP of each finger), which all share the hand's limits.
pub fn command_limits(robot: &teleglove_core::robot::Robot) -> Vec<JointLimits> {
    let mut limits = robot.arm.limits();
    limits.extend(std::iter::repeat_n(
        robot.hand.limits,
        teleglove_core::frame::N_FINGERS * teleglove_core::frame::N_PHALANGES,
    ));
    limits
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::ControlState;

    fn limits() -> Vec<JointLimits> {
        vec![JointLimits { min: -1.0, max: 1.0, max_vel: 2.0, max_acc: 10.0, max_jerk: 100.0 }; 2]
    }

    fn command(seq: u64, t: f64, q: [f64; 2]) -> Command {
        Command {
            seq,
            t,
            positions: q.to_vec(),
            velocities: vec![0.0; 2],
            accelerations: vec![0.0; 2],
            state: ControlState::Tracking,
            glove_seq: 0,
            glove_sent_ns: 0,
        }
    }

    /// The robot holds the last valid target through every command it flags, and a forged sequence number
    /// neither counts as a gap nor shifts the real stream.
    #[test]
    fn the_robot_never_follows_a_command_it_flags() {
        let mut s = Shared::default();
        let cases: [(Command, bool, &str); 8] = [
            (command(0, 0.000, [0.0, 0.0]), true, ""),
            (command(1, 0.001, [0.001, 0.0]), true, ""),
            (command(2, 0.002, [1.5, 0.0]), false, "outside"),
            (command(3, 0.003, [0.5, 0.0]), false, "mean speed"),
            (command(129_596_829_103_923_250, 0.004, [0.002, 0.0]), false, "OutOfRange"),
            (command(4, 0.004, [0.002, f64::NAN]), false, "non-finite"),
            (command(5, 0.005, [0.002, 0.0]), true, ""),
            (command(5, 0.006, [0.003, 0.0]), false, "Duplicate"),
        ];
        let mut held = None;
        for (i, (cmd, ok, why)) in cases.into_iter().enumerate() {
            let q = cmd.positions.clone();
            match s.accept(&limits(), None, cmd) {
                Ok(()) => {
                    assert!(ok, "case {i} accepted");
                    held = Some(q);
                }
                Err(e) => assert!(!ok && e.contains(why), "case {i}: {e}"),
            }
            assert_eq!(s.stats.last_command.as_ref().map(|c| c.positions.clone()), held, "case {i}");
        }
        assert_eq!((s.stats.rejected, s.stats.limit_violations, s.stats.missing_commands), (5, 3, 0));
        assert_eq!(s.stats.sequence, SeqCounts { duplicates: 1, out_of_range: 1, ..SeqCounts::default() });
        assert!(s.stats.first_rejection.as_deref().is_some_and(|w| w.contains("outside")));
    }

    /// Commands from a second session, on the command key, are counted apart; the real bridge's are not. The
    /// robot and a real bridge run on one peer session; an intruder's peer session connects to it over loopback
    /// and puts copies of the bridge's real commands: 20 naming no source and 20 naming its own publisher.
    #[test]
    fn commands_from_a_second_source_are_counted_apart() {
        let open = |listen: Vec<String>, connect: Vec<String>| {
            crate::SessionOptions {
                mode: Some("peer".into()),
                listen,
                connect,
                no_multicast_scouting: true,
                ..Default::default()
            }
            .open()
            .unwrap()
        };
        let home = open(vec!["tcp/127.0.0.1:0".into()], vec![]);
        let locators: Vec<String> = home.info().locators().wait().iter().map(|l| l.to_string()).collect();
        let pair: crate::keys::Pair = "eve/right=twin/arm".parse().unwrap();
        let model = teleglove_core::robot::Robot::preset("paper").unwrap();
        let robot = SimulatedRobot::start(
            &home,
            RobotConfig {
                arm: pair.robot.clone(),
                limits: command_limits(&model),
                sim_rate_hz: 1000.0,
                state_rate_hz: 100.0,
                collision: command_collision(&model),
                start: None,
                ros2: None,
            },
        )
        .unwrap();
        let factory = crate::controller::PipelineSettings::default().factory();
        let cfg =
            crate::bridge::BridgeConfig { pairs: vec![pair.clone()], realtime_priority: None, ..Default::default() };
        let bridge = crate::bridge::Bridge::start(&home, cfg, &factory).unwrap();
        // The bridge commands once a glove frame came: a still hand at 100 Hz.
        let gloving = Arc::new(AtomicBool::new(true));
        let glove = {
            let (session, key, gloving) = (home.clone(), pair.operator.glove(), gloving.clone());
            std::thread::spawn(move || {
                let mut seq = 0;
                while gloving.load(Ordering::Relaxed) {
                    let frame = teleglove_core::frame::GloveFrame {
                        seq,
                        t: seq as f64 * 0.01,
                        data: teleglove_core::frame::GloveData::Joints { angles: [[0.2; 3]; 5] },
                    };
                    let body = Body::Glove { frame, side: wire::Side::Right };
                    let _ = session.put(key.as_str(), wire::encode(&Message { sent_ns: wire::now_ns(), body })).wait();
                    seq += 1;
                    std::thread::sleep(Duration::from_millis(10));
                }
            })
        };
        let deadline = Instant::now() + Duration::from_secs(20);
        while robot.stats().commands < 200 {
            assert!(Instant::now() < deadline, "the bridge's commands did not arrive: {:?}", robot.stats());
            std::thread::sleep(Duration::from_millis(20));
        }
        // The bridge's status carries the commanded configuration's manipulability and the smallest so far.
        let replies = home.get(pair.robot.status()).timeout(Duration::from_secs(5)).wait().unwrap();
        let reply = replies.recv_timeout(Duration::from_secs(5)).unwrap().expect("a status reply");
        let status = wire::decode_kind(&reply.result().unwrap().payload().to_bytes(), Kind::Status).unwrap();
        let Body::Status(status) = status.body else { unreachable!() };
        let (m, least) = (status.manipulability.unwrap(), status.min_manipulability.unwrap());
        assert!(m > 0.0 && least > 0.0 && least <= m, "{status:?}");
        let intruder = open(vec![], locators);
        let publisher = intruder
            .declare_publisher(pair.robot.command())
            .congestion_control(CongestionControl::Block)
            .wait()
            .unwrap();
        std::thread::sleep(Duration::from_millis(500));
        let before = robot.stats();
        assert_eq!(before.second_source, 0, "{before:?}");
        let real = before.last_command.clone().expect("a command");
        for k in 0..40u64 {
            let mut forged = real.clone();
            forged.seq += 1 + k;
            let payload = wire::encode(&Message { sent_ns: wire::now_ns(), body: Body::Command(forged) });
            let put = publisher.put(payload);
            let put = if k % 2 == 0 {
                put
            } else {
                put.source_info(zenoh::sample::SourceInfo::new(publisher.id(), k as u32))
            };
            put.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(500));
        gloving.store(false, Ordering::Relaxed);
        glove.join().unwrap();
        let _ = bridge.stop();
        let stats = robot.stop();
        let bridge_zid = home.zid().to_string();
        assert!(stats.commander.as_deref().is_some_and(|c| c.starts_with(&bridge_zid)), "{stats:?}");
        assert_eq!(stats.second_source, 40, "{stats:?}");
        assert_eq!(stats.first_second_source.as_deref(), Some("unnamed"), "{stats:?}");
        assert!(stats.commands > before.commands + 40, "the bridge's commands went on: {stats:?}");
    }

    /// The monitor of the executed motion: a simulated step inside the limits and clear of collision passes with
    /// its distance; one with the iiwa's arm pitched down through its table breaches the margin; one past a joint
    /// limit breaches the limits.
    #[test]
    fn the_monitor_flags_executed_breaches() {
        let robot = teleglove_core::robot::Robot::preset("iiwa14").unwrap();
        let cfg = RobotConfig {
            arm: RobotArm::new("r", "arm").unwrap(),
            limits: command_limits(&robot),
            sim_rate_hz: 1000.0,
            state_rate_hz: 100.0,
            collision: command_collision(&robot),
            start: None,
            ros2: None,
        };
        let n = cfg.limits.len();
        let mut q = vec![0.0; n];
        q[1] = 0.5;
        q[3] = -1.2;
        let still = vec![0.0; n];
        let ok = monitor(&cfg, &q, &still);
        assert!(ok.why.is_none(), "{:?}", ok.why);
        assert!(ok.distance_m.is_some_and(|d| d > 0.02));
        q[1] = 2.0;
        q[3] = 0.0;
        let low = monitor(&cfg, &q, &still);
        assert!(low.why.as_deref().is_some_and(|w| w.contains("margin")), "{:?}", low.why);
        q[1] = 0.5;
        q[3] = -1.2;
        q[0] = 3.5;
        let past = monitor(&cfg, &q, &still);
        assert!(past.why.as_deref().is_some_and(|w| w.contains("joint 0")), "{:?}", past.why);
    }
}
