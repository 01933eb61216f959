//! Random-policy episodes, recorded step by step: the `rollout` and `render` commands.
//!
//! **Task syntax** ([`parse_task_arg`], the CLI's `--task`):
//! - an LTL formula over the environment's predicates, e.g. `F pos(0.5,0.5,0.5)`, or with
//!   placeholders bound per episode like the evaluation templates, e.g. `F (at0 & F at1)`;
//!   a template name (`phi4`, `psi20`) stands for its formula;
//! - a sequence as JSON: `{"steps":[{"reach":"…","avoid":"…"}],"repeat_last":0}` (the
//!   serde form of [`SequenceSpec`]) or `[["reach","avoid"], …]`;
//! - a sequence as text: `seq: REACH [avoid AVOID]; REACH [avoid AVOID]; …`, with an optional
//!   last item `stay N` for reach-stay tasks, e.g.
//!   `seq: EPSILON avoid at(1,0,0); at(0,1,0) avoid !at(0,1,0); stay 30`.
//!
//! Without a task, episodes take stage-1 tasks of the paper's curriculum (`--stage` picks
//! another). The random policy draws actions uniformly; where the ε-action is allowed it takes
//! it with probability `epsilon_prob` (LTL tasks: a uniformly chosen ε-target).

use proto::{BoolFormula, Proposition, ReachAvoid, Sequence, parse_ltl};
use rand::{Rng, SeedableRng};
use serde::Serialize;

use crate::curriculum::Curriculum;
use crate::env::{ActionSpace, AnyEnv, Env, EnvConfig, EnvRng, Probe, RawState};
use crate::tasks::templates::{concrete_propositions, instantiate};
use crate::tasks::{Instance, LtlTask, SequenceSpec, Status, Task, TaskError, Tracker};
use crate::vec_env::{EpisodeEnd, TaskSource, step_slot};

/// A parsed `--task`.
#[derive(Clone, Debug, PartialEq)]
pub enum TaskArg {
    Sequence(SequenceSpec),
    Formula(String),
}

/// Parses the `--task` syntax (see the module documentation).
pub fn parse_task_arg(text: &str) -> Result<TaskArg, String> {
    let t = text.trim();
    if t.starts_with('{') {
        return serde_json::from_str::<SequenceSpec>(t)
            .map(TaskArg::Sequence)
            .map_err(|e| format!("bad sequence JSON: {e}"));
    }
    if t.starts_with('[') {
        let pairs: Vec<(BoolFormula, BoolFormula)> =
            serde_json::from_str(t).map_err(|e| format!("bad sequence JSON: {e}"))?;
        return Ok(TaskArg::Sequence(SequenceSpec {
            sequence: Sequence::new(
                pairs
                    .into_iter()
                    .map(|(reach, avoid)| ReachAvoid { reach, avoid })
                    .collect(),
            ),
            repeat_last: 0,
        }));
    }
    if let Some(rest) = t.strip_prefix("seq:") {
        let mut steps = Vec::new();
        let mut repeat_last = 0;
        for item in rest.split(';').map(str::trim).filter(|s| !s.is_empty()) {
            let words: Vec<&str> = item.split_whitespace().collect();
            if words.len() == 2 && words[0] == "stay" {
                repeat_last = words[1]
                    .parse()
                    .map_err(|_| format!("bad stay count in '{item}'"))?;
                continue;
            }
            let (reach, avoid) = match words.iter().position(|w| *w == "avoid") {
                Some(k) => (words[..k].join(" "), words[k + 1..].join(" ")),
                None => (item.to_string(), "false".to_string()),
            };
            let reach = BoolFormula::parse(&reach).map_err(|e| e.to_string())?;
            let avoid = BoolFormula::parse(&avoid).map_err(|e| e.to_string())?;
            steps.push(ReachAvoid { reach, avoid });
        }
        if steps.is_empty() {
            return Err("a sequence needs at least one step".into());
        }
        return Ok(TaskArg::Sequence(SequenceSpec {
            sequence: Sequence::new(steps),
            repeat_last,
        }));
    }
    let formula = crate::tasks::template(t).map_or(t, |tpl| tpl.formula.as_str());
    parse_ltl(formula).map_err(|e| e.to_string())?;
    Ok(TaskArg::Formula(formula.to_string()))
}

/// A task source that gives every episode the same task (placeholders rebound per episode).
pub struct FixedTask {
    arg: TaskArg,
    /// The binding of the latest episode (formula tasks).
    pub last_instance: Option<Instance>,
    /// The error of the latest episode's binding, if it failed.
    pub last_error: Option<String>,
}

impl FixedTask {
    pub fn new(arg: TaskArg) -> FixedTask {
        FixedTask {
            arg,
            last_instance: None,
            last_error: None,
        }
    }

    /// Resets `env` for the task and builds it.
    pub fn try_begin(&mut self, env: &mut AnyEnv, rng: &mut EnvRng) -> Result<Task, TaskError> {
        match &self.arg {
            TaskArg::Sequence(spec) => {
                env.reset(rng, &spec.sequence.propositions());
                Ok(Task::sequence(spec.clone(), None))
            }
            TaskArg::Formula(f) => {
                let ltl = parse_ltl(f)?;
                env.reset(rng, &concrete_propositions(&ltl, env.kind()));
                let inst = instantiate(f, env, rng)?;
                let ldba = inst.translate()?;
                self.last_instance = Some(inst);
                Ok(Task::ltl(LtlTask::new(ldba)))
            }
        }
    }
}

impl TaskSource for FixedTask {
    fn begin(&mut self, env: &mut AnyEnv, rng: &mut EnvRng) -> Task {
        match self.try_begin(env, rng) {
            Ok(t) => {
                self.last_error = None;
                t
            }
            Err(e) => {
                tracing::error!("cannot build the task: {e}");
                self.last_error = Some(e.to_string());
                // An episode that ends at once, so callers see the failure and stop.
                Task::sequence(
                    SequenceSpec {
                        sequence: Sequence::new(vec![ReachAvoid {
                            reach: BoolFormula::False,
                            avoid: BoolFormula::True,
                        }]),
                        repeat_last: 0,
                    },
                    None,
                )
            }
        }
    }
}

/// Uniform random actions, with the ε-action taken with probability `epsilon_prob` where
/// allowed.
pub struct RandomPolicy {
    rng: EnvRng,
    pub epsilon_prob: f64,
}

impl RandomPolicy {
    pub fn new(seed: u64, epsilon_prob: f64) -> RandomPolicy {
        RandomPolicy {
            rng: EnvRng::seed_from_u64(seed),
            epsilon_prob,
        }
    }

    /// Fills `out` with an action; returns whether to take the ε-action instead. For LTL tasks
    /// it also picks the ε-target.
    pub fn act(
        &mut self,
        space: ActionSpace,
        task: &mut Task,
        truth: &[bool],
        out: &mut [f32],
    ) -> bool {
        match space {
            ActionSpace::Continuous { dim: n } => {
                for o in out.iter_mut().take(n) {
                    *o = self.rng.random_range(-1.0..=1.0);
                }
            }
            ActionSpace::Discrete { n } => {
                if let Some(o) = out.first_mut() {
                    *o = self.rng.random_range(0..n.max(1)) as f32;
                }
            }
        }
        if task.epsilon_allowed(truth) && self.rng.random::<f64>() < self.epsilon_prob {
            if let Tracker::Ltl(t) = &mut task.tracker {
                let targets = t.epsilon_targets();
                let pick = targets
                    .get(self.rng.random_range(0..targets.len().max(1)))
                    .copied();
                t.set_epsilon_target(pick);
            }
            return true;
        }
        false
    }
}

/// One line of `actor rollout`.
#[derive(Clone, Debug, Serialize)]
pub struct StepRecord {
    pub episode: usize,
    /// 0 is the reset state (no action yet); step `t` is the state after the `t`-th action.
    pub step: usize,
    pub state: RawState,
    pub obs: Vec<f32>,
    /// `null` at step 0 and for ε-actions.
    pub action: Option<Vec<f32>>,
    pub epsilon: bool,
    /// The task's propositions that hold in this state.
    pub props: Vec<String>,
    pub reward: f32,
    pub done: bool,
    /// `running`, `success`, `violation`, `invalid`; a step-capped episode ends `running`.
    pub status: Status,
    /// The task: the remaining sequence, or the formula and automaton state.
    pub task: String,
}

/// A whole episode, for rendering.
#[derive(Clone, Debug)]
pub struct EpisodeTrace {
    /// The environment as reset (layout: zones, radiation).
    pub start: AnyEnv,
    /// The task as it began.
    pub task: Task,
    /// Placeholder names of a formula task's propositions, for labels.
    pub names: Vec<(Proposition, String)>,
    /// Raw state at every step, reset state first.
    pub states: Vec<RawState>,
    pub status: Status,
    pub ret: f32,
}

/// Runs episodes of a random policy.
pub struct Rollout {
    pub env: AnyEnv,
    source: Source,
    env_rng: EnvRng,
    policy: RandomPolicy,
}

enum Source {
    Fixed(FixedTask),
    Curriculum(Box<Curriculum>),
}

impl Source {
    fn get(&mut self) -> &mut dyn TaskSource {
        match self {
            Source::Fixed(f) => f,
            Source::Curriculum(c) => c.as_mut(),
        }
    }
}

impl Rollout {
    /// `task`: `None` for curriculum tasks of `stage` (0-based).
    pub fn new(
        config: &EnvConfig,
        seed: u64,
        task: Option<TaskArg>,
        stage: usize,
        epsilon_prob: f64,
    ) -> Rollout {
        let source = match task {
            Some(arg) => Source::Fixed(FixedTask::new(arg)),
            None => {
                let mut c = Curriculum::paper(config.kind, seed ^ 0x5eed_cafe);
                c.set_stage(stage);
                Source::Curriculum(Box::new(c))
            }
        };
        Rollout {
            env: AnyEnv::new(config),
            source,
            env_rng: EnvRng::seed_from_u64(seed),
            policy: RandomPolicy::new(seed.wrapping_add(0x9e37_79b9), epsilon_prob),
        }
    }

    /// Checks that a fixed task can be built (binding and translation), without consuming
    /// randomness of the run.
    pub fn validate(config: &EnvConfig, seed: u64, task: &TaskArg) -> Result<(), String> {
        let mut env = AnyEnv::new(config);
        let mut rng = EnvRng::seed_from_u64(seed);
        FixedTask::new(task.clone())
            .try_begin(&mut env, &mut rng)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    /// Runs one episode, calling `on_step` for the reset state and every step.
    pub fn episode(&mut self, index: usize, mut on_step: impl FnMut(&StepRecord)) -> EpisodeTrace {
        let env = &mut self.env;
        let mut task = self.source.get().begin(env, &mut self.env_rng);
        let start = env.clone();
        let names = match &self.source {
            Source::Fixed(f) => f
                .last_instance
                .as_ref()
                .map(instance_names)
                .unwrap_or_default(),
            Source::Curriculum(_) => Vec::new(),
        };
        let props: Vec<Proposition> = task.propositions().to_vec();
        let probes: Vec<Probe> = props.iter().map(|p| env.compile(p)).collect();
        let mut truth = vec![false; props.len()];
        env.label(&probes, &mut truth);
        let shape = env.obs_shape();
        let space = env.action_space();
        let mut obs = vec![0.0f32; shape.len()];
        env.write_obs(&mut obs);
        let true_props = |truth: &[bool]| -> Vec<String> {
            props
                .iter()
                .zip(truth)
                .filter(|(_, t)| **t)
                .map(|(p, _)| p.to_string())
                .collect()
        };
        let first_task = task.clone();
        let mut states = vec![env.raw_state()];
        on_step(&StepRecord {
            episode: index,
            step: 0,
            state: env.raw_state(),
            obs: obs.clone(),
            action: None,
            epsilon: false,
            props: true_props(&truth),
            reward: 0.0,
            done: false,
            status: Status::Running,
            task: task.describe(),
        });
        let mut action = vec![0.0f32; space.width()];
        let max = env.max_steps();
        let mut ret = 0.0;
        let mut status = Status::Running;
        for t in 1..=max {
            let eps = self.policy.act(space, &mut task, &truth, &mut action);
            let p = step_slot(env, &mut task, &probes, &mut truth, &mut obs, &action, eps);
            ret += p.reward;
            status = p.status;
            let done = p.is_done() || t == max;
            states.push(env.raw_state());
            on_step(&StepRecord {
                episode: index,
                step: t,
                state: env.raw_state(),
                obs: obs.clone(),
                action: (!eps).then(|| action.clone()),
                epsilon: eps,
                props: true_props(&truth),
                reward: p.reward,
                done,
                status: p.status,
                task: task.describe(),
            });
            if done {
                break;
            }
        }
        self.source.get().end(&EpisodeEnd {
            env: 0,
            stage: task.stage,
            ret,
            len: states.len() as u32 - 1,
            status,
        });
        EpisodeTrace {
            start,
            task: first_task,
            names,
            states,
            status,
            ret,
        }
    }
}

/// Placeholder labels for a formula instance's propositions.
pub fn instance_names(inst: &Instance) -> Vec<(Proposition, String)> {
    inst.bindings
        .iter()
        .map(|(name, p)| (p.clone(), name.clone()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_syntax() {
        let TaskArg::Sequence(s) =
            parse_task_arg("seq: EPSILON avoid at(1,0,0); at(0,1,0) avoid !at(0,1,0); stay 30")
                .unwrap()
        else {
            panic!("sequence")
        };
        assert_eq!(s.repeat_last, 30);
        assert_eq!(s.sequence.len(), 2);
        assert!(s.sequence.steps[0].reach.is_epsilon());
        let TaskArg::Sequence(j) =
            parse_task_arg(r#"[["pos(0.5,0.5,0.5)","false"],["pos(0,0,0)","pos(1,1,1)"]]"#)
                .unwrap()
        else {
            panic!("json pairs")
        };
        assert_eq!(j.sequence.len(), 2);
        let text = serde_json::to_string(&j).unwrap();
        assert_eq!(parse_task_arg(&text).unwrap(), TaskArg::Sequence(j));
        assert_eq!(
            parse_task_arg("F pos(0.5,0.5,0.5)").unwrap(),
            TaskArg::Formula("F pos(0.5,0.5,0.5)".into())
        );
        let TaskArg::Formula(f) = parse_task_arg("phi4").unwrap() else {
            panic!("template")
        };
        assert!(f.contains("at2"));
        assert!(parse_task_arg("F (").is_err());
        assert!(parse_task_arg("seq: ").is_err());
    }
}
