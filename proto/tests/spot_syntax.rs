//! Spot's syntax, exactly: its lexical rules (`GFa` is `G F a`, `a Ub` is `a U b`, `F0` is an
//! atom), every operator spelling, constants in any letter case, bounded operators, and the
//! rejection of PSL. The property test prints random trees the way Spot's tools write them
//! and checks that the parse is the tree.

#[path = "support/spot_style.rs"]
mod spot_style;

#[path = "support/trees.rs"]
mod trees;

use proptest::prelude::*;
use proto::{BoolFormula, Ltl, Proposition, parse_ltl};

fn p(s: &str) -> Ltl {
    parse_ltl(s).unwrap_or_else(|e| panic!("{s}: {e}"))
}

fn err(s: &str) -> String {
    match parse_ltl(s) {
        Ok(f) => panic!("{s} parsed as {f}"),
        Err(e) => e.message,
    }
}

/// Pairs that must parse to the same tree; the right side is written spaced and explicit.
const SAME: &[(&str, &str)] = &[
    // Unary operators glued to their operands.
    ("GFa", "G F a"),
    ("FGa", "F G a"),
    ("Fa U Gb", "(F a) U (G b)"),
    ("XXb", "X X b"),
    ("F!Gb", "F !G b"),
    ("GFXa", "G F X a"),
    ("X!a", "X !a"),
    ("Fpos(0.1,0.2,0.3)", "F pos(0.1,0.2,0.3)"),
    ("GFloc(4,17)", "G F loc(4,17)"),
    ("Ftrue", "F true"),
    ("FFalse", "F false"),
    ("GF1x", "G \"F1x\""),
    // After an operand, U R V W M are operators even when glued to what follows.
    ("a Ub", "a U b"),
    ("a Rb", "a R b"),
    ("a Vb", "a R b"),
    ("a Wb", "a W b"),
    ("a Mb", "a M b"),
    ("(a)Ub", "a U b"),
    ("(a)U(b)", "a U b"),
    ("\"x y\"Ub", "\"x y\" U b"),
    ("pos(1,2)Ub", "pos(1,2) U b"),
    ("a UFb", "a U F b"),
    ("a UUb", "a U \"Ub\""),
    ("p=0Uq=1", "!p U q"),
    ("p=0UFXp=1", "!p U F X p"),
    ("a U0", "a U false"),
    // `V` is release; single operator letters are operators anywhere.
    ("a V b", "a R b"),
    ("Vx", "\"Vx\""),
    // Constants.
    ("TRUE", "true"),
    ("True", "true"),
    ("tRuE", "true"),
    ("FALSE", "false"),
    ("1 U 0", "true U false"),
    // Quoted atoms: the name is what is between the quotes, `\` escaping the next character.
    ("\"x y\" & \"a\\\"b\"", "\"x y\" & \"a\\\"b\""),
    // Other spellings.
    ("[]<>a", "G F a"),
    ("[] <> a", "G F a"),
    ("()a", "X a"),
    ("□◇a → ○b", "G F a -> X b"),
    ("¬a ∧ b ∨ c", "(!a & b) | c"),
    ("a ⊕ b", "a xor b"),
    ("a ⇔ b", "a <-> b"),
    ("a /\\ b \\/ c", "(a & b) | c"),
    ("a && b || c", "(a & b) | c"),
    ("a --> b <--> c", "a -> (b <-> c)"),
    ("a => b <=> c", "a -> (b <-> c)"),
    ("a ^ b", "a xor b"),
    ("~a", "!a"),
    ("a + b", "a | b"),
    ("a * b", "a & b"),
    ("a & b * c", "a & (b & c)"),
    ("a * b U c", "a & (b U c)"),
    ("a /* a comment /* nested */ */ & b", "a & b"),
    ("p\u{305} & q=1", "!p & q"),
    ("rad(.45) & loc(4, 17)", "rad(0.45) & loc(4,17)"),
    ("Ⓧa", "X a"),
    // Bounded operators, expanded as Spot expands them.
    ("X[3] a", "X X X a"),
    ("X[3]a", "X X X a"),
    ("X [0] a", "a"),
    ("X[!] a", "X a"),
    ("X[2!] a", "X X a"),
    ("X[]a", "X G a"),
    ("X [] a", "X G a"),
    ("F[1..3]a", "X (a | X (a | X a))"),
    ("F[1:3]a", "X (a | X (a | X a))"),
    ("F[1,3]a", "X (a | X (a | X a))"),
    ("F[1 to 3]a", "X (a | X (a | X a))"),
    ("F[1..3!]a", "X (a | X (a | X a))"),
    ("G[2..4]a", "X X (a & X (a & X a))"),
    ("G[2:4]a", "X X (a & X (a & X a))"),
    ("F[0..0] a", "a"),
    ("F[2..2] a", "X X a"),
    ("F[2..] a", "X X F a"),
    ("F[2..$] a", "X X F a"),
    ("G[1:inf] a", "X G a"),
    ("G[0..] a", "G a"),
    ("F[1..2] a U b", "(X (a | X a)) U b"),
    ("F[1..2](a U b)", "X ((a U b) | X (a U b))"),
    ("X[2] a & b", "(X X a) & b"),
    ("GF[1..2]a", "G X (a | X a)"),
];

#[test]
fn spot_forms_parse_as_spot_parses_them() {
    for (spot, ours) in SAME {
        assert_eq!(p(spot), p(ours), "{spot}");
    }
}

#[test]
fn atoms_that_look_like_operators() {
    for name in [
        "F0", "G1x", "X2", "Ua", "Rb", "Vc", "Wd", "Me", "TRUEx", "trueish", "x.y", "_z",
    ] {
        assert_eq!(p(name), Ltl::atom(name), "{name}");
        // Printed and parsed back, they stay atoms.
        assert_eq!(p(&Ltl::atom(name).to_string()), Ltl::atom(name), "{name}");
    }
    for name in ["Fa", "GF", "X", "U", "V", "TRUE", "False", "xor", "x y", ""] {
        let printed = Ltl::atom(name).to_string();
        assert!(printed.starts_with('"'), "{name} printed bare as {printed}");
        assert_eq!(p(&printed), Ltl::atom(name), "{name}");
    }
    assert_eq!(
        p("\"x y\""),
        Ltl::Atom(Proposition::atom("x y")),
        "the quotes are not part of the name"
    );
}

/// Formulas as Spot's `randltl` prints them (compact unary operators, spaced binary ones).
#[test]
fn randltl_outputs() {
    for (spot, ours) in [
        ("G(p0 U Xp1)", "G (p0 U X p1)"),
        ("Fp0 R (Gp1 W !p2)", "(F p0) R ((G p1) W (!p2))"),
        ("XF!p0 M (p1 xor Gp2)", "(X F !p0) M (p1 xor G p2)"),
        ("!(Gp0 <-> XXp1)", "!((G p0) <-> (X X p1))"),
        ("GF(p0 -> XFp1)", "G F (p0 -> X F p1)"),
        ("(p0 & Fp1) | (!p0 & G!p1)", "(p0 & F p1) | (!p0 & G !p1)"),
        ("X(p1 U (p0 W Fp2))", "X (p1 U (p0 W F p2))"),
        ("F(GFp0 & XGp1)", "F ((G F p0) & (X G p1))"),
        ("0 R (p0 M 1)", "false R (p0 M true)"),
        ("G(!p0 | XXXp0)", "G (!p0 | X X X p0)"),
        ("(p0 V p1) & FGp2", "(p0 R p1) & F G p2"),
    ] {
        assert_eq!(p(spot), p(ours), "{spot}");
    }
}

#[test]
fn unsupported_forms_are_rejected_with_a_reason() {
    for psl in [
        "{a;b}",
        "{a[*2]} |-> b",
        "a[*]",
        "a[+]",
        "a[=2]",
        "a[->]",
        "a[:*]",
        "{a}!",
        "a |-> b",
        "a |=> b",
        "{a}[]-> b",
        "{a}<>-> b",
        "##1 a",
        "##[1:2] a",
        "a ; b",
    ] {
        let m = err(psl);
        assert!(m.contains("PSL"), "{psl}: {m}");
    }
    assert!(err("first_match(a)").contains("PSL"));
    // Bounds.
    assert!(err("X[300] a").contains("maximum supported repetition (254)"));
    assert!(err("F[3..1] a").contains("reversed range"));
    assert!(err("F[2] a").contains("expects two bounds"));
    assert!(err("G[..3] a").contains("first number"));
    assert!(err("X[1..2] a").contains("one count"));
    assert!(err("F[1..2 a").contains("unexpected"));
    assert!(err("F[1..2").contains("missing closing bracket"));
    assert!(err("F[0..200] a").contains("nested deeper"));
    // Errors name the token as written.
    let m = err("a ~ b");
    assert!(m.contains("found '~'"), "{m}");
    assert!(err("a 2").contains("numbers appear only as parameters"));
    assert!(err("/* open").contains("unclosed comment"));
    assert!(err("\"abc").contains("unterminated"));
    assert!(err("true=0").contains("may only follow an atom"));
    assert!(err("10").contains("'0'"));
    assert!(err("EPSILON").contains("reach-avoid"));
    assert!(err("V").contains("expected a formula"));
    assert!(err("U p0 p1").contains("expected a formula"));
    assert!(err("a - b").contains("unexpected character '-'"));
    assert!(err("a U").contains("end of input"));
}

#[test]
fn boolean_formulae_follow_the_same_rules() {
    let f = BoolFormula::parse("p=0 & TRUE & \"x y\" * b").expect("parses");
    assert_eq!(f, BoolFormula::parse("!p & \"x y\" & b").expect("parses"));
    assert!(BoolFormula::parse("Fa").is_err());
    assert!(BoolFormula::parse("a Ub").is_err());
}

fn tricky_formula() -> impl Strategy<Value = Ltl> {
    let names = vec![
        "a", "b", "p0", "F0", "G1x", "X2", "Ua", "Vb", "trueish", "x.y", "_z", "Fa", "x y", "TRUE",
        "U", "",
    ];
    let leaf = prop_oneof![
        6 => proptest::sample::select(names).prop_map(Ltl::atom),
        1 => (-4i32..4, 0i32..20).prop_map(|(x, y)| Ltl::Atom(Proposition::instance(
            "pos",
            vec![f64::from(x) / 4.0, f64::from(y) * 0.1]
        ))),
        1 => Just(Ltl::True),
        1 => Just(Ltl::False),
    ];
    trees::trees(leaf.boxed(), 6, 64)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5000, ..ProptestConfig::default() })]

    #[test]
    fn compact_spot_style_parses_to_the_tree(f in tricky_formula(), seed in any::<u64>()) {
        let text = spot_style::print(&f, &mut spot_style::Choices::new(seed));
        let back = parse_ltl(&text);
        prop_assert_eq!(back.as_ref().ok(), Some(&f), "{} parsed as {:?}", text, back);
    }
}
