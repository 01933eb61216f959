//! The actor as a service: weights in, trajectories out, over zenoh.
//!
//! An actor announces itself with a liveliness token (`P/actors/ID`), takes the latest weights
//! (from the `P/weights` stream, or by asking `P/weights/latest` when it starts or loses
//! track), collects `num_steps` per environment with them, and publishes the batch on
//! `P/trajectories/ID` with congestion control Block. What it collects next is its [`Pacing`]:
//! synchronous, it waits for the next version; pipelined, it collects one batch ahead (a second
//! batch on the weights that restarted its episodes, then each next version in turn), so the
//! learner's update and the rollout run at once; asynchronous, it keeps collecting with the
//! newest weights it has.
//!
//! It survives restarts of the learner: while no weights arrive it retries with backoff and
//! logs what it waits for; a restarted learner is recognised by its instance id, and its
//! reseed instruction restarts the episodes from the checkpoint's curriculum state. Weights that
//! do not decode, claim an unconfirmed learner instance, or do not fit this environment's
//! network (spaces, predicates, sizes, finite values) are refused, logged with their claimed
//! sender and counted; the actor acts on with the weights it has and never exits over them.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use policy::inference::InferencePolicy;
use policy::weights::read_header;
use proto::wire::{self, Message, Weights};
use proto::{ActionSpace, ObsSpace, PredicateSpec, RejectCounts};
use transport::zenoh::Wait;
use transport::{Backoff, Keys, Reliable, zenoh};

use automaton_service::Ldba;
use automaton_service::client::{AutomatonClient, ClientError};
use proto::Sequence;
use proto::wire::AutomatonRequest;

use crate::collector::Collector;
use crate::curriculum::{Curriculum, CurriculumConfig, CurriculumState};
use crate::env::{AnyEnv, Env, EnvConfig};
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
    /// What the actor collects on after each batch.
    pub pacing: Pacing,
    /// Episodes per reach-avoid template when the learner asks for an evaluation.
    pub eval_episodes: usize,
    /// Those evaluations also run on the unseen propositions.
    pub eval_unseen: bool,
    /// The planning rules those evaluations follow beyond the paper's.
    pub eval_rules: crate::evaluate::EvalRules,
}

/// Which weights an actor's next batch is collected with; the learner must pace its updates
/// the same way (`learner::training::Pacing`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pacing {
    /// Each batch on the next version: the rollout waits for the update (synchronous PPO).
    Synchronous,
    /// One batch ahead: after the weights that (re)started the episodes, a second batch on the
    /// same weights, then each next version in turn, so batch k is collected on version k − 1
    /// while the learner computes version k + 1 from batch k − 1. Policy lag 1, and which
    /// weights each batch used does not depend on timing (deterministic).
    Pipelined,
    /// Keep collecting with the newest weights that arrived.
    Asynchronous,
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

fn curriculum_from(
    config: &CurriculumConfig,
    state: Option<&CurriculumState>,
    seed: u64,
    actor: u32,
) -> Curriculum {
    if let Some(st) = state {
        match Curriculum::from_state(config.clone(), st.clone()) {
            Ok(c) => return c,
            Err(e) => tracing::warn!(
                actor,
                "the learner's curriculum state does not fit ({e}); starting the curriculum afresh"
            ),
        }
    }
    Curriculum::new(config.clone(), seed).unwrap_or_else(|e| {
        tracing::warn!(
            actor,
            "curriculum configuration refused ({e}); using the paper's"
        );
        Curriculum::paper(config.env, seed)
    })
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

/// The sender a weights message claims: its learner instance. zenoh does not say who
/// published, so this is what a refusal is filed under.
fn claimed_sender(w: &Weights) -> String {
    format!("learner {:016x}", w.instance)
}

/// Whether `w` is other weights than the `(instance, version)` in use.
fn differs(w: &Weights, current: Option<(u64, u64)>) -> bool {
    current != Some((w.instance, w.version))
}

/// Receives weights: the stream, or the learner's latest on request. Anyone can publish on the
/// weights key, so a message from a learner instance the actor does not know is only a hint:
/// the actor asks `P/weights/latest` (the learner's queryable) and takes its answer instead.
/// A forged instance is thus never adopted, and a forged newer version of the real instance is
/// outlived, since the learner's answer is taken whenever it differs from what is in use.
struct WeightsInbox {
    sub: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    latest_key: String,
    /// Refused weights messages per claimed sender and reason, reported with every batch.
    refused: std::cell::RefCell<RejectCounts>,
}

impl WeightsInbox {
    fn refuse(&self, sender: &str, reason: &str, detail: &dyn std::fmt::Display) {
        transport::log_refusal("weights message", sender, reason, detail);
        self.refused.borrow_mut().add(sender, reason);
    }

    fn decode(&self, bytes: &[u8]) -> Option<Weights> {
        match wire::decode(bytes) {
            Ok(Message::Weights(w)) => Some(w),
            Ok(other) => {
                self.refuse(
                    "unknown",
                    "wrong_kind",
                    &format!("a {} message on the weights key", other.kind()),
                );
                None
            }
            Err(e) => {
                self.refuse("unknown", e.reason(), &e);
                None
            }
        }
    }

    /// What a streamed message leads to: itself when it is a newer version of the learner in
    /// use, else (a learner instance not known yet) the learner's own latest weights.
    fn candidate(
        &self,
        session: &zenoh::Session,
        w: Weights,
        current: Option<(u64, u64)>,
    ) -> Option<Weights> {
        match current {
            Some((instance, version)) if w.instance == instance => {
                (w.version > version).then_some(w)
            }
            _ => {
                let latest = self.ask(session);
                // No answer proves nothing (the learner may be restarting): the message is
                // only dropped, and the wait asks again.
                if latest.as_ref().is_some_and(|l| l.instance != w.instance) {
                    self.refuse(
                        &claimed_sender(&w),
                        "unconfirmed",
                        &"a learner instance that P/weights/latest does not confirm",
                    );
                }
                latest.filter(|l| differs(l, current))
            }
        }
    }

    /// The newest weights worth taking from what is queued on the stream, if any.
    fn drain(&self, session: &zenoh::Session, current: Option<(u64, u64)>) -> Option<Weights> {
        let mut newest: Option<Weights> = None;
        while let Ok(Some(sample)) = self.sub.try_recv() {
            let Some(w) = self.decode(&sample.payload().to_bytes()) else {
                continue;
            };
            let base = newest.as_ref().map(|n| (n.instance, n.version)).or(current);
            if let Some(c) = self.candidate(session, w, base) {
                newest = Some(c);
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

    /// Waits until weights other than `current` arrive (see [`WeightsInbox::candidate`]):
    /// listens to the stream, each round longer (backoff), and asks for the latest between
    /// rounds, saying what it waits for. Weights that arrive on the stream are taken the moment
    /// they do, however long the wait has been. `None` when stopped.
    fn wait(
        &self,
        session: &zenoh::Session,
        stop: &AtomicBool,
        actor: u32,
        current: Option<(u64, u64)>,
    ) -> Option<Weights> {
        let mut backoff = Backoff::new(Duration::from_secs(5));
        let started = Instant::now();
        let mut last_log = Instant::now();
        loop {
            let deadline = Instant::now() + Duration::from_millis(500) + backoff.delay();
            while Instant::now() < deadline {
                if stop.load(Ordering::Relaxed) {
                    return None;
                }
                match self.sub.recv_timeout(Duration::from_millis(100)) {
                    Ok(Some(sample)) => {
                        // In order: each candidate is checked in turn, so one that is refused
                        // still leaves those queued behind it.
                        if let Some(w) = self.decode(&sample.payload().to_bytes())
                            && let Some(w) = self.candidate(session, w, current)
                        {
                            return Some(w);
                        }
                    }
                    Ok(None) => {}
                    Err(_) => return None,
                }
            }
            if let Some(w) = self.ask(session).filter(|w| differs(w, current)) {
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
        }
    }
}

/// An actor's acting state: its collector, the weights in use and the last reseed applied.
struct Acting<'a> {
    cfg: &'a ActorConfig,
    /// What weights must fit: the environment's spaces and predicates.
    obs: ObsSpace,
    action: ActionSpace,
    predicates: Vec<PredicateSpec>,
    collector: Option<Collector>,
    /// (learner instance, version) of the weights in use.
    current: Option<(u64, u64)>,
    epoch: Option<(u64, u64)>,
    /// The episodes were (re)started on the weights in use and no batch was sent on them yet
    /// beyond the first: pipelined, the next batch stays on these weights.
    refill: bool,
}

impl Acting<'_> {
    /// Takes weights: checks them completely first (header, version, network against the
    /// environment, finite values, every tensor loads), so refused weights change nothing and
    /// the actor acts on with those it has. Returns whether they ask for an evaluation.
    fn apply(&mut self, w: Weights) -> Result<bool, String> {
        let cfg = self.cfg;
        let (version, net) = read_header(&w.safetensors).map_err(|e| e.to_string())?;
        if version != w.version {
            return Err(format!(
                "the message says version {}, its weights say {version}",
                w.version
            ));
        }
        net.check_fits(self.obs, self.action, &self.predicates)?;
        let same_net = self.collector.as_ref().is_some_and(|c| c.net() == &net);
        if !same_net && self.current.is_some_and(|(i, _)| i == w.instance) {
            // One learner process trains one network.
            return Err("a different network from the learner instance in use".into());
        }
        // Prove that the weights load: into the running policy (a failed load leaves it as it
        // was), or into a network of the new configuration.
        match self.collector.as_mut() {
            Some(c) if same_net => c.load_weights(&w.safetensors).map(|_| ()),
            _ => InferencePolicy::new(net.clone(), 0)
                .load(&w.safetensors)
                .map(|_| ()),
        }
        .map_err(|e| e.to_string())?;
        let reseed = w
            .reseed
            .as_ref()
            .filter(|r| self.epoch != Some((w.instance, r.epoch)));
        if self.collector.is_none() || reseed.is_some() || !same_net {
            let e = reseed.map_or(0, |r| r.epoch);
            let state = reseed.and_then(|r| {
                r.curricula
                    .iter()
                    .find(|(a, _)| *a == cfg.id)
                    .map(|(_, s)| s)
            });
            let seed = episode_seed(cfg.seed, e, cfg.id);
            let curriculum = match (state, self.collector.take()) {
                (None, Some(old)) => {
                    if reseed.is_some() {
                        tracing::info!(
                            actor = cfg.id,
                            "the restart carries no curriculum state for this actor; it keeps its own"
                        );
                    }
                    old.curriculum().clone()
                }
                (s, _) => {
                    if s.is_none() && e > 0 {
                        tracing::info!(
                            actor = cfg.id,
                            epoch = e,
                            "the learner has no curriculum state for this actor; it starts afresh"
                        );
                    }
                    let fresh_seed = cfg.seed.wrapping_add(1000 + u64::from(cfg.id));
                    curriculum_from(&cfg.curriculum, s, fresh_seed, cfg.id)
                }
            };
            let mut c = Collector::new(&cfg.env, curriculum, net, cfg.num_envs, seed, cfg.id);
            // The same bytes loaded into the same configuration above.
            c.load_weights(&w.safetensors)
                .map_err(|e| format!("loading weights v{}: {e}", w.version))?;
            self.collector = Some(c);
            self.refill = true;
            if let Some(r) = reseed {
                self.epoch = Some((w.instance, r.epoch));
                tracing::info!(actor = cfg.id, epoch = r.epoch, "episodes restarted");
            }
        }
        self.current = Some((w.instance, w.version));
        Ok(w.evaluate)
    }
}

/// Why an actor stopped: its zenoh endpoints failed. Refused weights and an absent automaton
/// service never end an actor; they are logged, counted and waited out.
#[derive(Debug, thiserror::Error)]
pub enum ActorError {
    #[error("{doing}: {source}")]
    Zenoh {
        doing: &'static str,
        #[source]
        source: zenoh::Error,
    },
}

/// Runs an actor on `session` until `stop` is set. Weights that fail their checks are refused,
/// logged and counted (and reported to the learner with the next batch); they never end it.
pub fn run_actor(
    session: &zenoh::Session,
    keys: &Keys,
    cfg: &ActorConfig,
    stop: &AtomicBool,
) -> Result<ActorStats, ActorError> {
    let zenoh = |doing: &'static str| move |source| ActorError::Zenoh { doing, source };
    let _token = session
        .liveliness()
        .declare_token(keys.actor_alive(cfg.id))
        .wait()
        .map_err(zenoh("declaring actor liveliness"))?;
    let sub = session
        .declare_subscriber(keys.weights())
        .wait()
        .map_err(zenoh("subscribing to weights"))?;
    let inbox = WeightsInbox {
        sub,
        latest_key: keys.weights_latest(),
        refused: Default::default(),
    };
    let publisher = Reliable::declare(session, keys.trajectories(cfg.id))
        .map_err(zenoh("declaring the trajectory publisher"))?;
    let mut stats = ActorStats::default();
    let mut remote = RemoteSequences::new(session, keys);
    let probe = AnyEnv::by_kind(cfg.env.kind);
    let mut acting = Acting {
        cfg,
        obs: probe.obs_shape(),
        action: probe.action_space(),
        predicates: cfg.env.kind.predicate_specs(),
        collector: None,
        current: None,
        epoch: None,
        refill: false,
    };
    let eval_env = cfg.env.clone();
    // Waits for weights that apply; `None` when stopped.
    let next = |acting: &mut Acting<'_>| -> Option<bool> {
        let _time = proto::profile::span(proto::profile::Phase::AwaitWeights);
        loop {
            let w = inbox.wait(session, stop, cfg.id, acting.current)?;
            let sender = claimed_sender(&w);
            match acting.apply(w) {
                Ok(evaluate) => return Some(evaluate),
                Err(e) => inbox.refuse(&sender, "invalid", &e),
            }
        }
    };

    // Startup: the latest weights.
    let Some(mut evaluate) = next(&mut acting) else {
        return Ok(stats);
    };
    tracing::info!(
        actor = cfg.id,
        version = acting.current.map_or(0, |c| c.1),
        "actor running"
    );
    while !stop.load(Ordering::Relaxed) {
        let Some(c) = acting.collector.as_mut() else {
            break;
        };
        let mut batch = c.collect(cfg.num_steps);
        if evaluate && cfg.eval_episodes > 0 {
            let _time = proto::profile::span(proto::profile::Phase::Evaluate);
            batch.eval = crate::evaluate::reach_avoid_summary(
                &eval_env,
                c.policy_mut(),
                &mut remote,
                cfg.eval_episodes,
                cfg.seed ^ batch.policy_version,
                cfg.eval_unseen,
                cfg.eval_rules,
            );
        }
        batch.weights_refused = inbox.refused.borrow().clone();
        stats.batches += 1;
        stats.steps += batch.len() as u64;
        let version = batch.policy_version;
        let sending = proto::profile::span(proto::profile::Phase::Send);
        publisher
            .put(wire::encode(&Message::Trajectory(Box::new(batch))))
            .map_err(zenoh("publishing a batch"))?;
        drop(sending);
        tracing::debug!(actor = cfg.id, version, "batch published");
        evaluate = match cfg.pacing {
            Pacing::Pipelined if std::mem::take(&mut acting.refill) => false,
            Pacing::Synchronous | Pacing::Pipelined => match next(&mut acting) {
                Some(e) => e,
                None => break,
            },
            Pacing::Asynchronous => match inbox.drain(session, acting.current) {
                Some(w) => {
                    let sender = claimed_sender(&w);
                    acting.apply(w).unwrap_or_else(|e| {
                        inbox.refuse(&sender, "invalid", &e);
                        false
                    })
                }
                None => false,
            },
        };
    }
    stats.rejected = inbox.refused.borrow().total();
    Ok(stats)
}
