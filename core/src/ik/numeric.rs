//! The numeric solver: Levenberg-Marquardt on the 6-D pose error with Chan's damping, joint clamping and
//! deterministic restarts.
//!
//! Each step solves `(J·Jᵀ + λ·I)·y = e`, `Δq = Jᵀ·y` (the 6×6 dual form of `(JᵀJ + λI)·Δq = Jᵀe`, so nothing is
//! allocated), with `λ = k·E`, `E = ½·|e|²` (Chan & Lawrence 1988, as in the Robotics Toolbox's `ik_LM`); `k` halves
//! after an accepted step and grows fourfold after a rejected one. The error `e` is the position difference (m)
//! and the rotation vector of `R_target·Rᵀ` (rad), both in the world frame, against the geometric Jacobian.
//! A try that stalls is restarted from a pseudo-random configuration inside the limits (SplitMix64 with a fixed
//! seed, so every solve is deterministic); the best pose over all tries is returned.

use nalgebra::{Matrix6, Vector6};

use super::{SolverConfig, rotation_log};
use crate::kinematics::{Chain, FastChain, MAX_DOF, Tf};

/// The result of a numeric solve.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NumericResult {
    pub q: [f64; MAX_DOF],
    pub iterations: u32,
}

/// A small deterministic generator of numbers in [0, 1) (SplitMix64).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SplitMix(pub u64);

impl SplitMix {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[inline]
fn error(tip: &Tf, target: &Tf) -> Vector6<f64> {
    let ep = target.p - tip.p;
    let er = rotation_log(&(target.r * tip.r.transpose()));
    Vector6::new(ep.x, ep.y, ep.z, er.x, er.y, er.z)
}

/// Solves for `target` from `seed` (inside the limits), returning the best configuration found.
pub(crate) fn solve(fast: &FastChain, chain: &Chain, target: &Tf, seed: &[f64], cfg: &SolverConfig) -> NumericResult {
    let n = chain.dof();
    let mut lo = [0.0; MAX_DOF];
    let mut hi = [0.0; MAX_DOF];
    for i in 0..n {
        let l = chain.joint_limits(i);
        lo[i] = l.min;
        hi[i] = l.max;
    }
    let mut rng = SplitMix(0x5EED_1C0F_FEE0_0001);
    let mut best_q = [0.0; MAX_DOF];
    best_q[..n].copy_from_slice(&seed[..n]);
    let mut best_e = f64::INFINITY;
    let mut iterations = 0u32;
    let mut cols = [Vector6::zeros(); MAX_DOF];
    let mut q = best_q;
    for attempt in 0..cfg.max_tries.max(1) {
        if attempt > 0 {
            for i in 0..n {
                q[i] = lo[i] + rng.next_f64() * (hi[i] - lo[i]);
            }
        }
        let mut tip = fast.jacobian(&q[..n], &mut cols[..n]);
        let mut e = error(&tip, target);
        let mut energy = 0.5 * e.norm_squared();
        let mut k = 1.0;
        let mut stall = 0;
        for _ in 0..cfg.iters_per_try {
            if e.amax() < cfg.numeric_tol {
                break;
            }
            iterations += 1;
            let mut a = Matrix6::from_diagonal_element(k * energy + 1e-14);
            for c in &cols[..n] {
                a.syger(1.0, c, c, 1.0);
            }
            let Some(chol) = a.cholesky() else {
                k *= 4.0;
                continue;
            };
            let y = chol.solve(&e);
            let mut trial = q;
            for i in 0..n {
                trial[i] = (q[i] + cols[i].dot(&y)).clamp(lo[i], hi[i]);
            }
            let trial_tip = fast.fk(&trial[..n]);
            let trial_e = error(&trial_tip, target);
            let trial_energy = 0.5 * trial_e.norm_squared();
            if trial_energy.is_finite() && trial_energy < energy {
                let gain = energy - trial_energy;
                q = trial;
                tip = fast.jacobian(&q[..n], &mut cols[..n]);
                e = error(&tip, target);
                energy = 0.5 * e.norm_squared();
                k = (k * 0.5).max(1e-9);
                stall = if gain < 1e-6 * energy { stall + 1 } else { 0 };
            } else {
                k *= 4.0;
                stall += 1;
            }
            if stall > 8 || k > 1e9 {
                break;
            }
        }
        let _ = tip;
        if energy < best_e {
            best_e = energy;
            best_q = q;
        }
        if e.amax() < cfg.numeric_tol {
            return NumericResult { q: best_q, iterations };
        }
    }
    NumericResult { q: best_q, iterations }
}

/// The largest null-space joint motion of one tracking step, rad.
const MAX_NULL_STEP_RAD: f64 = 0.01;

/// A tracking step: one Levenberg-Marquardt try from `seed` (the previous answer, inside the limits), no restarts,
/// so the answer moves continuously with the target. The first step also moves the joints within `margin` of a
/// limit away from it by a fraction `push` of their depth in the margin, projected onto the null space of the
/// Jacobian (`Δq = Jᵀ·y + z − Jᵀ·(J·Jᵀ + λI)⁻¹·J·z`), so the redundancy drifts away from the limits without
/// changing the pose to first order. A joint that a step would take through its limit is locked there (its column
/// of the Jacobian dropped) and the other joints solve the pose, so that an answer riding a limit keeps following
/// the target instead of stalling. Returns the answer and its residuals (m, rad).
pub(crate) fn track(
    fast: &FastChain,
    chain: &Chain,
    target: &Tf,
    seed: &[f64],
    cfg: &SolverConfig,
    max_iters: u32,
) -> (NumericResult, (f64, f64)) {
    let n = chain.dof();
    let mut lo = [0.0; MAX_DOF];
    let mut hi = [0.0; MAX_DOF];
    for i in 0..n {
        let l = chain.joint_limits(i);
        lo[i] = l.min;
        hi[i] = l.max;
    }
    let mut q = [0.0; MAX_DOF];
    q[..n].copy_from_slice(&seed[..n]);
    let mut cols = [Vector6::zeros(); MAX_DOF];
    // Joints a step pushed into their limit: they stay where they are and the others solve the pose (an active
    // set), so a limit the answer rides does not stall the step in clamped, rejected tries.
    let mut locked = [false; MAX_DOF];
    let lock = |cols: &mut [Vector6<f64>], locked: &[bool]| {
        for (c, l) in cols.iter_mut().zip(locked) {
            if *l {
                *c = Vector6::zeros();
            }
        }
    };
    let mut tip = fast.jacobian(&q[..n], &mut cols[..n]);
    let mut e = error(&tip, target);
    let mut energy = 0.5 * e.norm_squared();
    let mut k = 1.0;
    let mut iterations = 0u32;
    let margin = |i: usize| cfg.limit_margin_rad.min(0.25 * (hi[i] - lo[i]));
    let mut first = cfg.limit_push > 0.0 && (0..n).any(|i| q[i] - lo[i] < margin(i) || hi[i] - q[i] < margin(i));
    while iterations < max_iters {
        if e.amax() < cfg.numeric_tol && !first {
            break;
        }
        iterations += 1;
        let mut a = Matrix6::from_diagonal_element(k * energy + 1e-14);
        for c in &cols[..n] {
            a.syger(1.0, c, c, 1.0);
        }
        let Some(chol) = a.cholesky() else {
            k *= 4.0;
            continue;
        };
        let mut y = chol.solve(&e);
        let mut z = [0.0; MAX_DOF];
        if first {
            let mut jz = Vector6::zeros();
            let mut any = false;
            for i in 0..n {
                let m = margin(i);
                let below = m - (q[i] - lo[i]);
                let above = m - (hi[i] - q[i]);
                z[i] = if below > 0.0 {
                    cfg.limit_push * below
                } else if above > 0.0 {
                    -cfg.limit_push * above
                } else {
                    0.0
                };
                if z[i] != 0.0 {
                    any = true;
                    jz += cols[i] * z[i];
                }
            }
            if any {
                // The push projected onto the null space, `z_N = z − Jᵀ·A⁻¹·J·z`, then scaled so that the joint
                // deepest in its margin moves by its full push (the projection alone can leave it almost still when
                // the self-motion barely moves it), at most `MAX_NULL_STEP_RAD` in any joint.
                let w = chol.solve(&jz);
                let mut deepest = (0.0, 0usize);
                let mut zn = [0.0; MAX_DOF];
                let mut zn_max = 0.0f64;
                for i in 0..n {
                    zn[i] = z[i] - cols[i].dot(&w);
                    zn_max = zn_max.max(zn[i].abs());
                    if z[i].abs() > deepest.0 {
                        deepest = (z[i].abs(), i);
                    }
                }
                let i = deepest.1;
                let mut beta = 1.0;
                if zn[i] * z[i] > 0.0 {
                    beta = (z[i] / zn[i]).max(1.0);
                }
                if zn_max > 0.0 {
                    beta = beta.min(MAX_NULL_STEP_RAD / zn_max);
                }
                y -= w * beta;
                for v in z.iter_mut().take(n) {
                    *v *= beta;
                }
            }
        }
        first = false;
        let mut trial = q;
        let mut newly_locked = false;
        for i in 0..n {
            let v = q[i] + cols[i].dot(&y) + z[i];
            trial[i] = v.clamp(lo[i], hi[i]);
            if trial[i] != v && !locked[i] {
                locked[i] = true;
                newly_locked = true;
            }
        }
        let trial_tip = fast.fk(&trial[..n]);
        let trial_e = error(&trial_tip, target);
        let trial_energy = 0.5 * trial_e.norm_squared();
        if trial_energy.is_finite() && (trial_energy < energy || trial_e.amax() < cfg.numeric_tol) {
            q = trial;
            tip = fast.jacobian(&q[..n], &mut cols[..n]);
            lock(&mut cols[..n], &locked[..n]);
            e = error(&tip, target);
            energy = 0.5 * e.norm_squared();
            k = (k * 0.5).max(1e-9);
        } else if newly_locked {
            // Retry from the same joints without the joint that hit its limit.
            lock(&mut cols[..n], &locked[..n]);
        } else {
            k *= 4.0;
            if k > 1e9 {
                break;
            }
        }
    }
    let (ep, er) = super::residuals(&tip, target);
    (NumericResult { q, iterations }, (ep, er))
}
