//! Parser robustness: arbitrary strings and token soups never panic; whatever parses prints
//! back to a string that parses to the same formula.

#[path = "support/trees.rs"]
mod trees;

use proptest::prelude::*;
use proto::{BoolFormula, parse_ltl};

const TOKENS: &[&str] = &[
    "a",
    "b",
    "pos(0.1,-2,3e-1)",
    "loc(4,17)",
    "\"q r\"",
    "true",
    "false",
    "0",
    "1",
    "!",
    "~",
    "&",
    "&&",
    "|",
    "||",
    "^",
    "xor",
    "->",
    "<->",
    "=>",
    "<=>",
    "X",
    "F",
    "G",
    "U",
    "R",
    "W",
    "M",
    "GF",
    "[]",
    "<>",
    "(",
    ")",
    "(",
    ")",
    ",",
    " ",
    "EPSILON",
    "-",
    "1.5",
    "\"",
    "\\",
];

fn soup() -> impl Strategy<Value = String> {
    proptest::collection::vec(proptest::sample::select(TOKENS), 0..40).prop_map(|t| t.join(" "))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_strings_never_panic(s in "\\PC{0,120}") {
        let _ = parse_ltl(&s);
        let _ = BoolFormula::parse(&s);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
        let s = String::from_utf8_lossy(&bytes);
        let _ = parse_ltl(&s);
        let _ = BoolFormula::parse(&s);
    }

    #[test]
    fn token_soups_parse_or_fail_cleanly_and_round_trip(s in soup()) {
        match parse_ltl(&s) {
            Ok(f) => {
                let printed = f.to_string();
                let back = parse_ltl(&printed);
                prop_assert_eq!(back.as_ref().ok(), Some(&f), "{} printed as {}", s, printed);
            }
            Err(e) => {
                // The caret points inside (or just past) the input.
                prop_assert!(e.offset <= s.len());
                prop_assert!(!e.to_string().is_empty());
            }
        }
        if let Ok(f) = BoolFormula::parse(&s) {
            let printed = f.to_string();
            prop_assert_eq!(BoolFormula::parse(&printed).ok(), Some(f));
        }
    }
}

fn formula() -> impl Strategy<Value = proto::Ltl> {
    use proto::{Ltl, Proposition};
    let leaf = prop_oneof![
        proptest::sample::select(vec!["a", "b", "at0", "F", "x y"]).prop_map(Ltl::atom),
        (-5i32..5, 0i32..30).prop_map(|(x, y)| Ltl::Atom(Proposition::instance(
            "pos",
            vec![f64::from(x) / 4.0, f64::from(y) * 0.1]
        ))),
        Just(Ltl::True),
        Just(Ltl::False),
    ];
    trees::trees(leaf.boxed(), 5, 48)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn printed_formulas_parse_back_to_themselves(f in formula()) {
        let printed = f.to_string();
        let back = parse_ltl(&printed);
        prop_assert_eq!(back.as_ref().ok(), Some(&f), "printed as {}: {:?}", printed, back);
    }
}
