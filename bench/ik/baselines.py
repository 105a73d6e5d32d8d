"""TRAC-IK (pytracik) and the Robotics Toolbox's ik_LM on the target files of `ik_bench gen`.

Usage: python baselines.py DIR [SOLVER...] (IK_BASELINES_WORKLOADS=feasible,...: only those workloads). Reads DIR/<robot>_{cold,track,feasible,hard}.csv and DIR/<robot>_chain.csv, writes
DIR/<robot>_<workload>_{tracik,rtb_ik_LM}.sol.csv (q1..q7,time_ns; empty q for "no solution"). Judging is done by
our own FK in `ik_bench judge`, not by the solvers' own success flags.

Settings (the reference notes' protocol): TRAC-IK Speed mode, 5 ms budget, epsilon 1e-5; ik_LM (C++) with
Chan's damping, ilimit 30, slimit 100, tol 1e-12 (its tol applies to E = 1/2 e'We e), joint limits on.
Cold: seed = middle of the limits. Tracking: seed = the previous answer (the path's first configuration at the
start of each of the 20 paths of 200 steps). Feasible paths (500 paths of 300 rows): the first row of each path
from the middle of the limits (the solver's own cold answer), then seeded with its own previous answer (the last
answer found when a row fails).
"""

import os
import sys
import time
from pathlib import Path

import numpy as np

N_STEPS = 200
FEASIBLE_STEPS = 300
# Thread CPU time spent inside the solver calls of the current workload, ns.
CPU_NS = [0]


def read(path):
    return np.loadtxt(path, delimiter=",", skiprows=1)


def write(path, sols):
    with open(path, "w") as f:
        f.write("q1,q2,q3,q4,q5,q6,q7,time_ns\n")
        for q, t in sols:
            qs = ",".join(f"{v:.17e}" for v in q) if q is not None else ",,,,,,"
            f.write(f"{qs},{t}\n")


def quat_to_matrix(w, x, y, z):
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def target_matrix(row):
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(row[10], row[11], row[12], row[13])
    T[:3, 3] = row[7:10]
    return T


def run_tracik(d, robot, targets, workload, lo, hi):
    import pytracik

    urdf = (d / f"{robot}.urdf").read_text()
    solver = pytracik.TRAC_IK("base", "tool0", urdf, 0.005, 1e-5, pytracik.SolveType.Speed)
    mid = 0.5 * (lo + hi)
    # Sanity: TRAC-IK's FK of the target's own q must give the target.
    worst = 0.0
    for row in targets[:20]:
        T = np.array(pytracik.fk(solver, row[:7]))
        worst = max(worst, np.abs(T - target_matrix(row)).max())
    print(f"  tracik {robot}: FK agreement with ours {worst:.1e}", flush=True)
    sols = []
    seed = mid
    for i, row in enumerate(targets):
        if workload == "track" and i % N_STEPS == 0:
            seed = row[:7].copy()
        elif workload == "cold" or (workload in ("feasible", "hard") and i % FEASIBLE_STEPS == 0):
            seed = mid
        x, y, z, qw, qx, qy, qz = row[7:14]
        c0 = time.thread_time_ns()
        t0 = time.perf_counter_ns()
        r = pytracik.ik(solver, seed, x, y, z, qx, qy, qz, qw)
        dt = time.perf_counter_ns() - t0
        CPU_NS[0] += time.thread_time_ns() - c0
        if r[0] >= 0:
            q = np.array(r[1:8])
            sols.append((q, dt))
            if workload != "cold":
                seed = q
        else:
            sols.append((None, dt))
    return sols


def run_rtb(d, robot, targets, workload, lo, hi):
    import roboticstoolbox as rtb
    from spatialmath import SE3

    chain = read(d / f"{robot}_chain.csv")
    ets = []
    for k, row in enumerate(chain):
        P = row[:16].reshape(4, 4)
        ets.append(rtb.ET.SE3(SE3(P, check=False)))
        if k < 7:
            ets.append(rtb.ET.Rz(qlim=[row[16], row[17]]))
    ets = rtb.ETS(ets)
    worst = 0.0
    for row in targets[:20]:
        worst = max(worst, np.abs(ets.fkine(row[:7]).A - target_matrix(row)).max())
    print(f"  rtb {robot}: FK agreement with ours {worst:.1e}", flush=True)
    mid = 0.5 * (lo + hi)
    sols = []
    seed = mid
    for i, row in enumerate(targets):
        if workload == "track" and i % N_STEPS == 0:
            seed = row[:7].copy()
        elif workload == "cold" or (workload in ("feasible", "hard") and i % FEASIBLE_STEPS == 0):
            seed = mid
        Tep = target_matrix(row)
        c0 = time.thread_time_ns()
        t0 = time.perf_counter_ns()
        sol = ets.ik_LM(Tep, q0=seed, ilimit=30, slimit=100, tol=1e-12, joint_limits=True, method="chan")
        dt = time.perf_counter_ns() - t0
        CPU_NS[0] += time.thread_time_ns() - c0
        q, success = sol.q, sol.success
        if success:
            sols.append((np.array(q), dt))
            if workload != "cold":
                seed = np.array(q)
        else:
            sols.append((None, dt))
    return sols


def main():
    d = Path(sys.argv[1])
    for robot in ["iiwa14", "panda", "paper"]:
        chain = read(d / f"{robot}_chain.csv")
        lo, hi = chain[:7, 16], chain[:7, 17]
        workloads = os.environ.get("IK_BASELINES_WORKLOADS", "cold,track,feasible,hard").split(",")
        for workload in workloads:
            targets = read(d / f"{robot}_{workload}.csv")
            only = sys.argv[2:] or ["tracik", "rtb_ik_LM"]
            for name, fn in [("tracik", run_tracik), ("rtb_ik_LM", run_rtb)]:
                if name not in only:
                    continue
                try:
                    CPU_NS[0] = 0
                    sols = fn(d, robot, targets, workload, lo, hi)
                    cpu = CPU_NS[0]
                except Exception as e:  # A baseline that cannot run is reported, not hidden.
                    print(f"  {name} {robot} {workload}: FAILED to run: {e!r}", flush=True)
                    continue
                write(d / f"{robot}_{workload}_{name}.sol.csv", sols)
                # Mean thread CPU time per call, ns.
                (d / f"{robot}_{workload}_{name}.cpu").write_text(f"{cpu / max(len(sols), 1)}\n")
                print(f"  {name} {robot} {workload}: {len(sols)} solves", flush=True)


if __name__ == "__main__":
    main()
