//! Alphabet constraints: facts about which assignments an environment can produce, stated by
//! environments and used by the automaton translation (see `automaton-service`'s
//! `constraints` module for what they do).

use serde::{Deserialize, Serialize};

use crate::{BoolFormula, Proposition};

/// One fact about the assignments an environment can produce.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Constraint {
    /// At most one of these propositions holds at a time. An empty list means all the
    /// formula's propositions.
    Exclusive(Vec<Proposition>),
    /// At most `k` of these propositions hold at a time (empty: all the formula's).
    AtMost(usize, Vec<Proposition>),
    /// Whenever the first proposition holds, so does the second.
    Implies(Proposition, Proposition),
    /// Every possible assignment satisfies this formula.
    Formula(BoolFormula),
}
