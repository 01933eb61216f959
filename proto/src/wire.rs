//! Wire messages between the services, and their envelope.
//!
//! Every binary message is `MAGIC · protocol version (u16, little endian) · bincode(Message)`.
//! A receiver checks magic and version before decoding, so a message from another protocol
//! version is rejected with a clear error (and the receiver counts it) instead of being decoded
//! into garbage. Batches are validated after decoding ([`TrajectoryBatch::validate`]: lengths
//! with checked arithmetic, indices, finiteness and magnitude of every float); receivers check
//! what depends on their environment ([`TrajectoryBatch::validate_for`]). Decoding never panics,
//! whatever the bytes (`tests/wire_fuzz.rs` mutates valid messages to keep it so).
//!
//! The automaton service also answers JSON, for clients in any language; that schema is
//! [`crate::automaton`], and the query is [`AutomatonRequest`].

use serde::{Deserialize, Serialize};

use crate::automaton::{LdbaJson, SequencesJson};
use crate::{Constraint, CurriculumState, TrajectoryBatch};

/// Bumped whenever a message changes shape (2: batches report the weights their actor refused;
/// 3: curriculum states are typed, not JSON strings).
pub const PROTOCOL_VERSION: u16 = 4;

/// First bytes of every binary message.
pub const MAGIC: [u8; 4] = *b"PLTL";

/// Largest message accepted (the learner may receive big batches, but nothing unbounded).
pub const MAX_MESSAGE_BYTES: usize = 1 << 30;

/// Versioned policy weights: safetensors bytes, plus instructions for the actors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    pub version: u64,
    /// Random per learner process: a restarted learner is recognisable even when it resumes
    /// at an older version.
    pub instance: u64,
    pub safetensors: Vec<u8>,
    /// Restart every actor's episodes (at checkpoint boundaries and on resume).
    pub reseed: Option<Reseed>,
    /// Ask actors to run evaluation episodes with these weights and report the result.
    pub evaluate: bool,
}

/// Restart episodes from a known state, so resumed runs continue exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Reseed {
    /// The update after which the restart happens; seeds derive from it.
    pub epoch: u64,
    /// Per actor: its curriculum state to restore, if known.
    pub curricula: Vec<(u32, CurriculumState)>,
}

/// A query to the automaton service. In JSON: `{"formula": "...", "exclusive": false}`, plus
/// `"state": N` for sequences and optionally `"constraints": [...]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AutomatonRequest {
    pub formula: String,
    #[serde(default)]
    pub exclusive: bool,
    #[serde(default)]
    pub constraints: Vec<Constraint>,
    /// For sequence queries: the state to start from (default: the initial state).
    #[serde(default)]
    pub state: Option<usize>,
}

/// Everything that travels in a binary envelope.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Message {
    Trajectory(Box<TrajectoryBatch>),
    Weights(Weights),
    AutomatonRequest(AutomatonRequest),
    Ldba(Box<LdbaJson>),
    Sequences(SequencesJson),
    /// A request that could not be served, and why.
    Error(String),
}

impl Message {
    pub fn kind(&self) -> &'static str {
        match self {
            Message::Trajectory(_) => "trajectory",
            Message::Weights(_) => "weights",
            Message::AutomatonRequest(_) => "automaton request",
            Message::Ldba(_) => "ldba",
            Message::Sequences(_) => "sequences",
            Message::Error(_) => "error",
        }
    }
}

/// Why bytes are not a message.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    #[error("message of {0} bytes is shorter than its header")]
    TooShort(usize),
    #[error("not a PlatoLTL message (bad magic)")]
    BadMagic,
    #[error("protocol version {got}, this build speaks {expected}")]
    Version { got: u16, expected: u16 },
    #[error("message of {0} bytes exceeds the limit")]
    TooLarge(usize),
    #[error("malformed message: {0}")]
    Decode(String),
    #[error("invalid message: {0}")]
    Invalid(String),
}

impl WireError {
    /// The refusal's reason, as counted per sender: `wrong_version`, `invalid` (decoded but
    /// failing validation) or `malformed`.
    pub fn reason(&self) -> &'static str {
        match self {
            WireError::Version { .. } => "wrong_version",
            WireError::Invalid(_) => "invalid",
            _ => "malformed",
        }
    }
}

fn config() -> bincode::config::Configuration<
    bincode::config::LittleEndian,
    bincode::config::Varint,
    bincode::config::Limit<MAX_MESSAGE_BYTES>,
> {
    bincode::config::standard().with_limit::<MAX_MESSAGE_BYTES>()
}

/// Encodes a message in its envelope.
pub fn encode(msg: &Message) -> Vec<u8> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    // Serialising our own types into a Vec cannot fail.
    if let Ok(body) = bincode::serde::encode_to_vec(msg, config()) {
        out.extend(body);
    }
    out
}

/// Decodes and validates an envelope.
pub fn decode(bytes: &[u8]) -> Result<Message, WireError> {
    if bytes.len() < 6 {
        return Err(WireError::TooShort(bytes.len()));
    }
    if bytes[..4] != MAGIC {
        return Err(WireError::BadMagic);
    }
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version != PROTOCOL_VERSION {
        return Err(WireError::Version {
            got: version,
            expected: PROTOCOL_VERSION,
        });
    }
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(WireError::TooLarge(bytes.len()));
    }
    let (msg, used): (Message, usize) = bincode::serde::decode_from_slice(&bytes[6..], config())
        .map_err(|e| WireError::Decode(e.to_string()))?;
    if used != bytes.len() - 6 {
        return Err(WireError::Decode(format!(
            "{} trailing bytes",
            bytes.len() - 6 - used
        )));
    }
    if let Message::Trajectory(b) = &msg {
        b.validate().map_err(WireError::Invalid)?;
    }
    Ok(msg)
}

/// The envelope header for another protocol version, for tests and fault injection.
pub fn encode_with_version(msg: &Message, version: u16) -> Vec<u8> {
    let mut out = encode(msg);
    out[4..6].copy_from_slice(&version.to_le_bytes());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_rejections() {
        let w = Message::Weights(Weights {
            version: 7,
            instance: 3,
            safetensors: vec![1, 2, 3],
            reseed: Some(Reseed {
                epoch: 2,
                curricula: vec![(
                    0,
                    CurriculumState {
                        stage: 0,
                        window: Default::default(),
                        episodes: 0,
                        stage_episodes: 0,
                        rng: crate::curriculum::RngState {
                            seed: [0; 32],
                            stream: 0,
                            word_pos: 0,
                        },
                        changes: Vec::new(),
                    },
                )],
            }),
            evaluate: false,
        });
        let bytes = encode(&w);
        assert_eq!(decode(&bytes), Ok(w.clone()));
        assert_eq!(
            decode(&encode_with_version(&w, 99)),
            Err(WireError::Version {
                got: 99,
                expected: PROTOCOL_VERSION
            })
        );
        assert_eq!(decode(b"PL"), Err(WireError::TooShort(2)));
        assert_eq!(decode(b"XXXX\x01\x00abc"), Err(WireError::BadMagic));
        let mut truncated = bytes.clone();
        truncated.truncate(bytes.len() - 1);
        assert!(matches!(decode(&truncated), Err(WireError::Decode(_))));
        let mut trailing = bytes;
        trailing.push(0);
        assert!(matches!(decode(&trailing), Err(WireError::Decode(_))));
        // A batch whose arrays disagree with its header is refused.
        let bad = Message::Trajectory(Box::new(TrajectoryBatch {
            num_envs: 2,
            num_steps: 1,
            ..TrajectoryBatch::default()
        }));
        assert!(matches!(decode(&encode(&bad)), Err(WireError::Invalid(_))));
    }
}
