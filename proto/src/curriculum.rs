//! A curriculum's progress as it crosses processes: actors report it with every batch, the
//! learner keeps it in checkpoints and hands it back on resume, so a resumed run samples the
//! same tasks as an uninterrupted one.
//!
//! The state is data only; the stages it indexes and the window it is bounded by belong to the
//! actor's curriculum configuration, so [`CurriculumState::check`] takes those two numbers.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

/// Most episodes a window may hold on the wire (the paper's window is 128).
pub const MAX_WINDOW: usize = 1 << 16;
/// Most stage changes a state may carry on the wire.
pub const MAX_CHANGES: usize = 1 << 16;

/// One finished episode in the curriculum's window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    pub ret: f32,
    pub success: bool,
}

/// A stage change.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageChange {
    pub from: usize,
    pub to: usize,
    /// Episodes recorded in total when it happened.
    pub episode: u64,
    /// The window's metric that triggered it.
    pub metric: f64,
}

/// A ChaCha8 generator's position: its seed, stream and word position. The field names are
/// `rand_chacha`'s serde form, so checkpoints written before this type existed still load.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RngState {
    pub seed: [u8; 32],
    pub stream: u64,
    pub word_pos: u128,
}

/// Everything a checkpoint needs to resume a curriculum exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurriculumState {
    /// Current stage, 0-based.
    pub stage: usize,
    pub window: VecDeque<Outcome>,
    /// Episodes recorded (of any stage).
    pub episodes: u64,
    /// Episodes recorded in the current stage.
    pub stage_episodes: u64,
    /// The task sampler's random number generator.
    pub rng: RngState,
    pub changes: Vec<StageChange>,
}

impl CurriculumState {
    /// Whether this state can belong to a curriculum of `stages` stages and a window of
    /// `window` episodes. A state from the wire is not trusted: the learner stores it in
    /// checkpoints and hands it back to actors.
    pub fn check(&self, stages: usize, window: usize) -> Result<(), String> {
        if self.stage >= stages {
            return Err(format!(
                "curriculum stage {} of {stages} stages",
                self.stage
            ));
        }
        if self.window.len() > window {
            return Err(format!(
                "curriculum window of {} episodes (at most {window})",
                self.window.len()
            ));
        }
        self.check_bounds()?;
        if let Some(c) = self
            .changes
            .iter()
            .find(|c| c.from >= stages || c.to >= stages)
        {
            return Err(format!(
                "curriculum change {} → {} is not between its {stages} stages",
                c.from, c.to
            ));
        }
        Ok(())
    }

    /// The checks that need no configuration: sizes within the wire's bounds, finite numbers,
    /// consistent counters.
    pub fn check_bounds(&self) -> Result<(), String> {
        if self.window.len() > MAX_WINDOW {
            return Err(format!(
                "curriculum window of {} episodes (at most {MAX_WINDOW})",
                self.window.len()
            ));
        }
        if self.changes.len() > MAX_CHANGES {
            return Err(format!(
                "{} curriculum changes (at most {MAX_CHANGES})",
                self.changes.len()
            ));
        }
        if self.window.iter().any(|o| !o.ret.is_finite()) {
            return Err("non-finite return in the curriculum window".into());
        }
        if self.stage_episodes > self.episodes {
            return Err(format!(
                "{} episodes in the stage but {} in all",
                self.stage_episodes, self.episodes
            ));
        }
        if let Some(c) = self.changes.iter().find(|c| !c.metric.is_finite()) {
            return Err(format!(
                "curriculum change {} → {} has metric {}",
                c.from, c.to, c.metric
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state() -> CurriculumState {
        CurriculumState {
            stage: 1,
            window: VecDeque::from(vec![Outcome {
                ret: 1.0,
                success: true,
            }]),
            episodes: 5,
            stage_episodes: 2,
            rng: RngState {
                seed: [7; 32],
                stream: 3,
                word_pos: 1 << 70,
            },
            changes: vec![StageChange {
                from: 0,
                to: 1,
                episode: 3,
                metric: 0.9,
            }],
        }
    }

    #[test]
    fn checks_name_what_is_wrong() {
        assert_eq!(state().check(2, 128), Ok(()));
        assert!(state().check(1, 128).unwrap_err().contains("stage 1 of 1"));
        assert!(state().check(2, 0).unwrap_err().contains("window of 1"));
        let mut s = state();
        s.window[0].ret = f32::NAN;
        assert!(s.check_bounds().unwrap_err().contains("non-finite"));
        let mut s = state();
        s.stage_episodes = 9;
        assert!(s.check_bounds().unwrap_err().contains("9 episodes"));
        let mut s = state();
        s.changes[0].to = 4;
        assert!(s.check(2, 128).unwrap_err().contains("0 → 4"));
    }

    #[test]
    fn json_and_bincode_round_trip() {
        let s = state();
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<CurriculumState>(&json).unwrap(), s);
        let cfg = bincode::config::standard();
        let bytes = bincode::serde::encode_to_vec(&s, cfg).unwrap();
        let (back, _): (CurriculumState, usize) =
            bincode::serde::decode_from_slice(&bytes, cfg).unwrap();
        assert_eq!(back, s);
    }
}
