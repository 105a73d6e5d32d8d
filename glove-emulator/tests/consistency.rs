//! Consistency of the emulator with itself, with `core`'s hand model and with physics: the IMU signals integrate
//! back to the truth, the fingertips are `HandModel::fingertip`'s, readings stay in range, seeds reproduce.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use proptest::prelude::*;
use teleglove_core::frame::{ADC_MAX, GloveData, ImuSample, N_FINGERS, N_IMUS, N_PHALANGES};
use teleglove_glove_emulator::{
    Emulator, EmulatorConfig, Gap, GloveKind, Magnet, Sample, Scenario,
    imu::{EARTH_FIELD_UT, GRAVITY},
    imu_mounting,
};

fn quat(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

fn imus(sample: &Sample) -> [Option<ImuSample>; N_IMUS] {
    match &sample.frame.data {
        GloveData::Inertial { hand, phalanges } => {
            let mut out = [None; N_IMUS];
            out[0] = *hand;
            for f in 0..N_FINGERS {
                for j in 0..N_PHALANGES {
                    out[1 + f * N_PHALANGES + j] = phalanges[f][j];
                }
            }
            out
        }
        other => panic!("expected an inertial frame, got {other:?}"),
    }
}

/// The true orientation of every IMU: its segment's orientation times the documented mounting.
fn imu_truth(sample: &Sample) -> [UnitQuaternion<f64>; N_IMUS] {
    let mount = imu_mounting();
    let mut out = [quat(sample.truth.hand_orientation) * mount; N_IMUS];
    for f in 0..N_FINGERS {
        for j in 0..N_PHALANGES {
            out[1 + f * N_PHALANGES + j] = quat(sample.truth.segment_orientations[f][j]) * mount;
        }
    }
    out
}

fn noiseless(scenario: Scenario, glove: GloveKind, seconds: f64, rate_hz: f64) -> Vec<Sample> {
    let config = EmulatorConfig { seconds, rate_hz, ..EmulatorConfig::new(scenario, glove, 7).noiseless() };
    Emulator::new(config).unwrap().collect()
}

#[test]
fn fingertips_and_phi_follow_core_hand_model() {
    let hand = EmulatorConfig::default().hand;
    for sc in Scenario::ALL {
        for s in noiseless(sc, GloveKind::Bend, sc.default_seconds(), 20.0) {
            for f in 0..N_FINGERS {
                let tip = hand.fingertip(f, s.truth.joints[f], s.truth.spread[f]);
                for (a, b) in tip.iter().zip(&s.truth.tips[f]) {
                    assert!((a - b).abs() < 1e-12, "{sc} t {} finger {f}", s.truth.t);
                }
                let [dx, dy] = hand.fingertip_in_plane(f, s.truth.joints[f]);
                let phi = dx.atan2(dy);
                assert!((phi - s.truth.phi[f]).abs() < 1e-12, "{sc} t {} finger {f} φ", s.truth.t);
                let bend: f64 = s.truth.joints[f].iter().sum();
                assert!((bend - s.truth.bend[f]).abs() < 1e-15);
            }
        }
    }
}

/// Integrating the noiseless gyroscope of every IMU (trapezoidal rule on the body rate, 1 kHz) from the true
/// initial orientation reproduces the true orientation at every sample.
#[test]
fn integrated_gyro_reproduces_truth_orientation() {
    for sc in Scenario::ALL {
        let samples = noiseless(sc, GloveKind::Inertial, 4.0, 1000.0);
        let dt = 1.0 / 1000.0;
        let mut q = imu_truth(&samples[0]);
        let mut worst = 0.0f64;
        for pair in samples.windows(2) {
            let (a, b) = (imus(&pair[0]), imus(&pair[1]));
            let truth = imu_truth(&pair[1]);
            for i in 0..N_IMUS {
                let (wa, wb) = (Vector3::from(a[i].unwrap().gyr), Vector3::from(b[i].unwrap().gyr));
                // Second-order step: the mean rate plus the commutator correction of the rate's change.
                let step = (wa + wb) * (0.5 * dt) + wa.cross(&wb) * (dt * dt / 12.0);
                q[i] *= UnitQuaternion::from_scaled_axis(step);
                worst = worst.max(q[i].angle_to(&truth[i]));
            }
        }
        assert!(worst.to_degrees() < 0.01, "{sc}: integrated gyro off by {}°", worst.to_degrees());
    }
}

/// At rest the noiseless accelerometer reads gravity (upwards, +9.81 m/s²) and the magnetometer the Earth's field,
/// both in the sensor's frame, also for IMUs mounted with an error (whose frames the emulator reports).
#[test]
fn at_rest_accelerometer_reads_gravity_in_sensor_frame() {
    // The calibration sequence holds the hand still and flat for its first 2 s.
    let samples = noiseless(Scenario::Calibration, GloveKind::Inertial, 1.5, 100.0);
    let crooked = EmulatorConfig {
        seconds: 1.5,
        mount_error_rad: 3f64.to_radians(),
        ..EmulatorConfig::new(Scenario::Calibration, GloveKind::Inertial, 7).noiseless()
    };
    let emu = Emulator::new(crooked).unwrap();
    let mountings = emu.imu_mountings().to_vec();
    let errors: Vec<f64> = mountings.iter().map(|m| m.angle_to(&imu_mounting()).to_degrees()).collect();
    assert!(errors.iter().all(|&e| e > 0.1 && e < 15.0), "mounting errors {errors:?}°");
    for s in emu {
        let truth = imu_truth(&s);
        for (i, imu) in imus(&s).iter().enumerate() {
            let q = truth[i] * imu_mounting().inverse() * mountings[i];
            let g = q.inverse() * Vector3::new(0.0, 0.0, GRAVITY);
            assert!((Vector3::from(imu.unwrap().acc) - g).norm() < 1e-12, "imu {i}");
        }
    }
    for s in &samples {
        let truth = imu_truth(s);
        for (i, imu) in imus(s).iter().enumerate() {
            let imu = imu.unwrap();
            let g = truth[i].inverse() * Vector3::new(0.0, 0.0, GRAVITY);
            let m = truth[i].inverse() * Vector3::from(EARTH_FIELD_UT);
            assert!((Vector3::from(imu.acc) - g).norm() < 1e-12, "imu {i}: {:?} vs {g}", imu.acc);
            assert!((Vector3::from(imu.mag) - m).norm() < 1e-12, "imu {i}: {:?} vs {m}", imu.mag);
            assert!(Vector3::from(imu.gyr).norm() < 1e-12);
        }
    }
    // And flat palm down, the hand IMU's z (out of the back of the hand) points up.
    let hand_acc = imus(&samples[0])[0].unwrap().acc;
    assert!((hand_acc[2] - GRAVITY).abs() < 1e-9, "{hand_acc:?}");
}

/// In motion, the noiseless accelerometer reads the second derivative of the IMU's position minus gravity,
/// in its own frame (positions differentiated numerically here, independently of the emulator's exact kinematics).
#[test]
fn moving_accelerometer_matches_differentiated_position() {
    for sc in [Scenario::Wave, Scenario::ReachGrasp, Scenario::Random, Scenario::OpenClose] {
        let emu = Emulator::new(EmulatorConfig::new(sc, GloveKind::Inertial, 3).noiseless()).unwrap();
        let samples: Vec<_> = emu.clone().take(300).collect();
        let h = 1e-4;
        for s in samples.iter().skip(1).step_by(37) {
            let t = s.truth.t;
            let (m, c, p) = (emu.imu_bodies(t - h), emu.imu_bodies(t), emu.imu_bodies(t + h));
            let meas = imus(s);
            for i in 0..N_IMUS {
                let acc_fd = (p[i].pos - 2.0 * c[i].pos + m[i].pos) / (h * h);
                let want = c[i].rot.inverse() * (acc_fd + Vector3::new(0.0, 0.0, GRAVITY));
                let got = Vector3::from(meas[i].unwrap().acc);
                assert!((got - want).norm() < 1e-3, "{sc} t {t} imu {i}: {got} vs {want}");
            }
        }
    }
}

#[test]
fn adc_readings_stay_in_range() {
    for sc in Scenario::ALL {
        for seed in 0..3 {
            let mut config = EmulatorConfig::new(sc, GloveKind::Bend, seed);
            // A sensor far outside its nominal range and a noisy ADC still read inside 0..=1023.
            config.bend_noise.r_flat_spread = 0.3;
            config.bend_noise.adc_noise_lsb = 50.0;
            for s in Emulator::new(config).unwrap() {
                let GloveData::Bend { readings } = s.frame.data else { panic!("bend frame expected") };
                assert!(readings.iter().all(|r| (0..=ADC_MAX).contains(r)), "{sc}: {readings:?}");
            }
        }
    }
}

#[test]
fn bend_reading_tracks_the_finger_bend() {
    // On the flat-fist-flat calibration the reading rises by hundreds of counts and comes back.
    let config = EmulatorConfig::new(Scenario::Calibration, GloveKind::Bend, 11);
    let samples: Vec<_> = Emulator::calibration(&config).unwrap().collect();
    let reading = |s: &Sample| match s.frame.data {
        GloveData::Bend { readings } => readings,
        _ => unreachable!(),
    };
    let (flat, fist, flat_again) = (reading(&samples[100]), reading(&samples[500]), reading(&samples[880]));
    for f in 0..N_FINGERS {
        assert!(fist[f] > flat[f] + 150, "finger {f}: flat {} fist {}", flat[f], fist[f]);
        assert!((flat_again[f] - flat[f]).abs() < 15, "finger {f}: flat {} then {}", flat[f], flat_again[f]);
    }
}

#[test]
fn same_seed_same_samples_other_seed_other_samples() {
    for glove in [GloveKind::Inertial, GloveKind::Bend] {
        let config = EmulatorConfig { seconds: 2.0, ..EmulatorConfig::new(Scenario::Random, glove, 42) };
        let a: Vec<_> = Emulator::new(config.clone()).unwrap().collect();
        let b: Vec<_> = Emulator::new(config.clone()).unwrap().collect();
        assert_eq!(a, b);
        let c: Vec<_> = Emulator::new(EmulatorConfig { seed: 43, ..config }).unwrap().collect();
        assert_ne!(a[10].truth, c[10].truth);
        assert_ne!(a[10].frame, c[10].frame);
    }
}

#[test]
fn calibration_uses_the_same_glove_parts() {
    let config = EmulatorConfig::new(Scenario::Pinch, GloveKind::Bend, 5);
    let run = Emulator::new(config.clone()).unwrap();
    let cal = Emulator::calibration(&config).unwrap();
    assert_eq!(cal.config().scenario, Scenario::Calibration);
    assert_eq!(run.flex_sensors(), cal.flex_sensors());
    assert_eq!(run.imu_parts(), cal.imu_parts());
    let other = Emulator::new(EmulatorConfig { seed: 6, ..config }).unwrap();
    assert_ne!(run.flex_sensors(), other.flex_sensors());
}

#[test]
fn dropouts_lose_imus_or_frames_without_changing_the_rest() {
    let base = EmulatorConfig { seconds: 5.0, ..EmulatorConfig::new(Scenario::OpenClose, GloveKind::Inertial, 9) };
    let clean: Vec<_> = Emulator::new(base.clone()).unwrap().collect();
    let lossy: Vec<_> = Emulator::new(EmulatorConfig { dropout_rate: 0.2, ..base.clone() }).unwrap().collect();
    assert_eq!(clean.len(), lossy.len());
    let (mut lost, mut total) = (0, 0);
    for (c, l) in clean.iter().zip(&lossy) {
        for (ci, li) in imus(c).iter().zip(imus(l).iter()) {
            total += 1;
            match li {
                None => lost += 1,
                // A surviving IMU reads exactly what it would have without dropouts.
                Some(s) => assert_eq!(Some(*s), *ci),
            }
        }
        assert_eq!(c.truth, l.truth);
        assert_eq!(c.pose, l.pose);
    }
    let rate = f64::from(lost) / f64::from(total);
    assert!((rate - 0.2).abs() < 0.02, "dropout rate {rate}");

    let bend = EmulatorConfig { glove: GloveKind::Bend, dropout_rate: 0.1, ..base };
    let frames: Vec<_> = Emulator::new(bend).unwrap().collect();
    assert!(frames.len() > 400 && frames.len() < 490, "{} of 500 frames kept", frames.len());
    assert!(frames.windows(2).any(|w| w[1].frame.seq > w[0].frame.seq + 1));
    assert!(frames.windows(2).all(|w| w[1].frame.seq > w[0].frame.seq && w[1].frame.t > w[0].frame.t));
}

#[test]
fn magnet_disturbs_only_the_magnetometers() {
    let base = EmulatorConfig { seconds: 2.0, ..EmulatorConfig::new(Scenario::Calibration, GloveKind::Inertial, 1) };
    let clean: Vec<_> = Emulator::new(base.clone()).unwrap().collect();
    let config = EmulatorConfig { magnetic_disturbance: Some(Magnet::default()), ..base };
    let disturbed: Vec<_> = Emulator::new(config).unwrap().collect();
    for (c, d) in clean.iter().zip(&disturbed) {
        for (i, (ci, di)) in imus(c).iter().zip(imus(d).iter()).enumerate() {
            let (ci, di) = (ci.unwrap(), di.unwrap());
            assert_eq!((ci.gyr, ci.acc), (di.gyr, di.acc));
            // The default magnet adds about 30 µT at the hand IMU, less at the fingers further away.
            let delta = (Vector3::from(ci.mag) - Vector3::from(di.mag)).norm();
            let lo = if i == 0 { 20.0 } else { 5.0 };
            assert!(delta > lo && delta < 100.0, "imu {i}: field change {delta} µT");
        }
    }
}

/// The BNO055 noise model at rest: the gyro's spread matches its noise density, its mean the drawn bias.
#[test]
fn noise_has_the_modelled_size() {
    let config = EmulatorConfig { seconds: 1.8, ..EmulatorConfig::new(Scenario::Calibration, GloveKind::Inertial, 3) };
    let emu = Emulator::new(config.clone()).unwrap();
    let bias = emu.imu_parts()[0].gyr_bias();
    let samples: Vec<_> = emu.collect();
    let gyr_x: Vec<f64> = samples.iter().map(|s| imus(s)[0].unwrap().gyr[0]).collect();
    let n = gyr_x.len() as f64;
    let mean = gyr_x.iter().sum::<f64>() / n;
    let sd = (gyr_x.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let want_sd = config.imu_noise.gyr_noise_density * config.rate_hz.sqrt();
    assert!((sd / want_sd - 1.0).abs() < 0.25, "gyro sd {sd} rad/s, model {want_sd}");
    assert!((mean - bias[0]).abs() < 4.0 * want_sd / n.sqrt() + 1e-4, "gyro mean {mean}, bias {}", bias[0]);
    // The quantisation to 1/900 rad/s shows in every value.
    assert!(gyr_x.iter().all(|g| ((g * 900.0).round() - g * 900.0).abs() < 1e-6));
}

#[test]
fn tracker_pose_is_the_truth_with_jitter() {
    let samples: Vec<_> =
        Emulator::new(EmulatorConfig { seconds: 2.0, ..EmulatorConfig::new(Scenario::Wave, GloveKind::Bend, 2) })
            .unwrap()
            .collect();
    for s in &samples {
        assert_eq!((s.pose.seq, s.pose.t), (s.frame.seq, s.frame.t));
        let dp = (Vector3::from(s.pose.position) - Vector3::from(s.truth.hand_position)).norm();
        let dq = quat(s.pose.orientation).angle_to(&quat(s.truth.hand_orientation));
        assert!(dp < 0.005 && dq.to_degrees() < 1.0, "jitter {dp} m, {}°", dq.to_degrees());
        let norm = s.pose.orientation.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-12);
    }
}

#[test]
fn bad_configurations_are_rejected() {
    let ok = EmulatorConfig::default();
    for bad in [
        EmulatorConfig { rate_hz: 0.0, ..ok.clone() },
        EmulatorConfig { rate_hz: f64::NAN, ..ok.clone() },
        EmulatorConfig { seconds: -1.0, ..ok.clone() },
        EmulatorConfig { seconds: f64::INFINITY, ..ok.clone() },
        EmulatorConfig { dropout_rate: 1.0, ..ok.clone() },
        EmulatorConfig { seconds: 1e9, rate_hz: 1e3, ..ok.clone() },
        EmulatorConfig { mag_rate_hz: Some(0.0), ..ok.clone() },
        EmulatorConfig { mag_rate_hz: Some(1000.0), ..ok.clone() },
        EmulatorConfig { gap: Some(Gap { start_s: 1.0, seconds: -1.0 }), ..ok.clone() },
        EmulatorConfig { mount_error_rad: f64::NAN, ..ok.clone() },
    ] {
        assert!(Emulator::new(bad.clone()).is_err(), "{bad:?} accepted");
    }
    assert_eq!(Emulator::new(EmulatorConfig { seconds: 0.0, ..ok }).unwrap().count(), 0);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// For any seed, scenario and rate: every value is finite, time stamps increase at the rate, quaternions are
    /// unit, and the ADC stays in range.
    #[test]
    fn every_sample_is_well_formed(seed in any::<u64>(), sc in 0usize..7, inertial in any::<bool>(), rate in 20.0f64..400.0) {
        let glove = if inertial { GloveKind::Inertial } else { GloveKind::Bend };
        let config = EmulatorConfig { seconds: 0.5, rate_hz: rate, ..EmulatorConfig::new(Scenario::ALL[sc], glove, seed) };
        let samples: Vec<_> = Emulator::new(config).unwrap().collect();
        prop_assert_eq!(samples.len() as f64, (0.5 * rate).round());
        for (k, s) in samples.iter().enumerate() {
            prop_assert!((s.frame.t - k as f64 / rate).abs() < 1e-12);
            let q = s.truth.hand_orientation;
            prop_assert!(((q.iter().map(|v| v * v).sum::<f64>()).sqrt() - 1.0).abs() < 1e-12);
            prop_assert!(s.truth.joints.iter().flatten().chain(&s.truth.phi).chain(s.truth.tips.iter().flatten()).all(|v| v.is_finite()));
            match &s.frame.data {
                GloveData::Bend { readings } => prop_assert!(readings.iter().all(|r| (0..=ADC_MAX).contains(r))),
                GloveData::Inertial { .. } => {
                    for imu in imus(s).iter().flatten() {
                        prop_assert!(imu.gyr.iter().chain(&imu.acc).chain(&imu.mag).all(|v| v.is_finite()));
                    }
                }
                other => prop_assert!(false, "unexpected frame {:?}", other),
            }
        }
    }
}

#[test]
fn pinch_brings_thumb_and_index_tips_together() {
    let samples = noiseless(Scenario::Pinch, GloveKind::Bend, 2.5, 100.0);
    let dist = |s: &Sample| (0..3).map(|k| (s.truth.tips[0][k] - s.truth.tips[1][k]).powi(2)).sum::<f64>().sqrt();
    let closest = samples.iter().map(dist).fold(f64::MAX, f64::min);
    let open = dist(&samples[0]);
    assert!(closest < 0.015 && open > 0.05, "thumb-index tips: {open} m open, {closest} m closest");
}

#[test]
fn magnetometer_rate_holds_readings_between_its_samples() {
    let config = EmulatorConfig {
        seconds: 1.0,
        mag_rate_hz: Some(20.0),
        ..EmulatorConfig::new(Scenario::Wave, GloveKind::Inertial, 4)
    };
    let samples: Vec<_> = Emulator::new(config).unwrap().collect();
    let mags: Vec<[f64; 3]> = samples.iter().map(|s| imus(s)[5].unwrap().mag).collect();
    let gyrs: Vec<[f64; 3]> = samples.iter().map(|s| imus(s)[5].unwrap().gyr).collect();
    for k in 0..mags.len() {
        // A new magnetometer reading every fifth frame, the same one repeated in between.
        assert_eq!(mags[k], mags[k - k % 5], "frame {k}");
        if k % 5 == 0 && k > 0 {
            assert_ne!(mags[k], mags[k - 1], "frame {k}");
        }
        if k > 0 {
            assert_ne!(gyrs[k], gyrs[k - 1]);
        }
    }
}

#[test]
fn a_gap_loses_every_sample_inside_it_and_nothing_else() {
    let base = EmulatorConfig { seconds: 2.0, ..EmulatorConfig::new(Scenario::Random, GloveKind::Inertial, 8) };
    let gap = Gap { start_s: 0.5, seconds: 0.25 };
    let full: Vec<_> = Emulator::new(base.clone()).unwrap().collect();
    let gapped: Vec<_> = Emulator::new(EmulatorConfig { gap: Some(gap), ..base }).unwrap().collect();
    let kept: Vec<_> = full.iter().filter(|s| !gap.contains(s.frame.t)).cloned().collect();
    assert_eq!(gapped.len(), 200 - 25);
    assert_eq!(gapped, kept);
}
