//! Goal-conditioning probes on FalloutWorld: batches of single-reach tasks `F loc(goal)` with
//! the agent alone on an empty map, so the goal is only in the sequence; how often a
//! network's most likely move shortens the path, and what its critic predicts, by distance to
//! the goal; and [`fit_shortest_moves`], which fits a network to the shortest-path moves by
//! cross-entropy (no RL), to tell what a network can represent from what RL has taught it.
//! The goal-conditioning test and the `fallout_probe` example use them.

use actor::env::fallout::{ACTIONS, CELLS, SIDE};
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
        let n = if goals.is_empty() { 0 } else { n };
        let mut b = GoalBatch::with_capacity(n);
        for _ in 0..n {
            let goal = goals[rng.random_range(0..goals.len())].map(usize::from);
            let agent = loop {
                let (x, y) = (rng.random_range(0..SIDE), rng.random_range(0..SIDE));
                if [x, y] != goal {
                    break [x, y];
                }
            };
            b.push(agent, goal);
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
    fn push(&mut self, [ax, ay]: [usize; 2], [gx, gy]: [usize; 2]) {
        let at = self.obs.len();
        self.obs.resize(at + 2 * CELLS, 0.0);
        self.obs[at + ay * SIDE + ax] = 1.0;
        self.shortens
            .push([gy > ay, gy < ay, gx < ax, gx > ax, false]);
        self.label.push(match (gx.cmp(&ax), gy > ay) {
            (std::cmp::Ordering::Greater, _) => 3,
            (std::cmp::Ordering::Less, _) => 2,
            (std::cmp::Ordering::Equal, true) => 0,
            (std::cmp::Ordering::Equal, false) => 1,
        });
        self.distance.push(ax.abs_diff(gx) + ay.abs_diff(gy));
        let p = Proposition::instance("loc", vec![gx as f64, gy as f64]);
        self.sequences.push(Sequence::new(vec![ReachAvoid {
            reach: BoolFormula::Prop(p.clone()),
            avoid: BoolFormula::False,
        }]));
        self.props.push(vec![p]);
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

/// Fits `model` (on an autodiff device) to the shortest-path move of fresh [`GoalBatch`]es on
/// `goals` by cross-entropy: `steps` Adam steps of `batch` samples at learning rate `lr`.
/// Supervised, so it shows what the network can represent, apart from what PPO's returns
/// teach it.
#[allow(clippy::too_many_arguments)]
pub fn fit_shortest_moves(
    mut model: ActorCritic,
    net: &NetConfig,
    device: &Device,
    goals: &[[u8; 2]],
    steps: usize,
    batch: usize,
    lr: f64,
    rng: &mut impl Rng,
) -> ActorCritic {
    let mut optimizer = AdamConfig::new().init();
    for _ in 0..steps {
        let b = GoalBatch::sample(batch, goals, rng);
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
    use actor::env::fallout::moved;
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
