//! Two hands, two arms, through the real binary: `teleglove demo --hands both` runs two emulated gloves (the
//! operator's left and right hand in a two-handed scenario) into one bridge whose two pairs drive the left and the
//! right arm of the AR-601-like body in one shared collision world, and two simulated robots.

use std::time::Duration;

use crate::nodes::{Node, args};

/// For every two-handed scenario: no instant under the margin between the arms (each arm's command against the
/// other's newest, as the robots stand), no breach of the limits or of the margin to the body at either robot,
/// nothing lost, every command of both arms compared with its hand's target, and the plot with both arms.
#[test]
fn the_two_handed_demo_keeps_the_arms_apart_and_both_track() {
    for scenario in TWO_HANDED {
        let _serial = crate::nodes::one_at_a_time();
        let out = std::env::temp_dir().join(format!("teleglove-e2e-bimanual-{scenario}-{}", std::process::id()));
        let demo = Node::spawn(
            "demo",
            &args(&[
                "demo",
                "--hands",
                "both",
                "--scenario",
                scenario,
                "--seconds",
                "8",
                "--data",
                "fingertips",
                "--rt-priority",
                "0",
                "--json",
                "--out",
                out.to_str().unwrap(),
            ]),
        );
        let s = demo.wait_json(Duration::from_secs(120));
        let between = &s["between_arms"];
        eprintln!("demo --hands both --scenario {scenario}: between the arms {between}");
        assert!(between["n"].as_u64().unwrap() > 2000, "{between}");
        assert_eq!(between["under_margin"], 0, "{scenario}: {between}");
        let margin = between["margin_m"].as_f64().unwrap();
        assert!(between["min_distance_m"].as_f64().unwrap() >= margin, "{between}");
        let arms = s["arms"].as_array().unwrap();
        assert_eq!(arms.len(), 2);
        for arm in arms {
            let pair = arm["pair"].as_str().unwrap();
            let t = &arm["tracking"];
            eprintln!(
                "  {pair}: tracking {t}, latency {}, smallest distance {} m",
                arm["latency"], arm["executed_min_distance_m"]
            );
            assert_eq!(arm["limit_violations"], 0, "{pair}");
            assert_eq!(arm["commands_rejected"], 0, "{pair}: {}", arm["first_rejection"]);
            assert_eq!(arm["executed_breaches"], 0, "{pair}: {}", arm["first_breach"]);
            assert!(arm["executed_min_distance_m"].as_f64().unwrap() >= margin - 1e-9, "{pair}");
            assert_eq!(arm["lost_glove_frames"], 0, "{pair}");
            assert_eq!(arm["lost_commands"], 0, "{pair}");
            // Every command of the run compared with the hand's calibrated target (the tracking error's size is
            // reported, not bounded: the single-arm goals are not met on two arms yet, see the README).
            assert!(t["n"].as_u64().unwrap() > 2000, "{pair}: {t}");
            assert!(t["hand_p50_mm"].as_f64().is_some_and(f64::is_finite), "{pair}: {t}");
        }
        assert!(s["plot"].as_str().is_some_and(|p| std::path::Path::new(p).is_file()));
        let svg = std::fs::read_to_string(out.join("demo.svg")).unwrap();
        assert!(svg.contains("distance between the arms"), "the plot shows the distance between the arms");
        let _ = std::fs::remove_dir_all(out);
    }
}

/// The emulator's two-handed scenarios.
const TWO_HANDED: [&str; 3] = ["handover", "both-reach", "cross"];
