//! `split_first_reach` on every reach-avoid sequence of every state of the paper's 69
//! formulae: the automaton's candidates stay, in order, each followed by its refinements; a
//! refinement changes the first reach alone, on every assignment its reach implies the
//! original's, and the refinements together cover it.

use actor::evaluate::{MAX_SPLIT, first_reach_refinements, local_candidates, split_first_reach};
use automaton_service::{Options, translate};
use proto::specs::paper_specs;
use proto::{BoolFormula, Proposition};

#[test]
fn refinements_refine_the_first_reach_and_cover_it() {
    let (mut split, mut copies) = (0usize, 0usize);
    let mut split_disjunction = false;
    for spec in paper_specs() {
        let mut ldba = translate(&spec.formula, &Options::default()).unwrap();
        let n = ldba.atoms.len();
        for q in 0..ldba.num_states() {
            let candidates = local_candidates(&mut ldba, q);
            let mut expected = Vec::new();
            for c in &candidates {
                let refined = first_reach_refinements(c);
                expected.push(c.clone());
                expected.extend(refined.iter().cloned());
                if refined.is_empty() {
                    continue;
                }
                split += 1;
                copies += refined.len();
                assert!((2..=MAX_SPLIT).contains(&refined.len()), "{}", spec.name);
                let reach = &c.sequence.steps[0].reach;
                split_disjunction |= matches!(reach, BoolFormula::Or(xs)
                    if xs.iter().all(|x| matches!(x, BoolFormula::Prop(_))));
                for r in &refined {
                    assert_eq!(r.sequence.steps[0].avoid, c.sequence.steps[0].avoid);
                    assert_eq!(r.sequence.steps[1..], c.sequence.steps[1..]);
                    assert_eq!(r.epsilon_target, c.epsilon_target);
                }
                for m in 0..1u32 << n {
                    let mut holds =
                        |p: &Proposition| ldba.atom_index(p).is_some_and(|i| m >> i & 1 == 1);
                    let original = reach.eval(&mut holds);
                    let mut any = false;
                    for r in &refined {
                        let h = r.sequence.steps[0].reach.eval(&mut holds);
                        assert!(
                            !h || original,
                            "{}: {} does not imply {reach}",
                            spec.name,
                            r.sequence.steps[0].reach
                        );
                        any |= h;
                    }
                    assert_eq!(any, original, "{}: {reach} not covered at {m:b}", spec.name);
                }
            }
            assert_eq!(split_first_reach(candidates), expected, "{}", spec.name);
        }
    }
    // The paper's formulae have first reaches to split (φ24's `loc0 | loc1`, …).
    assert!(
        split_disjunction && split >= 10 && copies >= 2 * split,
        "{split} {copies}"
    );
}
