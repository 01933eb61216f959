//! A training configuration's `[curriculum]` table replaces the paper's curriculum: the
//! embedded run's actors follow it (their stage moves where the paper's cannot), the run's
//! `config.toml` keeps it, and a table that does not fit the environment stops the run before
//! it starts.

mod common;

use common::{Scratch, serial, small_xyz, xyz_run};
use learner::TrainConfig;
use learner::embedded::{TrainOptions, TrainSummary, train};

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

/// Nine stages, more than XYZEnv's seven in the paper; each of the first eight passes on one
/// episode, whatever its outcome.
fn long_table() -> String {
    let mut t = String::from("[curriculum]\nwindow = 1\n");
    for stage in 1..=9 {
        t.push_str("[[curriculum.stages]]\n");
        if stage < 9 {
            t.push_str("kappa = 0.0\n");
        }
        t.push_str("tasks = [{ type = \"reach_avoid\", p = 1.0, n = 1, reach = 1, avoid = 0 }]\n");
    }
    t
}

/// Trains on a thread: a run still going after `secs` fails the test rather than hanging it
/// (a synchronous learner whose batches are all refused waits for ever).
fn train_within(opts: TrainOptions, secs: u64) -> TrainSummary {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(train(&opts));
    });
    match rx.recv_timeout(std::time::Duration::from_secs(secs)) {
        Ok(result) => result.expect("training runs"),
        Err(_) => panic!("the run did not finish in {secs} s: are its batches refused?"),
    }
}

/// The learner checks the actors' batches and checkpointed curriculum states against the
/// table, not the paper's curriculum: stages past the paper's count are accepted while
/// training and kept across a resume.
#[test]
fn stages_past_the_papers_count_are_accepted_and_resumed() {
    let _serial = serial();
    let out = Scratch::new("curriculum-long");
    let config = |updates: u64| {
        let mut c = tiny(with_table(&long_table()));
        c.ppo.total_steps = updates * 4 * 32;
        c.checkpoint_every = 2;
        c
    };
    let first = train_within(xyz_run(out.path(), 3, config(6), false), 300);
    assert_eq!(first.rejected, 0, "no batch refused");
    assert_eq!(first.history.last().map(|r| r.stage), Some(9));
    let resumed = train_within(xyz_run(out.path(), 3, config(8), true), 300);
    assert_eq!(resumed.rejected, 0, "no batch refused after the resume");
    let rows = learner::metrics::Row::read_csv(&out.join("metrics.csv")).unwrap();
    let after: Vec<(u64, usize)> = rows.iter().skip(6).map(|r| (r.update, r.stage)).collect();
    assert_eq!(
        after,
        vec![(7, 9), (8, 9)],
        "the actors resumed at the last stage"
    );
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
