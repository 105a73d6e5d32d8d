//! Snapshot tests: the first samples of every scenario, for both gloves and a fixed seed, written with the CSV
//! writer (sensor rows, then ground-truth rows) and compared exactly with the committed files in
//! `tests/snapshots/`. Any change to the emulator's output shows here.
//!
//! After an intended change, regenerate and review the diff:
//! `UPDATE_SNAPSHOTS=1 cargo test -p teleglove-glove-emulator --test snapshots`.

use std::path::PathBuf;

use teleglove_glove_emulator::{
    Emulator, EmulatorConfig, GloveKind, Scenario,
    csv::{SensorWriter, TruthWriter},
};

/// The samples each snapshot pins: the first three, and three from 1 s in, where every scenario is moving.
const PINNED: [usize; 6] = [0, 1, 2, 100, 101, 102];
/// The snapshots' seed.
const SEED: u64 = 2024;

fn render(scenario: Scenario, glove: GloveKind) -> String {
    let config = EmulatorConfig { dropout_rate: 0.0, ..EmulatorConfig::new(scenario, glove, SEED) };
    let samples: Vec<_> = Emulator::new(config)
        .unwrap()
        .take(103)
        .enumerate()
        .filter(|(k, _)| PINNED.contains(k))
        .map(|(_, s)| s)
        .collect();
    let mut sensors = SensorWriter::new(Vec::new(), glove).unwrap();
    let mut truth = TruthWriter::new(Vec::new()).unwrap();
    for s in &samples {
        sensors.write(&s.frame, &s.pose).unwrap();
        truth.write(&s.truth).unwrap();
    }
    let sensors = String::from_utf8(sensors.into_inner().unwrap()).unwrap();
    let truth = String::from_utf8(truth.into_inner().unwrap()).unwrap();
    format!("# {scenario} {glove} seed {SEED}, samples {PINNED:?}: sensors\n{sensors}# truth\n{truth}")
}

#[test]
fn first_samples_of_every_scenario_are_pinned() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots");
    let update = std::env::var_os("UPDATE_SNAPSHOTS").is_some_and(|v| v == "1");
    let mut failures = Vec::new();
    for scenario in Scenario::ALL {
        for glove in [GloveKind::Inertial, GloveKind::Bend] {
            let path = dir.join(format!("{scenario}-{glove}.csv"));
            let got = render(scenario, glove);
            if update {
                std::fs::write(&path, &got).unwrap();
                continue;
            }
            match std::fs::read_to_string(&path) {
                Ok(want) if want == got => {}
                Ok(want) => {
                    let line = want.lines().zip(got.lines()).position(|(a, b)| a != b).unwrap_or(0);
                    failures.push(format!("{}: differs from line {}", path.display(), line + 1));
                }
                Err(e) => failures.push(format!("{}: {e}", path.display())),
            }
        }
    }
    assert!(
        failures.is_empty(),
        "snapshots differ (regenerate with UPDATE_SNAPSHOTS=1 after an intended change):\n{}",
        failures.join("\n")
    );
}

/// The snapshots are sensitive: another seed renders differently for every scenario and glove.
#[test]
fn snapshots_depend_on_the_seed() {
    for scenario in Scenario::ALL {
        for glove in [GloveKind::Inertial, GloveKind::Bend] {
            let config = EmulatorConfig { seed: SEED + 1, ..EmulatorConfig::new(scenario, glove, SEED + 1) };
            let mut other = SensorWriter::new(Vec::new(), glove).unwrap();
            for s in Emulator::new(config).unwrap().take(3) {
                other.write(&s.frame, &s.pose).unwrap();
            }
            let other = String::from_utf8(other.into_inner().unwrap()).unwrap();
            let pinned = render(scenario, glove);
            let first_rows: String = pinned.lines().skip(1).take(4).map(|l| format!("{l}\n")).collect();
            assert_ne!(first_rows, other, "{scenario} {glove}");
        }
    }
}
