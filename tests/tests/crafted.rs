//! Crafted messages against a training run (issue 10, section 2), as real processes on
//! loopback. A session of the test's own captures a real batch from the actor, mutates it,
//! stamps it with the current weights version and publishes it where the learner listens; it
//! publishes forged weights where the actor listens. Each message must be refused, logged and
//! counted per sender; no process may die; nothing non-finite may reach an update.
//!
//! - XYZEnv: header products that wrap, NaN/inf actions, NaN next values, huge rewards,
//!   `actor_id = u32::MAX` (on its own key and on another's), an unknown actor, forged episode
//!   statistics; weights of garbage safetensors, of a network for another environment, with
//!   NaN values, and from an unconfirmed learner instance. Then `kill -9` of the learner and
//!   `--resume`: the counts survive and the metrics hold no update twice.
//! - FalloutWorld: discrete action indices out of range.

use std::sync::Mutex;
use std::time::Duration;

use e2e::{
    Cluster, capture_batch, latest_weights, metric_rows, non_finite_metrics, put, wait_until,
};
use policy::{Method, weights};
use proto::wire::{self, Message, Weights};
use proto::{EpisodeStats, TrajectoryBatch};
use transport::Keys;

/// One cluster at a time: the machine has two cores.
static SERIAL: Mutex<()> = Mutex::new(());

const LONG: Duration = Duration::from_secs(120);

/// A run with a long budget and checkpoints every 5 updates ([`Cluster::start_exposed_run`]),
/// and the test's session.
fn start(name: &str, env: &'static str) -> (Cluster, transport::zenoh::Session) {
    let mut c = Cluster::for_env(name, 100_000, 5, env);
    let session = c.start_exposed_run();
    (c, session)
}

/// Publishes `batch` on actor `key`'s trajectory key, stamped with the current version.
fn send(session: &transport::zenoh::Session, keys: &Keys, key: u32, mut batch: TrajectoryBatch) {
    let w = latest_weights(session, keys).expect("the learner's weights");
    batch.policy_version = w.version;
    put(
        session,
        keys.trajectories(key),
        wire::encode(&Message::Trajectory(Box::new(batch))),
    );
}

fn stats(c: &Cluster) -> serde_json::Value {
    c.stats()
}

fn count(stats: &serde_json::Value, sender: &str, reason: &str) -> u64 {
    stats["rejections"][sender][reason].as_u64().unwrap_or(0)
}

/// Stops the learner with SIGTERM and checks it checkpointed finite weights.
fn stop_cleanly(c: &mut Cluster) {
    let learner = c.learner.as_mut().expect("learner");
    assert!(learner.alive(), "learner died:\n{}", c.logs());
    learner.signal("-TERM");
    assert_eq!(
        learner.wait(Duration::from_secs(60)),
        Some(0),
        "no clean stop:\n{}",
        c.logs()
    );
    let w = std::fs::read(c.run.join("checkpoint/weights.safetensors")).expect("checkpoint");
    weights::check_finite(&w).expect("checkpointed weights are finite");
}

#[test]
fn crafted_messages_are_refused_counted_and_survived() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (mut c, session) = start("crafted", "xyz");
    let keys = Keys::new("plato");
    let real = capture_batch(&session, &keys, 0, LONG).expect("a batch from actor 0");
    assert!(real.validate().is_ok());

    // To the learner: (key, batch, what its log line must say).
    let mut wrapped = TrajectoryBatch {
        num_envs: 2,
        num_steps: 1 << 63,
        ..TrajectoryBatch::default()
    };
    wrapped.actor_id = 0;
    let edit = |f: &dyn Fn(&mut TrajectoryBatch)| {
        let mut b = real.clone();
        f(&mut b);
        b
    };
    let episode = |ret: f32, length: u32| {
        edit(&|b| {
            b.episodes.insert(
                0,
                EpisodeStats {
                    ret,
                    length,
                    success: true,
                    stage: 0,
                },
            )
        })
    };
    let crafted: Vec<(u32, TrajectoryBatch, &str)> = vec![
        (0, wrapped, "overflows"),
        (0, edit(&|b| b.actions[0] = f32::NAN), "actions[0] = NaN"),
        (
            0,
            edit(&|b| b.actions[1] = f32::INFINITY),
            "actions[1] = inf",
        ),
        (
            0,
            edit(&|b| b.next_values[0] = f32::NAN),
            "next_values[0] = NaN",
        ),
        (0, edit(&|b| b.rewards[2] = 3e38), "rewards[2] = 3e38"),
        (0, episode(f32::NAN, 10), "episodes[0].ret = NaN"),
        (0, episode(1.0, u32::MAX), "has length 4294967295"),
        (
            u32::MAX,
            edit(&|b| b.actor_id = u32::MAX),
            "actor 4294967295 has no liveliness",
        ),
        (
            0,
            edit(&|b| b.actor_id = u32::MAX),
            "the batch actor 4294967295",
        ),
        (5, edit(&|b| b.actor_id = 5), "actor 5 has no liveliness"),
    ];
    for (key, batch, _) in &crafted {
        send(&session, &keys, *key, batch.clone());
    }

    // To the actor: forged weights, far ahead of the real version so that it considers them.
    let w = latest_weights(&session, &keys).expect("the learner's weights");
    let ahead = w.version + 1000;
    let forged = |instance: u64, safetensors: Vec<u8>| Weights {
        version: ahead,
        instance,
        safetensors,
        reseed: None,
        evaluate: false,
    };
    let device = policy::cpu_device();
    let build = |env: actor::EnvKind| {
        let net = learner::setup::net_config(env, Method::Plato, false);
        weights::to_bytes(&weights::build(&net, &device, 0), &net, ahead).expect("weights")
    };
    let mut nan = build(actor::EnvKind::Xyz);
    // The data region ends the file, and every parameter is f32.
    let end = nan.len();
    nan[end - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
    let stranger = w.instance ^ 0x5eed;
    let weights_msgs = [
        forged(w.instance, b"not safetensors".to_vec()),
        forged(w.instance, build(actor::EnvKind::Fallout)),
        forged(w.instance, nan),
        Weights {
            version: w.version,
            ..forged(stranger, w.safetensors.clone())
        },
    ];
    for m in &weights_msgs {
        put(
            &session,
            keys.weights(),
            wire::encode(&Message::Weights(m.clone())),
        );
    }

    // Training goes on, and the actor reports what it refused.
    let before = metric_rows(&c.run).len();
    let learner_sender = format!("learner {:016x}", w.instance);
    let stranger_sender = format!("learner {stranger:016x}");
    assert!(
        wait_until(LONG, || {
            let s = stats(&c);
            metric_rows(&c.run).len() >= before + 3
                && s["actors"]["0"][&learner_sender]["invalid"].as_u64() == Some(3)
                && s["actors"]["0"][&stranger_sender]["unconfirmed"].as_u64() == Some(1)
        }),
        "training stopped or the actor's refusals were not reported: {}\n{}",
        stats(&c),
        c.logs()
    );
    let s = stats(&c);
    assert_eq!(count(&s, "0", "invalid"), 7, "{s}");
    assert_eq!(count(&s, "0", "key_mismatch"), 1, "{s}");
    assert_eq!(count(&s, "4294967295", "unknown_actor"), 1, "{s}");
    assert_eq!(count(&s, "5", "unknown_actor"), 1, "{s}");
    assert_eq!(s["rejected"], 10, "{s}");
    assert_eq!(
        s["skipped_minibatches"], 0,
        "a non-finite loss reached an update: {s}"
    );
    let learner_log = c.learner.as_ref().expect("learner").log();
    for (key, _, says) in &crafted {
        assert!(
            learner_log.contains(says),
            "no log line for the batch on key {key} ({says}):\n{learner_log}"
        );
    }
    let actor_log = c.actors[0].log();
    for says in [
        "not valid safetensors",
        "network for observations",
        "non-finite values",
        "does not confirm",
    ] {
        assert!(
            actor_log.contains(says),
            "actor did not log {says}:\n{actor_log}"
        );
    }
    assert_eq!(non_finite_metrics(&c.run), vec![], "non-finite metrics");

    // kill -9 and --resume: the counts go on, no update is logged twice, one event file. The
    // learner is frozen until it has logged updates past its checkpoint, which the resumed
    // run does again.
    let checkpointed = || {
        std::fs::read_to_string(c.run.join("checkpoint/state.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["update"].as_u64())
            .unwrap_or(0)
    };
    let learner = c.learner.as_ref().expect("learner");
    let mut past = false;
    for _ in 0..50 {
        learner.signal("-STOP");
        if metric_rows(&c.run).len() as u64 > checkpointed() {
            past = true;
            break;
        }
        learner.signal("-CONT");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(past, "never caught the learner past a checkpoint");
    let learner = c.learner.as_mut().expect("learner");
    learner.signal("-9");
    assert!(learner.wait(Duration::from_secs(10)).is_some());
    c.start_learner(&["--min-actors", "1", "--resume"]);
    let resumed_from = metric_rows(&c.run).len();
    assert!(
        wait_until(LONG, || c.stats()["updates"].as_u64().unwrap_or(0)
            >= resumed_from as u64 + 2),
        "the resumed learner made no progress:\n{}",
        c.logs()
    );
    stop_cleanly(&mut c);
    let updates: Vec<u64> = metric_rows(&c.run)
        .iter()
        .map(|r| r[0].parse().unwrap_or(0))
        .collect();
    let n = updates.len() as u64;
    assert_eq!(
        updates,
        (1..=n).collect::<Vec<u64>>(),
        "updates repeated or missing"
    );
    let events = std::fs::read_dir(&c.run)
        .expect("run dir")
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.file_name().to_string_lossy().starts_with("events.out"))
        })
        .count();
    assert_eq!(events, 1, "a second TensorBoard event file");
    let after = stats(&c);
    assert_eq!(
        after["rejections"], s["rejections"],
        "refusals lost on resume"
    );
    assert_eq!(after["updates"].as_u64(), Some(n), "{after}");
    assert_eq!(non_finite_metrics(&c.run), vec![], "non-finite metrics");
    assert!(c.actors[0].alive(), "the actor died:\n{}", c.logs());
    assert!(
        c.automaton.as_mut().is_some_and(|a| a.alive()),
        "{}",
        c.logs()
    );
}

#[test]
fn fallout_action_indices_out_of_range_are_refused() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let (mut c, session) = start("crafted-fallout", "fallout");
    let keys = Keys::new("plato");
    let real = capture_batch(&session, &keys, 0, LONG).expect("a batch from actor 0");
    // FalloutWorld has 5 moves (index 5 is ε, only with took_eps).
    let i = real
        .took_eps
        .iter()
        .position(|&e| !e)
        .expect("an environment action");
    for a in [1e9f32, -1.0, 2.5, 5.0] {
        let mut b = real.clone();
        b.actions[i] = a;
        send(&session, &keys, 0, b);
    }
    let before = metric_rows(&c.run).len();
    assert!(
        wait_until(LONG, || metric_rows(&c.run).len() >= before + 2
            && count(&stats(&c), "0", "invalid") == 4),
        "training stopped or the batches were not refused: {}\n{}",
        stats(&c),
        c.logs()
    );
    let log = c.learner.as_ref().expect("learner").log();
    for says in [
        format!("actions[{i}] = 1e9 exceeds the magnitude bound"),
        format!("actions[{i}] = -1 is not an action index in 0..5"),
        format!("actions[{i}] = 2.5 is not an action index in 0..5"),
        format!("actions[{i}] = 5 is not an action index in 0..5"),
    ] {
        assert!(log.contains(&says), "no log line {says}:\n{log}");
    }
    assert_eq!(stats(&c)["skipped_minibatches"], 0);
    stop_cleanly(&mut c);
    assert!(c.actors[0].alive(), "the actor died:\n{}", c.logs());
}
