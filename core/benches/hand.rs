//! Benchmark of the paper's finger retargeting: one whole hand (five fingers) from fingertip polar angles φ to the
//! robot fingers' equal joint angles θ'. Goal: under 1 µs per hand.
//!
//! Run with `cargo bench -p teleglove-core --bench hand`.
//!
//! Every case is measured twice: as wall-clock time (criterion's default, group `hand`) and as the time the
//! benchmark thread spent on a CPU (group `hand_on_cpu`, from `/proc/thread-self/schedstat`, Linux only). On a
//! shared, overloaded machine the wall-clock figure includes the time other processes held the CPU; the on-CPU
//! figure does not. The kernel updates that counter at scheduler ticks and context switches, so each sample is
//! long (0.2 s) to keep the counter's granularity small against it.

use std::hint::black_box;
use std::time::Duration;

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use teleglove_core::finger::{self, Retargeter};
use teleglove_core::hand::HandModel;

/// A spread of hand postures in degrees (thumb first): open, the CLI example, half closed, a fist beyond reach.
const POSTURES_DEG: [[f64; 5]; 4] = [
    [2.0, 1.0, 0.5, 1.5, 3.0],
    [30.0, 45.0, 60.0, 20.0, 10.0],
    [70.0, 85.0, 95.0, 90.0, 80.0],
    [120.0, 140.0, 150.0, 160.0, 170.0],
];

fn bench_hand<M: Measurement>(c: &mut Criterion<M>, group: &str) {
    let robot = HandModel::robot_default();
    let retargeter = Retargeter::new(&robot).expect("the default robot hand is valid");
    let postures = POSTURES_DEG.map(|p| p.map(f64::to_radians));
    let human = HandModel::human(0.19).expect("a valid hand length");
    let mut g = c.benchmark_group(group);
    // Equal iteration counts per sample: the on-CPU counter cannot time criterion's shortest linear samples.
    g.sampling_mode(SamplingMode::Flat);

    // The pipeline's path: a retargeter built once, one call per glove frame.
    let mut k = 0;
    g.bench_function("retarget_hand", |b| {
        b.iter(|| {
            k = (k + 1) % postures.len();
            retargeter.retarget(black_box(postures[k]))
        })
    });

    // The one-shot function, which also computes each finger's bound (no guess table).
    let mut k = 0;
    g.bench_function("retarget_hand_one_shot", |b| {
        b.iter(|| {
            k = (k + 1) % postures.len();
            finger::retarget(black_box(&robot), black_box(postures[k]))
        })
    });

    g.bench_function("hand_forward_kinematics", |b| {
        b.iter(|| {
            let q = black_box([0.4, 0.6, 0.3]);
            let mut acc = 0.0;
            for i in 0..5 {
                acc += human.fingertip(i, q, 0.05)[0];
            }
            acc
        })
    });
    g.finish();
}

fn wall(c: &mut Criterion) {
    bench_hand(c, "hand");
}

fn on_cpu(c: &mut Criterion<OnCpuTime>) {
    bench_hand(c, "hand_on_cpu");
}

/// The benchmark thread's time on a CPU, ns (Linux `/proc/thread-self/schedstat`, first field).
struct OnCpuTime;

fn thread_cpu_ns() -> u64 {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").expect("Linux /proc/thread-self/schedstat");
    text.split_whitespace().next().and_then(|v| v.parse().ok()).expect("schedstat starts with the run time in ns")
}

impl Measurement for OnCpuTime {
    type Intermediate = u64;
    type Value = u64;

    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, start: u64) -> u64 {
        thread_cpu_ns().saturating_sub(start)
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &NsFormatter
    }
}

/// Formats nanoseconds like criterion's wall-clock formatter.
struct NsFormatter;

impl ValueFormatter for NsFormatter {
    fn scale_values(&self, typical_ns: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = if typical_ns < 1.0 {
            (1e3, "ps")
        } else if typical_ns < 1e3 {
            (1.0, "ns")
        } else if typical_ns < 1e6 {
            (1e-3, "µs")
        } else {
            (1e-6, "ms")
        };
        values.iter_mut().for_each(|v| *v *= factor);
        unit
    }

    fn scale_throughputs(&self, _typical: f64, throughput: &Throughput, values: &mut [f64]) -> &'static str {
        let per = match *throughput {
            Throughput::Elements(n) | Throughput::Bytes(n) | Throughput::BytesDecimal(n) | Throughput::Bits(n) => n,
            Throughput::ElementsAndBytes { elements, .. } => elements,
        } as f64;
        values.iter_mut().for_each(|v| *v = per * 1e9 / *v);
        "elem/s"
    }

    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

criterion_group!(wall_clock, wall);
criterion_group! {
    name = on_cpu_time;
    config = Criterion::default().with_measurement(OnCpuTime).measurement_time(Duration::from_secs(20)).sample_size(100);
    targets = on_cpu
}
criterion_main!(wall_clock, on_cpu_time);
