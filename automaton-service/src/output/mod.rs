//! Writing automata out: HOA v1 (with or without ε), DOT, and the JSON schema that the CLI and
//! the query service share.

pub mod dot;
pub mod hoa;
pub mod json;
