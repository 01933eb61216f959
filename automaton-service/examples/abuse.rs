//! The automaton service under abuse (issue 10, section 3): the figures of the closing note.
//!
//! ```sh
//! cargo build --release -p automaton-service
//! cargo run --release -p automaton-service --example abuse               # against the binary
//! cargo run --release -p automaton-service --example abuse -- calibrate  # estimate vs heap
//! ```
//!
//! `service` (the default) starts `target/release/automaton-service serve` (or the binary in
//! `$AUTOMATON_SERVICE`) with its defaults (`--max-memory 1GB`, 2 s / 256 MB per request, two
//! workers) and measures, reading the server's resident memory from `/proc`:
//! 1. the time to the reply of every abusive request of the issue;
//! 2. the latency of cheap queries (each a formula not seen before) while 200 expensive ones
//!    are queued, and the peak resident memory meanwhile;
//! 3. resident memory after 5,000 distinct formulas (each asked for its LDBA and sequences);
//! 4. the time from SIGTERM to exit with a translation in flight.
//!
//! `ABUSE_SERVER_LOG=FILE` keeps the server's log. `calibrate` translates in this process,
//! with the counting allocator installed, and compares the bytes the meter charged with the
//! heap's real peak.

use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use automaton_service::alloc::{self, CountingAllocator};
use automaton_service::budget::{Budget, Bytes, Meter};
use automaton_service::{Error, Options, translate};
use transport::zenoh::bytes::Encoding;
use transport::zenoh::handlers::FifoChannelHandler;
use transport::zenoh::query::Reply;
use transport::zenoh::{self, Wait};
use transport::{ConnectArgs, Keys};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

fn nested_until(prefix: &str, n: usize) -> String {
    let mut f = format!("{prefix}{n}");
    for i in (0..n).rev() {
        f = format!("{prefix}{i} U ({f})");
    }
    f
}

fn conjunction(n: usize, term: impl Fn(usize) -> String) -> String {
    (0..n).map(term).collect::<Vec<_>>().join(" & ")
}

/// The expensive formula families of the issue, over atoms named by `tag`.
fn expensive(i: usize) -> String {
    let tag = format!("x{i}_");
    match i % 3 {
        0 => nested_until(&tag, 30),
        1 => conjunction(8, |j| format!("(G F {tag}a{j} -> G F {tag}b{j})")),
        _ => conjunction(12, |j| format!("(F {tag}a{j} | G {tag}b{j})")),
    }
}

fn cheap(i: usize) -> String {
    format!("F (c{i} & F d{i}) & G !e{i}")
}

fn main() {
    match std::env::args().nth(1).as_deref() {
        Some("calibrate") => calibrate(),
        None | Some("service") => service(),
        Some(other) => {
            eprintln!("usage: abuse [service|calibrate] (not {other:?})");
            std::process::exit(2);
        }
    }
}

/// Estimated bytes (the meter) against the heap's peak, per formula.
fn calibrate() {
    let memory = 256 << 20;
    let budget = Budget {
        time: Duration::from_secs(30),
        memory,
    };
    println!(
        "{:<28} {:>9} {:>12} {:>12} {:>7}  outcome",
        "formula", "ms", "estimated", "heap peak", "ratio"
    );
    let specs = proto::specs::paper_specs();
    let mut cases: Vec<(String, String)> = vec![
        ("p0 U (… p30)".into(), nested_until("p", 30)),
        ("8 × (GF a -> GF b)".into(), expensive(1)),
        ("12 × (F a | G b)".into(), expensive(2)),
        (
            "5 × (GF a -> GF b)".into(),
            conjunction(5, |j| format!("(G F a{j} -> G F b{j})")),
        ),
        ("p0 U (… p12)".into(), nested_until("p", 12)),
    ];
    for name in ["phi8", "phi3", "phi14"] {
        if let Some(s) = specs.iter().find(|s| s.name == name) {
            cases.push((name.to_string(), s.formula.clone()));
        }
    }
    for (name, formula) in cases {
        let before = alloc::heap_bytes().unwrap_or(0);
        alloc::reset_peak();
        let options = Options {
            meter: Meter::new(budget, Instant::now()),
            ..Options::default()
        };
        let start = Instant::now();
        let result = translate(&formula, &options);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let peak = alloc::peak_heap_bytes().unwrap_or(0).saturating_sub(before);
        let (estimated, outcome) = match &result {
            Ok(l) => (l.construction_bytes, format!("{} states", l.num_states())),
            Err(Error::Budget(e)) => (e.used, format!("{:?}", e.overrun)),
            Err(e) => (0, e.to_string()),
        };
        println!(
            "{:<28} {:>9.1} {:>12} {:>12} {:>7.2}  {}",
            name,
            ms,
            Bytes(estimated).to_string(),
            Bytes(peak).to_string(),
            estimated as f64 / peak.max(1) as f64,
            outcome
        );
        drop(result);
    }
}

fn free_port() -> u16 {
    transport::loopback_port().expect("a free loopback port")
}

/// The server's resident memory now and at its peak, from /proc (bytes).
fn rss(pid: u32) -> (usize, usize) {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<usize>().ok())
            .map_or(0, |kb| kb * 1024)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// The highest resident memory of a process, sampled every 5 ms on a thread.
struct PeakRss {
    sampling: Arc<AtomicBool>,
    peak: Arc<AtomicU64>,
    thread: std::thread::JoinHandle<()>,
}

impl PeakRss {
    fn sample(pid: u32) -> PeakRss {
        let sampling = Arc::new(AtomicBool::new(true));
        let peak = Arc::new(AtomicU64::new(0));
        let (s, p) = (Arc::clone(&sampling), Arc::clone(&peak));
        let thread = std::thread::spawn(move || {
            while s.load(Ordering::Relaxed) {
                p.fetch_max(rss(pid).0 as u64, Ordering::Relaxed);
                std::thread::sleep(Duration::from_millis(5));
            }
        });
        PeakRss {
            sampling,
            peak,
            thread,
        }
    }

    /// Stops sampling; the peak in bytes.
    fn stop(self) -> usize {
        self.sampling.store(false, Ordering::Relaxed);
        let _ = self.thread.join();
        self.peak.load(Ordering::Relaxed) as usize
    }
}

struct Server {
    child: Child,
    session: zenoh::Session,
    keys: Keys,
}

impl Server {
    fn start() -> Server {
        let bin = std::env::var("AUTOMATON_SERVICE")
            .unwrap_or_else(|_| "target/release/automaton-service".to_string());
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        // `ABUSE_SERVER_LOG=FILE` keeps the server's log (set RUST_LOG for more).
        let log = match std::env::var("ABUSE_SERVER_LOG") {
            Ok(path) => Stdio::from(std::fs::File::create(&path).expect("the server log file")),
            Err(_) => Stdio::null(),
        };
        let child = Command::new(&bin)
            .args(["serve", "--listen", &endpoint, "--prefix", "abuse"])
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("starting {bin}: {e} (build it, or set AUTOMATON_SERVICE)"));
        let args = ConnectArgs {
            connect: vec![endpoint],
            prefix: "abuse".into(),
            ..ConnectArgs::default()
        };
        let session = transport::open(&args).expect("client session");
        let keys = Keys::new("abuse");
        let client = automaton_service::client::AutomatonClient::new(
            session.clone(),
            keys.clone(),
            Duration::from_secs(10),
        );
        client
            .wait_for_service(Duration::from_secs(20))
            .expect("the service becomes visible");
        Server {
            child,
            session,
            keys,
        }
    }

    fn send(&self, key: &str, body: String) -> FifoChannelHandler<Reply> {
        self.session
            .get(key)
            .payload(body)
            .encoding(Encoding::APPLICATION_JSON)
            .timeout(Duration::from_secs(120))
            .wait()
            .expect("get")
    }

    fn ldba(&self, formula: &str) -> FifoChannelHandler<Reply> {
        let body = serde_json::json!({ "formula": formula }).to_string();
        self.send(&self.keys.ldba(), body)
    }
}

/// Waits for a reply: whether it was ok, and its text, shortened.
fn outcome(r: &FifoChannelHandler<Reply>) -> (bool, String) {
    let reply = r.recv().expect("a reply");
    let (ok, bytes) = match reply.into_result() {
        Ok(s) => (true, s.payload().to_bytes().into_owned()),
        Err(e) => (false, e.payload().to_bytes().into_owned()),
    };
    let text = if ok {
        format!("ok, {} B", bytes.len())
    } else {
        let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap_or_default();
        v["error"].as_str().unwrap_or("?").to_string()
    };
    (ok, text)
}

fn pct(xs: &[f64], p: f64) -> f64 {
    let i = ((xs.len() as f64 - 1.0) * p).round() as usize;
    xs[i.min(xs.len() - 1)]
}

fn service() {
    let server = Server::start();
    let pid = server.child.id();
    println!("server pid {pid}, resident at start {}", Bytes(rss(pid).0));

    // 1. Each abusive request alone: time to its reply.
    println!("\n1. abusive requests, one at a time (default budget 2 s / 256 MB)");
    let huge = "a | ".repeat(2_621_440) + "a";
    let mid = "a & ".repeat(384 * 1024) + "a";
    let requests: Vec<(&str, String, String)> = vec![
        (
            "at_most k = 10^12",
            server.keys.ldba(),
            r#"{"formula":"F a","constraints":[{"at_most":[1000000000000,[]]}]}"#.into(),
        ),
        (
            "at_most k = 2^64-1",
            server.keys.ldba(),
            r#"{"formula":"F a","constraints":[{"at_most":[18446744073709551615,[]]}]}"#.into(),
        ),
        (
            "p0 U (p1 U (… p30))",
            server.keys.ldba(),
            serde_json::json!({ "formula": nested_until("p", 30) }).to_string(),
        ),
        (
            "8 × (GF a -> GF b)",
            server.keys.ldba(),
            serde_json::json!({ "formula": expensive(1) }).to_string(),
        ),
        (
            "12 × (F a | G b)",
            server.keys.ldba(),
            serde_json::json!({ "formula": expensive(2) }).to_string(),
        ),
        (
            "10 MB formula",
            server.keys.ldba(),
            serde_json::json!({ "formula": huge }).to_string(),
        ),
        (
            "1.5 MB formula",
            server.keys.ldba(),
            serde_json::json!({ "formula": mid }).to_string(),
        ),
    ];
    for (name, key, body) in requests {
        let start = Instant::now();
        let r = server.send(&key, body);
        let (_, text) = outcome(&r);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let short: String = text.chars().take(150).collect();
        println!("  {name:<22} {ms:>8.1} ms  {short}");
    }
    let (now, peak) = rss(pid);
    println!("  resident {} (peak so far {})", Bytes(now), Bytes(peak));

    // 2. 200 expensive queued, cheap ones meanwhile.
    println!("\n2. 200 expensive queries queued, then cheap ones (new formulae) every 20 ms");
    let sampler = PeakRss::sample(pid);
    let load_start = Instant::now();
    let queued: Vec<_> = (0..200).map(|i| server.ldba(&expensive(i))).collect();
    let mut latencies = Vec::new();
    let mut pending_at_reply = Vec::new();
    for i in 0..60 {
        let start = Instant::now();
        let r = server.ldba(&cheap(i));
        let (ok, text) = outcome(&r);
        assert!(ok, "cheap query {i}: {text}");
        latencies.push(start.elapsed().as_secs_f64() * 1e3);
        pending_at_reply.push(
            queued
                .iter()
                .filter(|q| matches!(q.try_recv(), Ok(None)))
                .count(),
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut last_expensive = 0.0f64;
    let mut kinds = std::collections::BTreeMap::<String, usize>::new();
    for q in &queued {
        let (ok, text) = outcome(q);
        last_expensive = last_expensive.max(load_start.elapsed().as_secs_f64());
        let kind = if ok {
            "ok".to_string()
        } else if text.contains("waited") {
            "expired in the queue".to_string()
        } else if text.contains("out of time") {
            "out of time".to_string()
        } else if text.contains("out of memory") {
            "out of memory".to_string()
        } else {
            text.chars().take(60).collect()
        };
        *kinds.entry(kind).or_default() += 1;
    }
    let peak_rss = sampler.stop();
    // Latencies while most of the 200 were still unanswered.
    let mut busy: Vec<f64> = latencies
        .iter()
        .zip(&pending_at_reply)
        .filter(|&(_, &p)| p >= 100)
        .map(|(&l, _)| l)
        .collect();
    busy.sort_by(|a, b| a.total_cmp(b));
    let mut all = latencies.clone();
    all.sort_by(|a, b| a.total_cmp(b));
    if !busy.is_empty() {
        println!(
            "  cheap query while ≥ 100 of the 200 were unanswered ({} queries): p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
            busy.len(),
            pct(&busy, 0.5),
            pct(&busy, 0.99),
            busy[busy.len() - 1]
        );
    }
    println!(
        "  cheap query, all {}: p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms; unanswered expensive at each reply: {:?}",
        all.len(),
        pct(&all, 0.5),
        pct(&all, 0.99),
        all[all.len() - 1],
        &pending_at_reply[..pending_at_reply.len().min(12)]
    );
    println!(
        "  the 200 expensive: {kinds:?}, last reply {last_expensive:.2} s after they were sent"
    );
    println!(
        "  peak resident during the load {} (VmHWM {})",
        Bytes(peak_rss),
        Bytes(rss(pid).1)
    );

    // 2b. The heaviest case for memory: both workers on requests that fill their budget.
    println!("\n2b. 20 memory-heavy queries at once (p0 U (… p30) over fresh atoms)");
    let heavy_start = Instant::now();
    let sampler = PeakRss::sample(pid);
    let heavy: Vec<_> = (0..20)
        .map(|i| server.ldba(&nested_until(&format!("h{i}_"), 30)))
        .collect();
    let mut kinds = std::collections::BTreeMap::<String, usize>::new();
    for q in &heavy {
        let (_, text) = outcome(q);
        let kind: String = text
            .split(';')
            .next()
            .unwrap_or("")
            .chars()
            .take(48)
            .collect();
        *kinds.entry(kind).or_default() += 1;
    }
    let peak_rss = sampler.stop();
    println!(
        "  {:.2} s; {kinds:?}; peak resident {}",
        heavy_start.elapsed().as_secs_f64(),
        Bytes(peak_rss)
    );

    // 3. 5,000 distinct formulae.
    println!("\n3. 5,000 distinct formulae, LDBA then sequences from state 1, 8 at a time");
    let start = Instant::now();
    std::thread::scope(|scope| {
        for t in 0..8 {
            let server = &server;
            scope.spawn(move || {
                for i in (t..5000).step_by(8) {
                    let f = format!("F (g{i} & F (h{i} | X k{i})) & G (m{i} -> F n{i})");
                    let (ok, text) = outcome(&server.ldba(&f));
                    assert!(ok, "{f}: {text}");
                    let body = serde_json::json!({ "formula": f, "state": 1 }).to_string();
                    let (ok, text) = outcome(&server.send(&server.keys.sequences(), body));
                    assert!(ok, "{f}: {text}");
                }
            });
        }
    });
    let (now, peak) = rss(pid);
    println!(
        "  {:.1} s; resident after {} (peak since start {})",
        start.elapsed().as_secs_f64(),
        Bytes(now),
        Bytes(peak)
    );

    // 4. SIGTERM with a translation in flight.
    println!("\n4. SIGTERM with translations in flight");
    let mut server = server;
    let in_flight: Vec<_> = (0..4).map(|i| server.ldba(&expensive(1000 + i))).collect();
    std::thread::sleep(Duration::from_millis(300));
    let start = Instant::now();
    let _ = Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status();
    let status = loop {
        if let Ok(Some(status)) = server.child.try_wait() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(30) {
            let _ = server.child.kill();
            panic!("no exit 30 s after SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    println!(
        "  exited {:?} {:.1} ms after SIGTERM; in-flight replies: {:?}",
        status,
        start.elapsed().as_secs_f64() * 1e3,
        in_flight
            .iter()
            .map(|r| outcome(r).1.chars().take(70).collect::<String>())
            .collect::<Vec<_>>()
    );
    let _ = server.session.close().wait();
}
