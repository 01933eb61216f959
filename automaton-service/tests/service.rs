//! The zenoh query service, end to end: a service session listening on a free tcp port of
//! 127.0.0.1, a client session connected to it, and the answers checked against the library
//! (and the CLI) computed locally.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use automaton_service::client::{AutomatonClient, ClientError};
use automaton_service::output::json::{LdbaJson, SequencesJson, ldba_json, sequences_json};
use automaton_service::service::{AutomatonService, ServiceConfig};
use automaton_service::{Options, SequenceOptions, translate};
use proto::Constraint;
use proto::wire::{self, AutomatonRequest, Message, PROTOCOL_VERSION};
use proto::{BoolFormula, Proposition};
use transport::zenoh::bytes::Encoding;
use transport::zenoh::{self, Wait};
use transport::{ConnectArgs, Keys};

const TIMEOUT: Duration = Duration::from_secs(10);

fn free_port() -> u16 {
    transport::loopback_port().expect("a free loopback port")
}

fn connect_args(prefix: &str, connect: Vec<String>, listen: Vec<String>) -> ConnectArgs {
    ConnectArgs {
        connect,
        listen,
        prefix: prefix.into(),
        ..ConnectArgs::default()
    }
}

/// A service and a client on two sessions joined over tcp loopback.
struct Setup {
    service: AutomatonService,
    client: AutomatonClient,
    session: zenoh::Session,
    keys: Keys,
    _server: zenoh::Session,
}

fn setup(prefix: &str, config: ServiceConfig) -> Setup {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let server = transport::open(&connect_args(prefix, vec![], vec![endpoint.clone()]))
        .expect("service session");
    let keys = Keys::new(prefix);
    let service = AutomatonService::start(&server, &keys, config).expect("service starts");
    let session =
        transport::open(&connect_args(prefix, vec![endpoint], vec![])).expect("client session");
    let client = AutomatonClient::new(session.clone(), keys.clone(), TIMEOUT);
    client
        .wait_for_service(TIMEOUT)
        .expect("the service becomes visible");
    Setup {
        service,
        client,
        session,
        keys,
        _server: server,
    }
}

fn request(formula: &str) -> AutomatonRequest {
    AutomatonRequest {
        formula: formula.into(),
        exclusive: false,
        constraints: Vec::new(),
        state: None,
    }
}

fn options(r: &AutomatonRequest) -> Options {
    let mut o = if r.exclusive {
        Options::exclusive()
    } else {
        Options::default()
    };
    o.constraints.extend(r.constraints.iter().cloned());
    o
}

fn local_ldba(r: &AutomatonRequest) -> LdbaJson {
    let mut ldba = translate(&r.formula, &options(r)).expect("translates locally");
    ldba_json(&mut ldba, &SequenceOptions::default())
}

fn local_sequences(r: &AutomatonRequest, state: usize) -> SequencesJson {
    let mut ldba = translate(&r.formula, &options(r)).expect("translates locally");
    sequences_json(&mut ldba, state, &SequenceOptions::default())
}

/// A raw query: the reply's ok flag, encoding and payload.
fn raw_get(
    session: &zenoh::Session,
    key: &str,
    payload: Vec<u8>,
    encoding: Option<Encoding>,
) -> (bool, String, Vec<u8>) {
    let mut get = session.get(key).payload(payload).timeout(TIMEOUT);
    if let Some(e) = encoding {
        get = get.encoding(e);
    }
    let replies = get.wait().expect("get");
    let reply = replies.recv().expect("a reply");
    match reply.into_result() {
        Ok(s) => (
            true,
            s.encoding().to_string(),
            s.payload().to_bytes().into_owned(),
        ),
        Err(e) => (
            false,
            e.encoding().to_string(),
            e.payload().to_bytes().into_owned(),
        ),
    }
}

fn json_error(bytes: &[u8]) -> String {
    let v: serde_json::Value = serde_json::from_slice(bytes).expect("the error reply is JSON");
    let obj = v.as_object().expect("an object");
    assert_eq!(obj.len(), 1, "only the error field: {v}");
    obj["error"].as_str().expect("a string error").to_string()
}

fn envelope_error(bytes: &[u8]) -> String {
    match wire::decode(bytes) {
        Ok(Message::Error(text)) => text,
        other => panic!("expected an error envelope, got {other:?}"),
    }
}

fn cli(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_automaton-service"))
        .args(args)
        .output()
        .expect("the CLI runs");
    assert!(out.status.success(), "{args:?}: {:?}", out);
    String::from_utf8(out.stdout).expect("utf-8")
}

fn phi(name: &str) -> String {
    proto::specs::paper_specs()
        .into_iter()
        .find(|s| s.name == name)
        .map(|s| s.formula)
        .expect("a paper formula")
}

#[test]
fn answers_match_the_library() {
    let t = setup("t_match", ServiceConfig::default());
    let mut requests = vec![
        request("F a & G !b"),
        request("F (pos0 & F (pos1 & F pos2))"),
        request(&phi("phi8")),
        request("G F a & G F b"),
        request("F G a & G F b"),
    ];
    let mut exclusive = request("F (at0 & F at1) & G !at2");
    exclusive.exclusive = true;
    requests.push(exclusive);
    let mut constrained = request("F rad(0.3) & G !rad(0.5)");
    constrained.constraints = vec![Constraint::Implies(
        Proposition::instance("rad", [0.5]),
        Proposition::instance("rad", [0.3]),
    )];
    requests.push(constrained);

    let mut epsilon_seen = false;
    for r in &requests {
        let remote = t.client.ldba(r).expect("an automaton");
        let local = local_ldba(r);
        assert_eq!(remote, local, "{}", r.formula);
        epsilon_seen |= !remote.epsilon.is_empty();
        for state in 0..remote.states.len().min(12) {
            let mut q = r.clone();
            q.state = Some(state);
            let remote = t.client.sequences(&q).expect("sequences");
            assert_eq!(
                remote,
                local_sequences(r, state),
                "{} from {state}",
                r.formula
            );
        }
        // No state: the initial one.
        let from_initial = t.client.sequences(r).expect("sequences");
        assert_eq!(from_initial.state, local.initial);
        assert_eq!(from_initial.sequences, local.sequences);
    }
    assert!(
        epsilon_seen,
        "the formulae should include an automaton with ε-jumps"
    );
    let s = t.service.stats();
    // Each formula translated once; every other query was served from the cache.
    assert_eq!(s.cache_misses, requests.len() as u64);
    assert_eq!(s.cache_hits + s.cache_misses, s.requests);
    assert_eq!((s.errors, s.malformed, s.wrong_version), (0, 0, 0));
}

#[test]
fn bad_requests_get_errors_and_the_service_keeps_serving() {
    let t = setup("t_bad", ServiceConfig::default());
    let err = t
        .client
        .ldba(&request("F (a & "))
        .expect_err("a syntax error");
    let ClientError::Service(text) = err else {
        panic!("expected a service error, got {err:?}");
    };
    assert!(text.contains("column 8"), "{text}");
    assert!(text.contains('^'), "the caret line: {text}");

    let mut out_of_range = request("F a");
    out_of_range.state = Some(99);
    let err = t.client.sequences(&out_of_range).expect_err("no state 99");
    assert!(
        matches!(&err, ClientError::Service(t) if t.contains("state 99 does not exist")),
        "{err:?}"
    );

    let mut impossible = request("F a");
    impossible.constraints = vec![Constraint::Formula(
        BoolFormula::parse("false").expect("a formula"),
    )];
    let err = t
        .client
        .ldba(&impossible)
        .expect_err("no assignment allowed");
    assert!(
        matches!(&err, ClientError::Service(t) if t.contains("constraint")),
        "{err:?}"
    );

    // Still serving, correctly.
    let r = request("G (a -> F b)");
    assert_eq!(t.client.ldba(&r).expect("served"), local_ldba(&r));
    let s = t.service.stats();
    assert_eq!((s.requests, s.errors, s.ok), (4, 3, 1));
    // Bad formulae are well-formed requests, not malformed messages.
    assert_eq!((s.malformed, s.wrong_version), (0, 0));
}

#[test]
fn json_mode_answers_what_the_cli_prints() {
    let t = setup("t_json", ServiceConfig::default());
    let formula = "F (at0 & F at1) & G !at2";
    let body = format!(r#"{{"formula": "{formula}", "exclusive": true}}"#);
    let (ok, encoding, bytes) = raw_get(
        &t.session,
        &t.keys.ldba(),
        body.clone().into_bytes(),
        Some(Encoding::APPLICATION_JSON),
    );
    assert!(ok);
    assert_eq!(encoding, "application/json");
    let text = String::from_utf8(bytes).expect("utf-8");
    assert_eq!(
        text,
        cli(&["ldba", "--format", "json", "--exclusive", formula])
    );
    let parsed: LdbaJson = serde_json::from_str(&text).expect("an LdbaJson");
    let mut r = request(formula);
    r.exclusive = true;
    assert_eq!(parsed, local_ldba(&r));

    // Without an encoding, a payload that starts with '{' is JSON too.
    let body = format!("  \n{{\"formula\": \"{formula}\", \"exclusive\": true, \"state\": 1}}");
    let (ok, encoding, bytes) = raw_get(&t.session, &t.keys.sequences(), body.into_bytes(), None);
    assert!(ok);
    assert_eq!(encoding, "application/json");
    let text = String::from_utf8(bytes).expect("utf-8");
    assert_eq!(
        text,
        cli(&["sequences", "--exclusive", "--state", "1", formula])
    );

    // Errors: reply_err with {"error": "..."}.
    let cases: [(&str, &[u8], &str); 5] = [
        (&t.keys.ldba(), br#"{"formula": "a U"}"#, "column"),
        (
            &t.keys.ldba(),
            br#"{"exclusive": true}"#,
            "missing field `formula`",
        ),
        (&t.keys.ldba(), br#"{"formula": "a""#, "EOF"),
        (
            &t.keys.sequences(),
            br#"{"formula": "F a", "state": "one"}"#,
            "invalid type",
        ),
        (
            &t.keys.sequences(),
            br#"{"formula": "F a", "state": 7}"#,
            "state 7 does not exist",
        ),
    ];
    for (key, body, needle) in cases {
        let (ok, encoding, bytes) = raw_get(
            &t.session,
            key,
            body.to_vec(),
            Some(Encoding::APPLICATION_JSON),
        );
        assert!(!ok, "{}", String::from_utf8_lossy(body));
        assert_eq!(encoding, "application/json");
        let error = json_error(&bytes);
        assert!(
            error.contains(needle),
            "{error:?} should mention {needle:?}"
        );
    }
    // And it keeps serving.
    let (ok, _, bytes) = raw_get(
        &t.session,
        &t.keys.ldba(),
        br#"{"formula": "F a"}"#.to_vec(),
        None,
    );
    assert!(ok);
    let parsed: LdbaJson = serde_json::from_slice(&bytes).expect("an LdbaJson");
    assert_eq!(parsed, local_ldba(&request("F a")));
    let s = t.service.stats();
    assert_eq!((s.json, s.binary, s.errors), (8, 0, 5));
    // Unparsable JSON is malformed (3 cases); a bad formula or state is not.
    assert_eq!(s.malformed, 3);
}

#[test]
fn foreign_envelopes_are_answered_and_counted() {
    let t = setup("t_envelope", ServiceConfig::default());
    let msg = Message::AutomatonRequest(request("F a"));

    let other_version = wire::encode_with_version(&msg, PROTOCOL_VERSION + 1);
    let (ok, encoding, bytes) = raw_get(&t.session, &t.keys.ldba(), other_version, None);
    assert!(!ok);
    assert_eq!(encoding, "application/octet-stream");
    let text = envelope_error(&bytes);
    assert!(
        text.contains(&format!("protocol version {}", PROTOCOL_VERSION + 1)),
        "{text}"
    );
    assert_eq!(t.service.stats().wrong_version, 1);

    for garbage in [
        b"\x00\x01\x02garbage".to_vec(),
        Vec::new(),
        [
            &b"PLTL"[..],
            &PROTOCOL_VERSION.to_le_bytes(),
            b"\xff\xff\xff",
        ]
        .concat(),
    ] {
        let (ok, _, bytes) = raw_get(&t.session, &t.keys.sequences(), garbage, None);
        assert!(!ok);
        let text = envelope_error(&bytes);
        assert!(text.starts_with("bad request"), "{text}");
    }
    assert_eq!(t.service.stats().malformed, 3);

    // A valid envelope holding the wrong message.
    let not_a_request = Message::Error("hello".into());
    let err = t
        .client
        .request(&t.keys.ldba(), &not_a_request)
        .expect_err("not a request");
    assert!(
        matches!(&err, ClientError::Service(t) if t.contains("expected an automaton request")),
        "{err:?}"
    );

    // Still serving.
    let r = request("F a");
    assert_eq!(t.client.ldba(&r).expect("served"), local_ldba(&r));
    let s = t.service.stats();
    assert_eq!(
        (s.requests, s.errors, s.wrong_version, s.malformed),
        (6, 5, 1, 4)
    );
    assert_eq!(s.accepted, 1);
}

#[test]
fn concurrent_clients_get_their_own_answers() {
    // Four workers within the default 1 GB: each gets a quarter of what two would.
    let t = setup("t_concurrent", ServiceConfig::with_memory(1 << 30, 4));
    let formulas = [
        "F (pos0 & F (pos1 & F pos2))".to_string(),
        phi("phi8"),
        "G F a & G F b & G !c".to_string(),
        "(a U b) & F G c".to_string(),
    ];
    // Expected answers, computed here.
    let expected: Vec<(AutomatonRequest, LdbaJson, Vec<SequencesJson>)> = formulas
        .iter()
        .map(|f| {
            let r = request(f);
            let l = local_ldba(&r);
            let s = (0..l.states.len())
                .map(|q| local_sequences(&r, q))
                .collect();
            (r, l, s)
        })
        .collect();
    std::thread::scope(|scope| {
        for thread in 0..8 {
            let expected = &expected;
            let client = AutomatonClient::new(t.session.clone(), t.keys.clone(), TIMEOUT);
            scope.spawn(move || {
                for round in 0..6 {
                    let (r, l, s) = &expected[(thread + round) % expected.len()];
                    assert_eq!(&client.ldba(r).expect("ldba"), l);
                    let state = (thread * 7 + round) % s.len();
                    let mut q = r.clone();
                    q.state = Some(state);
                    assert_eq!(&client.sequences(&q).expect("sequences"), &s[state]);
                }
            });
        }
    });
    let s = t.service.stats();
    assert_eq!((s.requests, s.ok, s.errors), (96, 96, 0));
    // Two workers may translate the same new formula at once; never more than one per worker.
    assert!(s.cache_misses >= 4 && s.cache_misses <= 16, "{s:?}");
}

#[test]
fn cache_hits_evictions_and_the_client_cache() {
    let t = setup(
        "t_cache",
        ServiceConfig {
            cache_capacity: 2,
            ..ServiceConfig::default()
        },
    );
    let a = request("F (a & F b)");
    t.client.ldba(&a).expect("ldba");
    let s = t.service.stats();
    assert_eq!((s.cache_hits, s.cache_misses), (0, 1));
    t.client.ldba(&a).expect("ldba");
    let mut q = a.clone();
    q.state = Some(1);
    t.client.sequences(&q).expect("sequences");
    let s = t.service.stats();
    // The sequence query did not translate again.
    assert_eq!((s.cache_hits, s.cache_misses, s.cached), (2, 1, 1));
    // Exclusivity is part of the key.
    let mut ex = a.clone();
    ex.exclusive = true;
    t.client.ldba(&ex).expect("ldba");
    assert_eq!(t.service.stats().cache_misses, 2);
    // A third formula evicts the least recently used one (`a`).
    t.client.ldba(&request("G b")).expect("ldba");
    t.client.ldba(&a).expect("ldba");
    let s = t.service.stats();
    assert_eq!((s.cache_misses, s.cached), (4, 2));

    // The client's own cache: one query per (formula, state).
    let cached =
        AutomatonClient::new(t.session.clone(), t.keys.clone(), TIMEOUT).with_sequence_cache(16);
    let before = t.service.stats().requests;
    let first = cached.sequences(&q).expect("sequences");
    let second = cached.sequences(&q).expect("sequences");
    assert_eq!(first, second);
    assert_eq!(first, local_sequences(&a, 1));
    assert_eq!(t.service.stats().requests, before + 1);
    assert_eq!(cached.cached_sequences(), 1);
}

#[test]
fn a_client_without_a_service_says_so() {
    let t = setup("t_noservice", ServiceConfig::default());
    let elsewhere = AutomatonClient::new(t.session.clone(), Keys::new("nobody"), TIMEOUT);
    let start = Instant::now();
    let err = elsewhere.ldba(&request("F a")).expect_err("nobody serves");
    assert_eq!(
        err,
        ClientError::NoService {
            key: "nobody/automaton/ldba".into()
        }
    );
    // Finished by zenoh, not by the timeout.
    assert!(start.elapsed() < TIMEOUT);
    assert!(
        elsewhere
            .wait_for_service(Duration::from_millis(200))
            .is_err()
    );
}

fn kill(signal: &str, pid: u32) {
    let status = Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
}

/// `automaton-service serve` on a free port of 127.0.0.1 under `prefix`, and a client that
/// sees it.
struct Served {
    child: std::process::Child,
    port: u16,
    session: zenoh::Session,
    client: AutomatonClient,
    keys: Keys,
}

fn spawn_serve(prefix: &str, extra: &[&str]) -> Served {
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let child = Command::new(env!("CARGO_BIN_EXE_automaton-service"))
        .args(["serve", "--listen", &endpoint, "--prefix", prefix])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("serve starts");
    let session = transport::open(&connect_args(prefix, vec![endpoint], vec![])).expect("session");
    let keys = Keys::new(prefix);
    let client = AutomatonClient::new(session.clone(), keys.clone(), TIMEOUT);
    client
        .wait_for_service(Duration::from_secs(15))
        .expect("the service becomes visible");
    Served {
        child,
        port,
        session,
        client,
        keys,
    }
}

#[test]
fn the_serve_command_answers_and_stops_on_sigterm() {
    let Served {
        mut child,
        port,
        session,
        client,
        ..
    } = spawn_serve("t_serve", &["--workers", "1"]);
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let bin = env!("CARGO_BIN_EXE_automaton-service");
    let r = request("F a & G !b");
    assert_eq!(client.ldba(&r).expect("ldba"), local_ldba(&r));

    // A second service cannot listen on the same port: a message and a failure exit.
    let second = Command::new(bin)
        .args(["serve", "--listen", &endpoint, "--prefix", "t_serve"])
        .output()
        .expect("runs");
    assert!(!second.status.success());
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert!(
        stderr.contains("error:") && stderr.contains(&port.to_string()),
        "{stderr}"
    );

    // `query`, the CLI client: the same automaton and sequences as the library's client.
    let query = |extra: &[&str]| {
        Command::new(bin)
            .args(["query", "--connect", &endpoint, "--prefix", "t_serve"])
            .args(extra)
            .output()
            .expect("query runs")
    };
    let out = query(&["F a & G !b"]);
    assert!(out.status.success(), "{out:?}");
    let ldba: proto::automaton::LdbaJson = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(ldba, client.ldba(&r).expect("ldba"));
    let out = query(&["--state", "0", "F a & G !b"]);
    assert!(out.status.success(), "{out:?}");
    let seqs: proto::automaton::SequencesJson = serde_json::from_slice(&out.stdout).expect("JSON");
    let mut at0 = r.clone();
    at0.state = Some(0);
    assert_eq!(seqs, client.sequences(&at0).expect("sequences"));
    // A bad formula is the service's error; nobody listening is a failure exit, not a hang.
    let out = query(&["F (a &"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("syntax error"),
        "{out:?}"
    );
    let nobody = Command::new(bin)
        .args([
            "query",
            "--connect",
            &format!("tcp/127.0.0.1:{}", free_port()),
        ])
        .args(["--timeout", "1", "F a"])
        .output()
        .expect("runs");
    assert_eq!(nobody.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&nobody.stderr).contains("no automaton service"),
        "{nobody:?}"
    );

    kill("-TERM", child.id());
    let status = wait_for_exit(&mut child, Duration::from_secs(10));
    assert!(status.success(), "{status:?}");
    let _ = session.close().wait();
}

/// `p0 U (p1 U (… pn))` over atoms named `{prefix}i`: its states' BDDs explode, so it runs
/// until its budget stops it.
fn nested_until(prefix: &str, n: usize) -> String {
    let mut f = format!("{prefix}{n}");
    for i in (0..n).rev() {
        f = format!("{prefix}{i} U ({f})");
    }
    f
}

/// Sends a JSON query without waiting for its reply.
fn send_json(
    session: &zenoh::Session,
    key: &str,
    formula: &str,
) -> zenoh::handlers::FifoChannelHandler<zenoh::query::Reply> {
    let body = serde_json::json!({ "formula": formula }).to_string();
    session
        .get(key)
        .payload(body)
        .encoding(Encoding::APPLICATION_JSON)
        .timeout(Duration::from_secs(30))
        .wait()
        .expect("get")
}

/// The error text of a reply that must be an error.
fn reply_error(reply: zenoh::query::Reply) -> String {
    match reply.into_result() {
        Ok(s) => panic!(
            "expected an error, got {}",
            String::from_utf8_lossy(&s.payload().to_bytes())
        ),
        Err(e) => json_error(&e.payload().to_bytes()),
    }
}

/// Sends `n` LDBA queries of `nested_until` over atoms tagged `tag`, without waiting.
fn send_expensive(
    t: &Setup,
    tag: &str,
    n: usize,
) -> Vec<zenoh::handlers::FifoChannelHandler<zenoh::query::Reply>> {
    (0..n)
        .map(|i| {
            let formula = nested_until(&format!("{tag}{i}_"), 30);
            send_json(&t.session, &t.keys.ldba(), &formula)
        })
        .collect()
}

fn budget_config(time: Duration, memory: usize) -> ServiceConfig {
    let mut config = ServiceConfig::with_memory(1 << 30, 1);
    config.request_budget = automaton_service::Budget { time, memory };
    config
}

#[test]
fn a_cheap_query_is_answered_while_expensive_ones_wait() {
    let t = setup("t_fair", budget_config(Duration::from_secs(3), 64 << 20));
    let expensive = send_expensive(&t, "e", 20);
    // Let the service pick them up.
    std::thread::sleep(Duration::from_millis(50));
    let cheap = request("F (c0 & F c1) & G !c2");
    assert_eq!(
        t.client.ldba(&cheap).expect("the cheap query"),
        local_ldba(&cheap)
    );
    let answered_first = expensive
        .iter()
        .filter(|r| matches!(r.try_recv(), Ok(Some(_))))
        .count();
    // First in, first out, the cheap query was answered after all 20.
    assert!(
        answered_first < expensive.len() / 2,
        "{answered_first} expensive queries were answered before the cheap one"
    );
    for r in expensive {
        let error = reply_error(r.recv().expect("a reply"));
        assert!(
            error.contains("budget of 3 s / 64 MB"),
            "an expensive query should run out of its budget: {error}"
        );
    }
    let s = t.service.stats();
    assert_eq!(s.budget_exceeded, 20, "{s:?}");
    assert!(s.demoted >= 1, "the probes ran out: {s:?}");
    assert_eq!(s.ok, 1, "{s:?}");
}

#[test]
fn a_flood_is_refused_as_overloaded_and_the_service_keeps_serving() {
    let mut config = budget_config(Duration::from_millis(500), 64 << 20);
    config.queue_capacity = 4;
    let t = setup("t_flood", config);
    let flood = send_expensive(&t, "f", 40);
    let errors: Vec<String> = flood
        .into_iter()
        .map(|r| reply_error(r.recv().expect("a reply")))
        .collect();
    let overloaded = errors
        .iter()
        .filter(|e| e.as_str() == "the automaton service is overloaded; try again")
        .count();
    assert!(overloaded >= 1, "{errors:?}");
    assert!(
        errors
            .iter()
            .all(|e| e.contains("overloaded") || e.contains("budget of 500 ms")),
        "{errors:?}"
    );
    let r = request("G (a -> F b)");
    assert_eq!(t.client.ldba(&r).expect("served"), local_ldba(&r));
    assert_eq!(t.service.stats().busy, overloaded as u64);
}

fn wait_for_exit(child: &mut std::process::Child, within: Duration) -> std::process::ExitStatus {
    let deadline = Instant::now() + within;
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            return status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the process did not exit within {within:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn sigterm_cancels_a_translation_in_flight() {
    let Served {
        mut child,
        session,
        keys,
        ..
    } = spawn_serve("t_term", &["--request-time", "60s"]);
    // Slow to fill its 256 MB (tens of seconds here), and given 60 s.
    let slow = (0..14)
        .map(|i| format!("(F a{i} | G b{i})"))
        .collect::<Vec<_>>()
        .join(" & ");
    let in_flight = send_json(&session, &keys.ldba(), &slow);
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        matches!(in_flight.try_recv(), Ok(None)),
        "still translating"
    );

    let start = Instant::now();
    kill("-TERM", child.id());
    let status = wait_for_exit(&mut child, Duration::from_secs(10));
    let took = start.elapsed();
    assert!(status.success(), "{status:?}");
    eprintln!("serve exited {took:?} after SIGTERM");
    let error = reply_error(in_flight.recv().expect("a reply before the exit"));
    assert!(error.contains("shutting down"), "{error}");
    let _ = session.close().wait();
}

#[test]
fn the_cli_refuses_unbounded_options() {
    let bin = env!("CARGO_BIN_EXE_automaton-service");
    let cases: [(&[&str], &str); 4] = [
        (
            &["sequences", "--loops", "10000000", "F a"],
            "--loops: loops must be between 1 and 16, got 10000000",
        ),
        (
            &["sequences", "--max-paths", "0", "F a"],
            "--max-paths: max_paths must be between 1 and 4096, got 0",
        ),
        (
            &["serve", "--workers", "8", "--request-memory", "256MB"],
            "the memory plan needs",
        ),
        (&["serve", "--max-memory", "lots"], "'lots' is not a size"),
    ];
    for (args, needle) in cases {
        let out = Command::new(bin).args(args).output().expect("runs");
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}
