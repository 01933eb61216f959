//! The paper's evaluation templates (Tables 6 and 7, the repository's `data/formulas.toml`) and
//! their instantiation on an environment reset.
//!
//! A template names placeholders — `at0`, `pos3`, `xy5`, `loc1`, `rad0`: the i-th instance of
//! a predicate — and [`instantiate`] binds each to a valid predicate instance of the current
//! configuration:
//! - **RGBZoneEnv**: distinct zone colours of the configuration (randomly assigned; at most 4);
//! - **XYZEnv / XYXYEnv**: positions uniform in the box at the proposition set's minimum
//!   distance from each other and from the agent. XYZ placeholders that a template conjoins
//!   (`pos7 & pos8` in φ₁₃) must hold at one point, so they are placed around a common centre
//!   at 0.1 from it (their balls of radius 0.2 then share that centre); clusters keep 0.2 more
//!   distance from everything else;
//! - **FalloutWorld**: thresholds from the set, distinct goal cells from the set, and the map is
//!   redrawn until the task is feasible: start and goals at or under the lowest threshold, and
//!   each goal reachable from the start and from every other goal through such cells without
//!   crossing a third goal (this covers every ordering the templates ask for).
//!
//! Concrete propositions in a formula (`pos(0.1,0.2,0.3)`) are kept and constrain the others.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use automaton_service::{Ldba, Options, translate};
use proto::Constraint;
use proto::{Ltl, ParseError, Proposition, parse_ltl};
use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::env::fallout::{self, CELLS, loc_cell, rad_tol, reachable};
use crate::env::{AnyEnv, Env, EnvKind, EnvRng};
use crate::propsets::{dist2, round3, sample_positions};

/// The templates: the repository's `data/formulas.toml` (the paper's Tables 6 and 7), compiled
/// into `proto`.
pub const FORMULAS_TOML: &str = proto::specs::FORMULAS_TOML;

/// Which table a template comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpecKind {
    /// Table 6: reach-avoid, for learning curves.
    ReachAvoid,
    /// Table 7a: complex finite-horizon.
    Finite,
    /// Table 7b: complex infinite-horizon.
    Infinite,
}

impl SpecKind {
    /// The kind's name in file names and on the command line (its serde name).
    pub fn name(self) -> &'static str {
        match self {
            SpecKind::ReachAvoid => "reach_avoid",
            SpecKind::Finite => "finite",
            SpecKind::Infinite => "infinite",
        }
    }
}

/// One template.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Template {
    pub name: String,
    pub env: EnvKind,
    pub kind: SpecKind,
    pub formula: String,
}

#[derive(Deserialize)]
struct File {
    spec: Vec<Template>,
}

/// Parses a templates file in the format of `formulas.toml`.
pub fn parse_templates(text: &str) -> Result<Vec<Template>, toml::de::Error> {
    Ok(toml::from_str::<File>(text)?.spec)
}

/// All shipped templates.
pub fn templates() -> &'static [Template] {
    static ALL: OnceLock<Vec<Template>> = OnceLock::new();
    ALL.get_or_init(|| match parse_templates(FORMULAS_TOML) {
        Ok(t) => t,
        Err(e) => {
            // The file is compiled in and parsed by the tests; this cannot happen in a build
            // that passed them.
            tracing::error!("data/formulas.toml does not parse: {e}");
            Vec::new()
        }
    })
}

/// A shipped template by name (`phi13`, `psi2`, …).
pub fn template(name: &str) -> Option<&'static Template> {
    templates().iter().find(|t| t.name == name)
}

/// The shipped templates of one environment.
pub fn templates_for(env: EnvKind) -> impl Iterator<Item = &'static Template> {
    templates().iter().filter(move |t| t.env == env)
}

/// What can go wrong binding a formula.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    #[error("{0}")]
    Parse(#[from] ParseError),
    #[error("template '{name}' is for {expected}, not {got}")]
    WrongEnv {
        name: String,
        expected: EnvKind,
        got: EnvKind,
    },
    #[error("'{0}' is neither a placeholder nor a predicate instance of {1}")]
    Unknown(String, EnvKind),
    #[error("cannot bind: {0}")]
    Infeasible(String),
    #[error("{0}")]
    Translate(#[from] automaton_service::Error),
}

/// A formula bound to predicate instances of one configuration.
#[derive(Clone, Debug, Serialize)]
pub struct Instance {
    /// The template's name, when it came from one.
    pub template: Option<String>,
    /// The formula as given.
    pub pattern: String,
    /// The bound formula, in the LTL syntax.
    pub formula: String,
    /// Placeholder → predicate instance, by placeholder name.
    pub bindings: BTreeMap<String, Proposition>,
    /// The distinct propositions of the bound formula.
    pub props: Vec<Proposition>,
    /// The environment's alphabet constraints for them.
    pub constraints: Vec<Constraint>,
}

impl Instance {
    /// Translation options carrying the environment's constraints.
    pub fn options(&self) -> Options {
        Options {
            constraints: self.constraints.clone(),
            ..Options::default()
        }
    }

    /// Translates the bound formula.
    pub fn translate(&self) -> Result<Ldba, automaton_service::Error> {
        translate(&self.formula, &self.options())
    }
}

impl Template {
    /// Binds the template on `env`'s current configuration (FalloutWorld may redraw it).
    pub fn instantiate(&self, env: &mut AnyEnv, rng: &mut EnvRng) -> Result<Instance, TaskError> {
        if env.kind() != self.env {
            return Err(TaskError::WrongEnv {
                name: self.name.clone(),
                expected: self.env,
                got: env.kind(),
            });
        }
        let mut inst = instantiate(&self.formula, env, rng)?;
        inst.template = Some(self.name.clone());
        Ok(inst)
    }
}

/// A placeholder: the `index`-th instance of `predicate`.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Placeholder {
    predicate: String,
    index: u32,
    name: String,
}

fn placeholder(p: &Proposition, env: EnvKind) -> Option<Placeholder> {
    if !p.params.is_empty() {
        return None;
    }
    let split = p.name.find(|c: char| c.is_ascii_digit())?;
    let (pred, digits) = p.name.split_at(split);
    if !env.predicates().iter().any(|(n, _)| *n == pred) {
        return None;
    }
    let index: u32 = digits.parse().ok()?;
    Some(Placeholder {
        predicate: pred.to_string(),
        index,
        name: p.name.clone(),
    })
}

/// The concrete predicate instances of a formula (its atoms that are not placeholders).
pub fn concrete_propositions(ltl: &Ltl, env: EnvKind) -> Vec<Proposition> {
    ltl.propositions()
        .into_iter()
        .filter(|p| placeholder(p, env).is_none() && is_instance(p, env))
        .collect()
}

/// Whether `p` is a well-formed instance of one of `env`'s predicates.
fn is_instance(p: &Proposition, env: EnvKind) -> bool {
    env.predicates()
        .iter()
        .any(|(n, arity)| p.name == *n && p.params.len() == *arity)
}

/// Binds the placeholders of `formula` on `env`'s current configuration; concrete predicate
/// instances are kept. FalloutWorld redraws its map until the binding is feasible.
pub fn instantiate(
    formula: &str,
    env: &mut AnyEnv,
    rng: &mut EnvRng,
) -> Result<Instance, TaskError> {
    let ltl = parse_ltl(formula)?;
    let kind = env.kind();
    let mut holes: Vec<Placeholder> = Vec::new();
    let mut fixed: Vec<Proposition> = Vec::new();
    for p in ltl.propositions() {
        if let Some(h) = placeholder(&p, kind) {
            holes.push(h);
        } else if is_instance(&p, kind) {
            fixed.push(p);
        } else {
            return Err(TaskError::Unknown(p.to_string(), kind));
        }
    }
    holes.sort();
    let bound: Vec<Proposition> = match kind {
        EnvKind::RgbZone => bind_rgb(&holes, &fixed, env, rng)?,
        EnvKind::Xyz | EnvKind::Xyxy => bind_positions(&ltl, &holes, &fixed, env, rng)?,
        EnvKind::Fallout => bind_fallout(&holes, &fixed, env, rng)?,
    };
    let bindings: BTreeMap<String, Proposition> = holes
        .iter()
        .map(|h| h.name.clone())
        .zip(bound.iter().cloned())
        .collect();
    let bound_ltl = substitute(&ltl, &bindings);
    let props = bound_ltl.propositions();
    let constraints = env.constraints(&props);
    Ok(Instance {
        template: None,
        pattern: formula.to_string(),
        formula: bound_ltl.to_string(),
        bindings,
        props,
        constraints,
    })
}

/// Replaces placeholder atoms by their bindings.
fn substitute(f: &Ltl, b: &BTreeMap<String, Proposition>) -> Ltl {
    f.map_atoms(&mut |p| match b.get(&p.name) {
        Some(q) if p.params.is_empty() => Ltl::Atom(q.clone()),
        _ => Ltl::Atom(p.clone()),
    })
}

fn bind_rgb(
    holes: &[Placeholder],
    fixed: &[Proposition],
    env: &AnyEnv,
    rng: &mut EnvRng,
) -> Result<Vec<Proposition>, TaskError> {
    let Some(e) = env.as_rgb_zone() else {
        return Err(TaskError::Infeasible("not an RGBZoneEnv".into()));
    };
    // Colours of the configuration not already named by a concrete proposition.
    let free: Vec<[f64; 3]> = e
        .colours()
        .iter()
        .filter(|c| {
            !fixed
                .iter()
                .any(|p| p.params.len() == 3 && dist2(&p.params, &c[..]) <= 1e-18)
        })
        .copied()
        .collect();
    // A tiny fixed colour set can give two pairs one colour; bind distinct colours only.
    let mut distinct: Vec<[f64; 3]> = Vec::with_capacity(free.len());
    for c in free {
        if !distinct.contains(&c) {
            distinct.push(c);
        }
    }
    let mut free = distinct;
    if holes.len() > free.len() {
        return Err(TaskError::Infeasible(format!(
            "{} colour placeholders but the configuration has {} free colours",
            holes.len(),
            free.len()
        )));
    }
    free.shuffle(rng);
    Ok(holes
        .iter()
        .zip(free)
        .map(|(_, c)| Proposition::instance("at", c.to_vec()))
        .collect())
}

/// Groups of placeholders that appear together as conjuncts (XYZ: they must overlap).
fn conjoined(ltl: &Ltl, holes: &[Placeholder]) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..holes.len()).collect();
    fn find(parent: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while parent[r] != r {
            r = parent[r];
        }
        parent[i] = r;
        r
    }
    ltl.visit(&mut |f| {
        if let Ltl::And(xs) = f {
            let members: Vec<usize> = xs
                .iter()
                .filter_map(|x| match x {
                    Ltl::Atom(p) => holes.iter().position(|h| h.name == p.name),
                    _ => None,
                })
                .collect();
            for w in members.windows(2) {
                let (a, b) = (find(&mut parent, w[0]), find(&mut parent, w[1]));
                parent[a] = b;
            }
        }
    });
    (0..holes.len()).map(|i| find(&mut parent, i)).collect()
}

fn bind_positions(
    ltl: &Ltl,
    holes: &[Placeholder],
    fixed: &[Proposition],
    env: &AnyEnv,
    rng: &mut EnvRng,
) -> Result<Vec<Proposition>, TaskError> {
    let (dim, name, agents): (usize, &str, Vec<Vec<f64>>) = match env {
        AnyEnv::Xyz(e) => (3, "pos", vec![e.position().as_slice().to_vec()]),
        AnyEnv::Xyxy(e) => (
            2,
            "xy",
            e.points().iter().map(|p| p.as_slice().to_vec()).collect(),
        ),
        _ => return Err(TaskError::Infeasible("not a point environment".into())),
    };
    let min_d = env.propset().min_distance();
    let taken: Vec<Vec<f64>> = fixed.iter().map(|p| p.params.clone()).collect();
    // XYZ has one point: conjoined placeholders must share a point. XYXY's two points make
    // conjunctions of far-apart positions satisfiable, so it needs no clusters.
    let clusters: Vec<usize> = if dim == 3 {
        conjoined(ltl, holes)
    } else {
        (0..holes.len()).collect()
    };
    let mut roots: Vec<usize> = clusters.clone();
    roots.sort_unstable();
    roots.dedup();
    let clustered = roots.len() < holes.len();
    const SPREAD: f64 = 0.1;
    let sep = if clustered {
        min_d + 2.0 * SPREAD
    } else {
        min_d
    };
    let centres =
        sample_positions(dim, roots.len(), sep, &taken, &agents, rng).ok_or_else(|| {
            TaskError::Infeasible(format!(
                "no room for {} positions at distance {sep}",
                roots.len()
            ))
        })?;
    let mut out = Vec::with_capacity(holes.len());
    for &root in &clusters {
        let k = roots.iter().position(|&r| r == root).unwrap_or(0);
        let c = &centres[k];
        let size = clusters.iter().filter(|&&r| r == root).count();
        let p: Vec<f64> = if size == 1 {
            c.clone()
        } else {
            // A random direction at distance SPREAD; clipping moves it towards the centre.
            let mut u: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..=1.0)).collect();
            let n = u.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-9);
            for x in &mut u {
                *x *= SPREAD / n;
            }
            c.iter()
                .zip(&u)
                .map(|(a, b)| round3((a + b).clamp(-1.0, 1.0)))
                .collect()
        };
        out.push(Proposition::instance(name, p));
    }
    Ok(out)
}

fn bind_fallout(
    holes: &[Placeholder],
    fixed: &[Proposition],
    env: &mut AnyEnv,
    rng: &mut EnvRng,
) -> Result<Vec<Proposition>, TaskError> {
    let Some(world) = env.as_fallout_mut() else {
        return Err(TaskError::Infeasible("not a FalloutWorld".into()));
    };
    let n_rad = holes.iter().filter(|h| h.predicate == "rad").count();
    let n_loc = holes.len() - n_rad;
    let fixed_locs: Vec<usize> = fixed.iter().filter_map(loc_cell).collect();
    let fixed_tols: Vec<f64> = fixed.iter().filter_map(rad_tol).collect();
    let set_locs: Vec<usize> = world
        .propset()
        .locs()
        .iter()
        .map(|c| fallout::cell_index(c[0] as usize, c[1] as usize))
        .filter(|c| !fixed_locs.contains(c))
        .collect();
    for redraw in 0..200 {
        if redraw > 0 {
            world.redraw_until(rng, |_| true);
        }
        for _ in 0..20 {
            let mut tols: Vec<f64> = Vec::with_capacity(n_rad);
            for _ in 0..n_rad {
                // Distinct thresholds where the set has enough.
                let mut t = world.propset().sample_rad(rng);
                for _ in 0..16 {
                    if !tols.contains(&t) && !fixed_tols.contains(&t) {
                        break;
                    }
                    t = world.propset().sample_rad(rng);
                }
                tols.push(t);
            }
            let all_tols: Vec<f64> = tols.iter().chain(&fixed_tols).copied().collect();
            let tol = all_tols.iter().copied().reduce(f64::min);
            let start = world.agent();
            if !world.safe(tol, start) {
                break;
            }
            let region = reachable(&[start], |c| world.safe(tol, c));
            let mut candidates: Vec<usize> = set_locs
                .iter()
                .copied()
                .filter(|&c| c != start && region[c])
                .collect();
            if candidates.len() < n_loc {
                break;
            }
            candidates.shuffle(rng);
            let locs: Vec<usize> = candidates[..n_loc].to_vec();
            let all_locs: Vec<usize> = locs.iter().chain(&fixed_locs).copied().collect();
            if goals_connected(world, start, &all_locs, tol) {
                let mut li = locs.into_iter();
                let mut ti = tols.into_iter();
                return Ok(holes
                    .iter()
                    .map(|h| {
                        if h.predicate == "rad" {
                            fallout::rad_prop(ti.next().unwrap_or(0.5))
                        } else {
                            fallout::loc_prop(li.next().unwrap_or(0))
                        }
                    })
                    .collect());
            }
        }
    }
    Err(TaskError::Infeasible(format!(
        "no feasible FalloutWorld binding for {n_loc} cells and {n_rad} thresholds in 200 maps"
    )))
}

/// Whether every goal is reachable from the start and from every other goal through cells at
/// or under `tol`, without stepping on a third goal. The start and goals must be safe too.
pub fn goals_connected(
    world: &fallout::FalloutWorld,
    start: usize,
    goals: &[usize],
    tol: Option<f64>,
) -> bool {
    if !world.safe(tol, start) || goals.contains(&start) {
        return false;
    }
    if goals.iter().any(|&g| g >= CELLS || !world.safe(tol, g)) {
        return false;
    }
    let sources: Vec<usize> = std::iter::once(start)
        .chain(goals.iter().copied())
        .collect();
    for &s in &sources {
        // Cells passable on the way: safe and not a goal (the source itself excepted).
        let region = reachable(&[s], |c| {
            world.safe(tol, c) && (c == s || !goals.contains(&c))
        });
        for &g in goals {
            if g == s {
                continue;
            }
            let adjacent = (0..4).any(|a| {
                let n = fallout::moved(g, a);
                n != g && region[n]
            });
            if !adjacent {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_templates_parse() {
        let all = templates();
        assert_eq!(all.len(), 18 + 27 + 24);
        for t in all {
            parse_ltl(&t.formula).unwrap();
        }
        assert_eq!(template("phi13").unwrap().env, EnvKind::Xyz);
    }

    #[test]
    fn placeholders() {
        let p = placeholder(&Proposition::atom("pos12"), EnvKind::Xyz).unwrap();
        assert_eq!((p.predicate.as_str(), p.index), ("pos", 12));
        assert!(placeholder(&Proposition::atom("pos"), EnvKind::Xyz).is_none());
        assert!(placeholder(&Proposition::atom("at1"), EnvKind::Xyz).is_none());
        assert!(placeholder(&Proposition::atom("rad0"), EnvKind::Fallout).is_some());
    }
}
