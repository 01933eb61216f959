//! The paper's 69 formulae: they translate, no automaton is larger than Rabinizer 4's, and
//! every reach-avoid sequence from every state is exact against the automaton:
//! - an assignment satisfies reach_i iff it takes the path's next transition (ε: EPSILON and
//!   the path's next state is an ε-target);
//! - an assignment satisfying avoid_i leaves the path: to the sink or back to an earlier
//!   state, never to the current or the next one.
//!
//! Checked without constraints and under each environment's alphabet constraints, on every
//! allowed assignment.

mod common;

use automaton_service::{Member, Options, translate};
use common::sequences::check_sequences;
use proto::Constraint;
use proto::Proposition;
use proto::specs::paper_specs;

const RABINIZER: &str = include_str!("../../data/rabinizer4_sizes.txt");

fn rabinizer_states(name: &str) -> usize {
    RABINIZER
        .lines()
        .filter(|l| !l.starts_with('#'))
        .find_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.first() == Some(&name)).then(|| f[2].parse().unwrap())
        })
        .unwrap_or_else(|| panic!("no anchor for {name}"))
}

/// The environment's constraints on placeholder atoms (see the actor crate's environments).
fn env_constraints(env: &str, atoms: &[Proposition]) -> Vec<Constraint> {
    let with_prefix = |p: &str| -> Vec<Proposition> {
        atoms
            .iter()
            .filter(|a| a.name.starts_with(p))
            .cloned()
            .collect()
    };
    match env {
        // Zones are disjoint and a colour names one pair: one colour at a time. (XYZ goal
        // regions may overlap when a template conjoins them, as φ13 does: no constraint.)
        "rgb_zone" => vec![Constraint::Exclusive(vec![])],
        // Two points: at most two goals at once.
        "xyxy" => vec![Constraint::AtMost(2, vec![])],
        // One cell at a time; radiation is independent of the goal cells.
        "fallout" => vec![Constraint::Exclusive(with_prefix("loc"))],
        _ => vec![],
    }
}

#[test]
fn paper_formulas_are_compact_and_their_sequences_exact() {
    let specs = paper_specs();
    assert_eq!(specs.len(), 69);
    let mut steps = 0;
    for spec in &specs {
        let mut ldba = translate(&spec.formula, &Options::default()).unwrap();
        let rab = rabinizer_states(&spec.name);
        assert!(
            ldba.num_live_states() <= rab,
            "{}: {} states, Rabinizer 4 has {rab}",
            spec.name,
            ldba.num_live_states()
        );
        // Table 7a is finite-horizon, Table 6 reach-avoid: both are finite specifications.
        assert_eq!(
            ldba.finite,
            spec.kind != proto::specs::SpecKind::Infinite,
            "{}",
            spec.name
        );
        steps += check_sequences(&spec.name, &mut ldba);

        let options = Options {
            constraints: env_constraints(&spec.env, &ldba.atoms),
            ..Options::default()
        };
        let mut constrained = translate(&spec.formula, &options).unwrap();
        assert!(
            constrained.num_states() <= ldba.num_states(),
            "{}: constraints grew the automaton",
            spec.name
        );
        assert_ne!(
            constrained.initial,
            constrained.sink.unwrap_or(usize::MAX),
            "{}: unsatisfiable under its environment",
            spec.name
        );
        steps += check_sequences(&spec.name, &mut constrained);
    }
    assert!(steps > 1000, "only {steps} sequence steps checked");
}

/// The portfolio's lazy start of `F θ` and its splits of disjunctions never win on the paper's
/// formulae, with or without their environments' constraints: their automata, and so the
/// sequences the policies were trained and evaluated on, are the eager construction's.
#[test]
fn paper_formulas_keep_their_eager_automata() {
    for spec in &paper_specs() {
        let atoms = translate(&spec.formula, &Options::default()).unwrap().atoms;
        for constraints in [Vec::new(), env_constraints(&spec.env, &atoms)] {
            let portfolio = Options {
                constraints,
                ..Options::default()
            };
            let eager = Options {
                lazy: Member::Never,
                split: Member::Never,
                split_states: Member::Never,
                ..portfolio.clone()
            };
            let (ldba, plain) = (
                translate(&spec.formula, &portfolio).unwrap(),
                translate(&spec.formula, &eager).unwrap(),
            );
            assert_eq!(ldba.num_states(), plain.num_states(), "{}", spec.name);
            assert_eq!(ldba.num_epsilon(), plain.num_epsilon(), "{}", spec.name);
            for (a, b) in ldba.states.iter().zip(&plain.states) {
                assert_eq!(a.description, b.description, "{}", spec.name);
            }
        }
    }
}
