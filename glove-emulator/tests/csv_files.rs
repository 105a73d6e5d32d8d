//! The CSV writer and reader: exact round trips for both gloves and the ground truth, and clear errors on bad
//! files.

use teleglove_core::frame::GloveData;
use teleglove_glove_emulator::{
    Emulator, EmulatorConfig, GloveKind, Scenario,
    csv::{CsvError, SensorWriter, TruthWriter, read_sensors, read_truth, sensor_header, truth_header},
};

fn write_sensors(config: EmulatorConfig) -> (Vec<teleglove_glove_emulator::Sample>, String) {
    let samples: Vec<_> = Emulator::new(config.clone()).unwrap().collect();
    let mut w = SensorWriter::new(Vec::new(), config.glove).unwrap();
    for s in &samples {
        w.write(&s.frame, &s.pose).unwrap();
    }
    (samples, String::from_utf8(w.into_inner().unwrap()).unwrap())
}

#[test]
fn sensor_files_round_trip_exactly() {
    for glove in [GloveKind::Inertial, GloveKind::Bend] {
        let config =
            EmulatorConfig { seconds: 1.0, dropout_rate: 0.05, ..EmulatorConfig::new(Scenario::Random, glove, 17) };
        let (samples, text) = write_sensors(config);
        assert!(text.starts_with("t_s,seq,pos_x_m,pos_y_m,pos_z_m,q_w,q_x,q_y,q_z,"));
        let back = read_sensors(text.as_bytes()).unwrap();
        assert_eq!(back.len(), samples.len());
        for (s, (frame, pose)) in samples.iter().zip(&back) {
            assert_eq!(&s.frame, frame);
            assert_eq!(&s.pose, pose);
        }
        if glove == GloveKind::Inertial {
            // Some IMUs dropped out and came back as `None`.
            let lost = back.iter().any(|(f, _)| matches!(&f.data, GloveData::Inertial { phalanges, .. } if phalanges.iter().flatten().any(Option::is_none)));
            assert!(lost);
        }
    }
}

#[test]
fn truth_files_round_trip_exactly() {
    let samples: Vec<_> =
        Emulator::new(EmulatorConfig { seconds: 0.5, ..EmulatorConfig::new(Scenario::ReachGrasp, GloveKind::Bend, 3) })
            .unwrap()
            .collect();
    let mut w = TruthWriter::new(Vec::new()).unwrap();
    for s in &samples {
        w.write(&s.truth).unwrap();
    }
    let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
    let back = read_truth(text.as_bytes()).unwrap();
    let want: Vec<_> = samples.iter().map(|s| s.truth.clone()).collect();
    assert_eq!(back, want);
}

#[test]
fn headers_have_the_documented_size() {
    // 9 pose columns, then 16 IMUs × 9 or 5 ADCs.
    assert_eq!(sensor_header(GloveKind::Inertial).len(), 9 + 16 * 9);
    assert_eq!(sensor_header(GloveKind::Bend).len(), 9 + 5);
    // 9 pose + 3 rate + 5 × 4 joints + 5 × 5 tip/φ/bend + 15 × 4 quaternions.
    assert_eq!(truth_header().len(), 9 + 3 + 20 + 25 + 60);
    assert_eq!(sensor_header(GloveKind::Inertial)[9], "hand_gyr_x");
    assert_eq!(truth_header()[12], "thumb_cmc_rad");
}

#[test]
fn bad_files_give_clear_errors() {
    let config = EmulatorConfig { seconds: 0.05, ..EmulatorConfig::new(Scenario::Pinch, GloveKind::Bend, 1) };
    let (_, text) = write_sensors(config);
    let lines: Vec<&str> = text.lines().collect();
    let with_row = |row: &str| format!("{}\n{}\n{row}\n", lines[0], lines[1]);

    let err = read_sensors("a,b,c\n1,2,3\n".as_bytes()).unwrap_err();
    assert!(matches!(err, CsvError::UnknownHeader(_)), "{err}");

    let mut cells: Vec<&str> = lines[2].split(',').collect();
    cells[0] = "zero";
    let err = read_sensors(with_row(&cells.join(",")).as_bytes()).unwrap_err();
    assert!(matches!(&err, CsvError::BadValue { line: 3, column, .. } if column == "t_s"), "{err}");
    assert_eq!(err.to_string(), "line 3, column t_s: cannot parse \"zero\" as a number");

    let mut cells: Vec<&str> = lines[2].split(',').collect();
    cells[9] = "12.5";
    let err = read_sensors(with_row(&cells.join(",")).as_bytes()).unwrap_err();
    assert!(matches!(&err, CsvError::BadValue { column, .. } if column == "adc_thumb"), "{err}");

    let short = lines[2].rsplit_once(',').unwrap().0;
    let err = read_sensors(with_row(short).as_bytes()).unwrap_err();
    assert!(matches!(err, CsvError::FieldCount { line: 3, expected: 14, found: 13 }), "{err}");

    let renamed = text.replacen("adc_ring", "adc_rung", 1);
    let err = read_sensors(renamed.as_bytes()).unwrap_err();
    assert!(matches!(err, CsvError::BadHeader { index: 12, .. }), "{err}");

    // An out-of-range ADC value or a NaN is data, not a format error: it reaches `core`, which reports it.
    let mut cells: Vec<&str> = lines[2].split(',').collect();
    cells[9] = "4000";
    cells[2] = "NaN";
    let rows = read_sensors(with_row(&cells.join(",")).as_bytes()).unwrap();
    assert!(matches!(rows[1].0.data, GloveData::Bend { readings } if readings[0] == 4000));
    assert!(rows[1].1.position[0].is_nan());
}

#[test]
fn a_partly_empty_imu_is_an_error() {
    let config = EmulatorConfig { seconds: 0.03, ..EmulatorConfig::new(Scenario::Wave, GloveKind::Inertial, 1) };
    let (_, text) = write_sensors(config);
    let lines: Vec<&str> = text.lines().collect();
    let mut cells: Vec<&str> = lines[1].split(',').collect();
    cells[9 + 9 * 4 + 3] = "";
    let file = format!("{}\n{}\n", lines[0], cells.join(","));
    let err = read_sensors(file.as_bytes()).unwrap_err();
    assert!(matches!(err, CsvError::PartialImu { line: 2, imu: "index_proximal" }), "{err}");
}
