//! Why tracking ends: a diagnosis of the first row of a reconfiguration (`ik_bench diagnose`, issue 15).
//!
//! Given the last on-target answer before a reconfiguration, the target it could not follow, and the path's own
//! configurations around that row (a benchmark path is a known continuous in-limit solution), [`Solver::diagnose_end`]
//! searches densely for in-limit answers near the previous one and says which of these it was:
//! - (c) [`EndCause::ArcStillOpen`]: an answer within the step bound exists in the previous answer's own branch;
//!   the solver left an arc that was still open (a bug or a tolerance);
//! - (b) [`EndCause::BranchCrossing`]: one exists only under another branch label (the previous answer is at a
//!   singular configuration and could continue through it);
//!   [`EndCause::PathCrossesSingularity`]: none exists, and the path's own configuration changes its branch label
//!   within the last rows (the path goes through a singular configuration the solver is not at);
//! - (a) none exists and the path does not cross a singularity: the tracked arc (connected piece of the
//!   self-motion) shrank to nothing while the path's survived. [`EndCause::ClosedOtherBranch`]: the path is in
//!   another branch; [`EndCause::ClosedOtherArc`]: in the same branch on another arc (component) of it at the
//!   previous target; [`EndCause::ClosedSameArc`]: on the same arc at the previous target (the arc split, and the
//!   solver's side closed);
//! - (d) [`EndCause::Other`]: the chain has no analytic solver, or the previous answer does not describe.
//!
//! Slow (dense scans): for benchmarks and tests only.

use super::{Solver, usable_target};
use crate::geometry::Pose;

/// Why the tracked answer could not follow the target (see the module's documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EndCause {
    /// (c) An in-limit answer within the step bound exists in the previous answer's branch.
    ArcStillOpen,
    /// (b) An in-limit answer within the step bound exists only in another branch (a singular crossing at the
    /// previous answer).
    BranchCrossing,
    /// (b) No answer within the bound; the path's own configuration changed its branch label in the last rows.
    PathCrossesSingularity,
    /// (a) The tracked arc closed; the path is in another branch.
    ClosedOtherBranch,
    /// (a) The tracked arc closed; the path is in the same branch on another arc (component).
    ClosedOtherArc,
    /// (a) The tracked arc closed; at the previous target the path was on the same arc (the arc split).
    ClosedSameArc,
    /// (d) Anything else.
    Other,
}

impl EndCause {
    /// Every cause, in the order of the report's columns.
    pub const ALL: [EndCause; 7] = [
        EndCause::ArcStillOpen,
        EndCause::BranchCrossing,
        EndCause::PathCrossesSingularity,
        EndCause::ClosedOtherBranch,
        EndCause::ClosedOtherArc,
        EndCause::ClosedSameArc,
        EndCause::Other,
    ];

    /// A short name with the brief's letter.
    pub fn as_str(self) -> &'static str {
        match self {
            EndCause::ArcStillOpen => "(c) arc still open",
            EndCause::BranchCrossing => "(b) crossing at the answer",
            EndCause::PathCrossesSingularity => "(b) path crosses a singularity",
            EndCause::ClosedOtherBranch => "(a) closed, path in another branch",
            EndCause::ClosedOtherArc => "(a) closed, path on another arc",
            EndCause::ClosedSameArc => "(a) closed, same arc split",
            EndCause::Other => "(d) other",
        }
    }
}

/// The diagnosis of one end of tracking.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndDiagnosis {
    /// The cause.
    pub cause: EndCause,
    /// The previous answer's branch bits.
    pub branch: Option<u8>,
    /// The path's branch bits at the row.
    pub path_branch: Option<u8>,
    /// The smallest largest joint change (rad) from the previous answer to an in-limit answer in its own branch.
    pub same_branch_step: f64,
    /// The same over every branch, rad.
    pub any_branch_step: f64,
}

impl Solver {
    /// Diagnoses why the answer `q_prev` (on target for `prev_target`) could not follow to `target` within `bound`
    /// rad (largest joint change). `path` are the path's own configurations of the last rows, the current row's
    /// last (at least two: the previous row's and the current one's), rad.
    pub fn diagnose_end(
        &self,
        prev_target: &Pose,
        target: &Pose,
        q_prev: &[f64],
        path: &[&[f64]],
        bound: f64,
    ) -> EndDiagnosis {
        let mut out = EndDiagnosis {
            cause: EndCause::Other,
            branch: None,
            path_branch: None,
            same_branch_step: f64::INFINITY,
            any_branch_step: f64::INFINITY,
        };
        let (Some(prev_tf), Some(tf)) = (usable_target(prev_target), usable_target(target)) else { return out };
        if q_prev.len() < 7 || path.len() < 2 || path.iter().any(|p| p.len() < 7) {
            return out;
        }
        let qa: [f64; 7] = std::array::from_fn(|i| q_prev[i]);
        let path_prev: [f64; 7] = std::array::from_fn(|i| path[path.len() - 2][i]);
        let branch_of = |q: &[f64]| match (&self.analytic, &self.offset_wrist) {
            (Some(an), _) => an.branch_of(q),
            (None, Some(ow)) => ow.branch_of(q),
            _ => 0,
        };
        let (steps, described, path_described) = match (&self.analytic, &self.offset_wrist) {
            (Some(an), _) => {
                (an.branch_steps(&tf, &qa, 4096.0), an.describe(&prev_tf, &qa), an.describe(&prev_tf, &path_prev))
            }
            (None, Some(ow)) => {
                (ow.branch_steps(&tf, &qa, bound, 800), ow.describe(&prev_tf, &qa), ow.describe(&prev_tf, &path_prev))
            }
            _ => return out,
        };
        let Some((_, psi)) = described else { return out };
        let branch = branch_of(&qa);
        out.branch = Some(branch);
        let path_branch = branch_of(path[path.len() - 1]);
        out.path_branch = Some(path_branch);
        out.same_branch_step = steps[branch as usize];
        out.any_branch_step = steps.iter().copied().fold(f64::INFINITY, f64::min);
        out.cause = if out.same_branch_step <= bound {
            EndCause::ArcStillOpen
        } else if out.any_branch_step <= bound {
            EndCause::BranchCrossing
        } else if path.windows(2).any(|w| branch_of(w[0]) != branch_of(w[1])) {
            EndCause::PathCrossesSingularity
        } else if path_branch != branch {
            EndCause::ClosedOtherBranch
        } else {
            let same = match (&self.analytic, &self.offset_wrist, path_described) {
                (Some(an), _, Some((pb, ppsi))) => {
                    let a = an.arc_holding(&prev_tf, branch, psi).map(|x| x.0);
                    let p = an.arc_holding(&prev_tf, pb, ppsi).map(|x| x.0);
                    a.is_some() && a == p
                }
                (None, Some(ow), Some(_)) => ow.connected(&prev_tf, branch, &qa, &path_prev, 2000),
                _ => false,
            };
            if same { EndCause::ClosedSameArc } else { EndCause::ClosedOtherArc }
        };
        out
    }
}

/// Where a configuration is on its target's self-motion, relative to another one (`ik_bench branches`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Placement {
    /// The same branch and the same arc (connected piece of the self-motion).
    SameArc,
    /// The same branch, another arc.
    OtherArc,
    /// Another branch.
    OtherBranch,
    /// The chain has no analytic solver, or a configuration does not describe.
    Unknown,
}

impl Placement {
    /// Every placement, in the report's order.
    pub const ALL: [Placement; 4] =
        [Placement::SameArc, Placement::OtherArc, Placement::OtherBranch, Placement::Unknown];

    /// A short name.
    pub fn as_str(self) -> &'static str {
        match self {
            Placement::SameArc => "same branch and arc",
            Placement::OtherArc => "same branch, other arc",
            Placement::OtherBranch => "other branch",
            Placement::Unknown => "unknown",
        }
    }
}

impl Solver {
    /// Diagnosis: where the answer `q` to `target` is relative to another answer `reference` to it (both rad):
    /// on the same branch and arc, the same branch on another arc, or another branch.
    pub fn placement(&self, target: &Pose, q: &[f64], reference: &[f64]) -> Placement {
        let Some(tf) = usable_target(target) else { return Placement::Unknown };
        if q.len() < 7 || reference.len() < 7 {
            return Placement::Unknown;
        }
        let a: [f64; 7] = std::array::from_fn(|i| q[i]);
        let b: [f64; 7] = std::array::from_fn(|i| reference[i]);
        match (&self.analytic, &self.offset_wrist) {
            (Some(an), _) => {
                let (Some((ba, pa)), Some((bb, pb))) = (an.describe(&tf, &a), an.describe(&tf, &b)) else {
                    return Placement::Unknown;
                };
                if ba != bb {
                    return Placement::OtherBranch;
                }
                let arc_a = an.arc_holding(&tf, ba, pa).map(|x| x.0);
                if arc_a.is_some() && arc_a == an.arc_holding(&tf, bb, pb).map(|x| x.0) {
                    Placement::SameArc
                } else {
                    Placement::OtherArc
                }
            }
            (None, Some(ow)) => {
                let (ba, bb) = (ow.branch_of(&a), ow.branch_of(&b));
                if ba != bb {
                    Placement::OtherBranch
                } else if ow.connected(&tf, ba, &a, &b, 2000) {
                    Placement::SameArc
                } else {
                    Placement::OtherArc
                }
            }
            _ => Placement::Unknown,
        }
    }

    /// Diagnosis (`ik_bench branches`' oracle, S-R-S chains): the in-limit answer to `target` nearest `q` (largest
    /// joint change, rad) on the component of `reference` (its branch and the arc holding its arm angle), which a
    /// perfect choice of a switch's goal would go to; `None` for other chains or when `reference` does not describe.
    pub fn nearest_on_component(&self, target: &Pose, q: &[f64], reference: &[f64]) -> Option<Vec<f64>> {
        let tf = usable_target(target)?;
        let an = self.analytic.as_ref()?;
        if q.len() < 7 || reference.len() < 7 {
            return None;
        }
        let (branch, psi) = an.describe(&tf, reference)?;
        an.nearest_on_arc(&tf, branch, psi, q).map(|x| x.to_vec())
    }

    /// Diagnosis: the branch label of joint values `q` (rad) of an analytic chain (see
    /// [`super::IkSolution::branch`]; the Panda's, of its chain without joint 7's offset); `None` for other chains.
    pub fn branch_label(&self, q: &[f64]) -> Option<u8> {
        if q.len() < 7 {
            return None;
        }
        match (&self.analytic, &self.offset_wrist) {
            (Some(an), _) => Some(an.branch_of(q)),
            (None, Some(ow)) => Some(ow.branch_of(q)),
            _ => None,
        }
    }

    /// Diagnosis: the smallest |sin| of the shoulder's, the elbow's and the wrist's singular angles of joint values
    /// `q` (rad) of an analytic chain (0 at a branch boundary; the Panda's, of its chain without joint 7's offset);
    /// `None` for other chains.
    pub fn boundary_sin(&self, q: &[f64]) -> Option<f64> {
        if q.len() < 7 {
            return None;
        }
        let sins = match (&self.analytic, &self.offset_wrist) {
            (Some(an), _) => an.boundary_sins(q),
            (None, Some(ow)) => ow.boundary_sins(q),
            _ => return None,
        };
        Some(sins.iter().copied().fold(f64::INFINITY, f64::min))
    }
}

impl Solver {
    /// Diagnosis (`ik_bench crossings`): per singular angle of joint values `q` (rad) of an analytic chain (the
    /// shoulder's, the elbow's and the wrist's, as in [`Solver::boundary_sin`]), its |sin| signed by the branch
    /// label's bit (negative when the bit is set): it passes through 0 where the configuration crosses that
    /// singularity. `None` for other chains.
    pub fn singular_coordinates(&self, q: &[f64]) -> Option<[f64; 3]> {
        if q.len() < 7 {
            return None;
        }
        let (sins, label) = match (&self.analytic, &self.offset_wrist) {
            (Some(an), _) => (an.boundary_sins(q), an.branch_of(q)),
            (None, Some(ow)) => (ow.boundary_sins(q), ow.branch_of(q)),
            _ => return None,
        };
        Some(std::array::from_fn(|b| if label & (1 << b) != 0 { -sins[b] } else { sins[b] }))
    }
}
