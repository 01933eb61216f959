//! `RUN/learner-stats.json`: what the learner accepted, refused (per sender and reason) and
//! skipped. Written atomically (temporary file, then rename) after every update and while
//! refusals come in, so a crash loses at most the last second; `--resume` continues the counts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use proto::RejectCounts;
use serde::{Deserialize, Serialize};

/// Most actors whose own refusal counts are kept (every one is a live, validated sender).
const MAX_ACTORS: usize = 1024;

/// The counters of a run. Refusals are cumulative over the run's processes; `updates`, `steps`
/// and `version` follow training (a resumed run restarts them from its checkpoint).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LearnerStats {
    pub updates: u64,
    pub steps: u64,
    pub version: u64,
    /// The last process stopped on a signal, not at the end of its budget.
    pub interrupted: bool,
    /// Batches taken into an update.
    pub accepted: u64,
    /// Batches of another weights version, dropped (the protocol makes them; not refusals).
    pub stale: u64,
    /// Refused for their protocol version.
    pub wrong_version: u64,
    /// Refused for anything else: undecodable, invalid, from an unknown actor, ...
    pub malformed: u64,
    /// All refusals: `wrong_version + malformed`.
    pub rejected: u64,
    /// Minibatch steps skipped because their loss or gradients were not finite.
    pub skipped_minibatches: u64,
    /// Refusals per sender (the actor id in the trajectory key) and reason.
    pub rejections: RejectCounts,
    /// Per actor: the weights messages it refused, as it last reported them.
    pub actors: BTreeMap<u32, RejectCounts>,
    /// Per sender (the actor id in the trajectory key, as sent): its batches accepted, stale
    /// and refused, so a user sees who contributed what.
    pub senders: BTreeMap<String, SenderCounts>,
}

/// One sender's trajectory batches.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct SenderCounts {
    pub accepted: u64,
    pub stale: u64,
    pub wrong_version: u64,
    pub malformed: u64,
    /// `wrong_version + malformed`.
    pub rejected: u64,
}

impl LearnerStats {
    pub fn path(run: &Path) -> PathBuf {
        run.join("learner-stats.json")
    }

    /// The run's stats so far; empty when there are none (or they cannot be read, which is
    /// logged: counters are not worth failing a resume over).
    pub fn load(run: &Path) -> LearnerStats {
        let path = Self::path(run);
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text).unwrap_or_else(|e| {
                tracing::warn!("{}: {e}; counting from zero", path.display());
                LearnerStats::default()
            }),
            Err(_) => LearnerStats::default(),
        }
    }

    /// Writes the stats atomically.
    pub fn save(&self, run: &Path) -> Result<(), String> {
        let path = Self::path(run);
        let tmp = run.join("learner-stats.json.tmp");
        let json = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        std::fs::write(&tmp, json)
            .and_then(|()| std::fs::rename(&tmp, &path))
            .map_err(|e| format!("writing {}: {e}", path.display()))
    }

    /// Counts a refused message from `sender` and logs it.
    pub fn refuse(&mut self, sender: &str, reason: &str, detail: &dyn std::fmt::Display) {
        transport::log_refusal("trajectory batch", sender, reason, detail);
        let wrong_version = reason == "wrong_version";
        if wrong_version {
            self.wrong_version += 1;
        } else {
            self.malformed += 1;
        }
        self.rejected += 1;
        let counts = self.sender(sender);
        if wrong_version {
            counts.wrong_version += 1;
        } else {
            counts.malformed += 1;
        }
        counts.rejected += 1;
        self.rejections.add(sender, reason);
    }

    /// Counts a batch of `actor` taken into an update.
    pub fn accept(&mut self, actor: u32) {
        self.accepted += 1;
        self.sender(&actor.to_string()).accepted += 1;
    }

    /// Counts a batch of `actor` dropped for its weights version.
    pub fn drop_stale(&mut self, actor: u32) {
        self.stale += 1;
        self.sender(&actor.to_string()).stale += 1;
    }

    /// The counters of `sender`; past [`MAX_ACTORS`] senders, new ones share one entry.
    fn sender(&mut self, sender: &str) -> &mut SenderCounts {
        let mut key = proto::rejections::label(sender);
        if !self.senders.contains_key(&key) && self.senders.len() >= MAX_ACTORS {
            key = proto::rejections::OTHER.to_string();
        }
        self.senders.entry(key).or_default()
    }

    /// Files an actor's report of the weights it refused.
    pub fn actor_report(&mut self, actor: u32, refused: &RejectCounts) {
        if refused.is_empty()
            || (self.actors.len() >= MAX_ACTORS && !self.actors.contains_key(&actor))
        {
            return;
        }
        self.actors.insert(actor, refused.clone());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saved_stats_load_back_and_keep_counting() {
        let dir = std::env::temp_dir().join(format!("plato-stats-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(LearnerStats::load(&dir), LearnerStats::default());
        let mut s = LearnerStats::default();
        s.refuse("7", "unknown_actor", &"no such actor");
        s.refuse("0", "wrong_version", &"protocol version 9");
        let mut weights = RejectCounts::default();
        weights.add("learner 00000000000000ab", "invalid");
        s.actor_report(0, &weights);
        s.save(&dir).unwrap();
        let mut back = LearnerStats::load(&dir);
        assert_eq!(back, s);
        assert_eq!(
            (back.rejected, back.malformed, back.wrong_version),
            (2, 1, 1)
        );
        back.refuse("7", "unknown_actor", &"again");
        assert_eq!(back.rejections.get("7", "unknown_actor"), 2);
        back.accept(0);
        back.accept(0);
        back.drop_stale(0);
        back.accept(3);
        assert_eq!((back.accepted, back.stale), (3, 1));
        let zero = &back.senders["0"];
        assert_eq!(
            (zero.accepted, zero.stale, zero.wrong_version, zero.rejected),
            (2, 1, 1, 1)
        );
        assert_eq!(
            (back.senders["7"].malformed, back.senders["7"].rejected),
            (2, 2)
        );
        assert_eq!(back.senders["3"].accepted, 1);
        // Every sender's counts add up to the run's.
        let sum = |f: fn(&SenderCounts) -> u64| back.senders.values().map(f).sum::<u64>();
        assert_eq!(sum(|c| c.accepted), back.accepted);
        assert_eq!(sum(|c| c.stale), back.stale);
        assert_eq!(sum(|c| c.rejected), back.rejected);
        // A corrupt file is no reason to fail.
        std::fs::write(LearnerStats::path(&dir), "{not json").unwrap();
        assert_eq!(LearnerStats::load(&dir), LearnerStats::default());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
