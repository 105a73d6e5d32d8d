
/// A guarded pipeline restored from its serialised state mid-attack continues bit for bit (the guard's working
/// state is rebuilt, and its decisions do not depend on it: a lower bound passes only where the exact check does).
#[test]
fn a_restored_guarded_pipeline_continues_bit_for_bit() {
    let mut p = guarded_pipeline("panda");
    let pose = |k: u64| {
        let t = k as f64 * 0.01;
        let pos = start() - Vector3::new(0.0, 0.0, 0.8 * ramp(t, 0.1, 1.0));
        let q = nominal_orientation().into_inner();
        TrackerPose { seq: k + 1, t, position: pos.into(), orientation: [q.w, q.i, q.j, q.k] }
    };
    for k in 0..80 {
        let _ = p.push_pose(&pose(k));
        for _ in 0..10 {
            p.step();
        }
    }
    assert!(p.stats().n_guarded_targets > 0, "{:?}", p.stats());
    let text = serde_json::to_string(&p).unwrap();
    let mut restored: Pipeline = serde_json::from_str(&text).unwrap();
    for k in 80..200 {
        let (a, b) = (p.push_pose(&pose(k)), restored.push_pose(&pose(k)));
        assert_eq!(a, b);
        for _ in 0..10 {
            let row = p.step().clone();
            assert_eq!(&row, restored.step(), "pose {k}");
        }
    }
}
