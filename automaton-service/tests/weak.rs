//! The portfolio's weak construction: formulae whose language is an obligation become
//! deterministic, ε-free automata (the af-states, each SCC accepting or not), kept only where
//! proved exact and only where no larger than the general construction's.

mod common;

use automaton_service::semantics::{accepts, holds};
use automaton_service::{Options, translate_ltl};
use proptest::prelude::*;
use proto::Ltl;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[path = "common/randltl.rs"]
mod randltl;

const FORMULAS: usize = 300;
const WORDS: usize = 100;

fn no_weak() -> Options {
    Options {
        no_weak: true,
        ..Options::default()
    }
}

/// On the benchmark's workload the portfolio picks the weak automaton for a share of the
/// formulae; each pick accepts exactly the formula's models and no formula grows.
#[test]
fn weak_automata_of_random_formulae_are_exact_and_never_larger() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let (mut weak, mut total, mut general_total) = (0, 0, 0);
    for f in randltl::random_formulas(5, FORMULAS) {
        let text = f.to_string();
        let ldba = translate_ltl(&f, &text, &Options::default()).expect("translation");
        let general = translate_ltl(&f, &text, &no_weak()).expect("translation");
        let (n, g) = (ldba.num_live_states(), general.num_live_states());
        assert!(
            n <= g,
            "{text}: {n} states, {g} without the weak construction"
        );
        total += n;
        general_total += g;
        if !(ldba.deterministic && ldba.num_epsilon() == 0 && !general.deterministic) {
            continue;
        }
        weak += 1;
        common::assert_exact_on_lassos(&ldba, &f, &text, &mut rng, WORDS);
    }
    // The portfolio must actually pick weak automata here, or the check above tests nothing.
    assert!(
        weak >= FORMULAS / 20 && total < general_total,
        "{weak} of {FORMULAS} weak, {total} states against {general_total}"
    );
}

/// Languages that are not obligations, where every SCC through its first state looks uniform
/// to cycles through that state: the proof refuses the weak candidate and the automaton stays
/// exact. (`F b U (G c ∧ F a)` is `F G c`-like where `b` recurs.)
#[test]
fn languages_beyond_obligation_are_not_built_weak() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    for text in [
        "F b U (G c & F a)",
        "((a & (X (G X true W X c) & b)) W b M true) U (G true U (c xor X c) xor F a) & d",
        "F X (!((b -> G (a -> X b)) & d) xor a W c)",
        "G F a | F G b",
        "F G a",
    ] {
        let f = proto::parse_ltl(text).expect(text);
        let ldba = translate_ltl(&f, text, &Options::default()).expect(text);
        assert!(!ldba.deterministic, "{text}");
        common::assert_exact_on_lassos(&ldba, &f, text, &mut rng, 4 * WORDS);
    }
}

/// Where the formula is no obligation but some of its af-states are (after `!a` below, only
/// `F c | G d` is left), those states are marked by SCC and need no ε-jump: fewer states and
/// jumps than the general construction gives them, and the same language.
#[test]
fn obligation_regions_of_other_formulae_need_no_jumps() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for text in [
        "(a & G F b) | (!a & (F c | G d))",
        "(a & F G b) | (!a & X (F c | G d))",
        "X c U (F (c xor d) xor G c) xor X b W c",
    ] {
        let f = proto::parse_ltl(text).expect(text);
        let ldba = translate_ltl(&f, text, &Options::default()).expect(text);
        let general = translate_ltl(&f, text, &no_weak()).expect(text);
        assert!(
            ldba.num_live_states() < general.num_live_states()
                && ldba.num_epsilon() < general.num_epsilon(),
            "{text}: {} states and {} jumps, {} and {} without",
            ldba.num_live_states(),
            ldba.num_epsilon(),
            general.num_live_states(),
            general.num_epsilon()
        );
        common::assert_exact_on_lassos(&ldba, &f, text, &mut rng, 4 * WORDS);
    }
}

/// Formulae of the given temporal operators over `a b c`, for syntactic safety and co-safety.
fn fragment(ops: &'static str) -> impl Strategy<Value = Ltl> {
    let leaf = prop_oneof![
        proptest::sample::select(vec!["a", "b", "c"]).prop_map(Ltl::atom),
        proptest::sample::select(vec!["a", "b", "c"])
            .prop_map(|a| Ltl::Not(Box::new(Ltl::atom(a)))),
    ];
    leaf.prop_recursive(3, 16, 2, move |inner| {
        let b = |x: Ltl| Box::new(x);
        let pair = (inner.clone(), inner.clone());
        let unary = inner.clone();
        (0usize..6, pair, unary).prop_map(move |(k, (x, y), z)| {
            let op = ops.as_bytes()[k % ops.len()];
            match op {
                b'&' => Ltl::And(vec![x, y]),
                b'|' => Ltl::Or(vec![x, y]),
                b'X' => Ltl::Next(b(z)),
                b'G' => Ltl::Globally(b(z)),
                b'F' => Ltl::Finally(b(z)),
                b'R' => Ltl::Release(b(x), b(y)),
                b'W' => Ltl::WeakUntil(b(x), b(y)),
                b'U' => Ltl::Until(b(x), b(y)),
                _ => Ltl::StrongRelease(b(x), b(y)),
            }
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Boolean combinations of a safety and a co-safety formula (syntactic obligations) get a
    /// deterministic automaton with no ε that accepts exactly their models.
    #[test]
    fn syntactic_obligations_are_deterministic_and_exact(
        s in fragment("&|XGRW"),
        c in fragment("&|XFUM"),
        how in 0usize..4,
        words in proptest::collection::vec(common::lasso(4), 40),
    ) {
        let b = |x: &Ltl| Box::new(x.clone());
        let f = match how {
            0 => Ltl::Equiv(b(&s), b(&c)),
            1 => Ltl::Xor(b(&s), b(&c)),
            2 => Ltl::Or(vec![s.clone(), Ltl::Next(b(&c))]),
            _ => Ltl::Implies(b(&c), b(&s)),
        };
        let text = f.to_string();
        let props = common::props(4);
        let ldba = translate_ltl(&f, &text, &Options::default()).expect("translation");
        prop_assert!(ldba.deterministic && ldba.num_epsilon() == 0, "{}", text);
        for w in &words {
            prop_assert_eq!(accepts(&ldba, &props, w), holds(&f, &props, w), "{} on {:?}", text, w);
        }
    }
}

/// The CLI's `--no-weak` builds obligations by the general construction: a case of the
/// benchmark's set has more states with it (without the split members, which bring that one
/// down to the weak automaton's size with ε-jumps).
#[test]
fn the_cli_builds_obligations_weak_unless_asked_not_to() {
    let formula = "(F d <-> F a M b) | (!!(a W b) <-> G c)";
    let weak = common::cli_states(formula, &[]);
    let general = common::cli_states(
        formula,
        &["--no-weak", "--split", "never", "--split-states", "never"],
    );
    assert!(weak < general, "{weak} states weak, {general} general");
}
