//! The analytic arm-angle solution of S-R-S chains (Shimizu et al. 2008) with exact feasible arm-angle intervals
//! (after Faria et al. 2018).
//!
//! With the chain in its spherical normal form (see [`crate::kinematics::srs`]), for a target pose:
//! 1. the wrist point W follows from the target; `x_sw = W − S`;
//! 2. the elbow angle θ₄ makes |SW| right: `K·cos θ₄ + L·sin θ₄ = m`, two roots (elbow branch `g₄ = ±1`);
//! 3. the shoulder rotation is `R_S(ψ) = Rot(u, ψ)·R°` with `u = x_sw/|x_sw|` and R° the member of that family
//!    whose elbow axis is horizontal (`u × z` direction), so `R_S(ψ) = A_s·sin ψ + B_s·cos ψ + C_s`;
//! 4. the wrist rotation follows: `N_W(ψ) = A_w·sin ψ + B_w·cos ψ + C_w`;
//! 5. in `N = Rz(θ₁)·Rx(π/2)·Rz(θ₂)·Rx(π/2)·Rz(θ₃)`: `θ₂ = g·acos(−N₃₃)`, `θ₁ = atan2(g·N₂₃, g·N₁₃)`,
//!    `θ₃ = atan2(−g·N₃₂, g·N₃₁)` (1-based indices, `g = ±1` the branch), the same for the wrist.
//!
//! So joints 1, 3, 5, 7 are tangent-type and 2, 6 cosine-type functions of ψ. A joint meets a limit where
//! `a·sin ψ + b·cos ψ + c = 0` (closed form); between consecutive roots it is either inside or outside its limits,
//! which one evaluation at the midpoint decides (this replaces Faria's crossing classification and handles the
//! ±π wrap of atan2 by construction). Intersecting the six joints' sets gives the feasible ψ set of a branch.

use nalgebra::{Matrix3, Vector3};

use super::redundancy;
use crate::{
    kinematics::{
        Chain, Tf,
        srs::{SrsGeometry, rows_to_mat},
    },
    limits::JointLimits,
};

use std::f64::consts::{PI, TAU};

/// Below this |sin| of a middle joint (or of the elbow angle from straight) a configuration is near a branch
/// boundary, where tracking tries the neighbouring branches too.
pub(crate) const NEAR: f64 = 0.25;

/// Below this |sin| (see [`NEAR`]) tracking's fast path leaves the solve to damped least squares and the
/// neighbouring branches.
const NEAR_FAST: f64 = 0.02;

/// How far (rad) a closed-form joint value may overshoot its limit by rounding and still count as inside (then
/// it is clamped onto the limit: a pose change of the same order, far below the 1e-9 acceptance).
const EDGE_SLACK: f64 = 1e-12;

/// Scan points of a cold solve per turn of ψ (at least 3 per arc).
const COLD_SCAN_PER_TURN: f64 = 8.0;

/// How many of a cold solve's best scan points are refined.
const COLD_REFINED: usize = 3;

/// Iterations of a cold solve's refinement ([`parabolic_max`]).
const COLD_REFINE_ITERS: u32 = 10;

/// A cold solve's scan point: branch bits, ψ and the bracket (lo, hi) of its refinement, rad.
type ScanPoint = (u8, f64, f64, f64);

/// Keeps the best entries (by their first field) in `top`, best first.
fn insert_top<T: Copy>(top: &mut [Option<(f64, T)>], item: (f64, T)) {
    let Some(pos) = top.iter().position(|t| t.is_none_or(|t| item.0 > t.0)) else { return };
    for i in (pos + 1..top.len()).rev() {
        top[i] = top[i - 1];
    }
    top[pos] = Some(item);
}

/// Scan points per turn of ψ of the search for the answer nearest a seed (a reconfiguration's goal).
const NEAREST_SCAN_PER_TURN: f64 = 16.0;

/// Most intervals an interval set holds.
const CAP: usize = 24;

/// A set of disjoint, sorted closed intervals within [−π, π].
#[derive(Debug, Clone, Copy)]
pub(crate) struct IntervalSet {
    n: usize,
    iv: [(f64, f64); CAP],
}

impl IntervalSet {
    const EMPTY: IntervalSet = IntervalSet { n: 0, iv: [(0.0, 0.0); CAP] };
    const FULL: IntervalSet = {
        let mut s = IntervalSet::EMPTY;
        s.n = 1;
        s.iv[0] = (-PI, PI);
        s
    };

    fn push(&mut self, lo: f64, hi: f64) {
        if hi <= lo {
            return;
        }
        if self.n > 0 && lo <= self.iv[self.n - 1].1 + 1e-15 {
            self.iv[self.n - 1].1 = self.iv[self.n - 1].1.max(hi);
            return;
        }
        if self.n < CAP {
            self.iv[self.n] = (lo, hi);
            self.n += 1;
        }
    }

    fn as_slice(&self) -> &[(f64, f64)] {
        &self.iv[..self.n]
    }

    fn is_empty(&self) -> bool {
        self.n == 0
    }

    fn intersect(&self, other: &IntervalSet) -> IntervalSet {
        let mut out = IntervalSet::EMPTY;
        let (a, b) = (self.as_slice(), other.as_slice());
        let (mut i, mut j) = (0, 0);
        while i < a.len() && j < b.len() {
            let lo = a[i].0.max(b[j].0);
            let hi = a[i].1.min(b[j].1);
            if hi > lo {
                out.push(lo, hi);
            }
            if a[i].1 < b[j].1 { i += 1 } else { j += 1 }
        }
        out
    }

    /// The set as arcs of the circle: intervals touching −π and π are joined into one arc `(lo, hi)` with
    /// `hi > π`. Returns the number of arcs written.
    fn arcs(&self, out: &mut [(f64, f64); CAP]) -> usize {
        let s = self.as_slice();
        if s.is_empty() {
            return 0;
        }
        if s.len() == 1 && s[0].0 <= -PI && s[0].1 >= PI {
            out[0] = (-PI, PI);
            return 1;
        }
        let wrap = s.len() > 1 && s[0].0 <= -PI && s[s.len() - 1].1 >= PI;
        let mut k = 0;
        let range = if wrap { &s[1..s.len() - 1] } else { s };
        for iv in range {
            out[k] = *iv;
            k += 1;
        }
        if wrap {
            out[k] = (s[s.len() - 1].0, s[0].1 + TAU);
            k += 1;
        }
        k
    }
}

/// `x` wrapped into `[center − π, center + π)`.
#[inline]
fn wrap(x: f64, center: f64) -> f64 {
    let d = x - center;
    if (-PI..PI).contains(&d) { x } else { x - TAU * ((d + PI) / TAU).floor() }
}

/// Coefficients `(a, b, c)` of `a·sin ψ + b·cos ψ + c`.
type Trig = [f64; 3];

#[inline]
fn trig(t: &Trig, s: f64, c: f64) -> f64 {
    t[0] * s + t[1] * c + t[2]
}

/// The roots in [−π, π) of `a·sin ψ + b·cos ψ + c = 0`.
fn trig_roots(a: f64, b: f64, c: f64, out: &mut [f64; 8], n: &mut usize) {
    let r = a.hypot(b);
    // NaN coefficients fall through to "no root" as well.
    if r.is_nan() || r <= 1e-14 {
        return;
    }
    let k = -c / r;
    if k.is_nan() || k.abs() > 1.0 {
        return;
    }
    let delta = a.atan2(b);
    let alpha = k.acos();
    for psi in [delta + alpha, delta - alpha] {
        if *n < out.len() {
            out[*n] = wrap(psi, 0.0);
            *n += 1;
        }
    }
}

/// One joint as a function of the arm angle.
#[derive(Debug, Clone, Copy)]
enum JointFn {
    /// `θ = atan2(num(ψ), den(ψ))`.
    Tan { num: Trig, den: Trig },
    /// `θ = g·acos(f(ψ))`.
    Cos { f: Trig, g: f64 },
}

impl JointFn {
    #[inline]
    fn theta(&self, s: f64, c: f64) -> f64 {
        match self {
            JointFn::Tan { num, den } => trig(num, s, c).atan2(trig(den, s, c)),
            JointFn::Cos { f, g } => g * trig(f, s, c).clamp(-1.0, 1.0).acos(),
        }
    }

    /// θ and dθ/dψ at (sin ψ, cos ψ) (the derivative of a cosine-type joint is capped where it is singular).
    #[inline]
    fn theta_d(&self, s: f64, c: f64) -> (f64, f64) {
        match self {
            JointFn::Tan { num, den } => {
                let (n, d) = (trig(num, s, c), trig(den, s, c));
                let (dn, dd) = (num[0] * c - num[1] * s, den[0] * c - den[1] * s);
                (n.atan2(d), (dn * d - n * dd) / (n * n + d * d).max(1e-300))
            }
            JointFn::Cos { f, g } => {
                let v = trig(f, s, c).clamp(-1.0, 1.0);
                let dv = f[0] * c - f[1] * s;
                (g * v.acos(), -g * dv / (1.0 - v * v).max(1e-24).sqrt())
            }
        }
    }
}

/// A joint's position in the normal form: `q = wrap(θ − shift)` and its limits.
#[derive(Debug, Clone, Copy)]
struct JointMap {
    shift: f64,
    lim: JointLimits,
    /// Sine and cosine of the limits in the normal form (`min + shift`, `max + shift`).
    lim_sc: [(f64, f64); 2],
    /// Whether the range covers the whole circle (then the joint never restricts ψ).
    free: bool,
}

impl JointMap {
    #[inline]
    fn q(&self, theta: f64) -> f64 {
        wrap(theta - self.shift, self.lim.mid())
    }

    #[inline]
    fn ok(&self, q: f64) -> bool {
        self.lim.contains(q)
    }

    /// The ψ set where this joint is inside its limits.
    fn feasible(&self, f: &JointFn) -> IntervalSet {
        if self.free {
            return IntervalSet::FULL;
        }
        let mut roots = [0.0; 8];
        let mut n = 0;
        for (sl, cl) in self.lim_sc {
            match f {
                JointFn::Tan { num, den } => trig_roots(
                    num[0] * cl - den[0] * sl,
                    num[1] * cl - den[1] * sl,
                    num[2] * cl - den[2] * sl,
                    &mut roots,
                    &mut n,
                ),
                JointFn::Cos { f, .. } => trig_roots(f[0], f[1], f[2] - cl, &mut roots, &mut n),
            }
        }
        let mut out = IntervalSet::EMPTY;
        if n == 0 {
            return if self.ok(self.q(f.theta(0.0, 1.0))) { IntervalSet::FULL } else { out };
        }
        let roots = &mut roots[..n];
        roots.sort_unstable_by(f64::total_cmp);
        // Arcs between consecutive roots, the last one wrapping around.
        let mut wrapped: Option<(f64, f64)> = None;
        for k in 0..n {
            let lo = roots[k];
            let hi = if k + 1 < n { roots[k + 1] } else { roots[0] + TAU };
            if hi - lo < 1e-15 {
                continue;
            }
            let mid = 0.5 * (lo + hi);
            let (s, c) = mid.sin_cos();
            if !self.ok(self.q(f.theta(s, c))) {
                continue;
            }
            if hi > PI {
                wrapped = Some((lo, hi - TAU));
            } else {
                out.push(lo, hi);
            }
        }
        if let Some((lo, hi)) = wrapped {
            // Split the arc across ±π into [−π, hi] and [lo, π].
            let mut with_head = IntervalSet::EMPTY;
            with_head.push(-PI, hi);
            for &(a, b) in out.as_slice() {
                with_head.push(a, b);
            }
            with_head.push(lo, PI);
            out = with_head;
        }
        out
    }
}

/// The per-target model of one elbow branch.
#[derive(Debug, Clone, Copy)]
struct ElbowModel {
    q4: f64,
    /// `R_S(ψ) = a_s·sin ψ + b_s·cos ψ + c_s`.
    a_s: Matrix3<f64>,
    b_s: Matrix3<f64>,
    c_s: Matrix3<f64>,
    /// `N_W(ψ) = a_w·sin ψ + b_w·cos ψ + c_w`.
    a_w: Matrix3<f64>,
    b_w: Matrix3<f64>,
    c_w: Matrix3<f64>,
}

#[inline]
fn entry(a: &Matrix3<f64>, b: &Matrix3<f64>, c: &Matrix3<f64>, r: usize, k: usize, scale: f64) -> Trig {
    [a[(r, k)] * scale, b[(r, k)] * scale, c[(r, k)] * scale]
}

/// The six ψ-dependent joints (1, 2, 3, 5, 6, 7) of a spherical triple `N(ψ)` with branch sign `g`.
fn spherical(a: &Matrix3<f64>, b: &Matrix3<f64>, c: &Matrix3<f64>, g: f64) -> [JointFn; 3] {
    [
        JointFn::Tan { num: entry(a, b, c, 1, 2, g), den: entry(a, b, c, 0, 2, g) },
        JointFn::Cos { f: entry(a, b, c, 2, 2, -1.0), g },
        JointFn::Tan { num: entry(a, b, c, 2, 1, -g), den: entry(a, b, c, 2, 0, g) },
    ]
}

/// An analytic answer.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AnalyticSolution {
    pub q: [f64; 7],
    pub branch: u8,
    pub psi: f64,
}

/// The analytic solver of one S-R-S chain.
#[derive(Debug, Clone)]
pub(crate) struct Analytic {
    pre_inv: Tf,
    post_inv: Tf,
    s1: Vector3<f64>,
    s3: Vector3<f64>,
    p4: Tf,
    a_elbow: Vector3<f64>,
    w4: Vector3<f64>,
    w7: Vector3<f64>,
    c5: Matrix3<f64>,
    /// Joint maps of joints 1..7 (index 3 the elbow).
    maps: [JointMap; 7],
}

/// `[v]×`.
#[inline]
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// A rotation taking unit vector `a` to unit vector `b`.
fn rotation_between(a: &Vector3<f64>, b: &Vector3<f64>) -> Matrix3<f64> {
    let v = a.cross(b);
    let c = a.dot(b);
    if c > -1.0 + 1e-9 {
        let k = skew(&v);
        Matrix3::identity() + k + k * k * (1.0 / (1.0 + c))
    } else {
        // Antiparallel: a half turn about any axis perpendicular to a.
        let mut p = a.cross(&Vector3::x());
        if p.norm() < 1e-6 {
            p = a.cross(&Vector3::y());
        }
        let p = p.normalize();
        2.0 * p * p.transpose() - Matrix3::identity()
    }
}

#[inline]
fn frob(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    a.component_mul(b).sum()
}

/// `Rz(θ₁)·Rx(π/2)·Rz(θ₂)·Rx(π/2)·Rz(θ₃)`.
fn spherical_rotation(t1: f64, t2: f64, t3: f64) -> Matrix3<f64> {
    use crate::kinematics::{rot_x, rot_z};
    let x = rot_x(std::f64::consts::FRAC_PI_2);
    rot_z(t1) * x * rot_z(t2) * x * rot_z(t3)
}

impl Analytic {
    pub fn new(chain: &Chain) -> Option<Analytic> {
        let g = SrsGeometry::detect(chain)?;
        let maps = std::array::from_fn(|i| {
            let lim = *chain.joint_limits(i);
            let lim_sc = [(lim.min + g.shift[i]).sin_cos(), (lim.max + g.shift[i]).sin_cos()];
            JointMap { shift: g.shift[i], lim, lim_sc, free: lim.max - lim.min >= TAU }
        });
        Some(Analytic {
            pre_inv: g.pre_inv.into(),
            post_inv: g.post_inv.into(),
            s1: g.s1.into(),
            s3: g.s3.into(),
            p4: g.p4.into(),
            a_elbow: g.a_elbow.into(),
            w4: g.w4.into(),
            w7: g.w7.into(),
            c5: rows_to_mat(&g.c5),
            maps,
        })
    }

    /// The elbow model for branch `g4`, or `None` when |SW| cannot be reached by the elbow (out of reach) or the
    /// elbow angle is outside its limits.
    fn elbow(&self, rd: &Matrix3<f64>, x_sw: &Vector3<f64>, g4: f64, check_limits: bool) -> Option<ElbowModel> {
        let (a, b) = (&self.a_elbow, &self.w4);
        let kk = a.x * b.x + a.y * b.y;
        let ll = a.y * b.x - a.x * b.y;
        let m = 0.5 * (a.norm_squared() + b.norm_squared() - x_sw.norm_squared()) - a.z * b.z;
        let rho = kk.hypot(ll);
        let ratio = m / rho;
        if ratio.is_nan() || ratio.abs() > 1.0 {
            return None;
        }
        let theta4 = ll.atan2(kk) + g4 * ratio.acos();
        let map4 = &self.maps[3];
        let q4 = map4.q(theta4);
        if check_limits && !map4.ok(q4) {
            return None;
        }
        let r4 = self.p4.r * crate::kinematics::rot_z(theta4);
        let d3 = self.p4.p + r4 * self.w4 - self.s3;
        let r = x_sw.norm();
        let u = x_sw / r;
        let r_any = rotation_between(&(d3 / d3.norm()), &u);
        // The elbow axis (joint 4's z axis) in frame 1−, made perpendicular to u.
        let mut axis = r_any * self.p4.r.column(2);
        axis -= u * axis.dot(&u);
        if axis.norm() < 1e-9 {
            axis = r_any * self.p4.r.column(0);
            axis -= u * axis.dot(&u);
        }
        let mut reference = Vector3::z().cross(&u);
        if reference.norm() < 1e-9 {
            reference = Vector3::x().cross(&u);
        }
        let psi_any = u.dot(&reference.cross(&axis)).atan2(reference.dot(&axis));
        let k = skew(&u);
        let rot_back = Matrix3::identity() - psi_any.sin() * k + (1.0 - psi_any.cos()) * k * k;
        let r0 = rot_back * r_any;
        let a_s = k * r0;
        let b_s = -(k * k) * r0;
        let c_s = u * u.transpose() * r0;
        let m_w = self.c5.transpose() * r4.transpose();
        let a_w = m_w * a_s.transpose() * rd;
        let b_w = m_w * b_s.transpose() * rd;
        let c_w = m_w * c_s.transpose() * rd;
        Some(ElbowModel { q4, a_s, b_s, c_s, a_w, b_w, c_w })
    }

    /// The six ψ-dependent joints of a branch.
    fn joints(el: &ElbowModel, g2: f64, g6: f64) -> [JointFn; 6] {
        let s = spherical(&el.a_s, &el.b_s, &el.c_s, g2);
        let w = spherical(&el.a_w, &el.b_w, &el.c_w, g6);
        [s[0], s[1], s[2], w[0], w[1], w[2]]
    }

    const JOINT_INDEX: [usize; 6] = [0, 1, 2, 4, 5, 6];

    fn feasible(&self, fns: &[JointFn; 6]) -> IntervalSet {
        self.feasible_of(fns, 0..6)
    }

    /// The feasible ψ set of the joints `range` of `fns` (0..3 the shoulder's, 3..6 the wrist's).
    fn feasible_of(&self, fns: &[JointFn; 6], range: std::ops::Range<usize>) -> IntervalSet {
        let mut set = IntervalSet::FULL;
        for k in range {
            set = set.intersect(&self.maps[Self::JOINT_INDEX[k]].feasible(&fns[k]));
            if set.is_empty() {
                break;
            }
        }
        set
    }

    fn eval(&self, el: &ElbowModel, fns: &[JointFn; 6], psi: f64) -> [f64; 7] {
        let (s, c) = psi.sin_cos();
        let mut q = [0.0; 7];
        q[3] = el.q4;
        for (f, &j) in fns.iter().zip(&Self::JOINT_INDEX) {
            q[j] = self.maps[j].q(f.theta(s, c));
        }
        q
    }

    /// The joints at arm angle `psi` and their derivatives by ψ (the elbow's is 0).
    fn eval_d(&self, el: &ElbowModel, fns: &[JointFn; 6], psi: f64) -> ([f64; 7], [f64; 7]) {
        let (s, c) = psi.sin_cos();
        let (mut q, mut dq) = ([0.0; 7], [0.0; 7]);
        q[3] = el.q4;
        for (f, &j) in fns.iter().zip(&Self::JOINT_INDEX) {
            let (t, d) = f.theta_d(s, c);
            q[j] = self.maps[j].q(t);
            dq[j] = d;
        }
        (q, dq)
    }

    #[cfg(test)]
    fn within(&self, q: &[f64; 7]) -> bool {
        q.iter().zip(&self.maps).all(|(v, m)| v.is_finite() && m.ok(*v))
    }

    /// Whether `q` is inside the limits up to [`EDGE_SLACK`]; if so, the joints that overshoot by rounding are
    /// clamped onto their limits. At an end of a feasible arc a joint sits exactly at its limit, and its
    /// closed-form value there can overshoot by an ulp: without this an answer riding a shrinking arc's end would
    /// be rejected, and tracking would jump to another branch.
    fn fit(&self, q: &mut [f64; 7]) -> bool {
        for (v, m) in q.iter_mut().zip(&self.maps) {
            if !v.is_finite() || *v < m.lim.min - EDGE_SLACK || *v > m.lim.max + EDGE_SLACK {
                return false;
            }
            *v = v.clamp(m.lim.min, m.lim.max);
        }
        true
    }

    /// Tracking without redundancy resolution (the tests' reference): the answer nearest the seed, kept `margin`
    /// inside its feasible interval by at most `push` rad. `None` when no in-limit analytic solution exists.
    #[cfg(test)]
    pub fn solve(&self, target: &Tf, seed: &[f64], margin: f64, push: f64) -> Option<AnalyticSolution> {
        let (td, x_sw) = self.normal_target(target)?;
        let elbows = [self.elbow(&td.r, &x_sw, 1.0, true), self.elbow(&td.r, &x_sw, -1.0, true)];
        if let Some((sol, _)) = self.track(&elbows, seed, margin, push) {
            return Some(sol);
        }
        self.best(&elbows, seed)
    }

    /// The flange-side target in the normal form's frame and its shoulder-to-wrist vector, or `None` when the
    /// target is degenerate (the wrist on the shoulder, or not finite).
    fn normal_target(&self, target: &Tf) -> Option<(Tf, Vector3<f64>)> {
        let td = self.pre_inv.mul(target).mul(&self.post_inv);
        let x_sw = td.transform_point(&self.w7) - self.s1;
        let r = x_sw.norm();
        if r.is_nan() || r <= 1e-9 {
            return None;
        }
        Some((td, x_sw))
    }

    /// |sin| of the closed-form singular angles at `q`: the shoulder's and the wrist's middle joints in the
    /// spherical normal form (0 at a shoulder or wrist singularity).
    pub fn singular_sins(&self, q: &[f64]) -> [f64; 2] {
        let th = |i: usize| q[i] + self.maps[i].shift;
        [th(1).sin().abs(), th(5).sin().abs()]
    }

    /// Tracking with redundancy resolution: the continuous answer from `seed` (its branch, or a neighbouring one
    /// near a branch boundary, at the arm angle whose joints are nearest the seed), then the arm angle moved along
    /// its feasible arc towards the best of `score`. With `rest` (the target has not moved since the last solve)
    /// the goal is the arc's best by a global search, kept in `rest` as (branch, ψ) and reused while the target
    /// stays: so a still target's resting configuration does not depend on the way there.
    /// - Without a control loop (`motion` `None`): one [`redundancy::step_towards_best`] (at most `rate` rad of
    ///   ψ, and each joint by at most its `caps` entry, rad).
    /// - In a control loop (`motion`: the parameter's state and the joints' budget): ψ follows a jerk-limited
    ///   profile towards the goal ([`redundancy::profile_step`]; a moving target's goal is the local best
    ///   [`redundancy::local_best`]), at most `rate` rad per solve, and lands on a still target's goal exactly;
    ///   a still target's solve starts from the last answer's ψ itself. The new state is returned with the answer.
    ///
    /// `None` when the seed's branches have no in-limit answer.
    #[allow(clippy::too_many_arguments)]
    pub fn track_redundant(
        &self,
        target: &Tf,
        seed: &[f64],
        rate: f64,
        caps: &[f64; 7],
        score: impl Fn(&[f64; 7]) -> f64,
        rest: Option<&mut Option<(u8, f64)>>,
        motion: Option<(&redundancy::Motion, &redundancy::Budget)>,
    ) -> Option<(AnalyticSolution, Option<redundancy::Motion>)> {
        let (td, x_sw) = self.normal_target(target)?;
        let elbows = [self.elbow(&td.r, &x_sw, 1.0, true), self.elbow(&td.r, &x_sw, -1.0, true)];
        let (mut cont, set) = self.track(&elbows, seed, 0.0, 0.0)?;
        if rate <= 0.0 {
            return Some((cont, None));
        }
        let sign = |bit: u8| if cont.branch & bit != 0 { -1.0 } else { 1.0 };
        let el = elbows[if sign(2) > 0.0 { 0 } else { 1 }].as_ref()?;
        let fns = Self::joints(el, sign(1), sign(4));
        // A still target in a control loop: the last answer's own arm angle, when the continuation is (up to
        // rounding) that answer.
        if let (Some(_), Some((m, _))) = (&rest, motion)
            && let Some((b, psi)) = m.last
            && b == cont.branch
            && wrap(psi - cont.psi, 0.0).abs() < 1e-6
        {
            let mut q = self.eval(el, &fns, psi);
            if self.fit(&mut q) {
                cont = AnalyticSolution { q, branch: b, psi };
            }
        }
        let mut arcs = [(0.0, 0.0); CAP];
        let n = set.arcs(&mut arcs);
        let (lo, hi, t) = arcs[..n].iter().find_map(|&(lo, hi)| {
            if hi - lo >= TAU - 1e-12 {
                return Some((cont.psi - PI + 1e-9, cont.psi + PI - 1e-9, cont.psi));
            }
            let t = wrap(cont.psi, 0.5 * (lo + hi));
            (t >= lo - 1e-12 && t <= hi + 1e-12).then_some((lo, hi, t.clamp(lo, hi)))
        })?;
        let f = |p: f64| score(&self.eval(el, &fns, p));
        let still = rest.is_some();
        let goal = match rest {
            // A still target: the arc's best found once (a global search), then approached and landed on exactly.
            Some(goal) => {
                let best = match *goal {
                    Some((b, g)) if b == cont.branch && (lo..=hi).contains(&wrap(g, 0.5 * (lo + hi))) => {
                        wrap(g, 0.5 * (lo + hi))
                    }
                    _ => {
                        let (g, _) = redundancy::arc_best(lo, hi, f);
                        *goal = Some((cont.branch, wrap(g, 0.0)));
                        g
                    }
                };
                Some(if hi - lo >= TAU - 1e-9 { wrap(best, t) } else { best })
            }
            None => None,
        };
        if let Some((m, budget)) = motion {
            let goal = goal.unwrap_or_else(|| redundancy::local_best(t, lo, hi, 4.0 * rate, f));
            let (_, dq) = self.eval_d(el, &fns, t);
            let (p, vel, acc) = redundancy::profile_step(t, m, goal, &dq, budget);
            let next = t + (p.clamp(lo, hi) - t).clamp(-rate, rate);
            let free = next == p;
            let state = |psi: f64, vel: f64, acc: f64| {
                Some(redundancy::Motion { vel, acc, last: Some((cont.branch, wrap(psi, 0.0))) })
            };
            if next == t {
                return Some((cont, state(cont.psi, if free { vel } else { 0.0 }, if free { acc } else { 0.0 })));
            }
            let mut q = self.eval(el, &fns, next);
            if !self.fit(&mut q) {
                return Some((cont, state(cont.psi, 0.0, 0.0)));
            }
            let (vel, acc) = if free { (vel, acc) } else { (0.0, 0.0) };
            let psi = if still && next == goal { wrap(goal, 0.0) } else { wrap(next, 0.0) };
            return Some((AnalyticSolution { q, branch: cont.branch, psi }, state(psi, vel, acc)));
        }
        let mut next = match goal {
            Some(best) => t + (best - t).clamp(-rate, rate),
            None => redundancy::step_towards_best(t, lo, hi, rate, f),
        };
        for _ in 0..4 {
            if next == t {
                return Some((cont, None));
            }
            let mut q = self.eval(el, &fns, next);
            let moved = self_motion_ratio(&q, &cont.q, caps);
            if moved <= 1.0 {
                if !self.fit(&mut q) {
                    return Some((cont, None));
                }
                return Some((AnalyticSolution { q, branch: cont.branch, psi: wrap(next, 0.0) }, None));
            }
            next = t + (next - t) * 0.9 / moved;
        }
        Some((cont, None))
    }

    /// Tracking's fast path, away from every branch boundary: the seed's own branch at the arm angle whose joints
    /// are nearest the seed (the seed's shoulder rotation, then one Gauss-Newton step on the joint step weighted by
    /// `weights`), then one self-motion step of ψ towards the best of `score` (at most `rate` rad of ψ, each joint at
    /// most its `caps` entry, rad). No feasible set is computed: the answer is checked against the limits instead.
    /// Also returns whether the seed is near a branch boundary (then no self-motion step is taken). `None` very
    /// near a shoulder, elbow or wrist singularity, when the elbow cannot reach, when the answer is outside
    /// the limits, or when ψ is within a finite-difference step of an end of its arc (the caller's slower path
    /// knows the arc then).
    pub fn track_fast(
        &self,
        target: &Tf,
        seed: &[f64],
        weights: &[f64; 7],
        rate: f64,
        caps: &[f64; 7],
        score: impl Fn(&[f64; 7]) -> f64,
    ) -> Option<(AnalyticSolution, bool)> {
        let ([g2, g4, g6], near, r_seed) = self.seed_branch(seed);
        if near.iter().any(|n| *n < NEAR_FAST) {
            return None;
        }
        // Near a branch boundary no self-motion: the branch it would choose can end while the path crosses over.
        let boundary = near.iter().any(|n| *n < NEAR);
        let rate = if boundary { 0.0 } else { rate };
        let (td, x_sw) = self.normal_target(target)?;
        let el = self.elbow(&td.r, &x_sw, g4, true)?;
        let fns = Self::joints(&el, g2, g6);
        let mut psi = frob(&r_seed, &el.a_s).atan2(frob(&r_seed, &el.b_s));
        let (q, dq) = self.eval_d(&el, &fns, psi);
        let (mut num, mut den) = (0.0, 0.0);
        for j in 0..7 {
            num += weights[j] * (q[j] - seed[j]) * dq[j];
            den += weights[j] * dq[j] * dq[j];
        }
        if den > 0.0 && num.is_finite() {
            psi -= (num / den).clamp(-0.1, 0.1);
        }
        let f = |p: f64| {
            let mut q = self.eval(&el, &fns, p);
            if self.fit(&mut q) { score(&q) } else { f64::NEG_INFINITY }
        };
        let mut q = self.eval(&el, &fns, psi);
        let inside = self.fit(&mut q);
        // The self-motion step without the arc, when ψ is not within a finite-difference step of its ends.
        let mut next = if inside { redundancy::step_towards_best_local(psi, rate, f) } else { None };
        if next.is_none() {
            // At (or past) an end of the arc: the arc, ψ moved onto it, and the step inside it.
            let set = self.feasible(&fns);
            psi = nearest_inside(&set, psi, 0.0, 0.0)?;
            q = self.eval(&el, &fns, psi);
            if !self.fit(&mut q) {
                return None;
            }
            let (lo, hi) = arc_of(&set, psi)?;
            let t = wrap(psi, 0.5 * (lo + hi)).clamp(lo, hi);
            next = Some(psi + (redundancy::step_towards_best(t, lo, hi, rate, f) - t));
        }
        let branch = branch_bits(g2, g4, g6);
        let cont = AnalyticSolution { q, branch, psi: wrap(psi, 0.0) };
        let mut next = next.unwrap_or(psi);
        for _ in 0..4 {
            if next == psi {
                return Some((cont, boundary));
            }
            let mut q = self.eval(&el, &fns, next);
            let moved = self_motion_ratio(&q, &cont.q, caps);
            if moved <= 1.0 {
                if !self.fit(&mut q) {
                    return Some((cont, boundary));
                }
                return Some((AnalyticSolution { q, branch, psi: wrap(next, 0.0) }, boundary));
            }
            next = psi + (next - psi) * 0.9 / moved;
        }
        Some((cont, boundary))
    }

    /// A cold solve by the objective: over every branch and every arc of its feasible set, the arm angle with the
    /// largest `score`. Every arc is scanned coarsely (about 8 points per turn of ψ, at least 3 per arc), and only
    /// the [`COLD_REFINED`] best points are refined by a golden-section search within a scan step of them. `None`
    /// when no in-limit solution exists.
    pub fn cold_best(&self, target: &Tf, score: impl Fn(&[f64; 7]) -> f64) -> Option<AnalyticSolution> {
        let (td, x_sw) = self.normal_target(target)?;
        let elbows = [self.elbow(&td.r, &x_sw, 1.0, true), self.elbow(&td.r, &x_sw, -1.0, true)];
        // The best scan points: (value, branch, ψ, bracket lo, bracket hi), best first.
        let mut top: [Option<(f64, ScanPoint)>; COLD_REFINED] = [None; COLD_REFINED];
        let mut arcs = [(0.0, 0.0); CAP];
        // The shoulder's joints depend on the elbow and the shoulder's sign only, the wrist's on the elbow and the
        // wrist's sign: their feasible sets per (elbow, sign), [side][elbow][sign], intersected per branch.
        let mut half = [[[IntervalSet::EMPTY; 2]; 2]; 2];
        for (e, el) in elbows.iter().enumerate() {
            let Some(el) = el.as_ref() else { continue };
            for (k, g) in [1.0, -1.0].into_iter().enumerate() {
                let fns = Self::joints(el, g, g);
                half[0][e][k] = self.feasible_of(&fns, 0..3);
                half[1][e][k] = self.feasible_of(&fns, 3..6);
            }
        }
        for branch in 0..8u8 {
            let sign = |bit: u8| if branch & bit != 0 { -1.0 } else { 1.0 };
            let e = (branch >> 1 & 1) as usize;
            let Some(el) = elbows[e].as_ref() else { continue };
            let fns = Self::joints(el, sign(1), sign(4));
            let set = half[0][e][(branch & 1) as usize].intersect(&half[1][e][(branch >> 2 & 1) as usize]);
            let n = set.arcs(&mut arcs);
            for &(lo, hi) in &arcs[..n] {
                let width = hi - lo;
                let k = ((width / TAU * COLD_SCAN_PER_TURN).ceil() as usize).max(3);
                let h = width / k as f64;
                for j in 0..k {
                    let p = lo + (j as f64 + 0.5) * h;
                    let mut q = self.eval(el, &fns, p);
                    if !self.fit(&mut q) {
                        continue;
                    }
                    let v = score(&q);
                    insert_top(&mut top, (v, (branch, p, (p - h).max(lo), (p + h).min(hi))));
                }
            }
        }
        let mut best: Option<(f64, AnalyticSolution)> = None;
        for &(v0, (branch, p0, lo, hi)) in top.iter().flatten() {
            let sign = |bit: u8| if branch & bit != 0 { -1.0 } else { 1.0 };
            let Some(el) = elbows[(branch >> 1 & 1) as usize].as_ref() else { continue };
            let fns = Self::joints(el, sign(1), sign(4));
            let value = |p: f64| {
                let mut q = self.eval(el, &fns, p);
                if self.fit(&mut q) { score(&q) } else { f64::NEG_INFINITY }
            };
            let (p, v) = parabolic_max(lo, p0, hi, v0, COLD_REFINE_ITERS, value);
            let (p, v) = if v > v0 { (p, v) } else { (p0, v0) };
            if best.as_ref().is_none_or(|(bv, _)| v > *bv) {
                let mut q = self.eval(el, &fns, p);
                if self.fit(&mut q) {
                    best = Some((v, AnalyticSolution { q, branch, psi: wrap(p, 0.0) }));
                }
            }
        }
        best.map(|(_, s)| s)
    }

    /// Over every branch, the in-limit answer nearest the seed in the largest joint change (the reconfiguration's
    /// goal when the seed's branch has ended). `None` when no in-limit solution exists.
    pub fn nearest(&self, target: &Tf, seed: &[f64]) -> Option<AnalyticSolution> {
        let (td, x_sw) = self.normal_target(target)?;
        let elbows = [self.elbow(&td.r, &x_sw, 1.0, true), self.elbow(&td.r, &x_sw, -1.0, true)];
        self.best(&elbows, seed)
    }

    /// The in-limit solutions for `target` (world frame) with joint 7 at `q7`, every branch: joint 7 is a
    /// tangent-type function of ψ, so `θ₇(ψ) = q7 + shift` is `a·sin ψ + b·cos ψ + c = 0` (two roots per branch,
    /// the spurious half-turn ones dropped). `visit` gets each with its branch bits and arm angle (rad) and returns
    /// true to stop; returns whether it stopped.
    fn for_last_joint(
        &self,
        target: &Tf,
        q7: f64,
        seed: &[f64],
        mut visit: impl FnMut(&[f64; 7], u8, f64) -> bool,
    ) -> bool {
        const ORDER: [u8; 8] = [0, 1, 4, 2, 5, 3, 6, 7];
        let Some((td, x_sw)) = self.normal_target(target) else { return false };
        let ([g2, g4, g6], _, _) = self.seed_branch(seed);
        let mut elbows: [Option<Option<ElbowModel>>; 2] = [None, None];
        let (sl, cl) = (q7 + self.maps[6].shift).sin_cos();
        for flip in ORDER {
            let f = |g: f64, bit: u8| if flip & bit != 0 { -g } else { g };
            let (b2, b4, b6) = (f(g2, 1), f(g4, 2), f(g6, 4));
            let ei = if b4 > 0.0 { 0 } else { 1 };
            let el = elbows[ei].get_or_insert_with(|| self.elbow(&td.r, &x_sw, b4, true));
            let Some(el) = el.as_ref() else { continue };
            let fns = Self::joints(el, b2, b6);
            let mut roots = [0.0; 8];
            let n = Self::last_joint_roots(&fns, sl, cl, &mut roots);
            for &psi in &roots[..n] {
                let mut q = self.eval(el, &fns, psi);
                if (q[6] - q7).abs() < 1e-6 && self.fit(&mut q) && visit(&q, branch_bits(b2, b4, b6), psi) {
                    return true;
                }
            }
        }
        false
    }

    /// The arm angles (rad) where joint 7's closed form `atan2(num, den)` has the angle whose sine and cosine are
    /// `sl`, `cl` (its half-turn twins included; the caller drops them). Returns how many were written.
    fn last_joint_roots(fns: &[JointFn; 6], sl: f64, cl: f64, roots: &mut [f64; 8]) -> usize {
        let JointFn::Tan { num, den } = fns[5] else { return 0 };
        let mut n = 0;
        trig_roots(num[0] * cl - den[0] * sl, num[1] * cl - den[1] * sl, num[2] * cl - den[2] * sl, roots, &mut n);
        n
    }

    /// The joints of branch `branch` for `target` with joint 7 at `q7`: of the (at most two) arm angles that give
    /// it, the one nearest `psi_ref`. Limits not checked; `None` when the elbow cannot reach or no arm angle gives
    /// that q7.
    fn at_last_joint(&self, target: &Tf, q7: f64, branch: u8, psi_ref: f64) -> Option<([f64; 7], f64)> {
        let sign = |bit: u8| if branch & bit != 0 { -1.0 } else { 1.0 };
        let (td, x_sw) = self.normal_target(target)?;
        let el = self.elbow(&td.r, &x_sw, sign(2), false)?;
        let fns = Self::joints(&el, sign(1), sign(4));
        let (sl, cl) = (q7 + self.maps[6].shift).sin_cos();
        let mut roots = [0.0; 8];
        let n = Self::last_joint_roots(&fns, sl, cl, &mut roots);
        let mut best: Option<(f64, [f64; 7], f64)> = None;
        for &psi in &roots[..n] {
            let q = self.eval(&el, &fns, psi);
            let d = wrap(psi - psi_ref, 0.0).abs();
            if (q[6] - q7).abs() < 1e-6 && best.as_ref().is_none_or(|b| d < b.0) {
                best = Some((d, q, psi));
            }
        }
        best.map(|(_, q, psi)| (q, psi))
    }

    /// The closed-form joints of one branch (see [`crate::ik::IkSolution::branch`]) at one arm angle, limits not
    /// checked; `None` when the elbow cannot reach.
    #[cfg(test)]
    pub fn solve_at(&self, target: &Tf, branch: u8, psi: f64) -> Option<[f64; 7]> {
        let sign = |bit: u8| if branch & bit != 0 { -1.0 } else { 1.0 };
        let td = self.pre_inv.mul(target).mul(&self.post_inv);
        let x_sw = td.transform_point(&self.w7) - self.s1;
        let el = self.elbow(&td.r, &x_sw, sign(2), false)?;
        Some(self.eval(&el, &Self::joints(&el, sign(1), sign(4)), psi))
    }

    /// The feasible arm-angle set of one branch for `target` (arcs of the circle, rad); empty when the elbow
    /// cannot reach.
    #[cfg(test)]
    pub fn feasible_arcs(&self, target: &Tf, branch: u8) -> Vec<(f64, f64)> {
        let sign = |bit: u8| if branch & bit != 0 { -1.0 } else { 1.0 };
        let td = self.pre_inv.mul(target).mul(&self.post_inv);
        let x_sw = td.transform_point(&self.w7) - self.s1;
        let Some(el) = self.elbow(&td.r, &x_sw, sign(2), true) else { return Vec::new() };
        let set = self.feasible(&Self::joints(&el, sign(1), sign(4)));
        let mut arcs = [(0.0, 0.0); CAP];
        let n = set.arcs(&mut arcs);
        arcs[..n].to_vec()
    }

    /// The previous rule for a reconfiguration's goal (the tests' reference): over every branch, the answer at the
    /// arm angle nearest the seed's shoulder rotation (moved into the feasible set), the nearest of those.
    #[cfg(test)]
    pub fn nearest_by_rotation(&self, target: &Tf, seed: &[f64]) -> Option<[f64; 7]> {
        let (td, x_sw) = self.normal_target(target)?;
        let r_seed = self.seed_branch(seed).2;
        let mut best: Option<(f64, [f64; 7])> = None;
        for branch in 0..8u8 {
            let sign = |bit: u8| if branch & bit != 0 { -1.0 } else { 1.0 };
            let Some(el) = self.elbow(&td.r, &x_sw, sign(2), true) else { continue };
            let fns = Self::joints(&el, sign(1), sign(4));
            let psi_star = frob(&r_seed, &el.a_s).atan2(frob(&r_seed, &el.b_s));
            let Some(psi) = nearest_inside(&self.feasible(&fns), psi_star, 0.0, 0.0) else { continue };
            let mut q = self.eval(&el, &fns, psi);
            if !self.fit(&mut q) {
                continue;
            }
            let d = q.iter().zip(seed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, q));
            }
        }
        best.map(|(_, q)| q)
    }

    /// Diagnosis (`ik_bench branches`' oracle): the in-limit answer to `target` on the arc of branch `branch` that
    /// holds `psi` (rad) with the smallest largest joint change from `seed`, by a scan of 2048 points per turn
    /// refined around its best point; `None` when `psi` is on no arc.
    pub fn nearest_on_arc(&self, target: &Tf, branch: u8, psi: f64, seed: &[f64]) -> Option<[f64; 7]> {
        let ((lo, hi), _) = self.arc_holding(target, branch, psi)?;
        let sign = |bit: u8| if branch & bit != 0 { -1.0 } else { 1.0 };
        let (td, x_sw) = self.normal_target(target)?;
        let el = self.elbow(&td.r, &x_sw, sign(2), true)?;
        let fns = Self::joints(&el, sign(1), sign(4));
        let at = |p: f64| {
            let mut q = self.eval(&el, &fns, p);
            self.fit(&mut q).then_some(q)
        };
        let neg_dist = |p: f64| {
            at(p).map_or(f64::NEG_INFINITY, |q| -q.iter().zip(seed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
        };
        let k = (((hi - lo) / TAU * 2048.0).ceil() as usize).max(16);
        let h = (hi - lo) / k as f64;
        let (mut bp, mut bv) = (lo, neg_dist(lo));
        for j in 0..=k {
            let p = lo + j as f64 * h;
            let v = neg_dist(p);
            if v > bv {
                (bp, bv) = (p, v);
            }
        }
        let (p, v) = golden_max((bp - h).max(lo), (bp + h).min(hi), 40, neg_dist);
        at(if v > bv { p } else { bp })
    }

    /// Diagnosis (`ik_bench diagnose`): per branch, the smallest largest joint change (rad) from `seed` of an
    /// in-limit answer to `target`, by a dense scan of the branch's feasible arcs (`per_turn` points per turn of
    /// ψ, at least 16 per arc) refined around its best point; infinite for a branch without an answer.
    pub fn branch_steps(&self, target: &Tf, seed: &[f64], per_turn: f64) -> [f64; 8] {
        let mut out = [f64::INFINITY; 8];
        let Some((td, x_sw)) = self.normal_target(target) else { return out };
        for (branch, o) in out.iter_mut().enumerate() {
            let branch = branch as u8;
            let sign = |bit: u8| if branch & bit != 0 { -1.0 } else { 1.0 };
            let Some(el) = self.elbow(&td.r, &x_sw, sign(2), true) else { continue };
            let fns = Self::joints(&el, sign(1), sign(4));
            let set = self.feasible(&fns);
            let neg_dist = |p: f64| {
                let mut q = self.eval(&el, &fns, p);
                if !self.fit(&mut q) {
                    return f64::NEG_INFINITY;
                }
                -q.iter().zip(seed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
            };
            let mut arcs = [(0.0, 0.0); CAP];
            let n = set.arcs(&mut arcs);
            for &(lo, hi) in &arcs[..n] {
                let k = (((hi - lo) / TAU * per_turn).ceil() as usize).max(16);
                let h = (hi - lo) / k as f64;
                let (mut bp, mut bv) = (lo, neg_dist(lo));
                for j in 0..=k {
                    let p = lo + j as f64 * h;
                    let v = neg_dist(p);
                    if v > bv {
                        (bp, bv) = (p, v);
                    }
                }
                let (_, v) = golden_max((bp - h).max(lo), (bp + h).min(hi), 40, neg_dist);
                *o = o.min(-v.max(bv));
            }
        }
        out
    }

    /// Diagnosis: the arc `(lo, hi)` (rad) of branch `branch`'s feasible set for `target` that holds `psi`, and
    /// the number of arcs of that set; `None` when `psi` is in none.
    pub fn arc_holding(&self, target: &Tf, branch: u8, psi: f64) -> Option<((f64, f64), usize)> {
        let sign = |bit: u8| if branch & bit != 0 { -1.0 } else { 1.0 };
        let (td, x_sw) = self.normal_target(target)?;
        let el = self.elbow(&td.r, &x_sw, sign(2), true)?;
        let set = self.feasible(&Self::joints(&el, sign(1), sign(4)));
        let mut arcs = [(0.0, 0.0); CAP];
        let n = set.arcs(&mut arcs);
        // A small tolerance: the answer riding an arc's end sits on it.
        let hit = arcs[..n].iter().find(|&&(lo, hi)| {
            let t = wrap(psi, 0.5 * (lo + hi));
            hi - lo >= TAU - 1e-12 || (t >= lo - 1e-6 && t <= hi + 1e-6)
        })?;
        Some((*hit, n))
    }

    /// Whether joint values are inside the limits.
    #[cfg(test)]
    pub fn within_limits(&self, q: &[f64; 7]) -> bool {
        self.within(q)
    }

    /// The branch bits and arm angle (rad) of joint values `q` reaching `target`.
    pub fn describe(&self, target: &Tf, q: &[f64]) -> Option<(u8, f64)> {
        let td = self.pre_inv.mul(target).mul(&self.post_inv);
        let x_sw = td.transform_point(&self.w7) - self.s1;
        let ([g2, g4, g6], _, r) = self.seed_branch(q);
        let el = self.elbow(&td.r, &x_sw, g4, false)?;
        let psi = frob(&r, &el.a_s).atan2(frob(&r, &el.b_s));
        Some((branch_bits(g2, g4, g6), psi))
    }

    /// The branch bits of joint values `q` (from the joints alone, see [`crate::ik::IkSolution::branch`]).
    pub fn branch_of(&self, q: &[f64]) -> u8 {
        let ([g2, g4, g6], _, _) = self.seed_branch(q);
        branch_bits(g2, g4, g6)
    }

    /// The |sin| of the shoulder's, the elbow's and the wrist's singular angles of joint values `q` (0 at a
    /// singularity, a branch boundary).
    pub fn boundary_sins(&self, q: &[f64]) -> [f64; 3] {
        self.seed_branch(q).1
    }

    /// Whether `q` is near a shoulder, elbow or wrist singularity (a branch boundary).
    pub fn near_singular(&self, q: &[f64]) -> bool {
        self.seed_branch(q).1.iter().any(|n| *n < NEAR)
    }

    /// The seed's branch signs, how close each is to a branch boundary (|sin| of the middle joints, distance of the
    /// elbow from straight), and the seed's shoulder rotation.
    fn seed_branch(&self, seed: &[f64]) -> ([f64; 3], [f64; 3], Matrix3<f64>) {
        let th = |i: usize| wrap(seed[i] + self.maps[i].shift, 0.0);
        let sign = |x: f64| if x < 0.0 { -1.0 } else { 1.0 };
        let (a, b) = (&self.a_elbow, &self.w4);
        let base = (a.y * b.x - a.x * b.y).atan2(a.x * b.x + a.y * b.y);
        let e4 = wrap(th(3) - base, 0.0);
        let signs = [sign(th(1)), sign(e4), sign(th(5))];
        let near = [th(1).sin().abs(), e4.sin().abs(), th(5).sin().abs()];
        (signs, near, spherical_rotation(th(0), th(1), th(2)))
    }

    /// Tracking: the seed's branch (and its neighbours when the seed is near a branch boundary, where a continuous
    /// motion changes branch), the arm angle whose joints are nearest the seed, kept `margin` inside the interval.
    fn track(
        &self,
        elbows: &[Option<ElbowModel>; 2],
        seed: &[f64],
        margin: f64,
        push: f64,
    ) -> Option<(AnalyticSolution, IntervalSet)> {
        self.track_towards(elbows, seed, seed, margin, push, None)
    }

    /// Tracking through a singular crossing: on the branch across the boundaries `flip` (branch bits: 1 the
    /// shoulder, 2 the elbow, 4 the wrist; each one the seed is near, see [`Analytic::track`]) from the seed's,
    /// the in-limit answer to `target` whose joints are nearest `reference` (rad; the seed advanced by its last
    /// tracking step, the C1 continuation), in the weighted joint distance of `track`. Where two branches meet
    /// both continuations reach the target; the one on the prediction's side keeps every joint's velocity, the
    /// one nearest the seed turns the singular joint back. `None` when that branch has no in-limit answer or the
    /// seed is not near one of those boundaries.
    pub fn track_predicted(&self, target: &Tf, seed: &[f64], reference: &[f64], flip: u8) -> Option<AnalyticSolution> {
        let (td, x_sw) = self.normal_target(target)?;
        let elbows = [self.elbow(&td.r, &x_sw, 1.0, true), self.elbow(&td.r, &x_sw, -1.0, true)];
        self.track_towards(&elbows, seed, reference, 0.0, 0.0, Some(flip & 7)).map(|(s, _)| s)
    }

    /// [`Analytic::track`] with the joint distance measured to `reference` (rad) instead of the seed; the
    /// branches tried are those the seed is near (only the one across `only_flip`'s boundaries, when given).
    fn track_towards(
        &self,
        elbows: &[Option<ElbowModel>; 2],
        seed: &[f64],
        reference: &[f64],
        margin: f64,
        push: f64,
        only_flip: Option<u8>,
    ) -> Option<(AnalyticSolution, IntervalSet)> {
        let ([g2, g4, g6], near, _) = self.seed_branch(seed);
        let r_seed = self.seed_branch(reference).2;
        // From here on the distances are to the reference.
        let seed = reference;
        let mut weights = [0.0; 7];
        for (w, m) in weights.iter_mut().zip(&self.maps) {
            *w = 1.0 / (m.lim.max_vel * m.lim.max_vel);
        }
        // The weighted joint step from the seed, plus a soft barrier within `margin` of a limit (Faria-style
        // repulsion): the answer moves away from a limit by a fraction `push` of its depth in the margin per solve,
        // so it never jumps.
        let dist = |q: &[f64; 7]| {
            let mut d = 0.0;
            for (((a, b), w), m) in q.iter().zip(seed).zip(&weights).zip(&self.maps) {
                let depth = (margin - (a - m.lim.min).min(m.lim.max - a)).max(0.0);
                d += w * ((a - b) * (a - b) + push * depth * depth);
            }
            d
        };
        let mut best: Option<(f64, AnalyticSolution, IntervalSet)> = None;
        for flip in 0..8u8 {
            let flips = [flip & 1 != 0, flip & 2 != 0, flip & 4 != 0];
            if flips.iter().zip(&near).any(|(f, n)| *f && *n >= NEAR) || only_flip.is_some_and(|o| o != flip) {
                continue;
            }
            let f = |g: f64, on: bool| if on { -g } else { g };
            let (b2, b4, b6) = (f(g2, flips[0]), f(g4, flips[1]), f(g6, flips[2]));
            let Some(el) = elbows[if b4 > 0.0 { 0 } else { 1 }].as_ref() else { continue };
            let fns = Self::joints(el, b2, b6);
            let set = self.feasible(&fns);
            if set.is_empty() {
                continue;
            }
            let psi_star = frob(&r_seed, &el.a_s).atan2(frob(&r_seed, &el.b_s));
            // Refine ψ for the smallest joint step (near a shoulder or wrist singularity the rotation-nearest ψ
            // and the joint-nearest ψ differ).
            let d_of = |p: f64| dist(&self.eval(el, &fns, p));
            let mut psi_fine = psi_star;
            let mut d_fine = d_of(psi_star);
            // Parabolic steps towards the ψ of the smallest weighted joint step.
            let mut x = psi_star;
            for h in [0.02, 0.002, 0.0002] {
                let (fm, f0, fp) = (d_of(x - h), d_of(x), d_of(x + h));
                let curv = fp - 2.0 * f0 + fm;
                if curv > 0.0 {
                    x += (h * (fm - fp) / (2.0 * curv)).clamp(-0.3, 0.3);
                }
            }
            let d_x = d_of(x);
            if d_x < d_fine {
                (psi_fine, d_fine) = (x, d_x);
            }
            if near.iter().any(|n| *n < NEAR) {
                // Near a singularity the function has narrow valleys: search a wide bracket too.
                let (psi_g, neg_d) = golden_max(psi_star - 0.6, psi_star + 0.6, 40, |p| -d_of(p));
                if -neg_d < d_fine {
                    psi_fine = psi_g;
                }
            }
            let Some(psi) = nearest_inside(&set, psi_fine, 0.0, 0.0) else { continue };
            let mut q = self.eval(el, &fns, psi);
            if !self.fit(&mut q) {
                continue;
            }
            let d = dist(&q);
            if best.as_ref().is_none_or(|(bd, _, _)| d < *bd) {
                best = Some((d, AnalyticSolution { q, branch: branch_bits(b2, b4, b6), psi: wrap(psi, 0.0) }, set));
            }
        }
        best.map(|(_, s, set)| (s, set))
    }

    /// Over every branch, the answer nearest to the seed in the largest joint step: per branch, the
    /// arm angle nearest the seed's shoulder rotation, or a better one from a scan of the feasible arcs refined by
    /// parabolic steps. The fallback of tracking when the seed's branch has no answer, and the reconfiguration's
    /// goal.
    fn best(&self, elbows: &[Option<ElbowModel>; 2], seed: &[f64]) -> Option<AnalyticSolution> {
        let r_seed = self.seed_branch(seed).2;
        let mut best: Option<(f64, AnalyticSolution)> = None;
        // The elbow's change does not depend on ψ: a lower bound of a branch's distance. The nearer elbow first,
        // and no search of a branch that cannot beat the best found.
        let elbow_step = |e: usize| elbows[e].as_ref().map_or(f64::INFINITY, |el| (el.q4 - seed[3]).abs());
        let order = if elbow_step(1) < elbow_step(0) { [1, 0] } else { [0, 1] };
        for ei in order {
            let Some(el) = elbows[ei].as_ref() else { continue };
            let g4 = if ei == 0 { 1.0 } else { -1.0 };
            for g2 in [1.0, -1.0] {
                for g6 in [1.0, -1.0] {
                    if best.as_ref().is_some_and(|b| -b.0 <= elbow_step(ei)) {
                        continue;
                    }
                    let fns = Self::joints(el, g2, g6);
                    let set = self.feasible(&fns);
                    let psi_star = frob(&r_seed, &el.a_s).atan2(frob(&r_seed, &el.b_s));
                    let Some(mut psi) = nearest_inside(&set, psi_star, 0.0, 0.0) else { continue };
                    let neg_dist = |p: f64| {
                        let mut q = self.eval(el, &fns, p);
                        if !self.fit(&mut q) {
                            return f64::NEG_INFINITY;
                        }
                        -q.iter().zip(seed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
                    };
                    {
                        // The arm angle of the smallest largest joint change on the branch's arcs: a scan, then a
                        // refinement around its best point.
                        let mut arcs = [(0.0, 0.0); CAP];
                        let n = set.arcs(&mut arcs);
                        let (mut bp, mut bv, mut bh) = (psi, neg_dist(psi), 0.0);
                        for &(lo, hi) in &arcs[..n] {
                            let k = (((hi - lo) / TAU * NEAREST_SCAN_PER_TURN).ceil() as usize).max(3);
                            let h = (hi - lo) / k as f64;
                            for j in 0..k {
                                let p = lo + (j as f64 + 0.5) * h;
                                let v = neg_dist(p);
                                if v > bv {
                                    (bp, bv, bh) = (p, v, h);
                                }
                            }
                        }
                        if bh > 0.0 {
                            let (p, v) = parabolic_max(bp - bh, bp, bp + bh, bv, 10, neg_dist);
                            if v >= bv {
                                bp = p;
                            }
                        }
                        psi = bp;
                    }
                    let mut q = self.eval(el, &fns, psi);
                    if !self.fit(&mut q) {
                        continue;
                    }
                    let score = -q.iter().zip(seed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                    if best.as_ref().is_none_or(|b| score > b.0) {
                        best =
                            Some((score, AnalyticSolution { q, branch: branch_bits(g2, g4, g6), psi: wrap(psi, 0.0) }));
                    }
                }
            }
        }
        best.map(|(_, s)| s)
    }
}

/// The ψ of an interval set nearest to `psi` (on the circle), then pushed towards `margin` (at most a quarter of
/// the arc's width) inside its arc by at most `push` (rad), so that the push never makes a jump.
fn nearest_inside(set: &IntervalSet, psi: f64, margin: f64, push: f64) -> Option<f64> {
    let mut arcs = [(0.0, 0.0); CAP];
    let n = set.arcs(&mut arcs);
    let mut best: Option<(f64, f64)> = None;
    for &(lo, hi) in &arcs[..n] {
        let width = hi - lo;
        // The representative of psi nearest to the arc's middle.
        let p = wrap(psi, 0.5 * (lo + hi));
        let cand = if width >= TAU - 1e-12 {
            p
        } else {
            let m = margin.min(0.25 * width);
            let inside = p.clamp(lo, hi);
            let goal = p.clamp(lo + m, hi - m);
            inside + (goal - inside).clamp(-push, push)
        };
        let dist = (cand - p).abs();
        if best.is_none_or(|(d, _)| dist < d) {
            best = Some((dist, cand));
        }
    }
    best.map(|(_, p)| p)
}

/// The arc `(lo, hi)` of an interval set that holds `psi` (on the circle; `hi − lo` is 2π for the full circle).
fn arc_of(set: &IntervalSet, psi: f64) -> Option<(f64, f64)> {
    let mut arcs = [(0.0, 0.0); CAP];
    let n = set.arcs(&mut arcs);
    arcs[..n].iter().find_map(|&(lo, hi)| {
        if hi - lo >= TAU - 1e-12 {
            return Some((psi - PI + 1e-9, psi + PI - 1e-9));
        }
        let t = wrap(psi, 0.5 * (lo + hi));
        (t >= lo - 1e-12 && t <= hi + 1e-12).then_some((lo, hi))
    })
}

/// The maximum of `f` on `[a, c]` from an inner point `b` with `f(b) = fb`, by successive parabolic interpolation
/// through the best three points (a golden-section step where the parabola's vertex is not usable), `iters`
/// evaluations; converges superlinearly on a smooth maximum. Returns the best point found and its value.
pub(crate) fn parabolic_max(a: f64, b: f64, c: f64, fb: f64, iters: u32, f: impl Fn(f64) -> f64) -> (f64, f64) {
    const GOLD: f64 = 0.381_966_011_250_105;
    let (mut a, mut b, mut c) = (a, b, c);
    let (mut fa, mut fb, mut fc) = (f(a), fb, f(c));
    if fa > fb {
        (b, fb) = (a, fa);
    }
    if fc > fb {
        (b, fb) = (c, fc);
    }
    for _ in 0..iters {
        if c - a < 1e-9 {
            break;
        }
        let (p, q) = ((b - a) * (fb - fc), (b - c) * (fb - fa));
        let den = p - q;
        let mut x = if den.abs() > 1e-300 { b - 0.5 * ((b - a) * p - (b - c) * q) / den } else { f64::NAN };
        let tiny = 1e-7 * (c - a);
        if !(x > a + tiny && x < c - tiny) || (x - b).abs() < tiny {
            // Not usable: a golden step into the larger part.
            x = if b - a > c - b { b - GOLD * (b - a) } else { b + GOLD * (c - b) };
        }
        let fx = f(x);
        if fx > fb {
            if x < b {
                (c, fc) = (b, fb);
            } else {
                (a, fa) = (b, fb);
            }
            (b, fb) = (x, fx);
        } else if x < b {
            (a, fa) = (x, fx);
        } else {
            (c, fc) = (x, fx);
        }
    }
    (b, fb)
}

/// The maximum of a unimodal-ish function on [lo, hi] by golden-section search (a few evaluations).
pub(crate) fn golden_max(lo: f64, hi: f64, iters: u32, f: impl Fn(f64) -> f64) -> (f64, f64) {
    const INV_PHI: f64 = 0.618_033_988_749_895;
    let (mut a, mut b) = (lo, hi);
    let mut c = b - INV_PHI * (b - a);
    let mut d = a + INV_PHI * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iters {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - INV_PHI * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + INV_PHI * (b - a);
            fd = f(d);
        }
    }
    if fc > fd { (c, fc) } else { (d, fd) }
}

/// The largest ratio of a joint's change from `a` to `b` to its cap (above 1: the step is too large).
fn self_motion_ratio(a: &[f64; 7], b: &[f64; 7], caps: &[f64; 7]) -> f64 {
    a.iter().zip(b).zip(caps).map(|((x, y), c)| (x - y).abs() / c.max(1e-12)).fold(0.0, f64::max)
}

fn branch_bits(g2: f64, g4: f64, g6: f64) -> u8 {
    (g2 < 0.0) as u8 | ((g4 < 0.0) as u8) << 1 | ((g6 < 0.0) as u8) << 2
}

/// The exact solver of a chain that is S-R-S but for an offset of its last joint's axis from the wrist (the
/// Panda: 0.088 m between axes 6 and 7), with joint 7 as the free parameter (as IKFast does for the Panda).
///
/// With the last placement `P₇ = (R₇, t₇)`, the chain's tool pose is `T = F₆·Trans(t₇)·R₇·Rz(θ₇)·E` and that of
/// the same chain without `t₇` (S-R-S, [`Analytic`]) is `Tₐ = F₆·R₇·Rz(θ₇)·E`: the same rotation, and
/// `Tₐ.p = T.p − R_T·R_Eᵀ·Rz(θ₇)ᵀ·R₇ᵀ·t₇`. So for a fixed q₇, `Tₐ` is known, the S-R-S solution gives every
/// joint as a function of ψ, and `q₇(ψ) = q₇` picks at most two ψ per branch: exact solutions of the real chain.
/// A cold solve sweeps q₇ over a grid of its range (complete up to the grid's spacing; the numeric solver covers
/// (the numeric solver covers the rest).
#[derive(Debug, Clone)]
pub(crate) struct OffsetWrist {
    srs: Analytic,
    r7: Matrix3<f64>,
    t7: Vector3<f64>,
    r_e: Matrix3<f64>,
    offset7: f64,
    lim7: JointLimits,
}

impl OffsetWrist {
    /// The solver of `chain`, when it is S-R-S without its last joint's offset (and not S-R-S with it).
    pub fn new(chain: &Chain) -> Option<OffsetWrist> {
        if chain.dof() != 7 || chain.is_srs() {
            return None;
        }
        let mut joints = chain.joints().to_vec();
        let p7 = Tf::from_pose(&joints[6].placement);
        joints[6].placement.translation.vector = Vector3::zeros();
        let approx = Chain::new(joints, *chain.flange(), *chain.base(), *chain.tool()).ok()?;
        let srs = Analytic::new(&approx)?;
        let e = Tf::from_pose(chain.flange()).mul(&Tf::from_pose(chain.tool()));
        Some(OffsetWrist {
            srs,
            r7: p7.r,
            t7: p7.p,
            r_e: e.r,
            offset7: chain.joints()[6].offset,
            lim7: *chain.joint_limits(6),
        })
    }

    /// The S-R-S chain's target for the real chain's `target` with joint 7 at `q7` (see [`OffsetWrist`]).
    fn shifted(&self, target: &Tf, q7: f64) -> Tf {
        let (s, c) = (q7 + self.offset7).sin_cos();
        let rz_t = Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0);
        let shift = target.r * self.r_e.transpose() * rz_t * self.r7.transpose() * self.t7;
        Tf { r: target.r, p: target.p - shift }
    }

    /// Whether `q` is near a shoulder, elbow or wrist singularity of the chain without joint 7's offset.
    pub fn near_singular(&self, q: &[f64]) -> bool {
        self.srs.near_singular(q)
    }

    /// [`Analytic::boundary_sins`] of the chain without joint 7's offset.
    pub fn boundary_sins(&self, q: &[f64]) -> [f64; 3] {
        self.srs.boundary_sins(q)
    }

    /// |sin| of the closed-form singular angles at `q` (those of the chain without joint 7's offset).
    pub fn singular_sins(&self, q: &[f64]) -> [f64; 2] {
        self.srs.singular_sins(q)
    }

    /// Tracking with redundancy resolution, joint 7 the free parameter: the in-limit answer nearest the seed with
    /// joint 7 kept at the seed's value (every branch and arm angle), then joint 7 moved towards the best of
    /// `score` in that answer's branch, at the arm angle nearest its own: without a control loop (`motion`
    /// `None`) by one [`redundancy::step_towards_best`] (at most `rate` rad, each joint by at most its `caps`
    /// entry, rad); in one, by one period of [`redundancy::profile_step`] towards the local best (a still
    /// target, `rest`: found once and kept as (branch, q7)), starting from the last answer's joint 7 itself for a
    /// still target; the new motion state is returned with the answer. `None` when no in-limit answer keeps
    /// joint 7, or the nearest is more than `max_step` rad (largest joint change) from the seed.
    #[allow(clippy::too_many_arguments)]
    pub fn track_redundant(
        &self,
        target: &Tf,
        seed: &[f64],
        rate: f64,
        caps: &[f64; 7],
        max_step: f64,
        score: impl Fn(&[f64; 7]) -> f64,
        rest: Option<&mut Option<(u8, f64)>>,
        motion: Option<(&redundancy::Motion, &redundancy::Budget)>,
    ) -> Option<([f64; 7], Option<redundancy::Motion>)> {
        let q7 = self.lim7.clamp(seed[6]);
        let step = |q: &[f64; 7]| q.iter().zip(seed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let mut cont: Option<(f64, [f64; 7], u8, f64)> = None;
        self.srs.for_last_joint(&self.shifted(target, q7), q7, seed, |q, branch, psi| {
            let d = step(q);
            if cont.as_ref().is_none_or(|c| d < c.0) {
                cont = Some((d, *q, branch, psi));
            }
            false
        });
        let (_, mut q_c, branch, mut psi) = cont?;
        // Joint 7 held still makes the other joints do all the work: refine it for the smallest weighted joint
        // step from the seed (parabolic steps, as the S-R-S tracking refines ψ), so the motion stays near the
        // minimum-norm one.
        let at = |t: f64| self.srs.at_last_joint(&self.shifted(target, t), t, branch, psi);
        let dist = |q: &[f64; 7]| {
            q.iter().zip(seed).zip(caps).map(|((a, b), c)| ((a - b) / c.max(1e-12)).powi(2)).sum::<f64>()
        };
        let d_of = |t: f64| at(t).map_or(f64::INFINITY, |(q, _)| dist(&q));
        let mut x = q7;
        for h in [0.01, 0.001] {
            let (fm, f0, fp) = (d_of(x - h), d_of(x), d_of(x + h));
            let curv = fp - 2.0 * f0 + fm;
            if curv.is_finite() && curv > 0.0 {
                x = self.lim7.clamp(x + (h * (fm - fp) / (2.0 * curv)).clamp(-0.1, 0.1));
            }
        }
        if let Some((mut q, p)) = at(x)
            && dist(&q) < dist(&q_c)
            && self.srs.fit(&mut q)
        {
            (q_c, psi) = (q, p);
        }
        if step(&q_c) > max_step {
            return None;
        }
        if rate <= 0.0 {
            return Some((q_c, None));
        }
        let at = |t: f64| self.srs.at_last_joint(&self.shifted(target, t), t, branch, psi);
        let f = |t: f64| at(t).map_or(f64::NEG_INFINITY, |(q, _)| score(&q));
        let (lo, hi) = (self.lim7.min, self.lim7.max);
        if let Some((m, budget)) = motion {
            // A still target: the last answer's own joint 7 (the continuation found it again up to rounding), and
            // the goal the local best found once from there, kept in `rest` while the target stays.
            if let (Some(_), Some((b, v))) = (&rest, m.last)
                && b == branch
                && (v - q_c[6]).abs() < 1e-6
                && let Some((mut q, _)) = at(v)
                && self.srs.fit(&mut q)
            {
                q_c = q;
                q_c[6] = v;
            }
            let q7 = q_c[6];
            let goal = match rest {
                Some(goal) => match *goal {
                    Some((b, g)) if b == branch => g,
                    _ => {
                        let g = redundancy::local_best(q7, lo, hi, 0.5, f);
                        *goal = Some((branch, g));
                        g
                    }
                },
                None => redundancy::local_best(q7, lo, hi, 4.0 * rate, f),
            };
            // dq/dq7 by central differences (the closed form has no derivative by joint 7).
            let h = 1e-6;
            let tangent = match (at((q7 - h).max(lo)), at((q7 + h).min(hi))) {
                (Some((a, _)), Some((b, _))) => {
                    let w = (q7 + h).min(hi) - (q7 - h).max(lo);
                    std::array::from_fn(|i| (b[i] - a[i]) / w)
                }
                _ => return Some((q_c, None)),
            };
            let (p, vel, acc) = redundancy::profile_step(q7, m, goal, &tangent, budget);
            let next = q7 + (p.clamp(lo, hi) - q7).clamp(-rate, rate);
            let free = next == p;
            let state = |v: f64, vel: f64, acc: f64| {
                let (vel, acc) = if free { (vel, acc) } else { (0.0, 0.0) };
                Some(redundancy::Motion { vel, acc, last: Some((branch, v)) })
            };
            if next == q7 {
                return Some((q_c, state(q7, vel, acc)));
            }
            if let Some((mut q, _)) = at(next)
                && self.srs.fit(&mut q)
            {
                q[6] = next;
                return Some((q, state(next, vel, acc)));
            }
            return Some((q_c, state(q7, 0.0, 0.0)));
        }
        let q7 = q_c[6];
        let mut next = redundancy::step_towards_best(q7, lo, hi, rate, f);
        for _ in 0..4 {
            if next == q7 {
                return Some((q_c, None));
            }
            let Some((mut q, _)) = at(next) else { return Some((q_c, None)) };
            let moved = self_motion_ratio(&q, &q_c, caps);
            if moved <= 1.0 {
                return if self.srs.fit(&mut q) { Some((q, None)) } else { Some((q_c, None)) };
            }
            next = q7 + (next - q7) * 0.9 / moved;
        }
        Some((q_c, None))
    }

    /// A cold solve by the objective: joint 7 over a grid of `steps` points of its range, every branch and arm
    /// angle, the in-limit answer with the largest `score`, then joint 7 refined by up to 20 steps towards the
    /// best in that answer's branch. `None` when the grid finds no in-limit solution.
    pub fn cold_best(&self, target: &Tf, steps: usize, score: impl Fn(&[f64; 7]) -> f64) -> Option<[f64; 7]> {
        let steps = steps.max(2);
        let h = (self.lim7.max - self.lim7.min) / steps as f64;
        let mut best: Option<(f64, [f64; 7], u8, f64)> = None;
        let mid = [0.0; 7];
        for k in 0..steps {
            let q7 = self.lim7.min + (k as f64 + 0.5) * h;
            self.srs.for_last_joint(&self.shifted(target, q7), q7, &mid, |q, branch, psi| {
                let v = score(q);
                if best.as_ref().is_none_or(|b| v > b.0) {
                    best = Some((v, *q, branch, psi));
                }
                false
            });
        }
        let (mut v, mut q, branch, mut psi) = best?;
        for _ in 0..20 {
            let at = |t: f64| self.srs.at_last_joint(&self.shifted(target, t), t, branch, psi);
            let f = |t: f64| {
                at(t).map_or(
                    f64::NEG_INFINITY,
                    |(mut q, _)| if self.srs.fit(&mut q) { score(&q) } else { f64::NEG_INFINITY },
                )
            };
            let next = redundancy::step_towards_best(q[6], self.lim7.min, self.lim7.max, 0.5 * h, f);
            if next == q[6] {
                break;
            }
            let Some((mut qn, pn)) = at(next) else { break };
            if !self.srs.fit(&mut qn) || score(&qn) <= v {
                break;
            }
            (q, psi, v) = (qn, pn, score(&qn));
        }
        Some(q)
    }

    /// Diagnosis (`ik_bench diagnose`): per branch (of the chain without joint 7's offset), the smallest largest
    /// joint change (rad) from `seed` of an in-limit answer to `target` with joint 7 within `window` rad of the
    /// seed's, on a grid of `steps` values of joint 7; infinite for a branch without one.
    pub fn branch_steps(&self, target: &Tf, seed: &[f64], window: f64, steps: usize) -> [f64; 8] {
        let mut out = [f64::INFINITY; 8];
        let q0 = self.lim7.clamp(seed[6]);
        for k in 0..=steps.max(2) {
            let q7 = q0 - window + 2.0 * window * k as f64 / steps.max(2) as f64;
            if q7 < self.lim7.min || q7 > self.lim7.max {
                continue;
            }
            self.srs.for_last_joint(&self.shifted(target, q7), q7, seed, |q, branch, _| {
                let d = q.iter().zip(seed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                let o = &mut out[branch as usize];
                *o = o.min(d);
                false
            });
        }
        out
    }

    /// Diagnosis: whether two in-limit answers `a`, `b` to `target` in branch `branch` are on one connected piece of
    /// the branch's self-motion (joint 7 moved from `a`'s value to `b`'s in `steps` steps, the arm angle followed
    /// continuously, every point inside the limits, ending at `b`).
    pub fn connected(&self, target: &Tf, branch: u8, a: &[f64; 7], b: &[f64; 7], steps: usize) -> bool {
        let Some((_, mut psi)) = self.describe(target, a) else { return false };
        let mut last = *a;
        for k in 1..=steps.max(1) {
            let q7 = a[6] + (b[6] - a[6]) * k as f64 / steps.max(1) as f64;
            let Some((mut q, p)) = self.srs.at_last_joint(&self.shifted(target, q7), q7, branch, psi) else {
                return false;
            };
            if !self.srs.fit(&mut q) || q.iter().zip(&last).any(|(x, y)| (x - y).abs() > 0.5) {
                return false;
            }
            (psi, last) = (p, q);
        }
        last.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-3)
    }

    /// The branch bits of joint values `q` (those of the chain without joint 7's offset).
    pub fn branch_of(&self, q: &[f64]) -> u8 {
        self.srs.branch_of(q)
    }

    /// Diagnosis: the branch bits (of the chain without joint 7's offset) of joint values `q` reaching `target`.
    pub fn describe(&self, target: &Tf, q: &[f64]) -> Option<(u8, f64)> {
        self.srs.describe(&self.shifted(target, q[6]), q)
    }

    /// The in-limit answer nearest the seed (largest joint change) on a grid of `steps` values of joint 7, from the
    /// seed's value outwards, every branch and arm angle; the search stops once joint 7's own change exceeds the
    /// best step found. `None` when the grid finds no in-limit solution.
    pub fn nearest(&self, target: &Tf, seed: &[f64], steps: usize) -> Option<[f64; 7]> {
        let h = (self.lim7.max - self.lim7.min) / steps.max(2) as f64;
        let start = self.lim7.clamp(seed[6]);
        let mut best: Option<(f64, [f64; 7])> = None;
        for k in 0..=2 * steps.max(2) {
            let q7 = start + k.div_ceil(2) as f64 * if k % 2 == 1 { h } else { -h };
            if best.as_ref().is_some_and(|b| (q7 - start).abs() > b.0) && k % 2 == 0 {
                break;
            }
            if q7 < self.lim7.min || q7 > self.lim7.max {
                continue;
            }
            self.srs.for_last_joint(&self.shifted(target, q7), q7, seed, |q, _, _| {
                let d = q.iter().zip(seed).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                if best.as_ref().is_none_or(|b| d < b.0) {
                    best = Some((d, *q));
                }
                false
            });
        }
        best.map(|(_, q)| q)
    }
}
