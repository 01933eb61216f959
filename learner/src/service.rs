//! The learner as a service: trajectories in, versioned weights out, over zenoh.
//!
//! The learner publishes weights on `P/weights` (congestion control Block) and answers
//! `P/weights/latest` for actors that start late or lost track; it tracks live actors by
//! their liveliness tokens (`P/actors/*`) and gathers their batches from
//! `P/trajectories/*`.
//!
//! - **Synchronous** (default): an update uses one batch per live actor, all collected with
//!   the current weights version. Batches of other versions are dropped and counted. An actor
//!   that dies (its token disappears) is no longer waited for, and a timeout bounds the wait
//!   for one that hangs: the update goes on with the batches that arrived.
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

use actor::{CurriculumConfig, CurriculumState, Env};
use indicatif::{ProgressBar, ProgressStyle};
use proto::wire::{self, Message, Reseed, Weights};
use proto::{BatchLimits, TrajectoryBatch};
use rand::RngCore;
use transport::zenoh::Wait;
use transport::{Keys, Reliable, zenoh};

use crate::checkpoint::{self, Checkpoint, TrainState};
use crate::metrics::{MetricsLog, ResumePoint, Row, plot};
use crate::ppo::Ppo;
use crate::setup::net_config_sized;
use crate::stats::LearnerStats;
use proto::profile::{self, Phase};

/// What to train and how to coordinate.
#[derive(Clone, Debug)]
pub struct LearnerOptions {
    /// The run: environment, method, seed, directory, configuration, evaluation.
    pub run: crate::train::TrainOptions,
    /// Accept batches up to this many versions old (0: synchronous).
    pub max_lag: u64,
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
/// checkpoints).
pub fn run_learner(
    session: &zenoh::Session,
    keys: &Keys,
    opts: &LearnerOptions,
    stop: &AtomicBool,
) -> Result<TrainSummary, String> {
    let c = &opts.run.config;
    std::fs::create_dir_all(&opts.run.out)
        .map_err(|e| format!("creating {}: {e}", opts.run.out.display()))?;
    let mut net = net_config_sized(opts.run.env, opts.run.method, c.sizes(opts.run.env)?);
    net.std_head = c.std_head;
    let mut ppo = Ppo::new(c.ppo.clone(), net.clone(), opts.run.seed);
    let mut curricula: BTreeMap<u32, String> = BTreeMap::new();
    let (mut update, mut step, mut elapsed) = (0u64, 0u64, 0.0f64);
    // Actors restart their episodes at checkpoint boundaries; a resume restarts at the last.
    let mut reseed: Option<Reseed> = Some(Reseed {
        epoch: 0,
        curricula: Vec::new(),
    });
    if opts.run.resume {
        let ck = checkpoint::load(&opts.run.out)?;
        if ck.state.env != opts.run.env.name() || ck.state.method != opts.run.method.name() {
            return Err(format!(
                "checkpoint in {} is {} on {}, not {} on {}",
                opts.run.out.display(),
                ck.state.method,
                ck.state.env,
                opts.run.method,
                opts.run.env
            ));
        }
        ppo.load_weights(&ck.weights).map_err(|e| e.to_string())?;
        ppo.load_optimizer_state(&ck.optimizer)?;
        ppo.set_rng(ck.state.ppo_rng.clone());
        update = ck.state.update;
        step = ck.state.step;
        elapsed = ck.state.elapsed_seconds;
        for (i, s) in ck.state.curricula.iter().enumerate() {
            if let Ok(json) = serde_json::to_string(s) {
                curricula.insert(i as u32, json);
            }
        }
        reseed = Some(Reseed {
            epoch: update,
            curricula: curricula.iter().map(|(a, s)| (*a, s.clone())).collect(),
        });
        tracing::info!(update, version = ppo.version, "resuming from checkpoint");
    }
    let first_update = update;
    write_run_files(opts, &net)?;
    let resume_at = opts.run.resume.then_some(ResumePoint { update, step });
    let mut log = MetricsLog::open(&opts.run.out, resume_at).map_err(|e| e.to_string())?;
    let mut stats = if opts.run.resume {
        LearnerStats::load(&opts.run.out)
    } else {
        LearnerStats::default()
    };
    (stats.updates, stats.steps, stats.version) = (update, step, ppo.version);
    stats.interrupted = false;
    let curriculum = CurriculumConfig::paper(opts.run.env);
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

    // zenoh: weights out, trajectories and liveliness in.
    let instance = rand::rng().next_u64();
    let _token = session
        .liveliness()
        .declare_token(keys.learner_alive())
        .wait()
        .map_err(|e| format!("declaring learner liveliness: {e}"))?;
    let weights_pub = Reliable::declare(session, keys.weights())
        .map_err(|e| format!("weights publisher: {e}"))?;
    let shared = Arc::new(Shared {
        latest: Mutex::new(Vec::new()),
        alive: Mutex::new(BTreeSet::new()),
    });
    let s2 = shared.clone();
    let _latest = session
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
        .map_err(|e| format!("weights queryable: {e}"))?;
    let s3 = shared.clone();
    let _alive_sub = session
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
        .map_err(|e| format!("actor liveliness subscriber: {e}"))?;
    let traj = session
        .declare_subscriber(keys.all_trajectories())
        .wait()
        .map_err(|e| format!("trajectory subscriber: {e}"))?;
    // Stats are written after every update and, while refusals come in, once a second.
    let mut stats_dirty = false;
    let mut stats_saved = Instant::now();

    let publish = |ppo: &Ppo, reseed: Option<Reseed>, evaluate: bool| -> Result<(), String> {
        let _time = profile::span(Phase::Publish);
        let msg = Message::Weights(Weights {
            version: ppo.version,
            instance,
            safetensors: ppo.weights(),
            reseed,
            evaluate,
        });
        let bytes = wire::encode(&msg);
        if let Ok(mut l) = shared.latest.lock() {
            *l = bytes.clone();
        }
        weights_pub
            .put(bytes)
            .map_err(|e| format!("publishing weights: {e}"))
    };

    let total = c.ppo.total_steps;
    let bar = progress_bar(opts.run.progress, total, step);
    let start = Instant::now();
    let want = c.ppo.batch_size();
    publish(&ppo, reseed.take(), false)?;
    // The weights under evaluation, kept until their results arrive so the best are saved.
    let mut evaluating: Option<(u64, u64, Vec<u8>)> = None;
    let mut best = checkpoint::best_eval(&opts.run.out);
    let mut interrupted = false;
    let mut first = true;
    while step < total {
        let t0 = Instant::now();
        // Gather this update's batches.
        let mut got: BTreeMap<u32, TrajectoryBatch> = BTreeMap::new();
        let mut extra: Vec<TrajectoryBatch> = Vec::new();
        let deadline = Instant::now() + opts.batch_timeout;
        let mut last_log = Instant::now();
        loop {
            if stop.load(Ordering::Relaxed) {
                interrupted = true;
                break;
            }
            let alive = shared.alive.lock().map(|a| a.clone()).unwrap_or_default();
            let transitions: usize = got.values().chain(&extra).map(TrajectoryBatch::len).sum();
            let needed = if first { opts.min_actors.max(1) } else { 1 };
            let complete = if opts.max_lag == 0 {
                got.len() >= needed && alive.iter().all(|a| got.contains_key(a))
            } else {
                transitions >= want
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
            if stats_dirty && stats_saved.elapsed() > Duration::from_secs(1) {
                save_stats(&stats, &opts.run.out);
                (stats_dirty, stats_saved) = (false, Instant::now());
            }
            if last_log.elapsed() > Duration::from_secs(10) {
                tracing::info!(
                    version = ppo.version,
                    alive = alive.len(),
                    received = got.len(),
                    "waiting for trajectories on {}",
                    keys.all_trajectories()
                );
                last_log = Instant::now();
            }
            let waited = profile::span(Phase::Wait);
            let received = traj.recv_timeout(Duration::from_millis(100));
            drop(waited);
            let _time = profile::span(Phase::Decode);
            let sample = match received {
                Ok(Some(s)) => s,
                Ok(None) => continue,
                Err(e) => return Err(format!("trajectory subscriber closed: {e}")),
            };
            let key = sample.key_expr().as_str();
            // The sender is the key's last chunk, which `P/trajectories/*` matches.
            let sender = key.rsplit('/').next().unwrap_or(key).to_string();
            let batch = match wire::decode(&sample.payload().to_bytes()) {
                Ok(Message::Trajectory(b)) => *b,
                Ok(other) => {
                    stats.refuse(
                        &sender,
                        "wrong_kind",
                        &format!("a {} message on {key}", other.kind()),
                    );
                    stats_dirty = true;
                    continue;
                }
                Err(e) => {
                    stats.refuse(&sender, e.reason(), &e);
                    stats_dirty = true;
                    continue;
                }
            };
            let refusal = check_batch(
                session,
                keys,
                &shared,
                &batch,
                &sender,
                &limits,
                &curriculum,
            );
            if let Err((reason, detail)) = refusal {
                stats.refuse(&sender, reason, &detail);
                stats_dirty = true;
                continue;
            }
            let fresh = batch.policy_version.saturating_add(opts.max_lag) >= ppo.version
                && batch.policy_version <= ppo.version;
            if !fresh {
                stats.stale += 1;
                tracing::debug!(
                    actor = batch.actor_id,
                    version = batch.policy_version,
                    "dropped a stale batch"
                );
                continue;
            }
            if opts.max_lag == 0 && got.contains_key(&batch.actor_id) {
                // A synchronous actor sends one batch per version: a second is not its own.
                stats.refuse(
                    &sender,
                    "duplicate",
                    &format!("a second batch for version {}", batch.policy_version),
                );
                stats_dirty = true;
                continue;
            }
            stats.accepted += 1;
            stats.actor_report(batch.actor_id, &batch.weights_refused);
            if let Some(cs) = &batch.curriculum {
                curricula.insert(batch.actor_id, cs.clone());
            }
            if opts.max_lag == 0 {
                got.insert(batch.actor_id, batch);
            } else {
                extra.push(batch);
            }
        }
        if interrupted {
            break;
        }
        first = false;
        let batches: Vec<TrajectoryBatch> = got.into_values().chain(extra).collect();
        let result = ppo.update(&batches);
        update += 1;
        let collected: u64 = batches.iter().map(|b| b.len() as u64).sum();
        step += collected;

        let episodes: Vec<&proto::EpisodeStats> =
            batches.iter().flat_map(|b| &b.episodes).collect();
        let k = episodes.len().max(1) as f64;
        let evals: Vec<f64> = batches.iter().filter_map(|b| b.eval_success).collect();
        let dt = t0.elapsed().as_secs_f64();
        let row = Row {
            update,
            step,
            seconds: elapsed + start.elapsed().as_secs_f64(),
            steps_per_second: collected as f64 / dt.max(1e-9),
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
            eval_success: (!evals.is_empty())
                .then(|| evals.iter().sum::<f64>() / evals.len() as f64),
        };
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
            && let Some((version, at_step, weights)) = evaluating.take()
            && best.is_none_or(|b| success > b)
        {
            checkpoint::save_best(&opts.run.out, &weights, version, at_step, success)?;
            best = Some(success);
        }
        let bookkeeping = profile::span(Phase::Bookkeeping);
        log.push(row).map_err(|e| e.to_string())?;
        stats.skipped_minibatches += result.skipped as u64;
        (stats.updates, stats.steps, stats.version) = (update, step, ppo.version);
        save_stats(&stats, &opts.run.out);
        (stats_dirty, stats_saved) = (false, Instant::now());

        let boundary =
            c.checkpoint_every > 0 && update % c.checkpoint_every as u64 == 0 && step < total;
        if boundary {
            save(
                opts,
                &ppo,
                update,
                step,
                elapsed + start.elapsed().as_secs_f64(),
                &curricula,
            )?;
            reseed = Some(Reseed {
                epoch: update,
                curricula: curricula.iter().map(|(a, s)| (*a, s.clone())).collect(),
            });
        }
        if step < total {
            // Evaluation results come back with the next batches.
            let evaluate = opts.run.eval_every > 0 && update % opts.run.eval_every as u64 == 0;
            if evaluate {
                evaluating = Some((ppo.version, step, ppo.weights()));
            }
            drop(bookkeeping);
            publish(&ppo, reseed.take(), evaluate)?;
        }
    }
    bar.finish();
    let secs = elapsed + start.elapsed().as_secs_f64();
    // A checkpoint either way, so a finished run can be trained further with `--resume` and a
    // larger `--steps`.
    if interrupted {
        tracing::info!(update, "stopping: writing a checkpoint");
    } else {
        std::fs::write(checkpoint::final_path(&opts.run.out), ppo.weights())
            .map_err(|e| e.to_string())?;
    }
    save(opts, &ppo, update, step, secs, &curricula)?;
    if let Err(e) = plot(
        &log.history,
        &format!("{} on {}", opts.run.method, opts.run.env),
        &opts.run.out.join("curves.png"),
    ) {
        tracing::warn!("learning curves not drawn: {e}");
    }
    (stats.updates, stats.steps, stats.version) = (update, step, ppo.version);
    stats.interrupted = interrupted;
    save_stats(&stats, &opts.run.out);
    Ok(TrainSummary {
        iterations: update - first_update,
        updates: update,
        steps: step,
        seconds: secs,
        history: log.history.clone(),
        stale: stats.stale,
        rejected: stats.rejected,
        weights: if interrupted {
            checkpoint::weights_path(&opts.run.out)
        } else {
            checkpoint::final_path(&opts.run.out)
        },
    })
}

fn write_run_files(opts: &LearnerOptions, net: &policy::NetConfig) -> Result<(), String> {
    let err = |e: std::io::Error| e.to_string();
    std::fs::write(
        opts.run.out.join("config.toml"),
        toml::to_string(&opts.run.config).map_err(|e| e.to_string())?,
    )
    .map_err(err)?;
    let run_info = serde_json::json!({
        "env": opts.run.env.name(),
        "method": opts.run.method.name(),
        "seed": opts.run.seed,
        "props": format!("{:?}", opts.run.props).to_lowercase(),
    });
    std::fs::write(opts.run.out.join("run.json"), run_info.to_string()).map_err(err)?;
    std::fs::write(
        opts.run.out.join("net.json"),
        serde_json::to_string_pretty(net).map_err(|e| e.to_string())?,
    )
    .map_err(err)
}

fn save(
    opts: &LearnerOptions,
    ppo: &Ppo,
    update: u64,
    step: u64,
    elapsed: f64,
    curricula: &BTreeMap<u32, String>,
) -> Result<(), String> {
    // Curriculum states are indexed by actor id, 0, 1, ... up to the first missing one (whose
    // actors keep their own): the vector grows with the states there are, never with an id.
    let mut states: Vec<CurriculumState> = Vec::new();
    for a in 0u32.. {
        match curricula.get(&a).and_then(|s| serde_json::from_str(s).ok()) {
            Some(s) => states.push(s),
            None => break,
        }
    }
    let state = TrainState {
        env: opts.run.env.name().to_string(),
        method: opts.run.method.name().to_string(),
        seed: opts.run.seed,
        update,
        step,
        version: ppo.version,
        elapsed_seconds: elapsed,
        ppo_rng: ppo.rng().clone(),
        curricula: states,
        config: opts.run.config.clone(),
        props: format!("{:?}", opts.run.props).to_lowercase(),
    };
    checkpoint::save(
        &opts.run.out,
        &Checkpoint {
            state,
            weights: ppo.weights(),
            optimizer: ppo.optimizer_state()?,
        },
    )
}

fn save_stats(stats: &LearnerStats, run: &std::path::Path) {
    if let Err(e) = stats.save(run) {
        tracing::warn!("{e}");
    }
}

/// Whether a decoded batch may count, or the reason and detail of its refusal: its key and body
/// name the same actor, a live one, and it fits this environment and curriculum.
fn check_batch(
    session: &zenoh::Session,
    keys: &Keys,
    shared: &Shared,
    batch: &TrajectoryBatch,
    sender: &str,
    limits: &BatchLimits,
    curriculum: &CurriculumConfig,
) -> Result<(), (&'static str, String)> {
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
    batch.validate_for(limits).map_err(|e| ("invalid", e))?;
    if let Some(json) = &batch.curriculum {
        serde_json::from_str::<CurriculumState>(json)
            .map_err(|e| e.to_string())
            .and_then(|st| st.check(curriculum))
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
