//! Every rewrite of `simplify` against exact LTL semantics on lasso words: the simplified
//! formula must hold on exactly the words the original holds on. Random formulae over every
//! operator, and each rule's own shapes with random subformulae in its holes.

mod common;

use automaton_service::formula::Arena;
use automaton_service::semantics::{Lasso, accepts, holds};
use automaton_service::simplify::simplify;
use automaton_service::{Options, translate_ltl};
use proptest::prelude::*;
use proto::{Ltl, parse_ltl};

/// Each rule's shapes (`{0}`, `{1}`: random subformulae), grouped by rule.
const SHAPES: &[&str] = &[
    // F e ≡ e
    "F (F {0} & G F {1})",
    "F X F {0}",
    "F (G F {0} & F {1})",
    // G u ≡ u
    "G (G {0} | F G {1})",
    "G X G {0}",
    "G (F G {0} & G {1})",
    // φ U e ≡ e, φ R u ≡ u
    "{0} U F {1}",
    "{0} U G F {1}",
    "{0} R G {1}",
    "{0} R F G {1}",
    // X f ≡ f for f eventual and universal
    "X G F {0}",
    "X F G {0}",
    "X (G F {0} & F G {1})",
    // W of universals, M of eventualities
    "G {0} W G {1}",
    "F {0} M F {1}",
    // a universal left of W, an eventuality left of M
    "G {0} W {1}",
    "F G {0} W X {1}",
    "F {0} M {1}",
    "G F {0} M X {1}",
    // the binary operators when one side implies the other
    "({0} & {1}) U {0}",
    "({0} & {1}) W {0}",
    "{0} R ({0} & {1})",
    "{0} M ({0} & {1})",
    // an absorbing operand: a ⇒ c under U and W, c ⇒ a under R and M
    "{0} U G {0}",
    "({0} & {1}) U G {0}",
    "{0} U ({0} U {1})",
    "{0} U ({0} W {1})",
    "{0} W G {0}",
    "{0} W (({0} | {1}) W {1})",
    "{0} R F {0}",
    "({0} | {1}) R F {0}",
    "{0} R ({0} R {1})",
    "{0} R ({0} M {1})",
    "{0} M F {0}",
    "({0} | {1}) M ({0} M {1})",
    // sides that cover every letter (U, W) or never meet (R, M)
    "{0} U !{0}",
    "{0} U ({1} | !{0})",
    "{0} W ({1} | !{0})",
    "{0} R !{0}",
    "{0} R ({1} & !{0})",
    "{0} M ({1} & !{0})",
    // implied conjuncts and implying disjuncts
    "{0} & F {0}",
    "G {0} & {0}",
    "{0} & ({0} | {1})",
    "({0} U {1}) & ({0} W {1})",
    "X {0} & X ({0} | {1})",
    "({0} M {1}) & ({0} R {1})",
    "{0} | F {0}",
    "G {0} | ({1} R {0})",
    "G {0} | ({1} W {0})",
    "({0} U {1}) | (({0} | {1}) U {1})",
    "G {0} & G ({0} | {1}) & F {1}",
    // a universal conjunct implies its X; X of a disjunct implies an eventual one
    "G {0} & X {0}",
    "G {0} & X G ({1} U X {0})",
    "F {0} | X {0}",
    "F {0} | X X ({0} & {1})",
    // contradictions and tautologies
    "{0} & G !{0}",
    "F {0} & G !{0}",
    "({0} U {1}) & G !{1}",
    "{0} | F !{0}",
    "G {0} | F !{0}",
    // X outermost (F X and G X are in NORMALISATIONS)
    "X {0} U X {1}",
    "X {0} W X {1}",
    "X {0} R X {1}",
    "X {0} M X {1}",
    "X (X {0} U X X {1})",
    // ... with X over a junction
    "G (X {0} | X {1})",
    "F (X {0} & X X {1})",
    "(X {0} | X {1}) U X {1}",
    "X {0} R (X {1} & X X {0})",
    // F/G merging
    "G {0} & G {1}",
    "F {0} | F {1}",
    "F G {0} & F G {1}",
    "G F {0} | G F {1}",
];

/// Rewrites to a normal form that is no smaller (`F X a ↦ X F a`): checked for their language
/// like the shapes, but not for shrinking.
const NORMALISATIONS: &[&str] = &[
    "F X {0}",
    "G X {0}",
    "G X F X {0}",
    // M of a universal, W of an eventuality: no smaller, but `G`/`F` the portfolio reads
    "{0} M G {1}",
    "{0} M (G {1} & F G {0})",
    "{0} W F {1}",
    "{0} W (F {1} | G F {0})",
    // a universal left of U, an eventuality left of R: no smaller, but one `F`/`G` obligation
    "G {0} U {1}",
    "(G {0} & F G {1}) U ({1} U {0})",
    "F {0} R {1}",
    "(F {0} | G F {1}) R ({1} R {0})",
];

fn same_language(f: &Ltl, words: &[Lasso]) -> Result<(), TestCaseError> {
    let props = common::props(3);
    let mut arena = Arena::new();
    // Register the atoms in the same order as `props`, so both sides print the same names.
    for p in &props {
        arena.atom_id(p);
    }
    let id = arena.from_ltl(f, false);
    let s = simplify(&mut arena, id);
    let text = arena.display(s).to_string();
    let g = parse_ltl(&text).map_err(|e| TestCaseError::fail(format!("{text}: {e}")))?;
    for w in words {
        let (want, got) = (holds(f, &props, w), holds(&g, &props, w));
        prop_assert_eq!(want, got, "{} simplified to {} on {:?}", f, text, w);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn simplified_formulae_keep_their_language(
        f in common::formula(3, 5),
        words in proptest::collection::vec(common::lasso(3), 24),
    ) {
        same_language(&f, &words)?;
    }

    #[test]
    fn each_rule_keeps_the_language_of_its_shapes(
        shape in 0..SHAPES.len() + NORMALISATIONS.len(),
        a in common::formula(3, 2),
        b in common::formula(3, 2),
        words in proptest::collection::vec(common::lasso(3), 24),
    ) {
        let shape = SHAPES.get(shape).unwrap_or_else(|| &NORMALISATIONS[shape - SHAPES.len()]);
        let text = shape.replace("{0}", &format!("({a})")).replace("{1}", &format!("({b})"));
        let f = parse_ltl(&text).map_err(|e| TestCaseError::fail(format!("{text}: {e}")))?;
        same_language(&f, &words)?;
    }
}

/// The shapes do shrink: on atoms, each is smaller after `simplify` than the constructors alone
/// make it.
#[test]
fn every_shape_shrinks_on_atoms() {
    // Tokens, temporal operators counted twice: `G a W G b` ↦ `G a | G b` shrinks.
    fn size(f: &Ltl) -> usize {
        let text = f.to_string();
        let tokens: Vec<&str> = text.split_whitespace().collect();
        let temporal = ["X", "F", "G", "U", "W", "R", "M"];
        tokens.len() + tokens.iter().filter(|t| temporal.contains(t)).count()
    }
    let mut unchanged = Vec::new();
    for shape in SHAPES {
        let text = shape.replace("{0}", "a").replace("{1}", "b");
        let f = parse_ltl(&text).unwrap();
        let mut arena = Arena::new();
        let id = arena.from_ltl(&f, false);
        let plain = arena.display(id).to_string();
        let s = simplify(&mut arena, id);
        let simplified = arena.display(s).to_string();
        let g = parse_ltl(&simplified).unwrap();
        if size(&g) >= size(&parse_ltl(&plain).unwrap()) {
            unchanged.push(format!("{text}: {plain} became {simplified}"));
        }
    }
    assert!(unchanged.is_empty(), "{unchanged:#?}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// `Options::unsimplified` (the formula as written) is still an exact translation.
    #[test]
    fn unsimplified_translation_accepts_exactly_the_models(
        f in common::formula(3, 5),
        words in proptest::collection::vec(common::lasso(3), 24),
    ) {
        let props = common::props(3);
        let options = Options { unsimplified: true, ..Options::default() };
        let text = f.to_string();
        let ldba = translate_ltl(&f, &text, &options).expect("translation");
        for w in &words {
            prop_assert_eq!(holds(&f, &props, w), accepts(&ldba, &props, w), "{} on {:?}", text, w);
        }
    }
}

/// The CLI's `--unsimplified` translates the formula as written: here, by the general
/// construction (`--no-weak`; the weak one gives 8 states either way), 20 states where the
/// rewrites give 8 (a formula of the random-formula bench).
#[test]
fn the_cli_translates_unsimplified_on_request() {
    let states = |extra: &[&str]| common::cli_states("G (b | a) W X c M d xor !F a & G b", extra);
    let (simplified, unsimplified) = (
        states(&["--no-weak"]),
        states(&["--unsimplified", "--no-weak"]),
    );
    assert!(
        simplified < unsimplified,
        "{simplified} states simplified, {unsimplified} unsimplified"
    );
}
