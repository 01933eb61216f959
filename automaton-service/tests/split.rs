//! The split members of the portfolio: a disjunction translated disjunct by disjunct, its
//! start state jumping into each (`Options::split`), and states whose residual is a
//! disjunction jumping into its clauses at every step (`Options::split_states`), where one
//! deterministic initial component would track the disjuncts' product. Checked against exact
//! semantics where each is forced on every formula, for their sequences (ε-jumps inside the
//! initial component), and for what the portfolio gains on the benchmark's formulae.

mod common;

use automaton_service::semantics::{accepts, holds};
use automaton_service::{Component, Member, Options, translate, translate_ltl};
use common::sequences::check_sequences;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[path = "common/randltl.rs"]
mod randltl;

/// The split of the formula as `split` says, without the state split, so that
/// `Member::Never` is the unsplit construction.
fn options(split: Member) -> Options {
    Options {
        split,
        split_states: Member::Never,
        ..Options::default()
    }
}

fn state_options(split_states: Member) -> Options {
    Options {
        split_states,
        ..Options::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1_000, ..ProptestConfig::default() })]

    /// Forced on every formula, each member's automaton accepts exactly the models.
    #[test]
    fn split_automata_accept_exactly_the_models(
        f in common::formula(4, 5),
        words in proptest::collection::vec(common::lasso(4), 40),
    ) {
        let props = common::props(4);
        let text = f.to_string();
        for forced in [options(Member::Always), state_options(Member::Always)] {
            let ldba = translate_ltl(&f, &text, &forced).expect("translation");
            for w in &words {
                let want = holds(&f, &props, w);
                prop_assert_eq!(accepts(&ldba, &props, w), want, "{} on {:?}", text, w);
            }
        }
    }
}

/// Disjunctions whose disjuncts the eager initial component tracks as a product:
/// `F (a & X X b) | G (c -> F d)` keeps the last two letters for the one while it waits for `d`
/// for the other (15 states; Spot's `ltl2tgba -D -B` 7), split 8; `G (a -> X X b) | G F c`
/// 9, split 6 (Spot 7); `(a U G b) | (c U G d)` 6, split 5 (Spot 5). All exact, their sequences
/// too, and the CLI's `--split never` gives the eager ones. An obligation keeps its
/// deterministic weak automaton (the split is tried only where the automaton guesses anyway):
/// `(F a & G b) | (F c & G d)` has 8 states with or without it, and no ε.
#[test]
fn the_split_replaces_the_product_of_disjuncts() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (formula, eager_states, split_states) in [
        ("F (a & X X b) | G (c -> F d)", 15, 8),
        ("G (a -> X X b) | G F c", 9, 6),
        ("(a U G b) | (c U G d)", 6, 5),
    ] {
        let f = proto::parse_ltl(formula).unwrap();
        let mut ldba = translate(formula, &Options::default()).unwrap();
        let eager = translate(formula, &options(Member::Never)).unwrap();
        assert_eq!(
            (eager.num_live_states(), ldba.num_live_states()),
            (eager_states, split_states),
            "{formula}"
        );
        // The start jumps into the other disjuncts, and nothing enters it again.
        let start = ldba.initial;
        assert!(!ldba.states[start].epsilon.is_empty(), "{formula}");
        assert!(
            ldba.states
                .iter()
                .all(|s| !s.epsilon.contains(&start) && s.edges.iter().all(|e| e.to != start)),
            "{formula}"
        );
        common::assert_exact_on_lassos(&ldba, &f, formula, &mut rng, 400);
        assert!(check_sequences(formula, &mut ldba) > 0);
        assert_eq!(
            common::cli_states(formula, &["--split", "never", "--split-states", "never"]),
            eager.num_states()
        );
        assert_eq!(common::cli_states(formula, &[]), ldba.num_states());
    }
    let weak = translate("(F a & G b) | (F c & G d)", &Options::default()).unwrap();
    assert_eq!((weak.num_live_states(), weak.num_epsilon()), (8, 0));
}

/// On formulae of the benchmark's generator (another seed): the portfolio never grows an
/// automaton, shrinks some, and those are exact, their sequences too.
#[test]
fn the_portfolio_keeps_the_smaller_split_and_exact() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let formulas = randltl::random_formulas(9, 200);
    common::assert_member_only_shrinks(&formulas, &options(Member::Never), &mut rng);
}

/// Disjunctions that appear after a letter: `a U (F G b | X X X c)` is 13 states with
/// the split of the formula alone, 9 with states that jump into their residual's clauses
/// (Spot's `ltl2tgba -D -B` 7); `F G a | F (b & X X c)` 6, split states 5 (Spot 5). Exact,
/// their sequences too, some state other than the start jumps into the initial component, and
/// the CLI's `--split-states never` gives the others.
#[test]
fn split_states_jump_into_their_clauses() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for (formula, unsplit_states, split_states) in [
        ("a U (F G b | X X X c)", 13, 9),
        ("F G a | F (b & X X c)", 6, 5),
    ] {
        let f = proto::parse_ltl(formula).unwrap();
        let mut ldba = translate(formula, &Options::default()).unwrap();
        let unsplit = translate(formula, &state_options(Member::Never)).unwrap();
        assert_eq!(
            (unsplit.num_live_states(), ldba.num_live_states()),
            (unsplit_states, split_states),
            "{formula}"
        );
        assert!(
            ldba.states
                .iter()
                .enumerate()
                .any(|(i, s)| i != ldba.initial
                    && s.component == Component::Initial
                    && s.epsilon
                        .iter()
                        .any(|&t| ldba.states[t].component == Component::Initial)),
            "{formula}"
        );
        common::assert_exact_on_lassos(&ldba, &f, formula, &mut rng, 400);
        assert!(check_sequences(formula, &mut ldba) > 0);
        assert_eq!(
            common::cli_states(formula, &["--split-states", "never"]),
            unsplit.num_states()
        );
    }
}

/// The state-split member on formulae of the benchmark's generator (another seed): never
/// larger, smaller on some, those exact.
#[test]
fn the_portfolio_keeps_the_smaller_split_states_and_exact() {
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let formulas = randltl::random_formulas(10, 200);
    common::assert_member_only_shrinks(&formulas, &state_options(Member::Never), &mut rng);
}
