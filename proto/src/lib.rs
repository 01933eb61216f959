//! The shared vocabulary of PlatoLTL.
//!
//! Everything that crosses a crate or process boundary lives here:
//! - [`Proposition`]: an atom, possibly a predicate instance such as `pos(0.3,-0.1,0.8)`;
//! - [`ltl`]: LTL formulae in Spot's syntax, with a parser that never panics;
//! - [`boolean`]: the Boolean formulae that make up reach-avoid sequences;
//! - [`trajectory`]: trajectory batches and their validation, [`wire`]: the envelope;
//! - [`curriculum`]: a curriculum's progress, reported by actors and kept in checkpoints;
//! - [`rejections`]: refused messages counted per sender.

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
pub use trajectory::{BatchLimits, Context, EpisodeStats, TrajectoryBatch};
