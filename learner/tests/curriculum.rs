//! A training configuration's `[curriculum]` table replaces the paper's curriculum: the
//! embedded run's actors follow it (their stage moves where the paper's cannot), the run's
//! `config.toml` keeps it, and a table that does not fit the environment stops the run before
//! it starts.

mod common;

use common::{Scratch, serial, small_xyz, xyz_run};
use learner::TrainConfig;
use learner::embedded::train;

/// Two one-step-reach stages; the first advances once one episode has ended, whatever its
/// outcome (window 1, κ 0).
const QUICK: &str = r#"
[curriculum]
window = 1

[[curriculum.stages]]
kappa = 0.0
tasks = [{ type = "reach_avoid", p = 1.0, n = 1, reach = 1, avoid = 0 }]

[[curriculum.stages]]
tasks = [{ type = "reach_avoid", p = 1.0, n = 2, reach = 1, avoid = 0 }]
"#;

fn with_table(table: &str) -> TrainConfig {
    let mut text = toml::to_string(&small_xyz(4, 32, 4)).unwrap();
    text.push_str(table);
    TrainConfig::from_toml(&text).expect("the table parses")
}

fn tiny(config: TrainConfig) -> TrainConfig {
    let mut c = config;
    c.ppo.minibatch_size = 64;
    c.ppo.epochs = 1;
    c.ppo.max_episode_length = 20;
    c
}

#[test]
fn the_actors_follow_the_configured_curriculum() {
    let _serial = serial();
    let out = Scratch::new("curriculum-table");
    let summary =
        train(&xyz_run(out.path(), 1, tiny(with_table(QUICK)), false)).expect("training runs");
    let last = summary.history.last().expect("a row per update");
    assert_eq!(
        last.stage, 2,
        "the table's first stage passes on one episode"
    );
    // The run's configuration keeps the table, so a resume follows it too.
    let kept =
        TrainConfig::from_toml(&std::fs::read_to_string(out.join("config.toml")).unwrap()).unwrap();
    assert_eq!(kept.curriculum, with_table(QUICK).curriculum);

    // The paper's first stage needs a full window of 128 episodes at 90%: not in 4 updates.
    let out = Scratch::new("curriculum-paper");
    let summary = train(&xyz_run(out.path(), 1, tiny(small_xyz(4, 32, 4)), false)).unwrap();
    assert_eq!(summary.history.last().unwrap().stage, 1);
}

#[test]
fn a_table_that_does_not_fit_the_environment_stops_the_run() {
    let _serial = serial();
    let stay = r#"
[curriculum]
[[curriculum.stages]]
tasks = [{ type = "reach_stay", p = 1.0, stay = 5, avoid = 0 }]
"#;
    // Reach-stay tasks exist on RGBZoneEnv only, so the file parses but XYZEnv refuses it.
    let out = Scratch::new("curriculum-misfit");
    let Err(err) = train(&xyz_run(out.path(), 1, tiny(with_table(stay)), false)) else {
        panic!("XYZEnv trained on a reach-stay curriculum");
    };
    let msg = err.to_string();
    assert!(
        msg.contains("[curriculum]") && msg.contains("reach_stay") && msg.contains("stage 1"),
        "{msg}"
    );
    assert!(!out.join("metrics.csv").exists(), "nothing trained");

    // Shapes no environment samples, or no stages at all, are refused when the file is read.
    let mut text = toml::to_string(&small_xyz(4, 32, 4)).unwrap();
    text.push_str("[curriculum]\nstages = []\n");
    let err = TrainConfig::from_toml(&text).unwrap_err();
    assert!(
        err.contains("[curriculum]") && err.contains("no stages"),
        "{err}"
    );
    let mut text = toml::to_string(&small_xyz(4, 32, 4)).unwrap();
    text.push_str("[curriculum]\nwindow = 1\nkapa = 3\n[[curriculum.stages]]\ntasks = []\n");
    let err = TrainConfig::from_toml(&text).unwrap_err();
    assert!(err.contains("kapa"), "{err}");
}
