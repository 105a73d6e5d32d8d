//! Benchmark of the collision layer, in one run so that the figures compare on the same (noisy) machine:
//!
//! - `pair/<query>`: one distance between two capsules (or a capsule and a box or a plane), per query, over 1024
//!   random pairs (half lengths up to 0.15 m, radii 0.01-0.09 m, centres within ±0.3 m): the closed form, parry's
//!   GJK on the capsules, parry's segment distance minus the radii, parry's segment-cuboid minus the radius, the
//!   closed-form plane.
//! - `model/<robot>`: one whole query of a preset's model with its default scene (forward kinematics of every body
//!   and every checked pair).
//! - `period_with_frame/<robot>/guard_{off,on}` and `period_without_frame/<robot>/guard_{off,on}`: the control
//!   period of `benches/pipeline.rs` (a tracker pose and a glove frame every ten periods, the hand on a 5 cm circle
//!   in front of the robot) without and with the collision guard (default scene and margin).
//!
//! Run with `cargo bench -p teleglove-core --bench collision`.
//!
//! On a machine shared with other builds, criterion's cases run minutes apart and see different loads. With
//! `COLLISION_BENCH_AB=<n>` the binary instead runs `n` input periods of the guarded and the unguarded pipeline
//! alternately (the same stream, one period of each in turn, so both see the same load) and prints the median and
//! the quartiles of the period with a frame and of the periods without, per robot, and the median ratio.

use std::hint::black_box;
use std::time::{Duration, Instant};

mod common;

use common::inputs;
use criterion::{Criterion, criterion_group};
use nalgebra::{Isometry3, Vector3};
use teleglove_core::collision::Scene;
use teleglove_core::collision::distance::{self, BoxShape, Capsule};
use teleglove_core::pipeline::{Pipeline, SafetyConfig};
use teleglove_core::robot::Robot;

/// 1024 random capsules from a fixed xorshift sequence.
fn capsules() -> Vec<Capsule> {
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut u = move || {
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        (seed.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..1024)
        .map(|_| {
            let c = Vector3::new(0.6 * u() - 0.3, 0.6 * u() - 0.3, 0.6 * u() - 0.3);
            let h = Vector3::new(0.3 * u() - 0.15, 0.3 * u() - 0.15, 0.3 * u() - 0.15);
            Capsule { a: c - h, b: c + h, r: 0.01 + 0.08 * u() }
        })
        .collect()
}

fn bench_pairs(c: &mut Criterion) {
    let caps = capsules();
    let pairs: Vec<(Capsule, Capsule)> = caps.chunks(2).map(|p| (p[0], p[1])).collect();
    let n = pairs.len() as u32;
    let per_query = |c: &mut Criterion, name: &str, f: &dyn Fn(&Capsule, &Capsule) -> f64| {
        c.bench_function(&format!("pair/{name}"), |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    for (x, y) in &pairs {
                        black_box(f(black_box(x), black_box(y)));
                    }
                }
                start.elapsed() / n
            })
        });
    };
    per_query(c, "capsule_capsule_closed_form", &distance::capsule_capsule);
    per_query(c, "capsule_capsule_parry_gjk", &distance::parry_capsule_capsule);
    per_query(c, "capsule_capsule_parry_segments", &distance::parry_segments_minus_radii);
    let cuboid = BoxShape {
        pose: Isometry3::translation(0.1, 0.0, -0.2),
        cuboid: parry3d_f64::shape::Cuboid::new(Vector3::new(0.09, 0.085, 0.2)),
    };
    per_query(c, "capsule_box_closed_form", &|x, _| distance::capsule_box(x, &cuboid));
    per_query(c, "capsule_box_parry", &|x, _| distance::parry_capsule_box(x, &cuboid));
    per_query(c, "capsule_plane_closed_form", &|x, _| distance::capsule_plane(x, &Vector3::z(), -0.3));
}

fn bench_models(c: &mut Criterion) {
    for robot in ["iiwa14", "panda", "paper"] {
        let r = Robot::preset(robot).unwrap();
        let model = r.collision_model(&Scene::preset(robot).unwrap()).unwrap();
        let q = teleglove_core::pipeline::default_home(&r.arm.limits());
        c.bench_function(&format!("model/{robot}/{}_pairs", model.n_pairs()), |b| {
            b.iter(|| black_box(model.distances(black_box(&q))))
        });
    }
}

fn pipeline(robot: &str, guard: bool) -> Pipeline {
    // The default configuration has the preset's guard; the unguarded one opts out.
    let mut config = common::config(robot);
    config.safety = guard.then(|| SafetyConfig::new(Scene::preset(robot).unwrap()));
    common::warmed_up(config)
}

fn bench_periods(c: &mut Criterion) {
    for robot in ["iiwa14", "paper", "panda"] {
        for guard in [false, true] {
            let name = if guard { "guard_on" } else { "guard_off" };
            let mut p = pipeline(robot, guard);
            let mut k = 200;
            c.bench_function(&format!("period_with_frame/{robot}/{name}"), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let (pose, frame) = inputs(k);
                        k += 1;
                        let start = Instant::now();
                        let _ = p.push_pose(black_box(&pose));
                        let _ = p.push_glove(black_box(&frame));
                        black_box(p.step());
                        total += start.elapsed();
                        for _ in 0..9 {
                            black_box(p.step());
                        }
                    }
                    total
                })
            });
            let mut p = pipeline(robot, guard);
            let mut k = 200;
            c.bench_function(&format!("period_without_frame/{robot}/{name}"), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let (pose, frame) = inputs(k);
                        k += 1;
                        let _ = p.push_pose(black_box(&pose));
                        let _ = p.push_glove(black_box(&frame));
                        black_box(p.step());
                        let start = Instant::now();
                        for _ in 0..9 {
                            black_box(p.step());
                        }
                        total += start.elapsed() / 9;
                    }
                    total
                })
            });
        }
    }
}

criterion_group!(benches, bench_pairs, bench_models, bench_periods);

/// Times `f` once, in µs.
fn time_us(f: impl FnOnce()) -> f64 {
    let start = Instant::now();
    f();
    start.elapsed().as_secs_f64() * 1e6
}

/// The quartiles of `v` (sorted in place).
fn quartiles(v: &mut [f64]) -> [f64; 3] {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    [at(0.25), at(0.5), at(0.75)]
}

/// The alternating A/B run (see the module documentation).
fn ab(n: u64) {
    for robot in ["iiwa14", "paper", "panda"] {
        let mut pipes = [pipeline(robot, false), pipeline(robot, true)];
        let mut with = [Vec::new(), Vec::new()];
        let mut without = [Vec::new(), Vec::new()];
        for k in 200..200 + n {
            let (pose, frame) = inputs(k);
            for (i, p) in pipes.iter_mut().enumerate() {
                with[i].push(time_us(|| {
                    let _ = p.push_pose(black_box(&pose));
                    let _ = p.push_glove(black_box(&frame));
                    black_box(p.step());
                }));
                without[i].push(
                    time_us(|| {
                        for _ in 0..9 {
                            black_box(p.step());
                        }
                    }) / 9.0,
                );
            }
        }
        let [w_off, w_on] = [quartiles(&mut with[0]), quartiles(&mut with[1])];
        let [o_off, o_on] = [quartiles(&mut without[0]), quartiles(&mut without[1])];
        println!(
            "{robot}: period with frame off {:.1} [{:.1}, {:.1}] µs, on {:.1} [{:.1}, {:.1}] µs, +{:.0} %; \
             without frame off {:.2} µs, on {:.2} µs; guard: {} distance evaluations, {} guarded targets, {} stops, {} refused plans",
            w_off[1],
            w_off[0],
            w_off[2],
            w_on[1],
            w_on[0],
            w_on[2],
            100.0 * (w_on[1] / w_off[1] - 1.0),
            o_off[1],
            o_on[1],
            pipes[1].stats().n_distance_evaluations,
            pipes[1].stats().n_guarded_targets,
            pipes[1].stats().n_guard_stops,
            pipes[1].stats().n_guard_refusals,
        );
    }
}

fn main() {
    if let Ok(n) = std::env::var("COLLISION_BENCH_AB") {
        ab(n.parse().expect("COLLISION_BENCH_AB=<number of input periods>"));
        return;
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
