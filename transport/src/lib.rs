//! The zenoh side of PlatoLTL, shared by the automaton service, actors and the learner.
//!
//! - [`keys`]: every key expression, in one place, under a run prefix so several runs can
//!   share a router;
//! - [`ConnectArgs`]: the one way all binaries connect (`--connect`, `--listen`, `--config`,
//!   `--prefix`), and [`open`];
//! - [`Reliable`]: publishing with `CongestionControl::Block`, since the default `Drop`
//!   silently loses large messages;
//! - [`Counters`]: what a service rejected, for logs and tests;
//! - [`Abbrev`]: request text (formulae, decoder messages) shortened for logs;
//! - [`loopback_port`]: a port for `--listen` in tests, benches and local runs.
//!
//! In one training step (the path in the `learner` crate's documentation) it carries steps 2
//! and 6: batches and weights travel through [`Reliable`] publishers on [`keys`].
//!
//! Sessions are used synchronously (`zenoh::Wait`): the training loops are CPU-bound and
//! single-threaded, and zenoh runs its own runtime underneath.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use clap::Args;
pub use zenoh;
use zenoh::Wait;
use zenoh::qos::CongestionControl;

pub mod keys;

pub use keys::Keys;

/// How a process joins the zenoh network. All three binaries take these flags.
#[derive(Args, Clone, Debug, Default)]
pub struct ConnectArgs {
    /// Endpoints to connect to, e.g. `tcp/127.0.0.1:7447` (repeatable).
    #[arg(long = "connect", value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447` (repeatable).
    #[arg(long = "listen", value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// A zenoh JSON5 configuration file; `--connect`/`--listen` are applied on top.
    #[arg(long = "config", value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Key prefix of this run, so several runs can share a router.
    #[arg(long = "prefix", default_value = keys::DEFAULT_PREFIX)]
    pub prefix: String,
}

/// Why a session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    #[error("reading zenoh config {path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("invalid zenoh configuration: {0}")]
    Config(String),
    #[error("opening the zenoh session: {0}")]
    Open(String),
}

impl ConnectArgs {
    /// Peer mode with multicast scouting off and only the given endpoints: nothing leaves the
    /// machine unless asked to.
    pub fn zenoh_config(&self) -> Result<zenoh::Config, ConnectError> {
        let mut config = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|source| ConnectError::Read {
                    path: path.display().to_string(),
                    source,
                })?;
                zenoh::Config::from_json5(&text)
                    .map_err(|e| ConnectError::Config(format!("{}: {e}", path.display())))?
            }
            None => {
                let mut c = zenoh::Config::default();
                let set = |c: &mut zenoh::Config, k: &str, v: &str| {
                    c.insert_json5(k, v)
                        .map_err(|e| ConnectError::Config(format!("{k}: {e}")))
                };
                set(&mut c, "mode", "\"peer\"")?;
                set(&mut c, "scouting/multicast/enabled", "false")?;
                set(&mut c, "listen/endpoints", "[]")?;
                c
            }
        };
        let list = |v: &[String]| {
            serde_json::to_string(v).map_err(|e| ConnectError::Config(e.to_string()))
        };
        if !self.connect.is_empty() {
            config
                .insert_json5("connect/endpoints", &list(&self.connect)?)
                .map_err(|e| ConnectError::Config(format!("connect: {e}")))?;
        }
        if !self.listen.is_empty() {
            config
                .insert_json5("listen/endpoints", &list(&self.listen)?)
                .map_err(|e| ConnectError::Config(format!("listen: {e}")))?;
        }
        Ok(config)
    }

    pub fn keys(&self) -> Keys {
        Keys::new(&self.prefix)
    }
}

/// Opens a session as `args` say.
pub fn open(args: &ConnectArgs) -> Result<zenoh::Session, ConnectError> {
    let config = args.zenoh_config()?;
    zenoh::open(config)
        .wait()
        .map_err(|e| ConnectError::Open(e.to_string()))
}

/// A publisher that blocks under congestion rather than dropping.
pub struct Reliable {
    publisher: zenoh::pubsub::Publisher<'static>,
}

impl Reliable {
    pub fn declare(session: &zenoh::Session, key: String) -> zenoh::Result<Self> {
        let publisher = session
            .declare_publisher(key)
            .congestion_control(CongestionControl::Block)
            .wait()?;
        Ok(Reliable { publisher })
    }

    pub fn put(&self, bytes: Vec<u8>) -> zenoh::Result<()> {
        self.publisher.put(bytes).wait()
    }
}

/// Counts of messages a service refused, by reason.
#[derive(Debug, Default)]
pub struct Counters {
    pub wrong_version: AtomicU64,
    pub malformed: AtomicU64,
    pub stale: AtomicU64,
    pub accepted: AtomicU64,
}

impl Counters {
    /// Records a refused message and logs why.
    pub fn reject(&self, what: &str, err: &proto::wire::WireError) {
        match err {
            proto::wire::WireError::Version { got, expected } => {
                self.wrong_version.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(
                    "rejected a {what} from protocol version {got} (this build speaks {expected})"
                );
            }
            e => {
                self.malformed.fetch_add(1, Ordering::Relaxed);
                // Decoder messages can quote the offending input, which a client controls.
                let text = e.to_string();
                tracing::warn!("rejected a malformed {what}: {}", Abbrev::new(&text));
            }
        }
    }

    /// The counts so far, each read on its own (relaxed), so they need not be one instant's.
    pub fn snapshot(&self) -> CounterSnapshot {
        CounterSnapshot {
            accepted: self.accepted.load(Ordering::Relaxed),
            wrong_version: self.wrong_version.load(Ordering::Relaxed),
            malformed: self.malformed.load(Ordering::Relaxed),
            stale: self.stale.load(Ordering::Relaxed),
        }
    }
}

/// What [`Counters::snapshot`] read: the messages a service accepted and refused, by reason.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CounterSnapshot {
    /// Messages decoded and handled.
    pub accepted: u64,
    /// Messages refused for another protocol version.
    pub wrong_version: u64,
    /// Messages refused as undecodable.
    pub malformed: u64,
    /// Messages dropped as stale.
    pub stale: u64,
}

/// Longest detail a refusal log line carries: a reason, never the payload.
const MAX_DETAIL: usize = 240;

/// Logs a refused message with its sender and reason. The detail is cut short, so a message
/// whose error quotes its content cannot flood the log.
pub fn log_refusal(what: &str, sender: &str, reason: &str, detail: &dyn std::fmt::Display) {
    let mut d = detail.to_string();
    if let Some((i, _)) = d.char_indices().nth(MAX_DETAIL) {
        d.truncate(i);
        d.push('…');
    }
    tracing::warn!(
        sender = %proto::rejections::label(sender),
        reason,
        "rejected a {what} from {}: {d}",
        proto::rejections::label(sender)
    );
}

/// Exponential backoff for reconnect loops: 100 ms doubling to `max`.
pub struct Backoff {
    next: Duration,
    max: Duration,
}

impl Backoff {
    pub fn new(max: Duration) -> Self {
        Backoff {
            next: Duration::from_millis(100),
            max,
        }
    }

    /// Sleeps, then lengthens the next wait.
    pub fn wait(&mut self) {
        std::thread::sleep(self.delay());
    }

    /// The current wait, for a caller that waits on something else meanwhile (a channel
    /// with a timeout); lengthens the next one.
    pub fn delay(&mut self) -> Duration {
        let d = self.next;
        self.next = (self.next * 2).min(self.max);
        d
    }
}

/// Text that came from a client, shortened for a log line: at most [`Abbrev::CHARS`]
/// characters, then `… (N bytes)`, so a 10 MB formula costs a log line, not 10 MB of log.
#[derive(Clone, Copy, Debug)]
pub struct Abbrev<'a> {
    text: &'a str,
    chars: usize,
}

impl<'a> Abbrev<'a> {
    /// Characters shown by default.
    pub const CHARS: usize = 200;

    pub fn new(text: &'a str) -> Self {
        Abbrev::with_chars(text, Abbrev::CHARS)
    }

    /// Shows at most `chars` characters.
    pub fn with_chars(text: &'a str, chars: usize) -> Self {
        Abbrev { text, chars }
    }
}

impl std::fmt::Display for Abbrev<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.text.char_indices().nth(self.chars) {
            None => f.write_str(self.text),
            Some((cut, _)) => write!(f, "{}… ({} bytes)", &self.text[..cut], self.text.len()),
        }
    }
}

/// A loopback TCP port that nobody listens on now and that the kernel will not hand out as the
/// source port of an outgoing connection.
///
/// `bind(127.0.0.1:0)` returns a port from the ephemeral range, and any process that connects
/// somewhere (a zenoh peer, say) may be given the same port as its source before our listener
/// binds it. So ports are taken below the ephemeral range, walked from a per-process offset so
/// that concurrent test processes start apart, and never handed out twice by one process.
pub fn loopback_port() -> std::io::Result<u16> {
    use std::sync::atomic::AtomicU32;
    static NEXT: AtomicU32 = AtomicU32::new(u32::MAX);
    let (lo, hi) = outside_ephemeral_range();
    let span = u32::from(hi - lo);
    if NEXT.load(Ordering::Relaxed) == u32::MAX {
        let offset = std::process::id().wrapping_mul(2_654_435_761) % span;
        let _ = NEXT.compare_exchange(u32::MAX, offset, Ordering::Relaxed, Ordering::Relaxed);
    }
    for _ in 0..span {
        let k = NEXT.fetch_add(1, Ordering::Relaxed) % span;
        let port = lo + k as u16;
        if std::net::TcpListener::bind(("127.0.0.1", port)).is_ok() {
            return Ok(port);
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::AddrInUse,
        format!("no free loopback port in {lo}..{hi}"),
    ))
}

/// The largest port range outside the kernel's ephemeral range
/// (`/proc/sys/net/ipv4/ip_local_port_range`, Linux's default 32768–60999), above 1023.
fn outside_ephemeral_range() -> (u16, u16) {
    let (eph_lo, eph_hi) = std::fs::read_to_string("/proc/sys/net/ipv4/ip_local_port_range")
        .ok()
        .and_then(|s| {
            let mut it = s.split_whitespace().map(|x| x.parse::<u16>().ok());
            Some((it.next()??, it.next()??))
        })
        .unwrap_or((32768, 60999));
    let below = (1024u16, eph_lo.max(1024));
    let above = (eph_hi.saturating_add(1).max(1024), u16::MAX);
    if below.1 - below.0 >= above.1 - above.0 {
        below
    } else {
        above
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_from_100_ms_to_its_cap() {
        let mut b = Backoff::new(Duration::from_millis(1000));
        let delays: Vec<u128> = (0..7).map(|_| b.delay().as_millis()).collect();
        assert_eq!(delays, [100, 200, 400, 800, 1000, 1000, 1000]);
    }

    #[test]
    fn default_config_is_a_quiet_peer() {
        let args = ConnectArgs {
            connect: vec!["tcp/127.0.0.1:17447".into()],
            prefix: "run1".into(),
            ..ConnectArgs::default()
        };
        let c = args.zenoh_config().unwrap();
        let json = format!("{c}");
        assert!(json.contains("17447"), "{json}");
        assert_eq!(args.keys().ldba(), "run1/automaton/ldba");
        let bad = ConnectArgs {
            config: Some("/nonexistent/zenoh.json5".into()),
            ..ConnectArgs::default()
        };
        assert!(bad.zenoh_config().is_err());
    }

    /// The secured cluster's configuration is one zenoh accepts, TLS listeners included, with
    /// access control on and the roles' rules in place.
    #[test]
    fn the_secure_cluster_config_loads() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/zenoh/secure.json5");
        let args = ConnectArgs {
            config: Some(path),
            listen: vec!["tls/0.0.0.0:7447".into()],
            connect: vec!["tls/automaton:7448".into()],
            ..ConnectArgs::default()
        };
        let c = args.zenoh_config().expect("secure.json5 parses");
        let json: serde_json::Value = serde_json::from_str(&format!("{c}")).expect("JSON");
        let acl = &json["access_control"];
        assert_eq!(acl["enabled"], true);
        let rules: Vec<&str> = acl["rules"]
            .as_array()
            .expect("rules")
            .iter()
            .filter_map(|r| r["id"].as_str())
            .collect();
        for id in ["weights", "trajectories", "automaton-answers"] {
            assert!(rules.contains(&id), "{rules:?}");
        }
        assert_eq!(json["transport"]["link"]["tls"]["enable_mtls"], true);
        // Only the TLS listener asked for, only TLS links, no gossiped peers.
        assert_eq!(
            json["listen"]["endpoints"],
            serde_json::json!(["tls/0.0.0.0:7447"])
        );
        assert_eq!(
            json["transport"]["link"]["protocols"],
            serde_json::json!(["tls"])
        );
        assert_eq!(json["scouting"]["gossip"]["enabled"], false);
    }

    #[test]
    fn long_text_is_cut_at_a_character_boundary() {
        assert_eq!(Abbrev::new("F a").to_string(), "F a");
        let long = "é".repeat(300);
        let shown = Abbrev::with_chars(&long, 10).to_string();
        assert_eq!(shown, format!("{}… (600 bytes)", "é".repeat(10)));
        let exact = "x".repeat(Abbrev::CHARS);
        assert_eq!(Abbrev::new(&exact).to_string(), exact);
    }

    #[test]
    fn loopback_ports_are_distinct_bindable_and_not_ephemeral() {
        let (lo, hi) = outside_ephemeral_range();
        let ports: Vec<u16> = (0..50).map(|_| loopback_port().unwrap()).collect();
        let distinct: std::collections::HashSet<u16> = ports.iter().copied().collect();
        assert_eq!(distinct.len(), ports.len(), "{ports:?}");
        for &p in &ports {
            assert!((lo..hi).contains(&p), "{p} outside {lo}..{hi}");
        }
    }
}
