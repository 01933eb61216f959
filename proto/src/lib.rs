//! The shared vocabulary of PlatoLTL.
//!
//! Everything that crosses a crate or process boundary lives here. Modules:
//! - [`proposition`]: [`Proposition`], an atom, possibly a predicate instance such as
//!   `pos(0.3,-0.1,0.8)`;
//! - [`ltl`]: LTL formulae in Spot's syntax, with a parser that never panics (its tokens in
//!   the private `lexer`);
//! - [`boolean`]: the Boolean formulae that make up reach-avoid sequences;
//! - [`constraint`]: alphabet constraints (propositions that exclude each other);
//! - [`spaces`]: observation and action spaces, predicate specifications;
//! - [`specs`]: the paper's specification templates (`data/formulas.toml`);
//! - [`automaton`]: the LDBA and sequence replies of the automaton service, as JSON;
//! - [`trajectory`]: trajectory batches and their validation;
//! - [`curriculum`]: a curriculum's progress, reported by actors and kept in checkpoints;
//! - [`wire`]: the versioned binary envelope of every message;
//! - [`rejections`]: refused messages counted per sender;
//! - [`profile`]: per-phase timers of the training loop.
//!
//! # In one training step
//! An actor ships a [`TrajectoryBatch`] (with its [`CurriculumState`]) in a [`wire`] envelope;
//! the learner validates it ([`TrajectoryBatch::validate_for`]) and answers with
//! [`wire::Weights`]. The whole path, file by file, is in the `learner` crate's documentation.

pub mod automaton;
pub mod boolean;
pub mod constraint;
pub mod curriculum;
mod lexer;
pub mod ltl;
pub mod profile;
pub mod proposition;
pub mod rejections;
pub mod spaces;
pub mod specs;
pub mod trajectory;
pub mod wire;

pub use boolean::{BoolFormula, ReachAvoid, Sequence};
pub use constraint::Constraint;
pub use curriculum::CurriculumState;
pub use ltl::{Ltl, ParseError, parse_ltl};
pub use proposition::Proposition;
pub use rejections::RejectCounts;
pub use spaces::{ActionSpace, ObsSpace, PredicateSpec};
pub use trajectory::{BatchLimits, Context, EpisodeStats, EvalSummary, TrajectoryBatch};
