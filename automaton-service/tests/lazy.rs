//! The lazy start of `F θ` (`Options::lazy`): the initial-component state keeps `F θ` pending and
//! an ε-jump starts `θ`, instead of one state tracking every attempt of `θ` started so far.
//! Checked against exact semantics where it is forced on every formula that has such an
//! `F θ`, for the exactness of its sequences (ε-jumps inside the initial component now), and
//! for what the portfolio gains on the benchmark's formulae.

mod common;

use automaton_service::semantics::{accepts, holds};
use automaton_service::{Member, Options, translate, translate_ltl};
use common::sequences::check_sequences;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[path = "common/randltl.rs"]
mod randltl;

/// The lazy member as `lazy` says, without the split members (`tests/split.rs`), so that
/// `Member::Never` is the eager construction.
fn options(lazy: Member) -> Options {
    Options {
        lazy,
        split: Member::Never,
        split_states: Member::Never,
        ..Options::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1_000, ..ProptestConfig::default() })]

    /// Forced on every formula: the lazy automaton accepts exactly the models.
    #[test]
    fn lazy_automata_accept_exactly_the_models(
        f in common::formula(4, 5),
        words in proptest::collection::vec(common::lasso(4), 40),
    ) {
        let props = common::props(4);
        let text = f.to_string();
        let ldba = translate_ltl(&f, &text, &options(Member::Always)).expect("translation");
        for w in &words {
            let want = holds(&f, &props, w);
            prop_assert_eq!(accepts(&ldba, &props, w), want, "{} on {:?}", text, w);
        }
    }
}

/// `F (a & X G b)`: the eager state after `a` is `G b ∨ F (a ∧ X G b)` (a new attempt beside
/// the one started); lazily, the first state waits and jumps into `a ∧ X G b`: 3 states
/// instead of 4. And a formula of the benchmark, 107 states eagerly, 36 lazily.
/// Both are exact, their sequences too, and the CLI's `--lazy never` gives the eager ones.
#[test]
fn the_lazy_start_replaces_the_subsets_of_attempts() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for (formula, eager_states, lazy_states) in [
        ("F (a & X G b)", 4, 3),
        (
            "F ((!c <-> d U X c -> X (d W c | X X (c W a))) & !a W b)",
            107,
            36,
        ),
    ] {
        let f = proto::parse_ltl(formula).unwrap();
        let mut ldba = translate(formula, &Options::default()).unwrap();
        let eager = translate(formula, &options(Member::Never)).unwrap();
        assert_eq!(
            (eager.num_live_states(), ldba.num_live_states()),
            (eager_states, lazy_states),
            "{formula}"
        );
        // Some ε-jump now stays in the initial component.
        assert!(
            ldba.states.iter().any(|s| s
                .epsilon
                .iter()
                .any(|&t| ldba.states[t].component == automaton_service::Component::Initial)),
            "{formula}"
        );
        common::assert_exact_on_lassos(&ldba, &f, formula, &mut rng, 400);
        assert!(check_sequences(formula, &mut ldba) > 0);
        assert_eq!(
            common::cli_states(
                formula,
                &[
                    "--lazy",
                    "never",
                    "--split",
                    "never",
                    "--split-states",
                    "never"
                ]
            ),
            eager.num_states()
        );
        assert_eq!(common::cli_states(formula, &[]), ldba.num_states());
    }
}

/// On formulae of the benchmark's generator (another seed): the portfolio never grows an
/// automaton, shrinks some, and those are exact.
#[test]
fn the_portfolio_keeps_the_smaller_and_exact() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let formulas = randltl::random_formulas(7, 200);
    common::assert_member_only_shrinks(&formulas, &options(Member::Never), &mut rng);
}
