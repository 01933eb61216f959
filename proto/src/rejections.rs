//! Refused messages counted per sender and reason, for stats files and logs.
//!
//! A sender is what the message says about its origin (the actor id in a trajectory key, the
//! learner instance a weights message claims): zenoh does not tell who published. The ledger is
//! bounded, since senders are attacker-chosen: labels are cut to [`MAX_LABEL`] characters and
//! senders beyond [`MAX_SENDERS`] are pooled under [`OTHER`].

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Most distinct senders kept; later ones are counted under [`OTHER`].
pub const MAX_SENDERS: usize = 256;
/// Most distinct reasons kept per sender; later ones are counted under [`OTHER`].
pub const MAX_REASONS: usize = 32;
/// Longest sender or reason label kept, in characters.
pub const MAX_LABEL: usize = 64;
/// The pooled sender (or reason) once the ledger is full.
pub const OTHER: &str = "(other)";

/// Counts of refused messages: sender → reason → count.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct RejectCounts(pub BTreeMap<String, BTreeMap<String, u64>>);

/// `s` cut to [`MAX_LABEL`] characters, control characters replaced, so a label can be logged
/// and stored whatever a sender put in it.
pub fn label(s: &str) -> String {
    s.chars()
        .take(MAX_LABEL)
        .map(|c| if c.is_control() { '?' } else { c })
        .collect()
}

impl RejectCounts {
    /// Counts one refusal.
    pub fn add(&mut self, sender: &str, reason: &str) {
        self.add_n(sender, reason, 1);
    }

    /// Counts `n` refusals.
    pub fn add_n(&mut self, sender: &str, reason: &str, n: u64) {
        let sender = label(sender);
        let sender = if self.0.contains_key(&sender) || self.0.len() < MAX_SENDERS {
            sender
        } else {
            OTHER.to_string()
        };
        let reasons = self.0.entry(sender).or_default();
        let reason = label(reason);
        let reason = if reasons.contains_key(&reason) || reasons.len() < MAX_REASONS {
            reason
        } else {
            OTHER.to_string()
        };
        let c = reasons.entry(reason).or_insert(0);
        *c = c.saturating_add(n);
    }

    /// Refusals from `sender` for `reason`.
    pub fn get(&self, sender: &str, reason: &str) -> u64 {
        self.0
            .get(sender)
            .and_then(|r| r.get(reason))
            .copied()
            .unwrap_or(0)
    }

    /// All refusals.
    pub fn total(&self) -> u64 {
        self.0
            .values()
            .flat_map(BTreeMap::values)
            .fold(0u64, |a, &b| a.saturating_add(b))
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Whether the ledger keeps its bounds (a received one is not trusted).
    pub fn check_bounds(&self) -> Result<(), String> {
        if self.0.len() > MAX_SENDERS + 1 {
            return Err(format!(
                "{} senders, at most {} expected",
                self.0.len(),
                MAX_SENDERS + 1
            ));
        }
        for (s, reasons) in &self.0 {
            if s.chars().count() > MAX_LABEL || reasons.len() > MAX_REASONS + 1 {
                return Err(format!(
                    "sender label of {} characters with {} reasons",
                    s.chars().count(),
                    reasons.len()
                ));
            }
            if let Some(r) = reasons.keys().find(|r| r.chars().count() > MAX_LABEL) {
                return Err(format!("reason label of {} characters", r.chars().count()));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_whatever_the_senders() {
        let mut c = RejectCounts::default();
        for i in 0..(MAX_SENDERS + 10) {
            c.add(&format!("{i}"), "invalid");
        }
        assert_eq!(c.0.len(), MAX_SENDERS + 1);
        assert_eq!(c.get(OTHER, "invalid"), 10);
        assert_eq!(c.total(), (MAX_SENDERS + 10) as u64);
        c.add(&"x".repeat(10_000), "bad\nline");
        assert!(c.0.keys().all(|k| k.chars().count() <= MAX_LABEL));
        assert!(c.check_bounds().is_ok());
        c.add_n("0", "invalid", u64::MAX);
        assert_eq!(c.get("0", "invalid"), u64::MAX);
        let mut long = RejectCounts::default();
        long.0.insert("y".repeat(100), BTreeMap::new());
        assert!(long.check_bounds().is_err());
    }
}
