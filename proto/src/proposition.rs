//! Atomic propositions. A proposition is a predicate name with zero or more numeric parameters:
//! `a`, `at0`, `pos(0.3,-0.1,0.8)`, `loc(4,17)`, `rad(0.45)`.

use std::cmp::Ordering;
use std::fmt;
use std::hash::{Hash, Hasher};

use serde::{Deserialize, Serialize};

/// An atomic proposition: the instance `name(params…)` of predicate `name`.
///
/// Plain atoms have no parameters. Equality, hashing and ordering compare parameters bit for
/// bit after mapping `-0.0` to `0.0`, so a proposition can key a map.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Proposition {
    pub name: String,
    pub params: Vec<f64>,
}

impl Proposition {
    /// A plain atom with no parameters.
    pub fn atom(name: impl Into<String>) -> Self {
        Proposition {
            name: name.into(),
            params: Vec::new(),
        }
    }

    /// A predicate instance `name(params…)`.
    pub fn instance(name: impl Into<String>, params: impl Into<Vec<f64>>) -> Self {
        Proposition {
            name: name.into(),
            params: params.into(),
        }
    }

    /// The predicate this proposition instantiates.
    pub fn predicate(&self) -> &str {
        &self.name
    }

    fn key(&self) -> impl Iterator<Item = u64> + '_ {
        self.params.iter().map(|p| canonical_bits(*p))
    }
}

fn canonical_bits(x: f64) -> u64 {
    if x == 0.0 { 0 } else { x.to_bits() }
}

impl PartialEq for Proposition {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
            && self.params.len() == other.params.len()
            && self.key().eq(other.key())
    }
}

impl Eq for Proposition {}

impl Hash for Proposition {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.name.hash(state);
        self.params.len().hash(state);
        for b in self.key() {
            b.hash(state);
        }
    }
}

impl PartialOrd for Proposition {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Proposition {
    fn cmp(&self, other: &Self) -> Ordering {
        self.name.cmp(&other.name).then_with(|| {
            let a = self.params.iter().map(|p| if *p == 0.0 { 0.0 } else { *p });
            let b = other
                .params
                .iter()
                .map(|p| if *p == 0.0 { 0.0 } else { *p });
            a.zip(b)
                .map(|(x, y)| x.total_cmp(&y))
                .find(|o| o.is_ne())
                .unwrap_or_else(|| self.params.len().cmp(&other.params.len()))
        })
    }
}

/// Whether `name` can be written bare, without quotes: whether Spot's lexer reads it, where an
/// operand is expected, as exactly this atom (see `lexer`). `Fa` is `F a`, `U` the operator,
/// `TRUE` a constant; they must be quoted.
pub fn is_bare_identifier(name: &str) -> bool {
    let b = name.as_bytes();
    let word = |c: &u8| c.is_ascii_alphanumeric() || *c == b'_' || *c == b'.';
    let Some(&first) = b.first() else {
        return false;
    };
    if first.is_ascii_digit() || !b.iter().all(word) {
        return false;
    }
    // `F`, `G`, `X` begin an atom only when a digit follows.
    if matches!(first, b'F' | b'G' | b'X') && !b.get(1).is_some_and(u8::is_ascii_digit) {
        return false;
    }
    let keyword = name.eq_ignore_ascii_case("true")
        || name.eq_ignore_ascii_case("false")
        || matches!(
            name,
            "xor" | "first_match" | "EPSILON" | "U" | "R" | "V" | "W" | "M"
        );
    !keyword
}

/// Writes `name` bare when possible, else quoted with `\"` and `\\` escaped.
pub fn write_name(f: &mut fmt::Formatter<'_>, name: &str) -> fmt::Result {
    if is_bare_identifier(name) {
        f.write_str(name)
    } else {
        f.write_str("\"")?;
        for c in name.chars() {
            match c {
                '"' => f.write_str("\\\"")?,
                '\\' => f.write_str("\\\\")?,
                c => write!(f, "{c}")?,
            }
        }
        f.write_str("\"")
    }
}

impl Proposition {
    /// The proposition with its name unquoted, `x y(1,2)`, for formats that quote the whole
    /// text themselves (HOA's `AP:` line).
    pub fn unquoted(&self) -> String {
        let mut s = self.name.clone();
        write_params(&mut s, &self.params);
        s
    }
}

fn write_params(out: &mut impl fmt::Write, params: &[f64]) {
    if params.is_empty() {
        return;
    }
    let _ = out.write_str("(");
    for (i, p) in params.iter().enumerate() {
        if i > 0 {
            let _ = out.write_str(",");
        }
        // `Display` for f64 prints the shortest text that parses back to the same value.
        let p = if *p == 0.0 { 0.0 } else { *p };
        let _ = write!(out, "{p}");
    }
    let _ = out.write_str(")");
}

impl fmt::Display for Proposition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_name(f, &self.name)?;
        let mut params = String::new();
        write_params(&mut params, &self.params);
        f.write_str(&params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_and_identity() {
        let p = Proposition::instance("pos", vec![0.3, -0.1, 0.8]);
        assert_eq!(p.to_string(), "pos(0.3,-0.1,0.8)");
        assert_eq!(
            Proposition::instance("loc", vec![4.0, 17.0]).to_string(),
            "loc(4,17)"
        );
        assert_eq!(
            Proposition::instance("r", vec![-0.0]),
            Proposition::instance("r", vec![0.0])
        );
        assert_eq!(Proposition::atom("F").to_string(), "\"F\"");
        for quoted in [
            "Fa",
            "GF",
            "X",
            "U",
            "V",
            "TRUE",
            "False",
            "xor",
            "first_match",
            "",
            "1a",
        ] {
            assert!(!is_bare_identifier(quoted), "{quoted}");
        }
        for bare in [
            "a", "F0", "G1x", "X2", "Ua", "Vb", "trueish", "x.y", "_z", ".5", "pos",
        ] {
            assert!(is_bare_identifier(bare), "{bare}");
        }
        assert_eq!(Proposition::atom("a b\"").to_string(), "\"a b\\\"\"");
        assert!(Proposition::atom("a") < Proposition::atom("b"));
        assert_eq!(Proposition::atom("x y").unquoted(), "x y");
        assert_eq!(
            Proposition::instance("x y", vec![1.0, -0.0]).unquoted(),
            "x y(1,0)"
        );
        assert!(Proposition::instance("a", vec![1.0]) < Proposition::instance("a", vec![2.0]));
    }
}
