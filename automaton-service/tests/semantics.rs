//! The translation against exact LTL semantics on ultimately periodic words.
//!
//! For random formulae over ≤ 4 atoms with every operator and depth ≤ 5, and random lassos
//! `u·v^ω`, the LDBA accepts the word (some run, choosing ε-jumps, takes accepting edges
//! infinitely often) iff the formula holds on it. 2,000 formulae × 50 words = 100,000 cases.
//! Also: the non-ε part is deterministic and complete on every automaton.

mod common;

use automaton_service::semantics::{accepts, holds};
use automaton_service::{Options, translate_ltl};
use proptest::prelude::*;

const FORMULAS: u32 = 2_000;
const WORDS: usize = 50;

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
    }
}
