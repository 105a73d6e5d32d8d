//! The BROAD check: orientation fusion on real IMU recordings with optical ground truth
//! (`../shared/data/broad/*.csv.gz`, or the directory in `TELEGLOVE_BROAD_DIR`), scored with the dataset's own
//! metric and compared with the reference figures listed beside the data. Without the data (a clone alone) each
//! test says where it looked and passes as skipped.

use std::{
    fs::File,
    io::BufReader,
    path::{Path, PathBuf},
};

use nalgebra::{Quaternion, UnitQuaternion};
use teleglove_core::{
    frame::ImuSample,
    fusion::{Fusion, FusionConfig, FusionMode, Madgwick, OrientationError, Step},
};

/// The reference figures (total RMSE, degrees) from `shared/data/broad/README.md`: trial, VQF 9D (Python `vqf`,
/// default parameters), Madgwick (PyPI `ahrs`, default gain).
const REFERENCE: [(&str, f64, f64); 8] = [
    ("01_undisturbed_slow_rotation_A", 1.99, 3.26),
    ("06_undisturbed_fast_rotation_A", 4.03, 2.53),
    ("10_undisturbed_slow_translation_A", 1.80, 3.85),
    ("15_undisturbed_fast_translation_A", 2.31, 8.69),
    ("21_undisturbed_fast_combined", 4.08, 8.14),
    ("24_disturbed_tapping_A", 1.55, 2.00),
    ("29_disturbed_stationary_magnet_B", 2.38, 5.95),
    ("33_disturbed_attached_magnet_2cm", 3.75, 10.22),
];
/// The reference mean of the eight VQF figures, degrees.
const REFERENCE_VQF_MEAN_DEG: f64 = 2.74;
/// How far a figure may lie from the reference: the reference is rounded to 0.01°, and a faithful port matches the
/// original to about 1e-5°.
const MARGIN_DEG: f64 = 0.01;

/// One BROAD trial, read from its gzip CSV file.
struct Trial {
    rate_hz: f64,
    samples: Vec<ImuSample>,
    truth: Vec<Option<UnitQuaternion<f64>>>,
    movement: Vec<bool>,
}

/// The BROAD directory: `$TELEGLOVE_BROAD_DIR` (which must exist), else `../shared/data/broad` beside the clone when
/// it exists. `None` (with one line saying where it looked and how to provide the data) skips the BROAD tests: a
/// clone alone has no `../shared`.
fn broad_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("TELEGLOVE_BROAD_DIR") {
        let dir = PathBuf::from(dir);
        assert!(dir.is_dir(), "TELEGLOVE_BROAD_DIR={} is not a directory", dir.display());
        return Some(dir);
    }
    let beside = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/broad");
    if beside.is_dir() {
        return Some(beside);
    }
    eprintln!(
        "SKIPPED: no BROAD data at {} and TELEGLOVE_BROAD_DIR is not set; set it to a directory of the BROAD trials \
         (`<trial>.csv.gz`) to run this test",
        beside.display()
    );
    None
}

fn read_trial(path: &Path) -> Trial {
    let file = File::open(path).unwrap_or_else(|e| panic!("cannot open {}: {e}", path.display()));
    let mut text = String::new();
    std::io::Read::read_to_string(&mut flate2::read::GzDecoder::new(BufReader::new(file)), &mut text)
        .unwrap_or_else(|e| panic!("cannot decompress {}: {e}", path.display()));
    let (comment, body) = text.split_once('\n').expect("a comment line");
    let rate_hz: f64 = comment
        .split(';')
        .find_map(|part| part.trim().strip_prefix("sampling_rate_hz="))
        .expect("the comment line names the sampling rate")
        .parse()
        .expect("a numeric sampling rate");
    let mut reader = csv::ReaderBuilder::new().has_headers(true).from_reader(body.as_bytes());
    let headers = reader.headers().expect("a header row").clone();
    assert_eq!(
        headers.iter().collect::<Vec<_>>(),
        [
            "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z", "mag_x", "mag_y", "mag_z", "opt_qw", "opt_qx",
            "opt_qy", "opt_qz", "movement"
        ]
    );
    let mut trial = Trial { rate_hz, samples: Vec::new(), truth: Vec::new(), movement: Vec::new() };
    let mut v = [0.0f64; 14];
    for record in reader.records() {
        let record = record.expect("a well-formed row");
        for (slot, field) in v.iter_mut().zip(record.iter()) {
            *slot = field.parse().unwrap_or_else(|_| panic!("not a number: {field:?}"));
        }
        trial.samples.push(ImuSample { gyr: [v[0], v[1], v[2]], acc: [v[3], v[4], v[5]], mag: [v[6], v[7], v[8]] });
        let q = Quaternion::new(v[9], v[10], v[11], v[12]);
        trial.truth.push(q.coords.iter().all(|c| c.is_finite()).then(|| UnitQuaternion::from_quaternion(q)));
        trial.movement.push(v[13] == 1.0);
    }
    trial
}

/// Total, heading and inclination RMSE in degrees over the scored samples (in motion, with ground truth).
fn rmse_deg(trial: &Trial, estimates: &[UnitQuaternion<f64>]) -> [f64; 3] {
    let mut sum = [0.0; 3];
    let mut n = 0usize;
    for ((est, truth), &moving) in estimates.iter().zip(&trial.truth).zip(&trial.movement) {
        if let (true, Some(truth)) = (moving, truth) {
            let e = OrientationError::between(est, truth);
            for (s, v) in sum.iter_mut().zip([e.total, e.heading, e.inclination]) {
                *s += v * v;
            }
            n += 1;
        }
    }
    assert!(n > 1000, "too few scored samples: {n}");
    sum.map(|s| (s / n as f64).sqrt().to_degrees())
}

fn run_vqf(trial: &Trial) -> Vec<UnitQuaternion<f64>> {
    let mut fusion = Fusion::new(FusionConfig::new(trial.rate_hz)).expect("a valid configuration");
    trial
        .samples
        .iter()
        .map(|s| {
            fusion.update(s, true).expect("BROAD samples are finite");
            fusion.orientation(FusionMode::Marg9d)
        })
        .collect()
}

fn run_madgwick(trial: &Trial) -> Vec<UnitQuaternion<f64>> {
    let mut filter = Madgwick::new(trial.rate_hz, Madgwick::BETA_MARG).expect("a valid configuration");
    trial
        .samples
        .iter()
        .map(|s| {
            filter.update(s, true).expect("BROAD samples are finite");
            filter.orientation()
        })
        .collect()
}

#[test]
fn fusion_matches_the_reference_vqf_on_broad() {
    let Some(dir) = broad_dir() else { return };
    let mut ours = Vec::new();
    eprintln!("BROAD total RMSE, degrees (dir {})", dir.display());
    eprintln!("| trial | ours (VQF 9D) | heading | inclination | ref VQF | our Madgwick | ref Madgwick |");
    for (name, ref_vqf, ref_madgwick) in REFERENCE {
        let trial = read_trial(&dir.join(format!("{name}.csv.gz")));
        assert!((trial.rate_hz - 2000.0 / 7.0).abs() < 1e-9, "{name}: unexpected rate {}", trial.rate_hz);
        let [total, heading, inclination] = rmse_deg(&trial, &run_vqf(&trial));
        let [madgwick, _, _] = rmse_deg(&trial, &run_madgwick(&trial));
        eprintln!(
            "| {name} | {total:.3} | {heading:.3} | {inclination:.3} | {ref_vqf:.2} | {madgwick:.2} | {ref_madgwick:.2} |"
        );
        ours.push((name, total, ref_vqf, ref_madgwick));
    }
    let mean = ours.iter().map(|o| o.1).sum::<f64>() / ours.len() as f64;
    eprintln!("| mean of 8 | {mean:.3} | | | {REFERENCE_VQF_MEAN_DEG:.2} | | 5.58 |");
    for &(name, total, ref_vqf, ref_madgwick) in &ours {
        assert!(
            (total - ref_vqf).abs() <= MARGIN_DEG + 0.005,
            "{name}: {total:.4}° differs from the reference VQF figure {ref_vqf:.2}°"
        );
        if ref_vqf < ref_madgwick {
            assert!(total < ref_madgwick, "{name}: {total:.3}° does not beat Madgwick's {ref_madgwick:.2}°");
        }
    }
    assert!(mean <= REFERENCE_VQF_MEAN_DEG + MARGIN_DEG, "mean {mean:.4}° is worse than the reference");
}

/// Runs trial 21 with time stamps, dropping 10 % of the samples at random (seeded) and, if `gap`, every sample of
/// one second in the middle. Returns the RMSE over the samples that arrived, and the number of re-synchronisations.
fn run_with_dropouts(dir: &Path, gap: bool) -> ([f64; 3], usize) {
    let mut trial = read_trial(&dir.join("21_undisturbed_fast_combined.csv.gz"));
    let ts = 1.0 / trial.rate_hz;
    let n = trial.samples.len();
    let hole = if gap { (n / 2)..(n / 2 + (1.0 / ts) as usize) } else { 0..0 };
    let mut fusion = Fusion::new(FusionConfig::new(trial.rate_hz)).expect("a valid configuration");
    let mut rng: u64 = 0x5eed;
    let mut estimates = Vec::with_capacity(n);
    let mut resyncs = 0;
    for i in 0..n {
        // A small linear congruential generator keeps the test deterministic without a dependency.
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        if (rng >> 33).is_multiple_of(10) || hole.contains(&i) {
            // A sample that never arrived has no estimate to score.
            trial.movement[i] = false;
        } else {
            let step = fusion.update_at(i as f64 * ts, &trial.samples[i], true).expect("BROAD samples are finite");
            resyncs += matches!(step, Step::Resynchronised { .. }) as usize;
        }
        let q = fusion.orientation(FusionMode::Marg9d);
        assert!(q.coords.iter().all(|v| v.is_finite()), "sample {i}: not finite");
        estimates.push(q);
    }
    (rmse_deg(&trial, &estimates), resyncs)
}

/// Dropped samples are bridged by integrating the gyroscope over the real interval: the error does not grow.
#[test]
fn fusion_bridges_dropped_samples_on_broad() {
    let Some(dir) = broad_dir() else { return };
    let ([total, heading, inclination], resyncs) = run_with_dropouts(&dir, false);
    eprintln!("trial 21, 10 % dropped: total {total:.3}°, heading {heading:.3}°, inclination {inclination:.3}°");
    assert_eq!(resyncs, 0);
    assert!(total <= 4.08 + 0.3, "total RMSE {total:.3}° with dropouts");
}

/// A one-second hole in the middle of fast motion re-synchronises the filter once; the orientation is unknown
/// after it and re-converges (the heading from the magnetometer, fast for its first τ_mag thanks to the heading
/// fast start), which shows in the RMSE, but it stays finite and bounded: measured 5.51° (6.39° without the fast
/// start).
#[test]
fn fusion_resynchronises_after_a_gap_on_broad() {
    let Some(dir) = broad_dir() else { return };
    let ([total, heading, inclination], resyncs) = run_with_dropouts(&dir, true);
    eprintln!(
        "trial 21, 10 % dropped and a 1 s gap: total {total:.3}°, heading {heading:.3}°, inclination {inclination:.3}°"
    );
    assert_eq!(resyncs, 1, "exactly the one long gap re-synchronises");
    assert!(total <= 6.0, "total RMSE {total:.3}° after a gap");
}
