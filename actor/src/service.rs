//! The actor as a service: weights in, trajectories out, over zenoh.
//!
//! An actor announces itself with a liveliness token (`P/actors/ID`), takes the latest weights
//! (from the `P/weights` stream, or by asking `P/weights/latest` when it starts or loses
//! track), collects `num_steps` per environment with them, and publishes the batch on
//! `P/trajectories/ID` with congestion control Block. In synchronous mode it then waits for
//! the next version; in asynchronous mode it keeps collecting with the newest weights it has.
//!
//! It survives restarts of the learner: while no weights arrive it retries with backoff and
//! logs what it waits for; a restarted learner is recognised by its instance id, and its
//! reseed instruction restarts the episodes from the checkpoint's curriculum state. Weights
//! from another protocol version are rejected, logged and counted.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use policy::weights::read_header;
use proto::wire::{self, Message, Weights};
use transport::zenoh::Wait;
use transport::{Backoff, Counters, Keys, Reliable, zenoh};

use automaton_service::Ldba;
use automaton_service::client::{AutomatonClient, ClientError};
use proto::Sequence;
use proto::wire::AutomatonRequest;

use crate::collector::Collector;
use crate::curriculum::{Curriculum, CurriculumConfig, CurriculumState};
use crate::env::EnvConfig;
use crate::evaluate::{Candidate, SequenceSource};
use crate::tasks::Instance;

/// What one actor runs. The network comes with the weights (their safetensors metadata holds
/// its configuration), so actors and learner cannot disagree on it.
#[derive(Clone, Debug)]
pub struct ActorConfig {
    pub id: u32,
    pub env: EnvConfig,
    pub curriculum: CurriculumConfig,
    pub num_envs: usize,
    pub num_steps: usize,
    pub seed: u64,
    /// Wait for new weights after every batch (synchronous PPO).
    pub sync: bool,
    /// Episodes per reach-avoid template when the learner asks for an evaluation.
    pub eval_episodes: usize,
}

/// What an actor did before it stopped.
#[derive(Clone, Debug, Default)]
pub struct ActorStats {
    pub batches: u64,
    pub steps: u64,
    pub rejected: u64,
}

/// The seed of an actor's episodes after reseed epoch `epoch`.
pub fn episode_seed(seed: u64, epoch: u64, actor: u32) -> u64 {
    seed.wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ epoch.wrapping_mul(0xbf58_476d_1ce4_e5b9)
        ^ (u64::from(actor) + 1).wrapping_mul(0x94d0_49bb_1331_11eb)
}

fn curriculum_from(config: &CurriculumConfig, state: Option<&str>, seed: u64) -> Curriculum {
    let restored = state
        .and_then(|s| serde_json::from_str::<CurriculumState>(s).ok())
        .and_then(|st| Curriculum::from_state(config.clone(), st).ok());
    match restored {
        Some(c) => c,
        None => Curriculum::new(config.clone(), seed)
            .unwrap_or_else(|_| Curriculum::paper(config.env, seed)),
    }
}

/// Reach-avoid sequences from the automaton service, asked on every LDBA state change and
/// cached per (formula, constraints, state). While the service is away the actor retries with
/// backoff, saying what it waits for.
pub struct RemoteSequences {
    client: AutomatonClient,
    /// Give up on one query after this long (the episode then plans nothing for the state).
    patience: Duration,
}

impl RemoteSequences {
    pub fn new(session: &zenoh::Session, keys: &Keys) -> Self {
        RemoteSequences {
            client: AutomatonClient::new(session.clone(), keys.clone(), Duration::from_secs(10))
                .with_sequence_cache(4096),
            patience: Duration::from_secs(60),
        }
    }
}

impl SequenceSource for RemoteSequences {
    fn sequences(
        &mut self,
        instance: &Instance,
        ldba: &mut Ldba,
        state: usize,
    ) -> Result<Vec<Candidate>, String> {
        let request = AutomatonRequest {
            formula: instance.formula.clone(),
            exclusive: false,
            constraints: instance.constraints.clone(),
            state: Some(state),
        };
        let start = Instant::now();
        let mut backoff = Backoff::new(Duration::from_secs(5));
        let reply = loop {
            match self.client.sequences(&request) {
                Ok(r) => break r,
                Err(e @ (ClientError::NoService { .. } | ClientError::Timeout { .. })) => {
                    if start.elapsed() > self.patience {
                        return Err(e.to_string());
                    }
                    tracing::info!("waiting for the automaton service: {e}");
                    backoff.wait();
                }
                Err(e) => return Err(e.to_string()),
            }
        };
        // The service translates with the same construction, so its state numbers are the
        // local automaton's; refuse replies that cannot be.
        let n = ldba.num_states();
        let mut out = Vec::with_capacity(reply.sequences.len());
        for s in reply.sequences {
            if s.path.first() != Some(&state) || s.path.iter().any(|&q| q >= n) {
                return Err(format!(
                    "the service's automaton for {} does not match the local one",
                    instance.formula
                ));
            }
            out.push(Candidate {
                epsilon_target: s
                    .epsilon_steps
                    .first()
                    .copied()
                    .unwrap_or(false)
                    .then(|| s.path.get(1).copied())
                    .flatten(),
                sequence: Sequence::new(s.steps),
            });
        }
        Ok(out)
    }
}

/// Receives weights: the stream, or the learner's latest on request.
struct WeightsInbox {
    sub: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    latest_key: String,
    counters: Counters,
}

impl WeightsInbox {
    fn decode(&self, bytes: &[u8]) -> Option<Weights> {
        match wire::decode(bytes) {
            Ok(Message::Weights(w)) => Some(w),
            Ok(other) => {
                tracing::warn!("ignored a {} message on the weights key", other.kind());
                None
            }
            Err(e) => {
                self.counters.reject("weights message", &e);
                None
            }
        }
    }

    /// The newest weights that arrived on the stream, if any.
    fn drain(&self) -> Option<Weights> {
        let mut newest = None;
        while let Ok(Some(sample)) = self.sub.try_recv() {
            if let Some(w) = self.decode(&sample.payload().to_bytes()) {
                newest = Some(w);
            }
        }
        newest
    }

    /// Asks the learner for its latest weights.
    fn ask(&self, session: &zenoh::Session) -> Option<Weights> {
        let replies = session
            .get(&self.latest_key)
            .timeout(Duration::from_secs(2))
            .wait()
            .ok()?;
        while let Ok(reply) = replies.recv() {
            if let Ok(sample) = reply.result()
                && let Some(w) = self.decode(&sample.payload().to_bytes())
            {
                return Some(w);
            }
        }
        None
    }

    /// Waits until weights that `accept` takes arrive, retrying with backoff and saying what
    /// it waits for. `None` when stopped.
    fn wait(
        &self,
        session: &zenoh::Session,
        stop: &AtomicBool,
        actor: u32,
        mut accept: impl FnMut(&Weights) -> bool,
    ) -> Option<Weights> {
        let mut backoff = Backoff::new(Duration::from_secs(5));
        let started = Instant::now();
        let mut last_log = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed) {
                return None;
            }
            let deadline = Instant::now() + Duration::from_millis(500);
            while Instant::now() < deadline {
                match self.sub.recv_timeout(Duration::from_millis(100)) {
                    Ok(Some(sample)) => {
                        if let Some(w) = self.decode(&sample.payload().to_bytes()) {
                            // Prefer anything newer already queued.
                            let w = self.drain().filter(|n| accept(n)).unwrap_or(w);
                            if accept(&w) {
                                return Some(w);
                            }
                        }
                    }
                    Ok(None) => {}
                    Err(_) => return None,
                }
                if stop.load(Ordering::Relaxed) {
                    return None;
                }
            }
            if let Some(w) = self.ask(session).filter(|w| accept(w)) {
                return Some(w);
            }
            if last_log.elapsed() > Duration::from_secs(5) {
                tracing::info!(
                    actor,
                    waited = started.elapsed().as_secs(),
                    "waiting for weights from the learner at {}",
                    self.latest_key
                );
                last_log = Instant::now();
            }
            backoff.wait();
        }
    }
}

/// Runs an actor on `session` until `stop` is set.
pub fn run_actor(
    session: &zenoh::Session,
    keys: &Keys,
    cfg: &ActorConfig,
    stop: &AtomicBool,
) -> Result<ActorStats, String> {
    let _token = session
        .liveliness()
        .declare_token(keys.actor_alive(cfg.id))
        .wait()
        .map_err(|e| format!("declaring actor liveliness: {e}"))?;
    let sub = session
        .declare_subscriber(keys.weights())
        .wait()
        .map_err(|e| format!("subscribing to weights: {e}"))?;
    let inbox = WeightsInbox {
        sub,
        latest_key: keys.weights_latest(),
        counters: Counters::default(),
    };
    let publisher = Reliable::declare(session, keys.trajectories(cfg.id))
        .map_err(|e| format!("declaring the trajectory publisher: {e}"))?;
    let mut stats = ActorStats::default();
    let mut remote = RemoteSequences::new(session, keys);
    let mut collector: Option<Collector> = None;
    // (learner instance, version) of the weights in use, and the last reseed applied.
    let mut current: Option<(u64, u64)> = None;
    let mut epoch: Option<(u64, u64)> = None;
    let eval_env = cfg.env.clone();

    let apply = |w: Weights,
                 collector: &mut Option<Collector>,
                 current: &mut Option<(u64, u64)>,
                 epoch: &mut Option<(u64, u64)>|
     -> Result<bool, String> {
        let reseed = w
            .reseed
            .as_ref()
            .filter(|r| *epoch != Some((w.instance, r.epoch)));
        let (_, net) =
            read_header(&w.safetensors).map_err(|e| format!("weights v{}: {e}", w.version))?;
        let shape_changed = collector.as_ref().is_some_and(|c| c.net() != &net);
        if collector.is_none() || reseed.is_some() || shape_changed {
            let e = reseed.map_or(0, |r| r.epoch);
            let state = reseed.and_then(|r| {
                r.curricula
                    .iter()
                    .find(|(a, _)| *a == cfg.id)
                    .map(|(_, s)| s.as_str())
            });
            let seed = episode_seed(cfg.seed, e, cfg.id);
            let curriculum = match (state, collector.take()) {
                (None, Some(old)) => old.curriculum().clone(),
                (s, _) => curriculum_from(
                    &cfg.curriculum,
                    s,
                    cfg.seed.wrapping_add(1000 + u64::from(cfg.id)),
                ),
            };
            *collector = Some(Collector::new(
                &cfg.env,
                curriculum,
                net,
                cfg.num_envs,
                seed,
                cfg.id,
            ));
            if let Some(r) = reseed {
                *epoch = Some((w.instance, r.epoch));
                tracing::info!(actor = cfg.id, epoch = r.epoch, "episodes restarted");
            }
        }
        if let Some(c) = collector.as_mut() {
            c.load_weights(&w.safetensors)
                .map_err(|e| format!("loading weights v{}: {e}", w.version))?;
        }
        *current = Some((w.instance, w.version));
        Ok(w.evaluate)
    };

    // Startup: the latest weights.
    let Some(w) = inbox.wait(session, stop, cfg.id, |_| true) else {
        return Ok(stats);
    };
    let mut evaluate = apply(w, &mut collector, &mut current, &mut epoch)?;
    tracing::info!(
        actor = cfg.id,
        version = current.map_or(0, |c| c.1),
        "actor running"
    );
    while !stop.load(Ordering::Relaxed) {
        let Some(c) = collector.as_mut() else { break };
        let mut batch = c.collect(cfg.num_steps);
        if evaluate && cfg.eval_episodes > 0 {
            batch.eval_success = crate::evaluate::reach_avoid_success(
                &eval_env,
                c.policy_mut(),
                &mut remote,
                cfg.eval_episodes,
                cfg.seed ^ batch.policy_version,
            );
        }
        stats.batches += 1;
        stats.steps += batch.len() as u64;
        let version = batch.policy_version;
        publisher
            .put(wire::encode(&Message::Trajectory(Box::new(batch))))
            .map_err(|e| format!("publishing a batch: {e}"))?;
        tracing::debug!(actor = cfg.id, version, "batch published");
        let next = if cfg.sync {
            let cur = current;
            inbox.wait(session, stop, cfg.id, |w| match cur {
                Some((inst, v)) => w.instance != inst || w.version > v,
                None => true,
            })
        } else {
            inbox
                .drain()
                .filter(|w| Some((w.instance, w.version)) != current)
        };
        if let Some(w) = next {
            evaluate = apply(w, &mut collector, &mut current, &mut epoch)?;
        } else {
            evaluate = false;
        }
    }
    stats.rejected = inbox.counters.snapshot().1 + inbox.counters.snapshot().2;
    Ok(stats)
}
