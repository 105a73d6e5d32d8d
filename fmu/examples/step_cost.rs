//! A driver for counting instructions (load-independent) of the benchmark's two cases, `fmu/benches/fmu.rs`: runs
//! `N` communication steps of 1 ms either directly on the pipeline or through the exported C functions.
//!
//! ```text
//! cargo build --release -p teleglove-fmu --example step_cost
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/step_cost direct|capi N
//! ```
//!
//! The per-step cost is the difference of the instruction counts of `N` and `0` steps, divided by `N` (the setup,
//! the emulator recording included, cancels out). `STEP_COST_GUARD=off` runs both without the collision guard (the
//! default configuration and the FMU's default `safety.scene` have it on).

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

fn vr(name: &str) -> u32 {
    table().by_name(name).expect("a variable").vr
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (mode, n): (&str, usize) = (&args[1], args[2].parse().expect("a step count"));
    let config = EmulatorConfig {
        scenario: Scenario::ReachGrasp,
        glove: GloveKind::Bend,
        seconds: 2.0,
        rate_hz: 1000.0,
        seed: 5,
        ..Default::default()
    };
    let samples: Vec<([[f64; 3]; 5], TrackerPose)> =
        Emulator::new(config).expect("valid configuration").map(|s| (s.truth.tips, s.pose)).collect();
    assert!(n <= samples.len());
    let guard = std::env::var("STEP_COST_GUARD").map_or(true, |v| v != "off");
    match mode {
        "direct" => {
            let mut config = PipelineConfig::new(Robot::preset("paper").unwrap(), HandModel::human(0.19).unwrap());
            config.control_period_s = H;
            if !guard {
                config.safety = None;
            }
            let mut pipeline = Pipeline::new(config).unwrap();
            for (k, (tips, pose)) in samples.iter().take(n).enumerate() {
                let t = k as f64 * H;
                let frame = GloveFrame { seq: k as u64, t, data: GloveData::Fingertips { tips: *tips } };
                let _ = pipeline.push_glove(&frame);
                let _ = pipeline.push_pose(&TrackerPose { seq: k as u64, t, ..*pose });
                black_box(pipeline.step().pos[0]);
            }
        }
        "capi" => {
            let mut input_vrs: Vec<u32> = Vec::new();
            for finger in FINGER_NAMES {
                input_vrs.extend((1..=3).map(|j| vr(&format!("glove.tip.{finger}[{j}]"))));
            }
            input_vrs.extend((1..=3).map(|j| vr(&format!("tracker.position[{j}]"))));
            input_vrs.extend((1..=4).map(|j| vr(&format!("tracker.orientation[{j}]"))));
            let output_vrs: Vec<u32> = table()
                .vars
                .iter()
                .filter(|v| v.causality == Causality::Output && v.ty == Type::Real)
                .map(|v| v.vr)
                .collect();
            let mut inst = CApiInstance::instantiate("step_cost", None).expect("instantiates");
            inst.setup_experiment(0.0, None);
            inst.set_string(&[vr("glove.kind")], &["fingertips"]);
            inst.set_string(&[vr("calibration.mode")], &["nominal"]);
            inst.set_real(&[vr("control_period")], &[H]);
            if !guard {
                inst.set_string(&[vr("safety.scene")], &["none"]);
            }
            inst.enter_initialization_mode();
            inst.exit_initialization_mode();
            let mut values = vec![0.0; input_vrs.len()];
            let mut out = vec![0.0; output_vrs.len()];
            for (k, (tips, pose)) in samples.iter().take(n).enumerate() {
                let inputs = tips.iter().flatten().chain(&pose.position).chain(&pose.orientation);
                for (v, x) in values.iter_mut().zip(inputs) {
                    *v = *x;
                }
                inst.set_real(&input_vrs, &values);
                inst.do_step(k as f64 * H, H);
                inst.get_real(&output_vrs, &mut out);
                black_box(out[0]);
            }
        }
        _ => panic!("mode: direct or capi"),
    }
}
