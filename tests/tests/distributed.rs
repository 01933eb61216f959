//! The distributed run as real processes on loopback: the automaton service, the learner and
//! actors, each a separate binary talking zenoh over tcp/127.0.0.1 with free ports.
//!
//! - a few updates train end to end, synchronous and pipelined;
//! - `kill -9` of an actor: the learner goes on with the others;
//! - a restarted learner resumes from its checkpoint at the checkpoint's version;
//! - a stopped and restarted automaton service: actors wait for it and recover;
//! - malformed and wrong-version messages are rejected and counted, and nobody dies.

use std::sync::Mutex;
use std::time::Duration;

use e2e::{Cluster, metric_rows, put, wait_until};
use proto::wire::{self, Message, Weights};
use transport::Keys;
use transport::zenoh::Wait;

/// One cluster at a time: the machine has two cores.
static SERIAL: Mutex<()> = Mutex::new(());

const LONG: Duration = Duration::from_secs(120);

#[test]
fn trains_a_few_updates() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut c = Cluster::new("train", 6, 0);
    c.start_two_actor_run(&[]);
    let learner = c.learner.as_mut().expect("learner");
    let code = learner.wait(LONG);
    assert_eq!(code, Some(0), "learner did not finish:\n{}", c.logs());
    assert_eq!(metric_rows(&c.run).len(), 6, "{}", c.logs());
    assert!(c.run.join("final.safetensors").exists());
    let stats = c.stats();
    assert_eq!(stats["updates"], 6);
    // Two actors, one batch each per update.
    assert!(stats["accepted"].as_u64().unwrap_or(0) >= 12, "{stats}");
}

/// `learner serve --pipelined` with two `actor serve --pipelined`: every update takes one
/// batch per actor, of the previous version (the first two of the starting version), and
/// none is dropped as stale, since no checkpoint restarts the episodes mid-run.
#[test]
fn trains_pipelined() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut c = Cluster::new("pipelined", 6, 0);
    c.start_automaton();
    c.start_learner(&["--min-actors", "2", "--pipelined"]);
    c.start_actor_with(0, &["--pipelined"]);
    c.start_actor_with(1, &["--pipelined"]);
    let learner = c.learner.as_mut().expect("learner");
    let code = learner.wait(LONG);
    assert_eq!(code, Some(0), "learner did not finish:\n{}", c.logs());
    assert_eq!(metric_rows(&c.run).len(), 6, "{}", c.logs());
    let stats = c.stats();
    assert_eq!(stats["updates"], 6);
    assert_eq!(stats["accepted"], 12, "{stats}");
    assert_eq!(stats["stale"], 0, "{stats}");
}

#[test]
fn learner_goes_on_when_an_actor_is_killed() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut c = Cluster::new("kill", 14, 0);
    c.start_two_actor_run(&[]);
    assert!(
        wait_until(LONG, || metric_rows(&c.run).len() >= 3),
        "no progress:\n{}",
        c.logs()
    );
    c.actors[1].signal("-9");
    assert!(wait_until(Duration::from_secs(10), || !c.actors[1].alive()));
    let learner = c.learner.as_mut().expect("learner");
    let code = learner.wait(LONG);
    let log = learner.log();
    assert_eq!(
        code,
        Some(0),
        "learner stalled after the kill:\n{}",
        c.logs()
    );
    assert!(log.contains("actor lost"), "{log}");
    // The step budget is spent with one actor's batches from the kill on: more, smaller updates.
    let stats = c.stats();
    assert!(
        stats["steps"].as_u64().unwrap_or(0) >= 14 * 8 * 32,
        "{stats}"
    );
    assert!(metric_rows(&c.run).len() > 14);
    assert!(
        c.actors[0].alive(),
        "the surviving actor died:\n{}",
        c.logs()
    );
}

#[test]
fn restarted_learner_resumes_from_its_checkpoint() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut c = Cluster::new("resume", 40, 2);
    c.start_two_actor_run(&[]);
    assert!(
        wait_until(LONG, || metric_rows(&c.run).len() >= 5),
        "no progress:\n{}",
        c.logs()
    );
    // SIGTERM: the learner checkpoints and exits.
    let first = c.learner.as_mut().expect("learner");
    first.signal("-TERM");
    assert_eq!(
        first.wait(Duration::from_secs(60)),
        Some(0),
        "no clean stop:\n{}",
        c.logs()
    );
    let state: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(c.run.join("checkpoint/state.json")).expect("checkpoint"),
    )
    .expect("json");
    let (k, v) = (
        state["update"].as_u64().unwrap_or(0),
        state["version"].as_u64().unwrap_or(0),
    );
    assert!(k >= 5 && v == k, "checkpoint at update {k}, version {v}");
    c.learner = None;
    c.start_learner(&["--min-actors", "2", "--resume"]);
    let second = c.learner.as_mut().expect("learner");
    assert_eq!(
        second.wait(LONG),
        Some(0),
        "resumed learner did not finish:\n{}",
        c.logs()
    );
    assert!(
        second.log().contains("resuming from checkpoint"),
        "{}",
        second.log()
    );
    let rows = metric_rows(&c.run);
    let updates: Vec<u64> = rows.iter().map(|r| r[0].parse().unwrap_or(0)).collect();
    assert_eq!(
        updates,
        (1..=40).collect::<Vec<u64>>(),
        "updates not contiguous across the restart"
    );
    let stats = c.stats();
    assert_eq!(stats["version"], 40);
    assert!(
        c.actors.iter_mut().all(|a| a.alive()),
        "actors did not survive:\n{}",
        c.logs()
    );
}

#[test]
fn actors_recover_when_the_automaton_service_restarts() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut c = Cluster::new("automaton", 30, 0);
    // Evaluations after every update make actors query the automaton service each batch.
    c.start_two_actor_run(&["--eval-every", "1"]);
    assert!(
        wait_until(LONG, || metric_rows(&c.run).len() >= 3),
        "no progress:\n{}",
        c.logs()
    );
    let svc = c.automaton.as_mut().expect("service");
    svc.signal("-TERM");
    assert!(
        svc.wait(Duration::from_secs(20)).is_some(),
        "service did not stop"
    );
    std::thread::sleep(Duration::from_secs(2));
    c.start_automaton();
    let learner = c.learner.as_mut().expect("learner");
    assert_eq!(
        learner.wait(LONG),
        Some(0),
        "training did not recover:\n{}",
        c.logs()
    );
    let rows = metric_rows(&c.run);
    assert_eq!(rows.len(), 30);
    // Evaluations resumed after the restart (the last rows carry results).
    assert!(
        rows.iter().rev().take(5).any(|r| !r[16].is_empty()),
        "no evaluations after the restart"
    );
    // The best-evaluated weights are kept, with the best success of the run.
    let best_row = rows
        .iter()
        .filter_map(|r| r[16].parse::<f64>().ok())
        .fold(f64::MIN, f64::max);
    let best: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.run.join("best.json")).expect("best.json"))
            .expect("json");
    assert!(
        (best["eval_success"].as_f64().unwrap_or(-1.0) - best_row).abs() < 1e-3,
        "{best} vs {best_row}"
    );
    assert!(
        std::fs::metadata(c.run.join("best.safetensors"))
            .map(|m| m.len() > 0)
            .unwrap_or(false)
    );
    assert!(c.actors.iter_mut().all(|a| a.alive()), "{}", c.logs());
}

#[test]
fn malformed_and_wrong_version_messages_are_rejected_and_counted() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // A long budget: the learner is stopped once the messages have been sent.
    let mut c = Cluster::new("garbage", 100_000, 0);
    let session = c.start_exposed_run();
    let keys = Keys::new("plato");
    std::thread::sleep(Duration::from_secs(1));
    let bogus_weights = Message::Weights(Weights {
        version: 999,
        instance: 1,
        safetensors: vec![1, 2, 3],
        reseed: None,
        evaluate: false,
    });
    let trajectory = Message::Trajectory(Box::default());
    for _ in 0..3 {
        for (key, bytes) in [
            (keys.trajectories(7), b"garbage".to_vec()),
            (
                keys.trajectories(7),
                wire::encode_with_version(&trajectory, 99),
            ),
            (
                keys.trajectories(7),
                wire::encode(&Message::Error("not a batch".into())),
            ),
            (keys.weights(), b"\x00\x01\x02".to_vec()),
            (
                keys.weights(),
                wire::encode_with_version(&bogus_weights, 42),
            ),
        ] {
            put(&session, key, bytes);
        }
        // And garbage queries to the automaton service, which answers with errors.
        let replies = session
            .get(keys.ldba())
            .payload(b"\xff\xfe".to_vec())
            .wait()
            .expect("get");
        let got_error = replies.recv().map(|r| r.result().is_err()).unwrap_or(false);
        assert!(
            got_error,
            "the service did not answer garbage with an error"
        );
    }
    std::thread::sleep(Duration::from_secs(2));
    let before = metric_rows(&c.run).len();
    assert!(
        wait_until(LONG, || metric_rows(&c.run).len() > before + 2),
        "training stopped:\n{}",
        c.logs()
    );
    let learner = c.learner.as_mut().expect("learner");
    assert!(learner.alive(), "learner died:\n{}", c.logs());
    learner.signal("-TERM");
    assert_eq!(
        learner.wait(Duration::from_secs(60)),
        Some(0),
        "no clean stop:\n{}",
        c.logs()
    );
    let stats = c.stats();
    assert_eq!(stats["interrupted"], true);
    let wrong = stats["wrong_version"].as_u64().unwrap_or(0);
    let malformed = stats["malformed"].as_u64().unwrap_or(0);
    assert!(
        wrong >= 3 && malformed >= 6,
        "counted {wrong} wrong-version, {malformed} malformed: {stats}"
    );
    assert!(
        c.automaton.as_mut().is_some_and(|a| a.alive()),
        "{}",
        c.logs()
    );
    assert!(c.actors[0].alive(), "{}", c.logs());
    let actor_log = c.actors[0].log();
    assert!(
        actor_log.contains("protocol version 42"),
        "actor did not log the wrong version:\n{actor_log}"
    );
}
