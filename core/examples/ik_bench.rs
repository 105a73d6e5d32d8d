//! The side-by-side IK benchmark on the TRAC-IK protocol (driven by `bench/ik/run.sh`).
//!
//! - `ik_bench gen DIR`: for `iiwa14`, `panda` and `paper`, 10,000 uniform random in-limit configurations and their FK
//!   targets (`DIR/<robot>_cold.csv`), 20 smooth joint paths of 200 steps (at most 0.01 rad per joint per step;
//!   `DIR/<robot>_track.csv`), and a URDF of the chain (`DIR/<robot>.urdf`) for the Python baselines. Seeded.
//! - `ik_bench run DIR`: our solver (cold from the middle of the limits, and tracking from the previous answer with
//!   the default configuration: continuity first, never a step over 0.2 rad, ClosestReachable instead;
//!   `ours-nearest`: tracking with `track_max_jump_rad` `None`, the nearest answer that reaches the target)
//!   and the `k` crate (0.32, `JacobianIkSolver(1e-5, 1e-5, 1.0, 100)`, the tuned settings of the reference notes)
//!   on those files, in this process, one call at a time; writes `DIR/<robot>_<workload>_<solver>.sol.csv`.
//! - `ik_bench judge DIR`: judges every `*.sol.csv` (also the Python baselines') by our own FK: inside the limits
//!   with 1e-6 rad slack, every axis of the position error ≤ 1e-5 m and of the rotation vector ≤ 1e-5 rad (also at
//!   1e-4); time per call including failures: mean, median, p99, max; tracking: steps where a joint moves more than
//!   0.2 rad (jumps); the mean thread CPU time per call (`DIR/*.cpu`, written by `run` and the Python script: it
//!   leaves out the time spent waiting for a core on a loaded machine). Prints a Markdown table.
//!
//! - `ik_bench continuity [N]`: `N` (500) more tracking paths per robot, tracking with `track_max_jump_rad` `None`,
//!   0.5 and 0.2 rad (the default), every answer judged in order, ClosestReachable ones included: the evidence for
//!   the default the pipeline uses (BENCHMARKS.md).
//!
//! - The feasible-paths workload (`gen` writes `DIR/<robot>_feasible.csv`, `run` solves it, `judge` tables it):
//!   500 paths per robot of 3 s at 100 Hz (300 rows), each joint a centre plus two slow sinusoids that sweep
//!   40-100 % of its range and never come within 0.2 rad of a limit (own generator and seed, [`feasible_path`]);
//!   targets by FK. Every target is reachable and a continuous in-limit path to it exists by construction. Each
//!   path starts from the solver's own cold answer to its first target (another branch and arm angle than the
//!   path's), then tracks with `Seed::Previous`; every answer is judged, whatever its status. `ik_bench feasible
//!   DIR [N]` runs it alone for ours (the first `N` paths).
//!
//! - `ik_bench diagnose DIR [N]`: the same feasible rows solved the same way, and every reconfiguration's first row
//!   diagnosed (`Solver::diagnose_end`): an arc left open, a crossing at the answer, the path crossing a
//!   singularity, or the tracked arc closed (the path in another branch, on another arc, or the same arc split).
//!   A table of reconfigurations and rows per cause; `IK_BENCH_VERBOSE=1` prints each one on stderr. A second
//!   table: how short the reconfigurations could be (the distance to the nearest answer at their first row, the
//!   floor of rows it implies at the jump bound, the time at the velocity limit), and how many start at a branch
//!   boundary. `IK_BENCH_LENGTHS=1` prints each reconfiguration's distance, rows and boundary sine on stderr,
//!   `IK_BENCH_TRACE=<path index>` every row of that path (status, step, branch labels of the answer and the
//!   path, the answer).
//!
//! - `ik_bench branches DIR [N]`: which branch the arm is on. Per robot, the paths whose cold answer is on the
//!   path's own branch and arc, on its branch only, or on another branch, and their rows on target; the bound a
//!   perfect choice of branch would give (an oracle in the benchmark that starts on the path's configuration and
//!   sends every switch to the path's configuration or to the nearest answer on its component; the solver never
//!   reads the path); the lengths of the switches. `IK_BENCH_RATE=<rad>` sets the solver's redundancy rate (0: no
//!   self-motion).
//!
//! - `ik_bench crossings DIR [N]`: what the solver does where the path crosses a shoulder, elbow or wrist
//!   singularity (met, followed or bounced back; the reconfigurations after each; rows over the acceleration
//!   limits); `IK_BENCH_VERBOSE=1` prints every bounce. See [`crossings`].
//!
//! With `IK_BENCH_ONLY_OURS=1` set, `run` skips the `k` crate (a quick re-measurement of ours); with
//! `IK_BENCH_ROBOT=<name>` it runs that robot only.
//!
//! Solution files: a header, then per target `q1..q7,time_ns`; an empty `q1` means "no solution".

use std::{collections::BTreeMap, fmt::Write as _, fs, path::Path, time::Instant};

use nalgebra::Vector3;
use teleglove_core::{
    geometry::Pose,
    ik::{IkStatus, Seed, Solver, SolverConfig},
    kinematics::Chain,
    robot::Robot,
};

const ROBOTS: [&str; 3] = ["iiwa14", "panda", "paper"];
const N_COLD: usize = 10_000;
const N_PATHS: usize = 20;
const N_STEPS: usize = 200;
const MAX_STEP_RAD: f64 = 0.01;

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn pose_fields(p: &Pose) -> [f64; 7] {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    [t.x, t.y, t.z, q.w, q.i, q.j, q.k]
}

fn pose_from_fields(f: &[f64]) -> Pose {
    teleglove_core::geometry::pose_from_parts([f[0], f[1], f[2]], [f[3], f[4], f[5], f[6]]).expect("a valid pose")
}

fn header(n: usize) -> String {
    let mut h: Vec<String> = (1..=n).map(|i| format!("q{i}")).collect();
    h.extend(["x", "y", "z", "qw", "qx", "qy", "qz"].map(String::from));
    h.join(",")
}

fn row(q: &[f64], pose: &Pose) -> String {
    q.iter().chain(pose_fields(pose).iter()).map(|v| format!("{v:.17e}")).collect::<Vec<_>>().join(",")
}

fn read_rows(path: &Path) -> Vec<Vec<f64>> {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|v| v.trim().parse().unwrap_or(f64::NAN)).collect())
        .collect()
}

/// A URDF of the chain in canonical form: one revolute joint per joint (origin = its placement, axis z), then a
/// fixed joint to the tool frame `tool0`.
fn urdf(name: &str, chain: &Chain) -> String {
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<robot name=\"{name}\">\n  <link name=\"world\"/>\n  <link name=\"base\"/>\n"
    );
    let origin = |p: &Pose| {
        let (r, pi, y) = p.rotation.euler_angles();
        let t = p.translation.vector;
        format!("<origin xyz=\"{:.17e} {:.17e} {:.17e}\" rpy=\"{r:.17e} {pi:.17e} {y:.17e}\"/>", t.x, t.y, t.z)
    };
    let _ = writeln!(
        s,
        "  <joint name=\"world_base\" type=\"fixed\"><parent link=\"world\"/><child link=\"base\"/>{}</joint>",
        origin(chain.base())
    );
    let mut parent = "base".to_string();
    for (i, j) in chain.joints().iter().enumerate() {
        let child = format!("link{}", i + 1);
        let _ = writeln!(s, "  <link name=\"{child}\"/>");
        let _ = writeln!(
            s,
            "  <joint name=\"{}\" type=\"revolute\"><parent link=\"{parent}\"/><child link=\"{child}\"/>{}<axis xyz=\"0 0 1\"/><limit lower=\"{:.17e}\" upper=\"{:.17e}\" effort=\"100\" velocity=\"{}\"/></joint>",
            j.name,
            origin(&placement(j)),
            j.limits.min,
            j.limits.max,
            j.limits.max_vel
        );
        parent = child;
    }
    let _ = writeln!(s, "  <link name=\"tool0\"/>");
    let _ = writeln!(
        s,
        "  <joint name=\"flange\" type=\"fixed\"><parent link=\"{parent}\"/><child link=\"tool0\"/>{}</joint>",
        origin(&(chain.flange() * chain.tool()))
    );
    s.push_str("</robot>\n");
    s
}

/// The joint placement with its offset folded in: `P·Rz(offset)`.
fn placement(j: &teleglove_core::kinematics::Joint) -> Pose {
    j.placement * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), j.offset)
}

/// The chain as rows of a 4×4 fixed transform (row-major) and the joint's limits: the base times the first
/// placement, the other placements, then the flange times the tool (limits 0).
fn chain_table(chain: &Chain) -> String {
    let mut out = String::from("m00,m01,m02,m03,m10,m11,m12,m13,m20,m21,m22,m23,m30,m31,m32,m33,min,max\n");
    let mut line = |p: &Pose, lo: f64, hi: f64| {
        let m = p.to_homogeneous();
        let mut v: Vec<String> = (0..16).map(|k| format!("{:.17e}", m[(k / 4, k % 4)])).collect();
        v.push(format!("{lo:.17e}"));
        v.push(format!("{hi:.17e}"));
        out.push_str(&v.join(","));
        out.push('\n');
    };
    for (i, j) in chain.joints().iter().enumerate() {
        let p = if i == 0 { chain.base() * placement(j) } else { placement(j) };
        line(&p, j.limits.min, j.limits.max);
    }
    line(&(chain.flange() * chain.tool()), 0.0, 0.0);
    out
}

/// One tracking path: from a random configuration 0.2 rad inside the limits, `N_STEPS` steps of a random walk whose
/// per-joint step (≤ `MAX_STEP_RAD`) changes smoothly and reverses 0.05 rad before a limit. (The IK unit tests
/// rebuild these paths, `core/src/ik/tests.rs`, `bench_path`: change both together.)
fn track_path(chain: &Chain, rng: &mut Rng) -> Vec<Vec<f64>> {
    let mut q: Vec<f64> =
        chain.joints().iter().map(|j| j.limits.min + 0.2 + rng.next() * (j.limits.max - j.limits.min - 0.4)).collect();
    let mut v: Vec<f64> = (0..7).map(|_| (rng.next() * 2.0 - 1.0) * MAX_STEP_RAD).collect();
    let mut out = Vec::with_capacity(N_STEPS);
    for _ in 0..N_STEPS {
        out.push(q.clone());
        for i in 0..7 {
            let l = chain.joint_limits(i);
            v[i] = (v[i] + (rng.next() * 2.0 - 1.0) * 0.2 * MAX_STEP_RAD).clamp(-MAX_STEP_RAD, MAX_STEP_RAD);
            if q[i] + v[i] > l.max - 0.05 || q[i] + v[i] < l.min + 0.05 {
                v[i] = -v[i];
            }
            q[i] += v[i];
        }
    }
    out
}

/// Rows per path of the feasible-paths workload: 3 s at 100 Hz.
const FEASIBLE_STEPS: usize = 300;
/// Paths per robot of the feasible-paths workload.
const FEASIBLE_PATHS: usize = 500;
/// Row period of the feasible paths, s.
const FEASIBLE_DT_S: f64 = 0.01;

/// A generator of feasible paths (see [`feasible_path`]).
struct Variant {
    /// The workload's name in the file names (`DIR/<robot>_<name>.csv`; no underscore).
    name: &'static str,
    /// The paths keep at least this far from every joint limit, rad.
    margin_rad: f64,
    /// The sinusoids' frequencies are drawn from this range, Hz.
    freq_hz: (f64, f64),
    /// Whether the middle joints (2, 4, 6: the shoulder's, the elbow's and the wrist's singular angles) are centred
    /// near 0, so that the paths cross the singularities (those whose range holds 0 with 0.5 rad to spare on both
    /// sides: every one on the iiwa14 and the paper arm, joint 2 only on the Panda).
    through_singularities: bool,
    /// The generator's seed (plus the robot's index).
    seed: u64,
}

/// The feasible-paths workload: margin 0.2 rad, 0.05-0.3 Hz.
const FEASIBLE: Variant = Variant {
    name: "feasible",
    margin_rad: 0.2,
    freq_hz: (0.05, 0.3),
    through_singularities: false,
    seed: 0xFEA5_1B1E,
};

/// Its harder variant: margin 0.1 rad, 0.1-0.6 Hz (twice as fast), the middle joints swept through 0 (shoulder,
/// elbow and wrist singularities crossed), other seeds.
const HARD: Variant =
    Variant { name: "hard", margin_rad: 0.1, freq_hz: (0.1, 0.6), through_singularities: true, seed: 0x4A2D_0000 };

const VARIANTS: [&Variant; 2] = [&FEASIBLE, &HARD];

/// One feasible path: per joint, a centre and two sinusoids (random frequencies in the variant's range, random
/// phases) whose summed amplitude takes 40-100 % of the room between the centre and the limits less the variant's
/// margin: a smooth sweep of most of each joint's range that never comes closer to a limit than the margin. 300
/// rows, 10 ms apart.
fn feasible_path(chain: &Chain, rng: &mut Rng, v: &Variant) -> Vec<Vec<f64>> {
    use std::f64::consts::TAU;
    struct Joint {
        centre: f64,
        amp: [f64; 2],
        freq: [f64; 2],
        phase: [f64; 2],
    }
    let (f0, f1) = v.freq_hz;
    let joints: Vec<Joint> = chain
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let half = 0.5 * (j.limits.max - j.limits.min) - v.margin_rad;
            let total = (0.4 + 0.6 * rng.next()) * half;
            let mut centre = j.limits.mid() + (rng.next() * 2.0 - 1.0) * (half - total);
            // The room on both sides of 0 within the margin.
            let room = (j.limits.max - v.margin_rad).min(-j.limits.min - v.margin_rad);
            if v.through_singularities && i % 2 == 1 && room > 0.5 {
                // Centred near 0 and wide enough to cross it.
                centre = (rng.next() * 2.0 - 1.0) * 0.2 * room;
                let total = (0.5 + 0.5 * rng.next()) * (room - centre.abs());
                let split = 0.3 + 0.4 * rng.next();
                return Joint {
                    centre,
                    amp: [total * split, total * (1.0 - split)],
                    freq: [f0 + (f1 - f0) * rng.next(), f0 + (f1 - f0) * rng.next()],
                    phase: [rng.next() * TAU, rng.next() * TAU],
                };
            }
            let split = 0.3 + 0.4 * rng.next();
            Joint {
                centre,
                amp: [total * split, total * (1.0 - split)],
                freq: [f0 + (f1 - f0) * rng.next(), f0 + (f1 - f0) * rng.next()],
                phase: [rng.next() * TAU, rng.next() * TAU],
            }
        })
        .collect();
    (0..FEASIBLE_STEPS)
        .map(|k| {
            let t = k as f64 * FEASIBLE_DT_S;
            joints
                .iter()
                .map(|j| j.centre + (0..2).map(|h| j.amp[h] * (TAU * j.freq[h] * t + j.phase[h]).sin()).sum::<f64>())
                .collect()
        })
        .collect()
}

/// `ik_bench continuity [N]`: `N` more tracking paths per robot (default 500, other seeds than the bench's), solved
/// in this process with `track_max_jump_rad` `None`, 0.5 and 0.2 rad (the default), judged on every answer in
/// order, ClosestReachable ones included (what the pipeline would command): steps where a joint
/// moves more than 0.2 rad, paths with one, steps over 1 rad, ClosestReachable answers, the longest run of them
/// and their largest position residual.
fn continuity(n_paths: usize) {
    println!(
        "| robot | tracking | steps | jumps > 0.2 rad | paths with a jump | steps > 1 rad | closest-reachable | longest hold | paths ending held | worst hold residual |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (ri, name) in ROBOTS.iter().enumerate() {
        let chain = Robot::preset(name).unwrap().arm;
        let configs = [
            ("nearest answer (`None`)", None),
            ("continuity first, 0.5 rad", Some(0.5)),
            ("continuity first, 0.2 rad (the default)", Some(0.2)),
        ];
        for (label, max_jump) in configs {
            let mut rng = Rng(0xC0_471 + ri as u64);
            let cfg = SolverConfig { track_max_jump_rad: max_jump, ..SolverConfig::default() };
            let mut solver = Solver::with_config(&chain, cfg);
            let (mut steps, mut jumps, mut bad_paths, mut big, mut holds, mut longest, mut worst) =
                (0usize, 0usize, 0usize, 0usize, 0usize, 0usize, 0.0f64);
            let mut ending_held = 0usize;
            for _ in 0..n_paths {
                let path = track_path(&chain, &mut rng);
                solver.set_previous(Some(&path[0]));
                let mut prev = path[0].clone();
                let (mut bad, mut run) = (false, 0usize);
                for q in &path {
                    let sol = solver.solve(&chain.fk(q), Seed::Previous);
                    steps += 1;
                    let step = sol.q.iter().zip(&prev).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                    if step > 0.2 {
                        jumps += 1;
                        bad = true;
                    }
                    if step > 1.0 {
                        big += 1;
                    }
                    if sol.status == IkStatus::Converged {
                        run = 0;
                    } else {
                        holds += 1;
                        run += 1;
                        longest = longest.max(run);
                        worst = worst.max(sol.pos_residual_m);
                    }
                    prev = sol.q;
                }
                bad_paths += bad as usize;
                ending_held += (run > 0) as usize;
            }
            println!(
                "| {name} | {label} | {steps} | {jumps} | {bad_paths} of {n_paths} | {big} | {holds} | {longest} | {ending_held} | {} |",
                if holds > 0 { format!("{:.1} mm", worst * 1e3) } else { "–".into() }
            );
        }
    }
}

/// Writes the first `n_paths` paths of a variant for every robot (the same generator and seed as `gen`'s 500).
fn write_feasible(dir: &Path, n_paths: usize, v: &Variant) {
    fs::create_dir_all(dir).unwrap();
    for (ri, name) in ROBOTS.iter().enumerate() {
        let chain = Robot::preset(name).unwrap().arm;
        let mut rng = Rng(v.seed + ri as u64);
        let mut feasible = vec![header(7)];
        for _ in 0..n_paths {
            for q in feasible_path(&chain, &mut rng, v) {
                assert!(chain.within_limits(&q, 0.0), "a generated path leaves the limits");
                feasible.push(row(&q, &chain.fk(&q)));
            }
        }
        fs::write(dir.join(format!("{name}_{}.csv", v.name)), feasible.join("\n") + "\n").unwrap();
    }
}

/// The feasible-paths workloads, each written first (`write_feasible`, the first `n_paths` paths per robot): per
/// variant and robot (only `IK_BENCH_ROBOT` when it is set), the variant, the robot's name, its arm and its rows.
fn feasible_workloads(
    dir: &Path,
    n_paths: usize,
) -> impl Iterator<Item = (&'static Variant, &'static str, Chain, Vec<Vec<f64>>)> + '_ {
    let only = std::env::var("IK_BENCH_ROBOT").ok();
    VARIANTS.into_iter().flat_map(move |v| {
        write_feasible(dir, n_paths, v);
        let only = only.clone();
        ROBOTS.into_iter().filter(move |name| only.as_deref().is_none_or(|o| o == *name)).map(move |name| {
            let chain = Robot::preset(name).unwrap().arm;
            let rows = read_rows(&dir.join(format!("{name}_{}.csv", v.name)));
            (v, name, chain, rows)
        })
    })
}

/// `ik_bench feasible DIR [N]`: the feasible-paths workload and its harder variant alone, ours only (a quick
/// re-measurement): the first `N` paths per robot (500), solved and judged.
fn feasible_only(dir: &Path, n_paths: usize) {
    for (v, name, chain, rows) in feasible_workloads(dir, n_paths) {
        solve_feasible_ours(dir, &format!("{name}_{}_ours", v.name), &mut Solver::new(&chain), &rows);
    }
    judge_feasible(dir);
}

/// `ik_bench diagnose DIR [N]`: the feasible-paths workload and its harder variant (the first `N` paths per robot,
/// the same rows as `feasible`), solved as there, and every reconfiguration's first row diagnosed
/// ([`Solver::diagnose_end`]: why the previous answer could not follow, by a dense search near it and the path's
/// own configurations of the last 10 rows). Prints per robot and cause the reconfigurations and their rows.
fn diagnose(dir: &Path, n_paths: usize) {
    use teleglove_core::ik::diagnosis::EndCause;
    const WINDOW: usize = 10;
    let verbose = std::env::var_os("IK_BENCH_VERBOSE").is_some();
    let trace = std::env::var("IK_BENCH_TRACE").ok().and_then(|t| t.parse::<usize>().ok());
    let mut floors = String::new();
    print!("| robot | workload | reconfigurations (rows) |");
    for c in EndCause::ALL {
        print!(" {} |", c.as_str());
    }
    println!();
    println!("|---|---|---|{}", "---|".repeat(EndCause::ALL.len()));
    for (v, name, chain, rows) in feasible_workloads(dir, n_paths) {
        let targets: Vec<Pose> = rows.iter().map(|r| pose_from_fields(&r[7..])).collect();
        let mut solver = Solver::new(&chain);
        let mut counts: BTreeMap<EndCause, (usize, usize)> = BTreeMap::new();
        let (mut episodes, mut ep_rows) = (0usize, 0usize);
        let mut current: Option<EndCause> = None;
        let mut prev: Option<(Vec<f64>, IkStatus)> = None;
        // Per reconfiguration: the distance to the nearest answer on any branch at its first row (rad, largest
        // joint change; infinite when not diagnosed) and its rows.
        let mut lengths: Vec<(f64, usize, f64)> = Vec::new();
        for (i, target) in targets.iter().enumerate() {
            let k = i % FEASIBLE_STEPS;
            if k == 0 {
                prev = None;
                current = None;
            }
            let sol = solver.solve(target, if k == 0 { Seed::Mid } else { Seed::Previous });
            if trace == Some(i / FEASIBLE_STEPS) {
                let st = prev
                    .as_ref()
                    .map_or(0.0, |p| p.0.iter().zip(&sol.q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max));
                eprintln!(
                    "trace {k} {:?} step {st:.3} label {:?} own {:?} q {:?}",
                    sol.status,
                    solver.branch_label(&sol.q),
                    solver.branch_label(&rows[i][..7]),
                    sol.q.iter().map(|x| (x * 100.0).round() / 100.0).collect::<Vec<_>>()
                );
            }
            if sol.status == IkStatus::Reconfiguring {
                if current.is_none() {
                    let cause = match &prev {
                        Some((q, IkStatus::Converged)) => {
                            let path: Vec<&[f64]> = rows[i - k.min(WINDOW)..=i].iter().map(|r| &r[..7]).collect();
                            let d = solver.diagnose_end(&targets[i - 1], target, q, &path, 0.2);
                            if verbose {
                                eprintln!(
                                    "{name} {} path {} row {k}: {:?} (branch {:?}, path {:?}, steps {:.3}/{:.3})",
                                    v.name,
                                    i / FEASIBLE_STEPS,
                                    d.cause,
                                    d.branch,
                                    d.path_branch,
                                    d.same_branch_step,
                                    d.any_branch_step
                                );
                            }
                            lengths.push((d.any_branch_step, 0, solver.boundary_sin(q).unwrap_or(1.0)));
                            d.cause
                        }
                        _ => {
                            lengths.push((f64::INFINITY, 0, 1.0));
                            EndCause::Other
                        }
                    };
                    current = Some(cause);
                    episodes += 1;
                    counts.entry(cause).or_default().0 += 1;
                }
                ep_rows += 1;
                counts.entry(current.unwrap()).or_default().1 += 1;
                if let Some(l) = lengths.last_mut() {
                    l.1 += 1;
                }
            } else {
                current = None;
            }
            prev = Some((sol.q, sol.status));
        }
        print!("| {name} | {} | {episodes} ({ep_rows}) |", v.name);
        for c in EndCause::ALL {
            let (e, r) = counts.get(&c).copied().unwrap_or_default();
            print!(" {e} ({r}) |");
        }
        println!();
        // How short the reconfigurations could be: from the distance d to the nearest answer at the first row,
        // at least ceil(d / reconfigure_step) rows under the jump bound (the target moves on, so this is a
        // floor of the solver's own schedule), and d / (the fastest joint's velocity limit) on the arm.
        let step = SolverConfig::default().reconfigure_step_rad;
        let vmax = (0..chain.dof()).map(|j| chain.joint_limits(j).max_vel).fold(0.0, f64::max);
        if std::env::var_os("IK_BENCH_LENGTHS").is_some() {
            for l in &lengths {
                eprintln!("{name} {} {:.4} {} {:.4}", v.name, l.0, l.1, l.2);
            }
        }
        let mut d: Vec<f64> = lengths.iter().map(|l| l.0).filter(|x| x.is_finite()).collect();
        d.sort_by(f64::total_cmp);
        let floor_rows: usize = d.iter().map(|x| (x / step).ceil() as usize).sum();
        let within_50ms = d.iter().filter(|x| (*x / step).ceil() <= 5.0).count();
        let median = d.get(d.len() / 2).copied().unwrap_or(0.0);
        // The reconfigurations that start at a branch boundary (the last on-target answer within |sin| 0.1 of a
        // shoulder, elbow or wrist singularity).
        let at_boundary: Vec<_> = lengths.iter().filter(|l| l.2 < 0.1).collect();
        let _ = writeln!(
            floors,
            "| {name} | {} | {} of {episodes} | {median:.2} rad | {within_50ms} | {floor_rows} | {} | {:.0} ms | {} ({}) |",
            v.name,
            d.len(),
            lengths.iter().filter(|l| l.0.is_finite()).map(|l| l.1).sum::<usize>(),
            median / vmax * 1e3,
            at_boundary.len(),
            at_boundary.iter().map(|l| l.1).sum::<usize>(),
        );
    }
    println!();
    println!(
        "| robot | workload | diagnosed reconfigurations | median distance to the nearest answer | of them ≤ 5 rows at the jump bound | rows at the jump bound (floor) | rows taken | median at the fastest joint's velocity limit | starting at a branch boundary, sin below 0.1 (rows) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    print!("{floors}");
}

/// The oracle of [`branch_run`]'s forced switches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Oracle {
    /// The solver's own reconfiguration.
    None,
    /// A straight move to the path's own configuration.
    Path,
    /// A straight move to the nearest answer on the path's component (S-R-S; the path's configuration otherwise).
    Nearest,
}

/// One tracked run of the feasible rows for `ik_bench branches`: per path where the start is relative to the
/// path's own configuration, its rows on target and its reconfigurations; and every reconfiguration's length.
struct BranchRun {
    /// Per path: the start's placement, rows on target, reconfigurations.
    paths: Vec<(teleglove_core::ik::diagnosis::Placement, usize, usize)>,
    /// Rows per reconfiguration (forced switch), in order.
    episodes: Vec<usize>,
    /// Rows on target in all.
    on_target: usize,
    /// Rows where the path's own branch label changes (it crosses a shoulder, elbow or wrist singularity).
    path_crossings: usize,
    /// Reconfigurations with a branch change of the path since the start or the previous one.
    after_crossing: usize,
}

/// Tracks the feasible rows: each path from the solver's cold answer (or, `start_path`, the path's own first
/// configuration). With an `oracle`, every reconfiguration the solver starts is replaced by a straight joint-space
/// move, at most the solver's `reconfigure_step_rad` per row, from the last answer to the path's own configuration
/// or to the nearest answer on the path's component (both move with the path, and are re-chosen every row), after
/// which the solver tracks from there: a perfect choice of the switch's goal (a component known to stay open),
/// at the same speed. Not a solver: the oracle reads the path, the solver never does.
fn branch_run(chain: &Chain, rows: &[Vec<f64>], start_path: bool, oracle: Oracle) -> BranchRun {
    let targets: Vec<Pose> = rows.iter().map(|r| pose_from_fields(&r[7..])).collect();
    // A diagnostic: `IK_BENCH_RATE=<rad>` sets the redundancy rate (0: no self-motion, the nearest continuation).
    let mut config = SolverConfig::default();
    if let Some(rate) = std::env::var("IK_BENCH_RATE").ok().and_then(|r| r.parse().ok()) {
        config.redundancy_rate_rad = rate;
    }
    let mut solver = Solver::with_config(chain, config);
    let max_step = config.reconfigure_step_rad;
    let mut out =
        BranchRun { paths: Vec::new(), episodes: Vec::new(), on_target: 0, path_crossings: 0, after_crossing: 0 };
    for (p, path) in rows.chunks(FEASIBLE_STEPS).enumerate() {
        let base = p * FEASIBLE_STEPS;
        let (mut on, mut eps, mut run) = (0usize, 0usize, 0usize);
        let mut q: Vec<f64> = Vec::new();
        let mut moving = false;
        let mut placement = teleglove_core::ik::diagnosis::Placement::Unknown;
        let mut crossed = false;
        for (k, row) in path.iter().enumerate() {
            let target = &targets[base + k];
            let own = &row[..7];
            let mut reconfiguring = false;
            if k > 0 && solver.branch_label(own) != solver.branch_label(&path[k - 1][..7]) {
                out.path_crossings += 1;
                crossed = true;
            }
            if k == 0 {
                let sol = solver.solve(target, if start_path { Seed::Joints(own) } else { Seed::Mid });
                placement = solver.placement(target, &sol.q, own);
                q = sol.q;
            } else if moving {
                reconfiguring = true;
            } else {
                let sol = solver.solve(target, Seed::Previous);
                if sol.status == IkStatus::Reconfiguring {
                    reconfiguring = true;
                    if oracle != Oracle::None {
                        moving = true;
                    } else {
                        q = sol.q;
                    }
                } else {
                    q = sol.q;
                }
            }
            if moving {
                let goal = match oracle {
                    Oracle::Nearest => solver.nearest_on_component(target, &q, own).unwrap_or_else(|| own.to_vec()),
                    _ => own.to_vec(),
                };
                let own = &goal[..];
                let d = q.iter().zip(own).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                if d <= max_step {
                    q = own.to_vec();
                    moving = false;
                    reconfiguring = false;
                    solver.set_previous(Some(own));
                } else {
                    let f = max_step / d;
                    for (v, g) in q.iter_mut().zip(own) {
                        *v += (g - *v) * f;
                    }
                }
            }
            if reconfiguring {
                if run == 0 {
                    out.after_crossing += crossed as usize;
                    crossed = false;
                }
                run += 1;
            } else if run > 0 {
                out.episodes.push(run);
                eps += 1;
                run = 0;
            }
            if on_target(chain, &q, row, 1e-5) {
                on += 1;
            }
        }
        if run > 0 {
            out.episodes.push(run);
            eps += 1;
        }
        out.on_target += on;
        out.paths.push((placement, on, eps));
    }
    out
}

/// `ik_bench branches DIR [N]`: which branch the arm is on, and what a perfect choice of branch would give (the
/// feasible workload and its harder variant, the first `N` paths per robot). Three tables:
/// - per start placement (the solver's cold answer against the path's own first configuration: the same branch
///   and arc, the same branch on another arc, another branch): paths, their rows on target, reconfigurations per
///   path;
/// - the oracle bounds: rows on target and reconfigurations of the solver as it is, started on the path's own
///   configuration, with the oracle's switch goal ([`branch_run`]: the path's configuration, or the nearest answer
///   on the path's component), and with both;
/// - the lengths of the reconfigurations (rows of 10 ms), as is and with the two oracles.
fn branches(dir: &Path, n_paths: usize) {
    use teleglove_core::ik::diagnosis::Placement;
    let mut starts = String::new();
    let mut bounds = String::new();
    let mut lengths = String::new();
    let pct =
        |a: usize, b: usize| if b == 0 { "–".to_string() } else { format!("{:.3} %", 100.0 * a as f64 / b as f64) };
    for (v, name, chain, rows) in feasible_workloads(dir, n_paths) {
        let n_rows = rows.len();
        let runs: Vec<BranchRun> = [
            (false, Oracle::None),
            (true, Oracle::None),
            (false, Oracle::Path),
            (true, Oracle::Path),
            (false, Oracle::Nearest),
            (true, Oracle::Nearest),
        ]
        .iter()
        .map(|&(s, o)| branch_run(&chain, &rows, s, o))
        .collect();
        let _ = write!(starts, "| {name} | {} |", v.name);
        for pl in Placement::ALL {
            let sel: Vec<_> = runs[0].paths.iter().filter(|x| x.0 == pl).collect();
            if sel.is_empty() {
                starts.push_str(" 0 | – | – |");
                continue;
            }
            let on: usize = sel.iter().map(|x| x.1).sum();
            let eps: usize = sel.iter().map(|x| x.2).sum();
            let _ = write!(
                starts,
                " {} | {} | {:.2} |",
                sel.len(),
                pct(on, sel.len() * FEASIBLE_STEPS),
                eps as f64 / sel.len() as f64
            );
        }
        starts.push('\n');
        let _ = write!(
            bounds,
            "| {name} | {} | {} | {} ({} / {}; {}) |",
            v.name,
            runs[0].path_crossings,
            pct(runs[0].on_target, n_rows),
            runs[0].episodes.len(),
            runs[0].episodes.iter().sum::<usize>(),
            runs[0].after_crossing
        );
        for r in &runs[1..] {
            let _ = write!(
                bounds,
                " {} ({} / {}; {}) |",
                pct(r.on_target, n_rows),
                r.episodes.len(),
                r.episodes.iter().sum::<usize>(),
                r.after_crossing
            );
        }
        bounds.push('\n');
        for (label, r) in [
            ("as is", &runs[0]),
            ("oracle: the path's configuration", &runs[2]),
            ("oracle: nearest on the path's component", &runs[4]),
        ] {
            let mut e = r.episodes.clone();
            e.sort_unstable();
            let bins = [(1, 5), (6, 10), (11, 20), (21, usize::MAX)];
            let _ = write!(lengths, "| {name} | {} | {label} | {} |", v.name, e.len());
            for (lo, hi) in bins {
                let _ = write!(lengths, " {} |", e.iter().filter(|&&x| x >= lo && x <= hi).count());
            }
            let q = |f: f64| if e.is_empty() { 0 } else { e[((e.len() - 1) as f64 * f).round() as usize] * 10 };
            let _ = writeln!(lengths, " {} ms | {} ms | {} ms |", q(0.5), q(0.9), e.last().copied().unwrap_or(0) * 10);
        }
    }
    print!("| robot | workload |");
    for pl in Placement::ALL {
        print!(" {0}: paths | on target | reconfigurations per path |", pl.as_str());
    }
    println!("\n|---|---|{}", "---|".repeat(3 * Placement::ALL.len()));
    print!("{starts}");
    println!();
    println!(
        "| robot | workload | path's branch changes | as is: on target (reconfigurations / rows; after a branch change of the path) | start on the path | switch to the path | both | switch to the nearest on the path's component | start on the path and that |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    print!("{bounds}");
    println!();
    println!(
        "| robot | workload | switch goal | reconfigurations | 1-5 rows | 6-10 | 11-20 | > 20 | median | p90 | longest |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    print!("{lengths}");
}

/// `ik_bench crossings DIR [N]`: what the solver does where the path crosses a shoulder, elbow or wrist
/// singularity (the feasible workload and its harder variant, the first `N` paths per robot, solved as in
/// `feasible`). Per singular angle (its |sin| signed by the branch label's bit,
/// `Solver::singular_coordinates`): the path's crossings (the sign changes between two rows); of them, those the
/// solver met (within 3 rows its own coordinate came within one of its rows' change of 0, and below sin 0.1), and
/// of those the ones it followed (its sign changed too within 3 rows; and how many of those are then on the
/// path's own arc) or bounced at (it came back: a reversal of that angle's velocity, the answer nearest the
/// previous one on the old side). Then the reconfigurations, and how many come after (later in the
/// same path, with no reconfiguration between) a bounce at a crossing of the path, or after a path crossing the
/// solver did not meet (it was at another arm angle), or after a crossing it followed; the median joint-velocity
/// change in one row at a bounce (rad per row, largest joint); and the rows (on target, as both neighbours) where
/// a joint's acceleration (second difference over 10 ms²) exceeds its limit, the solver's and the path's own.
/// Reads the path for the diagnosis only; the solver never does.
fn crossings(dir: &Path, n_paths: usize) {
    use teleglove_core::ik::diagnosis::Placement;
    const WINDOW: usize = 3;
    const MET_SIN: f64 = 0.1;
    let verbose = std::env::var_os("IK_BENCH_VERBOSE").is_some();
    println!(
        "| robot | workload | path crossings (shoulder / elbow / wrist) | met by the solver | followed (then on the path's arc) | bounced (shoulder / elbow / wrist) | solver's own crossings | reconfigurations | after a bounce at a path crossing | after a path crossing not met | after a followed crossing only | median velocity change at a bounce | rows over the acceleration limit (the path's) | on target |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (v, name, chain, rows) in feasible_workloads(dir, n_paths) {
        let mut solver = Solver::new(&chain);
        let (mut crossings, mut met, mut followed, mut bounced, mut own) = ([0usize; 3], 0, 0, [0usize; 3], 0usize);
        let (mut reconf, mut after_bounce, mut after_unmet, mut on) = (0usize, 0usize, 0usize, 0usize);
        let (mut onto_path, mut after_followed) = (0usize, 0usize);
        let (mut acc_over, mut acc_over_path) = (0usize, 0usize);
        let mut dv: Vec<f64> = Vec::new();
        for (pi, path) in rows.chunks(FEASIBLE_STEPS).enumerate() {
            let mut qs: Vec<Vec<f64>> = Vec::with_capacity(path.len());
            let mut st: Vec<IkStatus> = Vec::with_capacity(path.len());
            for (k, row) in path.iter().enumerate() {
                let target = pose_from_fields(&row[7..]);
                let sol = solver.solve(&target, if k == 0 { Seed::Mid } else { Seed::Previous });
                on += on_target(&chain, &sol.q, row, 1e-5) as usize;
                qs.push(sol.q);
                st.push(sol.status);
            }
            // Rows (on target with both neighbours) where a joint's acceleration exceeds its limit, solver and path.
            for k in 1..path.len() - 1 {
                if (k - 1..=k + 1).any(|j| st[j] != IkStatus::Converged) {
                    continue;
                }
                let over = |a: &[f64], b: &[f64], c: &[f64]| {
                    (0..7).any(|i| {
                        let acc = (c[i] - 2.0 * b[i] + a[i]).abs() / (FEASIBLE_DT_S * FEASIBLE_DT_S);
                        acc > chain.joints()[i].limits.max_acc
                    })
                };
                acc_over += over(&qs[k - 1], &qs[k], &qs[k + 1]) as usize;
                acc_over_path += over(&path[k - 1], &path[k], &path[k + 1]) as usize;
            }
            let sc: Vec<[f64; 3]> = qs.iter().map(|q| solver.singular_coordinates(q).unwrap_or([1.0; 3])).collect();
            let pc: Vec<[f64; 3]> =
                path.iter().map(|r| solver.singular_coordinates(&r[..7]).unwrap_or([1.0; 3])).collect();
            // Per row: a bounce at a path crossing, a path crossing not met.
            let mut bounce_at = vec![false; path.len()];
            let mut unmet_at = vec![false; path.len()];
            let mut followed_at = vec![false; path.len()];
            for k in 1..path.len() {
                for b in 0..3 {
                    if (sc[k][b] < 0.0) != (sc[k - 1][b] < 0.0) {
                        own += 1;
                    }
                    if (pc[k][b] < 0.0) == (pc[k - 1][b] < 0.0) {
                        continue;
                    }
                    crossings[b] += 1;
                    let (lo, hi) = (k.saturating_sub(WINDOW).max(1), (k + WINDOW).min(path.len() - 1));
                    // Met: the solver's coordinate came within one of its own rows' change of 0 (it was at the
                    // singularity, where both sides reach the target).
                    let min_sin = (lo - 1..=hi).map(|j| sc[j][b].abs()).fold(f64::INFINITY, f64::min);
                    let row_change = (lo..=hi).map(|j| (sc[j][b] - sc[j - 1][b]).abs()).fold(0.0, f64::max);
                    if min_sin >= MET_SIN.min(row_change) {
                        unmet_at[k] = true;
                        continue;
                    }
                    met += 1;
                    if (lo..=hi).any(|j| (sc[j][b] < 0.0) != (sc[j - 1][b] < 0.0)) {
                        followed += 1;
                        followed_at[k] = true;
                        let target = pose_from_fields(&path[hi][7..]);
                        if solver.placement(&target, &qs[hi], &path[hi][..7]) == Placement::SameArc {
                            onto_path += 1;
                        }
                        continue;
                    }
                    bounced[b] += 1;
                    bounce_at[k] = true;
                    if verbose {
                        let around =
                            |c: &[[f64; 3]]| (lo - 1..=hi).map(|j| format!("{:.3}", c[j][b])).collect::<Vec<_>>();
                        eprintln!(
                            "{name} {} path {pi} row {k} angle {b}: solver {:?} path {:?} status {:?}",
                            v.name,
                            around(&sc),
                            around(&pc),
                            &st[lo - 1..=hi]
                        );
                    }
                    // The bounce's row: the solver's smallest |sin| in the window.
                    let j = (lo..hi).min_by(|&a, &c| sc[a][b].abs().total_cmp(&sc[c][b].abs())).unwrap_or(k);
                    if j >= 1 && j + 1 < path.len() {
                        let d = (0..7)
                            .map(|i| ((qs[j + 1][i] - qs[j][i]) - (qs[j][i] - qs[j - 1][i])).abs())
                            .fold(0.0, f64::max);
                        dv.push(d);
                    }
                }
            }
            let (mut saw_bounce, mut saw_unmet, mut saw_followed) = (false, false, false);
            for k in 0..path.len() {
                saw_bounce |= bounce_at[k];
                saw_unmet |= unmet_at[k];
                saw_followed |= followed_at[k];
                if st[k] == IkStatus::Reconfiguring && (k == 0 || st[k - 1] != IkStatus::Reconfiguring) {
                    reconf += 1;
                    after_bounce += saw_bounce as usize;
                    after_unmet += (saw_unmet && !saw_bounce) as usize;
                    after_followed += (saw_followed && !saw_unmet && !saw_bounce) as usize;
                    saw_bounce = false;
                    saw_unmet = false;
                    saw_followed = false;
                }
            }
        }
        dv.sort_by(f64::total_cmp);
        let med = dv.get(dv.len() / 2).map_or("–".to_string(), |d| format!("{d:.3} rad"));
        println!(
            "| {name} | {} | {} / {} / {} | {met} | {followed} ({onto_path}) | {} / {} / {} | {own} | {reconf} | {after_bounce} | {after_unmet} | {after_followed} | {med} | {acc_over} ({acc_over_path}) | {:.3} % |",
            v.name,
            crossings[0],
            crossings[1],
            crossings[2],
            bounced[0],
            bounced[1],
            bounced[2],
            100.0 * on as f64 / rows.len() as f64
        );
    }
}

fn generate(dir: &Path) {
    fs::create_dir_all(dir).unwrap();
    for (ri, name) in ROBOTS.iter().enumerate() {
        let chain = Robot::preset(name).unwrap().arm;
        let mut rng = Rng(0xC01D + ri as u64);
        let mut cold = vec![header(7)];
        for _ in 0..N_COLD {
            let q: Vec<f64> =
                chain.joints().iter().map(|j| j.limits.min + rng.next() * (j.limits.max - j.limits.min)).collect();
            cold.push(row(&q, &chain.fk(&q)));
        }
        fs::write(dir.join(format!("{name}_cold.csv")), cold.join("\n") + "\n").unwrap();
        let mut track = vec![header(7)];
        for _ in 0..N_PATHS {
            for q in track_path(&chain, &mut rng) {
                track.push(row(&q, &chain.fk(&q)));
            }
        }
        fs::write(dir.join(format!("{name}_track.csv")), track.join("\n") + "\n").unwrap();
        fs::write(dir.join(format!("{name}.urdf")), urdf(name, &chain)).unwrap();
        fs::write(dir.join(format!("{name}_chain.csv")), chain_table(&chain)).unwrap();
    }
    for v in VARIANTS {
        write_feasible(dir, FEASIBLE_PATHS, v);
    }
}

/// This thread's CPU time, ns (`CLOCK_THREAD_CPUTIME_ID` through the `cpu-time` crate): unlike wall-clock time it
/// does not count the time the thread waits for a core, so its mean over a workload stays honest on a loaded
/// machine.
fn thread_cpu_ns() -> u128 {
    cpu_time::ThreadTime::try_now().map_or(0, |t| t.as_duration().as_nanos())
}

/// Writes the mean CPU time per call of a workload (`DIR/<robot>_<workload>_<solver>.cpu`, ns).
fn write_cpu(path: &Path, cpu_ns: u128, calls: usize) {
    fs::write(path, format!("{}\n", cpu_ns as f64 / calls.max(1) as f64)).unwrap();
}

fn write_solutions(path: &Path, sols: &[(Option<Vec<f64>>, u128)]) {
    let mut out = vec!["q1,q2,q3,q4,q5,q6,q7,time_ns".to_string()];
    for (q, t) in sols {
        let qs = match q {
            Some(q) => q.iter().map(|v| format!("{v:.17e}")).collect::<Vec<_>>().join(","),
            None => ",,,,,,".to_string(),
        };
        out.push(format!("{qs},{t}"));
    }
    fs::write(path, out.join("\n") + "\n").unwrap();
}

/// The `k` crate's arm built from our canonical chain (both were checked against an independent FK).
fn k_arm(chain: &Chain) -> k::SerialChain<f64> {
    use k::nalgebra as kna;
    let iso = |p: &Pose| {
        let t = p.translation.vector;
        let q = p.rotation.quaternion();
        (
            kna::Translation3::new(t.x, t.y, t.z),
            kna::UnitQuaternion::from_quaternion(kna::Quaternion::new(q.w, q.i, q.j, q.k)),
        )
    };
    let mut nodes = Vec::new();
    for (i, j) in chain.joints().iter().enumerate() {
        let (t, r) = iso(&if i == 0 { chain.base() * placement(j) } else { placement(j) });
        nodes.push(
            k::NodeBuilder::<f64>::new()
                .name(&j.name)
                .translation(t)
                .rotation(r)
                .joint_type(k::JointType::Rotational { axis: kna::Vector3::z_axis() })
                .limits(Some(k::joint::Range::new(j.limits.min, j.limits.max)))
                .into_node(),
        );
    }
    let (t, r) = iso(&(chain.flange() * chain.tool()));
    nodes.push(
        k::NodeBuilder::<f64>::new()
            .name("tool0")
            .translation(t)
            .rotation(r)
            .joint_type(k::JointType::Fixed)
            .into_node(),
    );
    for w in nodes.windows(2) {
        w[1].set_parent(&w[0]);
    }
    k::SerialChain::from_end(nodes.last().unwrap())
}

fn k_target(p: &Pose) -> k::nalgebra::Isometry3<f64> {
    use k::nalgebra as kna;
    let f = pose_fields(p);
    kna::Isometry3::from_parts(
        kna::Translation3::new(f[0], f[1], f[2]),
        kna::UnitQuaternion::from_quaternion(kna::Quaternion::new(f[3], f[4], f[5], f[6])),
    )
}

/// Our solver over the target rows, every row from `seed`: `Seed::Mid` for the cold targets; `Seed::Previous` for
/// the tracking paths, each path started from its first configuration. Writes `DIR/<stem>.cpu` and
/// `DIR/<stem>.sol.csv`.
fn solve_ours(dir: &Path, stem: &str, solver: &mut Solver, rows: &[Vec<f64>], seed: Seed<'_>) {
    let mut sols = Vec::with_capacity(rows.len());
    let cpu0 = thread_cpu_ns();
    for (i, r) in rows.iter().enumerate() {
        if seed == Seed::Previous && i % N_STEPS == 0 {
            solver.set_previous(Some(&r[..7]));
        }
        let target = pose_from_fields(&r[7..]);
        let t0 = Instant::now();
        let sol = solver.solve(&target, seed);
        let dt = t0.elapsed().as_nanos();
        sols.push(((sol.status == IkStatus::Converged).then_some(sol.q), dt));
    }
    write_cpu(&dir.join(format!("{stem}.cpu")), thread_cpu_ns() - cpu0, rows.len());
    write_solutions(&dir.join(format!("{stem}.sol.csv")), &sols);
}

/// A status as a number of the solution files' `status` column: 0 converged, 1 closest reachable,
/// 2 reconfiguring, 3 failed.
fn status_code(status: IkStatus) -> u8 {
    match status.as_str() {
        "converged" => 0,
        "closest_reachable" => 1,
        "reconfiguring" => 2,
        _ => 3,
    }
}

/// Our solver over the feasible paths: each path starts from the solver's own cold answer to its first target
/// (`Seed::Mid`, so the arm starts in whatever branch and arm angle the solver prefers, not the path's own), then
/// tracks with `Seed::Previous`. Every answer is written with its status (what the pipeline would command).
fn solve_feasible_ours(dir: &Path, stem: &str, solver: &mut Solver, rows: &[Vec<f64>]) {
    let targets: Vec<Pose> = rows.iter().map(|r| pose_from_fields(&r[7..])).collect();
    let mut sols = Vec::with_capacity(rows.len());
    // The thread CPU time covers the solves only (the answers are formatted afterwards).
    let cpu0 = thread_cpu_ns();
    // A diagnostic: `IK_BENCH_START=path` starts each path from its own first configuration instead.
    let from_path = std::env::var("IK_BENCH_START").is_ok_and(|s| s == "path");
    for (i, target) in targets.iter().enumerate() {
        let seed = match (i % FEASIBLE_STEPS == 0, from_path) {
            (true, true) => Seed::Joints(&rows[i][..7]),
            (true, false) => Seed::Mid,
            (false, _) => Seed::Previous,
        };
        let t0 = Instant::now();
        let sol = solver.solve(target, seed);
        sols.push((sol, t0.elapsed().as_nanos()));
    }
    write_cpu(&dir.join(format!("{stem}.cpu")), thread_cpu_ns() - cpu0, rows.len());
    let mut out = vec!["q1,q2,q3,q4,q5,q6,q7,time_ns,status".to_string()];
    for (sol, dt) in sols {
        let qs = sol.q.iter().map(|v| format!("{v:.17e}")).collect::<Vec<_>>().join(",");
        out.push(format!("{qs},{dt},{}", status_code(sol.status)));
    }
    fs::write(dir.join(format!("{stem}.sol.csv")), out.join("\n") + "\n").unwrap();
}

fn run(dir: &Path) {
    use k::InverseKinematicsSolver as _;
    let only = std::env::var("IK_BENCH_ROBOT").ok();
    for name in ROBOTS {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let chain = Robot::preset(name).unwrap().arm;
        let cold = read_rows(&dir.join(format!("{name}_cold.csv")));
        let track = read_rows(&dir.join(format!("{name}_track.csv")));
        let mid = chain.mid();
        // Ours, cold.
        let mut solver = Solver::new(&chain);
        for r in cold.iter().take(200) {
            solver.solve(&pose_from_fields(&r[7..]), Seed::Mid);
        }
        solve_ours(dir, &format!("{name}_cold_ours"), &mut solver, &cold, Seed::Mid);
        // Ours, tracking: each path starts from its first configuration, then from the previous answer.
        solve_ours(dir, &format!("{name}_track_ours"), &mut solver, &track, Seed::Previous);
        // Ours, tracking with the nearest answer that reaches the target however far (no continuity first).
        let cfg = SolverConfig { track_max_jump_rad: None, ..SolverConfig::default() };
        solve_ours(
            dir,
            &format!("{name}_track_ours-nearest"),
            &mut Solver::with_config(&chain, cfg),
            &track,
            Seed::Previous,
        );
        for v in VARIANTS {
            let rows = read_rows(&dir.join(format!("{name}_{}.csv", v.name)));
            solve_feasible_ours(dir, &format!("{name}_{}_ours", v.name), &mut Solver::new(&chain), &rows);
        }
        if std::env::var_os("IK_BENCH_ONLY_OURS").is_some() {
            eprintln!("ik_bench run: {name} done (ours only)");
            continue;
        }
        // The k crate, cold from the middle of the limits.
        let arm = k_arm(&chain);
        let ksolver = k::JacobianIkSolver::new(1e-5, 1e-5, 1.0, 100);
        let mut sols = Vec::with_capacity(cold.len());
        let cpu0 = thread_cpu_ns();
        for r in &cold {
            let target = k_target(&pose_from_fields(&r[7..]));
            arm.set_joint_positions_unchecked(&mid);
            let t0 = Instant::now();
            let res = ksolver.solve(&arm, &target);
            let dt = t0.elapsed().as_nanos();
            sols.push((res.ok().map(|_| arm.joint_positions()), dt));
        }
        write_cpu(&dir.join(format!("{name}_cold_k.cpu")), thread_cpu_ns() - cpu0, cold.len());
        write_solutions(&dir.join(format!("{name}_cold_k.sol.csv")), &sols);
        let mut sols = Vec::with_capacity(track.len());
        let cpu0 = thread_cpu_ns();
        for (i, r) in track.iter().enumerate() {
            if i % N_STEPS == 0 {
                arm.set_joint_positions_unchecked(&r[..7]);
            }
            let target = k_target(&pose_from_fields(&r[7..]));
            let before = arm.joint_positions();
            let t0 = Instant::now();
            let res = ksolver.solve(&arm, &target);
            let dt = t0.elapsed().as_nanos();
            if res.is_err() {
                arm.set_joint_positions_unchecked(&before);
            }
            sols.push((res.ok().map(|_| arm.joint_positions()), dt));
        }
        write_cpu(&dir.join(format!("{name}_track_k.cpu")), thread_cpu_ns() - cpu0, track.len());
        write_solutions(&dir.join(format!("{name}_track_k.sol.csv")), &sols);
        eprintln!("ik_bench run: {name} done");
    }
}

fn stats(times: &mut [f64]) -> (f64, f64, f64, f64) {
    times.sort_by(f64::total_cmp);
    let n = times.len().max(1);
    let mean = times.iter().sum::<f64>() / n as f64;
    let pct = |p: f64| times[((p * (n - 1) as f64).round() as usize).min(n - 1)];
    (mean, pct(0.5), pct(0.99), *times.last().unwrap_or(&0.0))
}

fn fmt_us(ns: f64) -> String {
    if ns >= 1e6 { format!("{:.2} ms", ns / 1e6) } else { format!("{:.2} µs", ns / 1e3) }
}

fn judge(dir: &Path) {
    let mut files: Vec<_> = fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.to_string_lossy().ends_with(".sol.csv"))
        .collect();
    files.sort();
    let mut table: BTreeMap<(String, String), Vec<String>> = BTreeMap::new();
    for f in files {
        let stem = f.file_name().unwrap().to_string_lossy().trim_end_matches(".sol.csv").to_string();
        let mut parts = stem.splitn(3, '_');
        let (robot, workload, solver) = (parts.next().unwrap(), parts.next().unwrap(), parts.next().unwrap_or("?"));
        if VARIANTS.iter().any(|v| v.name == workload) {
            continue;
        }
        let chain = Robot::preset(robot).unwrap().arm;
        let targets = read_rows(&dir.join(format!("{robot}_{workload}.csv")));
        let sols = read_rows(&f);
        if sols.len() != targets.len() {
            eprintln!("{}: {} rows for {} targets, skipped", f.display(), sols.len(), targets.len());
            continue;
        }
        let (mut ok5, mut ok4, mut jumps) = (0usize, 0usize, 0usize);
        let mut times = Vec::with_capacity(sols.len());
        let mut prev: Option<Vec<f64>> = None;
        for (i, (s, t)) in sols.iter().zip(&targets).enumerate() {
            times.push(s[7]);
            if workload == "track" && i % N_STEPS == 0 {
                prev = Some(t[..7].to_vec());
            }
            let q = &s[..7];
            if q.iter().any(|v| !v.is_finite()) || !chain.within_limits(q, 1e-6) {
                continue;
            }
            let qc: Vec<f64> = q.iter().enumerate().map(|(j, v)| chain.joint_limits(j).clamp(*v)).collect();
            let reached = chain.fk(&qc);
            let target = pose_from_fields(&t[7..]);
            let dp: Vector3<f64> = reached.translation.vector - target.translation.vector;
            let dw = (target.rotation * reached.rotation.inverse()).scaled_axis();
            let err = dp.amax().max(dw.amax());
            if err <= 1e-5 {
                ok5 += 1;
            }
            if err <= 1e-4 {
                ok4 += 1;
            }
            if workload == "track" {
                if let Some(p) = &prev
                    && p.iter().zip(q).any(|(a, b)| (a - b).abs() > 0.2)
                {
                    jumps += 1;
                }
                prev = Some(q.to_vec());
            }
        }
        let n = sols.len() as f64;
        let (mean, median, p99, max) = stats(&mut times);
        let cpu = fs::read_to_string(dir.join(format!("{stem}.cpu")))
            .ok()
            .and_then(|t| t.trim().parse::<f64>().ok())
            .map_or_else(|| "–".to_string(), fmt_us);
        table.entry((robot.to_string(), workload.to_string())).or_default().push(format!(
            "| {robot} | {workload} | {solver} | {:.2} % | {:.2} % | {} | {cpu} | {} | {} | {} | {} |",
            100.0 * ok5 as f64 / n,
            100.0 * ok4 as f64 / n,
            fmt_us(mean),
            fmt_us(median),
            fmt_us(p99),
            fmt_us(max),
            if workload == "track" { jumps.to_string() } else { "–".into() }
        ));
    }
    println!(
        "| robot | workload | solver | ok @1e-5 | ok @1e-4 | mean | mean CPU | median | p99 | max | jumps > 0.2 rad |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for rows in table.values() {
        for r in rows {
            println!("{r}");
        }
    }
}

/// Whether joint values `q` reach the target row `t` (`x, y, z, qw, qx, qy, qz` from index 7) inside the limits
/// (1e-6 rad slack): position error ≤ `tol` m and rotation angle ≤ `tol` rad, by our own FK.
fn on_target(chain: &Chain, q: &[f64], t: &[f64], tol: f64) -> bool {
    if q.len() < 7 || q.iter().any(|v| !v.is_finite()) || !chain.within_limits(q, 1e-6) {
        return false;
    }
    let qc: Vec<f64> = q.iter().enumerate().map(|(j, v)| chain.joint_limits(j).clamp(*v)).collect();
    let reached = chain.fk(&qc);
    let target = pose_from_fields(&t[7..]);
    let dp = (reached.translation.vector - target.translation.vector).norm();
    let dw = (target.rotation * reached.rotation.inverse()).angle();
    dp <= tol && dw <= tol
}

/// The feasible-paths table: per robot and solver, the rows on target at 1e-5 (m and rad), the holds (rows off
/// target outside a reconfiguration, and the longest run of them in ms), the reconfigurations (runs of rows with
/// the status `reconfiguring`, ours only) and their longest run, jumps (rows where a joint moves more than 0.2 rad
/// from the previous answer of the path), and the wall-clock time per call.
fn judge_feasible(dir: &Path) {
    let mut files: Vec<_> = fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p.to_string_lossy();
            name.ends_with(".sol.csv") && VARIANTS.iter().any(|v| name.contains(&format!("_{}_", v.name)))
        })
        .collect();
    files.sort();
    println!();
    println!(
        "| robot | workload | solver | rows | on target @1e-5 | held rows | longest hold | reconfigurations | reconfiguring rows | longest reconfiguration | jumps > 0.2 rad | mean | mean CPU | p99 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let ms = |rows: usize| format!("{:.0} ms", rows as f64 * FEASIBLE_DT_S * 1e3);
    for f in files {
        let stem = f.file_name().unwrap().to_string_lossy().trim_end_matches(".sol.csv").to_string();
        let mut parts = stem.splitn(3, '_');
        let (robot, workload, solver) = (parts.next().unwrap(), parts.next().unwrap(), parts.next().unwrap_or("?"));
        let chain = Robot::preset(robot).unwrap().arm;
        let targets = read_rows(&dir.join(format!("{robot}_{workload}.csv")));
        let sols = read_rows(&f);
        if sols.len() != targets.len() {
            eprintln!("{}: {} rows for {} targets, skipped", f.display(), sols.len(), targets.len());
            continue;
        }
        let (mut ok, mut held, mut longest_hold, mut run_hold) = (0usize, 0usize, 0usize, 0usize);
        let (mut reconf, mut reconf_rows, mut longest_reconf, mut run_reconf) = (0usize, 0usize, 0usize, 0usize);
        let mut jumps = 0usize;
        let mut times = Vec::with_capacity(sols.len());
        let mut prev: Option<Vec<f64>> = None;
        for (i, (s, t)) in sols.iter().zip(&targets).enumerate() {
            if i % FEASIBLE_STEPS == 0 {
                prev = None;
                run_hold = 0;
                run_reconf = 0;
            }
            times.push(s[7]);
            let q = &s[..7];
            let present = q.iter().all(|v| v.is_finite());
            let reconfiguring = s.get(8).is_some_and(|c| *c == 2.0);
            if on_target(&chain, q, t, 1e-5) {
                ok += 1;
                run_hold = 0;
            } else if !reconfiguring {
                held += 1;
                run_hold += 1;
                longest_hold = longest_hold.max(run_hold);
            }
            if reconfiguring {
                reconf += (run_reconf == 0) as usize;
                reconf_rows += 1;
                run_reconf += 1;
                longest_reconf = longest_reconf.max(run_reconf);
            } else {
                run_reconf = 0;
            }
            if present {
                if let Some(p) = &prev
                    && p.iter().zip(q).any(|(a, b)| (a - b).abs() > 0.2)
                {
                    jumps += 1;
                }
                prev = Some(q.to_vec());
            }
        }
        let n = sols.len();
        let (mean, _, p99, _) = stats(&mut times);
        let cpu = fs::read_to_string(dir.join(format!("{stem}.cpu")))
            .ok()
            .and_then(|t| t.trim().parse::<f64>().ok())
            .map_or_else(|| "–".to_string(), fmt_us);
        let has_status = sols.first().is_some_and(|s| s.len() > 8);
        println!(
            "| {robot} | {workload} | {solver} | {n} | {:.3} % | {held} | {} | {} | {} | {} | {jumps} | {} | {cpu} | {} |",
            100.0 * ok as f64 / n as f64,
            ms(longest_hold),
            if has_status { reconf.to_string() } else { "–".into() },
            if has_status { reconf_rows.to_string() } else { "–".into() },
            if has_status { ms(longest_reconf) } else { "–".into() },
            fmt_us(mean),
            fmt_us(p99),
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = Path::new(args.get(1).map(String::as_str).unwrap_or("target/ik-bench"));
    match args.first().map(String::as_str) {
        Some("gen") => generate(dir),
        Some("run") => run(dir),
        Some("judge") => {
            judge(dir);
            judge_feasible(dir);
        }
        Some("feasible") => feasible_only(dir, args.get(2).and_then(|n| n.parse().ok()).unwrap_or(FEASIBLE_PATHS)),
        Some("diagnose") => diagnose(dir, args.get(2).and_then(|n| n.parse().ok()).unwrap_or(FEASIBLE_PATHS)),
        Some("branches") => branches(dir, args.get(2).and_then(|n| n.parse().ok()).unwrap_or(FEASIBLE_PATHS)),
        Some("crossings") => crossings(dir, args.get(2).and_then(|n| n.parse().ok()).unwrap_or(FEASIBLE_PATHS)),
        Some("continuity") => continuity(args.get(1).and_then(|n| n.parse().ok()).unwrap_or(500)),
        _ => eprintln!(
            "usage: ik_bench gen|run|judge DIR, ik_bench feasible|diagnose|branches|crossings DIR [N_PATHS], or ik_bench continuity [N_PATHS]"
        ),
    }
}
