//! `automaton-service`: LTL → LDBA → reach-avoid sequences, on the command line.
//!
//! ```text
//! automaton-service ldba --format hoa|dot|json [--no-epsilon] [--exclusive] [--unsimplified] [--unreduced] [--no-weak] [--lazy smaller|never|always] [--split …] [--split-states …] 'FORMULA'
//! automaton-service sequences 'FORMULA' [--state N] [--exclusive]
//! automaton-service serve [--connect E] [--listen E] [--config F] [--prefix P] [--workers N]
//!     [--max-memory 1GB] [--request-time 2s] [--request-memory M] [--cache N] [--cache-memory M]
//! ```
//! Bad input prints a message on stderr and exits non-zero. `serve` answers queries over zenoh
//! (see `deploy/AUTOMATON_API.md`) until SIGINT or SIGTERM, then cancels what is in flight and
//! exits 0.

use std::io::Write;
use std::process::ExitCode;
use std::time::Duration;

use automaton_service::alloc::CountingAllocator;
use automaton_service::budget::{parse_bytes, parse_duration};
use automaton_service::output::{dot, hoa, json};
use automaton_service::service::{AutomatonService, ServiceConfig};
use automaton_service::{Error, Ldba, Member, Options, SequenceOptions, translate};
use clap::{Args, Parser, Subcommand, ValueEnum};
use proto::BoolFormula;
use proto::Constraint;

// Counts the heap, so that `serve --max-memory` can stop work before the heap passes it.
#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

#[derive(Parser)]
#[command(
    name = "automaton-service",
    version,
    about = "LTL to limit-deterministic Büchi automata and reach-avoid sequences"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Translate a formula and print the automaton.
    Ldba {
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Hoa)]
        format: Format,
        /// HOA only: remove ε-jumps by closure, for tools that do not read them.
        #[arg(long)]
        no_epsilon: bool,
        #[command(flatten)]
        common: Common,
    },
    /// Print the reach-avoid sequences from a state, as JSON.
    Sequences {
        /// The state to start from (default: the initial state).
        #[arg(long)]
        state: Option<usize>,
        /// Accepting visits the unrolled loop makes (1 to 16).
        #[arg(long, default_value_t = 2)]
        loops: usize,
        /// Stop after this many paths (1 to 4096).
        #[arg(long, default_value_t = 256)]
        max_paths: usize,
        #[command(flatten)]
        common: Common,
    },
    /// Ask a running service (over zenoh) for a formula's automaton, or its sequences from a
    /// state with --state, and print the JSON reply: a client of the query API for scripts
    /// and checks. Exits 2 if no service answers within --timeout.
    Query {
        #[command(flatten)]
        connect: transport::ConnectArgs,
        /// The LTL formula, in Spot syntax.
        formula: String,
        /// At most one proposition is true at any time.
        #[arg(long)]
        exclusive: bool,
        /// Ask for the reach-avoid sequences from this state instead of the automaton.
        #[arg(long)]
        state: Option<usize>,
        /// Seconds to wait for the service and then for its reply.
        #[arg(long, default_value_t = 5.0)]
        timeout: f64,
    },
    /// Answer LDBA and sequence queries over zenoh until SIGINT/SIGTERM.
    Serve {
        #[command(flatten)]
        connect: transport::ConnectArgs,
        #[command(flatten)]
        limits: ServeLimits,
    },
}

/// How much `serve` may use.
#[derive(Args)]
struct ServeLimits {
    /// Worker threads answering queries (besides one thread for probes).
    #[arg(long, default_value_t = 2)]
    workers: usize,
    /// Bound on the process heap, e.g. 1GB (1 GB = 2^30 bytes). The memory plan (workers ×
    /// request memory, probe, cache, queue) must fit in 7/8 of it, and work stops with an
    /// error when the heap reaches it.
    #[arg(long, default_value = "1GB", value_parser = parse_bytes)]
    max_memory: usize,
    /// Time one request may take from its arrival to its reply, e.g. 2s or 500ms.
    #[arg(long, default_value = "2s", value_parser = parse_duration)]
    request_time: Duration,
    /// Memory one request may use (estimated), e.g. 256MB [default: what --max-memory
    /// leaves per worker, at most 256MB].
    #[arg(long, value_parser = parse_bytes)]
    request_memory: Option<usize>,
    /// Translated formulae kept in the cache.
    #[arg(long, default_value_t = 4096)]
    cache: usize,
    /// Bytes the cache may hold (estimated) [default: --max-memory / 8].
    #[arg(long, value_parser = parse_bytes)]
    cache_memory: Option<usize>,
}

impl ServeLimits {
    fn config(&self) -> ServiceConfig {
        let mut config = ServiceConfig::with_memory(self.max_memory, self.workers);
        config.cache_capacity = self.cache;
        config.request_budget.time = self.request_time;
        config.probe_budget.time = config.probe_budget.time.min(self.request_time);
        if let Some(m) = self.request_memory {
            config.request_budget.memory = m;
            config.probe_budget.memory = config.probe_budget.memory.min(m);
        }
        if let Some(m) = self.cache_memory {
            config.cache_memory = m;
        }
        config
    }
}

#[derive(Args)]
struct Common {
    /// The LTL formula, in Spot syntax.
    formula: String,
    /// At most one proposition is true at any time.
    #[arg(long)]
    exclusive: bool,
    /// A Boolean formula every possible assignment satisfies, e.g. 'rad(0.5) -> rad(0.3)'.
    /// May be repeated.
    #[arg(long = "constraint", value_name = "FORMULA")]
    constraints: Vec<String>,
    /// Translate the formula as written, without the language-preserving rewrites of the
    /// formula and of the states (to compare sizes).
    #[arg(long)]
    unsimplified: bool,
    /// Stop at the bisimulation quotient, without the language-equivalence merges and jump
    /// pruning after it (to compare sizes).
    #[arg(long)]
    unreduced: bool,
    /// Translate obligation formulae (Boolean combinations of safety and co-safety) by the
    /// general construction, with G-set guesses, instead of as deterministic weak automata.
    #[arg(long)]
    no_weak: bool,
    /// Whether `F θ` (θ not co-safety) may be started by an ε-jump instead of eagerly:
    /// `smaller` keeps whichever automaton is smaller, `never` builds the eager one only,
    /// `always` the lazy one (to compare sizes).
    #[arg(long, value_enum, default_value = "smaller")]
    lazy: Member,
    /// Whether a disjunction may be translated disjunct by disjunct, entered by an ε-jump
    /// into each, instead of as one initial component that tracks them together: `smaller`,
    /// `never` or `always`, as for `--lazy`.
    #[arg(long, value_enum, default_value = "smaller")]
    split: Member,
    /// Whether an initial-component state whose residual is a disjunction may jump into its
    /// clauses at every step instead of tracking them together: `smaller`, `never` or
    /// `always`, as for `--lazy`.
    #[arg(long, value_enum, default_value = "smaller")]
    split_states: Member,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Hoa,
    Dot,
    Json,
}

impl Common {
    fn translate(&self) -> Result<Ldba, String> {
        let mut options = Options {
            unsimplified: self.unsimplified,
            unreduced: self.unreduced,
            no_weak: self.no_weak,
            lazy: self.lazy,
            split: self.split,
            split_states: self.split_states,
            ..Options::default()
        };
        if self.exclusive {
            options.constraints.push(Constraint::Exclusive(Vec::new()));
        }
        for c in &self.constraints {
            let f = BoolFormula::parse(c).map_err(|e| format!("in --constraint: {e}"))?;
            options.constraints.push(Constraint::Formula(f));
        }
        translate(&self.formula, &options).map_err(|e| match e {
            Error::Parse(p) => format!("in the formula: {p}"),
            e => e.to_string(),
        })
    }
}

fn run(cli: Cli) -> Result<String, String> {
    match cli.command {
        Command::Ldba {
            format,
            no_epsilon,
            common,
        } => {
            let mut ldba = common.translate()?;
            Ok(match format {
                Format::Hoa => hoa::write_hoa(&ldba, no_epsilon),
                Format::Dot => dot::write_dot(&ldba),
                Format::Json => {
                    let j = json::ldba_json(&mut ldba, &SequenceOptions::default());
                    serde_json::to_string_pretty(&j).map_err(|e| e.to_string())? + "\n"
                }
            })
        }
        Command::Sequences {
            state,
            loops,
            max_paths,
            common,
        } => {
            let mut ldba = common.translate()?;
            let q = state.unwrap_or(ldba.initial);
            if q >= ldba.num_states() {
                return Err(format!(
                    "state {q} does not exist: the automaton has states 0..{}",
                    ldba.num_states() - 1
                ));
            }
            let opts = SequenceOptions {
                loops,
                max_paths,
                ..SequenceOptions::default()
            };
            opts.validate()
                .map_err(|e| format!("--{}: {e}", e.name.replace('_', "-")))?;
            let j = json::sequences_json(&mut ldba, q, &opts);
            Ok(serde_json::to_string_pretty(&j).map_err(|e| e.to_string())? + "\n")
        }
        Command::Query {
            connect,
            formula,
            exclusive,
            state,
            timeout,
        } => query(&connect, formula, exclusive, state, timeout),
        Command::Serve { connect, limits } => serve(&connect, &limits).map(|()| String::new()),
    }
}

/// One query to a running service; the reply as pretty JSON.
fn query(
    connect: &transport::ConnectArgs,
    formula: String,
    exclusive: bool,
    state: Option<usize>,
    timeout: f64,
) -> Result<String, String> {
    use automaton_service::client::AutomatonClient;
    if !(timeout.is_finite() && timeout > 0.0 && timeout <= 3600.0) {
        return Err(format!(
            "--timeout {timeout}: expected seconds in (0, 3600]"
        ));
    }
    let timeout = Duration::from_secs_f64(timeout);
    let session = transport::open(connect).map_err(|e| e.to_string())?;
    let client = AutomatonClient::new(session, connect.keys(), timeout);
    client
        .wait_for_service(timeout)
        .map_err(|e| e.to_string())?;
    let request = proto::wire::AutomatonRequest {
        formula,
        exclusive,
        constraints: Vec::new(),
        state,
    };
    let json = match state {
        Some(_) => client
            .sequences(&request)
            .map_err(|e| e.to_string())
            .and_then(|r| serde_json::to_string_pretty(&r).map_err(|e| e.to_string())),
        None => client
            .ldba(&request)
            .map_err(|e| e.to_string())
            .and_then(|r| serde_json::to_string_pretty(&r).map_err(|e| e.to_string())),
    }?;
    Ok(json + "\n")
}

/// Runs the query service until SIGINT or SIGTERM.
fn serve(connect: &transport::ConnectArgs, limits: &ServeLimits) -> Result<(), String> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use tracing_subscriber::EnvFilter;
    use transport::zenoh::Wait;

    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info"));
    // Fails only if a subscriber is already installed, which then does the logging.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .try_init();
    // Registered before anything starts, so an early signal is not lost.
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
        .map_err(|e| format!("installing signal handlers: {e}"))?;
    let session = transport::open(connect).map_err(|e| e.to_string())?;
    let mut service = AutomatonService::start(&session, &connect.keys(), limits.config())
        .map_err(|e| e.to_string())?;
    let signal = signals.forever().next();
    tracing::info!(?signal, "shutting down");
    // Shutting down cancels in-flight work, so it takes milliseconds; a second signal ends
    // the process at once should it ever hang.
    std::thread::spawn(move || {
        if signals.forever().next().is_some() {
            std::process::exit(1);
        }
    });
    let stats = service.stop();
    // The cache can hold millions of small allocations, and freeing them one by one would
    // delay the exit by a second; the process is ending, so the OS takes them back.
    std::mem::forget(service);
    tracing::info!(
        requests = stats.requests,
        errors = stats.errors,
        cache_hits = stats.cache_hits,
        cache_misses = stats.cache_misses,
        budget_exceeded = stats.budget_exceeded,
        cancelled = stats.cancelled,
        "automaton service stopped"
    );
    if let Err(e) = session.close().wait() {
        tracing::warn!("closing the zenoh session: {e}");
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(out) => {
            let mut stdout = std::io::stdout().lock();
            if stdout.write_all(out.as_bytes()).is_err() {
                return ExitCode::from(1);
            }
            ExitCode::SUCCESS
        }
        Err(msg) => {
            eprintln!("error: {msg}");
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
