//! The number-of-propositions ablation's training sets (`learner train --rgb-grid N`): the run
//! files name the grid, the token baselines' vocabulary is that grid, a resume on another grid
//! is refused, and the CLI refuses grids it cannot train on.

mod common;

use actor::{EnvKind, PropSetKind};
use common::Scratch;
use learner::TrainConfig;
use learner::embedded::{TrainOptions, train};
use policy::{Method, NetConfig};
use proto::Proposition;

fn tiny_rgb() -> TrainConfig {
    let mut c = TrainConfig::paper("rgb_zone");
    c.paper_networks = false;
    c.checkpoint_every = 1;
    c.ppo.num_envs = 4;
    c.ppo.num_steps = 16;
    c.ppo.minibatch_size = 32;
    c.ppo.epochs = 1;
    c.ppo.total_steps = 64;
    c.ppo.max_episode_length = 40;
    c
}

fn options(out: &std::path::Path, grid: Option<usize>, resume: bool) -> TrainOptions {
    TrainOptions {
        env: EnvKind::RgbZone,
        method: Method::Ltlgnn,
        seed: 3,
        out: out.to_path_buf(),
        config: tiny_rgb(),
        resume,
        init_weights: None,
        props: PropSetKind::Train,
        progress: false,
        eval_every: 0,
        eval_episodes: 0,
        eval_unseen: false,
        eval_rules: Default::default(),
        rgb_grid: grid,
    }
}

#[test]
fn a_grid_run_names_its_grid_and_tokens_it() {
    let _serial = common::serial();
    let scratch = Scratch::new("rgb-grid");
    let run = scratch.join("run");
    train(&options(&run, Some(3), false)).expect("a tiny grid run trains");
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["rgb_grid"], 3);
    let net: NetConfig =
        serde_json::from_str(&std::fs::read_to_string(run.join("net.json")).unwrap()).unwrap();
    let grid: Vec<Proposition> = actor::propsets::rgb_grid(3)
        .into_iter()
        .map(|c| Proposition::instance("at", c.to_vec()))
        .collect();
    assert_eq!(
        net.vocab, grid,
        "LTL-GNN's tokens are the 27 training colours"
    );

    // Resuming it as a run on the paper's colours, or on another grid, is refused.
    for other in [None, Some(4)] {
        let mut o = options(&run, other, true);
        o.config.ppo.total_steps = 128;
        let err = train(&o).expect_err("another training set").to_string();
        assert!(err.contains("--rgb-grid 3"), "{err}");
    }
    let mut o = options(&run, Some(3), true);
    o.config.ppo.total_steps = 128;
    train(&o).expect("the same grid resumes");

    // The unseen evaluation reads the grid from run.json.
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_learner"))
        .args([
            "eval",
            "--specs",
            "reach_avoid",
            "--episodes",
            "2",
            "--unseen",
            "--run",
        ])
        .arg(&run)
        .env("RAYON_NUM_THREADS", "1")
        .status()
        .expect("learner eval runs");
    assert!(status.success());
    assert!(run.join("eval-reach_avoid-unseen.json").exists());
}

#[test]
fn the_cli_refuses_grids_it_cannot_train_on() {
    let scratch = Scratch::new("rgb-grid-cli");
    for (args, says) in [
        (
            vec!["--env", "xyz", "--rgb-grid", "3"],
            "--rgb-grid is for rgb_zone",
        ),
        (vec!["--env", "rgb_zone", "--rgb-grid", "1"], "2–21"),
        (vec!["--env", "rgb_zone", "--rgb-grid", "40"], "2–21"),
        (
            vec!["--env", "rgb_zone", "--rgb-grid", "3", "--continuous"],
            "different training sets",
        ),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_learner"))
            .arg("train")
            .args(&args)
            .arg("--out")
            .arg(scratch.join("x"))
            .output()
            .expect("learner runs");
        assert!(!out.status.success(), "{args:?} was accepted");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
}
