//! The training loop: actors collect, the learner updates, weights go back, repeat.
//!
//! Synchronous PPO: every update uses batches collected with the current weights version.
//! Metrics go to `RUN/metrics.csv`, TensorBoard events and `RUN/curves.png`; checkpoints to
//! `RUN/checkpoint/` (see [`crate::checkpoint`]); the final weights to
//! `RUN/final.safetensors`.

use std::path::PathBuf;
use std::time::Instant;

use actor::collector::Collector;
use actor::{Curriculum, EnvConfig, EnvKind, PropSetConfig, PropSetKind};
use indicatif::{ProgressBar, ProgressStyle};
use policy::Method;
use proto::TrajectoryBatch;

use crate::checkpoint::{self, Checkpoint, TrainState};
use crate::config::TrainConfig;
use crate::metrics::{MetricsLog, Row, plot};
use crate::ppo::Ppo;
use crate::setup::net_config;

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
    pub props: PropSetKind,
    pub progress: bool,
    /// Evaluate on the reach-avoid templates every this many updates (0: never).
    pub eval_every: usize,
    pub eval_episodes: usize,
}

/// The outcome of a run.
#[derive(Clone, Debug)]
pub struct TrainSummary {
    pub updates: u64,
    pub steps: u64,
    pub seconds: f64,
    pub history: Vec<Row>,
}

/// Environment configuration for training on a proposition set.
pub fn env_config(env: EnvKind, props: PropSetKind, seed: u64) -> EnvConfig {
    let mut c = EnvConfig::new(env);
    c.props = PropSetConfig {
        kind: props,
        fixed: None,
        seed,
    };
    c
}

/// The seed of actor `a`'s environments after update `update` (a checkpoint boundary).
fn actor_seed(seed: u64, update: u64, a: usize) -> u64 {
    seed.wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ update.wrapping_mul(0xbf58_476d_1ce4_e5b9)
        ^ (a as u64 + 1).wrapping_mul(0x94d0_49bb_1331_11eb)
}

fn make_actors(opts: &TrainOptions, update: u64, curricula: Vec<Curriculum>) -> Vec<Collector> {
    let c = &opts.config;
    let n_actors = c.num_actors.max(1);
    let net = net_config(opts.env, opts.method, c.paper_networks);
    let mut env = env_config(opts.env, opts.props, opts.seed);
    env.max_steps = Some(c.ppo.max_episode_length);
    curricula
        .into_iter()
        .enumerate()
        .map(|(a, cur)| {
            // Environments split evenly, the first actors taking the remainder.
            let n = c.ppo.num_envs / n_actors + usize::from(a < c.ppo.num_envs % n_actors);
            Collector::new(
                &env,
                cur,
                net.clone(),
                n.max(1),
                actor_seed(opts.seed, update, a),
                a as u32,
            )
        })
        .collect()
}

/// Runs training to `config.ppo.total_steps`.
pub fn train(opts: &TrainOptions) -> Result<TrainSummary, String> {
    let c = &opts.config;
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| format!("creating {}: {e}", opts.out.display()))?;
    let net = net_config(opts.env, opts.method, c.paper_networks);
    let mut ppo = Ppo::new(c.ppo.clone(), net.clone(), opts.seed);
    let n_actors = c.num_actors.max(1);
    let (mut update, mut step, mut elapsed, curricula) = if opts.resume {
        let ck = checkpoint::load(&opts.out)?;
        if ck.state.env != opts.env.name() || ck.state.method != opts.method.name() {
            return Err(format!(
                "checkpoint in {} is {} on {}, not {} on {}",
                opts.out.display(),
                ck.state.method,
                ck.state.env,
                opts.method,
                opts.env
            ));
        }
        ppo.load_weights(&ck.weights).map_err(|e| e.to_string())?;
        ppo.load_optimizer_state(&ck.optimizer)?;
        ppo.set_rng(ck.state.ppo_rng.clone());
        let configs = actor::CurriculumConfig::paper(opts.env);
        let curricula = ck
            .state
            .curricula
            .iter()
            .map(|s| Curriculum::from_state(configs.clone(), s.clone()).map_err(|e| e.to_string()))
            .collect::<Result<Vec<_>, _>>()?;
        tracing::info!(update = ck.state.update, version = ppo.version, "resuming");
        (
            ck.state.update,
            ck.state.step,
            ck.state.elapsed_seconds,
            curricula,
        )
    } else {
        let curricula = (0..n_actors)
            .map(|a| Curriculum::paper(opts.env, opts.seed.wrapping_add(1000 + a as u64)))
            .collect();
        (0, 0, 0.0, curricula)
    };
    std::fs::write(
        opts.out.join("config.toml"),
        toml::to_string(c).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    let run_info = serde_json::json!({
        "env": opts.env.name(),
        "method": opts.method.name(),
        "seed": opts.seed,
        "props": format!("{:?}", opts.props).to_lowercase(),
    });
    std::fs::write(opts.out.join("run.json"), run_info.to_string()).map_err(|e| e.to_string())?;
    std::fs::write(
        opts.out.join("net.json"),
        serde_json::to_string_pretty(&net).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    let mut actors = make_actors(opts, update, curricula);
    let mut log = MetricsLog::open(&opts.out, opts.resume).map_err(|e| e.to_string())?;

    let total = c.ppo.total_steps;
    let bar = if opts.progress {
        let b = ProgressBar::new(total);
        b.set_style(
            ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} steps  {msg}")
                .map_err(|e| e.to_string())?
                .progress_chars("=> "),
        );
        b.set_position(step);
        b
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let per_update = c.ppo.batch_size() as u64;
    while step < total {
        let t0 = Instant::now();
        // Actors collect with the current weights.
        let weights = ppo.weights();
        let mut batches: Vec<TrajectoryBatch> = Vec::with_capacity(actors.len());
        for a in &mut actors {
            a.load_weights(&weights).map_err(|e| e.to_string())?;
            batches.push(a.collect(c.ppo.num_steps));
        }
        // The learner updates.
        let stats = ppo.update(&batches);
        update += 1;
        step += per_update;

        let episodes: Vec<&proto::EpisodeStats> =
            batches.iter().flat_map(|b| &b.episodes).collect();
        let k = episodes.len().max(1) as f64;
        let dt = t0.elapsed().as_secs_f64();
        let row = Row {
            update,
            step,
            seconds: elapsed + start.elapsed().as_secs_f64(),
            steps_per_second: per_update as f64 / dt,
            episodes: episodes.len(),
            success_rate: episodes.iter().filter(|e| e.success).count() as f64 / k,
            mean_return: episodes.iter().map(|e| f64::from(e.ret)).sum::<f64>() / k,
            mean_length: episodes.iter().map(|e| f64::from(e.length)).sum::<f64>() / k,
            stage: actors
                .iter()
                .map(|a| a.curriculum().stage() + 1)
                .min()
                .unwrap_or(1),
            policy_loss: f64::from(stats.policy_loss),
            value_loss: f64::from(stats.value_loss),
            entropy: f64::from(stats.entropy),
            approx_kl: f64::from(stats.approx_kl),
            clip_fraction: f64::from(stats.clip_fraction),
            grad_norm: f64::from(stats.grad_norm),
            explained_variance: f64::from(stats.explained_variance),
            eval_success: None,
        };
        let row = if opts.eval_every > 0 && update % opts.eval_every as u64 == 0 {
            let weights = ppo.weights();
            let eval = crate::eval::reach_avoid_success(
                opts.env,
                &net,
                &weights,
                opts.eval_episodes,
                opts.seed ^ update,
            );
            Row {
                eval_success: eval.ok(),
                ..row
            }
        } else {
            row
        };
        bar.set_position(step.min(total));
        bar.set_message(format!(
            "{:.0} steps/s  success {:.2}  stage {}/{}{}",
            row.steps_per_second,
            row.success_rate,
            row.stage,
            actors.first().map_or(1, |a| a.curriculum().num_stages()),
            row.eval_success
                .map_or(String::new(), |e| format!("  eval {e:.2}"))
        ));
        tracing::debug!(?stats, "update");
        log.push(row).map_err(|e| e.to_string())?;

        if c.checkpoint_every > 0 && update % c.checkpoint_every as u64 == 0 && step < total {
            let state = TrainState {
                env: opts.env.name().to_string(),
                method: opts.method.name().to_string(),
                seed: opts.seed,
                update,
                step,
                version: ppo.version,
                elapsed_seconds: elapsed + start.elapsed().as_secs_f64(),
                ppo_rng: ppo.rng().clone(),
                curricula: actors
                    .iter()
                    .map(|a| a.curriculum().state().clone())
                    .collect(),
                config: c.clone(),
                props: format!("{:?}", opts.props).to_lowercase(),
            };
            checkpoint::save(
                &opts.out,
                &Checkpoint {
                    state,
                    weights: ppo.weights(),
                    optimizer: ppo.optimizer_state()?,
                },
            )?;
            // Episodes restart at the boundary, as they will after a resume.
            let curricula = actors.iter().map(|a| a.curriculum().clone()).collect();
            actors = make_actors(opts, update, curricula);
        }
    }
    bar.finish();
    elapsed += start.elapsed().as_secs_f64();
    std::fs::write(opts.out.join("final.safetensors"), ppo.weights()).map_err(|e| e.to_string())?;
    if let Err(e) = plot(
        &log.history,
        &format!("{} on {}", opts.method, opts.env),
        &opts.out.join("curves.png"),
    ) {
        tracing::warn!("learning curves not drawn: {e}");
    }
    Ok(TrainSummary {
        updates: update,
        steps: step,
        seconds: elapsed,
        history: log.history.clone(),
    })
}
