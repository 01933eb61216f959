//! Harness for end-to-end tests: the real binaries as processes on loopback, free ports, logs
//! in a temporary directory, and polling helpers. The tests live in `tests/tests/`.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A workspace binary, next to the test executable's `deps/` directory. The first call in a
/// test process builds the workspace's binaries with the test's own profile, so
/// `cargo test -p e2e` works on its own and never runs binaries older than the sources (an
/// up-to-date build takes a fraction of a second). `PLATO_E2E_NO_BUILD=1` skips the build.
pub fn bin(name: &str) -> PathBuf {
    static BUILT: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("target/<profile>/deps");
    if std::env::var_os("PLATO_E2E_NO_BUILD").is_none()
        && let Err(e) = BUILT.get_or_init(|| build_services(dir))
    {
        panic!("{e}");
    }
    let p = dir.join(name);
    assert!(
        p.exists(),
        "{} is not built (cargo build --release --workspace)",
        p.display()
    );
    p
}

/// Builds the workspace's binaries (and tests) into `dir` (`target/<profile>`).
fn build_services(dir: &Path) -> Result<(), String> {
    let profile = dir
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| format!("no profile in {}", dir.display()))?;
    let target = dir
        .parent()
        .ok_or_else(|| format!("no target directory above {}", dir.display()))?;
    // The `cargo` that runs the tests, else the one on PATH.
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    // The unit graph of README's `cargo test --workspace`: a plain `cargo build` of the binaries
    // resolves features without dev-dependencies and relinks them (minutes, in CI), while this
    // is a no-op after that command and builds the same binaries after `cargo test -p e2e`.
    let mut cmd = Command::new(cargo);
    // Without the variables cargo sets for this test process: build scripts that watch one of
    // them (ring's watches CARGO_MANIFEST_DIR) would see it change, and rebuild ring, rustls,
    // zenoh and the whole workspace above them (six minutes in CI), and again at the next
    // outer build.
    for (key, _) in std::env::vars_os() {
        if key.to_str().is_some_and(set_by_cargo_for_tests) {
            cmd.env_remove(&key);
        }
    }
    cmd.args(["test", "--workspace", "--no-run", "--quiet", "--profile"])
        .arg(if profile == "debug" { "dev" } else { profile })
        .arg("--target-dir")
        .arg(target)
        .current_dir(env!("CARGO_MANIFEST_DIR"));
    let status = cmd.status().map_err(|e| format!("running {cmd:?}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!(
            "building the workspace's binaries failed ({status}): {cmd:?}; build them with \
             `cargo build --release --workspace`, or set PLATO_E2E_NO_BUILD=1 to use those there"
        ))
    }
}

/// Whether `key` is one of the variables cargo sets for the crate it runs (its manifest, package
/// and binary names), as opposed to those that configure cargo itself (`CARGO_HOME`,
/// `CARGO_TARGET_DIR`, `CARGO_PROFILE_*`, …), which the inner build keeps.
fn set_by_cargo_for_tests(key: &str) -> bool {
    matches!(
        key,
        "CARGO_MANIFEST_DIR"
            | "CARGO_MANIFEST_PATH"
            | "CARGO_CRATE_NAME"
            | "CARGO_BIN_NAME"
            | "CARGO_PRIMARY_PACKAGE"
            | "CARGO_TARGET_TMPDIR"
            | "CARGO_RUSTC_CURRENT_DIR"
            | "OUT_DIR"
    ) || key.starts_with("CARGO_PKG_")
        || key.starts_with("CARGO_BIN_EXE_")
}

/// A loopback port nobody listens on, outside the ephemeral range (see
/// [`transport::loopback_port`]).
pub fn free_port() -> u16 {
    transport::loopback_port().expect("a free loopback port")
}

pub fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// A running process, killed when dropped. Its output goes to `logs/NAME.log`.
pub struct Proc {
    pub name: String,
    child: Child,
    log: PathBuf,
}

impl Proc {
    pub fn spawn(logs: &Path, name: &str, program: &Path, args: &[String]) -> Proc {
        std::fs::create_dir_all(logs).expect("log directory");
        let log = logs.join(format!("{name}.log"));
        let file = std::fs::File::create(&log).expect("log file");
        let err = file.try_clone().expect("log file handle");
        let child = Command::new(program)
            .args(args)
            .env("RUST_LOG", "info")
            .stdin(Stdio::null())
            .stdout(file)
            .stderr(err)
            .spawn()
            .unwrap_or_else(|e| panic!("starting {}: {e}", program.display()));
        Proc {
            name: name.to_string(),
            child,
            log,
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Whether the process still runs.
    pub fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// Sends a signal (`-9`, `-TERM`, ...).
    pub fn signal(&self, sig: &str) {
        let _ = Command::new("kill")
            .args([sig, &self.pid().to_string()])
            .status();
    }

    /// Waits for the process to exit; its exit code, or `None` if it did not within `within`.
    pub fn wait(&mut self, within: Duration) -> Option<i32> {
        let start = Instant::now();
        while start.elapsed() < within {
            if let Ok(Some(status)) = self.child.try_wait() {
                return Some(status.code().unwrap_or(-1));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        None
    }

    pub fn log(&self) -> String {
        let mut s = String::new();
        if let Ok(mut f) = std::fs::File::open(&self.log) {
            let _ = f.read_to_string(&mut s);
        }
        s
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.alive() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Polls `cond` until it holds or `within` passes.
pub fn wait_until(within: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < within {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    cond()
}

/// Rows of a run's metrics.csv (updates logged so far).
pub fn metric_rows(run: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(run.join("metrics.csv"))
        .map(|t| {
            t.lines()
                .skip(1)
                .map(|l| l.split(',').map(str::to_string).collect())
                .collect()
        })
        .unwrap_or_default()
}

/// A training configuration small enough for tests: small networks, 8 environments of
/// 32 steps per update.
pub fn tiny_config(dir: &Path, updates: u64, checkpoint_every: u64) -> PathBuf {
    let text = format!(
        "paper_networks = false\nnum_actors = 2\ncheckpoint_every = {checkpoint_every}\n\n[ppo]\nnum_envs = 8\nnum_steps = 32\nepochs = 2\nminibatch_size = 128\ngamma = 0.98\ngae_lambda = 0.95\nent_coef = 0.003\nvf_coef = 0.5\nmax_grad_norm = 1.0\nclip_coef = 0.2\nlearning_rate = 0.003\nadam_eps = 1e-08\ntotal_steps = {}\nmax_episode_length = 60\nnorm_adv = false\nclip_vloss = true\n",
        updates * 8 * 32
    );
    let p = dir.join("train.toml");
    std::fs::write(&p, text).expect("config file");
    p
}

/// A scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("plato-e2e-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch directory");
    d
}

/// The three services of a run on loopback.
pub struct Cluster {
    pub dir: PathBuf,
    pub run: PathBuf,
    pub learner_port: u16,
    pub automaton_port: u16,
    pub config: PathBuf,
    /// The environment learner and actors run (`xyz` unless [`Cluster::for_env`]).
    pub env: &'static str,
    pub automaton: Option<Proc>,
    pub learner: Option<Proc>,
    pub actors: Vec<Proc>,
}

impl Cluster {
    pub fn new(name: &str, updates: u64, checkpoint_every: u64) -> Cluster {
        Cluster::for_env(name, updates, checkpoint_every, "xyz")
    }

    pub fn for_env(name: &str, updates: u64, checkpoint_every: u64, env: &'static str) -> Cluster {
        let dir = scratch(name);
        let config = tiny_config(&dir, updates, checkpoint_every);
        Cluster {
            run: dir.join("run"),
            learner_port: free_port(),
            automaton_port: free_port(),
            config,
            env,
            dir,
            automaton: None,
            learner: None,
            actors: Vec::new(),
        }
    }

    pub fn start_automaton(&mut self) {
        let args = vec![
            "serve".into(),
            "--listen".into(),
            endpoint(self.automaton_port),
        ];
        self.automaton = Some(Proc::spawn(
            &self.dir.join("logs"),
            "automaton",
            &bin("automaton-service"),
            &args,
        ));
    }

    pub fn start_learner(&mut self, extra: &[&str]) {
        let mut args: Vec<String> = [
            "serve",
            "--listen",
            &endpoint(self.learner_port),
            "--connect",
            &endpoint(self.automaton_port),
            "--env",
            self.env,
            "--method",
            "plato",
            "--seed",
            "1",
            "--quiet",
            "--batch-timeout",
            "5",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        args.push("--out".into());
        args.push(self.run.display().to_string());
        args.push("--train-config".into());
        args.push(self.config.display().to_string());
        args.extend(extra.iter().map(|s| s.to_string()));
        let n = self.learner.as_ref().map_or(0, |_| 1);
        self.learner = Some(Proc::spawn(
            &self.dir.join("logs"),
            &format!("learner-{n}"),
            &bin("learner"),
            &args,
        ));
    }

    /// The whole cluster: the automaton service, the learner with `--min-actors 2` and
    /// `learner_extra`, and actors 0 and 1.
    pub fn start_two_actor_run(&mut self, learner_extra: &[&str]) {
        self.start_automaton();
        let mut args = vec!["--min-actors", "2"];
        args.extend_from_slice(learner_extra);
        self.start_learner(&args);
        self.start_actor(0);
        self.start_actor(1);
    }

    /// The automaton service, a learner waiting for one actor, and actor 0 listening so that a
    /// test's own session can reach it. Once two updates are logged, returns that session,
    /// connected to all three.
    pub fn start_exposed_run(&mut self) -> transport::zenoh::Session {
        self.start_automaton();
        self.start_learner(&["--min-actors", "1"]);
        let actor_port = free_port();
        self.start_actor_with(0, &["--listen", &endpoint(actor_port)]);
        assert!(
            wait_until(Duration::from_secs(120), || metric_rows(&self.run).len()
                >= 2),
            "no progress:\n{}",
            self.logs()
        );
        session_to(&[
            endpoint(self.learner_port),
            endpoint(self.automaton_port),
            endpoint(actor_port),
        ])
    }

    pub fn start_actor(&mut self, id: u32) {
        self.start_actor_with(id, &[]);
    }

    /// An actor with extra arguments (e.g. `--listen` so that a test can reach it directly:
    /// peers do not route for each other).
    pub fn start_actor_with(&mut self, id: u32, extra: &[&str]) {
        let mut args: Vec<String> = [
            "serve",
            "--connect",
            &endpoint(self.learner_port),
            "--connect",
            &endpoint(self.automaton_port),
            "--env",
            self.env,
            "--id",
            &id.to_string(),
            "--num-envs",
            "4",
            "--num-steps",
            "32",
            "--seed",
            "1",
            "--max-episode-length",
            "60",
            "--eval-episodes",
            "2",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        args.extend(extra.iter().map(|s| s.to_string()));
        let p = Proc::spawn(
            &self.dir.join("logs"),
            &format!("actor-{id}"),
            &bin("actor"),
            &args,
        );
        self.actors.push(p);
    }

    /// Logs of every process, for failure messages.
    pub fn logs(&self) -> String {
        let mut out = String::new();
        for p in self
            .automaton
            .iter()
            .chain(self.learner.iter())
            .chain(self.actors.iter())
        {
            let log = p.log();
            let tail: Vec<&str> = log.lines().rev().take(15).collect();
            out.push_str(&format!("--- {} ---\n", p.name));
            for l in tail.into_iter().rev() {
                out.push_str(l);
                out.push('\n');
            }
        }
        out
    }

    pub fn stats(&self) -> serde_json::Value {
        std::fs::read_to_string(self.run.join("learner-stats.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or(serde_json::Value::Null)
    }
}

/// A zenoh session of the test's own (an attacker's, a probe's) connected to `endpoints`.
/// Peers do not route for each other, so it connects to everyone it must reach.
pub fn session_to(endpoints: &[String]) -> transport::zenoh::Session {
    transport::open(&transport::ConnectArgs {
        connect: endpoints.to_vec(),
        ..transport::ConnectArgs::default()
    })
    .expect("zenoh session")
}

/// Publishes raw bytes on `key`, blocking under congestion as the services do.
pub fn put(session: &transport::zenoh::Session, key: String, bytes: Vec<u8>) {
    use transport::zenoh::Wait;
    session
        .put(key, bytes)
        .congestion_control(transport::zenoh::qos::CongestionControl::Block)
        .wait()
        .expect("put");
}

/// The learner's latest weights message, as actors ask for it.
pub fn latest_weights(
    session: &transport::zenoh::Session,
    keys: &transport::Keys,
) -> Option<proto::wire::Weights> {
    use transport::zenoh::Wait;
    let replies = session
        .get(keys.weights_latest())
        .timeout(Duration::from_secs(5))
        .wait()
        .ok()?;
    while let Ok(reply) = replies.recv() {
        if let Ok(sample) = reply.result()
            && let Ok(proto::wire::Message::Weights(w)) =
                proto::wire::decode(&sample.payload().to_bytes())
        {
            return Some(w);
        }
    }
    None
}

/// The next batch `actor` publishes (the session must reach the actor directly).
pub fn capture_batch(
    session: &transport::zenoh::Session,
    keys: &transport::Keys,
    actor: u32,
    within: Duration,
) -> Option<proto::TrajectoryBatch> {
    use transport::zenoh::Wait;
    let sub = session
        .declare_subscriber(keys.trajectories(actor))
        .wait()
        .ok()?;
    let start = Instant::now();
    while start.elapsed() < within {
        if let Ok(Some(sample)) = sub.recv_timeout(Duration::from_millis(200))
            && let Ok(proto::wire::Message::Trajectory(b)) =
                proto::wire::decode(&sample.payload().to_bytes())
        {
            return Some(*b);
        }
    }
    None
}

/// Every numeric cell of a run's metrics.csv that is not finite, as (update, column).
pub fn non_finite_metrics(run: &Path) -> Vec<(String, usize)> {
    metric_rows(run)
        .iter()
        .flat_map(|r| {
            r.iter()
                .enumerate()
                .filter(|(_, v)| !v.is_empty() && !v.parse::<f64>().is_ok_and(f64::is_finite))
                .map(|(i, _)| (r[0].clone(), i))
                .collect::<Vec<_>>()
        })
        .collect()
}
