//! The emulator's CSV files: a sensor file (what the glove and the tracker report) and a ground-truth file, each
//! with a header row and one row per sample, the time `t_s` first. Numbers are written in Rust's shortest
//! round-trip form, so reading a file back gives exactly the values written.
//!
//! # Sensor file (`sensors.csv`)
//! | columns | meaning |
//! |---|---|
//! | `t_s` | time stamp of the glove frame and the tracker pose, s |
//! | `seq` | sequence number of both; gaps mean lost frames |
//! | `pos_x_m, pos_y_m, pos_z_m` | tracker: hand centre in the operator frame, m |
//! | `q_w, q_x, q_y, q_z` | tracker: hand orientation in the operator frame, unit quaternion |
//!
//! then, for the **inertial** glove, for each of the 16 IMUs in the order `hand`, `thumb_metacarpal`,
//! `thumb_proximal`, `thumb_distal`, `index_proximal`, `index_middle`, `index_distal`, then middle, ring and
//! little like the index (see [`IMU_NAMES`]), nine columns `<imu>_gyr_x, <imu>_gyr_y, <imu>_gyr_z` (rad/s),
//! `<imu>_acc_x, …_acc_z` (m/s²), `<imu>_mag_x, …_mag_z` (µT), in the IMU's own frame; all nine cells are empty
//! when that IMU dropped out of the frame. For the **bend** glove, five columns `adc_thumb, adc_index, adc_middle,
//! adc_ring, adc_little` (0..=1023). The reader tells the glove from the header.
//!
//! # Ground-truth file (`truth.csv`)
//! `t_s, seq`; the hand `pos_x_m, pos_y_m, pos_z_m, q_w, q_x, q_y, q_z` (operator frame, no jitter) and
//! `omega_x, omega_y, omega_z` (angular velocity in the operator frame, rad/s); per finger (thumb first)
//! `<finger>_<joint>_rad` for its three flexion joints (thumb `cmc, mcp, ip`; others `mcp, pip, dip`) and
//! `<finger>_spread_rad`; then per finger `<finger>_tip_x_m, _tip_y_m, _tip_z_m` (hand frame), `<finger>_phi_rad`
//! (formula 1) and `<finger>_bend_rad` (total flexion); then per phalanx `<segment>_q_w, _q_x, _q_y, _q_z`
//! (segment frame in the operator frame; segments named as the IMUs, without `hand`).

use std::{
    fs::File,
    io::{self, BufReader, BufWriter, Read, Write},
    path::Path,
};

use teleglove_core::frame::{
    FINGER_NAMES, GloveData, GloveFrame, ImuSample, N_FINGERS, N_IMUS, N_PHALANGES, TrackerPose,
};

use crate::{GloveKind, GroundTruth};

/// The IMUs' names in column order: the hand, then each finger's phalanges proximal to distal.
pub const IMU_NAMES: [&str; N_IMUS] = [
    "hand",
    "thumb_metacarpal",
    "thumb_proximal",
    "thumb_distal",
    "index_proximal",
    "index_middle",
    "index_distal",
    "middle_proximal",
    "middle_middle",
    "middle_distal",
    "ring_proximal",
    "ring_middle",
    "ring_distal",
    "little_proximal",
    "little_middle",
    "little_distal",
];

/// The flexion joints' names per finger.
pub const JOINT_NAMES: [[&str; N_PHALANGES]; N_FINGERS] =
    [["cmc", "mcp", "ip"], ["mcp", "pip", "dip"], ["mcp", "pip", "dip"], ["mcp", "pip", "dip"], ["mcp", "pip", "dip"]];

const POSE_COLUMNS: [&str; 9] = ["t_s", "seq", "pos_x_m", "pos_y_m", "pos_z_m", "q_w", "q_x", "q_y", "q_z"];
const IMU_FIELDS: [&str; 9] = ["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z", "mag_x", "mag_y", "mag_z"];

/// Why a CSV file cannot be written or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CsvError {
    #[error("i/o error: {0}")]
    Io(#[from] io::Error),
    #[error("csv error: {0}")]
    Csv(#[from] ::csv::Error),
    #[error("the header is neither an inertial nor a bend sensor file: {0}")]
    UnknownHeader(String),
    #[error("header column {index} must be {expected:?}, found {found:?}")]
    BadHeader { index: usize, expected: String, found: String },
    #[error("line {line}: expected {expected} fields, found {found}")]
    FieldCount { line: u64, expected: usize, found: usize },
    #[error("line {line}, column {column}: cannot parse {value:?} as {kind}")]
    BadValue { line: u64, column: String, value: String, kind: &'static str },
    #[error("line {line}: IMU {imu} has some but not all of its nine cells empty")]
    PartialImu { line: u64, imu: &'static str },
}

/// The sensor file's header for a glove.
pub fn sensor_header(glove: GloveKind) -> Vec<String> {
    let mut h: Vec<String> = POSE_COLUMNS.iter().map(|s| s.to_string()).collect();
    match glove {
        GloveKind::Inertial => {
            for imu in IMU_NAMES {
                h.extend(IMU_FIELDS.iter().map(|f| format!("{imu}_{f}")));
            }
        }
        GloveKind::Bend => h.extend(FINGER_NAMES.iter().map(|f| format!("adc_{f}"))),
    }
    h
}

/// The ground-truth file's header.
pub fn truth_header() -> Vec<String> {
    let mut h: Vec<String> = POSE_COLUMNS.iter().map(|s| s.to_string()).collect();
    h.extend(["omega_x", "omega_y", "omega_z"].map(String::from));
    for (f, name) in FINGER_NAMES.iter().enumerate() {
        h.extend(JOINT_NAMES[f].iter().map(|j| format!("{name}_{j}_rad")));
        h.push(format!("{name}_spread_rad"));
    }
    for name in FINGER_NAMES {
        h.extend(["tip_x_m", "tip_y_m", "tip_z_m", "phi_rad", "bend_rad"].map(|c| format!("{name}_{c}")));
    }
    for imu in &IMU_NAMES[1..] {
        h.extend(["q_w", "q_x", "q_y", "q_z"].map(|c| format!("{imu}_{c}")));
    }
    h
}

fn num(v: f64) -> String {
    format!("{v:?}")
}

fn pose_cells(row: &mut Vec<String>, t: f64, seq: u64, position: &[f64; 3], q: &[f64; 4]) {
    row.push(num(t));
    row.push(seq.to_string());
    row.extend(position.iter().map(|&v| num(v)));
    row.extend(q.iter().map(|&v| num(v)));
}

/// Writes a sensor file row by row.
#[derive(Debug)]
pub struct SensorWriter<W: Write> {
    out: ::csv::Writer<W>,
    glove: GloveKind,
}

impl SensorWriter<BufWriter<File>> {
    /// Creates (or truncates) the file at `path` and writes the header.
    pub fn create(path: &Path, glove: GloveKind) -> Result<Self, CsvError> {
        Self::new(BufWriter::new(File::create(path)?), glove)
    }
}

impl<W: Write> SensorWriter<W> {
    /// Writes the header of `glove`'s sensor file to `out`.
    pub fn new(out: W, glove: GloveKind) -> Result<Self, CsvError> {
        let mut out = ::csv::Writer::from_writer(out);
        out.write_record(sensor_header(glove))?;
        Ok(Self { out, glove })
    }

    /// Writes one sample. The frame's kind must match the file's glove; a frame of another kind (fingertips,
    /// joints) is written with its glove columns empty.
    pub fn write(&mut self, frame: &GloveFrame, pose: &TrackerPose) -> Result<(), CsvError> {
        let mut row = Vec::with_capacity(9 + 9 * N_IMUS);
        pose_cells(&mut row, frame.t, frame.seq, &pose.position, &pose.orientation);
        match (&frame.data, self.glove) {
            (GloveData::Inertial { hand, phalanges }, GloveKind::Inertial) => {
                let imus = std::iter::once(hand).chain(phalanges.iter().flatten());
                for imu in imus {
                    match imu {
                        Some(s) => row.extend(s.gyr.iter().chain(&s.acc).chain(&s.mag).map(|&v| num(v))),
                        None => row.extend(std::iter::repeat_n(String::new(), 9)),
                    }
                }
            }
            (GloveData::Bend { readings }, GloveKind::Bend) => row.extend(readings.iter().map(|r| r.to_string())),
            (_, glove) => row.resize(sensor_header(glove).len(), String::new()),
        }
        self.out.write_record(&row)?;
        Ok(())
    }

    /// Flushes the output.
    pub fn flush(&mut self) -> Result<(), CsvError> {
        self.out.flush()?;
        Ok(())
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(self) -> Result<W, CsvError> {
        self.out.into_inner().map_err(|e| CsvError::Io(e.into_error()))
    }
}

/// Writes a ground-truth file row by row.
#[derive(Debug)]
pub struct TruthWriter<W: Write> {
    out: ::csv::Writer<W>,
}

impl TruthWriter<BufWriter<File>> {
    /// Creates (or truncates) the file at `path` and writes the header.
    pub fn create(path: &Path) -> Result<Self, CsvError> {
        Self::new(BufWriter::new(File::create(path)?))
    }
}

impl<W: Write> TruthWriter<W> {
    /// Writes the header to `out`.
    pub fn new(out: W) -> Result<Self, CsvError> {
        let mut out = ::csv::Writer::from_writer(out);
        out.write_record(truth_header())?;
        Ok(Self { out })
    }

    /// Writes one sample's truth.
    pub fn write(&mut self, truth: &GroundTruth) -> Result<(), CsvError> {
        let mut row = Vec::with_capacity(200);
        pose_cells(&mut row, truth.t, truth.seq, &truth.hand_position, &truth.hand_orientation);
        row.extend(truth.hand_angular_velocity.iter().map(|&v| num(v)));
        for f in 0..N_FINGERS {
            row.extend(truth.joints[f].iter().map(|&v| num(v)));
            row.push(num(truth.spread[f]));
        }
        for f in 0..N_FINGERS {
            row.extend(truth.tips[f].iter().map(|&v| num(v)));
            row.push(num(truth.phi[f]));
            row.push(num(truth.bend[f]));
        }
        for q in truth.segment_orientations.iter().flatten() {
            row.extend(q.iter().map(|&v| num(v)));
        }
        self.out.write_record(&row)?;
        Ok(())
    }

    /// Flushes the output.
    pub fn flush(&mut self) -> Result<(), CsvError> {
        self.out.flush()?;
        Ok(())
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(self) -> Result<W, CsvError> {
        self.out.into_inner().map_err(|e| CsvError::Io(e.into_error()))
    }
}

/// A row being parsed, for error messages that name the line and the column.
struct Row<'a> {
    record: &'a ::csv::StringRecord,
    header: &'a [String],
    line: u64,
}

impl Row<'_> {
    fn cell(&self, i: usize) -> &str {
        self.record.get(i).unwrap_or("").trim()
    }

    fn bad(&self, i: usize, kind: &'static str) -> CsvError {
        CsvError::BadValue { line: self.line, column: self.header[i].clone(), value: self.cell(i).to_owned(), kind }
    }

    fn f64(&self, i: usize) -> Result<f64, CsvError> {
        self.cell(i).parse().map_err(|_| self.bad(i, "a number"))
    }

    fn u64(&self, i: usize) -> Result<u64, CsvError> {
        self.cell(i).parse().map_err(|_| self.bad(i, "a sequence number (unsigned integer)"))
    }

    fn i32(&self, i: usize) -> Result<i32, CsvError> {
        self.cell(i).parse().map_err(|_| self.bad(i, "an ADC reading (integer)"))
    }

    fn f64s<const N: usize>(&self, start: usize) -> Result<[f64; N], CsvError> {
        let mut out = [0.0; N];
        for (k, v) in out.iter_mut().enumerate() {
            *v = self.f64(start + k)?;
        }
        Ok(out)
    }
}

fn check_header(found: &::csv::StringRecord, expected: &[String]) -> Result<(), CsvError> {
    for (index, want) in expected.iter().enumerate() {
        let got = found.get(index).unwrap_or("").trim();
        if got != want {
            return Err(CsvError::BadHeader { index, expected: want.clone(), found: got.to_owned() });
        }
    }
    if found.len() != expected.len() {
        return Err(CsvError::FieldCount { line: 1, expected: expected.len(), found: found.len() });
    }
    Ok(())
}

fn reader<R: Read>(input: R) -> ::csv::Reader<R> {
    ::csv::ReaderBuilder::new().has_headers(true).flexible(true).from_reader(input)
}

/// Reads a sensor file (inertial or bend, told from the header) into glove frames and tracker poses.
///
/// Every value is parsed, not judged: a NaN or an out-of-range ADC reading comes through for `core` to report.
/// A malformed row is an error naming its line and column.
pub fn read_sensors<R: Read>(input: R) -> Result<Vec<(GloveFrame, TrackerPose)>, CsvError> {
    let mut rdr = reader(input);
    let found = rdr.headers()?.clone();
    let glove = if found.get(POSE_COLUMNS.len()) == Some("adc_thumb") {
        GloveKind::Bend
    } else if found.get(POSE_COLUMNS.len()) == Some("hand_gyr_x") {
        GloveKind::Inertial
    } else {
        return Err(CsvError::UnknownHeader(found.iter().take(12).collect::<Vec<_>>().join(",")));
    };
    let header = sensor_header(glove);
    check_header(&found, &header)?;
    let mut out = Vec::new();
    for (k, record) in rdr.records().enumerate() {
        let record = record?;
        let line = record.position().map_or(k as u64 + 2, |p| p.line());
        if record.len() != header.len() {
            return Err(CsvError::FieldCount { line, expected: header.len(), found: record.len() });
        }
        let row = Row { record: &record, header: &header, line };
        let t = row.f64(0)?;
        let seq = row.u64(1)?;
        let pose = TrackerPose { seq, t, position: row.f64s(2)?, orientation: row.f64s(5)? };
        let base = POSE_COLUMNS.len();
        let data = match glove {
            GloveKind::Bend => {
                let mut readings = [0; N_FINGERS];
                for (f, r) in readings.iter_mut().enumerate() {
                    *r = row.i32(base + f)?;
                }
                GloveData::Bend { readings }
            }
            GloveKind::Inertial => {
                let mut imus = [None; N_IMUS];
                for (i, imu) in imus.iter_mut().enumerate() {
                    let start = base + 9 * i;
                    let empty = (start..start + 9).filter(|&c| row.cell(c).is_empty()).count();
                    *imu = match empty {
                        9 => None,
                        0 => {
                            let v: [f64; 9] = row.f64s(start)?;
                            Some(ImuSample {
                                gyr: [v[0], v[1], v[2]],
                                acc: [v[3], v[4], v[5]],
                                mag: [v[6], v[7], v[8]],
                            })
                        }
                        _ => return Err(CsvError::PartialImu { line, imu: IMU_NAMES[i] }),
                    };
                }
                GloveData::Inertial {
                    hand: imus[0],
                    phalanges: std::array::from_fn(|f| std::array::from_fn(|j| imus[1 + f * N_PHALANGES + j])),
                }
            }
        };
        out.push((GloveFrame { seq, t, data }, pose));
    }
    Ok(out)
}

/// Reads the sensor file at `path`; see [`read_sensors`].
pub fn read_sensors_path(path: &Path) -> Result<Vec<(GloveFrame, TrackerPose)>, CsvError> {
    read_sensors(BufReader::new(File::open(path)?))
}

/// Reads a ground-truth file.
pub fn read_truth<R: Read>(input: R) -> Result<Vec<GroundTruth>, CsvError> {
    let mut rdr = reader(input);
    let header = truth_header();
    check_header(rdr.headers()?, &header)?;
    let mut out = Vec::new();
    for (k, record) in rdr.records().enumerate() {
        let record = record?;
        let line = record.position().map_or(k as u64 + 2, |p| p.line());
        if record.len() != header.len() {
            return Err(CsvError::FieldCount { line, expected: header.len(), found: record.len() });
        }
        let row = Row { record: &record, header: &header, line };
        let mut truth = GroundTruth {
            t: row.f64(0)?,
            seq: row.u64(1)?,
            hand_position: row.f64s(2)?,
            hand_orientation: row.f64s(5)?,
            hand_angular_velocity: row.f64s(9)?,
            joints: [[0.0; N_PHALANGES]; N_FINGERS],
            spread: [0.0; N_FINGERS],
            tips: [[0.0; 3]; N_FINGERS],
            phi: [0.0; N_FINGERS],
            bend: [0.0; N_FINGERS],
            segment_orientations: [[[0.0; 4]; N_PHALANGES]; N_FINGERS],
        };
        let mut c = 12;
        for f in 0..N_FINGERS {
            truth.joints[f] = row.f64s(c)?;
            truth.spread[f] = row.f64(c + 3)?;
            c += 4;
        }
        for f in 0..N_FINGERS {
            truth.tips[f] = row.f64s(c)?;
            truth.phi[f] = row.f64(c + 3)?;
            truth.bend[f] = row.f64(c + 4)?;
            c += 5;
        }
        for f in 0..N_FINGERS {
            for j in 0..N_PHALANGES {
                truth.segment_orientations[f][j] = row.f64s(c)?;
                c += 4;
            }
        }
        out.push(truth);
    }
    Ok(out)
}

/// Reads the ground-truth file at `path`; see [`read_truth`].
pub fn read_truth_path(path: &Path) -> Result<Vec<GroundTruth>, CsvError> {
    read_truth(BufReader::new(File::open(path)?))
}
