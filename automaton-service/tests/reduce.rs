//! The language-equivalence reductions on the random-formula benchmark's own workload
//! (`benches/random.rs`: 4 atoms, tree size 15–30, every operator), where they merge the most:
//! each reduced automaton accepts exactly the models on random lasso words, is never larger
//! than the bisimulation quotient it starts from, and the set as a whole shrinks.

mod common;

use automaton_service::{Options, translate_ltl};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[path = "common/randltl.rs"]
mod randltl;

const FORMULAS: usize = 300;
const WORDS: usize = 60;

#[test]
fn reduced_automata_of_random_formulae_are_exact_and_smaller() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let unreduced = Options {
        unreduced: true,
        ..Options::default()
    };
    let (mut reduced_total, mut plain_total, mut smaller) = (0, 0, 0);
    for f in randltl::random_formulas(3, FORMULAS) {
        let text = f.to_string();
        let ldba = translate_ltl(&f, &text, &Options::default()).expect("translation");
        let plain = translate_ltl(&f, &text, &unreduced).expect("translation");
        let (r, p) = (ldba.num_live_states(), plain.num_live_states());
        assert!(r <= p, "{text}: {r} states reduced, {p} unreduced");
        reduced_total += r;
        plain_total += p;
        smaller += usize::from(r < p);
        common::assert_exact_on_lassos(&ldba, &f, &text, &mut rng, WORDS);
    }
    // The merges must actually happen on this workload, or the exactness above tests nothing.
    assert!(
        smaller >= FORMULAS / 10 && reduced_total * 10 < plain_total * 9,
        "{smaller} of {FORMULAS} smaller, {reduced_total} states against {plain_total}"
    );
}

/// The CLI's `--unreduced` stops at the bisimulation quotient: the largest case of the
/// benchmark's set has fewer states without it.
#[test]
fn the_cli_reduces_unless_asked_not_to() {
    let states = |extra: &[&str]| {
        common::cli_states(
            "X (X X c <-> b) M (d R X a <-> G (b -> (d W true) M (b W G G b <-> d)) M !c)",
            extra,
        )
    };
    let (reduced, unreduced) = (states(&[]), states(&["--unreduced"]));
    assert!(
        reduced < unreduced,
        "{reduced} states reduced, {unreduced} unreduced"
    );
}
