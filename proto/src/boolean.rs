//! Boolean formulae over propositions, and the reach-avoid sequences built from them.
//!
//! A reach-avoid sequence `((β⁺₀, β⁻₀), …, (β⁺ₙ₋₁, β⁻ₙ₋₁))` asks the agent to satisfy `β⁺₀` while
//! never satisfying `β⁻₀`, then `β⁺₁`, and so on. A reach of [`BoolFormula::Epsilon`] asks for
//! the ε-action: an unobserved jump of the automaton.
//!
//! Formulae serialise as text in the LTL syntax (`!(at0 | at1) & pos(0.1,0.2,0.3)`, `EPSILON`),
//! which keeps JSON readable and lets the depth-limited parser guard every decoder.

use std::fmt;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::lexer::{Tok, lex};
use crate::ltl::{ParseError, Parsed, Parser};
use crate::proposition::Proposition;

/// A Boolean formula over propositions, with a distinguished ε.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BoolFormula {
    True,
    False,
    /// The ε token: "take the automaton's ε-transition".
    Epsilon,
    Prop(Proposition),
    Not(Box<BoolFormula>),
    And(Vec<BoolFormula>),
    Or(Vec<BoolFormula>),
}

impl BoolFormula {
    pub fn prop(p: Proposition) -> Self {
        BoolFormula::Prop(p)
    }

    pub fn atom(name: &str) -> Self {
        BoolFormula::Prop(Proposition::atom(name))
    }

    /// Conjunction, folding constants, flattening nested conjunctions.
    pub fn and(xs: impl IntoIterator<Item = BoolFormula>) -> Self {
        let mut out = Vec::new();
        for x in xs {
            match x {
                BoolFormula::True => {}
                BoolFormula::False => return BoolFormula::False,
                BoolFormula::And(ys) => out.extend(ys),
                x => out.push(x),
            }
        }
        match out.len() {
            0 => BoolFormula::True,
            1 => out.pop().unwrap_or(BoolFormula::True),
            _ => BoolFormula::And(out),
        }
    }

    /// Disjunction, folding constants, flattening nested disjunctions.
    pub fn or(xs: impl IntoIterator<Item = BoolFormula>) -> Self {
        let mut out = Vec::new();
        for x in xs {
            match x {
                BoolFormula::False => {}
                BoolFormula::True => return BoolFormula::True,
                BoolFormula::Or(ys) => out.extend(ys),
                x => out.push(x),
            }
        }
        match out.len() {
            0 => BoolFormula::False,
            1 => out.pop().unwrap_or(BoolFormula::False),
            _ => BoolFormula::Or(out),
        }
    }

    pub fn is_epsilon(&self) -> bool {
        matches!(self, BoolFormula::Epsilon)
    }

    /// Evaluates the formula on an assignment given as a truth function. ε is false on every
    /// assignment: it is reached by the ε-action only.
    pub fn eval(&self, holds: &mut impl FnMut(&Proposition) -> bool) -> bool {
        match self {
            BoolFormula::True => true,
            BoolFormula::False | BoolFormula::Epsilon => false,
            BoolFormula::Prop(p) => holds(p),
            BoolFormula::Not(f) => !f.eval(holds),
            BoolFormula::And(xs) => xs.iter().all(|x| x.eval(holds)),
            BoolFormula::Or(xs) => xs.iter().any(|x| x.eval(holds)),
        }
    }

    /// The formula's disjunctive normal form, cube by cube (each a conjunction of literals),
    /// or `None` when it has more than `max` cubes on the way or holds ε. Contradictory cubes
    /// (`p & !p`) and repeated ones are dropped, so `False` has none and `True` one, empty.
    pub fn cubes(&self, max: usize) -> Option<Vec<BoolFormula>> {
        let cubes = literal_cubes(self, true, max)?;
        Some(
            cubes
                .into_iter()
                .map(|c| {
                    BoolFormula::and(c.into_iter().map(|(p, positive)| {
                        let atom = BoolFormula::Prop(p);
                        if positive {
                            atom
                        } else {
                            BoolFormula::Not(Box::new(atom))
                        }
                    }))
                })
                .collect(),
        )
    }

    /// The formula's disjunctive normal form as literals: each cube a list of `(proposition,
    /// positive)`, `None` as for [`BoolFormula::cubes`].
    pub fn cube_literals(&self, max: usize) -> Option<Vec<Vec<(Proposition, bool)>>> {
        literal_cubes(self, true, max)
    }

    /// Number of syntax-tree nodes, the size measure that formula minimisation reduces.
    pub fn size(&self) -> usize {
        match self {
            BoolFormula::Not(f) => 1 + f.size(),
            BoolFormula::And(xs) | BoolFormula::Or(xs) => {
                1 + xs.iter().map(BoolFormula::size).sum::<usize>()
            }
            _ => 1,
        }
    }

    /// Calls `f` on every proposition occurrence, left to right.
    pub fn for_each_prop<'a>(&'a self, f: &mut impl FnMut(&'a Proposition)) {
        match self {
            BoolFormula::Prop(p) => f(p),
            BoolFormula::Not(g) => g.for_each_prop(f),
            BoolFormula::And(xs) | BoolFormula::Or(xs) => {
                for x in xs {
                    x.for_each_prop(f);
                }
            }
            _ => {}
        }
    }

    /// The distinct propositions, in order of first occurrence.
    pub fn propositions(&self) -> Vec<Proposition> {
        let mut out: Vec<Proposition> = Vec::new();
        self.for_each_prop(&mut |p| {
            if !out.contains(p) {
                out.push(p.clone());
            }
        });
        out
    }

    /// Parses a Boolean formula: `! & | -> <-> xor`, constants, atoms, predicate instances and
    /// `EPSILON`. Temporal operators are rejected.
    pub fn parse(input: &str) -> Result<BoolFormula, ParseError> {
        let toks = lex(input)?;
        let mut p = Parser::new(input, &toks);
        let f = bool_expr(&mut p, 0, 0)?;
        p.expect_eof()?;
        Ok(f.node)
    }
}

fn bool_expr(
    p: &mut Parser<'_>,
    min_bp: u8,
    depth: usize,
) -> Result<Parsed<BoolFormula>, ParseError> {
    if depth > crate::ltl::MAX_DEPTH {
        return Err(p.error(format!(
            "formula nested deeper than {} levels",
            crate::ltl::MAX_DEPTH
        )));
    }
    let mut lhs = bool_prefix(p, depth)?;
    loop {
        // Same binding powers as the LTL grammar.
        let (lbp, rbp) = match p.peek() {
            Tok::Implies | Tok::Equiv => (1, 1),
            Tok::Or => (2, 3),
            Tok::Xor => (3, 4),
            Tok::And => (4, 5),
            Tok::Star => (5, 6),
            Tok::Until | Tok::Release | Tok::WeakUntil | Tok::StrongRelease => {
                return Err(p.error("temporal operators are not allowed in a Boolean formula"));
            }
            _ => break,
        };
        if lbp < min_bp {
            break;
        }
        let op = p.bump();
        let rhs = bool_expr(p, rbp, depth + 1)?;
        let depth = lhs.depth.max(rhs.depth) + 1;
        p.count_node(depth)?;
        let (a, b) = (lhs.node, rhs.node);
        let node = match op {
            Tok::And | Tok::Star => BoolFormula::and([a, b]),
            Tok::Or => BoolFormula::or([a, b]),
            Tok::Implies => BoolFormula::or([!a, b]),
            Tok::Equiv => BoolFormula::or([
                BoolFormula::and([a.clone(), b.clone()]),
                BoolFormula::and([!a, !b]),
            ]),
            _ => BoolFormula::or([
                BoolFormula::and([a.clone(), !b.clone()]),
                BoolFormula::and([!a, b]),
            ]),
        };
        lhs = Parsed::new(node, depth);
    }
    Ok(lhs)
}

fn bool_prefix(p: &mut Parser<'_>, depth: usize) -> Result<Parsed<BoolFormula>, ParseError> {
    match p.peek().clone() {
        Tok::Not => {
            p.bump();
            let inner = bool_expr(p, 8, depth + 1)?;
            let d = inner.depth + 1;
            p.count_node(d)?;
            Ok(Parsed::new(!inner.node, d))
        }
        Tok::LParen => {
            p.bump();
            let inner = bool_expr(p, 0, depth + 1)?;
            if *p.peek() != Tok::RParen {
                return Err(p.expected("')'"));
            }
            p.bump();
            Ok(inner)
        }
        Tok::True => {
            p.bump();
            Ok(Parsed::new(BoolFormula::True, 1))
        }
        Tok::False => {
            p.bump();
            Ok(Parsed::new(BoolFormula::False, 1))
        }
        Tok::Epsilon => {
            p.bump();
            Ok(Parsed::new(BoolFormula::Epsilon, 1))
        }
        Tok::Name(name) => {
            p.bump();
            p.count_node(1)?;
            let (prop, negated) = p.atom(name)?;
            let atom = BoolFormula::Prop(prop);
            Ok(Parsed::new(if negated { !atom } else { atom }, 1))
        }
        Tok::Next | Tok::Finally | Tok::Globally | Tok::Bracket(_) => {
            Err(p.error("temporal operators are not allowed in a Boolean formula"))
        }
        _ => Err(p.expected("a Boolean formula (atom, constant, '!' or '(')")),
    }
}

impl fmt::Display for BoolFormula {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // 0: Or, 1: And, 2: atoms, constants and negations.
        fn level(x: &BoolFormula) -> u8 {
            match x {
                BoolFormula::Or(_) => 0,
                BoolFormula::And(_) => 1,
                _ => 2,
            }
        }
        match self {
            BoolFormula::True => f.write_str("true"),
            BoolFormula::False => f.write_str("false"),
            BoolFormula::Epsilon => f.write_str("EPSILON"),
            BoolFormula::Prop(p) => write!(f, "{p}"),
            BoolFormula::Not(x) => {
                if level(x) == 2 {
                    write!(f, "!{x}")
                } else {
                    write!(f, "!({x})")
                }
            }
            BoolFormula::And(xs) | BoolFormula::Or(xs) => {
                let (me, op) = if matches!(self, BoolFormula::Or(_)) {
                    (0, " | ")
                } else {
                    (1, " & ")
                };
                if xs.is_empty() {
                    return f.write_str(if me == 0 { "false" } else { "true" });
                }
                for (i, x) in xs.iter().enumerate() {
                    if i > 0 {
                        f.write_str(op)?;
                    }
                    if level(x) <= me {
                        write!(f, "({x})")?;
                    } else {
                        write!(f, "{x}")?;
                    }
                }
                Ok(())
            }
        }
    }
}

impl Serialize for BoolFormula {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for BoolFormula {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        BoolFormula::parse(&text).map_err(serde::de::Error::custom)
    }
}

impl std::str::FromStr for BoolFormula {
    type Err = ParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        BoolFormula::parse(s)
    }
}

impl std::ops::Not for BoolFormula {
    type Output = BoolFormula;

    /// Negation, folding constants and double negations.
    fn not(self) -> BoolFormula {
        match self {
            BoolFormula::True => BoolFormula::False,
            BoolFormula::False => BoolFormula::True,
            BoolFormula::Not(g) => *g,
            g => BoolFormula::Not(Box::new(g)),
        }
    }
}

/// One step of a reach-avoid sequence: satisfy `reach` without ever satisfying `avoid`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ReachAvoid {
    pub reach: BoolFormula,
    pub avoid: BoolFormula,
}

/// A reach-avoid sequence, current step first.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Sequence {
    pub steps: Vec<ReachAvoid>,
}

impl Sequence {
    pub fn new(steps: Vec<ReachAvoid>) -> Self {
        Sequence { steps }
    }

    pub fn len(&self) -> usize {
        self.steps.len()
    }

    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// The distinct propositions of all steps, in order of first occurrence.
    pub fn propositions(&self) -> Vec<Proposition> {
        let mut out: Vec<Proposition> = Vec::new();
        for s in &self.steps {
            for f in [&s.reach, &s.avoid] {
                f.for_each_prop(&mut |p| {
                    if !out.contains(p) {
                        out.push(p.clone());
                    }
                });
            }
        }
        out
    }
}

impl fmt::Display for Sequence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("[")?;
        for (i, s) in self.steps.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "({}, {})", s.reach, s.avoid)?;
        }
        f.write_str("]")
    }
}

/// A cube: literals (proposition, polarity), each proposition once.
type Cube = Vec<(Proposition, bool)>;

/// The DNF cubes of `f` (of `!f` when `positive` is false), `None` past `max` cubes or at ε.
fn literal_cubes(f: &BoolFormula, positive: bool, max: usize) -> Option<Vec<Cube>> {
    let cubes = match (f, positive) {
        (BoolFormula::Epsilon, _) => return None,
        (BoolFormula::True, true) | (BoolFormula::False, false) => vec![Vec::new()],
        (BoolFormula::True, false) | (BoolFormula::False, true) => Vec::new(),
        (BoolFormula::Prop(p), _) => vec![vec![(p.clone(), positive)]],
        (BoolFormula::Not(g), _) => literal_cubes(g, !positive, max)?,
        // A disjunction (or a negated conjunction): the union of the parts' cubes.
        (BoolFormula::Or(xs), true) | (BoolFormula::And(xs), false) => {
            let mut out: Vec<Cube> = Vec::new();
            for x in xs {
                for c in literal_cubes(x, positive, max)? {
                    if !out.iter().any(|o| same_cube(o, &c)) {
                        out.push(c);
                    }
                }
                if out.len() > max {
                    return None;
                }
            }
            out
        }
        // A conjunction (or a negated disjunction): every way of taking one cube of each part.
        (BoolFormula::And(xs), true) | (BoolFormula::Or(xs), false) => {
            let mut out: Vec<Cube> = vec![Vec::new()];
            for x in xs {
                let part = literal_cubes(x, positive, max)?;
                let mut next: Vec<Cube> = Vec::new();
                for a in &out {
                    for b in &part {
                        let Some(c) = merge_cubes(a, b) else { continue };
                        if !next.iter().any(|o| same_cube(o, &c)) {
                            next.push(c);
                        }
                        if next.len() > max {
                            return None;
                        }
                    }
                }
                out = next;
            }
            out
        }
    };
    (cubes.len() <= max).then_some(cubes)
}

/// Whether two cubes hold the same literals (in any order).
fn same_cube(a: &Cube, b: &Cube) -> bool {
    a.len() == b.len() && a.iter().all(|l| b.contains(l))
}

/// The conjunction of two cubes, `None` when one's literal contradicts the other's.
fn merge_cubes(a: &Cube, b: &Cube) -> Option<Cube> {
    let mut out = a.clone();
    for (p, positive) in b {
        match out.iter().find(|(q, _)| q == p) {
            Some((_, same)) if same == positive => {}
            Some(_) => return None,
            None => out.push((p.clone(), *positive)),
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_display_round_trip() {
        for s in [
            "a",
            "!a",
            "a & b",
            "a | b & c",
            "(a | b) & c",
            "!(a | b) & pos(0.1,-0.2,0.3)",
            "EPSILON",
            "true",
            "false",
            "!(a & b)",
        ] {
            let f = BoolFormula::parse(s).unwrap();
            let printed = f.to_string();
            assert_eq!(BoolFormula::parse(&printed).unwrap(), f, "{s} -> {printed}");
        }
        assert!(BoolFormula::parse("F a").is_err());
        assert!(BoolFormula::parse("a U b").is_err());
    }

    #[test]
    fn eval_and_json() {
        let f = BoolFormula::parse("(a -> b) & !EPSILON").unwrap();
        assert!(f.eval(&mut |p| p.name == "b"));
        assert!(!f.eval(&mut |p| p.name == "a"));
        let seq = Sequence::new(vec![ReachAvoid {
            reach: BoolFormula::parse("at(0.1,0.2,0.3)").unwrap(),
            avoid: BoolFormula::parse("!a").unwrap(),
        }]);
        let json = serde_json::to_string(&seq).unwrap();
        assert_eq!(
            json,
            r#"{"steps":[{"reach":"at(0.1,0.2,0.3)","avoid":"!a"}]}"#
        );
        let back: Sequence = serde_json::from_str(&json).unwrap();
        assert_eq!(back, seq);
        assert!(serde_json::from_str::<BoolFormula>("\"a &\"").is_err());
    }

    /// `cubes` is exact: on every assignment the formula holds iff one of its cubes does, each
    /// cube is a conjunction of literals over the formula's propositions, and a formula with
    /// more cubes than allowed (or ε) has none.
    #[test]
    fn cubes_are_an_exact_disjunctive_normal_form() {
        use proptest::prelude::*;
        use proptest::test_runner::{Config, TestRunner};
        let atoms = ["a", "b", "c", "d"];
        let leaf = prop_oneof![
            Just(BoolFormula::True),
            Just(BoolFormula::False),
            (0..atoms.len()).prop_map(move |i| BoolFormula::atom(atoms[i])),
        ];
        let formula = leaf.prop_recursive(4, 24, 3, |inner| {
            prop_oneof![
                inner.clone().prop_map(|f| BoolFormula::Not(Box::new(f))),
                proptest::collection::vec(inner.clone(), 2..4).prop_map(BoolFormula::And),
                proptest::collection::vec(inner, 2..4).prop_map(BoolFormula::Or),
            ]
        });
        let mut runner = TestRunner::new(Config {
            cases: 2000,
            rng_algorithm: proptest::test_runner::RngAlgorithm::ChaCha,
            ..Config::default()
        });
        runner
            .run(&formula, |f| {
                let cubes = f
                    .cubes(16)
                    .expect("four atoms have at most 81 cubes, 16 here");
                for c in &cubes {
                    let literal = |x: &BoolFormula| match x {
                        BoolFormula::Prop(_) => true,
                        BoolFormula::Not(p) => matches!(**p, BoolFormula::Prop(_)),
                        _ => false,
                    };
                    match c {
                        BoolFormula::And(xs) => prop_assert!(xs.iter().all(literal), "{c}"),
                        BoolFormula::True => {}
                        x => prop_assert!(literal(x), "{c}"),
                    }
                }
                for m in 0..16u32 {
                    let mut holds = |p: &Proposition| {
                        atoms
                            .iter()
                            .position(|a| *a == p.name)
                            .is_some_and(|i| m >> i & 1 == 1)
                    };
                    let any = cubes.iter().any(|c| c.eval(&mut holds));
                    prop_assert_eq!(f.eval(&mut holds), any, "{} on {:04b}: {:?}", f, m, cubes);
                }
                Ok(())
            })
            .unwrap_or_else(|e| panic!("{e}"));
        let wide = BoolFormula::parse("(a | b) & (c | d) & (e | g)").unwrap();
        assert_eq!(wide.cubes(8).map(|c| c.len()), Some(8));
        assert_eq!(wide.cubes(7), None);
        assert_eq!(BoolFormula::parse("a & !a").unwrap().cubes(4), Some(vec![]));
        assert_eq!(BoolFormula::True.cubes(4), Some(vec![BoolFormula::True]));
        assert_eq!(BoolFormula::Epsilon.cubes(4), None);
    }
}
