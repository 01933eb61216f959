//! Automaton query round trips over zenoh.
//!
//! `cargo bench -p automaton-service --bench service` starts, in one process, a service
//! session listening on a free tcp port of 127.0.0.1 and a client session connected to it,
//! then times query → reply round trips (p50, p99, in µs):
//! - `echo 8 B`: a bare queryable answering 8 bytes, zenoh's floor on this machine;
//! - cached LDBA queries through [`AutomatonClient`] (binary envelope, decoded), a small
//!   paper formula and the largest finite one (φ8);
//! - uncached LDBA queries: a formula not seen before each time (a fresh atom name);
//! - cached sequence queries over all of φ8's states;
//! - the cached φ8 envelope reply as bytes, without decoding it;
//! - JSON-mode cached queries (raw bytes in, the CLI's JSON text out), and once with the
//!   client parsing the reply.
//!
//! The rows are interleaved (one query of each per round), so load from other processes
//! spreads over all of them alike. `N=2000` changes the number of timed rounds (default 1000).
//! Speed targets: cached queries within a few tens of µs of the echo floor; an uncached query
//! costs the round trip plus one translation (see the `translate` bench).

use std::time::{Duration, Instant};

use automaton_service::client::AutomatonClient;
use automaton_service::service::{AutomatonService, ServiceConfig};
use proto::automaton::{LdbaJson, SequencesJson};
use proto::specs::paper_specs;
use proto::wire::{self, AutomatonRequest, Message};
use transport::zenoh::bytes::Encoding;
use transport::zenoh::{self, Wait};
use transport::{ConnectArgs, Keys};

const SMALL: &str = "F (pos0 & F (pos1 & F pos2))";

fn free_port() -> u16 {
    transport::loopback_port().expect("a free loopback port")
}

fn request(formula: &str, state: Option<usize>) -> AutomatonRequest {
    AutomatonRequest {
        formula: formula.to_string(),
        exclusive: false,
        constraints: Vec::new(),
        state,
    }
}

/// One query; the payload of its (ok) reply.
fn raw_get(session: &zenoh::Session, key: &str, payload: Vec<u8>, encoding: Encoding) -> Vec<u8> {
    let replies = session
        .get(key)
        .payload(payload)
        .encoding(encoding)
        .timeout(Duration::from_secs(10))
        .wait()
        .expect("get");
    let reply = replies.recv().expect("a reply");
    let sample = reply.into_result().expect("an ok reply");
    sample.payload().to_bytes().into_owned()
}

fn json_get(session: &zenoh::Session, key: &str, body: &str) -> Vec<u8> {
    raw_get(
        session,
        key,
        body.as_bytes().to_vec(),
        Encoding::APPLICATION_JSON,
    )
}

/// What a timed query returns; checked and measured after the timing.
enum Out {
    /// Opaque bytes (the echo).
    Raw(Vec<u8>),
    Ldba(LdbaJson),
    Sequences(SequencesJson),
    /// A binary reply's bytes.
    Envelope(Vec<u8>),
    /// A JSON reply's bytes: an LDBA, or sequences.
    Json(Vec<u8>, bool),
    /// A JSON LDBA reply parsed, and its size.
    Parsed(Box<LdbaJson>, usize),
}

impl Out {
    /// The reply's size on the wire, after checking it is what was asked for.
    fn size(self) -> usize {
        match self {
            Out::Raw(b) => b.len(),
            Out::Ldba(l) => wire::encode(&Message::Ldba(Box::new(l))).len(),
            Out::Sequences(s) => wire::encode(&Message::Sequences(s)).len(),
            Out::Envelope(b) => match wire::decode(&b) {
                Ok(Message::Ldba(_)) => b.len(),
                other => panic!("not an LDBA: {other:?}"),
            },
            Out::Json(b, true) => {
                let l: LdbaJson = serde_json::from_slice(&b).expect("an LdbaJson");
                assert!(!l.states.is_empty());
                b.len()
            }
            Out::Parsed(l, len) => {
                assert!(!l.states.is_empty());
                len
            }
            Out::Json(b, false) => {
                let s: SequencesJson = serde_json::from_slice(&b).expect("a SequencesJson");
                assert!(!s.sequences.is_empty());
                b.len()
            }
        }
    }
}

type Case<'a> = (&'static str, Box<dyn FnMut(usize) -> Out + 'a>);

fn pct(xs: &[f64], p: f64) -> f64 {
    let i = ((xs.len() as f64 - 1.0) * p).round() as usize;
    xs[i.min(xs.len() - 1)]
}

fn main() {
    let rounds: usize = std::env::var("N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let server_args = ConnectArgs {
        listen: vec![endpoint.clone()],
        prefix: "bench".into(),
        ..ConnectArgs::default()
    };
    let client_args = ConnectArgs {
        connect: vec![endpoint],
        prefix: "bench".into(),
        ..ConnectArgs::default()
    };
    let keys = Keys::new("bench");
    let server = transport::open(&server_args).expect("service session");
    let config = ServiceConfig::default();
    let workers = config.workers;
    let service = AutomatonService::start(&server, &keys, config).expect("service");
    let echo = server
        .declare_queryable("bench/echo")
        .callback(|q| {
            let _ = q.reply(q.key_expr().clone(), vec![0u8; 8]).wait();
        })
        .wait()
        .expect("echo queryable");
    let session = transport::open(&client_args).expect("client session");
    let client = AutomatonClient::new(session.clone(), keys.clone(), Duration::from_secs(10));
    client
        .wait_for_service(Duration::from_secs(10))
        .expect("service visible");

    let phi8 = paper_specs()
        .into_iter()
        .find(|s| s.name == "phi8")
        .map(|s| s.formula)
        .expect("phi8 in the paper's table");
    let phi8_states = client
        .ldba(&request(&phi8, None))
        .expect("phi8")
        .states
        .len();
    let small = request(SMALL, None);
    let big = request(&phi8, None);
    let raw_phi8 = wire::encode(&Message::AutomatonRequest(big.clone()));
    let body_small = serde_json::json!({ "formula": SMALL, "exclusive": false }).to_string();
    let body_phi8 = serde_json::json!({ "formula": phi8, "exclusive": false }).to_string();
    let (s, c, k) = (&session, &client, &keys);

    let mut cases: Vec<Case> = vec![
        (
            "echo 8 B (zenoh floor)",
            Box::new(|_| {
                Out::Raw(raw_get(
                    s,
                    "bench/echo",
                    vec![0u8; 8],
                    Encoding::APPLICATION_OCTET_STREAM,
                ))
            }),
        ),
        (
            "ldba cached, small",
            Box::new(|_| Out::Ldba(c.ldba(&small).expect("ldba"))),
        ),
        (
            "ldba cached, phi8",
            Box::new(|_| Out::Ldba(c.ldba(&big).expect("ldba"))),
        ),
        (
            "ldba cached, phi8, bytes only",
            Box::new(|_| {
                Out::Envelope(raw_get(
                    s,
                    &k.ldba(),
                    raw_phi8.clone(),
                    Encoding::APPLICATION_OCTET_STREAM,
                ))
            }),
        ),
        (
            "ldba uncached, small",
            Box::new(|i| {
                let r = request(&format!("F (pos0 & F (pos1 & F fresh{i}))"), None);
                Out::Ldba(c.ldba(&r).expect("ldba"))
            }),
        ),
        (
            "ldba uncached, phi8",
            Box::new(|i| {
                let r = request(&phi8.replace("at3", &format!("fresh{i}")), None);
                Out::Ldba(c.ldba(&r).expect("ldba"))
            }),
        ),
        (
            "sequences cached, phi8",
            Box::new(|i| {
                let r = request(&phi8, Some(i % phi8_states));
                Out::Sequences(c.sequences(&r).expect("sequences"))
            }),
        ),
        (
            "json ldba cached, small",
            Box::new(|_| Out::Json(json_get(s, &k.ldba(), &body_small), true)),
        ),
        (
            "json ldba cached, phi8",
            Box::new(|_| Out::Json(json_get(s, &k.ldba(), &body_phi8), true)),
        ),
        (
            "json ldba cached, phi8, parsed",
            Box::new(|_| {
                let bytes = json_get(s, &k.ldba(), &body_phi8);
                let l: LdbaJson = serde_json::from_slice(&bytes).expect("an LdbaJson");
                Out::Parsed(Box::new(l), bytes.len())
            }),
        ),
        (
            "json sequences cached, phi8",
            Box::new(|i| {
                let body =
                    serde_json::json!({ "formula": phi8, "state": i % phi8_states }).to_string();
                Out::Json(json_get(s, &k.sequences(), &body), false)
            }),
        ),
    ];

    // Warm-up: every formula and every φ8 state is in the cache afterwards.
    let warmup = phi8_states.max(50);
    for i in 0..warmup {
        for (_, f) in cases.iter_mut() {
            f(i);
        }
    }
    let mut micros = vec![Vec::with_capacity(rounds); cases.len()];
    let mut last: Vec<Option<Out>> = (0..cases.len()).map(|_| None).collect();
    for i in warmup..warmup + rounds {
        for (j, (_, f)) in cases.iter_mut().enumerate() {
            let start = Instant::now();
            let out = f(i);
            micros[j].push(start.elapsed().as_secs_f64() * 1e6);
            last[j] = Some(out);
        }
    }

    println!(
        "automaton query round trip over zenoh tcp/127.0.0.1, one process, {workers} workers, \
         {rounds} interleaved rounds (µs)"
    );
    println!(
        "{:<32} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "query", "p50", "p99", "mean", "max", "reply B"
    );
    for (((name, _), xs), out) in cases.iter().zip(micros.iter_mut()).zip(last) {
        xs.sort_by(|a, b| a.total_cmp(b));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let size = out.map_or(0, Out::size);
        println!(
            "{:<32} {:>8.0} {:>8.0} {:>8.0} {:>8.0} {:>8}",
            name,
            pct(xs, 0.5),
            pct(xs, 0.99),
            mean,
            xs[xs.len() - 1],
            size,
        );
    }
    println!(
        "(client rows include decoding the envelope; \"bytes only\" and json rows stop at the \
         reply's bytes, \"parsed\" adds serde_json; reply B: the reply's size)"
    );
    let st = service.stats();
    println!(
        "service: {} requests, {} errors, cache {} hits / {} misses, {} cached",
        st.requests, st.errors, st.cache_hits, st.cache_misses, st.cached
    );
    drop(cases);
    drop(echo);
    service.shutdown();
    let _ = session.close().wait();
    let _ = server.close().wait();
}
