//! The paper's LTL specification templates (Tables 6, 7a and 7b), as data.
//!
//! Placeholders such as `at0`, `pos3`, `xy5`, `loc1` and `rad0` stand for the i-th predicate
//! instance of that predicate and are bound to concrete parameters per episode.

use serde::Deserialize;

/// `data/formulas.toml`, compiled in.
pub const FORMULAS_TOML: &str = include_str!("../../data/formulas.toml");

/// Which table a template comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpecKind {
    /// Table 6: reach-avoid templates, for learning curves.
    ReachAvoid,
    /// Table 7a: complex finite-horizon specifications.
    Finite,
    /// Table 7b: complex infinite-horizon specifications.
    Infinite,
}

/// One specification template.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
pub struct Spec {
    pub name: String,
    /// `rgb_zone`, `xyz`, `xyxy` or `fallout`.
    pub env: String,
    pub kind: SpecKind,
    pub formula: String,
}

#[derive(Deserialize)]
struct File {
    spec: Vec<Spec>,
}

/// All templates, in table order.
pub fn paper_specs() -> Vec<Spec> {
    // The file is compiled in and checked by the tests below, so this cannot fail at run time.
    toml::from_str::<File>(FORMULAS_TOML)
        .map(|f| f.spec)
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_69_templates_parse() {
        let specs = paper_specs();
        assert_eq!(specs.len(), 69);
        assert_eq!(
            specs
                .iter()
                .filter(|s| s.kind == SpecKind::ReachAvoid)
                .count(),
            18
        );
        assert_eq!(
            specs.iter().filter(|s| s.kind == SpecKind::Finite).count(),
            27
        );
        assert_eq!(
            specs
                .iter()
                .filter(|s| s.kind == SpecKind::Infinite)
                .count(),
            24
        );
        for s in &specs {
            crate::parse_ltl(&s.formula).unwrap_or_else(|e| panic!("{}: {e}", s.name));
        }
    }
}
