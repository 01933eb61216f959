//! A run directory's `run.json`: what the run trained on (environment, method, seed, RGB
//! grid, warm start), read by evaluation, reports and resumed training alike.

use std::path::Path;

use actor::EnvKind;

/// A run's `run.json`: what it trained on (environment, method, seed, grid, warm start).
pub fn run_info(run: &Path) -> Result<serde_json::Value, String> {
    let path = run.join("run.json");
    let text =
        std::fs::read_to_string(&path).map_err(|e| format!("reading {}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The RGB ablation grid a run trained on, from its `run.json` (absent: the paper's sets).
pub fn run_rgb_grid(run: &Path) -> Result<Option<usize>, String> {
    match &run_info(run)?["rgb_grid"] {
        serde_json::Value::Null => Ok(None),
        g => g.as_u64().map(|n| Some(n as usize)).ok_or_else(|| {
            format!(
                "{}: rgb_grid {g} is not a grid side",
                run.join("run.json").display()
            )
        }),
    }
}

/// The environment a run trained on, from its `run.json`.
pub fn run_env(run: &Path) -> Result<EnvKind, String> {
    run_info(run)?["env"]
        .as_str()
        .and_then(|s| s.parse::<EnvKind>().ok())
        .ok_or_else(|| format!("{} names no environment", run.join("run.json").display()))
}
