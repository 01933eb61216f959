//! Shared generators for the property tests.
#![allow(dead_code)]

pub mod sequences;

use automaton_service::semantics::Lasso;
use proptest::prelude::*;
use proto::{Ltl, Proposition};

pub fn props(n: usize) -> Vec<Proposition> {
    ["a", "b", "c", "d"][..n]
        .iter()
        .map(|s| Proposition::atom(*s))
        .collect()
}

/// Random LTL formulae over `atoms` atoms using every operator, of depth at most `depth`.
pub fn formula(atoms: usize, depth: u32) -> impl Strategy<Value = Ltl> {
    let names: Vec<&'static str> = ["a", "b", "c", "d"][..atoms].to_vec();
    let leaf = prop_oneof![
        8 => proptest::sample::select(names).prop_map(Ltl::atom),
        1 => Just(Ltl::True),
        1 => Just(Ltl::False),
    ];
    leaf.prop_recursive(depth, 64, 2, |inner| {
        let b = |x: Ltl| Box::new(x);
        prop_oneof![
            inner.clone().prop_map(move |x| Ltl::Not(b(x))),
            inner.clone().prop_map(move |x| Ltl::Next(b(x))),
            inner.clone().prop_map(move |x| Ltl::Finally(b(x))),
            inner.clone().prop_map(move |x| Ltl::Globally(b(x))),
            (inner.clone(), inner.clone()).prop_map(|(x, y)| Ltl::And(vec![x, y])),
            (inner.clone(), inner.clone()).prop_map(|(x, y)| Ltl::Or(vec![x, y])),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Implies(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Equiv(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Xor(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Until(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::Release(b(x), b(y))),
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| Ltl::WeakUntil(b(x), b(y))),
            (inner.clone(), inner).prop_map(move |(x, y)| Ltl::StrongRelease(b(x), b(y))),
        ]
    })
}

/// Random lasso words over `atoms` atoms: prefix of length ≤ 4, loop of length 1..=4.
pub fn lasso(atoms: usize) -> impl Strategy<Value = Lasso> {
    let letter = 0u64..(1 << atoms);
    (
        proptest::collection::vec(letter.clone(), 0..=4),
        proptest::collection::vec(letter, 1..=4),
    )
        .prop_map(|(prefix, cycle)| {
            let loop_start = prefix.len();
            let mut letters = prefix;
            letters.extend(cycle);
            Lasso {
                letters,
                loop_start,
            }
        })
}

/// The number of states the CLI's `ldba --format json` prints for `formula`, with `extra` flags.
pub fn cli_states(formula: &str, extra: &[&str]) -> usize {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_automaton-service"))
        .args(["ldba", "--format", "json"])
        .args(extra)
        .arg(formula)
        .output()
        .expect("the CLI runs");
    assert!(out.status.success(), "{out:?}");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    json["states"].as_array().expect("states").len()
}

/// A random lasso over `props(4)`: 1–8 letters, the loop starting at any of them.
pub fn random_lasso(rng: &mut impl rand::Rng) -> Lasso {
    let len = rng.random_range(1..=8);
    Lasso {
        letters: (0..len).map(|_| rng.random_range(0..16u64)).collect(),
        loop_start: rng.random_range(0..len),
    }
}

/// Asserts that `ldba` accepts exactly the models of `f` (over `props(4)`) on `words` random
/// lassos: the exact reference every construction and reduction is checked against.
pub fn assert_exact_on_lassos(
    ldba: &automaton_service::Ldba,
    f: &Ltl,
    text: &str,
    rng: &mut impl rand::Rng,
    words: usize,
) {
    use automaton_service::semantics::{accepts, holds};
    let props = props(4);
    for _ in 0..words {
        let w = random_lasso(rng);
        let want = holds(f, &props, &w);
        assert_eq!(
            accepts(ldba, &props, &w),
            want,
            "{text} on {w:?}: the semantics say {want}"
        );
    }
}

/// A portfolio member on `formulas`: the default portfolio never has more states than
/// `without` it, has fewer on some (and fewer in all), and those are exact on 100 random
/// lassos each, their sequences too.
pub fn assert_member_only_shrinks(
    formulas: &[Ltl],
    without: &automaton_service::Options,
    rng: &mut impl rand::Rng,
) {
    use automaton_service::{Options, translate_ltl};
    let (mut total, mut without_total, mut smaller) = (0, 0, 0);
    for f in formulas {
        let text = f.to_string();
        let mut ldba = translate_ltl(f, &text, &Options::default()).expect("translation");
        let other = translate_ltl(f, &text, without).expect("translation");
        let (n, e) = (ldba.num_live_states(), other.num_live_states());
        assert!(n <= e, "{text}: {n} states, {e} without the member");
        if n < e {
            smaller += 1;
            assert_exact_on_lassos(&ldba, f, &text, rng, 100);
            sequences::check_sequences(&text, &mut ldba);
        }
        total += n;
        without_total += e;
    }
    assert!(
        smaller > 0 && total < without_total,
        "{smaller} smaller, {total} against {without_total}"
    );
}
