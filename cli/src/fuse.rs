//! `teleglove fuse`: orientation fusion (VQF) of one IMU's recording, CSV in, quaternions out.
//!
//! The input has a header row naming at least the columns `gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z`
//! (rad/s, m/s², µT; other columns are ignored, lines starting with `#` are comments). The output has the header
//! `qw,qx,qy,qz` and one row per input row: the orientation after that sample, sensor to earth (ENU with the
//! magnetometer, a heading-arbitrary z-up frame with `--no-mag`). A row the filter rejects (a NaN or an infinite
//! value, an all-zero accelerometer) leaves the filter untouched; its output row repeats the previous orientation
//! and a warning names it.

use std::{
    fs::File,
    io::{BufWriter, Write},
    path::PathBuf,
};

use anyhow::{Context, bail};
use teleglove_core::{
    frame::ImuSample,
    fusion::{Fusion, FusionConfig, FusionMode},
};

/// The input columns, in the order of `ImuSample`'s fields.
const COLUMNS: [&str; 9] = ["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z", "mag_x", "mag_y", "mag_z"];

/// Arguments of `teleglove fuse`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The IMU recording (CSV with the columns gyr_x..mag_z).
    #[arg(long)]
    pub imu: PathBuf,
    /// The sampling rate, Hz; a real number, use the exact value (e.g. 285.7142857142857).
    #[arg(long)]
    pub rate: f64,
    /// Ignore the magnetometer: 6D fusion (inclination absolute, heading relative).
    #[arg(long)]
    pub no_mag: bool,
    /// Where to write the quaternions (CSV `qw,qx,qy,qz`).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut fusion = Fusion::new(FusionConfig::new(args.rate)).with_context(|| format!("--rate {}", args.rate))?;
    let mode = if args.no_mag { FusionMode::Imu6d } else { FusionMode::Marg9d };
    let input = File::open(&args.imu).with_context(|| format!("cannot open {}", args.imu.display()))?;
    let mut reader = csv::ReaderBuilder::new().comment(Some(b'#')).trim(csv::Trim::All).from_reader(input);
    let headers = reader.headers().with_context(|| format!("{}: no header row", args.imu.display()))?.clone();
    let mut index = [0usize; 9];
    for (slot, name) in index.iter_mut().zip(COLUMNS) {
        *slot = headers
            .iter()
            .position(|h| h == name)
            .with_context(|| format!("{}: no column {name:?} in the header {headers:?}", args.imu.display()))?;
    }
    let output = File::create(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut out = BufWriter::new(output);
    writeln!(out, "qw,qx,qy,qz")?;
    let (mut rows, mut rejected) = (0usize, 0usize);
    for (i, record) in reader.records().enumerate() {
        // Row numbers count the header as row 1, as a spreadsheet does.
        let row = i + 2;
        let record = record.with_context(|| format!("{}: row {row}", args.imu.display()))?;
        let mut v = [0.0; 9];
        for (value, &col) in v.iter_mut().zip(&index) {
            let field = record.get(col).with_context(|| format!("row {row}: too few columns"))?;
            *value = field.parse().with_context(|| format!("row {row}: {:?} is not a number", field))?;
        }
        let sample = ImuSample { gyr: [v[0], v[1], v[2]], acc: [v[3], v[4], v[5]], mag: [v[6], v[7], v[8]] };
        if let Err(e) = fusion.update(&sample, !args.no_mag) {
            rejected += 1;
            tracing::warn!("row {row}: sample rejected ({e}); repeating the previous orientation");
        }
        let q = fusion.orientation(mode);
        writeln!(out, "{},{},{},{}", q.w, q.i, q.j, q.k)?;
        rows += 1;
    }
    out.flush()?;
    if rows == 0 {
        bail!("{}: no data rows", args.imu.display());
    }
    tracing::info!(
        "fused {rows} samples at {} Hz ({}), {rejected} rejected, into {}",
        args.rate,
        if args.no_mag { "6D" } else { "9D" },
        args.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The command writes one quaternion row per input row, equal to fusing the samples directly, and a rejected
    /// row repeats the previous orientation.
    #[test]
    fn fuse_writes_one_row_per_sample() {
        let dir = std::env::temp_dir().join(format!("teleglove-fuse-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (imu, out) = (dir.join("imu.csv"), dir.join("quats.csv"));
        let mut text = String::from("# a comment line\nt_s,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n");
        let mut samples = Vec::new();
        for i in 0..200 {
            let t = i as f64 / 50.0;
            let s = ImuSample { gyr: [0.1, -0.2, 0.3 * t.sin()], acc: [0.5, 0.2, 9.7], mag: [10.0, 15.0, -40.0] };
            let nan = i == 100;
            let g = |v: f64| if nan { "NaN".to_string() } else { v.to_string() };
            text += &format!(
                "{t},{},{},{},{},{},{},{},{},{}\n",
                g(s.gyr[0]),
                s.gyr[1],
                s.gyr[2],
                s.acc[0],
                s.acc[1],
                s.acc[2],
                s.mag[0],
                s.mag[1],
                s.mag[2]
            );
            samples.push((s, nan));
        }
        std::fs::write(&imu, text).unwrap();
        run(Args { imu: imu.clone(), rate: 50.0, no_mag: false, out: out.clone() }).unwrap();
        let written = std::fs::read_to_string(&out).unwrap();
        let mut lines = written.lines();
        assert_eq!(lines.next(), Some("qw,qx,qy,qz"));
        let rows: Vec<[f64; 4]> = lines
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
                [v[0], v[1], v[2], v[3]]
            })
            .collect();
        assert_eq!(rows.len(), 200);
        let mut fusion = Fusion::new(FusionConfig::new(50.0)).unwrap();
        for (i, (s, nan)) in samples.iter().enumerate() {
            if !nan {
                fusion.update(s, true).unwrap();
            }
            let q = fusion.orientation(FusionMode::Marg9d);
            assert_eq!(rows[i], [q.w, q.i, q.j, q.k], "row {i}");
        }
        assert_eq!(rows[100], rows[99]);
        // A missing column is an error naming it.
        std::fs::write(&imu, "gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y\n1,2,3,4,5,6,7,8\n").unwrap();
        let err = run(Args { imu: imu.clone(), rate: 50.0, no_mag: true, out: out.clone() }).unwrap_err();
        assert!(format!("{err:#}").contains("mag_z"), "{err:#}");
        assert!(run(Args { imu, rate: 0.0, no_mag: true, out }).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
