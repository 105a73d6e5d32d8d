//! `teleglove ik` through the real binary: a small file of target poses (reachable, out of reach, not finite) in,
//! joint values, status, residuals and solve times out, checked by our own forward kinematics.
//!
//! The binary is built before the tests (`cargo xtask test` does it), never by them: `TELEGLOVE_BIN`, or the
//! debug build in the target directory (cargo does not export `CARGO_BIN_EXE_*` across packages).

use std::{
    path::{Path, PathBuf},
    process::{Command, Output},
};

use crate::nodes::teleglove;
use teleglove_core::{geometry::Pose, kinematics::Chain, robot::Robot};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("teleglove-e2e-ik-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run_ik(robot: &str, poses: &Path, out: &Path, seed: &str) -> Output {
    Command::new(teleglove())
        .args(["ik", "--robot", robot, "--poses"])
        .arg(poses)
        .arg("--out")
        .arg(out)
        .args(["--seed", seed])
        .env("RUST_LOG", "warn")
        .output()
        .expect("teleglove runs")
}

/// Seeded in-limit configurations (xorshift), `margin` rad inside the limits.
fn configs(chain: &Chain, n: usize, seed: u64, margin: f64) -> Vec<Vec<f64>> {
    let mut s = seed;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            chain
                .joints()
                .iter()
                .map(|j| j.limits.min + margin + next() * (j.limits.max - j.limits.min - 2.0 * margin))
                .collect()
        })
        .collect()
}

fn pose_row(p: &Pose) -> String {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    format!("{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e}", t.x, t.y, t.z, q.w, q.i, q.j, q.k)
}

/// The output rows: joints, status, position residual, orientation residual, solve time.
struct Row {
    q: Vec<f64>,
    status: String,
    pos_m: f64,
    rot_rad: f64,
}

fn read_out(path: &Path, chain: &Chain) -> Vec<Row> {
    let text = std::fs::read_to_string(path).expect("the output file exists");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let mut want: Vec<&str> = chain.joint_names();
    want.extend(["status", "pos_residual_m", "rot_residual_rad", "solve_ns"]);
    assert_eq!(header, want, "output header");
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), chain.dof() + 4, "fields of {l:?}");
            let n = chain.dof();
            let ns: u64 = f[n + 3].parse().unwrap_or_else(|_| panic!("solve_ns {:?} is not an integer", f[n + 3]));
            assert!(ns > 0);
            Row {
                q: f[..n].iter().map(|v| v.parse().expect("a joint value")).collect(),
                status: f[n].to_string(),
                pos_m: f[n + 1].parse().expect("a position residual"),
                rot_rad: f[n + 2].parse().expect("an orientation residual"),
            }
        })
        .collect()
}

fn check_reached(chain: &Chain, row: &Row, target: &Pose, tol: f64) {
    assert_eq!(row.status, "converged");
    assert!(chain.within_limits(&row.q, 0.0), "q {:?} outside the limits", row.q);
    // The file holds 12 decimals per joint: our FK of the printed joints reaches the target to ~1e-11.
    let reached = chain.fk(&row.q);
    let dp = (reached.translation.vector - target.translation.vector).norm();
    let dr = reached.rotation.angle_to(&target.rotation);
    assert!(dp <= tol && dr <= tol, "FK of the printed answer is {dp:e} m, {dr:e} rad off");
    assert!(row.pos_m <= 1e-9 && row.rot_rad <= 1e-9, "residuals {} m {} rad", row.pos_m, row.rot_rad);
}

#[test]
fn ik_cli_solves_a_poses_file_cold_and_tracking() {
    for robot in ["iiwa14", "panda"] {
        let chain = Robot::preset(robot).unwrap().arm;
        let dir = scratch(robot);
        // Cold: ten random reachable targets, one out of reach, one not finite.
        let cold = configs(&chain, 10, 0x1C0 + robot.len() as u64, 0.0);
        let targets: Vec<Pose> = cold.iter().map(|q| chain.fk(q)).collect();
        let mut text = String::from("x,y,z,qw,qx,qy,qz\n");
        for t in &targets {
            text.push_str(&pose_row(t));
            text.push('\n');
        }
        text.push_str("3.0,0.0,0.5,1.0,0.0,0.0,0.0\n");
        text.push_str("NaN,0.0,0.5,1.0,0.0,0.0,0.0\n");
        let poses = dir.join("cold.csv");
        std::fs::write(&poses, text).unwrap();
        let out = dir.join("cold_out.csv");
        let res = run_ik(robot, &poses, &out, "mid");
        assert!(res.status.success(), "{robot}: {}", String::from_utf8_lossy(&res.stderr));
        let rows = read_out(&out, &chain);
        assert_eq!(rows.len(), targets.len() + 2);
        for (row, t) in rows.iter().zip(&targets) {
            check_reached(&chain, row, t, 1e-9);
        }
        let far = &rows[targets.len()];
        assert_eq!(far.status, "closest_reachable", "{robot}: a target 3 m away");
        assert!(far.pos_m > 1.0 && far.pos_m.is_finite() && chain.within_limits(&far.q, 0.0));
        let bad = &rows[targets.len() + 1];
        assert_eq!(bad.status, "failed");
        assert!(bad.pos_m.is_infinite() && bad.rot_rad.is_infinite());
        assert!(bad.q.iter().all(|v| v.is_finite()) && chain.within_limits(&bad.q, 0.0));

        // Tracking: a smooth path, each row from the previous answer; no step may exceed 0.05 rad.
        let start = &configs(&chain, 1, 0x7AC, 0.4)[0];
        let path: Vec<Vec<f64>> = (0..50)
            .map(|k| start.iter().enumerate().map(|(i, v)| v + 0.002 * k as f64 * (1.0 + 0.1 * i as f64)).collect())
            .collect();
        let targets: Vec<Pose> = path.iter().map(|q| chain.fk(q)).collect();
        let mut text = String::from("x,y,z,qw,qx,qy,qz\n");
        for t in &targets {
            text.push_str(&pose_row(t));
            text.push('\n');
        }
        let poses = dir.join("track.csv");
        std::fs::write(&poses, text).unwrap();
        let out = dir.join("track_out.csv");
        let res = run_ik(robot, &poses, &out, "previous");
        assert!(res.status.success(), "{robot}: {}", String::from_utf8_lossy(&res.stderr));
        let rows = read_out(&out, &chain);
        assert_eq!(rows.len(), targets.len());
        for (row, t) in rows.iter().zip(&targets) {
            check_reached(&chain, row, t, 1e-9);
        }
        for w in rows.windows(2).skip(1) {
            let step = w[0].q.iter().zip(&w[1].q).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(step <= 0.05, "{robot}: a tracking step of {step} rad");
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn ik_cli_takes_a_robot_file_and_rejects_a_bad_header() {
    let dir = scratch("file");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf();
    let robot_file = root.join("robots/paper.toml");
    let chain = Robot::from_toml_str(&std::fs::read_to_string(&robot_file).unwrap()).unwrap().arm;
    let q = &configs(&chain, 1, 0xF11E, 0.0)[0];
    let target = chain.fk(q);
    let poses = dir.join("one.csv");
    std::fs::write(&poses, format!("x,y,z,qw,qx,qy,qz\n{}\n", pose_row(&target))).unwrap();
    let out = dir.join("one_out.csv");
    let res = run_ik(robot_file.to_str().unwrap(), &poses, &out, "mid");
    assert!(res.status.success(), "{}", String::from_utf8_lossy(&res.stderr));
    let rows = read_out(&out, &chain);
    assert_eq!(rows.len(), 1);
    check_reached(&chain, &rows[0], &target, 1e-9);

    // A wrong header is an error with a message, not an empty output.
    std::fs::write(&poses, "x,y,z,qx,qy,qz,qw\n0,0,0.5,0,0,0,1\n").unwrap();
    let res = run_ik("paper", &poses, &dir.join("bad_out.csv"), "mid");
    assert!(!res.status.success());
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(err.contains("header"), "stderr: {err}");
    // An unknown robot too.
    let res = run_ik("no-such-robot", &poses, &dir.join("bad_out.csv"), "mid");
    assert!(!res.status.success());
    std::fs::remove_dir_all(&dir).ok();
}
