//! The zenoh paths of a distributed run, over tcp on loopback between separate sessions.
//!
//! `cargo bench -p learner --bench wire` prints:
//! - trajectory throughput learner-side: one actor session publishes paper-size XYZEnv batches
//!   (32 environments × 256 steps) with `CongestionControl::Block`; the learner session
//!   receives, decodes and validates them. MB/s and batches/s over the whole stream;
//! - weight broadcast latency: the learner session encodes paper-size PlatoLTL weights and
//!   publishes them; two actor sessions receive, decode and load them into their networks.
//!   p50/p99 of the time until both have loaded, and until the first has the bytes.
//!
//! Separate sessions in one process still go through tcp and zenoh's full stack; only process
//! scheduling differs from a multi-process run.

use std::sync::mpsc;
use std::time::{Duration, Instant};

use policy::{Method, NetConfig, weights};
use proto::wire::{self, Message, Weights};
use proto::{BoolFormula, Context, Proposition, ReachAvoid, Sequence, TrajectoryBatch};
use transport::zenoh::Wait;
use transport::{ConnectArgs, Keys, Reliable};

fn free_endpoint() -> String {
    let port = transport::loopback_port().expect("a free loopback port");
    format!("tcp/127.0.0.1:{port}")
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// The paper-size PlatoLTL network for XYZEnv, as training builds it.
fn xyz_config() -> NetConfig {
    learner::setup::net_config(actor::EnvKind::Xyz, Method::Plato, true)
}

fn sequence(i: usize) -> Sequence {
    let p = |j: usize| {
        let x = ((i * 7 + j * 13) % 17) as f64 / 8.5 - 1.0;
        Proposition::instance("pos", vec![x, -x * 0.5, 0.3])
    };
    Sequence::new(
        (0..1 + i % 3)
            .map(|j| ReachAvoid {
                reach: BoolFormula::Prop(p(j)),
                avoid: BoolFormula::Prop(p(j + 5)),
            })
            .collect(),
    )
}

/// One actor's share of a paper XYZ update: 32 environments × 256 steps, ~64 tasks.
fn xyz_batch(actor: u32) -> TrajectoryBatch {
    let (envs, steps) = (32usize, 256usize);
    let n = envs * steps;
    let contexts: Vec<Context> = (0..64)
        .map(|i| {
            let sequence = sequence(i);
            let props = sequence.propositions();
            Context { sequence, props }
        })
        .collect();
    TrajectoryBatch {
        actor_id: actor,
        num_envs: envs,
        num_steps: steps,
        obs_len: 3,
        action_width: 3,
        obs: (0..n * 3).map(|i| (i % 200) as f32 / 100.0 - 1.0).collect(),
        actions: (0..n * 3).map(|i| (i % 97) as f32 / 48.5 - 1.0).collect(),
        took_eps: vec![false; n],
        eps_allowed: vec![false; n],
        log_probs: vec![-2.0; n],
        values: vec![0.1; n],
        rewards: (0..n)
            .map(|i| if i % 300 == 0 { 1.0 } else { 0.0 })
            .collect(),
        dones: (0..n).map(|i| i % 300 == 0).collect(),
        truncated: vec![false; n],
        final_values: vec![0.0; n],
        context_of: (0..n).map(|i| (i / 128 % 64) as u32).collect(),
        contexts,
        next_values: vec![0.0; envs],
        ..TrajectoryBatch::default()
    }
}

fn session(connect: &[String], listen: &[String]) -> transport::zenoh::Session {
    transport::open(&ConnectArgs {
        connect: connect.to_vec(),
        listen: listen.to_vec(),
        ..ConnectArgs::default()
    })
    .expect("zenoh session")
}

fn trajectories(keys: &Keys) {
    let listen = free_endpoint();
    let learner = session(&[], std::slice::from_ref(&listen));
    let actor = session(&[listen], &[]);
    let (tx, rx) = mpsc::channel::<usize>();
    let _sub = learner
        .declare_subscriber(keys.all_trajectories())
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            if let Ok(Message::Trajectory(b)) = wire::decode(&bytes)
                && b.validate().is_ok()
            {
                let _ = tx.send(bytes.len());
            }
        })
        .wait()
        .expect("subscriber");
    let publisher = Reliable::declare(&actor, keys.trajectories(0)).expect("publisher");
    std::thread::sleep(Duration::from_millis(500));
    let batch = xyz_batch(0);
    let bytes = wire::encode(&Message::Trajectory(Box::new(batch)));
    // Warm-up, then the measured stream.
    for _ in 0..5 {
        publisher.put(bytes.clone()).expect("put");
    }
    for _ in 0..5 {
        rx.recv_timeout(Duration::from_secs(30))
            .expect("warm-up batch");
    }
    let count = 200;
    let t = Instant::now();
    for _ in 0..count {
        publisher.put(bytes.clone()).expect("put");
    }
    let mut total = 0usize;
    for _ in 0..count {
        total += rx.recv_timeout(Duration::from_secs(60)).expect("a batch");
    }
    let secs = t.elapsed().as_secs_f64();
    println!(
        "trajectories (XYZ, 32 envs x 256 steps = {:.2} MB/batch): {:.1} batches/s, {:.0} MB/s, {:.0} k steps/s learner-side (received, decoded, validated)",
        bytes.len() as f64 / 1e6,
        count as f64 / secs,
        total as f64 / secs / 1e6,
        count as f64 * 8192.0 / secs / 1e3
    );
}

fn weights_broadcast(keys: &Keys) {
    let config = xyz_config();
    let device = policy::cpu_device();
    let model = weights::build(&config, &device, 0);
    let listen = free_endpoint();
    let learner = session(&[], std::slice::from_ref(&listen));
    let (tx, rx) = mpsc::channel::<(usize, bool, Instant)>();
    let mut subs = Vec::new();
    let mut actors = Vec::new();
    for id in 0..2usize {
        let actor = session(std::slice::from_ref(&listen), &[]);
        let tx = tx.clone();
        let sub = actor
            .declare_subscriber(keys.weights())
            .wait()
            .expect("subscriber");
        let config = config.clone();
        // Actors receive on their own thread, as `actor::service` does.
        let handler = sub.handler().clone();
        std::thread::spawn(move || {
            let mut net = weights::build(&config, &policy::cpu_device(), 0);
            while let Ok(sample) = handler.recv() {
                let _ = tx.send((id, false, Instant::now()));
                if let Ok(Message::Weights(w)) = wire::decode(&sample.payload().to_bytes()) {
                    let ok = weights::load(&mut net, &w.safetensors).is_ok();
                    let _ = tx.send((id, ok, Instant::now()));
                }
            }
        });
        subs.push(sub);
        actors.push(actor);
    }
    let publisher = Reliable::declare(&learner, keys.weights()).expect("publisher");
    std::thread::sleep(Duration::from_millis(500));
    let (mut first, mut loaded) = (Vec::new(), Vec::new());
    let mut size = 0;
    for version in 0..60u64 {
        let t = Instant::now();
        let safetensors = weights::to_bytes(&model, &config, version).expect("weights");
        let bytes = wire::encode(&Message::Weights(Weights {
            version,
            instance: 1,
            safetensors,
            reseed: None,
            evaluate: false,
        }));
        size = bytes.len();
        publisher.put(bytes).expect("put");
        let (mut got_first, mut done) = (None, 0);
        while done < 2 {
            let (_, ok, at) = rx.recv_timeout(Duration::from_secs(30)).expect("weights");
            if !ok {
                got_first.get_or_insert(at);
                continue;
            }
            done += 1;
            if done == 2 && version >= 10 {
                loaded.push((at - t).as_secs_f64() * 1e3);
            }
        }
        if version >= 10
            && let Some(at) = got_first
        {
            first.push((at - t).as_secs_f64() * 1e3);
        }
    }
    println!(
        "weights (PlatoLTL XYZ, paper size, {:.2} MB): bytes at first actor p50 {:.1} ms p99 {:.1} ms; loaded at both actors p50 {:.1} ms p99 {:.1} ms (encode included)",
        size as f64 / 1e6,
        percentile(&mut first, 0.5),
        percentile(&mut first, 0.99),
        percentile(&mut loaded, 0.5),
        percentile(&mut loaded, 0.99)
    );
}

fn main() {
    let keys = Keys::new("bench");
    trajectories(&keys);
    weights_broadcast(&keys);
}
