//! The service's [`Engine`] under abusive requests (issue 10, section 3): every one gets an
//! error reply within its budget, or, where the request is legitimate, the right answer
//! without the cost it used to have. Over zenoh, and with the real binary, in `service.rs`.

use std::time::{Duration, Instant};

use automaton_service::budget::Budget;
use automaton_service::output::json::ldba_json;
use automaton_service::service::{Engine, Mode, QueryKind, ServiceConfig};
use automaton_service::{Options, SequenceOptions, translate};
use proto::automaton::LdbaJson;

/// A liveness bound, not a timing assertion: far above any budget used here.
const LIVENESS: Duration = Duration::from_secs(30);

fn engine(time: Duration, memory: usize) -> Engine {
    Engine::new(ServiceConfig {
        request_budget: Budget { time, memory },
        ..ServiceConfig::default()
    })
}

/// Asks in JSON; the reply's `error` text, or `None` for a successful reply.
fn ask(engine: &Engine, kind: QueryKind, body: &str) -> (Option<String>, Vec<u8>, Duration) {
    let start = Instant::now();
    let answer = engine.answer(kind, Mode::Json, body.as_bytes());
    let took = start.elapsed();
    assert!(
        took < LIVENESS,
        "{took:?} for {}",
        &body[..body.len().min(80)]
    );
    let error = (!answer.ok).then(|| {
        let v: serde_json::Value = serde_json::from_slice(&answer.payload).expect("JSON error");
        v["error"].as_str().expect("an error string").to_string()
    });
    (error, answer.payload.to_vec(), took)
}

fn nested_until(n: usize) -> String {
    let mut f = format!("p{n}");
    for i in (0..n).rev() {
        f = format!("p{i} U ({f})");
    }
    f
}

fn conjunction(n: usize, term: impl Fn(usize) -> String) -> String {
    (0..n).map(term).collect::<Vec<_>>().join(" & ")
}

#[test]
fn at_most_with_a_huge_k_is_the_unconstrained_automaton() {
    let engine = engine(Duration::from_secs(5), 64 << 20);
    let mut plain = translate("F a", &Options::default()).expect("F a");
    let plain = ldba_json(&mut plain, &SequenceOptions::default());
    for k in ["1000000000000", "18446744073709551615"] {
        let body = format!(r#"{{"formula":"F a","constraints":[{{"at_most":[{k},[]]}}]}}"#);
        let (error, bytes, _) = ask(&engine, QueryKind::Ldba, &body);
        assert_eq!(error, None, "k = {k}");
        let ldba: LdbaJson = serde_json::from_slice(&bytes).expect("an LdbaJson");
        assert_eq!(ldba.states, plain.states, "k = {k}");
        assert_eq!(ldba.edges, plain.edges, "k = {k}");
        assert_eq!(ldba.sequences, plain.sequences, "k = {k}");
    }
}

#[test]
fn explosive_formulae_get_budget_errors_within_their_budget() {
    let budget = Duration::from_millis(500);
    let engine = engine(budget, 128 << 20);
    let cases = [
        nested_until(30),
        conjunction(8, |i| format!("(G F a{i} -> G F b{i})")),
        conjunction(12, |i| format!("(F a{i} | G b{i})")),
    ];
    for formula in &cases {
        let body = serde_json::json!({ "formula": formula }).to_string();
        let (error, _, took) = ask(&engine, QueryKind::Ldba, &body);
        let error = error.unwrap_or_else(|| panic!("{formula} should exceed its budget"));
        assert!(
            error.contains("translation exceeded its budget of 500 ms / 128 MB"),
            "{error}"
        );
        assert!(error.contains("; request "), "names the request: {error}");
        // The error text carries the formula abbreviated, not whole.
        assert!(error.len() < 400, "{error}");
        eprintln!("{took:?}: {error}");
    }
    let s = engine.stats();
    assert_eq!(s.budget_exceeded, cases.len() as u64);
    // Still serving, and nothing was cached for the failures.
    assert_eq!(
        ask(&engine, QueryKind::Ldba, r#"{"formula": "F a"}"#).0,
        None
    );
    assert_eq!(engine.stats().cached, 1);
}

#[test]
fn a_memory_budget_stops_one_exploding_state() {
    let engine = engine(Duration::from_secs(600), 16 << 20);
    let body = serde_json::json!({ "formula": nested_until(30) }).to_string();
    let (error, _, _) = ask(&engine, QueryKind::Ldba, &body);
    let error = error.expect("16 MB cannot hold this automaton");
    assert!(error.contains("out of memory"), "{error}");
    assert!(error.contains("budget of 600 s / 16 MB"), "{error}");
}
