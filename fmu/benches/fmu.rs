//! The cost of the FMI layer: one `fmi2DoStep` at a 1 ms communication step through the C API (set the inputs,
//! step, get every Real output, as a co-simulation master does) against one step of the pipeline called directly
//! in Rust (push the glove frame and the tracker pose, step one control period, read the row). Both run the same
//! recorded inputs (fingertips from the emulator's ground truth and tracker poses) with the same configuration.
//!
//! Run: `cargo bench -p teleglove-fmu --bench fmu`.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use teleglove_core::{
    frame::{FINGER_NAMES, GloveData, GloveFrame, TrackerPose},
    hand::HandModel,
    pipeline::{Pipeline, PipelineConfig},
    robot::Robot,
};
use teleglove_fmu::{
    CApiInstance,
    variables::{Causality, Type, table},
};
use teleglove_glove_emulator::{Emulator, EmulatorConfig, GloveKind, Scenario};

/// The communication step and control period, s.
const H: f64 = 0.001;

fn inputs() -> Vec<([[f64; 3]; 5], TrackerPose)> {
    let config = EmulatorConfig {
        scenario: Scenario::ReachGrasp,
        glove: GloveKind::Bend,
        seconds: 2.0,
        rate_hz: 1000.0,
        seed: 5,
        ..Default::default()
    };
    Emulator::new(config).expect("valid configuration").map(|s| (s.truth.tips, s.pose)).collect()
}

fn vr(name: &str) -> u32 {
    table().by_name(name).expect("a variable").vr
}

fn bench(c: &mut Criterion) {
    let samples = inputs();
    let n = samples.len();

    // Directly in Rust.
    let new_pipeline = || {
        let mut config = PipelineConfig::new(Robot::preset("paper").unwrap(), HandModel::human(0.19).unwrap());
        config.control_period_s = H;
        Pipeline::new(config).unwrap()
    };
    let mut pipeline = new_pipeline();
    let mut k = 0usize;
    c.bench_function("pipeline_step_direct_1ms", |b| {
        b.iter(|| {
            if k == n {
                pipeline = new_pipeline();
                k = 0;
            }
            let (tips, pose) = &samples[k];
            let t = k as f64 * H;
            let frame = GloveFrame { seq: k as u64, t, data: GloveData::Fingertips { tips: *tips } };
            let _ = pipeline.push_glove(&frame);
            let _ = pipeline.push_pose(&TrackerPose { seq: k as u64, t, ..*pose });
            let row = pipeline.step();
            black_box(row.pos[0]);
            k += 1;
        })
    });

    // Through the C API.
    let mut input_vrs: Vec<u32> = Vec::new();
    for finger in FINGER_NAMES {
        input_vrs.extend((1..=3).map(|j| vr(&format!("glove.tip.{finger}[{j}]"))));
    }
    input_vrs.extend((1..=3).map(|j| vr(&format!("tracker.position[{j}]"))));
    input_vrs.extend((1..=4).map(|j| vr(&format!("tracker.orientation[{j}]"))));
    let output_vrs: Vec<u32> =
        table().vars.iter().filter(|v| v.causality == Causality::Output && v.ty == Type::Real).map(|v| v.vr).collect();
    let new_instance = || {
        let mut inst = CApiInstance::instantiate("bench", None).expect("instantiates");
        inst.setup_experiment(0.0, None);
        inst.set_string(&[vr("glove.kind")], &["fingertips"]);
        // The direct pipeline above uses the nominal calibration from the start; so does this instance.
        inst.set_string(&[vr("calibration.mode")], &["nominal"]);
        inst.set_real(&[vr("control_period")], &[H]);
        inst.enter_initialization_mode();
        inst.exit_initialization_mode();
        inst
    };
    let mut inst = new_instance();
    let mut values = vec![0.0; input_vrs.len()];
    let mut out = vec![0.0; output_vrs.len()];
    let mut k = 0usize;
    c.bench_function("fmi2DoStep_c_api_1ms", |b| {
        b.iter(|| {
            if k == n {
                inst = new_instance();
                k = 0;
            }
            let (tips, pose) = &samples[k];
            for (v, x) in values.iter_mut().zip(tips.iter().flatten().chain(&pose.position).chain(&pose.orientation)) {
                *v = *x;
            }
            inst.set_real(&input_vrs, &values);
            inst.do_step(k as f64 * H, H);
            inst.get_real(&output_vrs, &mut out);
            black_box(out[0]);
            k += 1;
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(60).measurement_time(std::time::Duration::from_secs(8));
    targets = bench
}
criterion_main!(benches);
