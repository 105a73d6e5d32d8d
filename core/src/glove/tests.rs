//! Tests of the glove processor on synthetic, exactly consistent IMU data.

// Indices mirror the notation of the checks (finger i, joint k).
#![allow(clippy::needless_range_loop)]

use super::*;

const RATE_HZ: f64 = 100.0;
const DEG: f64 = std::f64::consts::PI / 180.0;
/// The earth's field in ENU, µT: north and down.
const FIELD: [f64; 3] = [0.0, 20.0, -45.0];

/// A tiny seeded generator, so that the tests need no dependency.
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A hand pose: hand orientation (ENU), flexion per joint and spread per finger (rad).
#[derive(Clone, Copy)]
struct Pose {
    hand: UnitQuaternion<f64>,
    joints: [[f64; 3]; 5],
    spread: [f64; 5],
}

fn hand_model() -> HandModel {
    HandModel::human(0.19).unwrap()
}

/// The IMU orientations (ENU) of a pose: the hand first, then the phalanges.
fn imu_orientations(model: &HandModel, pose: &Pose) -> Vec<UnitQuaternion<f64>> {
    let m = mounting::imu_mounting();
    let mut out = vec![pose.hand * m];
    for (i, f) in model.fingers.iter().enumerate() {
        let (x, y) = (Vector3::from(f.flexion), Vector3::from(f.straight));
        let plane = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
            x,
            y,
            x.cross(&y),
        ])));
        let mut seg = pose.hand * plane * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), pose.spread[i]);
        for k in 0..3 {
            seg *= UnitQuaternion::from_axis_angle(&-Vector3::z_axis(), pose.joints[i][k]);
            out.push(seg * m);
        }
    }
    out
}

/// The IMU samples between two poses `dt` apart: body rates of the interval, gravity and field at the end.
fn frame_between(model: &HandModel, seq: u64, t: f64, before: &Pose, after: &Pose, dt: f64, bias: f64) -> GloveFrame {
    let r0 = imu_orientations(model, before);
    let r1 = imu_orientations(model, after);
    let samples: Vec<ImuSample> = r0
        .iter()
        .zip(&r1)
        .map(|(a, b)| {
            let mut gyr = (a.inverse() * b).scaled_axis() / dt;
            // A constant bias about the sensor's own z, the kind that makes 6D heading drift.
            gyr.z += bias;
            let acc = b.inverse() * Vector3::new(0.0, 0.0, 9.81);
            let mag = b.inverse() * Vector3::from(FIELD);
            ImuSample { gyr: gyr.into(), acc: acc.into(), mag: mag.into() }
        })
        .collect();
    let phalanges = std::array::from_fn(|i| std::array::from_fn(|k| Some(samples[1 + 3 * i + k])));
    GloveFrame { seq, t, data: GloveData::Inertial { hand: Some(samples[0]), phalanges } }
}

fn processor() -> GloveProcessor {
    GloveProcessor::new(GloveConfig::new(hand_model(), RATE_HZ)).unwrap()
}

/// Runs `n` frames of a motion given as a function of time and returns the readings and the poses.
fn run(proc_: &mut GloveProcessor, n: usize, bias: f64, motion: impl Fn(f64) -> Pose) -> Vec<(HandReading, Pose)> {
    let model = proc_.config().hand;
    let dt = 1.0 / RATE_HZ;
    (1..=n)
        .map(|i| {
            let t = i as f64 * dt;
            let (before, after) = (motion(t - dt), motion(t));
            let frame = frame_between(&model, i as u64, t, &before, &after, dt, bias);
            (proc_.process(&frame).unwrap(), after)
        })
        .collect()
}

fn tilted(yaw: f64, pitch: f64, roll: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll, pitch, yaw)
}

fn max_joint_error_deg(readings: &[(HandReading, Pose)], from: usize) -> f64 {
    readings[from..]
        .iter()
        .flat_map(|(r, p)| (0..5).flat_map(move |i| (0..3).map(move |k| (r.joints[i][k] - p.joints[i][k]).abs())))
        .fold(0.0, f64::max)
        / DEG
}

#[test]
fn static_poses_give_the_joint_angles_tips_and_phi() {
    let model = hand_model();
    let mut rng = Lcg(7);
    for _ in 0..20 {
        let joints = std::array::from_fn(|_| {
            [rng.uniform(0.0, 80.0) * DEG, rng.uniform(0.0, 90.0) * DEG, rng.uniform(0.0, 60.0) * DEG]
        });
        let spread = std::array::from_fn(|_| rng.uniform(-10.0, 10.0) * DEG);
        // A hand tilted well away from palm-down, so that every joint's heading is observable.
        let hand = tilted(rng.uniform(-3.0, 3.0), rng.uniform(0.3, 0.9), rng.uniform(0.4, 1.0));
        let pose = Pose { hand, joints, spread };
        let mut p = processor();
        let readings = run(&mut p, 300, 0.0, |_| pose);
        let (last, _) = readings.last().unwrap();
        for i in 0..5 {
            for k in 0..3 {
                let err = (last.joints[i][k] - joints[i][k]).abs() / DEG;
                assert!(err < 0.2, "finger {i} joint {k}: error {err}°");
            }
            assert!((last.spread[i] - spread[i]).abs() / DEG < 0.2, "finger {i} spread");
            let tip = model.fingers[i].fingertip(joints[i], spread[i]);
            let tip_err = (Vector3::from(last.tips[i]) - Vector3::from(tip)).norm();
            assert!(tip_err < 1e-3, "finger {i}: tip error {tip_err} m");
            let phi = finger::phi_from_tip(&model.fingers[i], tip).unwrap();
            assert!((last.phi[i] - phi).abs() / DEG < 0.3, "finger {i}: φ");
            assert!(!last.stale[i]);
        }
        // The hand IMU's 9D orientation, in the operator frame (facing north).
        let truth = enu_to_operator_facing_north() * hand;
        let err = last.hand_orientation.unwrap().angle_to(&truth) / DEG;
        assert!(err < 0.5, "hand orientation error {err}°");
    }
}

/// Moving hand, opening and closing fingers, and a gyroscope bias about each sensor's z axis that makes every
/// 6D heading drift differently: the kinematic heading correction keeps the joints right.
#[test]
fn moving_hand_with_drifting_headings() {
    let motion = |t: f64| {
        let c = 0.5 - 0.5 * (1.3 * t).cos();
        Pose {
            hand: tilted(0.4 * (0.3 * t).sin(), 0.6 + 0.3 * (0.5 * t).sin(), 0.7 + 0.2 * (0.7 * t).cos()),
            joints: std::array::from_fn(|i| {
                let s = 1.0 - 0.1 * i as f64;
                [70.0 * DEG * c * s, 90.0 * DEG * c, 60.0 * DEG * c]
            }),
            spread: std::array::from_fn(|i| (i as f64 - 2.0) * 4.0 * DEG * (1.0 - c)),
        }
    };
    for bias_deg_s in [0.0, 0.3] {
        let mut p = processor();
        let readings = run(&mut p, 3000, bias_deg_s * DEG, motion);
        let err = max_joint_error_deg(&readings, 300);
        assert!(err < 2.0, "bias {bias_deg_s}°/s: largest joint error {err}°");
        let rms = (readings[300..]
            .iter()
            .flat_map(|(r, p)| (0..5).flat_map(move |i| (0..3).map(move |k| (r.joints[i][k] - p.joints[i][k]).powi(2))))
            .sum::<f64>()
            / (readings.len() - 300) as f64
            / 15.0)
            .sqrt()
            / DEG;
        assert!(rms < 0.5, "bias {bias_deg_s}°/s: joint RMS {rms}°");
    }
}

/// A magnetic disturbance at the glove changes the hand's 9D heading at most, never a finger joint: the joints use
/// the 6D orientations only.
#[test]
fn a_magnetic_disturbance_does_not_bend_fingers() {
    let model = hand_model();
    let motion = |t: f64| Pose {
        hand: tilted(0.2 * t, 0.5, 0.6),
        joints: [[0.3 + 0.2 * t.sin(), 0.5, 0.4]; 5],
        spread: [0.0; 5],
    };
    let (mut clean, mut disturbed) = (processor(), processor());
    let dt = 1.0 / RATE_HZ;
    for i in 1..=500 {
        let t = i as f64 * dt;
        let frame = frame_between(&model, i, t, &motion(t - dt), &motion(t), dt, 0.0);
        let mut bad = frame.clone();
        if let GloveData::Inertial { hand, phalanges } = &mut bad.data {
            let push =
                |s: &mut ImuSample| s.mag = [s.mag[0] + 40.0 * (0.01 * i as f64).sin(), s.mag[1] - 30.0, s.mag[2]];
            push(hand.as_mut().unwrap());
            phalanges.iter_mut().flatten().for_each(|s| push(s.as_mut().unwrap()));
        }
        let (a, b) = (clean.process(&frame).unwrap(), disturbed.process(&bad).unwrap());
        assert_eq!(a.joints, b.joints);
        assert_eq!(a.tips, b.tips);
    }
}

#[test]
fn bad_frames_are_rejected_and_change_nothing() {
    let model = hand_model();
    let pose = |t: f64| Pose { hand: tilted(0.1 * t, 0.5, 0.6), joints: [[0.4, 0.6, 0.3]; 5], spread: [0.05; 5] };
    let dt = 1.0 / RATE_HZ;
    let frame =
        |i: u64| frame_between(&model, i, i as f64 * dt, &pose((i - 1) as f64 * dt), &pose(i as f64 * dt), dt, 0.0);
    let mut p = processor();
    for i in 1..100 {
        p.process(&frame(i)).unwrap();
    }
    let mut reference = p.clone();

    let mut nan = frame(100);
    if let GloveData::Inertial { phalanges, .. } = &mut nan.data {
        phalanges[2][1].as_mut().unwrap().acc[0] = f64::NAN;
    }
    assert!(matches!(
        p.process(&nan),
        Err(GloveError::Imu {
            imu: ImuId::Phalanx { finger: 2, phalanx: 1 },
            error: FusionError::NotFinite { sensor: "acc", axis: 0, .. }
        })
    ));
    let mut inf = frame(100);
    if let GloveData::Inertial { hand, .. } = &mut inf.data {
        hand.as_mut().unwrap().gyr[2] = f64::INFINITY;
    }
    assert!(matches!(p.process(&inf), Err(GloveError::Imu { imu: ImuId::Hand, .. })));
    let back = frame(50);
    assert!(matches!(p.process(&back), Err(GloveError::TimeNotIncreasing { .. })));
    let nan_t = GloveFrame { t: f64::NAN, ..frame(100) };
    assert!(matches!(p.process(&nan_t), Err(GloveError::BadTime { .. })));
    let empty = GloveFrame { seq: 100, t: 1.0, data: GloveData::Inertial { hand: None, phalanges: [[None; 3]; 5] } };
    assert_eq!(p.process(&empty), Err(GloveError::NoSensors));
    assert_eq!(
        p.process(&GloveFrame { seq: 100, t: 1.0, data: GloveData::Bend { readings: [0; 5] } }),
        Err(GloveError::NotCalibrated)
    );
    assert!(matches!(
        p.process(&GloveFrame { seq: 100, t: 1.0, data: GloveData::Bend { readings: [0, 1024, 0, 0, 0] } }),
        Err(GloveError::AdcOutOfRange { finger: "index", reading: 1024 })
    ));
    assert!(matches!(
        p.process(&GloveFrame { seq: 100, t: 1.0, data: GloveData::Joints { angles: [[0.0, f64::NAN, 0.0]; 5] } }),
        Err(GloveError::NotFinite { finger: "thumb", .. })
    ));
    // The rejected frames left no trace: the next frames give exactly what a processor that never saw them gives.
    for i in 100..150 {
        assert_eq!(p.process(&frame(i)).unwrap(), reference.process(&frame(i)).unwrap());
    }
}

#[test]
fn a_missing_sensor_holds_its_finger_and_recovers() {
    let model = hand_model();
    let pose = |t: f64| Pose {
        hand: tilted(0.1, 0.5, 0.6),
        joints: [[0.2 + 0.3 * (t * 2.0).sin().abs(), 0.6, 0.3]; 5],
        spread: [0.0; 5],
    };
    let dt = 1.0 / RATE_HZ;
    let mut p = processor();
    for i in 1..=400u64 {
        let t = i as f64 * dt;
        let mut frame = frame_between(&model, i, t, &pose(t - dt), &pose(t), dt, 0.0);
        let gone = (200..260).contains(&i);
        if gone && let GloveData::Inertial { phalanges, .. } = &mut frame.data {
            phalanges[1][0] = None;
        }
        let before = p.last_reading().cloned();
        let r = p.process(&frame).unwrap();
        assert_eq!(r.stale, [false, gone, false, false, false]);
        if gone {
            assert_eq!(r.joints[1], before.unwrap().joints[1], "a stale finger keeps its values");
        }
        assert!(r.joints.iter().flatten().all(|v| v.is_finite()));
        if i == 400 {
            let err = (r.joints[1][0] - pose(t).joints[1][0]).abs() / DEG;
            assert!(err < 0.5, "index MCP error {err}° after the sensor came back");
        }
    }
}

#[test]
fn per_joint_mode_passes_angles_within_limits() {
    let mut config = GloveConfig::new(hand_model(), RATE_HZ);
    config.joint_limits = Some(JointLimits { min: 0.0, max: 1.5, max_vel: 5.0, max_acc: 50.0, max_jerk: 500.0 });
    let mut p = GloveProcessor::new(config).unwrap();
    let angles = [[0.2, 0.4, 0.1], [-0.3, 2.0, 0.5], [0.0; 3], [1.0; 3], [0.5, 0.5, 0.5]];
    let r = p.process(&GloveFrame { seq: 1, t: 0.0, data: GloveData::Joints { angles } }).unwrap();
    assert_eq!(r.joints[0], [0.2, 0.4, 0.1]);
    assert_eq!(r.joints[1], [0.0, 1.5, 0.5]);
    let model = hand_model();
    for i in 0..5 {
        assert_eq!(r.tips[i], model.fingers[i].fingertip(r.joints[i], 0.0));
        assert!((r.phi[i] - finger::phi_from_tip(&model.fingers[i], r.tips[i]).unwrap()).abs() < 1e-12);
    }
}

#[test]
fn fingertip_mode_gives_phi_and_equal_angles() {
    let model = hand_model();
    let mut p = processor();
    let tips = std::array::from_fn(|i| model.fingers[i].fingertip([0.5; 3], 0.0));
    let r = p.process(&GloveFrame { seq: 1, t: 0.0, data: GloveData::Fingertips { tips } }).unwrap();
    for i in 0..5 {
        for k in 0..3 {
            assert!((r.joints[i][k] - 0.5).abs() < 1e-6, "finger {i}: {:?}", r.joints[i]);
        }
        assert!(r.spread[i].abs() < 1e-9);
    }
}

#[test]
fn bend_calibration_from_flat_hand_and_fist() {
    let model = hand_model();
    let fist = [[0.9, 1.2, 0.8]; 5];
    // A sensor whose reading grows linearly with the finger's total bend.
    let reading = |q: [f64; 3]| 700.0 + 40.0 * (q[0] + q[1] + q[2]);
    let poses =
        [CalibrationPose::flat([reading([0.0; 3]); 5]), CalibrationPose { readings: fist.map(reading), joints: fist }];
    let calibration = BendCalibration::fit(&model, &poses, 1).unwrap();
    let mut config = GloveConfig::new(model, RATE_HZ);
    config.bend = Some(calibration);
    let mut p = GloveProcessor::new(config).unwrap();
    // Halfway along the synergy the joints are halfway too.
    let half = [0.45, 0.6, 0.4];
    let r = p
        .process(&GloveFrame { seq: 1, t: 0.0, data: GloveData::Bend { readings: [reading(half).round() as i32; 5] } })
        .unwrap();
    for i in 0..5 {
        for k in 0..3 {
            assert!((r.joints[i][k] - half[k]).abs() < 0.02, "finger {i}: {:?}", r.joints[i]);
        }
        assert_eq!(r.tips[i], model.fingers[i].fingertip(r.joints[i], 0.0));
    }
    assert!(BendCalibration::fit(&model, &poses[..1], 1).is_err());
    let from_frames = CalibrationPose::from_frames(
        &[
            GloveFrame { seq: 0, t: 0.0, data: GloveData::Bend { readings: [700, 702, 704, 706, 708] } },
            GloveFrame { seq: 1, t: 0.01, data: GloveData::Bend { readings: [702, 704, 706, 708, 710] } },
        ],
        [[0.0; 3]; 5],
    )
    .unwrap();
    assert_eq!(from_frames.readings, [701.0, 703.0, 705.0, 707.0, 709.0]);
}

/// The whole processor state survives serialisation (the FMU saves and restores it): the restored processor
/// continues bit for bit.
#[test]
fn serialised_processor_continues_bit_for_bit() {
    let model = hand_model();
    let motion = |t: f64| Pose {
        hand: tilted(0.3 * t, 0.5, 0.6),
        joints: [[0.3 + 0.2 * t.sin(), 0.5, 0.4]; 5],
        spread: [0.02; 5],
    };
    let dt = 1.0 / RATE_HZ;
    let frame =
        |i: u64| frame_between(&model, i, i as f64 * dt, &motion((i - 1) as f64 * dt), &motion(i as f64 * dt), dt, 0.0);
    let mut p = processor();
    for i in 1..150 {
        p.process(&frame(i)).unwrap();
    }
    let text = serde_json::to_string(&p).unwrap();
    let mut restored: GloveProcessor = serde_json::from_str(&text).unwrap();
    for i in 150..300 {
        assert_eq!(p.process(&frame(i)).unwrap(), restored.process(&frame(i)).unwrap());
    }
}

#[test]
fn tip_from_plane_is_the_hand_models_fingertip() {
    let model = hand_model();
    let mut rng = Lcg(11);
    for _ in 0..200 {
        let q = [rng.uniform(-0.3, 1.6), rng.uniform(0.0, 1.9), rng.uniform(0.0, 1.4)];
        let spread = rng.uniform(-0.4, 0.4);
        for finger in &model.fingers {
            assert_eq!(tip_from_plane(finger, finger.tip_in_plane(q), spread), finger.fingertip(q, spread));
        }
    }
}
