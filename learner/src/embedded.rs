//! The embedded default: automaton service, learner and N actors in one process, over one
//! zenoh session. It is the same code as the distributed run ([`crate::training`],
//! `actor::service`, `automaton_service::service`); only the session is shared instead of
//! connected.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use actor::service::{ActorConfig, Pacing, run_actor};
use actor::{CurriculumConfig, EnvConfig, EnvKind, PropSetConfig, PropSetKind};
use policy::Method;
use transport::{ConnectArgs, Keys};

use crate::config::TrainConfig;
use crate::error::LearnerError;
pub use crate::training::TrainSummary;
use crate::training::{self, LearnerOptions, run_learner};

/// What to train and where.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    pub env: EnvKind,
    pub method: Method,
    pub seed: u64,
    pub out: PathBuf,
    pub config: TrainConfig,
    /// Continue from `out`'s checkpoint.
    pub resume: bool,
    /// A fresh run (not a resume) whose network starts from these weights (a `.safetensors`
    /// file of a run with the same network) instead of a random initialisation; the optimizer,
    /// counters and curricula start afresh.
    pub init_weights: Option<PathBuf>,
    pub props: PropSetKind,
    pub progress: bool,
    /// Evaluate on the reach-avoid templates every this many updates (0: never).
    pub eval_every: usize,
    pub eval_episodes: usize,
    /// Those evaluations also run on the unseen propositions (the paper's Figure 3).
    pub eval_unseen: bool,
    /// The planning rules those evaluations follow beyond the paper's.
    pub eval_rules: actor::evaluate::EvalRules,
    /// RGBZoneEnv: train on the `n × n × n` colour grid (`actor::propsets::rgb_grid`) instead
    /// of 11³, the number-of-propositions ablation; unseen is its interleaved grid.
    pub rgb_grid: Option<usize>,
}

/// Environment configuration for training on a proposition set.
pub fn env_config(env: EnvKind, props: PropSetKind, seed: u64) -> EnvConfig {
    let mut c = EnvConfig::new(env);
    c.props = PropSetConfig {
        kind: props,
        fixed: None,
        seed,
        grid: None,
    };
    c
}

/// Actor `a`'s share of `num_envs` environments split over `actors` (the first take the
/// remainder).
pub fn envs_of(num_envs: usize, actors: usize, a: usize) -> usize {
    (num_envs / actors + usize::from(a < num_envs % actors)).max(1)
}

/// The configuration of embedded actor `a`.
pub fn actor_config(opts: &TrainOptions, curriculum: &CurriculumConfig, a: usize) -> ActorConfig {
    let c = &opts.config;
    let actors = c.num_actors.max(1);
    let mut env = env_config(opts.env, opts.props, opts.seed);
    env.max_steps = Some(c.ppo.max_episode_length);
    env.props.grid = opts.rgb_grid;
    ActorConfig {
        id: a as u32,
        env,
        curriculum: curriculum.clone(),
        num_envs: envs_of(c.ppo.num_envs, actors, a),
        num_steps: c.ppo.num_steps,
        seed: opts.seed,
        pacing: if c.pipeline {
            Pacing::Pipelined
        } else {
            Pacing::Synchronous
        },
        eval_episodes: opts.eval_episodes,
        eval_unseen: opts.eval_unseen,
        eval_rules: opts.eval_rules,
    }
}

/// Trains in one process: opens an isolated zenoh session and runs the automaton service,
/// `num_actors` actor threads and the learner on it.
pub fn train(opts: &TrainOptions) -> Result<TrainSummary, LearnerError> {
    let curriculum = opts
        .config
        .curriculum(opts.env)
        .map_err(LearnerError::Config)?;
    let session = transport::open(&ConnectArgs::default())?;
    let keys = Keys::new(transport::keys::DEFAULT_PREFIX);
    let stop = Arc::new(AtomicBool::new(false));
    let service = automaton_service::service::AutomatonService::start(
        &session,
        &keys,
        automaton_service::service::ServiceConfig::default(),
    )?;
    let actors = opts.config.num_actors.max(1);
    let mut handles = Vec::with_capacity(actors);
    for a in 0..actors {
        let (session, keys, stop, cfg) = (
            session.clone(),
            keys.clone(),
            stop.clone(),
            actor_config(opts, &curriculum, a),
        );
        handles.push(
            std::thread::Builder::new()
                .name(format!("actor-{a}"))
                .spawn(move || run_actor(&session, &keys, &cfg, &stop))
                .map_err(|source| LearnerError::ActorThread { actor: a, source })?,
        );
    }
    let learner = LearnerOptions {
        run: opts.clone(),
        pacing: if opts.config.pipeline {
            training::Pacing::Pipelined
        } else {
            training::Pacing::Synchronous
        },
        batch_timeout: Duration::from_secs(600),
        min_actors: actors,
    };
    let learner_stop = crate::signals::stop_flag();
    let result = run_learner(&session, &keys, &learner, &learner_stop);
    stop.store(true, Ordering::Relaxed);
    for h in handles {
        match h.join() {
            Ok(Ok(_)) => {}
            Ok(Err(e)) => tracing::warn!("actor ended with an error: {e}"),
            Err(_) => tracing::error!("an actor thread panicked"),
        }
    }
    drop(service);
    result
}
