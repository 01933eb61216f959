//! LTL → limit-deterministic Büchi automata (LDBA) → reach-avoid sequences.
//!
//! The crate is both the library that actors and the learner link and the `automaton-service`
//! binary (a CLI and a zenoh query service). Modules, in pipeline order:
//! - [`formula`]: NNF formulae, hash-consed;
//! - [`simplify`]: language-preserving rewrites before translation (eventualities, syntactic
//!   implication, `F`/`G` merging);
//! - [`bdd`]: the BDDs that make states canonical up to propositional equivalence;
//! - [`ldba`]: the SEJK16/EKS20 construction, a file per part: `initial` (after-function,
//!   unfolding), `jumps` (G-set guesses), `accepting` (breakpoints), `portfolio`;
//! - [`constraints`]: alphabet constraints stated by environments;
//! - [`automaton`]: the finished automaton (its passes: live states, bisimulation, SCCs),
//!   stepping;
//! - [`reduce`]: language-equivalence merges, ε-jump pruning and postponement after the
//!   bisimulation;
//! - [`graph`]: strongly connected components, iteratively;
//! - [`sequences`]: reach-avoid sequences from any state (the paper's Algorithm 1);
//! - [`minimize`]: small Boolean formulae for edge labels;
//! - [`output`]: HOA, DOT and JSON;
//! - [`semantics`]: exact LTL semantics on lasso words, the reference the tests check against;
//! - [`budget`]: per-request time and memory budgets, checked inside the construction;
//! - [`alloc`]: a counting global allocator, for the service's heap bound.
//!
//! Over zenoh: [`service`] answers LDBA and sequence queries, [`client`] asks them.
//!
//! # In one training step
//! Not on the update's path: actors ask it (through [`client`]) for the reach-avoid
//! sequences of an LTL task's current LDBA state, once per state change, and cache them.

pub mod alloc;
pub mod automaton;
pub mod bdd;
pub mod budget;
pub mod client;
pub mod constraints;
pub mod formula;
pub mod graph;
pub mod ldba;
pub mod minimize;
pub mod output;
pub mod reduce;
pub mod semantics;
pub mod sequences;
pub mod service;
pub mod simplify;

pub use automaton::{
    Component, Edge, Error, Ldba, Member, Options, OutsideAlphabet, State, Step, translate,
    translate_ltl,
};
pub use budget::{Budget, Exceeded, Meter};
pub use constraints::Constraint;
pub use ldba::Limits;
pub use sequences::{PathSequence, SequenceOptions, sequences};
