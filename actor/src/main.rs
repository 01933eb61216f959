//! `actor`: inspect, render and benchmark the PlatoLTL environments.
//!
//! ```text
//! actor rollout --env E [--seed S] [--episodes K] [--task T] [--props train|unseen|continuous]
//!               [--fixed N] [--stage N] [--epsilon-prob P]     # JSON lines, one per step
//! actor render  --env E [--seed S] --out traj.png [--task T] [...]   # one episode to PNG
//! actor bench   [--env all|E] [--seconds 1.0] [--vec N]       # steps/s, one thread
//! actor curriculum [--env E]                                   # the curricula as TOML
//! actor bind --env E --template NAME [--seed S] [--count K]   # instantiate a template
//! ```
//! Logs go to stderr (`RUST_LOG`, default `warn`).

use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use actor::curriculum::{CurriculumConfig, CurriculumSpec};
use actor::env::{AnyEnv, Env, EnvConfig, EnvKind, EnvRng};
use actor::propsets::{PropSetConfig, PropSetKind};
use actor::random_episodes::{Rollout, TaskArg, parse_task_arg};
use actor::{bench, render};
use clap::{Args, Parser, Subcommand};
use rand::SeedableRng;

#[derive(Parser)]
#[command(
    name = "actor",
    version,
    about = "PlatoLTL environments: rollouts, rendering, benchmarks"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args, Clone)]
struct EpisodeArgs {
    /// Environment: rgb_zone, xyz, xyxy or fallout.
    #[arg(long)]
    env: EnvKind,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// An LTL formula, a template name, or a sequence (JSON or `seq: …`); default: a
    /// curriculum task.
    #[arg(long)]
    task: Option<String>,
    /// Proposition set: train, unseen or continuous.
    #[arg(long, default_value = "train")]
    props: PropSetKind,
    /// Train on this many fixed propositions (the ablation's sets).
    #[arg(long)]
    fixed: Option<usize>,
    /// RGBZoneEnv: the N × N × N colour grid and its interleaved unseen grid instead of the
    /// paper's 11³ and 10³.
    #[arg(long, value_name = "N", value_parser = rgb_grid_side)]
    rgb_grid: Option<usize>,
    /// Curriculum stage (1-based) for sampled tasks.
    #[arg(long, default_value_t = 1)]
    stage: usize,
    /// Probability that the random policy takes an allowed ε-action.
    #[arg(long, default_value_t = 0.05)]
    epsilon_prob: f64,
}

impl EpisodeArgs {
    fn config(&self) -> EnvConfig {
        EnvConfig {
            kind: self.env,
            props: PropSetConfig {
                kind: self.props,
                fixed: self.fixed,
                seed: self.seed,
                grid: self.rgb_grid,
            },
            max_steps: None,
            map_constraints: false,
        }
    }

    fn rollout(&self) -> Result<Rollout, String> {
        let config = self.config();
        let task = match &self.task {
            Some(t) => {
                let arg: TaskArg = parse_task_arg(t)?;
                Rollout::validate(&config, self.seed, &arg)?;
                Some(arg)
            }
            None => None,
        };
        Ok(Rollout::new(
            &config,
            self.seed,
            task,
            self.stage.saturating_sub(1),
            self.epsilon_prob,
        ))
    }
}

#[derive(Subcommand)]
enum Command {
    /// Print random-policy episodes as JSON lines, one per step.
    Rollout {
        #[command(flatten)]
        episode: EpisodeArgs,
        #[arg(long, default_value_t = 1)]
        episodes: usize,
    },
    /// Render a random-policy episode to PNG.
    Render {
        #[command(flatten)]
        episode: EpisodeArgs,
        #[arg(long)]
        out: PathBuf,
    },
    /// Environment steps per second on one thread, with random actions.
    Bench {
        /// An environment, or `all`.
        #[arg(long, default_value = "all")]
        env: String,
        /// Seconds per measurement.
        #[arg(long, default_value_t = 1.0)]
        seconds: f64,
        /// Also measure a vectorised env of this many slots with curriculum tasks (0: skip).
        #[arg(long, default_value_t = 64)]
        vec: usize,
    },
    /// Run as a service: weights from the learner in, trajectories out, over zenoh.
    Serve {
        #[command(flatten)]
        connect: transport::ConnectArgs,
        #[arg(long)]
        env: EnvKind,
        /// This actor's id (unique within the run).
        #[arg(long, default_value_t = 0)]
        id: u32,
        #[arg(long, default_value_t = 64)]
        num_envs: usize,
        /// Steps per environment per batch.
        #[arg(long, default_value_t = 256)]
        num_steps: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Train on continuous propositions (always for XYZ/XYXY).
        #[arg(long)]
        continuous: bool,
        #[arg(long)]
        max_episode_length: Option<usize>,
        /// Keep collecting with the newest weights instead of waiting for each version.
        #[arg(long = "async")]
        asynchronous: bool,
        /// Collect one batch ahead: the next rollout on the previous version while the learner
        /// updates (for `learner serve --pipelined`).
        #[arg(long, conflicts_with = "asynchronous")]
        pipelined: bool,
        /// Episodes per reach-avoid template when the learner asks for an evaluation.
        #[arg(long, default_value_t = 16)]
        eval_episodes: usize,
        /// Those evaluations also run on the unseen propositions.
        #[arg(long)]
        eval_unseen: bool,
        /// Those evaluations give FalloutWorld's automata the map's facts (`learner eval
        /// --map-constraints`; not the paper's rule).
        #[arg(long)]
        eval_map_constraints: bool,
        /// Those evaluations split disjunctive first reaches (`learner eval
        /// --split-disjunctions`; not the paper's rule).
        #[arg(long)]
        eval_split_disjunctions: bool,
        /// Those evaluations plan among the sequences whose reaches the curriculum trains
        /// (`learner eval --trained-reaches`; not the paper's rule).
        #[arg(long)]
        eval_trained_reaches: bool,
        /// RGBZoneEnv: collect on the N × N × N colour grid (`learner serve --rgb-grid N`).
        #[arg(long, value_name = "N", value_parser = rgb_grid_side)]
        rgb_grid: Option<usize>,
        /// Follow the `[curriculum]` table of this TOML file instead of the paper's curriculum
        /// (the run's training configuration, as `learner serve --train-config` reads it).
        #[arg(long, value_name = "FILE")]
        curriculum: Option<PathBuf>,
    },
    /// Print the training curricula (Table 5) as TOML.
    Curriculum {
        #[arg(long)]
        env: Option<EnvKind>,
    },
    /// RGBZoneEnv: the pursuit controller (it sees the layout and drives to the nearest zone
    /// of each next reach) on evaluation templates: the yardstick for episode lengths.
    Pursue {
        /// Templates: names (`ra1,phi7`) or a kind (`finite`, `reach_avoid`).
        #[arg(long, default_value = "reach_avoid")]
        specs: String,
        #[arg(long, default_value_t = 512)]
        episodes: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Proposition set: train, unseen or continuous.
        #[arg(long, default_value = "train")]
        props: PropSetKind,
    },
    /// Instantiate an evaluation template on random resets and print the bound formulae.
    Bind {
        #[arg(long)]
        env: EnvKind,
        #[arg(long)]
        template: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long, default_value_t = 1)]
        count: usize,
    },
}

/// A `--rgb-grid` side within [`actor::propsets::RGB_GRID_SIDES`].
/// The `[curriculum]` table of a TOML file, on `env`; other keys of the file are not read.
fn curriculum_of_file(path: &std::path::Path, env: EnvKind) -> Result<CurriculumConfig, String> {
    let where_ = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{where_}: {e}"))?;
    let mut table: toml::Table = toml::from_str(&text).map_err(|e| format!("{where_}: {e}"))?;
    let Some(value) = table.remove("curriculum") else {
        return Err(format!("{where_}: no [curriculum] table"));
    };
    let spec: CurriculumSpec = value
        .try_into()
        .map_err(|e| format!("{where_}: [curriculum]: {e}"))?;
    spec.for_env(env)
        .map_err(|e| format!("{where_}: [curriculum]: {e}"))
}

fn rgb_grid_side(s: &str) -> Result<usize, String> {
    let (lo, hi) = actor::propsets::RGB_GRID_SIDES;
    match s.parse::<usize>() {
        Ok(n) if (lo..=hi).contains(&n) => Ok(n),
        _ => Err(format!("'{s}' is not a grid side in {lo}–{hi}")),
    }
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .init();
    // Before any thread starts (mallopt is not thread-safe), after logging is up.
    policy::heap::configure_from_env();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn serve(connect: &transport::ConnectArgs, cfg: actor::service::ActorConfig) -> Result<(), String> {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::SeqCst)).map_err(|e| e.to_string())?;
    let session = transport::open(connect).map_err(|e| e.to_string())?;
    let stats = actor::service::run_actor(&session, &connect.keys(), &cfg, &stop)
        .map_err(|e| e.to_string())?;
    tracing::info!(?stats, "actor stopped");
    Ok(())
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Serve {
            connect,
            env,
            id,
            num_envs,
            num_steps,
            seed,
            continuous,
            max_episode_length,
            asynchronous,
            pipelined,
            eval_episodes,
            eval_unseen,
            eval_map_constraints,
            eval_split_disjunctions,
            eval_trained_reaches,
            rgb_grid,
            curriculum,
        } => {
            let curriculum = match curriculum {
                None => CurriculumConfig::paper(env),
                Some(path) => curriculum_of_file(&path, env)?,
            };
            let props = if continuous {
                PropSetKind::Continuous
            } else {
                PropSetKind::default_for(env)
            };
            let cfg = actor::service::ActorConfig {
                id,
                env: EnvConfig {
                    kind: env,
                    props: PropSetConfig {
                        kind: props,
                        fixed: None,
                        seed,
                        grid: rgb_grid,
                    },
                    max_steps: max_episode_length,
                    map_constraints: false,
                },
                curriculum,
                num_envs,
                num_steps,
                seed,
                pacing: if pipelined {
                    actor::service::Pacing::Pipelined
                } else if asynchronous {
                    actor::service::Pacing::Asynchronous
                } else {
                    actor::service::Pacing::Synchronous
                },
                eval_episodes,
                eval_unseen,
                eval_rules: actor::evaluate::EvalRules {
                    map_constraints: eval_map_constraints,
                    split_disjunctions: eval_split_disjunctions,
                    trained_reaches: eval_trained_reaches,
                },
            };
            serve(&connect, cfg)
        }
        Command::Rollout { episode, episodes } => {
            let mut r = episode.rollout()?;
            let stdout = std::io::stdout();
            let mut out = BufWriter::new(stdout.lock());
            let mut failure: Option<String> = None;
            for k in 0..episodes {
                r.episode(k, |rec| {
                    if failure.is_some() {
                        return;
                    }
                    let line = serde_json::to_string(rec).map_err(|e| e.to_string());
                    let res = line.and_then(|l| writeln!(out, "{l}").map_err(|e| e.to_string()));
                    if let Err(e) = res {
                        failure = Some(e);
                    }
                });
                if let Some(e) = failure.take() {
                    // A closed pipe (e.g. `| head`) ends the output quietly.
                    if e.contains("Broken pipe") {
                        return Ok(());
                    }
                    return Err(e);
                }
            }
            out.flush().or_else(|e| {
                if e.kind() == std::io::ErrorKind::BrokenPipe {
                    Ok(())
                } else {
                    Err(e.to_string())
                }
            })
        }
        Command::Render { episode, out } => {
            let mut r = episode.rollout()?;
            let trace = r.episode(0, |_| {});
            render::render(&trace, &out).map_err(|e| e.to_string())?;
            eprintln!(
                "wrote {} ({} steps, {:?})",
                out.display(),
                trace.states.len() - 1,
                trace.status
            );
            Ok(())
        }
        Command::Bench { env, seconds, vec } => {
            let kinds: Vec<EnvKind> = if env == "all" {
                EnvKind::ALL.to_vec()
            } else {
                vec![env.parse()?]
            };
            for k in kinds {
                println!("{}", bench::raw(k, seconds, 1));
                if vec > 0 {
                    println!("{}", bench::with_tasks(k, vec, seconds, 1));
                }
            }
            Ok(())
        }
        Command::Curriculum { env } => {
            let all: Vec<CurriculumConfig> = match env {
                Some(k) => vec![CurriculumConfig::paper(k)],
                None => EnvKind::ALL
                    .iter()
                    .map(|&k| CurriculumConfig::paper(k))
                    .collect(),
            };
            print!(
                "{}",
                CurriculumConfig::to_toml(&all).map_err(|e| e.to_string())?
            );
            Ok(())
        }
        Command::Pursue {
            specs,
            episodes,
            seed,
            props,
        } => {
            use actor::tasks::templates::{SpecKind, Template, templates_for};
            let mut chosen: Vec<&Template> = Vec::new();
            for s in specs.split(',').map(str::trim) {
                let named: Vec<&Template> = templates_for(EnvKind::RgbZone)
                    .filter(|t| t.name == s || t.kind.name() == s)
                    .collect();
                if named.is_empty() {
                    return Err(format!(
                        "--specs: '{s}' is no RGBZoneEnv template (names such as ra1 or phi7, \
                         or a kind: finite, reach_avoid)"
                    ));
                }
                if let Some(t) = named.iter().find(|t| t.kind == SpecKind::Infinite) {
                    return Err(format!(
                        "--specs: {} is an infinite specification; the pursuit controller takes \
                         no ε-actions and meets finite ones only",
                        t.name
                    ));
                }
                for t in named {
                    if !chosen.contains(&t) {
                        chosen.push(t);
                    }
                }
            }
            let mut cfg = EnvConfig::new(EnvKind::RgbZone);
            cfg.props.kind = props;
            // Written, not printed: a closed pipe (`| head`) ends the command with an error
            // instead of a panic.
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            let mut table = String::from(
                "| spec | episodes | success | steps on success | violations |\n|---|---|---|---|---|\n",
            );
            for t in chosen {
                let r =
                    actor::pursuit::pursue(t, &cfg, episodes, seed).map_err(|e| e.to_string())?;
                table += &format!(
                    "| {} | {} | {:.3} | {} | {:.3} |\n",
                    r.name,
                    r.episodes,
                    r.success_rate,
                    r.mean_steps_success
                        .map_or_else(|| "—".to_string(), |s| format!("{s:.1}")),
                    r.violations as f64 / r.episodes.max(1) as f64
                );
                out.write_all(table.as_bytes())
                    .and_then(|()| out.flush())
                    .map_err(|e| format!("writing the table: {e}"))?;
                table.clear();
            }
            Ok(())
        }
        Command::Bind {
            env,
            template,
            seed,
            count,
        } => {
            let t = actor::tasks::template(&template)
                .ok_or_else(|| format!("no template named '{template}'"))?;
            let mut e = AnyEnv::by_kind(env);
            let mut rng = EnvRng::seed_from_u64(seed);
            for _ in 0..count {
                e.reset(&mut rng, &[]);
                let inst = t.instantiate(&mut e, &mut rng).map_err(|e| e.to_string())?;
                println!(
                    "{}",
                    serde_json::to_string(&inst).map_err(|e| e.to_string())?
                );
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn cli_is_consistent() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }

    /// `actor serve --curriculum FILE` reads a training configuration's `[curriculum]` table
    /// and ignores its other keys; a file without one, or a table the environment cannot
    /// sample, is refused with the file named.
    #[test]
    fn a_training_config_gives_the_actors_its_curriculum() {
        use actor::curriculum::TaskShape;
        use actor::env::EnvKind;
        let dir = std::env::temp_dir().join(format!("actor-curriculum-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("train.toml");
        let table = "[curriculum]\nwindow = 7\n[[curriculum.stages]]\n\
                     tasks = [{ type = \"reach_stay\", p = 1.0, stay = 5, avoid = 0 }]\n";
        std::fs::write(
            &file,
            format!("std_head = \"log_std\"\n[ppo]\nnum_envs = 3\n{table}"),
        )
        .unwrap();
        let c = super::curriculum_of_file(&file, EnvKind::RgbZone).unwrap();
        assert_eq!((c.env, c.window, c.stages.len()), (EnvKind::RgbZone, 7, 1));
        assert!(matches!(&c.stages[0].tasks[0].shape, TaskShape::ReachStay(s) if s.stay == 5));
        let err = super::curriculum_of_file(&file, EnvKind::Xyz).unwrap_err();
        assert!(
            err.contains("train.toml") && err.contains("reach_stay"),
            "{err}"
        );
        std::fs::write(&file, "[ppo]\nnum_envs = 3\n").unwrap();
        let err = super::curriculum_of_file(&file, EnvKind::RgbZone).unwrap_err();
        assert!(err.contains("no [curriculum] table"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
