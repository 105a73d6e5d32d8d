//! `teleglove.fmu` through an importer independent of fmpy: the `fmi` crate (rust-fmi) loads the packaged FMU,
//! runs it, and the results are compared bit for bit with the same run through the FMU's safe Rust layer.
//!
//! The FMU library is built before the tests (`cargo xtask test` does it and passes `TELEGLOVE_FMU_LIB`); the test
//! packages it to `target/e2e-fmu/teleglove.fmu`.

use std::{
    ffi::CString,
    path::{Path, PathBuf},
    sync::OnceLock,
};

use fmi::{
    fmi2::{
        Fmi2Error,
        import::Fmi2Import,
        instance::{CoSimulation, Common},
    },
    import,
    traits::FmiImport,
};
use teleglove_fmu::{
    description,
    instance::{Instance, Status},
    variables::{Type, table},
};
use teleglove_glove_emulator::{Emulator, EmulatorConfig, GloveKind, Scenario};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ is one level below the root").to_path_buf()
}

/// Packages the FMU once per test binary, from the library `cargo xtask test` built before the tests
/// (`$TELEGLOVE_FMU_LIB`), or the one `cargo build --profile fmu -p teleglove-fmu --lib` left in the target directory.
fn fmu() -> &'static Path {
    static FMU: OnceLock<PathBuf> = OnceLock::new();
    FMU.get_or_init(|| {
        let root = root();
        let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
        let lib = crate::nodes::prebuilt(
            "TELEGLOVE_FMU_LIB",
            teleglove_fmu::package::built_library(&target),
            "cargo build --profile fmu -p teleglove-fmu --lib",
        );
        let out = target.join("e2e-fmu/teleglove.fmu");
        teleglove_fmu::package::write_fmu(&out, &lib, &root, &[]).expect("the FMU is packaged");
        out
    })
}

fn vr(name: &str) -> u32 {
    table().by_name(name).unwrap_or_else(|| panic!("no variable {name}")).vr
}

/// The Real outputs, by value reference.
fn real_outputs() -> Vec<u32> {
    table()
        .vars
        .iter()
        .filter(|v| v.causality == teleglove_fmu::variables::Causality::Output && v.ty == Type::Real)
        .map(|v| v.vr)
        .collect()
}

/// One communication step's inputs: fingertips (m, hand frame) and the tracker pose.
struct Step {
    tips: [[f64; 3]; 5],
    position: [f64; 3],
    orientation: [f64; 4],
}

fn scenario_steps() -> Vec<Step> {
    let config = EmulatorConfig {
        scenario: Scenario::ReachGrasp,
        glove: GloveKind::Bend,
        seconds: 0.5,
        seed: 7,
        ..Default::default()
    };
    Emulator::new(config)
        .expect("a valid emulator configuration")
        .map(|s| Step { tips: s.truth.tips, position: s.pose.position, orientation: s.pose.orientation })
        .collect()
}

const H: f64 = 0.01;

fn tip_vrs() -> Vec<u32> {
    let mut vrs = Vec::new();
    for finger in teleglove_core::frame::FINGER_NAMES {
        for k in 1..=3 {
            vrs.push(vr(&format!("glove.tip.{finger}[{k}]")));
        }
    }
    vrs.extend((1..=3).map(|k| vr(&format!("tracker.position[{k}]"))));
    vrs.extend((1..=4).map(|k| vr(&format!("tracker.orientation[{k}]"))));
    vrs
}

fn step_values(s: &Step) -> Vec<f64> {
    let mut v: Vec<f64> = s.tips.iter().flatten().copied().collect();
    v.extend_from_slice(&s.position);
    v.extend_from_slice(&s.orientation);
    v
}

/// Runs the steps through the packaged FMU with the `fmi` crate; returns the Real outputs after every step.
fn run_imported(steps: &[Step]) -> Vec<Vec<f64>> {
    let import: Fmi2Import = import::from_path(fmu()).expect("the fmi crate imports the FMU");
    assert_eq!(import.model_description().guid, description::guid());
    let mut inst = import.instantiate_cs("e2e", false, false).expect("instantiates");
    assert_eq!(inst.get_version(), "2.0");
    inst.setup_experiment(None, 0.0, Some(steps.len() as f64 * H)).expect("setup");
    inst.set_string(&[vr("glove.kind")], &[CString::new("fingertips").unwrap()]).expect("glove.kind");
    inst.enter_initialization_mode().expect("enter init");
    inst.exit_initialization_mode().expect("exit init");
    let (inputs, outputs) = (tip_vrs(), real_outputs());
    let mut rows = Vec::new();
    for (k, s) in steps.iter().enumerate() {
        inst.set_real(&inputs, &step_values(s)).expect("set inputs");
        inst.do_step(k as f64 * H, H, true).expect("do step");
        let mut y = vec![0.0; outputs.len()];
        inst.get_real(&outputs, &mut y).expect("get outputs");
        rows.push(y);
    }
    inst.terminate().expect("terminate");
    rows
}

/// The same run through the FMU's safe layer, in process.
fn run_safe(steps: &[Step]) -> Vec<Vec<f64>> {
    let mut inst = Instance::new("safe", 1, description::guid(), None, false).expect("instantiates");
    assert_eq!(inst.setup_experiment(0.0, Some(steps.len() as f64 * H)), Status::Ok);
    assert_eq!(inst.set_string(&[vr("glove.kind")], &[Some("fingertips")]), Status::Ok);
    assert_eq!(inst.enter_initialization_mode(), Status::Ok);
    assert_eq!(inst.exit_initialization_mode(), Status::Ok);
    let (inputs, outputs) = (tip_vrs(), real_outputs());
    let mut rows = Vec::new();
    for (k, s) in steps.iter().enumerate() {
        assert_eq!(inst.set_real(&inputs, &step_values(s)), Status::Ok);
        assert!(inst.do_step(k as f64 * H, H) <= Status::Warning);
        let mut y = vec![0.0; outputs.len()];
        assert_eq!(inst.get_real(&outputs, &mut y), Status::Ok);
        rows.push(y);
    }
    rows
}

#[test]
fn the_fmi_crate_runs_the_fmu_like_the_safe_layer() {
    let steps = scenario_steps();
    assert_eq!(steps.len(), 50);
    let imported = run_imported(&steps);
    let safe = run_safe(&steps);
    assert_eq!(imported.len(), safe.len());
    for (k, (a, b)) in imported.iter().zip(&safe).enumerate() {
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(x.to_bits() == y.to_bits(), "step {k}, output {i}: fmi crate {x} vs safe layer {y}");
            assert!(x.is_finite(), "step {k}, output {i} is not finite");
        }
    }
}

#[test]
fn the_fmi_crate_sees_errors_for_misuse() {
    let import: Fmi2Import = import::from_path(fmu()).expect("the fmi crate imports the FMU");
    let mut inst = import.instantiate_cs("misuse", false, false).expect("instantiates");
    // A step before initialization is an illegal call.
    assert!(matches!(inst.do_step(0.0, H, true), Err(Fmi2Error::Error)));
    // After the error only reset (and free) help.
    inst.reset().expect("reset after an error");
    inst.setup_experiment(None, 0.0, None).expect("setup");
    inst.enter_initialization_mode().expect("enter init");
    inst.exit_initialization_mode().expect("exit init");
    let mut y = [0.0];
    assert!(matches!(inst.get_real(&[1_000_000], &mut y), Err(Fmi2Error::Error)), "unknown value reference");
}
