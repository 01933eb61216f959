//! Goal-conditioning probes on FalloutWorld: batches of single-reach tasks `F loc(goal)` with
//! the agent alone on an empty map, so the goal is only in the sequence; how often a
//! network's most likely move shortens the path, and what its critic predicts, by distance to
//! the goal; and [`fit_shortest_moves`], which fits a network to the shortest-path moves by
//! cross-entropy (no RL), to tell what a network can represent from what RL has taught it.
//! The goal-conditioning test and the `fallout_probe` example use them.

use actor::env::fallout::{ACTIONS, CELLS, SIDE, moved};
use policy::burn::optim::{AdamConfig, GradientsParams};
use policy::burn::prelude::*;
use policy::burn::tensor::{Int, TensorData};
use policy::distribution::{discrete_log_prob, mask_logits};
use policy::layers::{floats, ints, to_vec};
use policy::{ActorCritic, EncodedTensors, NetConfig, TaskContext, encode};
use proto::{BoolFormula, Proposition, ReachAvoid, Sequence};
use rand::Rng;

/// The head's width: the five FalloutWorld actions (up, down, left, right, stay) and ε.
pub const HEAD: usize = ACTIONS + 1;

/// A batch of single-reach tasks `F loc(goal)` from random cells.
pub struct GoalBatch {
    /// One-hot agent cell on channel 0, empty radiation channel: `[n, 2·CELLS]`.
    pub obs: Vec<f32>,
    pub sequences: Vec<Sequence>,
    pub props: Vec<Vec<Proposition>>,
    /// A shortest-path move: along x first, then y (0 up, 1 down, 2 left, 3 right).
    pub label: Vec<i64>,
    /// Per sample, which of the five actions shorten the path.
    pub shortens: Vec<[bool; ACTIONS]>,
    /// Per sample, the Manhattan distance from the agent to the goal.
    pub distance: Vec<usize>,
}

impl GoalBatch {
    /// `n` tasks, goals drawn uniformly from `goals`, the agent uniformly on another cell.
    pub fn sample(n: usize, goals: &[[u8; 2]], rng: &mut impl Rng) -> GoalBatch {
        GoalBatch::sample_any(n, goals, 1, rng)
    }

    /// `n` tasks `F (loc(g₁) | … | loc(gₖ))`, `k` uniform in `1..=max_goals` (the draw is
    /// skipped when that is 1), goals drawn uniformly from `goals` (repeats dropped), the
    /// agent uniformly on a cell that is none of them.
    pub fn sample_any(
        n: usize,
        goals: &[[u8; 2]],
        max_goals: usize,
        rng: &mut impl Rng,
    ) -> GoalBatch {
        let n = if goals.is_empty() { 0 } else { n };
        let mut b = GoalBatch::with_capacity(n);
        let mut task: Vec<[usize; 2]> = Vec::with_capacity(max_goals);
        for _ in 0..n {
            let k = if max_goals > 1 {
                rng.random_range(1..=max_goals)
            } else {
                1
            };
            task.clear();
            for _ in 0..k {
                let goal = goals[rng.random_range(0..goals.len())].map(usize::from);
                if !task.contains(&goal) {
                    task.push(goal);
                }
            }
            let agent = loop {
                let (x, y) = (rng.random_range(0..SIDE), rng.random_range(0..SIDE));
                if !task.contains(&[x, y]) {
                    break [x, y];
                }
            };
            b.push_any(agent, &task);
        }
        b
    }

    /// Every task with the agent at most `max_distance` cells (Manhattan) from a goal of
    /// `goals`, goal by goal: the states next to the goal, which a uniform sample holds few of.
    pub fn near(goals: &[[u8; 2]], max_distance: usize) -> GoalBatch {
        let mut b = GoalBatch::with_capacity(0);
        for goal in goals.iter().map(|g| g.map(usize::from)) {
            for y in 0..SIDE {
                for x in 0..SIDE {
                    let d = x.abs_diff(goal[0]) + y.abs_diff(goal[1]);
                    if (1..=max_distance).contains(&d) {
                        b.push([x, y], goal);
                    }
                }
            }
        }
        b
    }

    fn with_capacity(n: usize) -> GoalBatch {
        GoalBatch {
            obs: Vec::with_capacity(n * 2 * CELLS),
            sequences: Vec::with_capacity(n),
            props: Vec::with_capacity(n),
            label: Vec::with_capacity(n),
            shortens: Vec::with_capacity(n),
            distance: Vec::with_capacity(n),
        }
    }

    /// Adds the task `F loc(goal)` with the agent on cell `agent` (another cell).
    fn push(&mut self, agent: [usize; 2], goal: [usize; 2]) {
        self.push_any(agent, &[goal]);
    }

    /// Adds the task `F (loc(g₁) | loc(g₂) | …)` with the agent on cell `agent` (none of the
    /// goals): a move shortens the path when it lowers the distance to the nearest goal, and
    /// the label is a shortest move to the first nearest one (along x first, then y).
    pub fn push_any(&mut self, [ax, ay]: [usize; 2], goals: &[[usize; 2]]) {
        let distance = |[x, y]: [usize; 2]| {
            goals
                .iter()
                .map(|g| x.abs_diff(g[0]) + y.abs_diff(g[1]))
                .min()
                .unwrap_or(0)
        };
        let Some(&[gx, gy]) = goals
            .iter()
            .min_by_key(|g| ax.abs_diff(g[0]) + ay.abs_diff(g[1]))
        else {
            return;
        };
        let at = self.obs.len();
        self.obs.resize(at + 2 * CELLS, 0.0);
        self.obs[at + ay * SIDE + ax] = 1.0;
        let d = distance([ax, ay]);
        let cell = ay * SIDE + ax;
        self.shortens.push(std::array::from_fn(|k| {
            let c = moved(cell, k);
            distance([c % SIDE, c / SIDE]) < d
        }));
        self.label.push(match (gx.cmp(&ax), gy > ay) {
            (std::cmp::Ordering::Greater, _) => 3,
            (std::cmp::Ordering::Less, _) => 2,
            (std::cmp::Ordering::Equal, true) => 0,
            (std::cmp::Ordering::Equal, false) => 1,
        });
        self.distance.push(d);
        let props: Vec<Proposition> = goals
            .iter()
            .map(|g| Proposition::instance("loc", vec![g[0] as f64, g[1] as f64]))
            .collect();
        self.sequences.push(Sequence::new(vec![ReachAvoid {
            reach: BoolFormula::or(props.iter().cloned().map(BoolFormula::Prop)),
            avoid: BoolFormula::False,
        }]));
        self.props.push(props);
    }

    pub fn len(&self) -> usize {
        self.label.len()
    }

    pub fn is_empty(&self) -> bool {
        self.label.is_empty()
    }

    /// The network's action logits `[n, 6]` with ε masked out (no jump is possible here).
    pub fn logits(&self, model: &ActorCritic, net: &NetConfig, device: &Device) -> Tensor<2> {
        self.logits_and_values(model, net, device).0
    }

    /// The masked action logits `[n, 6]` and the critic's values `[n]`, from one forward pass.
    pub fn logits_and_values(
        &self,
        model: &ActorCritic,
        net: &NetConfig,
        device: &Device,
    ) -> (Tensor<2>, Tensor<1>) {
        let out = self.forward(model, net, device);
        let head = mask_logits(out.head, Tensor::zeros([self.len(), 1], device));
        (head, out.value)
    }

    fn forward(
        &self,
        model: &ActorCritic,
        net: &NetConfig,
        device: &Device,
    ) -> policy::PolicyOutput {
        let n = self.len();
        let contexts: Vec<TaskContext<'_>> = (0..n)
            .map(|i| TaskContext {
                sequence: &self.sequences[i],
                props: &self.props[i],
                origin: net
                    .agent_cell(&self.obs[i * 2 * CELLS..(i + 1) * 2 * CELLS])
                    .map(|c| net.cell_origin(c)),
            })
            .collect();
        let enc = EncodedTensors::new(net, &encode(net, &contexts), device);
        model.forward(
            floats(self.obs.clone(), [n, 2 * CELLS], device),
            &enc,
            ints((0..n as i64).collect(), device),
        )
    }

    /// Per sample, whether the most likely of the five moves shortens the path, given
    /// row-major scores (logits or probabilities) `[n, 6]`.
    pub fn greedy_shortens(&self, scores: &[f32]) -> Vec<bool> {
        self.shortens
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let row = &scores[i * HEAD..i * HEAD + ACTIONS];
                let best = (0..ACTIONS)
                    .max_by(|&x, &y| row[x].total_cmp(&row[y]))
                    .unwrap_or(ACTIONS - 1);
                s[best]
            })
            .collect()
    }

    /// Fraction of the batch where the network's most likely move shortens the path.
    pub fn accuracy(&self, model: &ActorCritic, net: &NetConfig, device: &Device) -> f64 {
        let right = self.greedy_shortens(&to_vec(self.logits(model, net, device)));
        right.iter().filter(|&&r| r).count() as f64 / self.len().max(1) as f64
    }
}

/// A disjunction probe's state: the agent's cell, the nearer goal and the farther one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct GoalPair {
    pub agent: [usize; 2],
    pub nearer: [usize; 2],
    pub farther: [usize; 2],
}

impl GoalPair {
    fn new(agent: [usize; 2], a: [usize; 2], b: [usize; 2]) -> Option<GoalPair> {
        let d = |g: [usize; 2]| agent[0].abs_diff(g[0]) + agent[1].abs_diff(g[1]);
        match d(a).cmp(&d(b)) {
            std::cmp::Ordering::Less if d(a) > 0 => Some(GoalPair {
                agent,
                nearer: a,
                farther: b,
            }),
            std::cmp::Ordering::Greater if d(b) > 0 => Some(GoalPair {
                agent,
                nearer: b,
                farther: a,
            }),
            // A tie has no nearer goal to head for.
            _ => None,
        }
    }

    /// Every cell at most `max_distance` moves from each goal of `goals`, each paired with a
    /// farther goal drawn uniformly from `goals`.
    pub fn near(goals: &[[u8; 2]], max_distance: usize, rng: &mut impl Rng) -> Vec<GoalPair> {
        let goals: Vec<[usize; 2]> = goals.iter().map(|g| g.map(usize::from)).collect();
        let mut out = Vec::new();
        for &g in &goals {
            for y in 0..SIDE {
                for x in 0..SIDE {
                    let d = x.abs_diff(g[0]) + y.abs_diff(g[1]);
                    if !(1..=max_distance).contains(&d) {
                        continue;
                    }
                    let farther: Vec<[usize; 2]> = goals
                        .iter()
                        .copied()
                        .filter(|h| x.abs_diff(h[0]) + y.abs_diff(h[1]) > d)
                        .collect();
                    if farther.is_empty() {
                        continue;
                    }
                    let h = farther[rng.random_range(0..farther.len())];
                    out.extend(GoalPair::new([x, y], g, h));
                }
            }
        }
        out
    }

    /// `n` draws of two distinct goals from `goals` and the agent uniformly on another cell
    /// (draws where both goals are equally far are skipped).
    pub fn sample(n: usize, goals: &[[u8; 2]], rng: &mut impl Rng) -> Vec<GoalPair> {
        if goals.len() < 2 {
            return Vec::new();
        }
        (0..n)
            .filter_map(|_| {
                let a = rng.random_range(0..goals.len());
                let b = (a + rng.random_range(1..goals.len())) % goals.len();
                let agent = [rng.random_range(0..SIDE), rng.random_range(0..SIDE)];
                GoalPair::new(agent, goals[a].map(usize::from), goals[b].map(usize::from))
            })
            .collect()
    }

    /// The batches of `F (loc(nearer) | loc(farther))`, `F loc(nearer)` and `F loc(farther)`,
    /// index-aligned with `pairs`.
    pub fn batches(pairs: &[GoalPair]) -> [GoalBatch; 3] {
        let mut out = [0; 3].map(|_| GoalBatch::with_capacity(pairs.len()));
        for p in pairs {
            out[0].push_any(p.agent, &[p.nearer, p.farther]);
            out[1].push(p.agent, p.nearer);
            out[2].push(p.agent, p.farther);
        }
        out
    }
}

/// Fits `model` (on an autodiff device) to the shortest-path move of fresh [`GoalBatch`]es on
/// `goals` by cross-entropy: `steps` Adam steps of `batch` samples at learning rate `lr`,
/// each task a disjunction of up to `max_goals` goals ([`GoalBatch::sample_any`]; 1: single
/// goals). Supervised, so it shows what the network can represent, apart from what PPO's
/// returns teach it.
#[allow(clippy::too_many_arguments)]
pub fn fit_shortest_moves(
    mut model: ActorCritic,
    net: &NetConfig,
    device: &Device,
    goals: &[[u8; 2]],
    max_goals: usize,
    steps: usize,
    batch: usize,
    lr: f64,
    rng: &mut impl Rng,
) -> ActorCritic {
    let mut optimizer = AdamConfig::new().init();
    for _ in 0..steps {
        let b = GoalBatch::sample_any(batch, goals, max_goals, rng);
        let label =
            Tensor::<2, Int>::from_data(TensorData::new(b.label.clone(), [b.len(), 1]), device);
        let loss = discrete_log_prob(b.logits(&model, net, device), label)
            .mean()
            .neg();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optimizer.step(lr, model, grads);
    }
    model
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Labels, shortening moves and distances agree with the one-hot agent cell and the goal;
    /// returns each sample's (agent cell, goal).
    fn check_consistent(b: &GoalBatch, goals: &[[u8; 2]]) -> Vec<(usize, [usize; 2])> {
        let mut pairs = Vec::new();
        for i in 0..b.len() {
            let cell = (0..CELLS)
                .find(|&c| b.obs[i * 2 * CELLS + c] == 1.0)
                .expect("agent cell");
            let (ax, ay) = (cell % SIDE, cell / SIDE);
            let loc = match &b.sequences[i].steps[0].reach {
                BoolFormula::Prop(p) => p.clone(),
                other => panic!("reach {other:?}"),
            };
            let [gx, gy] = [loc.params[0] as usize, loc.params[1] as usize];
            assert!(goals.contains(&[gx as u8, gy as u8]));
            assert_eq!(b.distance[i], ax.abs_diff(gx) + ay.abs_diff(gy));
            assert!(b.distance[i] > 0);
            assert!(
                b.shortens[i][b.label[i] as usize],
                "label must shorten the path"
            );
            // The environment's own move: an action shortens the path iff it lowers the
            // distance.
            for k in 0..ACTIONS {
                let (nx, ny) = (moved(cell, k) % SIDE, moved(cell, k) / SIDE);
                let d = nx.abs_diff(gx) + ny.abs_diff(gy);
                assert_eq!(b.shortens[i][k], d < b.distance[i], "move {k}");
            }
            pairs.push((cell, [gx, gy]));
        }
        pairs
    }

    #[test]
    fn samples_are_consistent() {
        let goals = actor::propsets::checkerboard(0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let b = GoalBatch::sample(500, &goals, &mut rng);
        assert_eq!(b.len(), 500);
        check_consistent(&b, &goals);
    }

    /// `sample_any`'s tasks: one to `max_goals` distinct goals, the agent on none of them, a
    /// move shortens iff the environment's move lowers the distance to the nearest goal, and
    /// the label is such a move.
    #[test]
    fn disjunctive_samples_are_consistent() {
        let goals = actor::propsets::checkerboard(0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let b = GoalBatch::sample_any(600, &goals, 3, &mut rng);
        assert_eq!(b.len(), 600);
        let mut sizes = [0usize; 4];
        for i in 0..b.len() {
            let task: Vec<[usize; 2]> = b.props[i]
                .iter()
                .map(|p| [p.params[0] as usize, p.params[1] as usize])
                .collect();
            sizes[task.len()] += 1;
            let mut distinct = task.clone();
            distinct.sort_unstable();
            distinct.dedup();
            assert_eq!(distinct.len(), task.len());
            let cell = (0..CELLS)
                .find(|&c| b.obs[i * 2 * CELLS + c] == 1.0)
                .expect("agent cell");
            let nearest = |c: usize| {
                task.iter()
                    .map(|g| (c % SIDE).abs_diff(g[0]) + (c / SIDE).abs_diff(g[1]))
                    .min()
                    .expect("a goal")
            };
            assert!(nearest(cell) > 0 && b.distance[i] == nearest(cell));
            for k in 0..ACTIONS {
                assert_eq!(b.shortens[i][k], nearest(moved(cell, k)) < nearest(cell));
            }
            assert!(b.shortens[i][b.label[i] as usize]);
        }
        assert!(
            sizes[1] > 100 && sizes[2] > 100 && sizes[3] > 100,
            "{sizes:?}"
        );
    }

    /// A disjunction's shortening moves are those of `F loc(nearer)`, and the three batches
    /// hold the same states.
    #[test]
    fn goal_pairs_agree_with_the_nearer_goal() {
        let goals = actor::propsets::checkerboard(1);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let mut pairs = GoalPair::near(&goals, 2, &mut rng);
        let near = pairs.len();
        pairs.extend(GoalPair::sample(500, &goals, &mut rng));
        assert!(
            near > 1000 && pairs.len() > near + 400,
            "{near} {}",
            pairs.len()
        );
        let [any, nearer, farther] = GoalPair::batches(&pairs);
        check_consistent(&nearer, &goals);
        check_consistent(&farther, &goals);
        for (i, p) in pairs.iter().enumerate() {
            let d = |g: [usize; 2]| p.agent[0].abs_diff(g[0]) + p.agent[1].abs_diff(g[1]);
            assert!(0 < d(p.nearer) && d(p.nearer) < d(p.farther));
            assert!(i >= near || d(p.nearer) <= 2);
            assert_eq!(
                any.obs[i * 2 * CELLS..(i + 1) * 2 * CELLS],
                nearer.obs[i * 2 * CELLS..(i + 1) * 2 * CELLS]
            );
            assert_eq!(any.distance[i], d(p.nearer));
            assert_eq!(any.label[i], nearer.label[i]);
            // Only moving towards the nearer goal shortens the disjunction's path: the farther
            // one is at least one more move away, so one move towards it does not get below.
            assert_eq!(any.shortens[i], nearer.shortens[i], "{p:?}");
            assert_eq!(any.props[i].len(), 2);
            assert!(
                matches!(&any.sequences[i].steps[0].reach, BoolFormula::Or(xs) if xs.len() == 2)
            );
        }
    }

    /// `near` holds each goal's cells one or two of the environment's moves away, each once.
    #[test]
    fn near_holds_every_cell_within_two_moves() {
        let goals = actor::propsets::checkerboard(1);
        let b = GoalBatch::near(&goals, 2);
        let mut got = check_consistent(&b, &goals);
        got.sort_unstable();
        let mut want = Vec::new();
        for g in &goals {
            let goal = usize::from(g[1]) * SIDE + usize::from(g[0]);
            let mut cells: Vec<usize> = (0..ACTIONS)
                .flat_map(|k| (0..ACTIONS).map(move |j| moved(moved(goal, k), j)))
                .filter(|&c| c != goal)
                .collect();
            cells.sort_unstable();
            cells.dedup();
            want.extend(cells.into_iter().map(|c| (c, g.map(usize::from))));
        }
        want.sort_unstable();
        assert_eq!(got, want);
    }
}
