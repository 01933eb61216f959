//! The `actor` binary: rollout JSON lines, rendering, benchmark, bad input.

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

fn actor(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_actor"))
        .args(args)
        .output()
        .expect("run actor")
}

fn lines(out: &std::process::Output) -> Vec<Value> {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone())
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON line"))
        .collect()
}

#[test]
fn rollout_prints_one_json_object_per_step() {
    for (env, obs_len, act) in [
        ("rgb_zone", 165, 2),
        ("xyz", 3, 3),
        ("xyxy", 4, 4),
        ("fallout", 882, 1),
    ] {
        let out = actor(&["rollout", "--env", env, "--seed", "3", "--episodes", "2"]);
        let ls = lines(&out);
        let mut expect_step = 0;
        let mut episode = 0;
        for (k, l) in ls.iter().enumerate() {
            for key in [
                "step", "state", "obs", "action", "props", "reward", "done", "episode", "task",
            ] {
                assert!(l.get(key).is_some(), "{env}: line {k} lacks {key}");
            }
            assert_eq!(l["episode"], episode);
            assert_eq!(l["step"], expect_step, "{env} line {k}");
            assert_eq!(l["obs"].as_array().unwrap().len(), obs_len);
            assert_eq!(l["state"]["env"], env);
            if expect_step == 0 {
                assert!(l["action"].is_null());
            } else if !l["epsilon"].as_bool().unwrap() {
                assert_eq!(l["action"].as_array().unwrap().len(), act);
            }
            assert!(l["props"].is_array());
            if l["done"].as_bool().unwrap() {
                episode += 1;
                expect_step = 0;
            } else {
                expect_step += 1;
            }
        }
        assert_eq!(episode, 2, "{env}: two episodes, each ending with done");
        // Deterministic given the seed.
        let again = actor(&["rollout", "--env", env, "--seed", "3", "--episodes", "2"]);
        assert_eq!(out.stdout, again.stdout);
        let other = actor(&["rollout", "--env", env, "--seed", "4", "--episodes", "2"]);
        assert_ne!(out.stdout, other.stdout);
    }
}

#[test]
fn rollout_with_tasks() {
    // A concrete formula: its propositions are the task's, reported when they hold.
    let ls = lines(&actor(&[
        "rollout",
        "--env",
        "xyz",
        "--seed",
        "1",
        "--task",
        "F pos(0.5,0.5,0.5)",
    ]));
    assert!(ls[0]["task"].as_str().unwrap().contains("pos(0.5,0.5,0.5)"));
    for l in &ls {
        let p = l["state"]["position"].as_array().unwrap();
        let d: f64 = p
            .iter()
            .map(|x| (x.as_f64().unwrap() - 0.5).powi(2))
            .sum::<f64>()
            .sqrt();
        let holds = l["props"]
            .as_array()
            .unwrap()
            .iter()
            .any(|s| s == "pos(0.5,0.5,0.5)");
        assert_eq!(holds, d <= 0.2, "{l}");
    }
    // A sequence, in the text form, on RGB: the zones take its colours.
    let ls = lines(&actor(&[
        "rollout",
        "--env",
        "rgb_zone",
        "--seed",
        "2",
        "--task",
        "seq: at(1,0,0) avoid at(0,0,1); at(0,1,0)",
    ]));
    let zones = ls[0]["state"]["zones"].as_array().unwrap();
    for c in [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]] {
        let n = zones
            .iter()
            .filter(|z| {
                z["colour"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .eq(c)
            })
            .count();
        assert_eq!(n, 2);
    }
    // A template with placeholders, on Fallout.
    let ls = lines(&actor(&[
        "rollout", "--env", "fallout", "--seed", "5", "--task", "phi22",
    ]));
    assert!(ls[0]["task"].as_str().unwrap().contains("loc("));
    // Bad input fails cleanly.
    let bad = actor(&["rollout", "--env", "xyz", "--task", "F ("]);
    assert!(!bad.status.success());
    let bad = actor(&["rollout", "--env", "xyz", "--task", "F at0"]);
    assert!(!bad.status.success());
    let bad = actor(&["rollout", "--env", "nowhere"]);
    assert!(!bad.status.success());
}

#[test]
fn render_writes_png() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    for env in ["rgb_zone", "xyz", "xyxy", "fallout"] {
        let path = dir.join(format!("render-{env}.png"));
        let _ = std::fs::remove_file(&path);
        let out = actor(&[
            "render",
            "--env",
            env,
            "--seed",
            "3",
            "--out",
            path.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        assert!(bytes.len() > 5_000);
    }
}

#[test]
fn bench_prints_rates() {
    let out = actor(&["bench", "--env", "xyz", "--seconds", "0.05", "--vec", "4"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 2);
    assert!(
        text.lines()
            .all(|l| l.starts_with("xyz") && l.contains("M steps/s"))
    );
}
