//! Vectorised stepping of N environments with their tasks.
//!
//! [`VecEnv`] owns N environments of one kind, one RNG per slot (ChaCha8, seed `seed`,
//! stream = slot index, so slot `i` behaves identically whatever N is), the current task of
//! each slot, and contiguous buffers, which the collector copies into its trajectory batch:
//! - observations `N × obs_len` ([`VecEnv::obs`], layout per [`ObsSpace`]);
//! - rewards, `terminated` (task met or violated), `truncated` (step cap), `changed` (the
//!   task's current step or LDBA state changed, or a new episode began: re-embed the sequence);
//! - one truth vector per slot, in the order of its task's propositions;
//! - for slots that finished this step, the last observation of the episode
//!   ([`VecEnv::final_obs`]);
//! - [`EpisodeEnd`] records, reported (to [`VecEnv::finished`] and [`TaskSource::end`]) in the
//!   order the episodes *started*. Reported as they end, the first episodes after a (re)start
//!   would arrive shortest first (successes before time-outs) and inflate the curriculum's
//!   rolling success rate; in start order each report waits at most one episode length.
//!
//! Finished slots are reset at once (gym-style auto-reset): the returned observation is the
//! new episode's first. Steps that finish no episode allocate nothing; a reset allocates the
//! new task's small vectors.
//!
//! **ε-actions** (`epsilon[i] = true`) do not step the simulator: the observation and truth
//! vector stay as they were, the task takes its ε-transition (a no-op where not allowed), and
//! the step counts toward the time limit — DeepLTL's semantics.

use std::collections::VecDeque;

use proto::Proposition;
use rand::SeedableRng;

use crate::env::{ActionSpace, AnyEnv, Env, EnvConfig, EnvRng, ObsSpace, Probe};
use crate::tasks::{Progress, Status, Task};

/// Supplies a task for each new episode.
pub trait TaskSource {
    /// Resets `env` (how depends on the source: a curriculum resets it and samples a task
    /// valid on the configuration; a fixed task resets it for its propositions) and returns
    /// the episode's task.
    fn begin(&mut self, env: &mut AnyEnv, rng: &mut EnvRng) -> Task;
    /// Called once per finished episode.
    fn end(&mut self, _episode: &EpisodeEnd) {}
}

/// A finished episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeEnd {
    /// Slot index.
    pub env: usize,
    /// The curriculum stage the task came from.
    pub stage: Option<usize>,
    /// Sum of rewards.
    pub ret: f32,
    /// Steps taken, ε-steps included.
    pub len: u32,
    /// `Running` means the step cap ended it.
    pub status: Status,
}

impl EpisodeEnd {
    pub fn truncated(&self) -> bool {
        self.status == Status::Running
    }
}

/// A buffer of the wrong length.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{what}: expected {expected} values, got {got}")]
pub struct ShapeError {
    pub what: &'static str,
    pub expected: usize,
    pub got: usize,
}

/// One step of one environment with its task: the ε-action leaves the simulator, the
/// observation and the truth vector alone and asks the task for its ε-transition; any other
/// action steps the simulator, relabels, and progresses the task. A simulator violation
/// (leaving the plane) ends a running task with −1. Shared by [`VecEnv`] and
/// [`crate::random_episodes`], so both follow the same semantics.
#[inline]
pub fn step_slot(
    env: &mut AnyEnv,
    task: &mut Task,
    probes: &[Probe],
    truth: &mut [bool],
    obs: &mut [f32],
    action: &[f32],
    epsilon: bool,
) -> Progress {
    use proto::profile::{Phase, span};
    if epsilon {
        let _time = span(Phase::TaskProgress);
        return task.epsilon(truth);
    }
    let info = {
        let _time = span(Phase::EnvStep);
        env.step(action, obs)
    };
    {
        let _time = span(Phase::Labeling);
        env.label(probes, truth);
    }
    let p = {
        let _time = span(Phase::TaskProgress);
        task.step(truth)
    };
    if info.violation && !p.is_done() {
        Progress::done(-1.0, Status::Violation)
    } else {
        p
    }
}

/// N environments with their tasks.
pub struct VecEnv {
    envs: Vec<AnyEnv>,
    rngs: Vec<EnvRng>,
    tasks: Vec<Task>,
    probes: Vec<Vec<Probe>>,
    truth: Vec<Vec<bool>>,
    obs: Vec<f32>,
    final_obs: Vec<f32>,
    rewards: Vec<f32>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    changed: Vec<bool>,
    steps: Vec<u32>,
    returns: Vec<f32>,
    finished: Vec<EpisodeEnd>,
    /// Start number of each slot's current episode.
    start_seq: Vec<u64>,
    next_start: u64,
    /// Ends not yet reported, by start number from `pending_base` on.
    pending: VecDeque<Option<EpisodeEnd>>,
    pending_base: u64,
    obs_len: usize,
    act_width: usize,
    max_steps: u32,
    shape: ObsSpace,
    space: ActionSpace,
}

impl VecEnv {
    /// `n` environments of `config`, slot `i` seeded with (`seed`, stream `i`), each reset
    /// with a task from `source`.
    pub fn new(config: &EnvConfig, n: usize, seed: u64, source: &mut dyn TaskSource) -> VecEnv {
        let proto_env = AnyEnv::new(config);
        let shape = proto_env.obs_shape();
        let space = proto_env.action_space();
        let obs_len = shape.len();
        let act_width = space.width();
        let max_steps = config.episode_steps() as u32;
        let rngs: Vec<EnvRng> = (0..n)
            .map(|i| {
                let mut r = EnvRng::seed_from_u64(seed);
                r.set_stream(i as u64);
                r
            })
            .collect();
        let mut envs = Vec::with_capacity(n);
        let mut tasks = Vec::with_capacity(n);
        let mut rngs_mut = rngs;
        for rng in rngs_mut.iter_mut() {
            let mut env = proto_env.clone();
            let task = source.begin(&mut env, rng);
            envs.push(env);
            tasks.push(task);
        }
        let mut v = VecEnv {
            envs,
            rngs: rngs_mut,
            tasks,
            probes: vec![Vec::new(); n],
            truth: vec![Vec::new(); n],
            obs: vec![0.0; n * obs_len],
            final_obs: vec![0.0; n * obs_len],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            changed: vec![true; n],
            steps: vec![0; n],
            returns: vec![0.0; n],
            finished: Vec::with_capacity(n),
            start_seq: (0..n as u64).collect(),
            next_start: n as u64,
            pending: std::iter::repeat_n(None, n).collect(),
            pending_base: 0,
            obs_len,
            act_width,
            max_steps,
            shape,
            space,
        };
        for i in 0..n {
            v.bind(i);
        }
        v
    }

    /// Compiles slot `i`'s task against its configuration and writes its first observation.
    fn bind(&mut self, i: usize) {
        let env = &self.envs[i];
        let props: &[Proposition] = self.tasks[i].propositions();
        self.probes[i].clear();
        self.probes[i].extend(props.iter().map(|p| env.compile(p)));
        self.truth[i].clear();
        self.truth[i].resize(props.len(), false);
        env.label(&self.probes[i], &mut self.truth[i]);
        let l = self.obs_len;
        env.write_obs(&mut self.obs[i * l..(i + 1) * l]);
        self.steps[i] = 0;
        self.returns[i] = 0.0;
        self.changed[i] = true;
    }

    fn begin(&mut self, i: usize, source: &mut dyn TaskSource) {
        let _time = proto::profile::span(proto::profile::Phase::TaskStart);
        self.tasks[i] = source.begin(&mut self.envs[i], &mut self.rngs[i]);
        self.start_seq[i] = self.next_start;
        self.next_start += 1;
        self.pending.push_back(None);
        self.bind(i);
    }

    /// Records the end of slot `i`'s episode and reports every end whose predecessors (by
    /// start) have all been reported.
    fn report(&mut self, end: EpisodeEnd, source: &mut dyn TaskSource) {
        let at = (self.start_seq[end.env] - self.pending_base) as usize;
        if let Some(slot) = self.pending.get_mut(at) {
            *slot = Some(end);
        }
        while let Some(&Some(e)) = self.pending.front() {
            self.pending.pop_front();
            self.pending_base += 1;
            self.finished.push(e);
            source.end(&e);
        }
    }

    /// Steps every slot. `actions` holds `N × action width` values (for discrete spaces, the
    /// action index as `f32`); `epsilon[i]` takes the ε-action in slot `i` instead.
    pub fn step(
        &mut self,
        actions: &[f32],
        epsilon: &[bool],
        source: &mut dyn TaskSource,
    ) -> Result<(), ShapeError> {
        let n = self.envs.len();
        if actions.len() != n * self.act_width {
            return Err(ShapeError {
                what: "actions",
                expected: n * self.act_width,
                got: actions.len(),
            });
        }
        if epsilon.len() != n && !epsilon.is_empty() {
            return Err(ShapeError {
                what: "epsilon",
                expected: n,
                got: epsilon.len(),
            });
        }
        self.finished.clear();
        let (l, w) = (self.obs_len, self.act_width);
        for i in 0..n {
            let eps = epsilon.get(i).copied().unwrap_or(false);
            let task = &mut self.tasks[i];
            let truth = &mut self.truth[i];
            let progress = step_slot(
                &mut self.envs[i],
                task,
                &self.probes[i],
                truth,
                &mut self.obs[i * l..(i + 1) * l],
                &actions[i * w..(i + 1) * w],
                eps,
            );
            self.steps[i] += 1;
            self.returns[i] += progress.reward;
            self.rewards[i] = progress.reward;
            self.changed[i] = progress.changed;
            let terminated = progress.is_done();
            let truncated = !terminated && self.steps[i] >= self.max_steps;
            self.terminated[i] = terminated;
            self.truncated[i] = truncated;
            if terminated || truncated {
                self.final_obs[i * l..(i + 1) * l].copy_from_slice(&self.obs[i * l..(i + 1) * l]);
                let end = EpisodeEnd {
                    env: i,
                    stage: self.tasks[i].stage,
                    ret: self.returns[i],
                    len: self.steps[i],
                    status: progress.status,
                };
                self.report(end, source);
                self.begin(i, source);
            }
        }
        Ok(())
    }

    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    pub fn obs_shape(&self) -> ObsSpace {
        self.shape
    }

    pub fn action_space(&self) -> ActionSpace {
        self.space
    }

    /// Floats per observation.
    pub fn obs_len(&self) -> usize {
        self.obs_len
    }

    /// All observations, `N × obs_len`.
    pub fn obs(&self) -> &[f32] {
        &self.obs
    }

    /// Slot `i`'s observation.
    pub fn obs_of(&self, i: usize) -> &[f32] {
        &self.obs[i * self.obs_len..(i + 1) * self.obs_len]
    }

    /// Slot `i`'s last observation of the episode that finished this step (meaningful where
    /// `terminated[i] || truncated[i]`).
    pub fn final_obs(&self, i: usize) -> &[f32] {
        &self.final_obs[i * self.obs_len..(i + 1) * self.obs_len]
    }

    pub fn rewards(&self) -> &[f32] {
        &self.rewards
    }

    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }

    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }

    /// Whether slot `i`'s policy input (sequence step, LDBA state, episode) changed.
    pub fn changed(&self) -> &[bool] {
        &self.changed
    }

    /// Slot `i`'s truth vector (order: `task(i).propositions()`).
    pub fn truth(&self, i: usize) -> &[bool] {
        &self.truth[i]
    }

    /// Episodes reported during the last step: those that finished, in start order, once
    /// every episode started before them has finished.
    pub fn finished(&self) -> &[EpisodeEnd] {
        &self.finished
    }

    pub fn task(&self, i: usize) -> &Task {
        &self.tasks[i]
    }

    pub fn env(&self, i: usize) -> &AnyEnv {
        &self.envs[i]
    }

    /// Steps taken in slot `i`'s current episode.
    pub fn episode_steps(&self, i: usize) -> u32 {
        self.steps[i]
    }

    /// Whether the ε-action is allowed in each slot (the policy's mask).
    pub fn epsilon_mask(&self, out: &mut [bool]) {
        for ((o, t), truth) in out.iter_mut().zip(&self.tasks).zip(&self.truth) {
            *o = t.epsilon_allowed(truth);
        }
    }
}
