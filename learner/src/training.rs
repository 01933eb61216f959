//! The learner as a service: trajectories in, versioned weights out, over zenoh.
//!
//! The learner publishes weights on `P/weights` (congestion control Block) and answers
//! `P/weights/latest` for actors that start late or lost track; it tracks live actors by
//! their liveliness tokens (`P/actors/*`) and gathers their batches from
//! `P/trajectories/*`.
//!
//! How updates use batches is the run's [`Pacing`]:
//! - **Synchronous** (the default of `learner serve`): an update uses one batch per live actor,
//!   all collected with the current weights version. Batches of other versions are dropped and
//!   counted. An actor that dies (its token disappears) is no longer waited for, and a timeout
//!   bounds the wait for one that hangs: the update goes on with the batches that arrived.
//! - **Pipelined** (`pipeline = true` in the training config, `learner serve --pipelined`): one
//!   batch per live actor, collected with the previous version (with the version that
//!   restarted the episodes for the first two updates after a start, resume or checkpoint), so
//!   the actors' rollout runs while the learner updates. Which batch each update uses does not depend on timing, so a run is
//!   as deterministic, and `--resume` as exact, as a synchronous one.
//! - **Asynchronous** (`max_lag > 0`): batches up to `max_lag` versions old are used, older
//!   ones dropped and counted; an update runs once a full batch's worth has arrived.
//!
//! Every batch is checked before it counts: it decodes and validates
//! ([`TrajectoryBatch::validate_for`] this environment), the actor id in its key is the one in
//! its body and a live actor's, its curriculum state fits the curriculum, and (synchronous) it is
//! the actor's first for the version. A refused batch is logged with its sender and counted per
//! sender in `RUN/learner-stats.json` ([`LearnerStats`]); it never ends the learner.
//!
//! Batches are ordered by actor id before the update, so a synchronous run is deterministic.
//! Checkpoints are written every `checkpoint_every` updates, on SIGTERM/SIGINT and at the end;
//! `--resume` continues from them, and the first weights after a resume tell actors to restart
//! their episodes from the checkpoint's curriculum states.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use actor::{CurriculumConfig, Env};
use indicatif::{ProgressBar, ProgressStyle};
use proto::wire::{self, Message, Reseed, Weights};
use proto::{BatchLimits, CurriculumState, TrajectoryBatch};
use rand::RngCore;
use transport::zenoh::Wait;
use transport::zenoh::handlers::FifoChannelHandler;
use transport::zenoh::liveliness::LivelinessToken;
use transport::zenoh::pubsub::Subscriber;
use transport::zenoh::query::Queryable;
use transport::zenoh::sample::Sample;
use transport::{Keys, Reliable, zenoh};

use crate::checkpoint::{self, Checkpoint, TrainState};
use crate::error::LearnerError;
use crate::metrics::{MetricsLog, ResumePoint, Row, plot};
use crate::ppo::Ppo;
use crate::setup::net_config_sized;
use crate::stats::LearnerStats;
use proto::profile::{self, Phase};

/// Which weights an update's batches may have been collected with; actors must be paced to
/// match (`actor::service::Pacing`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pacing {
    /// One batch per live actor, collected with the current version.
    Synchronous,
    /// One batch per live actor, collected with the previous version: version k's update uses
    /// the batches of version k − 1, except right after weights that restarted the episodes
    /// (version E), whose first two updates both use batches of E.
    Pipelined,
    /// A batch's worth of transitions, each batch at most `max_lag` versions old.
    Asynchronous { max_lag: u64 },
}

impl Pacing {
    /// `learner serve --max-lag L`: 0 is synchronous.
    pub fn with_max_lag(max_lag: u64) -> Pacing {
        if max_lag == 0 {
            Pacing::Synchronous
        } else {
            Pacing::Asynchronous { max_lag }
        }
    }

    /// The oldest version a batch may have been collected with for update `version`, when the
    /// last restart of the episodes came with version `restart`.
    fn oldest(self, version: u64, restart: u64) -> u64 {
        match self {
            Pacing::Synchronous => version,
            Pacing::Pipelined => version.saturating_sub(1).max(restart),
            Pacing::Asynchronous { max_lag } => version.saturating_sub(max_lag),
        }
    }
}

/// What to train and how to coordinate.
#[derive(Clone, Debug)]
pub struct LearnerOptions {
    /// The run: environment, method, seed, directory, configuration, evaluation.
    pub run: crate::embedded::TrainOptions,
    /// Which versions an update's batches may come from.
    pub pacing: Pacing,
    /// Longest wait for an update's batches before going on with those that arrived.
    pub batch_timeout: Duration,
    /// The first synchronous update waits for at least this many actors (the embedded run
    /// knows how many it started, so no update depends on who joined first); later updates
    /// follow the actors' liveliness.
    pub min_actors: usize,
}

/// The outcome of a run.
#[derive(Clone, Debug)]
pub struct TrainSummary {
    /// Updates made by this process (the run's total minus where a resume started).
    pub iterations: u64,
    pub updates: u64,
    pub steps: u64,
    pub seconds: f64,
    pub history: Vec<Row>,
    /// Batches dropped for being of the wrong version / malformed or of another protocol.
    pub stale: u64,
    pub rejected: u64,
    /// Where the last weights are: `final.safetensors` after the whole budget, the checkpoint's
    /// when stopped early (resume with `--resume`).
    pub weights: PathBuf,
}

struct Shared {
    latest: Mutex<Vec<u8>>,
    alive: Mutex<BTreeSet<u32>>,
}

fn progress_bar(show: bool, total: u64, pos: u64) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(total);
    if let Ok(style) =
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} steps  {msg}")
    {
        b.set_style(style.progress_chars("=> "));
    }
    b.set_position(pos);
    b
}

/// Runs the learner on `session` until the step budget is spent or `stop` is set (then it
/// checkpoints). One iteration: gather the batches, update, log the metrics row, then
/// checkpoint, evaluate and publish the new weights.
pub fn run_learner(
    session: &zenoh::Session,
    keys: &Keys,
    opts: &LearnerOptions,
    stop: &AtomicBool,
) -> Result<TrainSummary, LearnerError> {
    let c = &opts.run.config;
    std::fs::create_dir_all(&opts.run.out).map_err(LearnerError::io("creating", &opts.run.out))?;
    let sizes = c.sizes(opts.run.env).map_err(LearnerError::Config)?;
    let mut net = net_config_sized(opts.run.env, opts.run.method, sizes);
    net.std_head = c.std_head;
    net.initial_std = c.initial_std;
    net.mean_head = c.mean_head;
    if !net.vocab.is_empty() {
        // The token baselines' vocabulary is the training set, the ablation's grid included.
        net.vocab = crate::setup::training_vocabulary(opts.run.env, opts.run.rgb_grid);
    }
    net.grid_coordinates = c.grid_coordinates;
    net.grid_window = c.grid_window;
    net.grid_task_film = c.grid_task_film;
    net.relative_predicates = c.relative_predicates.clone();
    net.check_fits(net.obs, net.action, &net.predicates)
        .map_err(|e| LearnerError::Config(format!("{}: {e}", opts.run.env)))?;
    // The actors' curriculum: batches and checkpointed states are checked against it.
    let curriculum = c.curriculum(opts.run.env).map_err(LearnerError::Config)?;
    let mut ppo = Ppo::new(c.ppo.clone(), net.clone(), opts.run.seed);
    let Start {
        mut update,
        mut step,
        elapsed,
        mut curricula,
        reseed,
    } = restore(opts, &curriculum, &mut ppo)?;
    let first_update = update;
    write_run_files(opts, &net)?;
    let resume_at = opts.run.resume.then_some(ResumePoint { update, step });
    let mut log = MetricsLog::open(&opts.run.out, resume_at)
        .map_err(LearnerError::io("opening the metrics in", &opts.run.out))?;
    let mut stats = StatsFile::open(opts, update, step, ppo.version);
    let endpoints = declare_endpoints(session, keys)?;
    let intake = Intake::new(session, keys, opts, &net, &endpoints, curriculum);

    let total = c.ppo.total_steps;
    let bar = progress_bar(opts.run.progress, total, step);
    let start = Instant::now();
    endpoints.publish(&ppo, Some(reseed), false)?;
    // The version whose weights last restarted the actors' episodes (pipelined pacing).
    let mut restart = ppo.version;
    // Batches that came early for the next update (pipelined pacing).
    let mut held = Held::default();
    // The weights under evaluation by version, kept until their results arrive so the best
    // are saved (pipelined, a result arrives two updates after its request).
    let mut evaluating: BTreeMap<u64, Evaluation> = BTreeMap::new();
    let mut best = checkpoint::best_eval(&opts.run.out);
    let mut interrupted = false;
    while step < total {
        let t0 = Instant::now();
        let first = update == first_update;
        let round = Round {
            version: ppo.version,
            restart,
            first,
        };
        let Some(batches) =
            gather_batches(&intake, round, stop, &mut stats, &mut curricula, &mut held)?
        else {
            interrupted = true;
            break;
        };

        let result = ppo.update(&batches);
        update += 1;
        let collected: u64 = batches.iter().map(|b| b.len() as u64).sum();
        step += collected;

        let seconds = elapsed + start.elapsed().as_secs_f64();
        let row = metrics_row(
            update,
            step,
            collected,
            seconds,
            t0.elapsed(),
            &batches,
            &result,
        );
        bar.set_position(step.min(total));
        bar.set_message(format!(
            "{:.0} steps/s  success {:.2}  stage {}{}",
            row.steps_per_second,
            row.success_rate,
            row.stage,
            row.eval_success
                .map_or(String::new(), |e| format!("  eval {e:.2}"))
        ));
        if let Some(success) = row.eval_success
            && let Some(evaluated) = batches
                .iter()
                .filter(|b| b.eval.is_some())
                .map(|b| b.policy_version)
                .max()
        {
            let e = evaluating.remove(&evaluated);
            evaluating.retain(|v, _| *v > evaluated);
            if let Some(e) = e
                && best.is_none_or(|b| success > b)
            {
                checkpoint::save_best(&opts.run.out, &e.weights, e.version, e.step, success)
                    .map_err(LearnerError::Checkpoint)?;
                best = Some(success);
            }
        }
        let bookkeeping = profile::span(Phase::Bookkeeping);
        log.push(row)
            .map_err(LearnerError::io("writing the metrics in", &opts.run.out))?;
        stats.stats.skipped_minibatches += result.skipped as u64;
        stats.progress(update, step, ppo.version);
        stats.save();

        // Checkpoint, evaluate, publish.
        let mut reseed = None;
        if c.checkpoint_every > 0 && update % c.checkpoint_every as u64 == 0 && step < total {
            save(opts, &ppo, update, step, seconds, &curricula)?;
            reseed = Some(reseed_from(update, &curricula));
            restart = ppo.version;
        }
        if step < total {
            // Evaluation results come back with the next batches.
            let evaluate = opts.run.eval_every > 0 && update % opts.run.eval_every as u64 == 0;
            if evaluate {
                let e = Evaluation {
                    version: ppo.version,
                    step,
                    weights: ppo.weights(),
                };
                evaluating.insert(e.version, e);
            }
            drop(bookkeeping);
            endpoints.publish(&ppo, reseed, evaluate)?;
        }
    }
    bar.finish();
    let secs = elapsed + start.elapsed().as_secs_f64();
    // A checkpoint either way, so a finished run can be trained further with `--resume` and a
    // larger `--steps`.
    if interrupted {
        tracing::info!(update, "stopping: writing a checkpoint");
    } else {
        let path = checkpoint::final_path(&opts.run.out);
        std::fs::write(&path, ppo.weights()).map_err(LearnerError::io("writing", &path))?;
    }
    save(opts, &ppo, update, step, secs, &curricula)?;
    if let Err(e) = plot(
        &log.history,
        &format!("{} on {}", opts.run.method, opts.run.env),
        &opts.run.out.join("curves.png"),
    ) {
        tracing::warn!("learning curves not drawn: {e}");
    }
    stats.progress(update, step, ppo.version);
    stats.stats.interrupted = interrupted;
    stats.save();
    Ok(TrainSummary {
        iterations: update - first_update,
        updates: update,
        steps: step,
        seconds: secs,
        history: log.history.clone(),
        stale: stats.stats.stale,
        rejected: stats.stats.rejected,
        weights: if interrupted {
            checkpoint::weights_path(&opts.run.out)
        } else {
            checkpoint::final_path(&opts.run.out)
        },
    })
}

/// Weights sent for evaluation, kept until the results come back with the next batches.
struct Evaluation {
    version: u64,
    step: u64,
    weights: Vec<u8>,
}

/// Where training starts: from scratch, or where the checkpoint left off.
struct Start {
    update: u64,
    step: u64,
    elapsed: f64,
    /// Curriculum states by actor id.
    curricula: BTreeMap<u32, CurriculumState>,
    /// What the first weights tell actors: restart episodes (from the checkpoint's curricula).
    reseed: Reseed,
}

/// The tell-actors-to-restart message of a checkpoint at `update`.
fn reseed_from(update: u64, curricula: &BTreeMap<u32, CurriculumState>) -> Reseed {
    Reseed {
        epoch: update,
        curricula: curricula.iter().map(|(a, s)| (*a, s.clone())).collect(),
    }
}

/// With `--resume`, loads the checkpoint's weights, optimizer state, RNG, counters and
/// curricula into `ppo`; otherwise a fresh start. Actors restart their episodes either way.
fn restore(
    opts: &LearnerOptions,
    curriculum: &CurriculumConfig,
    ppo: &mut Ppo,
) -> Result<Start, LearnerError> {
    if !opts.run.resume {
        if let Some(path) = &opts.run.init_weights {
            load_initial_weights(ppo, path)?;
        }
        return Ok(Start {
            update: 0,
            step: 0,
            elapsed: 0.0,
            curricula: BTreeMap::new(),
            reseed: reseed_from(0, &BTreeMap::new()),
        });
    }
    let ck = checkpoint::load(&opts.run.out).map_err(LearnerError::Checkpoint)?;
    let grid = |g: Option<usize>| g.map_or(String::new(), |n| format!(" (--rgb-grid {n})"));
    if ck.state.env != opts.run.env.name()
        || ck.state.method != opts.run.method.name()
        || ck.state.rgb_grid != opts.run.rgb_grid
    {
        return Err(LearnerError::OtherRun {
            run: opts.run.out.clone(),
            found: format!(
                "{} on {}{}",
                ck.state.method,
                ck.state.env,
                grid(ck.state.rgb_grid)
            ),
            wanted: format!(
                "{} on {}{}",
                opts.run.method,
                opts.run.env,
                grid(opts.run.rgb_grid)
            ),
        });
    }
    ppo.load_weights(&ck.weights)?;
    ppo.load_optimizer_state(&ck.optimizer)
        .map_err(LearnerError::Checkpoint)?;
    ppo.set_rng(ck.state.ppo_rng.clone());
    let curricula = checked_curricula(ck.state.curricula, curriculum);
    let update = ck.state.update;
    tracing::info!(update, version = ppo.version, "resuming from checkpoint");
    Ok(Start {
        update,
        step: ck.state.step,
        elapsed: ck.state.elapsed_seconds,
        reseed: reseed_from(update, &curricula),
        curricula,
    })
}

/// A warm start (`--init-weights`): the network from another run's weights, at version 0 so
/// that this run's versions count its own updates.
fn load_initial_weights(ppo: &mut Ppo, path: &std::path::Path) -> Result<(), LearnerError> {
    let bytes =
        std::fs::read(path).map_err(LearnerError::io("reading the initial weights", path))?;
    ppo.load_weights(&bytes)
        .map_err(|source| LearnerError::InitWeights {
            path: path.to_path_buf(),
            source,
        })?;
    ppo.version = 0;
    tracing::info!(path = %path.display(), "starting from these weights");
    Ok(())
}

/// A checkpoint's curriculum states that fit the run's curriculum; each one that does not is
/// logged and dropped alone, so its actor starts its curriculum afresh and the others resume.
fn checked_curricula(
    states: BTreeMap<u32, CurriculumState>,
    config: &CurriculumConfig,
) -> BTreeMap<u32, CurriculumState> {
    states
        .into_iter()
        .filter(
            |(actor, st)| match st.check(config.stages.len(), config.window) {
                Ok(()) => true,
                Err(e) => {
                    tracing::warn!(
                        actor,
                        "checkpoint curriculum state dropped ({e}); that actor starts afresh"
                    );
                    false
                }
            },
        )
        .collect()
}

/// The learner's zenoh side: weights out (published, and answered on `P/weights/latest`),
/// trajectories and actor liveliness in. Dropping it undeclares everything.
struct Endpoints {
    /// Tells this process's weights from an earlier learner's after a restart.
    instance: u64,
    shared: Arc<Shared>,
    weights_pub: Reliable,
    trajectories: Subscriber<FifoChannelHandler<Sample>>,
    _token: LivelinessToken,
    _latest: Queryable<()>,
    _alive: Subscriber<()>,
}

fn declare_endpoints(session: &zenoh::Session, keys: &Keys) -> Result<Endpoints, LearnerError> {
    let token = session
        .liveliness()
        .declare_token(keys.learner_alive())
        .wait()
        .map_err(LearnerError::zenoh("declaring learner liveliness"))?;
    let weights_pub = Reliable::declare(session, keys.weights())
        .map_err(LearnerError::zenoh("declaring the weights publisher"))?;
    let shared = Arc::new(Shared {
        latest: Mutex::new(Vec::new()),
        alive: Mutex::new(BTreeSet::new()),
    });
    let s2 = shared.clone();
    let latest = session
        .declare_queryable(keys.weights_latest())
        .callback(move |query| {
            let bytes = s2.latest.lock().map(|b| b.clone()).unwrap_or_default();
            if !bytes.is_empty()
                && let Err(e) = query.reply(query.key_expr().clone(), bytes).wait()
            {
                tracing::warn!("answering a weights query: {e}");
            }
        })
        .wait()
        .map_err(LearnerError::zenoh("declaring the weights queryable"))?;
    let s3 = shared.clone();
    let alive = session
        .liveliness()
        .declare_subscriber(keys.all_actors())
        .history(true)
        .callback(move |sample| {
            let Some(id) = Keys::actor_of(sample.key_expr().as_str()) else {
                return;
            };
            if let Ok(mut alive) = s3.alive.lock() {
                match sample.kind() {
                    zenoh::sample::SampleKind::Put => {
                        if alive.insert(id) {
                            tracing::info!(actor = id, "actor joined");
                        }
                    }
                    zenoh::sample::SampleKind::Delete => {
                        if alive.remove(&id) {
                            tracing::warn!(actor = id, "actor lost");
                        }
                    }
                }
            }
        })
        .wait()
        .map_err(LearnerError::zenoh("subscribing to actor liveliness"))?;
    let trajectories = session
        .declare_subscriber(keys.all_trajectories())
        .wait()
        .map_err(LearnerError::zenoh("subscribing to trajectories"))?;
    Ok(Endpoints {
        instance: rand::rng().next_u64(),
        shared,
        weights_pub,
        trajectories,
        _token: token,
        _latest: latest,
        _alive: alive,
    })
}

impl Endpoints {
    /// Publishes `ppo`'s weights and keeps them for `P/weights/latest`.
    fn publish(
        &self,
        ppo: &Ppo,
        reseed: Option<Reseed>,
        evaluate: bool,
    ) -> Result<(), LearnerError> {
        let _time = profile::span(Phase::Publish);
        let msg = Message::Weights(Weights {
            version: ppo.version,
            instance: self.instance,
            safetensors: ppo.weights(),
            reseed,
            evaluate,
        });
        let bytes = wire::encode(&msg);
        if let Ok(mut l) = self.shared.latest.lock() {
            *l = bytes.clone();
        }
        self.weights_pub
            .put(bytes)
            .map_err(LearnerError::zenoh("publishing weights"))
    }
}

/// `RUN/learner-stats.json` as the run goes: written after every update and, while refusals
/// come in, at most once a second.
struct StatsFile {
    stats: LearnerStats,
    dir: PathBuf,
    dirty: bool,
    saved: Instant,
}

impl StatsFile {
    /// A resumed run continues the counts on file.
    fn open(opts: &LearnerOptions, update: u64, step: u64, version: u64) -> StatsFile {
        let mut stats = if opts.run.resume {
            LearnerStats::load(&opts.run.out)
        } else {
            LearnerStats::default()
        };
        stats.interrupted = false;
        let mut file = StatsFile {
            stats,
            dir: opts.run.out.clone(),
            dirty: false,
            saved: Instant::now(),
        };
        file.progress(update, step, version);
        file
    }

    fn progress(&mut self, update: u64, step: u64, version: u64) {
        (self.stats.updates, self.stats.steps, self.stats.version) = (update, step, version);
    }

    fn refuse(&mut self, sender: &str, reason: &str, detail: &dyn std::fmt::Display) {
        self.stats.refuse(sender, reason, detail);
        self.dirty = true;
    }

    fn save_if_due(&mut self) {
        if self.dirty && self.saved.elapsed() > Duration::from_secs(1) {
            self.save();
        }
    }

    fn save(&mut self) {
        if let Err(e) = self.stats.save(&self.dir) {
            tracing::warn!("{e}");
        }
        (self.dirty, self.saved) = (false, Instant::now());
    }
}

/// What an update's batches are checked against, and where they come from.
struct Intake<'a> {
    session: &'a zenoh::Session,
    keys: &'a Keys,
    opts: &'a LearnerOptions,
    endpoints: &'a Endpoints,
    limits: BatchLimits,
    curriculum: CurriculumConfig,
    /// Transitions an asynchronous update waits for.
    want: usize,
}

impl<'a> Intake<'a> {
    fn new(
        session: &'a zenoh::Session,
        keys: &'a Keys,
        opts: &'a LearnerOptions,
        net: &policy::NetConfig,
        endpoints: &'a Endpoints,
        curriculum: CurriculumConfig,
    ) -> Intake<'a> {
        let c = &opts.run.config;
        let limits = BatchLimits {
            obs_len: net.obs.len(),
            action: net.action,
            predicates: net.predicates.clone(),
            // Actors run with the configuration's time limit (launch.sh, docker-compose); the
            // environment's own cap is the default of `actor serve`.
            max_episode_length: u32::try_from(
                c.ppo
                    .max_episode_length
                    .max(actor::AnyEnv::by_kind(opts.run.env).max_steps()),
            )
            .unwrap_or(u32::MAX),
            num_stages: u32::try_from(curriculum.stages.len()).unwrap_or(u32::MAX),
        };
        Intake {
            session,
            keys,
            opts,
            endpoints,
            limits,
            curriculum,
            want: c.ppo.batch_size(),
        }
    }
}

/// The update whose batches [`gather_batches`] gathers.
#[derive(Clone, Copy, Debug)]
struct Round {
    /// The learner's weights version.
    version: u64,
    /// The version whose weights last restarted the actors' episodes.
    restart: u64,
    /// The first update of this process: it waits for `min_actors`.
    first: bool,
}

/// Batches that arrived for the next update while this one's were gathered (pipelined pacing:
/// an actor collects its next batch as soon as the previous version arrives), at most one per
/// actor.
#[derive(Default)]
struct Held(BTreeMap<u32, TrajectoryBatch>);

/// Gathers one update's batches, ordered by actor id (so the run is deterministic); `None`
/// when `stop` was set. Synchronous and pipelined: one batch per live actor (the first update
/// waits for `min_actors`), or those that arrived by the timeout. Asynchronous: a batch's
/// worth of transitions at most `max_lag` versions old. Every refusal is counted in `stats`;
/// accepted batches' curriculum states go into `curricula`.
fn gather_batches(
    intake: &Intake<'_>,
    round: Round,
    stop: &AtomicBool,
    stats: &mut StatsFile,
    curricula: &mut BTreeMap<u32, CurriculumState>,
    held: &mut Held,
) -> Result<Option<Vec<TrajectoryBatch>>, LearnerError> {
    let opts = intake.opts;
    let version = round.version;
    let per_actor = !matches!(opts.pacing, Pacing::Asynchronous { .. });
    let oldest = opts.pacing.oldest(version, round.restart);
    let fresh = |batch: &TrajectoryBatch| (oldest..=version).contains(&batch.policy_version);
    let shared = &intake.endpoints.shared;
    let mut got: BTreeMap<u32, TrajectoryBatch> = BTreeMap::new();
    let mut extra: Vec<TrajectoryBatch> = Vec::new();
    let mut accept = |batch: TrajectoryBatch,
                      stats: &mut StatsFile,
                      got: &mut BTreeMap<u32, TrajectoryBatch>,
                      extra: &mut Vec<TrajectoryBatch>| {
        stats.stats.accept(batch.actor_id);
        stats
            .stats
            .actor_report(batch.actor_id, &batch.weights_refused);
        if let Some(cs) = &batch.curriculum {
            curricula.insert(batch.actor_id, cs.clone());
        }
        if per_actor {
            got.insert(batch.actor_id, batch);
        } else {
            extra.push(batch);
        }
    };
    // Those held from the last round are checked again: one may have gone stale since.
    for (_, batch) in std::mem::take(&mut held.0) {
        if fresh(&batch) {
            accept(batch, stats, &mut got, &mut extra);
        } else {
            stats.stats.drop_stale(batch.actor_id);
        }
    }
    let deadline = Instant::now() + opts.batch_timeout;
    let mut last_log = Instant::now();
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let alive = shared.alive.lock().map(|a| a.clone()).unwrap_or_default();
        let transitions: usize = got.values().chain(&extra).map(TrajectoryBatch::len).sum();
        let needed = if round.first {
            opts.min_actors.max(1)
        } else {
            1
        };
        let complete = if per_actor {
            got.len() >= needed && alive.iter().all(|a| got.contains_key(a))
        } else {
            transitions >= intake.want
        };
        if complete {
            break;
        }
        if Instant::now() > deadline && !got.is_empty() {
            let missing: Vec<&u32> = alive.iter().filter(|a| !got.contains_key(a)).collect();
            tracing::warn!(
                ?missing,
                "batch timeout: updating with the batches that arrived"
            );
            break;
        }
        stats.save_if_due();
        if last_log.elapsed() > Duration::from_secs(10) {
            tracing::info!(
                version,
                alive = alive.len(),
                received = got.len(),
                "waiting for trajectories on {}",
                intake.keys.all_trajectories()
            );
            last_log = Instant::now();
        }
        let waited = profile::span(Phase::Wait);
        let received = intake
            .endpoints
            .trajectories
            .recv_timeout(Duration::from_millis(100));
        drop(waited);
        let _time = profile::span(Phase::Decode);
        let sample = match received {
            Ok(Some(s)) => s,
            Ok(None) => continue,
            Err(e) => return Err(LearnerError::zenoh("receiving trajectories")(e)),
        };
        let key = sample.key_expr().as_str();
        // The sender is the key's last chunk, which `P/trajectories/*` matches.
        let sender = key.rsplit('/').next().unwrap_or(key).to_string();
        let batch = match wire::decode(&sample.payload().to_bytes()) {
            Ok(Message::Trajectory(b)) => *b,
            Ok(other) => {
                let detail = format!("a {} message on {key}", other.kind());
                stats.refuse(&sender, "wrong_kind", &detail);
                continue;
            }
            Err(e) => {
                stats.refuse(&sender, e.reason(), &e);
                continue;
            }
        };
        if let Err((reason, detail)) = check_batch(intake, &batch, &sender) {
            stats.refuse(&sender, reason, &detail);
            continue;
        }
        if !fresh(&batch) {
            stats.stats.drop_stale(batch.actor_id);
            tracing::debug!(
                actor = batch.actor_id,
                version = batch.policy_version,
                "dropped a stale batch"
            );
            continue;
        }
        if per_actor && let Some(first) = got.get(&batch.actor_id) {
            // Pipelined, an actor's next batch (on a version at least its first's) may come
            // before the other actors' batches of this round; otherwise an actor sends one
            // batch per version, and a second is not its own.
            let early = opts.pacing == Pacing::Pipelined
                && batch.policy_version >= first.policy_version
                && !held.0.contains_key(&batch.actor_id);
            if early {
                held.0.insert(batch.actor_id, batch);
            } else {
                let detail = format!("a second batch for version {}", batch.policy_version);
                stats.refuse(&sender, "duplicate", &detail);
            }
            continue;
        }
        accept(batch, stats, &mut got, &mut extra);
    }
    Ok(Some(got.into_values().chain(extra).collect()))
}

/// The metrics row of update `update` (`collected` transitions): its episodes, evaluation and
/// PPO statistics.
fn metrics_row(
    update: u64,
    step: u64,
    collected: u64,
    seconds: f64,
    took: Duration,
    batches: &[TrajectoryBatch],
    result: &crate::ppo::UpdateStats,
) -> Row {
    let episodes: Vec<&proto::EpisodeStats> = batches.iter().flat_map(|b| &b.episodes).collect();
    let k = episodes.len().max(1) as f64;
    let evals: Vec<proto::EvalSummary> = batches.iter().filter_map(|b| b.eval).collect();
    let transitions: usize = batches.iter().map(|b| b.eps_allowed.len()).sum();
    let allowed: usize = batches
        .iter()
        .flat_map(|b| &b.eps_allowed)
        .filter(|&&a| a)
        .count();
    let taken: usize = batches
        .iter()
        .flat_map(|b| &b.took_eps)
        .filter(|&&t| t)
        .count();
    // Each actor evaluates the same templates: the figures are their means.
    let mean = |f: &dyn Fn(&proto::EvalSummary) -> Option<f64>| {
        let v: Vec<f64> = evals.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    Row {
        update,
        step,
        seconds,
        steps_per_second: collected as f64 / took.as_secs_f64().max(1e-9),
        episodes: episodes.len(),
        success_rate: episodes.iter().filter(|e| e.success).count() as f64 / k,
        mean_return: episodes.iter().map(|e| f64::from(e.ret)).sum::<f64>() / k,
        mean_length: episodes.iter().map(|e| f64::from(e.length)).sum::<f64>() / k,
        stage: batches
            .iter()
            .map(|b| b.stage as usize + 1)
            .min()
            .unwrap_or(1),
        policy_loss: f64::from(result.policy_loss),
        value_loss: f64::from(result.value_loss),
        entropy: f64::from(result.entropy),
        approx_kl: f64::from(result.approx_kl),
        clip_fraction: f64::from(result.clip_fraction),
        grad_norm: f64::from(result.grad_norm),
        explained_variance: f64::from(result.explained_variance),
        eval_success: mean(&|e| Some(e.success)),
        eval_length: mean(&|e| Some(e.length)),
        eval_success_unseen: mean(&|e| e.unseen_success),
        eval_length_unseen: mean(&|e| e.unseen_length),
        eps_allowed: Some(allowed as f64 / transitions.max(1) as f64),
        eps_taken: (allowed > 0).then(|| taken as f64 / allowed as f64),
    }
}

fn write_run_files(opts: &LearnerOptions, net: &policy::NetConfig) -> Result<(), LearnerError> {
    let write = |name: &str, text: String| {
        let path = opts.run.out.join(name);
        std::fs::write(&path, text).map_err(LearnerError::io("writing", &path))
    };
    let config = toml::to_string(&opts.run.config)
        .map_err(|e| LearnerError::Config(format!("serialising the configuration: {e}")))?;
    write("config.toml", config)?;
    let mut run_info = serde_json::json!({
        "env": opts.run.env.name(),
        "method": opts.run.method.name(),
        "seed": opts.run.seed,
        "props": format!("{:?}", opts.run.props).to_lowercase(),
    });
    if let Some(n) = opts.run.rgb_grid {
        run_info["rgb_grid"] = n.into();
    }
    if let Some(path) = &opts.run.init_weights {
        run_info["init_weights"] = path.display().to_string().into();
    } else if opts.run.resume {
        // A resumed warm start still says where it started.
        match crate::run_dir::run_info(&opts.run.out) {
            Ok(earlier) => {
                if let Some(from) = earlier.get("init_weights") {
                    run_info["init_weights"] = from.clone();
                }
            }
            Err(e) => tracing::warn!("resuming without the earlier run.json ({e})"),
        }
    }
    write("run.json", run_info.to_string())?;
    let net = serde_json::to_string_pretty(net)
        .map_err(|e| LearnerError::Config(format!("serialising the network: {e}")))?;
    write("net.json", net)
}

fn save(
    opts: &LearnerOptions,
    ppo: &Ppo,
    update: u64,
    step: u64,
    elapsed: f64,
    curricula: &BTreeMap<u32, CurriculumState>,
) -> Result<(), LearnerError> {
    let state = TrainState {
        env: opts.run.env.name().to_string(),
        method: opts.run.method.name().to_string(),
        seed: opts.run.seed,
        update,
        step,
        version: ppo.version,
        elapsed_seconds: elapsed,
        ppo_rng: ppo.rng().clone(),
        curricula: curricula.clone(),
        config: opts.run.config.clone(),
        props: format!("{:?}", opts.run.props).to_lowercase(),
        rgb_grid: opts.run.rgb_grid,
    };
    checkpoint::save(
        &opts.run.out,
        &Checkpoint {
            state,
            weights: ppo.weights(),
            optimizer: ppo.optimizer_state().map_err(LearnerError::Checkpoint)?,
        },
    )
    .map_err(LearnerError::Checkpoint)
}

/// Whether a decoded batch may count, or the reason and detail of its refusal: its key and body
/// name the same actor, a live one, and it fits this environment and curriculum.
fn check_batch(
    intake: &Intake<'_>,
    batch: &TrajectoryBatch,
    sender: &str,
) -> Result<(), (&'static str, String)> {
    let (session, keys, shared) = (intake.session, intake.keys, &*intake.endpoints.shared);
    if Keys::actor_of(sender) != Some(batch.actor_id) {
        return Err((
            "key_mismatch",
            format!(
                "the key names actor {}, the batch actor {}",
                proto::rejections::label(sender),
                batch.actor_id
            ),
        ));
    }
    if !is_alive(session, keys, shared, batch.actor_id) {
        return Err((
            "unknown_actor",
            format!("actor {} has no liveliness token", batch.actor_id),
        ));
    }
    batch
        .validate_for(&intake.limits)
        .map_err(|e| ("invalid", e))?;
    if let Some(st) = &batch.curriculum {
        st.check(intake.curriculum.stages.len(), intake.curriculum.window)
            .map_err(|e| ("invalid", format!("curriculum state: {e}")))?;
    }
    Ok(())
}

/// Whether `actor` holds a liveliness token. The subscriber's set can lag behind an actor
/// that has just started, so an id not in it is looked up once before it counts as unknown.
fn is_alive(session: &zenoh::Session, keys: &Keys, shared: &Shared, actor: u32) -> bool {
    if shared.alive.lock().is_ok_and(|a| a.contains(&actor)) {
        return true;
    }
    let Ok(replies) = session
        .liveliness()
        .get(keys.actor_alive(actor))
        .timeout(Duration::from_millis(500))
        .wait()
    else {
        return false;
    };
    let found = replies.recv().is_ok_and(|r| r.result().is_ok());
    if found && let Ok(mut alive) = shared.alive.lock() {
        alive.insert(actor);
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ε columns: allowed over every transition of the update, taken over the allowed
    /// ones, both summed over the actors' batches; taken is empty where none was allowed.
    #[test]
    fn the_metrics_row_counts_eps_over_the_batches() {
        let batch = |allowed: [bool; 4], took: [bool; 4]| TrajectoryBatch {
            eps_allowed: allowed.to_vec(),
            took_eps: took.to_vec(),
            ..TrajectoryBatch::default()
        };
        let row = |batches: &[TrajectoryBatch]| {
            let stats = crate::ppo::UpdateStats::default();
            metrics_row(1, 8, 8, 1.0, Duration::from_secs(1), batches, &stats)
        };
        let (t, f) = (true, false);
        let r = row(&[
            batch([t, t, f, f], [t, f, f, f]),
            batch([t, f, f, f], [t, f, f, f]),
        ]);
        assert_eq!(
            (r.eps_allowed, r.eps_taken),
            (Some(3.0 / 8.0), Some(2.0 / 3.0))
        );
        let r = row(&[batch([f; 4], [f; 4])]);
        assert_eq!((r.eps_allowed, r.eps_taken), (Some(0.0), None));
    }

    /// The oldest version each pacing takes, against its definition: synchronous only the
    /// current; pipelined the previous, but never one before the restart; asynchronous
    /// `max_lag` back.
    #[test]
    fn each_pacing_takes_the_versions_it_defines() {
        for restart in 0..6u64 {
            for version in restart..restart + 6 {
                assert_eq!(Pacing::Synchronous.oldest(version, restart), version);
                let pipelined = Pacing::Pipelined.oldest(version, restart);
                assert_eq!(
                    pipelined,
                    if version > restart {
                        version - 1
                    } else {
                        version
                    }
                );
                for max_lag in 0..4 {
                    let lag = Pacing::Asynchronous { max_lag }.oldest(version, restart);
                    assert_eq!(lag, version.saturating_sub(max_lag));
                }
            }
        }
        assert_eq!(Pacing::with_max_lag(0), Pacing::Synchronous);
        assert_eq!(Pacing::with_max_lag(3), Pacing::Asynchronous { max_lag: 3 });
    }

    #[test]
    fn one_unfit_curriculum_state_drops_alone() {
        let env = actor::EnvKind::Xyz;
        let good = actor::Curriculum::paper(env, 1).state();
        let mut bad = good.clone();
        bad.stage = 99;
        let states = BTreeMap::from([(0, bad), (1, good.clone()), (2, good.clone())]);
        let kept = checked_curricula(states, &CurriculumConfig::paper(env));
        assert_eq!(kept, BTreeMap::from([(1, good.clone()), (2, good)]));
    }
}
