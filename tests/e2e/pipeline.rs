//! End-to-end tests of the copy-control pipeline, and the check of our trajectory generator against the official
//! Ruckig (C++, through the `ruckig` crate).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use teleglove_core::limits::JointLimits;
use teleglove_core::pipeline::{Synchronisation, TrajectoryGenerator};

/// Our generator (rsruckig, pure Rust) and the official Ruckig produce the same time-synchronised trajectory for
/// random state-to-state motions of 7 joints away from the position limits: every sampled position, velocity and
/// acceleration agrees within 1e-9.
#[test]
fn trajectory_matches_official_ruckig() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let dt = 1e-3;
    let n = 7;
    let mut worst = [0.0f64; 3];
    for _case in 0..40 {
        let limits: Vec<JointLimits> = (0..n)
            .map(|_| JointLimits {
                min: -10.0,
                max: 10.0,
                max_vel: rng.random_range(0.5..3.0),
                max_acc: rng.random_range(2.0..20.0),
                max_jerk: rng.random_range(20.0..500.0),
            })
            .collect();
        let start: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let target: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();

        let mut ours = TrajectoryGenerator::new(dt, limits.clone(), Synchronisation::Time, &start).unwrap();
        ours.set_target(&target);

        let mut otg = ruckig::Ruckig::new_direct(n, dt);
        let mut input = ruckig::InputParameter::new(n);
        let mut output = ruckig::OutputParameter::new_direct(n);
        input.current_position = start.clone();
        input.current_velocity = vec![0.0; n];
        input.current_acceleration = vec![0.0; n];
        input.target_position = target.clone();
        input.target_velocity = vec![0.0; n];
        input.target_acceleration = vec![0.0; n];
        input.max_velocity = limits.iter().map(|l| l.max_vel).collect();
        input.max_acceleration = limits.iter().map(|l| l.max_acc).collect();
        input.max_jerk = limits.iter().map(|l| l.max_jerk).collect();

        let mut steps = 0;
        loop {
            let res = otg.update(&mut input, &mut output);
            assert!(matches!(res, ruckig::Result::Working | ruckig::Result::Finished), "{res:?}");
            let s = ours.step();
            for j in 0..n {
                worst[0] = worst[0].max((s.pos[j] - output.new_position[j]).abs());
                worst[1] = worst[1].max((s.vel[j] - output.new_velocity[j]).abs());
                worst[2] = worst[2].max((s.acc[j] - output.new_acceleration[j]).abs());
            }
            output.pass_to_input(&mut input);
            steps += 1;
            if res == ruckig::Result::Finished {
                break;
            }
            assert!(steps < 100_000);
        }
        assert!(ours.plan_kind().is_none(), "ours should have arrived when Ruckig did (after {steps} steps)");
    }
    assert!(worst.iter().all(|w| *w < 1e-9), "largest difference in pos, vel, acc: {worst:?}");
}
