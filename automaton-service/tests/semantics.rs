//! The translation against exact LTL semantics on ultimately periodic words.
//!
//! For random formulae over ≤ 4 atoms with every operator and depth ≤ 5, and random lassos
//! `u·v^ω`, the LDBA accepts the word (some run, choosing ε-jumps, takes accepting edges
//! infinitely often) iff the formula holds on it. 2,000 formulae × 50 words = 100,000 cases.
//! Also: the non-ε part is deterministic and complete on every automaton; and the same check
//! on formulae printed in Spot's compact style (`GFa`, `a Ub`, `V`, `TRUE`), parsed back.

mod common;
#[path = "../../proto/tests/support/spot_style.rs"]
mod spot_style;

use automaton_service::semantics::{accepts, holds};
use automaton_service::{Options, translate_ltl};
use proptest::prelude::*;

const FORMULAS: u32 = 2_000;
const WORDS: usize = 50;
const COMPACT_FORMULAS: u32 = 1_000;
const COMPACT_WORDS: usize = 30;

fn check_deterministic(ldba: &mut automaton_service::Ldba) -> Result<(), TestCaseError> {
    let care = ldba.care();
    for q in 0..ldba.num_states() {
        let labels: Vec<_> = ldba.states[q].edges.iter().map(|e| e.label).collect();
        let bdd = ldba.bdd();
        let mut union = automaton_service::bdd::FALSE;
        for (i, &l) in labels.iter().enumerate() {
            for &m in &labels[i + 1..] {
                let both = bdd.and(l, m);
                prop_assert_eq!(
                    bdd.and(both, care),
                    automaton_service::bdd::FALSE,
                    "state {} has overlapping edges",
                    q
                );
            }
            union = bdd.or(union, l);
        }
        prop_assert!(bdd.implies(care, union), "state {} is incomplete", q);
    }
    Ok(())
}

/// Episodes of a finite specification end at the first accepting transition, so every word
/// that starts with the letters read up to it must satisfy the formula: each word's prefix up
/// to its first accepting transition, continued by another word.
fn check_finite(
    ldba: &automaton_service::Ldba,
    f: &proto::Ltl,
    props: &[proto::Proposition],
    words: &[automaton_service::semantics::Lasso],
) -> Result<(), TestCaseError> {
    for (w, rest) in words.iter().zip(words.iter().rev()) {
        let (mut q, mut i) = (ldba.initial, 0);
        let mut read = Vec::new();
        for _ in 0..2 * w.letters.len() {
            let letter = w.letters[i];
            read.push(letter);
            let truths = props
                .iter()
                .enumerate()
                .filter(|(b, _)| letter >> b & 1 == 1)
                .map(|(_, p)| p);
            let Ok(step) = ldba.step_props(q, truths) else {
                return Err(TestCaseError::fail("a letter outside the alphabet"));
            };
            if step.accepting {
                let mut letters = read.clone();
                letters.extend(&rest.letters);
                let word = automaton_service::semantics::Lasso {
                    loop_start: read.len() + rest.loop_start,
                    letters,
                };
                prop_assert!(
                    holds(f, props, &word),
                    "finite {}: accepted after {:?} but {:?} violates it",
                    f,
                    read,
                    word
                );
                break;
            }
            q = step.next;
            i = w.succ(i);
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: FORMULAS, ..ProptestConfig::default() })]

    #[test]
    fn ldba_accepts_exactly_the_models(
        f in common::formula(4, 5),
        words in proptest::collection::vec(common::lasso(4), WORDS),
    ) {
        let props = common::props(4);
        let text = f.to_string();
        let mut ldba = translate_ltl(&f, &text, &Options::default()).expect("translation");
        check_deterministic(&mut ldba)?;
        for w in &words {
            let want = holds(&f, &props, w);
            let got = accepts(&ldba, &props, w);
            prop_assert_eq!(want, got, "formula {} on {:?}: semantics {} but automaton {}", text, w, want, got);
        }
        if ldba.finite {
            check_finite(&ldba, &f, &props, &words)?;
        }
    }
}

/// Atoms whose names Spot's lexer treats specially when glued: `Ub` right after `U` is an atom,
/// `F0` is an atom, `x y` needs quotes.
const TRICKY: [&str; 4] = ["a", "Ub", "F0", "x y"];

proptest! {
    #![proptest_config(ProptestConfig { cases: COMPACT_FORMULAS, ..ProptestConfig::default() })]

    /// The same exact-semantics check on formulae written the way Spot's tools write them
    /// (`GFa`, `a Ub`, `V`, `TRUE`, `1`, Unicode operators): the parse of the compact text must
    /// have the language of the tree it was printed from.
    #[test]
    fn compact_spot_strings_have_the_language_of_their_tree(
        f in common::formula(4, 5),
        seed in any::<u64>(),
        words in proptest::collection::vec(common::lasso(4), COMPACT_WORDS),
    ) {
        let rename = |p: &proto::Proposition| {
            let i = ["a", "b", "c", "d"].iter().position(|n| *n == p.name).unwrap_or(0);
            proto::Ltl::atom(TRICKY[i])
        };
        let f = f.map_atoms(&mut |p| rename(p));
        let props: Vec<proto::Proposition> =
            TRICKY.iter().map(|n| proto::Proposition::atom(*n)).collect();
        let text = spot_style::print(&f, &mut spot_style::Choices::new(seed));
        let parsed = proto::parse_ltl(&text).map_err(|e| TestCaseError::fail(format!("{text}: {e}")))?;
        let ldba = translate_ltl(&parsed, &text, &Options::default()).expect("translation");
        for w in &words {
            let want = holds(&f, &props, w);
            let got = accepts(&ldba, &props, w);
            prop_assert_eq!(want, got, "{} (tree {}) on {:?}: semantics {} but automaton {}", text, f, w, want, got);
        }
    }
}

/// The cases the finite check found: `X !a` marked its first edge accepting (an episode would
/// have ended before `!a` was read), and `G F a`, one state with an accepting and a rejecting
/// self-loop, counted as finite.
#[test]
fn finite_specifications_end_only_once_met() {
    let props = common::props(4);
    let lasso = |letters: Vec<u64>, loop_start| automaton_service::semantics::Lasso {
        letters,
        loop_start,
    };
    // Bit 0 is `a`, bit 1 is `b`.
    let words = [
        lasso(vec![0, 1], 1),
        lasso(vec![1, 0], 1),
        lasso(vec![0, 0, 2], 2),
        lasso(vec![1, 2, 0], 2),
    ];
    for (text, finite) in [
        ("X !a", true),
        ("G F a", false),
        ("F (a & X b)", true),
        ("X X a", true),
    ] {
        let f = proto::parse_ltl(text).expect("formula");
        let ldba = translate_ltl(&f, text, &Options::default()).expect("translation");
        assert_eq!(ldba.finite, finite, "{text}");
        if finite {
            check_finite(&ldba, &f, &props, &words).expect(text);
        }
    }
}
