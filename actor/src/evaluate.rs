//! Evaluation on LTL specifications: the real LTL path of the paper's section
//! "Evaluation-Time Policy Execution".
//!
//! Per episode: bind a template on a fresh reset, translate it to an LDBA under the
//! environment's constraints, and at the start and whenever the LDBA state changes, extract
//! the reach-avoid sequences from the state and condition the policy on the one with the
//! highest critic value. The policy takes ε-jumps itself: the ε-action is offered when the
//! chosen sequence's current reach is `EPSILON` (and the current assignment does not satisfy
//! the next step's avoid), and it jumps to that sequence's next state.
//!
//! With [`EvalOptions::split_disjunctions`] (not the paper's rule) each candidate whose first
//! reach is a disjunction is offered with each of its DNF cubes as the first reach as well
//! ([`first_reach_refinements`]), so the critic picks which goal of a choice to head for.
//!
//! With [`EvalOptions::trained_reaches`] (not the paper's rule either) the critic chooses among
//! the candidates whose every reach the curriculum trains ([`reaches_trained`]), where any is:
//! its value for a goal never set in training (FalloutWorld's "enter the radiation") is an
//! extrapolation.
//!
//! Finite specifications succeed at their first accepting transition; infinite ones count
//! accepting visits to the step limit. Entering the sink is a violation.

use automaton_service::sequences::Transition;
use automaton_service::{Ldba, SequenceOptions, sequences};
use policy::inference::InferencePolicy;
use proto::{Context, EvalSummary, Proposition, Sequence};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rustc_hash::FxHashMap;
use serde::{Deserialize, Serialize};

use crate::curriculum::sampler::reaches_literal;
use crate::env::{AnyEnv, Env, EnvConfig, EnvKind, EnvRng, Probe, RawState, fallout};
use crate::feasibility;
use crate::propsets::PropSetKind;
use crate::random_episodes::EpisodeTrace;
use crate::tasks::templates::templates_for;
use crate::tasks::{Instance, LtlTask, SpecKind, Status, Task, Template};
use crate::vec_env::step_slot;

/// A reach-avoid sequence the policy may be conditioned on, and the ε-jump it starts with.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    pub sequence: Sequence,
    /// The state the first step's ε-jump leads to, when the sequence starts with `EPSILON`.
    pub epsilon_target: Option<usize>,
}

/// Where reach-avoid sequences come from: the automaton library in-process, or the automaton
/// service over zenoh.
pub trait SequenceSource {
    /// The sequences from `state` of the automaton of `instance` (`ldba` is the local copy
    /// the episode steps with).
    fn sequences(
        &mut self,
        instance: &Instance,
        ldba: &mut Ldba,
        state: usize,
    ) -> Result<Vec<Candidate>, String>;
}

/// Sequences computed in-process.
pub struct LocalSequences;

/// The candidates of `ldba`'s reach-avoid sequences from `state`, with the default options.
pub fn local_candidates(ldba: &mut Ldba, state: usize) -> Vec<Candidate> {
    sequences(ldba, state, &SequenceOptions::default())
        .into_iter()
        .map(|s| Candidate {
            epsilon_target: match s.transitions.first() {
                Some(Transition::Epsilon { to }) => Some(*to),
                _ => None,
            },
            sequence: s.sequence,
        })
        .collect()
}

impl SequenceSource for LocalSequences {
    fn sequences(
        &mut self,
        _: &Instance,
        ldba: &mut Ldba,
        state: usize,
    ) -> Result<Vec<Candidate>, String> {
        Ok(local_candidates(ldba, state))
    }
}

/// How to evaluate.
#[derive(Clone, Debug)]
pub struct EvalOptions {
    pub env: EnvConfig,
    /// Episodes per specification.
    pub episodes: usize,
    /// Episodes run side by side (one batched forward pass per step).
    pub parallel: usize,
    pub seed: u64,
    /// Take the mean action (and ε when `p_ε > 0.7`) instead of sampling.
    pub deterministic: bool,
    /// Record the first episode's states for rendering.
    pub trace_first: bool,
    /// Offer each DNF cube of a candidate's first reach as a candidate of its own
    /// ([`first_reach_refinements`]); the paper chooses among the automaton's sequences only.
    pub split_disjunctions: bool,
    /// Choose among the candidates whose reaches the curriculum trains, where any is
    /// ([`trained_candidates`]); the paper chooses among all.
    pub trained_reaches: bool,
}

/// The most alternatives a first reach is split into; a reach with more cubes stays whole.
pub const MAX_SPLIT: usize = 8;

/// `candidates`, each followed by its [`first_reach_refinements`].
pub fn split_first_reach(candidates: Vec<Candidate>) -> Vec<Candidate> {
    let mut out = Vec::with_capacity(candidates.len());
    for c in candidates {
        let refined = first_reach_refinements(&c);
        out.push(c);
        out.extend(refined);
    }
    out
}

/// Whether every reach of `c` is one the curriculum trains on `env`: ε, or a formula with a
/// DNF cube whose literals all occur in the curriculum's reaches
/// ([`sampler::reaches_literal`](crate::curriculum::sampler::reaches_literal)). A reach with
/// more than [`MAX_SPLIT`] cubes counts as trained (no verdict is cheap there).
pub fn reaches_trained(c: &Candidate, env: EnvKind) -> bool {
    c.sequence.steps.iter().all(|step| {
        if step.reach.is_epsilon() {
            return true;
        }
        match step.reach.cube_literals(MAX_SPLIT) {
            Some(cubes) => cubes.iter().any(|cube| {
                cube.iter()
                    .all(|(p, positive)| reaches_literal(env, p, *positive))
            }),
            None => true,
        }
    })
}

/// The candidates whose reaches the curriculum trains ([`reaches_trained`]), in order, or all
/// of them when none is (a formula that can only be met by an untrained goal keeps its plans).
pub fn trained_candidates(candidates: Vec<Candidate>, env: EnvKind) -> Vec<Candidate> {
    if candidates.iter().any(|c| reaches_trained(c, env)) {
        candidates
            .into_iter()
            .filter(|c| reaches_trained(c, env))
            .collect()
    } else {
        candidates
    }
}

/// When the first step's reach has two to [`MAX_SPLIT`] cubes in disjunctive normal form
/// (`loc0 | loc1`, `(loc0 | loc1) & !rad0`), one copy of `c` per cube, with that cube as the
/// first reach (the avoid and later steps unchanged); otherwise none. Reaching a cube reaches
/// the original, so each copy is a refinement: a policy that completes it completes `c`, and
/// the automaton, which tracks the real formula, moves on (and the plan is remade) whichever
/// cube is reached first. The critic's values then choose among the goals, where one
/// embedding of the disjunction does not tell the policy which goal is nearer (README,
/// FalloutWorld).
pub fn first_reach_refinements(c: &Candidate) -> Vec<Candidate> {
    let cubes = match c.sequence.steps.first() {
        Some(step) if !step.reach.is_epsilon() => step.reach.cubes(MAX_SPLIT),
        _ => None,
    };
    match cubes {
        Some(cubes) if cubes.len() > 1 => cubes
            .into_iter()
            .map(|cube| {
                let mut copy = c.clone();
                copy.sequence.steps[0].reach = cube;
                copy
            })
            .collect(),
        _ => Vec::new(),
    }
}

/// Results on one specification.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SpecResult {
    pub name: String,
    pub kind: SpecKind,
    pub episodes: usize,
    pub successes: usize,
    pub violations: usize,
    /// Success rate (finite) or share of episodes with at least one accepting visit.
    pub success_rate: f64,
    /// Mean steps of successful episodes (finite specifications).
    pub mean_steps_success: Option<f64>,
    /// Mean steps of all episodes, successful or not (the paper's "average episode length").
    #[serde(default)]
    pub mean_steps: f64,
    /// Mean accepting visits per episode (infinite specifications).
    pub mean_accepting_visits: f64,
    /// Episodes whose template could not be bound or translated.
    pub skipped: usize,
    /// FalloutWorld, finite specifications: episodes that no agent could have met within the
    /// step limit ([`crate::feasibility`]), so `1 − infeasible / episodes` is the exact ceiling
    /// of the success rate. `None` where not computed (other environments, older files).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub infeasible: Option<usize>,
    /// With `infeasible`: the fewest steps possible, averaged over the successful episodes
    /// (against `mean_steps_success`, how direct the agent's runs are).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_shortest_success: Option<f64>,
    #[serde(skip)]
    pub trace: Option<EpisodeTrace>,
}

impl SpecResult {
    /// Successes among the episodes some agent could have met (where computed).
    pub fn success_on_feasible(&self) -> Option<f64> {
        let feasible = self.episodes.checked_sub(self.infeasible?)?;
        (feasible > 0).then(|| self.successes as f64 / feasible as f64)
    }
}

struct Slot {
    env: AnyEnv,
    task: Task,
    probes: Vec<Probe>,
    truth: Vec<bool>,
    obs: Vec<f32>,
    props: Vec<Proposition>,
    instance: Instance,
    plans: FxHashMap<usize, Vec<Candidate>>,
    chosen: Option<Candidate>,
    context: Context,
    steps: u32,
    /// The fewest steps in which the episode can be met (`Some(None)`: it cannot), where
    /// [`feasibility::shortest_success`] applies.
    shortest: Option<Option<u32>>,
    record: Option<(AnyEnv, Task, Vec<RawState>)>,
}

fn ltl(task: &mut Task) -> &mut LtlTask {
    match &mut task.tracker {
        crate::tasks::Tracker::Ltl(t) => t,
        crate::tasks::Tracker::Sequence(_) => unreachable!("evaluation tasks are LTL tasks"),
    }
}

/// FalloutWorld: the cells that the plan's next reach names (for the failure diagnostics).
fn next_goal_cells(context: &Context) -> Vec<usize> {
    context
        .sequence
        .steps
        .first()
        .map(|st| st.reach.propositions())
        .unwrap_or_default()
        .iter()
        .filter_map(fallout::loc_cell)
        .collect()
}

fn ltl_ref(task: &Task) -> &LtlTask {
    match &task.tracker {
        crate::tasks::Tracker::Ltl(t) => t,
        crate::tasks::Tracker::Sequence(_) => unreachable!("evaluation tasks are LTL tasks"),
    }
}

impl Slot {
    /// Whether the chosen sequence offers the ε-action now.
    fn epsilon_allowed(&self) -> bool {
        let Some(chosen) = &self.chosen else {
            return false;
        };
        let steps = &chosen.sequence.steps;
        let first_eps = steps.first().is_some_and(|s| s.reach.is_epsilon());
        let atoms = ltl_ref(&self.task).propositions();
        let truth = &self.truth;
        let next_avoided = steps.get(1).is_some_and(|s| {
            s.avoid
                .eval(&mut |p| atoms.iter().position(|a| a == p).is_some_and(|i| truth[i]))
        });
        first_eps && !next_avoided
    }
}

/// Chooses, for each slot that needs it, the sequence with the highest critic value.
fn plan(
    policy: &mut InferencePolicy,
    source: &mut dyn SequenceSource,
    slots: &mut [Slot],
    need: &[usize],
    opts: &EvalOptions,
) {
    let mut obs = Vec::new();
    let mut contexts: Vec<Context> = Vec::new();
    let mut owner: Vec<(usize, usize)> = Vec::new();
    for &i in need {
        let slot = &mut slots[i];
        let state = ltl_ref(&slot.task).state();
        if !slot.plans.contains_key(&state) {
            let seqs = match source.sequences(&slot.instance, ltl(&mut slot.task).ldba_mut(), state)
            {
                Ok(s) => s,
                Err(e) => {
                    tracing::warn!(
                        "no sequences for {} at state {state}: {e}",
                        slot.instance.formula
                    );
                    Vec::new()
                }
            };
            let seqs = if opts.split_disjunctions {
                split_first_reach(seqs)
            } else {
                seqs
            };
            let seqs = if opts.trained_reaches {
                trained_candidates(seqs, opts.env.kind)
            } else {
                seqs
            };
            slot.plans.insert(state, seqs);
        }
        for (k, s) in slot.plans[&state].iter().enumerate() {
            obs.extend_from_slice(&slot.obs);
            contexts.push(Context {
                sequence: s.sequence.clone(),
                props: slot.props.clone(),
            });
            owner.push((i, k));
        }
    }
    if contexts.is_empty() {
        for &i in need {
            slots[i].chosen = None;
            slots[i].context.sequence = proto::Sequence::default();
        }
        return;
    }
    let refs: Vec<&Context> = contexts.iter().collect();
    let values = policy.values(&obs, &refs);
    let mut best: FxHashMap<usize, (usize, f32)> = FxHashMap::default();
    for (&(i, k), &v) in owner.iter().zip(&values) {
        let e = best.entry(i).or_insert((k, f32::NEG_INFINITY));
        if v > e.1 {
            *e = (k, v);
        }
    }
    for &i in need {
        let slot = &mut slots[i];
        let state = ltl_ref(&slot.task).state();
        match best.get(&i) {
            Some(&(k, v)) => {
                let s = slot.plans[&state][k].clone();
                // Why an episode went where it went: `RUST_LOG=actor::evaluate=debug`.
                tracing::debug!(
                    "{} at state {state}: {} of {} sequences, value {v:.3}: {}",
                    slot.instance.formula,
                    k + 1,
                    slot.plans[&state].len(),
                    s.sequence
                );
                ltl(&mut slot.task).set_epsilon_target(s.epsilon_target);
                slot.context.sequence = s.sequence.clone();
                slot.chosen = Some(s);
            }
            None => {
                slot.chosen = None;
                slot.context.sequence = proto::Sequence::default();
            }
        }
    }
}

/// Evaluates `policy` on one specification template.
pub fn evaluate(
    template: &Template,
    policy: &mut InferencePolicy,
    source: &mut dyn SequenceSource,
    opts: &EvalOptions,
) -> SpecResult {
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut env_rng = EnvRng::seed_from_u64(opts.seed ^ 0xe7a1);
    let base = AnyEnv::new(&opts.env);
    let max_steps = opts.env.episode_steps() as u32;
    let width = base.action_space().width();
    let obs_len = base.obs_shape().len();
    let mut result = SpecResult {
        name: template.name.clone(),
        kind: template.kind,
        episodes: 0,
        successes: 0,
        violations: 0,
        success_rate: 0.0,
        mean_steps_success: None,
        mean_steps: 0.0,
        mean_accepting_visits: 0.0,
        skipped: 0,
        infeasible: None,
        mean_shortest_success: None,
        trace: None,
    };
    let mut shortest_success_steps = Vec::new();
    let mut success_steps = Vec::new();
    let mut visits_total = 0u64;
    let mut steps_total = 0u64;
    let mut started = 0usize;
    let mut attempts = 0usize;
    // Starts a new episode in a fresh slot, or None when the template cannot be bound.
    let new_slot = |env_rng: &mut EnvRng, record: bool| -> Option<Slot> {
        let mut env = base.clone();
        env.reset(env_rng, &[]);
        let inst = template.instantiate(&mut env, env_rng).ok()?;
        let ldba = inst.translate().ok()?;
        let probes: Vec<Probe> = ldba.atoms.iter().map(|p| env.compile(p)).collect();
        let shortest = match &env {
            AnyEnv::Fallout(w) if template.kind != SpecKind::Infinite && ldba.finite => Some(
                feasibility::shortest_success(w, &ldba, &probes, max_steps)
                    .map(|run| run.len() as u32),
            ),
            _ => None,
        };
        let task = Task::ltl(LtlTask::new(ldba));
        let mut truth = vec![false; probes.len()];
        env.label(&probes, &mut truth);
        let mut obs = vec![0.0; obs_len];
        env.write_obs(&mut obs);
        let record = record.then(|| (env.clone(), task.clone(), vec![env.raw_state()]));
        Some(Slot {
            props: inst.props.clone(),
            context: Context {
                sequence: proto::Sequence::default(),
                props: inst.props.clone(),
            },
            instance: inst,
            env,
            task,
            probes,
            truth,
            obs,
            plans: FxHashMap::default(),
            chosen: None,
            steps: 0,
            shortest,
            record,
        })
    };
    let mut slots: Vec<Slot> = Vec::new();
    while slots.len() < opts.parallel.min(opts.episodes) && attempts < opts.episodes * 4 {
        attempts += 1;
        match new_slot(&mut env_rng, opts.trace_first && started == 0) {
            Some(s) => {
                slots.push(s);
                started += 1;
            }
            None => result.skipped += 1,
        }
    }
    let mut need: Vec<usize> = (0..slots.len()).collect();
    let mut actions = vec![0f32; slots.len() * width];
    while !slots.is_empty() {
        plan(policy, source, &mut slots, &need, opts);
        need.clear();
        let allowed: Vec<bool> = slots.iter().map(Slot::epsilon_allowed).collect();
        let obs: Vec<f32> = slots.iter().flat_map(|s| s.obs.iter().copied()).collect();
        let refs: Vec<&Context> = slots.iter().map(|s| &s.context).collect();
        actions.resize(slots.len() * width, 0.0);
        let choices = policy.act(
            &obs,
            &refs,
            &allowed,
            opts.deterministic,
            &mut rng,
            &mut actions,
        );
        let mut finished: Vec<usize> = Vec::new();
        for (i, slot) in slots.iter_mut().enumerate() {
            let eps = choices[i].epsilon && allowed[i];
            let before = ltl_ref(&slot.task).state();
            let p = step_slot(
                &mut slot.env,
                &mut slot.task,
                &slot.probes,
                &mut slot.truth,
                &mut slot.obs,
                &actions[i * width..(i + 1) * width],
                eps,
            );
            slot.steps += 1;
            if let Some((_, _, states)) = &mut slot.record {
                states.push(slot.env.raw_state());
            }
            let after = ltl_ref(&slot.task).state();
            let done = p.is_done() || slot.steps >= max_steps;
            if done {
                finished.push(i);
                let visits = ltl_ref(&slot.task).accepting_visits();
                let success = match template.kind {
                    SpecKind::Infinite => visits > 0 && p.status != Status::Violation,
                    _ => p.status == Status::Success,
                };
                result.episodes += 1;
                visits_total += u64::from(visits);
                steps_total += u64::from(slot.steps);
                if success {
                    result.successes += 1;
                    success_steps.push(f64::from(slot.steps));
                }
                if p.status == Status::Violation {
                    result.violations += 1;
                    if let AnyEnv::Fallout(w) = &slot.env {
                        // What was entered: an avoided cell, or radiation by how much.
                        let cell = w.agent();
                        let tols: Vec<f64> =
                            slot.props.iter().filter_map(fallout::rad_tol).collect();
                        let task_cell = slot
                            .props
                            .iter()
                            .any(|p| fallout::loc_cell(p) == Some(cell));
                        // Which step of the plan it broke, and where that step was headed.
                        let goals = next_goal_cells(&slot.context);
                        tracing::debug!(
                            spec = %template.name,
                            step = slot.steps,
                            cell = ?fallout::cell_xy(cell),
                            intensity = w.radiation()[cell],
                            thresholds = ?tols,
                            task_cell,
                            plan_steps_left = slot.context.sequence.steps.len(),
                            goals = ?goals.iter().map(|&g| fallout::cell_xy(g)).collect::<Vec<_>>(),
                            "violation"
                        );
                    }
                }
                if !success
                    && p.status != Status::Violation
                    && let AnyEnv::Fallout(w) = &slot.env
                {
                    // Where the time went: how far the agent ended from its plan's next goal.
                    let cell = w.agent();
                    let goals = next_goal_cells(&slot.context);
                    // Steps over open ground: the grid distance.
                    let (x, y) = fallout::cell_xy(cell);
                    let distance = goals
                        .iter()
                        .map(|&g| {
                            let (gx, gy) = fallout::cell_xy(g);
                            x.abs_diff(gx) + y.abs_diff(gy)
                        })
                        .min();
                    tracing::debug!(
                        spec = %template.name,
                        cell = ?fallout::cell_xy(cell),
                        goals = ?goals.iter().map(|&g| fallout::cell_xy(g)).collect::<Vec<_>>(),
                        distance,
                        shortest = ?slot.shortest,
                        "timeout"
                    );
                }
                if let Some(shortest) = slot.shortest {
                    let infeasible = result.infeasible.get_or_insert(0);
                    *infeasible += usize::from(shortest.is_none());
                    match (success, shortest) {
                        (true, Some(n)) if n <= slot.steps => {
                            shortest_success_steps.push(f64::from(n))
                        }
                        (true, _) => tracing::error!(
                            spec = %template.name,
                            formula = %slot.instance.formula,
                            steps = slot.steps,
                            ?shortest,
                            "an episode succeeded faster than the feasibility search allows: a bug"
                        ),
                        (false, _) => {}
                    }
                }
                if let Some((start, task, states)) = slot.record.take() {
                    result.trace = Some(EpisodeTrace {
                        start,
                        task,
                        names: Vec::new(),
                        states,
                        status: p.status,
                        ret: visits as f32,
                    });
                }
            } else if before != after {
                need.push(i);
            }
        }
        // Replace finished slots with new episodes while any remain to start.
        for &i in finished.iter().rev() {
            let mut replacement = None;
            while replacement.is_none() && started < opts.episodes && attempts < opts.episodes * 4 {
                attempts += 1;
                match new_slot(&mut env_rng, false) {
                    Some(s) => {
                        replacement = Some(s);
                        started += 1;
                    }
                    None => result.skipped += 1,
                }
            }
            match replacement {
                Some(s) => {
                    slots[i] = s;
                    need.push(i);
                }
                None => {
                    slots.swap_remove(i);
                    // The slot moved into `i` keeps its plan; rename pending indices.
                    let moved = slots.len();
                    need.retain(|&j| j != i);
                    for j in need.iter_mut() {
                        if *j == moved {
                            *j = i;
                        }
                    }
                }
            }
        }
    }
    let n = result.episodes.max(1) as f64;
    result.success_rate = result.successes as f64 / n;
    result.mean_steps_success = mean(&success_steps);
    result.mean_accepting_visits = visits_total as f64 / n;
    result.mean_shortest_success = mean(&shortest_success_steps);
    result.mean_steps = steps_total as f64 / n;
    result
}

/// The mean of `xs`, `None` when empty.
fn mean(xs: &[f64]) -> Option<f64> {
    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
}

/// The planning rules beyond the paper's that an evaluation follows (all off: the paper's).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EvalRules {
    /// FalloutWorld's map facts in the alphabet constraints ([`EnvConfig::map_constraints`]).
    pub map_constraints: bool,
    /// First reaches split into their cubes ([`EvalOptions::split_disjunctions`]).
    pub split_disjunctions: bool,
    /// Plans among the candidates whose reaches the curriculum trains
    /// ([`EvalOptions::trained_reaches`]).
    pub trained_reaches: bool,
}

/// The training-time learning curve of the paper: mean success and episode length over the
/// environment's reach-avoid templates, sampling actions from the policy, on `env`'s
/// propositions and, with `unseen`, on the unseen set as well, under `rules`. `None` without
/// templates.
pub fn reach_avoid_summary(
    env: &EnvConfig,
    policy: &mut InferencePolicy,
    source: &mut dyn SequenceSource,
    episodes: usize,
    seed: u64,
    unseen: bool,
    rules: EvalRules,
) -> Option<EvalSummary> {
    let mut on = |env: &EnvConfig| -> Option<(f64, f64)> {
        let mut env = env.clone();
        env.map_constraints |= rules.map_constraints;
        let opts = EvalOptions {
            env,
            episodes,
            parallel: episodes.clamp(1, 128),
            seed,
            deterministic: false,
            trace_first: false,
            split_disjunctions: rules.split_disjunctions,
            trained_reaches: rules.trained_reaches,
        };
        let results: Vec<SpecResult> = templates_for(opts.env.kind)
            .filter(|t| t.kind == SpecKind::ReachAvoid)
            .map(|t| evaluate(t, policy, source, &opts))
            .collect();
        let n = results.len() as f64;
        (n > 0.0).then(|| {
            (
                results.iter().map(|r| r.success_rate).sum::<f64>() / n,
                results.iter().map(|r| r.mean_steps).sum::<f64>() / n,
            )
        })
    };
    let (success, length) = on(env)?;
    let unseen = if unseen {
        let mut other = env.clone();
        other.props.kind = PropSetKind::Unseen;
        other.props.fixed = None;
        on(&other)
    } else {
        None
    };
    Some(EvalSummary {
        success,
        length,
        unseen_success: unseen.map(|u| u.0),
        unseen_length: unseen.map(|u| u.1),
    })
}
