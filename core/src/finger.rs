//! The paper's finger retargeting (section III, formulas 1-3): keep each fingertip's polar angle φ and bend the
//! robot finger's three joints by one equal angle θ'.
//!
//! # Frame
//! φ is measured in the finger plane of [`crate::frame`] and [`crate::hand`]: origin at the finger's base (MCP; thumb:
//! CMC), polar axis (y) along the straightened finger, x along the flexion direction (palmar for the long fingers).
//! Formula 1 keeps the paper's meaning, `φ = atan2(D_x, D_y)`: the angle from the straightened finger towards the
//! flexion direction, rad. A straight finger has φ = 0, flexion gives φ > 0, hyperextension φ < 0. Unlike the paper,
//! D is taken relative to the finger's base, not the hand centre: only then is φ the fingertip's polar angle about
//! the finger's own joints, which formula 2 assumes.
//!
//! # Equal angles (formulas 2-3)
//! With all three joints at θ the fingertip of a finger with links `l1, l2, l3` is
//! `D_x(θ) = l1 sin θ + l2 sin 2θ + l3 sin 3θ`, `D_y(θ) = l1 cos θ + l2 cos 2θ + l3 cos 3θ` (formula 2).
//! The tan form of formula 3 is singular where φ = 90° (θ ≈ 55° for human proportions), so [`equal_angle`] solves the
//! equivalent cross-product form `D_x(θ)·cos φ − D_y(θ)·sin φ = 0`, which equals `|D|·sin(φ(θ) − φ)`.
//!
//! φ(θ) increases only up to a per-finger bound θ_max: the first zero of
//! `dφ/dθ · |D|² = (l1² + 2 l2² + 3 l3²) + (3 l1 l2 + 5 l2 l3) cos θ + 4 l1 l3 cos 2θ`
//! (a quadratic in cos θ, solved in closed form), or earlier the θ where φ reaches π (the fingertip straight behind
//! the base), whichever comes first. For human fingers θ_max ≈ 101-108° at φ_max ≈ 140-150°. On `[0, θ_max]` the
//! solution is unique; the solver is Newton's method kept inside a shrinking bracket (bisection when a Newton step
//! leaves it). A φ beyond `[0, φ_max]` returns the nearer end of the range (θ = 0 or θ_max), flagged
//! [`EqualAngle::saturated`], never a point of the turning-back branch. Robot joint limits narrower than
//! `[0, θ_max]` are the robot model's business (`robot::RobotHand`).
//!
//! # How good the equal-angle model is
//! Equal angles are a one-parameter synergy: a human finger that bends MCP, PIP and DIP by different angles has a
//! fingertip direction the robot finger copies exactly, but at a different distance. Measured with this module's own
//! code (the test `equal_angle_model_error`: the 0.19 m human hand, MCP 0-90° × PIP 0-100° in 1° steps with
//! DIP = ⅔·PIP, the operator's φ retargeted onto the same finger; and a natural fist closing, MCP : PIP : DIP =
//! 80 : 100 : 67° scaled from 0 to 1), the fingertip error is, in mm:
//!
//! | finger | grid median | grid 95th percentile | grid max | fist closing max |
//! |---|---|---|---|---|
//! | index | 10.3 | 29.4 | 44.9 | 1.7 |
//! | middle | 11.1 | 32.1 | 49.2 | 1.6 |
//! | ring | 10.5 | 29.9 | 46.2 | 1.1 |
//! | little | 9.0 | 25.6 | 39.3 | 0.9 |
//!
//! This agrees with `glove.md` §4.3. It is a model limitation, not a bug: the method is excellent for power-grasp
//! closing and poor for hook (MCP straight, PIP/DIP bent) and table (MCP bent, IP straight) postures. Gloves that
//! measure each joint can use a per-joint mode instead.

use crate::frame::{FINGER_NAMES, N_FINGERS};
use crate::hand::{FingerModel, HandError, HandModel, PhalanxLengths};

/// The robot finger's equal joint angle for one fingertip polar angle.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EqualAngle {
    /// The angle of each of the finger's three joints, rad, in `[0, θ_max]`.
    pub theta: f64,
    /// The fingertip polar angle the robot finger reaches with `theta`, rad: the asked φ (to about 1e-14 rad), or
    /// the end of the finger's range when saturated.
    pub phi_reached: f64,
    /// Whether the asked φ lay outside the finger's range `[0, φ_max]` (hyperextension or beyond full flexion), so
    /// that `theta` is the nearer end of the range.
    pub saturated: bool,
}

impl EqualAngle {
    /// The three joint angles `[θ, θ, θ]`, rad.
    #[inline]
    pub fn joints(&self) -> [f64; 3] {
        [self.theta; 3]
    }
}

/// Why a finger angle could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FingerError {
    #[error("fingertip polar angle φ is not finite ({value})")]
    NonFinitePhi { value: f64 },
    #[error("{finger}: fingertip polar angle φ is not finite ({value})")]
    NonFiniteHandPhi { finger: &'static str, value: f64 },
    #[error("fingertip coordinates are not finite ({value:?})")]
    NonFiniteTip { value: [f64; 3] },
    #[error("fingertip lies on the finger's base (in-plane distance {distance_m} m), so its polar angle is undefined")]
    TipAtBase { distance_m: f64 },
    #[error(transparent)]
    Hand(#[from] HandError),
}

/// In-plane fingertip distance (m) below which φ is undefined.
const MIN_TIP_DISTANCE_M: f64 = 1e-9;

/// Formula 1 in the finger plane: `φ = atan2(D_x, D_y)`, rad, for a fingertip `D` relative to the finger's base.
///
/// `d_x` is along the flexion direction, `d_y` along the straightened finger, m. The result lies in `(−π, π]`.
pub fn phi_in_plane(d_x: f64, d_y: f64) -> Result<f64, FingerError> {
    if !d_x.is_finite() || !d_y.is_finite() {
        return Err(FingerError::NonFiniteTip { value: [d_x, d_y, 0.0] });
    }
    let distance_m = d_x.hypot(d_y);
    if distance_m < MIN_TIP_DISTANCE_M {
        return Err(FingerError::TipAtBase { distance_m });
    }
    Ok(d_x.atan2(d_y))
}

/// Formula 1 for a fingertip given in the hand frame (m): φ of `tip` in `finger`'s plane, rad, in `(−π, π]`.
///
/// The finger's spread is not needed: spread turns the finger plane about the flexion axis, so the fingertip's
/// distance from that axis, `hypot(D_straight, D_normal)`, is the in-plane `D_y` (with the sign of `D_straight`,
/// valid for spreads under 90°). A fingertip that left the finger plane by noise keeps a sensible φ this way.
pub fn phi_from_tip(finger: &FingerModel, tip: [f64; 3]) -> Result<f64, FingerError> {
    if tip.iter().any(|v| !v.is_finite()) {
        return Err(FingerError::NonFiniteTip { value: tip });
    }
    let [d_x, d_s, d_n] = finger.to_finger_frame(tip);
    let d_y = d_s.hypot(d_n).copysign(d_s);
    phi_in_plane(d_x, d_y)
}

/// The equal-angle solver for one robot finger: its lengths, its precomputed monotonic range and, once
/// [`EqualAngleFinger::tabulated`], a table of first guesses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EqualAngleFinger {
    l: [f64; 3],
    theta_max: f64,
    phi_max: f64,
    /// `dφ/dθ` at θ = 0, for the first guess without a table.
    slope0: f64,
    /// `l1 + 4 l2 + 9 l3`, m: a bound on the residual's second derivative, for the stopping rule.
    curvature: f64,
    /// Guess table: θ and `h·dθ/ds` at the nodes `s = k/GUESS_NODES` of `s = 1 − sqrt(1 − φ/φ_max)`.
    table: Option<[[f64; 2]; GUESS_NODES + 1]>,
}

/// Intervals of the guess table. With the square-root map of φ onto s, θ(s) is smooth up to the bound, and a
/// cubic Hermite interpolant on 32 intervals is good to about 1e-8 rad, so one Newton step usually suffices.
const GUESS_NODES: usize = 32;
/// Largest number of solver iterations; Newton from a table guess needs one or two, bisection alone about 55.
const MAX_ITERS: usize = 100;
/// The solver stops once the fingertip's polar angle is provably within this of the target, rad.
const PHI_TOL: f64 = 1e-14;

impl EqualAngleFinger {
    /// The solver for a finger with these link lengths; computes the bound θ_max.
    pub fn new(lengths: &PhalanxLengths) -> Result<Self, FingerError> {
        lengths.validate(0)?;
        let l = lengths.as_array();
        let [l1, l2, l3] = l;
        // dφ/dθ·|D|² as a quadratic a c² + b c + c0 in c = cos θ (with cos 2θ = 2c² − 1).
        let a = 8.0 * l1 * l3;
        let b = 3.0 * l1 * l2 + 5.0 * l2 * l3;
        let c0 = l1 * l1 + 2.0 * l2 * l2 + 3.0 * l3 * l3 - 4.0 * l1 * l3;
        let disc = b * b - 4.0 * a * c0;
        // The derivative is positive at θ = 0 (c = 1); it first vanishes at the largest root below 1.
        let theta_n = if disc >= 0.0 {
            let q = -0.5 * (b + disc.sqrt());
            let c_plus = c0 / q;
            if (-1.0..1.0).contains(&c_plus) { Some(c_plus.acos()) } else { None }
        } else {
            None
        };
        let mut finger = Self {
            l,
            theta_max: std::f64::consts::PI,
            phi_max: std::f64::consts::PI,
            slope0: 1.0,
            curvature: l1 + 4.0 * l2 + 9.0 * l3,
            table: None,
        };
        finger.slope0 = (l1 * l1 + 2.0 * l2 * l2 + 3.0 * l3 * l3 + 3.0 * l1 * l2 + 5.0 * l2 * l3 + 4.0 * l1 * l3)
            / (l1 + l2 + l3).powi(2);
        // φ(π) ≥ 2π, so when φ is monotonic up to θ_n (or everywhere) it may pass π first; then π is the bound.
        let end = theta_n.unwrap_or(std::f64::consts::PI);
        let phi_end = finger.phi(end);
        if theta_n.is_some() && phi_end <= std::f64::consts::PI {
            finger.theta_max = end;
            finger.phi_max = phi_end;
        } else {
            let (mut lo, mut hi) = (0.0, end);
            while hi - lo > 1e-15 {
                let mid = 0.5 * (lo + hi);
                if finger.phi(mid) < std::f64::consts::PI { lo = mid } else { hi = mid }
            }
            finger.theta_max = lo;
            finger.phi_max = finger.phi(lo);
        }
        Ok(finger)
    }

    /// The same solver with a table of first guesses (about 5 µs to build, 0.5 KiB): what a stream of solves wants.
    pub fn tabulated(mut self) -> Self {
        let [l1, l2, l3] = self.l;
        let h = 1.0 / GUESS_NODES as f64;
        let mut table = [[0.0; 2]; GUESS_NODES + 1];
        for (k, node) in table.iter_mut().enumerate() {
            let s = k as f64 * h;
            let phi = self.phi_max * s * (2.0 - s);
            let theta = if k == 0 {
                0.0
            } else if k == GUESS_NODES {
                self.theta_max
            } else {
                self.root(phi, self.chord_guess(phi))
            };
            let (st, ct) = theta.sin_cos();
            let (s2t, c2t) = (2.0 * theta).sin_cos();
            // dφ/dθ·|D|², |D|² and the derivative of the former.
            let n =
                (l1 * l1 + 2.0 * l2 * l2 + 3.0 * l3 * l3) + (3.0 * l1 * l2 + 5.0 * l2 * l3) * ct + 4.0 * l1 * l3 * c2t;
            let d2 = l1 * l1 + l2 * l2 + l3 * l3 + 2.0 * (l1 * l2 + l2 * l3) * ct + 2.0 * l1 * l3 * c2t;
            let dn = -(3.0 * l1 * l2 + 5.0 * l2 * l3) * st - 8.0 * l1 * l3 * s2t;
            // dθ/ds = dθ/dφ · dφ/ds with dφ/ds = 2 φ_max (1 − s). At a turning-point bound both factors degenerate;
            // there φ_max − φ ≈ ½|φ''|(θ_max − θ)², so dθ/ds = sqrt(2 φ_max / |φ''|) with φ'' = N'/|D|².
            let slope = if k < GUESS_NODES {
                d2 / n * 2.0 * self.phi_max * (1.0 - s)
            } else if n.abs() <= 1e-9 * d2 {
                (2.0 * self.phi_max * d2 / dn.abs()).sqrt()
            } else {
                0.0
            };
            *node = [theta, h * slope];
        }
        self.table = Some(table);
        self
    }

    /// The end of the monotonic range: the largest equal joint angle, rad.
    pub fn theta_max(&self) -> f64 {
        self.theta_max
    }

    /// The fingertip polar angle at [`Self::theta_max`], rad: the most flexed φ the finger reaches (at most π).
    pub fn phi_max(&self) -> f64 {
        self.phi_max
    }

    /// Formula 2: the fingertip polar angle φ(θ), rad, for all joints at θ (rad), continuous for θ in `[0, π)`.
    ///
    /// Uses `D·e^(−2iθ) = (l1 + l3) cos θ + l2 + i (l3 − l1) sin θ`, whose argument never crosses the branch cut
    /// for θ in `(0, π)`, so no unwrapping is needed. In `[0, θ_max]` it equals `atan2(D_x, D_y)`.
    #[inline]
    pub fn phi(&self, theta: f64) -> f64 {
        let [l1, l2, l3] = self.l;
        let (s, c) = theta.sin_cos();
        2.0 * theta + ((l3 - l1) * s).atan2((l1 + l3) * c + l2)
    }

    /// Formulas 2-3: the equal joint angle θ' that puts the fingertip at polar angle `phi` (rad).
    ///
    /// Errors only for a non-finite `phi`. A `phi` below 0 gives θ' = 0 and above [`Self::phi_max`] gives
    /// θ' = [`Self::theta_max`], both flagged saturated.
    #[inline]
    pub fn solve(&self, phi: f64) -> Result<EqualAngle, FingerError> {
        if !phi.is_finite() {
            return Err(FingerError::NonFinitePhi { value: phi });
        }
        if phi <= 0.0 {
            return Ok(EqualAngle { theta: 0.0, phi_reached: 0.0, saturated: phi < 0.0 });
        }
        if phi >= self.phi_max {
            return Ok(EqualAngle { theta: self.theta_max, phi_reached: self.phi_max, saturated: phi > self.phi_max });
        }
        let guess = match &self.table {
            Some(table) => Self::table_guess(table, phi / self.phi_max),
            None => self.chord_guess(phi),
        };
        // The stopping rule bounds |φ(θ') − φ| by about PHI_TOL (1e-14 rad), so the asked φ is the reached one;
        // the tests check this independently through forward kinematics.
        Ok(EqualAngle { theta: self.root(phi, guess), phi_reached: phi, saturated: false })
    }

    /// A first guess without a table: φ(θ) is concave on most of the range, so φ / φ'(0) lies below the root and
    /// the chord from 0 to the bound above it.
    #[inline]
    fn chord_guess(&self, phi: f64) -> f64 {
        (phi / self.slope0).min(phi * self.theta_max / self.phi_max)
    }

    /// The cubic Hermite interpolant of the table at `ratio = φ / φ_max` in `(0, 1)`.
    #[inline]
    fn table_guess(table: &[[f64; 2]; GUESS_NODES + 1], ratio: f64) -> f64 {
        let s = 1.0 - (1.0 - ratio).max(0.0).sqrt();
        let x = s * GUESS_NODES as f64;
        let k = (x as usize).min(GUESS_NODES - 1);
        let t = x - k as f64;
        let [t0, m0] = table[k];
        let [t1, m1] = table[k + 1];
        let (t2, t3) = (t * t, t * t * t);
        (2.0 * t3 - 3.0 * t2 + 1.0) * t0 + (t3 - 2.0 * t2 + t) * m0 + (3.0 * t2 - 2.0 * t3) * t1 + (t3 - t2) * m1
    }

    /// The root of `D_x(θ) cos φ − D_y(θ) sin φ` in `(0, θ_max)` for `phi` in `(0, φ_max)`, from a first guess.
    ///
    /// The residual is negative at 0 and positive at θ_max and has one sign change in between. Newton steps are kept
    /// inside the shrinking bracket (bisection otherwise). The iteration stops after a Newton step Δ once
    /// `½·curvature·Δ²`, a bound on the new residual (Taylor, |f''| ≤ l1 + 4 l2 + 9 l3), is below `PHI_TOL·|D|`:
    /// the fingertip's polar angle is then within about `PHI_TOL` of φ.
    #[inline]
    fn root(&self, phi: f64, guess: f64) -> f64 {
        let [l1, l2, l3] = self.l;
        let (sp, cp) = phi.sin_cos();
        let (mut lo, mut hi) = (0.0, self.theta_max);
        let mut theta = if guess > lo && guess < hi { guess } else { 0.5 * (lo + hi) };
        for _ in 0..MAX_ITERS {
            let (s1, c1) = theta.sin_cos();
            let s2 = 2.0 * s1 * c1;
            let c2 = c1 * c1 - s1 * s1;
            let s3 = s2 * c1 + c2 * s1;
            let c3 = c2 * c1 - s2 * s1;
            let dx = l1 * s1 + l2 * s2 + l3 * s3;
            let dy = l1 * c1 + l2 * c2 + l3 * c3;
            let f = dx * cp - dy * sp;
            if f == 0.0 {
                return theta;
            }
            if f < 0.0 {
                lo = theta;
            } else {
                hi = theta;
            }
            // d/dθ of D_x and D_y.
            let ddx = l1 * c1 + 2.0 * l2 * c2 + 3.0 * l3 * c3;
            let ddy = -(l1 * s1 + 2.0 * l2 * s2 + 3.0 * l3 * s3);
            let fp = ddx * cp - ddy * sp;
            let newton = theta - f / fp;
            // A step out of the bracket (or a zero derivative, which gives a non-finite step) falls back to bisection.
            if newton > lo && newton < hi {
                let step = newton - theta;
                theta = newton;
                let residual_bound = 0.5 * self.curvature * step * step;
                if residual_bound * residual_bound < PHI_TOL * PHI_TOL * (dx * dx + dy * dy) {
                    break;
                }
            } else {
                theta = 0.5 * (lo + hi);
            }
            if hi - lo < 4.0 * f64::EPSILON {
                break;
            }
        }
        theta
    }
}

/// Formulas 2-3 for one finger: the equal joint angle θ' (rad) of a finger with these lengths (m) that reaches
/// polar angle `phi` (rad). See [`EqualAngleFinger::solve`]; build an [`EqualAngleFinger`] once to solve many.
pub fn equal_angle(lengths: &PhalanxLengths, phi: f64) -> Result<EqualAngle, FingerError> {
    EqualAngleFinger::new(lengths)?.solve(phi)
}

/// The whole-hand retargeter for one robot hand: five tabulated [`EqualAngleFinger`]s. No allocation.
///
/// ```
/// use teleglove_core::finger::Retargeter;
/// use teleglove_core::hand::HandModel;
///
/// let retargeter = Retargeter::new(&HandModel::robot_default()).unwrap();
/// // Fingertip polar angles φ (rad), thumb first.
/// let fingers = retargeter.retarget([0.5, 0.8, 1.0, 0.3, 3.0]).unwrap();
/// assert!(!fingers[1].saturated && fingers[1].theta > 0.4 && fingers[1].theta < 0.5);
/// // 3 rad is beyond the little finger's reach: it stops at its bound, flagged.
/// assert!(fingers[4].saturated && fingers[4].phi_reached < 3.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retargeter {
    fingers: [EqualAngleFinger; N_FINGERS],
}

impl Retargeter {
    /// The retargeter for a robot hand; validates it and computes each finger's bound.
    pub fn new(robot: &HandModel) -> Result<Self, FingerError> {
        robot.validate()?;
        let mut fingers = [EqualAngleFinger::new(&robot.fingers[0].lengths)?; N_FINGERS];
        for (slot, finger) in fingers.iter_mut().zip(&robot.fingers) {
            *slot = EqualAngleFinger::new(&finger.lengths)?.tabulated();
        }
        Ok(Self { fingers })
    }

    /// The per-finger solvers, thumb first.
    pub fn fingers(&self) -> &[EqualAngleFinger; N_FINGERS] {
        &self.fingers
    }

    /// The equal joint angles of all five robot fingers for the operator's fingertip polar angles `phi` (rad, thumb
    /// first). A non-finite φ is an error naming the finger.
    #[inline]
    pub fn retarget(&self, phi: [f64; N_FINGERS]) -> Result<[EqualAngle; N_FINGERS], FingerError> {
        let mut out = [EqualAngle { theta: 0.0, phi_reached: 0.0, saturated: false }; N_FINGERS];
        for i in 0..N_FINGERS {
            out[i] = self.fingers[i].solve(phi[i]).map_err(|e| name_finger(e, i))?;
        }
        Ok(out)
    }
}

/// The whole-hand retargeting in one call: the robot fingers' equal joint angles for fingertip polar angles `phi`
/// (rad, thumb first). Computes each finger's bound but no guess table; keep a [`Retargeter`] when retargeting
/// a stream.
pub fn retarget(robot: &HandModel, phi: [f64; N_FINGERS]) -> Result<[EqualAngle; N_FINGERS], FingerError> {
    robot.validate()?;
    let mut out = [EqualAngle { theta: 0.0, phi_reached: 0.0, saturated: false }; N_FINGERS];
    for i in 0..N_FINGERS {
        out[i] = EqualAngleFinger::new(&robot.fingers[i].lengths)?.solve(phi[i]).map_err(|e| name_finger(e, i))?;
    }
    Ok(out)
}

fn name_finger(e: FingerError, i: usize) -> FingerError {
    match e {
        FingerError::NonFinitePhi { value } => FingerError::NonFiniteHandPhi { finger: FINGER_NAMES[i], value },
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    const DEG: f64 = PI / 180.0;

    fn lengths(l1: f64, l2: f64, l3: f64) -> PhalanxLengths {
        PhalanxLengths::new(l1, l2, l3).unwrap()
    }

    /// φ of the equal-angle pose by forward kinematics and formula 1, independent of the solver's formulas.
    fn phi_fk(l: &PhalanxLengths, theta: f64) -> f64 {
        let [dx, dy] = l.tip_in_plane([theta; 3]);
        dx.atan2(dy)
    }

    #[test]
    fn hand_checked_cases() {
        // Equal first and third links: D = e^{2iθ}·((l1 + l3) cos θ + l2), so φ = 2θ exactly, and φ reaches π at
        // θ = 90° before dφ/dθ vanishes (unit lengths: at 120°).
        let cases: [(PhalanxLengths, f64, f64, bool); 7] = [
            (lengths(1.0, 1.0, 1.0), 60.0, 30.0, false),
            (lengths(1.0, 1.0, 1.0), 90.0, 45.0, false),
            (lengths(1.0, 1.0, 1.0), 179.0, 89.5, false),
            (lengths(1.0, 1.0, 1.0), 200.0, 90.0, true),
            (lengths(0.03, 0.05, 0.03), 100.0, 50.0, false),
            (lengths(0.03, 0.05, 0.03), 0.0, 0.0, false),
            (lengths(0.03, 0.05, 0.03), -10.0, 0.0, true),
        ];
        for (l, phi_deg, theta_deg, saturated) in cases {
            let got = equal_angle(&l, phi_deg * DEG).unwrap();
            assert!((got.theta - theta_deg * DEG).abs() < 1e-12, "{l:?} φ {phi_deg}°: θ {}°", got.theta / DEG);
            assert_eq!(got.saturated, saturated, "{l:?} φ {phi_deg}°");
        }
        let unit = EqualAngleFinger::new(&lengths(1.0, 1.0, 1.0)).unwrap();
        assert!((unit.theta_max() - FRAC_PI_2).abs() < 1e-14);
        assert!((unit.phi_max() - PI).abs() < 1e-14);
    }

    #[test]
    fn derivative_formula_matches_finite_differences() {
        let l = lengths(0.0466, 0.0272, 0.0184);
        let f = EqualAngleFinger::new(&l).unwrap();
        let [l1, l2, l3] = l.as_array();
        for k in 0..=170 {
            let t = k as f64 * DEG;
            let h = 1e-6;
            let numeric = (phi_fk(&l, t + h) - phi_fk(&l, t - h)) / (2.0 * h);
            let [dx, dy] = l.tip_in_plane([t; 3]);
            let n = (l1 * l1 + 2.0 * l2 * l2 + 3.0 * l3 * l3)
                + (3.0 * l1 * l2 + 5.0 * l2 * l3) * t.cos()
                + 4.0 * l1 * l3 * (2.0 * t).cos();
            let analytic = n / (dx * dx + dy * dy);
            // atan2 wraps at ±π; skip the one step that straddles it.
            if numeric.abs() < 100.0 {
                assert!((numeric - analytic).abs() < 1e-6, "θ {k}°: {numeric} vs {analytic}");
            }
            if t < f.theta_max() {
                assert!(analytic > 0.0);
            }
        }
    }

    #[test]
    fn human_bounds_match_the_notes() {
        // glove.md §4.3: φ(θ) is monotonic up to θ ≈ 101-108° (φ ≈ 140-150°) for the long fingers.
        let hand = HandModel::human(0.19).unwrap();
        for (i, finger) in hand.fingers.iter().enumerate().skip(1) {
            let f = EqualAngleFinger::new(&finger.lengths).unwrap();
            let (t, p) = (f.theta_max() / DEG, f.phi_max() / DEG);
            assert!((100.0..=109.0).contains(&t), "{}: θ_max {t}°", FINGER_NAMES[i]);
            assert!((139.0..=151.0).contains(&p), "{}: φ_max {p}°", FINGER_NAMES[i]);
            // Beyond the bound φ turns back: the next degree is lower.
            assert!(phi_fk(&finger.lengths, f.theta_max() + DEG) < f.phi_max());
        }
    }

    #[test]
    fn beyond_reach_is_the_bound_not_a_wrong_branch() {
        let l = lengths(0.0466, 0.0272, 0.0184);
        let f = EqualAngleFinger::new(&l).unwrap();
        for phi in [f.phi_max() + 1e-9, f.phi_max() + 0.1, 3.0, PI, 10.0] {
            let got = f.solve(phi).unwrap();
            assert!(got.saturated);
            assert_eq!(got.theta, f.theta_max());
            assert_eq!(got.phi_reached, f.phi_max());
        }
        let exact = f.solve(f.phi_max()).unwrap();
        assert!(!exact.saturated);
        assert_eq!(exact.theta, f.theta_max());
    }

    #[test]
    fn bad_inputs_give_errors() {
        let l = lengths(0.04, 0.03, 0.02);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(equal_angle(&l, bad), Err(FingerError::NonFinitePhi { .. })));
        }
        let bad_lengths = PhalanxLengths { proximal: 0.04, middle: -0.01, distal: 0.02 };
        assert!(matches!(equal_angle(&bad_lengths, 0.5), Err(FingerError::Hand(HandError::NonPositiveLength { .. }))));
        let nan_lengths = PhalanxLengths { proximal: f64::NAN, middle: 0.01, distal: 0.02 };
        assert!(matches!(equal_angle(&nan_lengths, 0.5), Err(FingerError::Hand(HandError::NonFiniteLength { .. }))));
        let robot = HandModel::robot_default();
        let r = Retargeter::new(&robot).unwrap();
        assert!(matches!(
            r.retarget([0.1, 0.2, f64::NAN, 0.3, 0.4]),
            Err(FingerError::NonFiniteHandPhi { finger: "middle", .. })
        ));
        let mut broken = robot;
        broken.fingers[4].lengths.distal = 0.0;
        assert!(matches!(retarget(&broken, [0.1; 5]), Err(FingerError::Hand(HandError::NonPositiveLength { .. }))));
        let index = &robot.fingers[1];
        assert!(matches!(phi_from_tip(index, [f64::NAN, 0.0, 0.0]), Err(FingerError::NonFiniteTip { .. })));
        assert!(matches!(phi_from_tip(index, index.base), Err(FingerError::TipAtBase { .. })));
        assert!(matches!(phi_in_plane(0.0, f64::INFINITY), Err(FingerError::NonFiniteTip { .. })));
    }

    #[test]
    fn formula_one_table() {
        let h = HandModel::human(0.19).unwrap();
        let index = &h.fingers[1];
        let b = index.base;
        let cases: [([f64; 3], f64); 5] = [
            ([b[0], b[1] + 0.09, b[2]], 0.0),
            ([b[0] + 0.05, b[1] + 0.05, b[2]], 45.0),
            ([b[0] + 0.05, b[1], b[2]], 90.0),
            ([b[0] + 0.05, b[1] - 0.05, b[2]], 135.0),
            ([b[0] - 0.01, b[1] + 0.01, b[2]], -45.0),
        ];
        for (tip, want_deg) in cases {
            let got = phi_from_tip(index, tip).unwrap() / DEG;
            assert!((got - want_deg).abs() < 1e-12, "{tip:?}: {got}°");
        }
        assert!((phi_in_plane(1.0, -1.0).unwrap() - 135.0 * DEG).abs() < 1e-15);
    }

    #[test]
    fn retarget_whole_hand() {
        let robot = HandModel::robot_default();
        let phi = [30.0, 45.0, 60.0, 20.0, 10.0].map(|d| d * DEG);
        let out = retarget(&robot, phi).unwrap();
        for i in 0..N_FINGERS {
            assert!(!out[i].saturated);
            assert!((phi_fk(&robot.fingers[i].lengths, out[i].theta) - phi[i]).abs() < 1e-12);
            assert!((phi_fk(&robot.fingers[i].lengths, out[i].theta) - out[i].phi_reached).abs() < 1e-12);
            // Near a straight finger dφ/dθ ≈ 1.7, so θ' is a little over half of φ.
            assert!(out[i].theta > 0.5 * phi[i] && out[i].theta < 0.7 * phi[i], "{i}: {}", out[i].theta / DEG);
        }
    }

    fn median_p95_max(mut v: Vec<f64>) -> (f64, f64, f64) {
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
        (at(0.5), at(0.95), v[v.len() - 1])
    }

    /// The equal-angle model's fingertip error on realistic postures (the figures quoted in the module docs).
    #[test]
    fn equal_angle_model_error() {
        let hand = HandModel::human(0.19).unwrap();
        let mm = |x: f64| (x * 1e4).round() / 10.0;
        let mut found = Vec::new();
        for finger in &hand.fingers[1..] {
            let solver = EqualAngleFinger::new(&finger.lengths).unwrap();
            let tip_error = |q: [f64; 3]| {
                let tip = finger.fingertip(q, 0.0);
                let phi = phi_from_tip(finger, tip).unwrap();
                let theta = solver.solve(phi).unwrap().theta;
                let robot_tip = finger.fingertip([theta; 3], 0.0);
                (0..3).map(|k| (tip[k] - robot_tip[k]).powi(2)).sum::<f64>().sqrt()
            };
            let mut errors = Vec::new();
            for mcp in 0..=90 {
                for pip in 0..=100 {
                    let pip = pip as f64 * DEG;
                    errors.push(tip_error([mcp as f64 * DEG, pip, 2.0 / 3.0 * pip]));
                }
            }
            let (median, p95, max) = median_p95_max(errors);
            let fist = (0..=100)
                .map(|k| {
                    let s = k as f64 / 100.0 * DEG;
                    tip_error([80.0 * s, 100.0 * s, 67.0 * s])
                })
                .fold(0.0, f64::max);
            found.push([mm(median), mm(p95), mm(max), mm(fist)]);
        }
        // Index, middle, ring, little: grid median, p95, max and fist-closing max, mm (the table in the module docs).
        let want = [[10.3, 29.4, 44.9, 1.7], [11.1, 32.1, 49.2, 1.6], [10.5, 29.9, 46.2, 1.1], [9.0, 25.6, 39.3, 0.9]];
        assert_eq!(found, want);
    }

    #[test]
    fn continuous_and_monotonic_sweep() {
        let hands = [HandModel::robot_default(), HandModel::human(0.19).unwrap()];
        for (finger, tab) in hands.iter().flat_map(|h| h.fingers.iter()).flat_map(|f| [(f, false), (f, true)]) {
            let f = solver(&finger.lengths, tab);
            let mut prev = f.solve(-0.2).unwrap();
            let n = 40_000;
            for k in 1..=n {
                let phi = -0.2 + (f.phi_max() + 0.4) * k as f64 / n as f64;
                let cur = f.solve(phi).unwrap();
                assert!(cur.theta >= prev.theta, "not monotonic at φ {phi}");
                assert!(cur.theta - prev.theta < 0.02, "jump of {} rad at φ {phi}", cur.theta - prev.theta);
                prev = cur;
            }
            assert!(prev.saturated && prev.theta == f.theta_max());
        }
    }

    fn solver(l: &PhalanxLengths, tabulated: bool) -> EqualAngleFinger {
        let f = EqualAngleFinger::new(l).unwrap();
        if tabulated { f.tabulated() } else { f }
    }

    #[test]
    fn table_guesses_are_close() {
        let hands = [HandModel::robot_default(), HandModel::human(0.19).unwrap()];
        for finger in hands.iter().flat_map(|h| h.fingers.iter()) {
            let plain = EqualAngleFinger::new(&finger.lengths).unwrap();
            let tab = plain.tabulated();
            let table = tab.table.as_ref().unwrap();
            let mut worst: f64 = 0.0;
            for k in 1..1000 {
                let phi = plain.phi_max() * k as f64 / 1000.0;
                let exact = plain.solve(phi).unwrap().theta;
                let guess = EqualAngleFinger::table_guess(table, phi / plain.phi_max());
                // Away from the last interval, where θ(s) has its largest derivatives.
                if phi < 0.99 * plain.phi_max() {
                    worst = worst.max((guess - exact).abs());
                }
                assert!((tab.solve(phi).unwrap().theta - exact).abs() < 1e-9);
            }
            assert!(worst < 1e-6, "worst guess error {worst} rad");
        }
    }

    /// Anatomical and robot-like link lengths, m: first link 15-80 mm, the others 30-100 % of it.
    fn finger_lengths() -> impl Strategy<Value = PhalanxLengths> {
        (0.015f64..0.08, 0.3f64..1.0, 0.3f64..1.0).prop_map(|(l1, r2, r3)| lengths(l1, r2 * l1, r3 * l1))
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

        #[test]
        fn phi_round_trip(l in finger_lengths(), tab in any::<bool>(), u in 0.0f64..=1.0) {
            let f = solver(&l, tab);
            let phi = u * f.phi_max();
            let got = f.solve(phi).unwrap();
            prop_assert!(!got.saturated);
            prop_assert!((0.0..=f.theta_max()).contains(&got.theta));
            prop_assert!((phi_fk(&l, got.theta) - phi).abs() <= 1e-12, "φ {} θ {}", phi, got.theta);
            prop_assert!((phi_fk(&l, got.theta) - got.phi_reached).abs() <= 1e-12);
        }

        #[test]
        fn equal_lengths_recover_the_pose(l in finger_lengths(), tab in any::<bool>(), u in 0.0f64..=1.0, spread in -0.4f64..0.4) {
            let f = solver(&l, tab);
            let theta = u * f.theta_max();
            let finger = FingerModel::new(1, [0.01, 0.04, -0.02], l, [0.0, 1.0, 0.1], [1.0, 0.0, 0.0]).unwrap();
            let tip = finger.fingertip([theta; 3], spread);
            let phi = phi_from_tip(&finger, tip).unwrap();
            let got = f.solve(phi).unwrap();
            // θ is ill-conditioned at the bound, where dφ/dθ vanishes: compare through φ there.
            let slope = (f.phi(theta + 1e-7) - f.phi(theta - 1e-7)) / 2e-7;
            if slope > 0.05 {
                prop_assert!((got.theta - theta).abs() <= 1e-10, "θ {} got {}", theta, got.theta);
            } else {
                prop_assert!((f.phi(got.theta) - f.phi(theta)).abs() <= 1e-12);
            }
        }

        #[test]
        fn monotonic_in_phi(l in finger_lengths(), tab in any::<bool>(), a in -0.5f64..3.5, b in -0.5f64..3.5) {
            let f = solver(&l, tab);
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            let (x, y) = (f.solve(lo).unwrap(), f.solve(hi).unwrap());
            prop_assert!(x.theta <= y.theta);
            prop_assert!(x.phi_reached <= y.phi_reached);
            prop_assert!((0.0..=f.theta_max()).contains(&y.theta));
        }

        #[test]
        fn continuous_in_phi(l in finger_lengths(), tab in any::<bool>(), u in 0.0f64..1.0) {
            let f = solver(&l, tab);
            let phi = u * f.phi_max();
            let h = 1e-7;
            let (x, y) = (f.solve(phi).unwrap(), f.solve(phi + h).unwrap());
            // θ(φ) has slope 1/φ'(θ) and a square-root end at the bound: a small step moves it little.
            prop_assert!(y.theta - x.theta <= 1e-3, "φ {} step {}", phi, y.theta - x.theta);
            prop_assert!(y.theta >= x.theta);
        }

        #[test]
        fn bounds_are_the_first_turning_point(l in finger_lengths(), tab in any::<bool>()) {
            let f = solver(&l, tab);
            prop_assert!(f.theta_max() > 0.5 && f.theta_max() < PI);
            prop_assert!(f.phi_max() <= PI + 1e-12);
            prop_assert!((phi_fk(&l, f.theta_max()) - f.phi_max()).abs() < 1e-9 || (f.phi_max() - PI).abs() < 1e-9);
            // Strictly increasing on a grid up to the bound.
            let mut prev = f.phi(0.0);
            for k in 1..=200 {
                let p = f.phi(f.theta_max() * k as f64 / 200.0);
                prop_assert!(p > prev);
                prev = p;
            }
        }
    }
}
