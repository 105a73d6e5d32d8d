//! The ground-truth operator: scenarios of hand motion (pose relative to the centre of vision) and finger motion
//! (joint angles), all C2-smooth and differentiated exactly through [`Jet`]s.
//!
//! The hand's orientation in the operator frame is `Rz(yaw) · Ry(pitch) · Rx(roll) · base`, where `base` is a
//! constant per scenario (palm down with the fingers pointing forward for most; palm forward with the fingers up
//! for `wave`) and yaw, pitch, roll are smooth functions of time. Finger joints follow a closing synergy with
//! anatomical couplings (DIP = ⅔ PIP, MCP ≈ 0.8 PIP, the fingers adduct as they close, thumb IP ≈ 1.3 thumb MCP) and
//! stay inside [`HUMAN_LIMITS`]; `random` adds a bounded deviation from the synergy (a "hook" or a "table" posture).

use std::{f64::consts::PI, fmt, str::FromStr};

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use teleglove_core::frame::N_FINGERS;

use crate::jet::{Jet, keyframes, min_jerk, periodic_keyframes, time};

const DEG: f64 = PI / 180.0;

/// What the operator does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scenario {
    /// Fist cycles (2 s each: hold open, close, hold the fist, open) with the hand held almost still.
    OpenClose,
    /// Thumb–index tip pinches (2.5 s each, the tips closing to 1 cm), the other fingers relaxed.
    Pinch,
    /// The index points while the wrist sweeps left-right and up-down; the other fingers are curled.
    Point,
    /// Hand up, palm forward, waving side to side with spread fingers.
    Wave,
    /// The arm reaches to seeded targets 0.3–0.6 m in front of the eyes, grasps, returns and releases (4 s each).
    ReachGrasp,
    /// Smooth random motion of every hand and finger channel (sums of seeded sines).
    Random,
    /// The bend-glove calibration sequence: hand still and flat (2 s), closing (2 s), fist (2 s), opening (2 s),
    /// flat (1 s).
    Calibration,
    /// An operator who attacks the collision guard: the hand pressed 0.6 m straight down from its rest (through
    /// the table the iiwa14 and the Panda stand on; along the humanoid's own torso), held there, then swept
    /// sideways while pressing down.
    TablePush,
    /// An operator who attacks the collision guard: the hand brought to the opposite shoulder, then to the chest,
    /// then back (drives the paper's arm into its own torso and the industrial arms into their own base).
    SelfReach,
    /// An operator who attacks the collision guard: large elbow motions across the body, the hand swept from far
    /// left to far right of the body and up and down, rolling.
    ElbowSweep,
    /// Two hands (issue 19): the left hand grasps an object at its home, brings it to the middle in front of the
    /// chest, the right hand comes to meet it, grasps it, the left releases, and both go home (the right holding).
    Handover,
    /// Two hands: both reach to one seeded point ahead of the chest, hold it between them (palms facing, 0.28 m
    /// apart, as around a box), and return.
    BothReach,
    /// Two hands: the hands cross in front of the chest (the left above, the right below), hold crossed, uncross
    /// and come home.
    Cross,
}

impl Scenario {
    /// Every scenario, in a fixed order.
    pub const ALL: [Scenario; 7] = [
        Scenario::OpenClose,
        Scenario::Pinch,
        Scenario::Point,
        Scenario::Wave,
        Scenario::ReachGrasp,
        Scenario::Random,
        Scenario::Calibration,
    ];

    /// The operators who attack the collision guard (not in [`Scenario::ALL`]: they leave the comfortable
    /// workspace on purpose, through tables and bodies).
    pub const ATTACKS: [Scenario; 3] = [Scenario::TablePush, Scenario::SelfReach, Scenario::ElbowSweep];

    /// The two-handed scenarios (not in [`Scenario::ALL`]: each hand's part differs, see
    /// [`Trajectory::motion_of`]). Every other scenario is played by either hand alone.
    pub const TWO_HANDED: [Scenario; 3] = [Scenario::Handover, Scenario::BothReach, Scenario::Cross];

    /// Whether the scenario is written for two hands.
    pub fn is_two_handed(self) -> bool {
        Scenario::TWO_HANDED.contains(&self)
    }

    /// The scenario's name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::OpenClose => "open-close",
            Scenario::Pinch => "pinch",
            Scenario::Point => "point",
            Scenario::Wave => "wave",
            Scenario::ReachGrasp => "reach-grasp",
            Scenario::Random => "random",
            Scenario::Calibration => "calibration",
            Scenario::TablePush => "table-push",
            Scenario::SelfReach => "self-reach",
            Scenario::ElbowSweep => "elbow-sweep",
            Scenario::Handover => "handover",
            Scenario::BothReach => "both-reach",
            Scenario::Cross => "cross",
        }
    }

    /// The scenario's natural duration, s.
    pub fn default_seconds(self) -> f64 {
        match self {
            Scenario::OpenClose => 10.0,
            Scenario::Pinch => 10.0,
            Scenario::Point => 12.0,
            Scenario::Wave => 8.0,
            Scenario::ReachGrasp => 16.0,
            Scenario::Random => 20.0,
            Scenario::Calibration => 9.0,
            Scenario::TablePush => 8.0,
            Scenario::SelfReach => 8.0,
            Scenario::ElbowSweep => 10.0,
            Scenario::Handover => 9.0,
            Scenario::BothReach => 7.0,
            Scenario::Cross => 9.0,
        }
    }
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown scenario name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown scenario {0:?} (expected one of open-close, pinch, point, wave, reach-grasp, random, calibration, \
     table-push, self-reach, elbow-sweep, handover, both-reach, cross)"
)]
pub struct UnknownScenario(pub String);

impl FromStr for Scenario {
    type Err = UnknownScenario;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Scenario::ALL
            .into_iter()
            .chain(Scenario::ATTACKS)
            .chain(Scenario::TWO_HANDED)
            .find(|sc| sc.name() == s)
            .ok_or_else(|| UnknownScenario(s.to_owned()))
    }
}

/// The range of one human joint, rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointRange {
    /// Smallest angle, rad.
    pub min: f64,
    /// Largest angle, rad.
    pub max: f64,
}

const fn range_deg(min: f64, max: f64) -> JointRange {
    JointRange { min: min * DEG, max: max * DEG }
}

/// The human joint ranges every scenario respects, per finger `[flexion 1, flexion 2, flexion 3, spread]`
/// (thumb: CMC flexion, MCP, IP, CMC abduction; fingers: MCP, PIP, DIP, MCP spread, positive towards the thumb).
/// From the clinical norms in the glove reference: MCP −20…90°, PIP 0…110°, DIP −10…90°, spread ±30°;
/// thumb CMC −25…60°, abduction 0…60°, MCP 0…80°, IP −15…80°.
pub const HUMAN_LIMITS: [[JointRange; 4]; N_FINGERS] = [
    [range_deg(-25.0, 60.0), range_deg(0.0, 80.0), range_deg(-15.0, 80.0), range_deg(0.0, 60.0)],
    [range_deg(-20.0, 90.0), range_deg(0.0, 110.0), range_deg(-10.0, 90.0), range_deg(-30.0, 30.0)],
    [range_deg(-20.0, 90.0), range_deg(0.0, 110.0), range_deg(-10.0, 90.0), range_deg(-30.0, 30.0)],
    [range_deg(-20.0, 90.0), range_deg(0.0, 110.0), range_deg(-10.0, 90.0), range_deg(-30.0, 30.0)],
    [range_deg(-20.0, 90.0), range_deg(0.0, 110.0), range_deg(-10.0, 90.0), range_deg(-30.0, 30.0)],
];

/// The motion of one finger at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FingerMotion {
    /// Flexion of the three joints, rad: `[MCP, PIP, DIP]`, thumb `[CMC, MCP, IP]`.
    pub flexion: [Jet; 3],
    /// Spread (MCP ab/adduction, thumb CMC abduction), rad, as `core::hand` defines it: it turns the finger plane
    /// about the flexion axis towards the plane's normal, i.e. towards the thumb for the long fingers of the default
    /// left hand, and palmar for the thumb.
    pub spread: Jet,
}

/// The operator's whole state at one instant, with derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Hand centre in the operator frame, m.
    pub hand_position: [Jet; 3],
    /// Yaw (about the operator's z), pitch (about y), roll (about x), rad; see [`Motion::hand_orientation`].
    pub hand_angles: [Jet; 3],
    /// The constant orientation the angles start from.
    pub hand_base: UnitQuaternion<f64>,
    /// Per finger, thumb first.
    pub fingers: [FingerMotion; N_FINGERS],
}

impl Motion {
    /// The same motion played by the other hand: mirrored through the operator's sagittal plane (see
    /// [`crate::Side`]). Mirroring twice gives the motion back.
    pub fn mirrored(&self) -> Motion {
        let [x, y, z] = self.hand_position;
        let [yaw, pitch, roll] = self.hand_angles;
        let s = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        let h = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        let base = s * self.hand_base.to_rotation_matrix().into_inner() * h;
        Motion {
            hand_position: [x, -y, z],
            hand_angles: [-yaw, pitch, -roll],
            hand_base: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(base)),
            // The mirrored hand model's finger normals are the mirror images' opposites (`HandModel::mirrored`), so
            // the same physical spread (towards the thumb) has the opposite sign.
            fingers: self.fingers.map(|f| FingerMotion { spread: -f.spread, ..f }),
        }
    }

    /// The hand's orientation in the operator frame: `Rz(yaw) · Ry(pitch) · Rx(roll) · base`.
    pub fn hand_orientation(&self) -> UnitQuaternion<f64> {
        let [yaw, pitch, roll] = self.hand_angles;
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw.v)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch.v)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll.v)
            * self.hand_base
    }
}

/// Hand frame axes (palmar x, distal y, z = x × y) as columns in the operator frame.
fn base_from_axes(x: Vector3<f64>, y: Vector3<f64>) -> UnitQuaternion<f64> {
    let z = x.cross(&y);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])))
}

/// Palm down, fingers pointing forward (operator x).
pub fn palm_down() -> UnitQuaternion<f64> {
    base_from_axes(-Vector3::z(), Vector3::x())
}

/// Palm facing forward (operator x), fingers up.
pub fn palm_forward() -> UnitQuaternion<f64> {
    base_from_axes(Vector3::x(), Vector3::z())
}

/// Where the (left) hand rests: 0.35 m forward, 0.15 m left and 0.30 m below the eyes (0.49 m away).
pub const HOME: [f64; 3] = [0.35, 0.15, -0.30];

/// Spread of each finger with the hand open, rad (positive towards the thumb).
const OPEN_SPREAD: [f64; N_FINGERS] = [15.0 * DEG, 8.0 * DEG, 0.0, -6.0 * DEG, -12.0 * DEG];

/// The closing synergy of one finger for a closure `c` in [0, 1] (0 open and flat, 1 fist), with an optional
/// deviation `dev` (rad) that trades MCP against PIP flexion (positive: more MCP, a "table" posture).
fn synergy(finger: usize, c: Jet, dev: Jet) -> FingerMotion {
    if finger == 0 {
        // Thumb: CMC flexion 0–35°, MCP 0–45°, IP = 1.3·MCP, abduction 15° open to 35° in the fist.
        let cmc = c * (35.0 * DEG);
        let mcp = c * (45.0 * DEG) + dev * 0.5;
        let ip = mcp * 1.3;
        FingerMotion { flexion: [cmc, mcp, ip], spread: c * (20.0 * DEG) + OPEN_SPREAD[0] }
    } else {
        // Fingers: MCP 0–80°, PIP 0–100°, DIP = ⅔·PIP; the spread closes to zero in the fist.
        let mcp = c * (80.0 * DEG) + dev;
        let pip = c * (100.0 * DEG) - dev;
        let dip = pip * (2.0 / 3.0);
        FingerMotion { flexion: [mcp, pip, dip], spread: (-c + 1.0) * OPEN_SPREAD[finger] }
    }
}

/// The tip-pinch posture of the thumb and the index, `[flexion 1, 2, 3, spread]` in rad: found by a grid search
/// on `HandModel::human(0.19)` for fingertips 1 cm apart with moderate flexion.
const PINCH: [[f64; 4]; 2] =
    [[25.0 * DEG, 5.0 * DEG, 6.5 * DEG, 0.0], [55.0 * DEG, 35.0 * DEG, 35.0 * DEG * (2.0 / 3.0), 10.0 * DEG]];

/// From the (constant) motion `from` to the posture `to` by the fraction `c` (0 at `from`, 1 at `to`).
fn blend(from: FingerMotion, to: [f64; 4], c: Jet) -> FingerMotion {
    let lerp = |a: Jet, b: f64| a + c * (b - a.v);
    FingerMotion {
        flexion: [lerp(from.flexion[0], to[0]), lerp(from.flexion[1], to[1]), lerp(from.flexion[2], to[2])],
        spread: lerp(from.spread, to[3]),
    }
}

/// `centre + Σ amp·sin(2π f t + phase)`.
#[derive(Debug, Clone, PartialEq)]
struct SineSum {
    centre: f64,
    terms: Vec<(f64, f64, f64)>,
}

impl SineSum {
    /// Three seeded sines with frequencies in `[f_lo, f_hi]` Hz whose amplitudes sum to `amplitude`.
    fn random(rng: &mut ChaCha8Rng, centre: f64, amplitude: f64, f_lo: f64, f_hi: f64) -> Self {
        let weights: [f64; 3] = [rng.random_range(0.2..1.0), rng.random_range(0.2..1.0), rng.random_range(0.2..1.0)];
        let total: f64 = weights.iter().sum();
        let terms = weights
            .iter()
            .map(|w| (amplitude * w / total, rng.random_range(f_lo..f_hi), rng.random_range(0.0..2.0 * PI)))
            .collect();
        Self { centre, terms }
    }

    fn eval(&self, t: f64) -> Jet {
        self.terms.iter().fold(Jet::constant(self.centre), |acc, &(amp, f, phase)| {
            acc + (time(t) * (2.0 * PI * f) + phase).sin() * amp
        })
    }
}

fn sine(t: f64, amp: f64, f_hz: f64, phase: f64) -> Jet {
    (time(t) * (2.0 * PI * f_hz) + phase).sin() * amp
}

/// One reach of `reach-grasp`: where to, and how far the fingers close on the object.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Reach {
    target: [f64; 3],
    yaw: f64,
    pitch: f64,
    closure: f64,
}

/// The duration of one reach-grasp cycle, s.
const REACH_CYCLE_S: f64 = 4.0;
/// The most reach targets drawn.
const MAX_REACHES: usize = 64;

/// A scenario with its seeded parameters drawn: a deterministic function from time to [`Motion`].
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    scenario: Scenario,
    reaches: Vec<Reach>,
    /// Random scenario: position (3), angles (3), closure per finger (5), deviation per finger (5), spread (5).
    sines: Vec<SineSum>,
    /// Two-handed scenarios: the seeded meeting point in front of the chest (operator frame, m; `y` is the offset
    /// from the middle).
    meet: [f64; 3],
}

impl Trajectory {
    /// Draws the scenario's parameters (reach targets, random sines) from `rng`.
    pub fn new(scenario: Scenario, seconds: f64, rng: &mut ChaCha8Rng) -> Self {
        let mut reaches = Vec::new();
        let mut sines = Vec::new();
        match scenario {
            Scenario::ReachGrasp => {
                // Up to 64 different targets; longer recordings repeat them.
                let n = (seconds / REACH_CYCLE_S).ceil().clamp(1.0, MAX_REACHES as f64) as usize;
                for _ in 0..n {
                    let dist: f64 = rng.random_range(0.30..0.60);
                    let az: f64 = rng.random_range(-15.0 * DEG..45.0 * DEG);
                    let el: f64 = rng.random_range(-50.0 * DEG..-5.0 * DEG);
                    let target = [dist * el.cos() * az.cos(), dist * el.cos() * az.sin(), dist * el.sin()];
                    let closure = rng.random_range(0.5..0.85);
                    reaches.push(Reach { target, yaw: az, pitch: -el * 0.6, closure });
                }
            }
            Scenario::Random => {
                for (i, centre) in HOME.iter().enumerate() {
                    let amp = if i == 0 { 0.06 } else { 0.08 };
                    sines.push(SineSum::random(rng, *centre, amp, 0.05, 0.5));
                }
                for amp_deg in [30.0, 20.0, 35.0] {
                    sines.push(SineSum::random(rng, 0.0, amp_deg * DEG, 0.05, 0.6));
                }
                for _ in 0..N_FINGERS {
                    sines.push(SineSum::random(rng, 0.52, 0.43, 0.1, 0.8));
                }
                for _ in 0..N_FINGERS {
                    sines.push(SineSum::random(rng, 0.0, 8.0 * DEG, 0.1, 0.6));
                }
                for _ in 0..N_FINGERS {
                    sines.push(SineSum::random(rng, 0.0, 5.0 * DEG, 0.1, 0.6));
                }
            }
            _ => {}
        }
        let mut meet = [0.40, 0.0, -0.27];
        if scenario.is_two_handed() {
            meet = [rng.random_range(0.36..0.44), rng.random_range(-0.03..0.03), rng.random_range(-0.30..-0.22)];
        }
        Self { scenario, reaches, sines, meet }
    }

    /// The motion of one hand at time `t` (s): for a one-handed scenario the scenario as written for the left
    /// hand, or its mirror image for the right ([`Motion::mirrored`]); for a two-handed one each hand's own part
    /// ([`Scenario::TWO_HANDED`]), in the operator frame.
    pub fn motion_of(&self, t: f64, side: crate::Side) -> Motion {
        match (side, self.scenario.is_two_handed()) {
            (crate::Side::Left, _) => self.motion(t),
            (crate::Side::Right, false) => self.motion(t).mirrored(),
            // The right hand's part is written as a left hand would play it on the mirrored side.
            (crate::Side::Right, true) => self.duet(t, 1).mirrored(),
        }
    }

    /// A two-handed scenario's part of hand `role` (0 the left hand, 1 the right hand written as its mirror image:
    /// `y` towards the hand's own side), as a left hand's motion.
    fn duet(&self, t: f64, role: usize) -> Motion {
        let zero = Jet::constant(0.0);
        let all = |c: Jet| std::array::from_fn(|f| synergy(f, c, zero));
        let [mx, my, mz] = self.meet;
        // `y` of the meeting point seen from this hand's side (the right hand's part is mirrored afterwards).
        let my = if role == 0 { my } else { -my };
        let go = |knots: &[(f64, [f64; 3])]| -> [Jet; 3] {
            std::array::from_fn(|i| keyframes(t, &knots.iter().map(|(k, p)| (*k, p[i])).collect::<Vec<_>>()))
        };
        match self.scenario {
            Scenario::Handover => {
                // The hands meet 0.28 m apart (0.14 m either side of the point), palms facing: the robot's hands
                // (0.19 m long capsules) then keep clear of each other whichever way the calibration turns them.
                let at = [mx, my + 0.14, mz];
                let pos = go(&[(0.0, HOME), (1.0, HOME), (2.5, at), (5.0, at), (6.5, HOME), (9.0, HOME)]);
                let turn = keyframes(t, &[(0.0, 0.0), (1.0, 0.0), (2.5, -70.0 * DEG), (5.0, -70.0 * DEG), (6.5, 0.0)]);
                // The giver (left) holds from 0.2 s and lets go at 4 s; the taker (right) closes at 3.2 s and
                // releases at home at 7 s.
                let c = if role == 0 {
                    min_jerk(t, 0.2, 0.8) * 0.6 - min_jerk(t, 4.0, 4.6) * 0.5
                } else {
                    min_jerk(t, 0.0, 0.5) * 0.1 + min_jerk(t, 3.2, 3.8) * 0.5 - min_jerk(t, 7.0, 7.6) * 0.5
                };
                Motion { hand_position: pos, hand_angles: [zero, zero, turn], hand_base: palm_down(), fingers: all(c) }
            }
            Scenario::BothReach => {
                // Both hands to the point, 0.28 m apart around it, held, back.
                let at = [mx + 0.06, my + 0.14, mz + 0.06];
                let pos = go(&[(0.0, HOME), (1.0, HOME), (2.5, at), (4.5, at), (6.0, HOME), (7.0, HOME)]);
                let turn = keyframes(t, &[(0.0, 0.0), (1.0, 0.0), (2.5, -80.0 * DEG), (4.5, -80.0 * DEG), (6.0, 0.0)]);
                let c = min_jerk(t, 2.3, 2.9) * 0.45 - min_jerk(t, 4.3, 4.9) * 0.45 + 0.1;
                Motion { hand_position: pos, hand_angles: [zero, zero, turn], hand_base: palm_down(), fingers: all(c) }
            }
            Scenario::Cross => {
                // The left hand rises 0.09 m above the middle and the right one sinks 0.09 m below it (1-2 s), both
                // cross to the other side of the body (2-3.5 s), hold crossed, uncross (4.5-6 s) and come back to
                // their height (6-7 s).
                let dz = if role == 0 { 0.09 } else { -0.09 };
                let x =
                    keyframes(t, &[(0.0, HOME[0]), (2.0, HOME[0]), (3.5, mx - 0.03), (4.5, mx - 0.03), (6.0, HOME[0])]);
                let y =
                    keyframes(t, &[(0.0, HOME[1]), (2.0, HOME[1]), (3.5, -HOME[1]), (4.5, -HOME[1]), (6.0, HOME[1])]);
                let z = keyframes(t, &[(0.0, HOME[2]), (1.0, HOME[2]), (2.0, mz + dz), (6.0, mz + dz), (7.0, HOME[2])]);
                let yaw = keyframes(t, &[(0.0, 0.0), (2.0, 0.0), (3.5, -30.0 * DEG), (4.5, -30.0 * DEG), (6.0, 0.0)]);
                Motion {
                    hand_position: [x, y, z],
                    hand_angles: [yaw, zero, zero],
                    hand_base: palm_down(),
                    fingers: all(zero + 0.3),
                }
            }
            _ => self.motion(t),
        }
    }

    /// The scenario this trajectory plays.
    pub fn scenario(&self) -> Scenario {
        self.scenario
    }

    /// The operator's state at time `t` (s, from the start of the scenario).
    pub fn motion(&self, t: f64) -> Motion {
        let zero = Jet::constant(0.0);
        let still = [Jet::constant(HOME[0]), Jet::constant(HOME[1]), Jet::constant(HOME[2])];
        // A gentle, slow sway of the hand for the scenarios that hold it in place.
        let sway = || {
            [
                sine(t, 0.010, 0.23, 0.0) + HOME[0],
                sine(t, 0.015, 0.17, 1.0) + HOME[1],
                sine(t, 0.010, 0.29, 2.0) + HOME[2],
            ]
        };
        let sway_angles =
            || [sine(t, 3.0 * DEG, 0.19, 0.5), sine(t, 4.0 * DEG, 0.13, 1.5), sine(t, 3.0 * DEG, 0.31, 2.5)];
        let all = |c: Jet| std::array::from_fn(|f| synergy(f, c, zero));
        match self.scenario {
            Scenario::OpenClose => {
                let c = periodic_keyframes(t, 2.0, &[(0.0, 0.0), (0.2, 0.0), (1.0, 1.0), (1.2, 1.0), (2.0, 0.0)]);
                Motion { hand_position: sway(), hand_angles: sway_angles(), hand_base: palm_down(), fingers: all(c) }
            }
            Scenario::Pinch => {
                let c = periodic_keyframes(t, 2.5, &[(0.0, 0.0), (0.3, 0.0), (1.2, 1.0), (1.5, 1.0), (2.5, 0.0)]);
                let mut fingers = all(Jet::constant(0.2));
                // Thumb and index move from relaxed to a tip pinch (tips about 1 cm apart, the pads touching).
                fingers[0] = blend(synergy(0, Jet::constant(0.2), zero), PINCH[0], c);
                fingers[1] = blend(synergy(1, Jet::constant(0.2), zero), PINCH[1], c);
                Motion { hand_position: sway(), hand_angles: sway_angles(), hand_base: palm_down(), fingers }
            }
            Scenario::Point => {
                // Curl the other fingers in the first second, then sweep the pointing direction.
                let curl = min_jerk(t, 0.0, 1.0) * 0.7 + 0.3;
                let mut fingers = all(curl);
                fingers[0] = synergy(0, curl * 0.8, zero);
                fingers[1] = synergy(1, Jet::constant(0.05), zero);
                let yaw = sine(t, 30.0 * DEG, 0.25, 0.0);
                let pitch = sine(t, 15.0 * DEG, 0.17, 0.0);
                Motion {
                    hand_position: sway(),
                    hand_angles: [yaw, pitch, sine(t, 5.0 * DEG, 0.21, 0.0)],
                    hand_base: palm_down(),
                    fingers,
                }
            }
            Scenario::Wave => {
                let c = sine(t, 0.12, 1.3, 0.0) + 0.15;
                let mut fingers = all(c);
                for (f, finger) in fingers.iter_mut().enumerate() {
                    finger.spread = finger.spread * 1.5 + if f == 0 { 5.0 * DEG } else { 0.0 };
                }
                let pos = [
                    Jet::constant(0.35),
                    sine(t, 0.05, 1.3, PI / 2.0) + 0.20,
                    Jet::constant(-0.05) + sine(t, 0.01, 2.6, 0.0),
                ];
                Motion {
                    hand_position: pos,
                    hand_angles: [sine(t, 5.0 * DEG, 0.4, 0.0), zero, sine(t, 30.0 * DEG, 1.3, 0.0)],
                    hand_base: palm_forward(),
                    fingers,
                }
            }
            Scenario::ReachGrasp => self.reach_grasp(t),
            Scenario::Random => {
                let s = |i: usize| self.sines[i].eval(t);
                let fingers = std::array::from_fn(|f| {
                    let mut m = synergy(f, s(6 + f), s(11 + f));
                    m.spread = m.spread + s(16 + f);
                    m
                });
                Motion {
                    hand_position: [s(0), s(1), s(2)],
                    hand_angles: [s(3), s(4), s(5)],
                    hand_base: palm_down(),
                    fingers,
                }
            }
            Scenario::Calibration => {
                let c = min_jerk(t, 2.0, 4.0) - min_jerk(t, 6.0, 8.0);
                Motion { hand_position: still, hand_angles: [zero; 3], hand_base: palm_down(), fingers: all(c) }
            }
            Scenario::TablePush => {
                // Down 0.6 m in 2 s from t = 1 s, held, then swept ±0.15 m sideways from t = 4 s, still pressing.
                let down = min_jerk(t, 1.0, 3.0) * 0.6;
                let side = sine(t - 4.0, 0.15, 0.25, 0.0) * min_jerk(t, 4.0, 4.5);
                let pos = [Jet::constant(HOME[0]), side + HOME[1], Jet::constant(HOME[2]) - down];
                Motion { hand_position: pos, hand_angles: [zero; 3], hand_base: palm_down(), fingers: all(zero + 0.3) }
            }
            Scenario::SelfReach => {
                // Home, the opposite (right) shoulder, the chest, home: 1.5 s moves with 0.5 s holds.
                let knots = |i: usize, shoulder: f64, chest: f64| {
                    keyframes(
                        t,
                        &[
                            (0.0, HOME[i]),
                            (0.5, HOME[i]),
                            (2.0, shoulder),
                            (3.0, shoulder),
                            (4.5, chest),
                            (5.5, chest),
                            (7.0, HOME[i]),
                            (8.0, HOME[i]),
                        ],
                    )
                };
                let pos = [knots(0, 0.05, 0.08), knots(1, -0.18, 0.0), knots(2, -0.18, -0.40)];
                let yaw = keyframes(t, &[(0.0, 0.0), (0.5, 0.0), (2.0, -60.0 * DEG), (5.5, -40.0 * DEG), (7.0, 0.0)]);
                Motion {
                    hand_position: pos,
                    hand_angles: [yaw, zero, zero],
                    hand_base: palm_down(),
                    fingers: all(zero + 0.3),
                }
            }
            Scenario::Handover | Scenario::BothReach | Scenario::Cross => self.duet(t, 0),
            Scenario::ElbowSweep => {
                // Far left to far right of the body and back every 4 s, up and down every 2.5 s, rolling.
                let y = sine(t, 0.36, 0.25, 0.0) * min_jerk(t, 0.0, 1.0) + 0.08;
                let z = sine(t, 0.15, 0.4, 0.0) * min_jerk(t, 0.0, 1.0) + HOME[2];
                let x = sine(t, 0.08, 0.5, 1.0) * min_jerk(t, 0.0, 1.0) + 0.28;
                let roll = sine(t, 45.0 * DEG, 0.3, 0.0);
                Motion {
                    hand_position: [x, y, z],
                    hand_angles: [sine(t, 40.0 * DEG, 0.25, 0.0), zero, roll],
                    hand_base: palm_down(),
                    fingers: all(zero + 0.3),
                }
            }
        }
    }

    fn reach_grasp(&self, t: f64) -> Motion {
        let cycle = (t / REACH_CYCLE_S).floor().max(0.0);
        let k = (cycle as usize) % self.reaches.len();
        let reach = self.reaches[k];
        let tau = t - cycle * REACH_CYCLE_S;
        // Out to the target in 1.2 s, back home from 2.2 s to 3.4 s.
        let out = min_jerk(tau, 0.0, 1.2) - min_jerk(tau, 2.2, 3.4);
        let hand_position = std::array::from_fn(|i| out * (reach.target[i] - HOME[i]) + HOME[i]);
        // Pre-shape while reaching, close on the object, release after the return.
        let c = min_jerk(tau, 0.0, 1.0) * 0.1 + min_jerk(tau, 1.2, 1.8) * (reach.closure - 0.1)
            - min_jerk(tau, 3.4, 4.0) * reach.closure;
        let fingers = std::array::from_fn(|f| synergy(f, c, Jet::constant(0.0)));
        Motion {
            hand_position,
            // Turn towards the target, and roll the palm to face inwards (thumb up) for a side grasp.
            hand_angles: [out * reach.yaw, out * reach.pitch, out * (-50.0 * DEG)],
            hand_base: palm_down(),
            fingers,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The two-handed scenarios: both hands inside the human limits and reach, in front of the body, and each
    /// doing its part: the hands meet 0.28 m apart (handover, both-reach), they cross and uncross (cross), and at
    /// the end both are home.
    #[test]
    fn two_handed_scenarios_play_both_parts() {
        use crate::Side;
        for sc in Scenario::TWO_HANDED {
            for seed in 0..4 {
                let traj = Trajectory::new(sc, sc.default_seconds(), &mut ChaCha8Rng::seed_from_u64(seed));
                let pos = |m: &Motion| Vector3::new(m.hand_position[0].v, m.hand_position[1].v, m.hand_position[2].v);
                let mut closest = f64::INFINITY;
                let mut crossed = false;
                let mut t = 0.0;
                while t <= sc.default_seconds() {
                    let (l, r) = (traj.motion_of(t, Side::Left), traj.motion_of(t, Side::Right));
                    for m in [&l, &r] {
                        for (f, finger) in m.fingers.iter().enumerate() {
                            let values = [finger.flexion[0], finger.flexion[1], finger.flexion[2]];
                            for (j, v) in values.iter().enumerate() {
                                let range = HUMAN_LIMITS[f][j];
                                assert!(v.v >= range.min - 1e-12 && v.v <= range.max + 1e-12, "{sc} t {t}");
                            }
                        }
                        let p = pos(m);
                        assert!(p.norm() > 0.25 && p.norm() < 0.65 && p.x > 0.15, "{sc} t {t}: {p}");
                    }
                    let (pl, pr) = (pos(&l), pos(&r));
                    closest = closest.min((pl - pr).norm());
                    crossed |= pl.y < pr.y - 0.2;
                    t += 0.01;
                }
                let end = sc.default_seconds();
                let (pl, pr) = (pos(&traj.motion_of(end, Side::Left)), pos(&traj.motion_of(end, Side::Right)));
                assert!((pl - Vector3::from(HOME)).norm() < 1e-9, "{sc}: left ends at {pl}");
                assert!((pr - Vector3::new(HOME[0], -HOME[1], HOME[2])).norm() < 1e-9, "{sc}: right ends at {pr}");
                match sc {
                    Scenario::Handover | Scenario::BothReach => {
                        assert!((closest - 0.28).abs() < 1e-9, "{sc}: closest {closest}");
                        assert!(!crossed);
                    }
                    _ => assert!(crossed && closest > 0.15, "{sc}: crossed {crossed}, closest {closest}"),
                }
            }
        }
    }

    #[test]
    fn names_round_trip() {
        for sc in Scenario::TWO_HANDED {
            assert_eq!(sc.name().parse::<Scenario>().unwrap(), sc);
        }
        for sc in Scenario::ALL {
            assert_eq!(sc.name().parse::<Scenario>().unwrap(), sc);
        }
        assert!("fist".parse::<Scenario>().is_err());
    }

    #[test]
    fn every_scenario_stays_inside_human_limits_and_reach() {
        for sc in Scenario::ALL {
            for seed in 0..4 {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let traj = Trajectory::new(sc, sc.default_seconds(), &mut rng);
                let mut t = 0.0;
                while t <= sc.default_seconds() {
                    let m = traj.motion(t);
                    for (f, finger) in m.fingers.iter().enumerate() {
                        let values = [finger.flexion[0], finger.flexion[1], finger.flexion[2], finger.spread];
                        for (j, v) in values.iter().enumerate() {
                            let r = HUMAN_LIMITS[f][j];
                            assert!(
                                v.v >= r.min - 1e-12 && v.v <= r.max + 1e-12,
                                "{sc} t {t}: finger {f} joint {j} = {}° outside [{}, {}]°",
                                v.v / DEG,
                                r.min / DEG,
                                r.max / DEG
                            );
                        }
                    }
                    let p = Vector3::new(m.hand_position[0].v, m.hand_position[1].v, m.hand_position[2].v);
                    assert!(p.norm() > 0.25 && p.norm() < 0.65, "{sc} t {t}: hand {} m from the eyes", p.norm());
                    assert!(p.x > 0.15, "{sc} t {t}: hand not in front ({p})");
                    t += 0.01;
                }
            }
        }
    }
}
