//! The evaluation command: a trained run on the paper's specification tables.

use std::fmt::Write as _;
use std::path::Path;

use actor::evaluate::{EvalOptions, SpecResult, evaluate};
use actor::tasks::templates::templates_for;
use actor::tasks::{SpecKind, Template};
use actor::{AnyEnv, EnvConfig, EnvKind, EnvRng, PropSetKind};
use policy::NetConfig;
use policy::inference::InferencePolicy;

use crate::embedded::env_config;

/// Loads a policy copy from weights bytes.
pub fn load_policy(net: &NetConfig, weights: &[u8]) -> Result<InferencePolicy, String> {
    let mut p = InferencePolicy::new(net.clone(), 0);
    p.load(weights).map_err(|e| e.to_string())?;
    Ok(p)
}

/// Which specifications, how.
#[derive(Clone, Debug)]
pub struct EvalRequest<'a> {
    pub env: EnvKind,
    pub kind: SpecKind,
    pub props: PropSetKind,
    /// Episodes per specification.
    pub episodes: usize,
    pub seed: u64,
    pub deterministic: bool,
    /// Offer each disjunct of a first reach as a sequence of its own (not the paper's rule;
    /// [`actor::evaluate::split_first_reach`]).
    pub split_disjunctions: bool,
    /// Plan among the candidates whose reaches the curriculum trains
    /// (`EvalOptions::trained_reaches`; not the paper's rule).
    pub trained_reaches: bool,
    /// FalloutWorld: the map's facts in the alphabet constraints (not the paper's rule;
    /// [`actor::env::fallout::FalloutConfig::map_constraints`]).
    pub map_constraints: bool,
    /// Write the first episode of each specification as a PNG into this directory.
    pub render: Option<&'a Path>,
    /// The run's RGB ablation grid (`run.json`'s `rgb_grid`), if any.
    pub rgb_grid: Option<usize>,
}

/// Evaluates every template of the requested kind for the environment.
pub fn evaluate_kind(req: &EvalRequest<'_>, policy: &mut InferencePolicy) -> Vec<SpecResult> {
    let templates: Vec<Template> = templates_for(req.env)
        .filter(|t| t.kind == req.kind)
        .cloned()
        .collect();
    evaluate_templates(req, &templates, policy)
}

/// A user's template for `env`, placeholders as in `formulas.toml` (`loc0`, `rad1`, `pos2`, …):
/// finite or infinite as its automaton says. It is bound once here, so a formula that does not
/// parse, names what the environment lacks, or does not translate is an error up front.
pub fn custom_template(env: EnvKind, formula: &str) -> Result<Template, String> {
    let mut t = Template {
        name: formula.to_string(),
        env,
        kind: SpecKind::Finite,
        formula: formula.to_string(),
    };
    let mut probe = AnyEnv::new(&EnvConfig::new(env));
    let mut rng = <EnvRng as rand::SeedableRng>::seed_from_u64(0);
    let ldba = t
        .instantiate(&mut probe, &mut rng)
        .and_then(|i| Ok(i.translate()?))
        .map_err(|e| format!("formula '{formula}': {e}"))?;
    if !ldba.finite {
        t.kind = SpecKind::Infinite;
    }
    Ok(t)
}

/// Evaluates `templates` (their kinds decide what counts as success).
pub fn evaluate_templates(
    req: &EvalRequest<'_>,
    templates: &[Template],
    policy: &mut InferencePolicy,
) -> Vec<SpecResult> {
    let (env, render) = (req.env, req.render);
    let mut env_cfg = env_config(env, req.props, req.seed);
    env_cfg.props.grid = req.rgb_grid;
    env_cfg.map_constraints = req.map_constraints;
    let opts = EvalOptions {
        env: env_cfg,
        episodes: req.episodes,
        parallel: req.episodes.min(128),
        seed: req.seed,
        deterministic: req.deterministic,
        trace_first: render.is_some(),
        split_disjunctions: req.split_disjunctions,
        trained_reaches: req.trained_reaches,
    };
    let mut out = Vec::new();
    for t in templates {
        let r = evaluate(t, policy, &mut actor::evaluate::LocalSequences, &opts);
        if let (Some(dir), Some(trace)) = (render, &r.trace) {
            let path = dir.join(format!("{}.png", t.name));
            if let Err(e) = actor::render::render(trace, &path) {
                tracing::warn!("rendering {}: {}", t.name, e.0);
            }
        }
        tracing::info!(spec = %t.name, success = r.success_rate, "evaluated");
        out.push(r);
    }
    out
}

/// A table like the paper's.
pub fn table(results: &[SpecResult], kind: SpecKind) -> String {
    let mut s = String::new();
    // FalloutWorld's exact ceiling, where the evaluation computed it (finite tasks only).
    let feasibility = kind != SpecKind::Infinite && results.iter().any(|r| r.infeasible.is_some());
    match kind {
        SpecKind::Infinite => {
            let _ = writeln!(
                s,
                "| spec | episodes | accepting visits (mean) | episodes with a visit and no violation | violations |"
            );
            let _ = writeln!(s, "|---|---|---|---|---|");
            for r in results {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.1} | {:.3} | {:.3} |",
                    r.name,
                    r.episodes,
                    r.mean_accepting_visits,
                    r.success_rate,
                    r.violations as f64 / r.episodes.max(1) as f64
                );
            }
        }
        _ => {
            let _ = write!(
                s,
                "| spec | episodes | success | steps on success | violations |"
            );
            if feasibility {
                let _ = write!(
                    s,
                    " feasible | success on feasible | fewest steps (successes) |"
                );
            }
            let _ = writeln!(s);
            let _ = writeln!(
                s,
                "|---|---|---|---|---|{}",
                if feasibility { "---|---|---|" } else { "" }
            );
            let opt = |v: Option<f64>, digits: usize| {
                v.map_or("—".to_string(), |m| format!("{m:.digits$}"))
            };
            for r in results {
                let _ = write!(
                    s,
                    "| {} | {} | {:.3} | {} | {:.3} |",
                    r.name,
                    r.episodes,
                    r.success_rate,
                    opt(r.mean_steps_success, 1),
                    r.violations as f64 / r.episodes.max(1) as f64
                );
                if feasibility {
                    let feasible = r
                        .infeasible
                        .map(|i| 1.0 - i as f64 / r.episodes.max(1) as f64);
                    let _ = write!(
                        s,
                        " {} | {} | {} |",
                        opt(feasible, 3),
                        opt(r.success_on_feasible(), 3),
                        opt(r.mean_shortest_success, 1)
                    );
                }
                let _ = writeln!(s);
            }
        }
    }
    if !results.is_empty() {
        let mean = results.iter().map(|r| r.success_rate).sum::<f64>() / results.len() as f64;
        let _ = write!(s, "| mean | | {mean:.3} | | |");
        if feasibility {
            let on_feasible: Option<Vec<f64>> = results
                .iter()
                .map(SpecResult::success_on_feasible)
                .collect();
            match on_feasible {
                Some(v) => {
                    let m = v.iter().sum::<f64>() / v.len() as f64;
                    let _ = write!(s, " | {m:.3} | |");
                }
                None => {
                    let _ = write!(s, " | | |");
                }
            }
        }
        let _ = writeln!(s);
    }
    s
}
