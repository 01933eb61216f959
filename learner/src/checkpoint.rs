//! Checkpoints: everything a run needs to continue exactly where it stopped.
//!
//! `RUN/checkpoint/` holds the weights (`weights.safetensors`, with their version), the Adam
//! state (`optimizer.bpk`) and `state.json`: counters, the minibatch RNG and every actor's
//! curriculum state. Actors' environments are reseeded from (seed, update) at each checkpoint
//! boundary, in resumed and uninterrupted runs alike, so a resumed run reproduces the rest of
//! the original one. A checkpoint is written to a temporary directory and renamed into place,
//! so a crash mid-write leaves the previous one intact.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use proto::CurriculumState;
use rand_chacha::ChaCha8Rng;
use serde::de::{MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};

use crate::config::TrainConfig;

/// The run's counters and RNG states.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainState {
    pub env: String,
    pub method: String,
    pub seed: u64,
    /// Updates done.
    pub update: u64,
    /// Environment steps done.
    pub step: u64,
    /// Weights version.
    pub version: u64,
    pub elapsed_seconds: f64,
    pub ppo_rng: ChaCha8Rng,
    /// Each actor's curriculum state, by actor id (actors that never reported have none).
    #[serde(deserialize_with = "curricula_by_actor")]
    pub curricula: BTreeMap<u32, CurriculumState>,
    pub config: TrainConfig,
    /// Proposition set the run trains on (`train` or `continuous`).
    pub props: String,
    /// The RGB ablation grid side, if the run trains on one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rgb_grid: Option<usize>,
}

/// Reads the curricula of a checkpoint: a map by actor id, or, as checkpoints before typed
/// curriculum states wrote them, a list whose index is the actor id.
fn curricula_by_actor<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<BTreeMap<u32, CurriculumState>, D::Error> {
    struct ByActor;
    impl<'de> Visitor<'de> for ByActor {
        type Value = BTreeMap<u32, CurriculumState>;

        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("curriculum states by actor id, or a list of them")
        }

        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            while let Some((actor, state)) = map.next_entry::<u32, CurriculumState>()? {
                out.insert(actor, state);
            }
            Ok(out)
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            for actor in 0u32.. {
                match seq.next_element::<CurriculumState>()? {
                    Some(state) => out.insert(actor, state),
                    None => break,
                };
            }
            Ok(out)
        }
    }
    d.deserialize_any(ByActor)
}

pub struct Checkpoint {
    pub state: TrainState,
    pub weights: Vec<u8>,
    pub optimizer: Vec<u8>,
}

pub fn dir(run: &Path) -> PathBuf {
    run.join("checkpoint")
}

/// The checkpoint's weights file.
pub fn weights_path(run: &Path) -> PathBuf {
    dir(run).join(WEIGHTS)
}

/// The weights a run leaves once it has spent its whole budget.
pub fn final_path(run: &Path) -> PathBuf {
    run.join("final.safetensors")
}

const WEIGHTS: &str = "weights.safetensors";

/// Writes a checkpoint atomically.
pub fn save(run: &Path, c: &Checkpoint) -> Result<(), String> {
    let tmp = run.join("checkpoint.tmp");
    let err = |e: std::io::Error| format!("writing checkpoint in {}: {e}", run.display());
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(err)?;
    }
    std::fs::create_dir_all(&tmp).map_err(err)?;
    std::fs::write(tmp.join(WEIGHTS), &c.weights).map_err(err)?;
    std::fs::write(tmp.join("optimizer.bpk"), &c.optimizer).map_err(err)?;
    let json = serde_json::to_string_pretty(&c.state).map_err(|e| e.to_string())?;
    std::fs::write(tmp.join("state.json"), json).map_err(err)?;
    let target = dir(run);
    let old = run.join("checkpoint.old");
    if target.exists() {
        if old.exists() {
            std::fs::remove_dir_all(&old).map_err(err)?;
        }
        std::fs::rename(&target, &old).map_err(err)?;
    }
    std::fs::rename(&tmp, &target).map_err(err)?;
    if old.exists() {
        std::fs::remove_dir_all(&old).map_err(err)?;
    }
    Ok(())
}

/// Reads the run's checkpoint.
pub fn load(run: &Path) -> Result<Checkpoint, String> {
    let d = dir(run);
    let read = |name: &str| {
        std::fs::read(d.join(name)).map_err(|e| format!("reading {}: {e}", d.join(name).display()))
    };
    let state_text = String::from_utf8(read("state.json")?).map_err(|e| e.to_string())?;
    let state: TrainState = serde_json::from_str(&state_text)
        .map_err(|e| format!("{}: {e}", d.join("state.json").display()))?;
    Ok(Checkpoint {
        state,
        weights: read(WEIGHTS)?,
        optimizer: read("optimizer.bpk")?,
    })
}

/// The weights of a run: its checkpoint's, or `final.safetensors`.
pub fn weights(run: &Path) -> Result<Vec<u8>, String> {
    let fin = final_path(run);
    if fin.exists() {
        return std::fs::read(&fin).map_err(|e| format!("reading {}: {e}", fin.display()));
    }
    load(run).map(|c| c.weights)
}

/// The best in-training evaluation so far (`RUN/best.json`), if any.
pub fn best_eval(run: &Path) -> Option<f64> {
    let text = std::fs::read_to_string(run.join("best.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["eval_success"].as_f64()
}

/// Keeps the weights with the best in-training evaluation: `RUN/best.safetensors`, and
/// `RUN/best.json` with their version, step and success rate.
pub fn save_best(
    run: &Path,
    weights: &[u8],
    version: u64,
    step: u64,
    success: f64,
) -> Result<(), String> {
    let err = |e: std::io::Error| format!("writing best weights in {}: {e}", run.display());
    let tmp = run.join("best.safetensors.tmp");
    std::fs::write(&tmp, weights).map_err(err)?;
    std::fs::rename(&tmp, run.join("best.safetensors")).map_err(err)?;
    let json = serde_json::json!({ "version": version, "step": step, "eval_success": success });
    std::fs::write(run.join("best.json"), json.to_string()).map_err(err)
}

/// Which weights of a run to load: `latest` (final, else the checkpoint's), `best` (best
/// in-training evaluation), or a safetensors file.
pub fn select_weights(run: &Path, which: &str) -> Result<Vec<u8>, String> {
    let read = |p: PathBuf| std::fs::read(&p).map_err(|e| format!("reading {}: {e}", p.display()));
    match which {
        "latest" => weights(run),
        "best" => read(run.join("best.safetensors")),
        path => read(PathBuf::from(path)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize)]
    struct Curricula {
        #[serde(deserialize_with = "curricula_by_actor")]
        curricula: BTreeMap<u32, CurriculumState>,
    }

    #[test]
    fn curricula_load_by_actor_and_in_the_older_list_form() {
        let a = actor::Curriculum::paper(actor::EnvKind::Xyz, 1).state();
        let mut b = actor::Curriculum::paper(actor::EnvKind::Xyz, 2).state();
        b.stage = 2;
        let by_actor = BTreeMap::from([(0, a.clone()), (3, b.clone())]);
        let json = serde_json::json!({ "curricula": by_actor }).to_string();
        let back: Curricula = serde_json::from_str(&json).unwrap();
        assert_eq!(back.curricula, by_actor);
        let json = serde_json::json!({ "curricula": [a.clone(), b.clone()] }).to_string();
        let back: Curricula = serde_json::from_str(&json).unwrap();
        assert_eq!(back.curricula, BTreeMap::from([(0, a), (1, b)]));
        assert!(serde_json::from_str::<Curricula>(r#"{"curricula": 3}"#).is_err());
    }
}
