//! A resumed run continues exactly: a run of 2 updates, extended with `--resume` to 4, gives
//! the same metrics for updates 3 and 4 and the same final weights as a run of 4 updates in
//! one go (checkpoints every 2 updates, so both pass a checkpoint boundary at update 2); for a
//! synchronous run and for a pipelined one with two actors. And a seed fixes a whole run: two
//! fresh runs with two actors write the same metrics and the same final weights file, byte for
//! byte. A warm start (`init_weights`) begins from the weights it names, and refuses weights of
//! another network.

mod common;

use common::{Scratch, serial, small_xyz, xyz_run};
use learner::embedded::train;

fn tensors(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    let st = safetensors::SafeTensors::deserialize(bytes).unwrap();
    let mut v: Vec<(String, Vec<u8>)> = st
        .tensors()
        .into_iter()
        .map(|(n, t)| (n, t.data().to_vec()))
        .collect();
    v.sort();
    v
}

type Rows = Vec<(u64, usize, String)>;

fn rows(r: &learner::embedded::TrainSummary, after: u64) -> Rows {
    r.history
        .iter()
        .filter(|x| x.update > after)
        .map(|x| {
            (
                x.step,
                x.episodes,
                format!(
                    "{:.6} {:.6} {:.6}",
                    x.success_rate, x.policy_loss, x.value_loss
                ),
            )
        })
        .collect()
}

/// Trains 4 updates in one go and 2 + 2 with a resume, checkpointing every 2; asserts that
/// updates 3 and 4 and the final weights agree, and returns the uninterrupted run.
fn resume_matches(name: &str, pipeline: bool, actors: usize) -> learner::embedded::TrainSummary {
    let base = Scratch::new(name);
    let (a, b) = (base.join("a"), base.join("b"));
    let opts = |out: &std::path::Path, resume: bool, updates: u64| {
        let mut config = small_xyz(8, 32, updates);
        config.checkpoint_every = 2;
        config.ppo.minibatch_size = 64;
        config.ppo.epochs = 2;
        config.pipeline = pipeline;
        config.num_actors = actors;
        xyz_run(out, 7, config, resume)
    };
    let full = train(&opts(&a, false, 4)).unwrap();
    assert_eq!(full.updates, 4);
    let short = train(&opts(&b, false, 2)).unwrap();
    assert_eq!(short.updates, 2);
    let resumed = train(&opts(&b, true, 4)).unwrap();
    assert_eq!(resumed.updates, 4);
    assert_eq!(rows(&full, 2), rows(&resumed, 2));
    let wa = std::fs::read(a.join("final.safetensors")).unwrap();
    let wb = std::fs::read(b.join("final.safetensors")).unwrap();
    assert_eq!(tensors(&wa), tensors(&wb));
    full
}

#[test]
fn resumed_run_matches_the_uninterrupted_one() {
    let _one_at_a_time = serial();
    let full = resume_matches("resume", false, 1);
    assert_eq!(full.stale, 0, "a synchronous actor never collects ahead");
}

/// Pipelined, the actors collect one batch ahead: each actor's batch in flight when the
/// checkpoint at update 2 restarts the episodes is dropped as stale (one per actor), and the
/// second update trains on the first version's weights again, so from update 2 on the run
/// differs from the synchronous one while its first update is the same.
#[test]
fn pipelined_resume_matches_the_uninterrupted_one() {
    let _one_at_a_time = serial();
    let pipelined = resume_matches("resume-pipelined", true, 2);
    assert_eq!(
        pipelined.stale, 2,
        "one batch in flight per actor at the checkpoint"
    );
    let base = Scratch::new("resume-pipelined-sync");
    let mut config = small_xyz(8, 32, 2);
    config.ppo.minibatch_size = 64;
    config.ppo.epochs = 2;
    config.num_actors = 2;
    let sync = train(&xyz_run(&base.join("s"), 7, config, false)).unwrap();
    assert_eq!(rows(&sync, 0)[..1], rows(&pipelined, 0)[..1]);
    assert_ne!(rows(&sync, 0)[1], rows(&pipelined, 0)[1]);
}

#[test]
fn a_seed_fixes_the_whole_run() {
    let _one_at_a_time = serial();
    let base = Scratch::new("same-seed");
    let run = |name: &str| {
        let mut config = small_xyz(8, 32, 3);
        config.ppo.minibatch_size = 64;
        config.ppo.epochs = 2;
        config.num_actors = 2;
        let out = base.join(name);
        let summary = train(&xyz_run(&out, 11, config, false)).unwrap();
        let weights = std::fs::read(out.join("final.safetensors")).unwrap();
        (rows(&summary, 0), weights)
    };
    let (first, second) = (run("a"), run("b"));
    assert_eq!(first.0.len(), 3);
    assert_eq!(first.0, second.0, "same seed, same metrics");
    assert!(first.1 == second.1, "same seed, same final weights file");
}

#[test]
fn a_warm_start_begins_from_the_given_weights() {
    let _one_at_a_time = serial();
    let base = Scratch::new("warm-start");
    let config = |updates: u64| {
        let mut c = small_xyz(8, 32, updates);
        c.ppo.minibatch_size = 64;
        c.ppo.epochs = 2;
        c
    };
    let source = base.join("source");
    train(&xyz_run(&source, 5, config(2), false)).unwrap();
    let weights = source.join("final.safetensors");
    let trained = std::fs::read(&weights).unwrap();

    // No updates: the run's weights are the source's, tensor for tensor.
    let still = base.join("still");
    let mut opts = xyz_run(&still, 9, config(0), false);
    opts.init_weights = Some(weights.clone());
    assert_eq!(train(&opts).unwrap().updates, 0);
    let kept = std::fs::read(still.join("final.safetensors")).unwrap();
    assert_eq!(tensors(&kept), tensors(&trained));
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(still.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["init_weights"], weights.display().to_string());

    // One update from the source's weights collects with them: its rollout differs from a
    // fresh start's with the same seed, and resuming it keeps the record of where it began.
    let warm = base.join("warm");
    let mut opts = xyz_run(&warm, 9, config(1), false);
    opts.init_weights = Some(weights.clone());
    let warm_rows = rows(&train(&opts).unwrap(), 0);
    let cold_rows = rows(
        &train(&xyz_run(&base.join("cold"), 9, config(1), false)).unwrap(),
        0,
    );
    assert_eq!((warm_rows.len(), cold_rows.len()), (1, 1));
    assert_ne!(warm_rows, cold_rows);
    train(&xyz_run(&warm, 9, config(2), true)).unwrap();
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(warm.join("run.json")).unwrap()).unwrap();
    assert_eq!(run["init_weights"], weights.display().to_string());

    // Weights of another network are refused with the file named, before any training.
    let mut wide = config(1);
    wide.sizes.insert(
        "actor_critic".into(),
        toml::Value::try_from([48, 48]).unwrap(),
    );
    let mut opts = xyz_run(&base.join("wide"), 9, wide, false);
    opts.init_weights = Some(weights.clone());
    let err = train(&opts).unwrap_err().to_string();
    assert!(
        err.contains("initial weights") && err.contains("final.safetensors"),
        "{err}"
    );
    assert!(!base.join("wide").join("final.safetensors").exists());
}
