//! `learner`: train and evaluate PlatoLTL and the paper's baselines.
//!
//! ```text
//! learner train --env xyz --method plato --steps N --seed S --out runs/NAME [--train-config F] [--resume]
//! learner eval --run runs/NAME --specs reach_avoid|finite|infinite --episodes 512 [--unseen] [--render] [--out DIR]
//! learner report --run runs/NAME-s1 --run runs/NAME-s2 --specs finite [--out DIR]
//! learner report-props --group 'PlatoLTL=runs/n2,runs/n3' --budget 2000000 [--out DIR]
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use actor::tasks::SpecKind;
use actor::{EnvKind, PropSetKind};
use clap::{Parser, Subcommand, ValueEnum};
use learner::TrainConfig;
use learner::checkpoint;
use learner::embedded::{TrainOptions, train};
use learner::eval::{
    EvalRequest, custom_template, evaluate_kind, evaluate_templates, load_policy, table,
};
use learner::report::{self, Group, kind_name};
use policy::{Method, NetConfig};

#[derive(Parser)]
#[command(
    name = "learner",
    version,
    about = "PPO training and evaluation of LTL-conditioned policies"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Specs {
    #[value(name = "reach_avoid", alias = "reach-avoid")]
    ReachAvoid,
    Finite,
    Infinite,
}

impl Specs {
    fn kind(self) -> SpecKind {
        match self {
            Specs::ReachAvoid => SpecKind::ReachAvoid,
            Specs::Finite => SpecKind::Finite,
            Specs::Infinite => SpecKind::Infinite,
        }
    }
}

/// What to train, shared by `train` and `serve`.
#[derive(clap::Args)]
struct RunArgs {
    /// rgb_zone, xyz, xyxy or fallout.
    #[arg(long)]
    env: String,
    /// plato, deepltl, ltlgnn, deepltl-naive, ltlgnn-naive or siams.
    #[arg(long, default_value = "plato")]
    method: String,
    /// Total environment steps (default: the config's).
    #[arg(long)]
    steps: Option<u64>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Run directory.
    #[arg(long)]
    out: PathBuf,
    /// Training configuration, TOML (default: the paper's values for the environment, as in
    /// learner/configs/ENV.toml). Not `--config`, which names a zenoh configuration.
    #[arg(id = "train_config", long = "train-config", value_name = "FILE")]
    config: Option<PathBuf>,
    /// Continue from the run directory's checkpoint.
    #[arg(long)]
    resume: bool,
    /// Start the network from these weights (a `.safetensors` file of a run with the same
    /// network, e.g. its `final.safetensors`) instead of a random initialisation: a warm start,
    /// with a fresh optimizer, counters and curriculum. Not with `--resume`.
    #[arg(long, value_name = "FILE", conflicts_with = "resume")]
    init_weights: Option<PathBuf>,
    /// Train on the continuous proposition set (default for XYZ/XYXY) rather than the
    /// discrete training set.
    #[arg(long)]
    continuous: bool,
    /// Evaluate on the reach-avoid templates every N updates (0: never).
    #[arg(long, default_value_t = 5)]
    eval_every: usize,
    /// Episodes per template in those evaluations.
    #[arg(long, default_value_t = 16)]
    eval_episodes: usize,
    /// Those evaluations also run on the unseen propositions (metrics.csv's
    /// `eval_success_unseen`, `eval_length_unseen`).
    #[arg(long)]
    eval_unseen: bool,
    /// Those evaluations give FalloutWorld's automata the map's facts (as `learner eval
    /// --map-constraints`; not the paper's rule). Curves and `best.safetensors` follow them.
    #[arg(long)]
    eval_map_constraints: bool,
    /// Those evaluations split disjunctive first reaches (as `learner eval
    /// --split-disjunctions`; not the paper's rule).
    #[arg(long)]
    eval_split_disjunctions: bool,
    /// Those evaluations plan among the sequences whose reaches the curriculum trains (as
    /// `learner eval --trained-reaches`; not the paper's rule).
    #[arg(long)]
    eval_trained_reaches: bool,
    /// RGBZoneEnv: train on the N × N × N colour grid (2–21) instead of the paper's 11³ (the
    /// number-of-propositions ablation); the unseen set is the grid interleaved within it.
    #[arg(long, value_name = "N")]
    rgb_grid: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

impl RunArgs {
    fn options(&self) -> Result<TrainOptions, String> {
        let env = self.env.parse::<EnvKind>()?;
        let method = Method::parse(&self.method).ok_or_else(|| {
            format!(
                "unknown method '{}' (plato, deepltl, ltlgnn, deepltl-naive, ltlgnn-naive, siams)",
                self.method
            )
        })?;
        let mut config = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .map_err(|e| format!("reading {}: {e}", path.display()))?;
                TrainConfig::from_toml(&text).map_err(|e| format!("{}: {e}", path.display()))?
            }
            None => TrainConfig::paper(env.name()),
        };
        if let Some(s) = self.steps {
            config.ppo.total_steps = s;
        }
        if let Some(n) = self.rgb_grid {
            let (lo, hi) = actor::propsets::RGB_GRID_SIDES;
            if env != EnvKind::RgbZone {
                return Err(format!("--rgb-grid is for rgb_zone, not {env}"));
            }
            if !(lo..=hi).contains(&n) {
                return Err(format!("--rgb-grid {n}: the grid side must be {lo}–{hi}"));
            }
            if self.continuous {
                return Err("--rgb-grid and --continuous name different training sets".into());
            }
        }
        let props = if self.continuous {
            PropSetKind::Continuous
        } else {
            PropSetKind::default_for(env)
        };
        Ok(TrainOptions {
            env,
            method,
            seed: self.seed,
            out: self.out.clone(),
            config,
            resume: self.resume,
            init_weights: self.init_weights.clone(),
            props,
            progress: !self.quiet,
            eval_every: self.eval_every,
            eval_episodes: self.eval_episodes,
            eval_unseen: self.eval_unseen,
            eval_rules: actor::evaluate::EvalRules {
                map_constraints: self.eval_map_constraints,
                split_disjunctions: self.eval_split_disjunctions,
                trained_reaches: self.eval_trained_reaches,
            },
            rgb_grid: self.rgb_grid,
        })
    }
}

fn report(opts: &TrainOptions, summary: &learner::embedded::TrainSummary) {
    let last = summary.history.last();
    println!(
        "trained {} on {}: {} updates, {} steps in {:.0} s ({:.0} steps/s); last success rate {:.3}{}; weights in {}",
        opts.method,
        opts.env,
        summary.updates,
        summary.steps,
        summary.seconds,
        summary.steps as f64 / summary.seconds.max(1e-9),
        last.map_or(0.0, |r| r.success_rate),
        summary
            .history
            .iter()
            .rev()
            .find_map(|r| r.eval_success)
            .map_or(String::new(), |e| format!(", reach-avoid templates {e:.3}")),
        summary.weights.display()
    );
}

#[derive(Subcommand)]
enum Command {
    /// Train a policy: automaton service, learner and actors in one process.
    Train {
        #[command(flatten)]
        run: RunArgs,
        /// Time every phase of the training iterations (environment steps, labeling, automaton,
        /// sequence embedding, inference, GAE, forward, backward, Adam, publishing) and print
        /// the breakdown at the end (also written to RUN/profile.md).
        #[arg(long)]
        profile: bool,
    },
    /// Run the learner as a service for separately started actors (zenoh).
    Serve {
        #[command(flatten)]
        connect: transport::ConnectArgs,
        #[command(flatten)]
        run: RunArgs,
        /// Accept batches up to this many versions old (0: synchronous PPO).
        #[arg(long, default_value_t = 0)]
        max_lag: u64,
        /// Each update uses one batch per actor collected with the previous version (actors
        /// started with `actor serve --pipelined`): the rollout overlaps the update.
        #[arg(long, conflicts_with = "max_lag")]
        pipelined: bool,
        /// Seconds to wait for an update's batches before going on with those that arrived.
        #[arg(long, default_value_t = 120)]
        batch_timeout: u64,
        /// Synchronous updates wait for at least this many actors.
        #[arg(long, default_value_t = 1)]
        min_actors: usize,
    },
    /// Evaluate a trained run on the paper's specifications.
    Eval {
        #[arg(long)]
        run: PathBuf,
        #[arg(long, value_enum, default_value_t = Specs::ReachAvoid)]
        specs: Specs,
        /// Evaluate this template instead of a table (repeatable); placeholders as in
        /// formulas.toml, e.g. 'F loc0' or '!rad0 U loc0'.
        #[arg(long = "formula", value_name = "TEMPLATE", conflicts_with = "specs")]
        formulas: Vec<String>,
        /// Episodes per specification.
        #[arg(long, default_value_t = 512)]
        episodes: usize,
        /// Bind templates to unseen propositions.
        #[arg(long)]
        unseen: bool,
        /// Write a trajectory PNG per specification into RUN/eval/.
        #[arg(long)]
        render: bool,
        /// Take the mean action (and ε when p_ε > 0.7) instead of sampling from the policy.
        #[arg(long)]
        deterministic: bool,
        /// Offer each disjunct of a sequence's first reach as a sequence of its own, so that
        /// the critic chooses which goal of a choice to head for (not the paper's rule, which
        /// chooses among the automaton's sequences only; written to `eval-KIND…-split.json`).
        #[arg(long)]
        split_disjunctions: bool,
        /// Choose among the sequences whose every reach is of a kind the curriculum trains,
        /// where any is: FalloutWorld's plans that first enter the radiation are set aside,
        /// since the critic's value for that untrained goal is an extrapolation (not the
        /// paper's rule; `eval-KIND…-trained.json`).
        #[arg(long)]
        trained_reaches: bool,
        /// FalloutWorld: give the automaton the map's facts (which goal cells lie above which
        /// radiation thresholds), so that it drops assignments the map cannot produce and
        /// `loc0 & !rad0` becomes `loc0` (not the paper's rule; `eval-KIND…-map.json`).
        #[arg(long)]
        map_constraints: bool,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Which weights: `latest` (final, else the checkpoint's), `best` (best in-training
        /// evaluation, RUN/best.safetensors) or a safetensors file.
        #[arg(long, default_value = "latest")]
        weights: String,
        /// Where the evaluation files (and `--render`'s eval/ pictures) go, instead of RUN: to
        /// re-evaluate a committed run without touching its files.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Analyses of a trained run: `--pca OUT.png` projects the proposition embeddings of a
    /// grid of parameters per predicate onto their first two principal components (one panel
    /// per predicate, training points as dots, unseen ones as rings) and writes the numbers
    /// beside it (OUT.csv, OUT.json, OUT.md).
    Analyze {
        #[arg(long)]
        run: PathBuf,
        /// The picture to write; its CSV, JSON and markdown go beside it, same stem.
        #[arg(long, value_name = "OUT.png")]
        pca: PathBuf,
        /// Which weights: `latest`, `best` or a safetensors file (as for `eval`).
        #[arg(long, default_value = "latest")]
        weights: String,
    },
    /// Several runs (seeds) of one or more methods as the paper reports them: mean ± std across
    /// seeds per specification, from the evaluation files `learner eval` wrote, and the
    /// in-training evaluation curves with a 95% confidence band.
    Report {
        /// A run directory of the one group (repeatable), labelled by its method.
        #[arg(long = "run", value_name = "DIR")]
        runs: Vec<PathBuf>,
        /// A labelled group, one column of the tables (repeatable):
        /// `LABEL=DIR[,DIR…][@unseen][@best][@deterministic]`, e.g. 'PlatoLTL (Unseen)=results/a,results/b@unseen'.
        #[arg(long = "group", value_name = "SPEC")]
        groups: Vec<String>,
        #[arg(long, value_enum, default_value_t = Specs::ReachAvoid)]
        specs: Specs,
        /// The `--run` group's evaluations on unseen propositions.
        #[arg(long)]
        unseen: bool,
        /// The `--run` group's evaluations of these weights (`latest`, `best`).
        #[arg(long, default_value = "latest")]
        weights: String,
        /// The `--run` group's evaluations with mean actions (`learner eval --deterministic`).
        #[arg(long)]
        deterministic: bool,
        /// Write report.md and report.json here, and with `--specs reach-avoid` curves.png (the
        /// in-training reach-avoid evaluation, the same for every kind).
        #[arg(long)]
        out: Option<PathBuf>,
        /// The curves' shaded band.
        #[arg(long, value_enum, default_value_t = report::Band::Ci95)]
        band: report::Band,
    },
    /// The number-of-training-propositions ablation: each group's RGBZoneEnv runs on n × n × n
    /// colour grids (`train --rgb-grid n`), their reach-avoid success and episode length against
    /// n³ after each budget, from the in-training evaluations in metrics.csv.
    ReportProps {
        /// `LABEL=DIR[,DIR…][@unseen]`, one run (or several seeds) per grid, e.g.
        /// 'PlatoLTL=runs/n2,runs/n3,runs/n4' (repeatable).
        #[arg(long = "group", value_name = "SPEC", required = true)]
        groups: Vec<String>,
        /// Environment steps after which to report (repeatable), e.g. 2000000.
        #[arg(long = "budget", value_name = "STEPS", required = true)]
        budgets: Vec<u64>,
        /// Average the last this many evaluations at or before each budget.
        #[arg(long, default_value_t = 3)]
        window: usize,
        /// Write props.md, props.json and props.png here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Train { run, profile } => {
            let opts = run.options()?;
            if profile {
                proto::profile::enable();
            }
            let start = std::time::Instant::now();
            let summary = train(&opts).map_err(|e| e.to_string())?;
            report(&opts, &summary);
            if profile {
                let table = proto::profile::report(
                    &proto::profile::snapshot(),
                    start.elapsed().as_secs_f64(),
                    summary.iterations,
                );
                println!("{table}");
                let path = opts.out.join("profile.md");
                std::fs::write(&path, &table)
                    .map_err(|e| format!("writing {}: {e}", path.display()))?;
            }
            Ok(())
        }
        Command::Serve {
            connect,
            run,
            max_lag,
            pipelined,
            batch_timeout,
            min_actors,
        } => {
            let opts = run.options()?;
            let session = transport::open(&connect).map_err(|e| e.to_string())?;
            let learner = learner::training::LearnerOptions {
                run: opts,
                pacing: if pipelined {
                    learner::training::Pacing::Pipelined
                } else {
                    learner::training::Pacing::with_max_lag(max_lag)
                },
                batch_timeout: std::time::Duration::from_secs(batch_timeout),
                min_actors,
            };
            let stop = learner::signals::stop_flag();
            let summary =
                learner::training::run_learner(&session, &connect.keys(), &learner, &stop)
                    .map_err(|e| e.to_string())?;
            tracing::info!(
                stale = summary.stale,
                rejected = summary.rejected,
                "learner stopped"
            );
            report(&learner.run, &summary);
            Ok(())
        }
        Command::Eval {
            run,
            specs,
            formulas,
            episodes,
            unseen,
            render,
            deterministic,
            split_disjunctions,
            map_constraints,
            trained_reaches,
            seed,
            weights,
            out,
        } => {
            let out = out.unwrap_or_else(|| run.clone());
            std::fs::create_dir_all(&out)
                .map_err(|e| format!("creating {}: {e}", out.display()))?;
            let net: NetConfig = serde_json::from_str(
                &std::fs::read_to_string(run.join("net.json"))
                    .map_err(|e| format!("reading {}: {e}", run.join("net.json").display()))?,
            )
            .map_err(|e| e.to_string())?;
            let env = learner::run_dir::run_env(&run)?;
            let rgb_grid = learner::run_dir::run_rgb_grid(&run)?;
            let weights_arg = weights;
            let weights = checkpoint::select_weights(&run, &weights_arg)?;
            let mut policy = load_policy(&net, &weights)?;
            let kind = specs.kind();
            let props = if unseen {
                PropSetKind::Unseen
            } else {
                PropSetKind::default_for(env)
            };
            let render_dir = render.then(|| out.join("eval"));
            if let Some(d) = &render_dir {
                std::fs::create_dir_all(d).map_err(|e| e.to_string())?;
            }
            let req = EvalRequest {
                env,
                kind,
                props,
                episodes,
                seed,
                deterministic,
                split_disjunctions,
                map_constraints,
                trained_reaches,
                render: render_dir.as_deref(),
                rgb_grid,
            };
            let (results, name) = if formulas.is_empty() {
                (evaluate_kind(&req, &mut policy), kind_name(kind))
            } else {
                let templates = formulas
                    .iter()
                    .map(|f| custom_template(env, f))
                    .collect::<Result<Vec<_>, _>>()?;
                (evaluate_templates(&req, &templates, &mut policy), "custom")
            };
            let mut md = String::new();
            for k in [SpecKind::ReachAvoid, SpecKind::Finite, SpecKind::Infinite] {
                let of_kind: Vec<_> = results.iter().filter(|r| r.kind == k).cloned().collect();
                if !of_kind.is_empty() {
                    md.push_str(&table(&of_kind, k));
                }
            }
            println!("{} on {env} ({:?} propositions):\n", net.method, props);
            print!("{md}");
            let json = serde_json::to_string_pretty(&results).map_err(|e| e.to_string())?;
            let which = report::Which {
                unseen,
                weights: weights_arg,
                deterministic,
                split: split_disjunctions,
                map: map_constraints,
                trained: trained_reaches,
            };
            let file = out.join(report::eval_file_name(name, &which));
            std::fs::write(&file, json).map_err(|e| format!("writing {}: {e}", file.display()))?;
            let file = file.with_extension("md");
            std::fs::write(&file, md).map_err(|e| format!("writing {}: {e}", file.display()))?;
            Ok(())
        }
        Command::Analyze { run, pca, weights } => {
            let net: NetConfig = serde_json::from_str(
                &std::fs::read_to_string(run.join("net.json"))
                    .map_err(|e| format!("reading {}: {e}", run.join("net.json").display()))?,
            )
            .map_err(|e| format!("{}: {e}", run.join("net.json").display()))?;
            let env = learner::run_dir::run_env(&run)?;
            let policy = load_policy(&net, &checkpoint::select_weights(&run, &weights)?)?;
            let rep = learner::analysis::embedding_pca(
                &policy,
                env,
                learner::run_dir::run_rgb_grid(&run)?,
            )?;
            if let Some(dir) = pca.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .map_err(|e| format!("creating {}: {e}", dir.display()))?;
            }
            let write = |ext: &str, bytes: &[u8]| {
                let p = pca.with_extension(ext);
                std::fs::write(&p, bytes).map_err(|e| format!("writing {}: {e}", p.display()))
            };
            let md = learner::analysis::pca_markdown(&rep);
            write("csv", learner::analysis::pca_csv(&rep).as_bytes())?;
            let json = serde_json::to_string_pretty(&rep).map_err(|e| e.to_string())?;
            write("json", json.as_bytes())?;
            write("md", md.as_bytes())?;
            learner::analysis::plot_pca(&rep, env, &pca)?;
            print!("{md}");
            println!("\nwrote {} (and .csv, .json, .md)", pca.display());
            Ok(())
        }
        Command::Report {
            runs,
            groups,
            specs,
            unseen,
            weights,
            deterministic,
            out,
            band,
        } => {
            let mut all = Vec::new();
            if !runs.is_empty() {
                let net = std::fs::read_to_string(runs[0].join("net.json"))
                    .ok()
                    .and_then(|t| serde_json::from_str::<NetConfig>(&t).ok());
                let label = net.map_or("runs".to_string(), |n| n.method.to_string());
                all.push(Group {
                    label,
                    runs,
                    which: report::Which {
                        unseen,
                        weights,
                        deterministic,
                        ..report::Which::default()
                    },
                });
            }
            for g in &groups {
                all.push(Group::parse(g)?);
            }
            let kind = kind_name(specs.kind());
            let rep = report::build(&all, kind)?;
            let md = report::markdown(&rep);
            print!("{md}");
            if let Some(dir) = out {
                let json = serde_json::to_string_pretty(&rep).map_err(|e| e.to_string())?;
                write_files(&dir, &[("report.md", &md), ("report.json", &json)])?;
                // The curves are the reach-avoid evaluation during training whatever the
                // tables' kind: drawn once, with the reach-avoid report.
                if !rep.curves.is_empty() && kind == kind_name(SpecKind::ReachAvoid) {
                    let path = dir.join("curves.png");
                    report::plot_curves(
                        &rep.curves,
                        band,
                        "reach-avoid evaluation during training",
                        &path,
                    )?;
                    println!("\nwrote {}", path.display());
                }
            }
            Ok(())
        }
        Command::ReportProps {
            groups,
            budgets,
            window,
            out,
        } => {
            let groups = groups
                .iter()
                .map(|g| Group::parse(g))
                .collect::<Result<Vec<_>, _>>()?;
            let rep = learner::props_report::build(&groups, &budgets, window)?;
            let md = learner::props_report::markdown(&rep);
            print!("{md}");
            if let Some(dir) = out {
                let json = serde_json::to_string_pretty(&rep).map_err(|e| e.to_string())?;
                write_files(&dir, &[("props.md", &md), ("props.json", &json)])?;
                let path = dir.join("props.png");
                learner::props_report::plot(&rep, &path)?;
                println!("\nwrote {}", path.display());
            }
            Ok(())
        }
    }
}

/// Writes a report's text files into `dir`, creating it.
fn write_files(dir: &std::path::Path, files: &[(&str, &str)]) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    for (name, text) in files {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("writing {}: {e}", p.display()))?;
    }
    Ok(())
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    // Before any thread starts (mallopt is not thread-safe), after logging is up.
    policy::heap::configure_from_env();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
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
}
