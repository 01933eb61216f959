//! Turning reach-avoid sequences into index arrays the networks consume.
//!
//! A batch holds a few distinct task contexts (a sequence plus the task's propositions) and many
//! samples that point at them, so each context is encoded once. Every distinct Boolean formula
//! becomes a syntax tree (leaves: propositions; inner nodes: operators) in one big graph with
//! edges from children to parents, or, for DeepLTL, a set of satisfying assignments. Steps are
//! laid out back to front so that a GRU reading positions `0..len` ends on the current step.

use proto::{BoolFormula, Proposition, Sequence};
use rustc_hash::FxHashMap;

use crate::config::{Method, NetConfig};

/// A sequence and the propositions of its task (in their order of first appearance in the task,
/// which is their "integer encoding" for position tokens and appended parameters).
#[derive(Clone, Copy, Debug)]
pub struct TaskContext<'a> {
    pub sequence: &'a Sequence,
    pub props: &'a [Proposition],
    /// The agent's cell, normalised ([`NetConfig::cell_origin`]), that the offsets of
    /// [`NetConfig::relative_predicates`] are taken from; `None` gives them offset 0 (networks
    /// without relative predicates ignore it).
    pub origin: Option<[f32; 2]>,
}

/// Operator tokens of formula trees.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Op {
    And = 0,
    Or = 1,
    Not = 2,
    True = 3,
    False = 4,
    Epsilon = 5,
}

pub const NUM_OPS: usize = 6;

/// Propositions of one predicate, for PlatoLTL's predicate-specific layers.
#[derive(Clone, Debug, Default)]
pub struct PropGroup {
    /// Graph nodes holding these propositions.
    pub nodes: Vec<i64>,
    /// Their parameter-embedding inputs, [`NetConfig::param_input_width`] per node: the
    /// normalised parameters, then for a relative predicate their offsets from the agent.
    pub params: Vec<f32>,
}

/// The encoding of a batch of distinct contexts.
#[derive(Clone, Debug, Default)]
pub struct Encoded {
    pub num_contexts: usize,
    /// Longest sequence, the GRU's time axis.
    pub max_len: usize,
    pub lens: Vec<usize>,

    /// Formula graph: number of nodes.
    pub num_nodes: usize,
    /// Operator nodes and their operator.
    pub op_nodes: Vec<i64>,
    pub op_ids: Vec<i64>,
    /// PlatoLTL: proposition nodes by predicate (index into [`NetConfig::predicates`]).
    pub groups: Vec<PropGroup>,
    /// Token methods: proposition nodes and their token.
    pub token_nodes: Vec<i64>,
    pub token_ids: Vec<i64>,
    /// Edges child → parent with GCN weights `1/√(dᵢdⱼ)`, `d = 1 + children`.
    pub edge_src: Vec<i64>,
    pub edge_dst: Vec<i64>,
    pub edge_w: Vec<f32>,
    /// Self-loop weight `1/d` of every node.
    pub self_w: Vec<f32>,

    /// DeepLTL: number of distinct (formula, alphabet) sets.
    pub num_sets: usize,
    /// Members: (set row, token), summed into the set.
    pub member_set: Vec<i64>,
    pub member_token: Vec<i64>,

    /// Per (context, position): the graph root (or set row) of the step's reach and avoid,
    /// positions in back-to-front order, padding 0. Length `num_contexts * max_len`.
    pub reach_index: Vec<i64>,
    pub avoid_index: Vec<i64>,
    /// Per context: the flat (context, position) index of its current step.
    pub last_index: Vec<i64>,

    /// Naive baselines and SIAMS: per context, the parameters of its propositions, one slot of
    /// [`NetConfig::param_width`] each, zero-padded to [`NetConfig::max_props`].
    pub task_params: Vec<f32>,
}

/// Extra tokens of the DeepLTL assignment vocabulary, after the proposition tokens.
pub fn deepltl_tokens(config: &NetConfig) -> (i64, i64, i64) {
    let base = config.num_tokens() as i64;
    // (empty assignment, ε, marker for assignments with several true propositions)
    (base, base + 1, base + 2)
}

struct Builder<'c> {
    config: &'c NetConfig,
    vocab: FxHashMap<&'c Proposition, i64>,
    out: Encoded,
    /// Formula trees already built, by formula and (for tokens by position) context.
    roots: FxHashMap<(BoolFormula, usize), i64>,
    children: Vec<Vec<i64>>,
}

impl<'c> Builder<'c> {
    fn token(&self, p: &Proposition, ctx: &TaskContext<'_>) -> i64 {
        let oov = self.config.num_tokens() as i64 - 1;
        if self.config.method.uses_position_tokens() {
            ctx.props
                .iter()
                .position(|q| q == p)
                .filter(|&i| i < self.config.max_props)
                .map_or(oov, |i| i as i64)
        } else {
            self.vocab.get(p).copied().unwrap_or(oov)
        }
    }

    fn new_node(&mut self) -> i64 {
        let id = self.out.num_nodes as i64;
        self.out.num_nodes += 1;
        self.children.push(Vec::new());
        id
    }

    fn op(&mut self, op: Op) -> i64 {
        let id = self.new_node();
        self.out.op_nodes.push(id);
        self.out.op_ids.push(op as i64);
        id
    }

    /// Builds (or reuses) the syntax tree of `f`; returns its root.
    fn tree(&mut self, f: &BoolFormula, ctx: &TaskContext<'_>, ctx_index: usize) -> i64 {
        // Position tokens and offsets from the agent make a tree depend on the context; plain
        // trees are shared.
        let key_ctx = if self.config.method.uses_position_tokens() || self.config.embeds_relative()
        {
            ctx_index
        } else {
            0
        };
        if let Some(&r) = self.roots.get(&(f.clone(), key_ctx)) {
            return r;
        }
        let root = match f {
            BoolFormula::True => self.op(Op::True),
            BoolFormula::False => self.op(Op::False),
            BoolFormula::Epsilon => self.op(Op::Epsilon),
            BoolFormula::Prop(p) => {
                let id = self.new_node();
                if self.config.method == Method::Plato {
                    let pred = self.config.predicates.iter().position(|s| s.name == p.name);
                    // An unknown predicate has no embedding: it stays a zero feature.
                    if let Some(g) = pred {
                        let spec = &self.config.predicates[g];
                        let group = &mut self.out.groups[g];
                        group.nodes.push(id);
                        let at = group.params.len();
                        for i in 0..spec.arity {
                            let v = p.params.get(i).copied().unwrap_or(0.0);
                            group.params.push(spec.normalise(i, v) as f32);
                        }
                        if self.config.is_relative(g) {
                            let origin = ctx.origin.unwrap_or([0.0; 2]);
                            for i in 0..spec.arity {
                                let offset =
                                    group.params[at + i] - origin.get(i).copied().unwrap_or(0.0);
                                group.params.push(offset);
                            }
                        }
                    }
                } else {
                    let t = self.token(p, ctx);
                    self.out.token_nodes.push(id);
                    self.out.token_ids.push(t);
                }
                id
            }
            BoolFormula::Not(g) => {
                let c = self.tree(g, ctx, ctx_index);
                let id = self.op(Op::Not);
                self.children[id as usize].push(c);
                id
            }
            BoolFormula::And(xs) | BoolFormula::Or(xs) => {
                let kids: Vec<i64> = xs.iter().map(|x| self.tree(x, ctx, ctx_index)).collect();
                let id = self.op(if matches!(f, BoolFormula::And(_)) {
                    Op::And
                } else {
                    Op::Or
                });
                self.children[id as usize] = kids;
                id
            }
        };
        self.roots.insert((f.clone(), key_ctx), root);
        root
    }

    /// The set row of `f` over the context's alphabet (DeepLTL).
    fn set(
        &mut self,
        f: &BoolFormula,
        ctx: &TaskContext<'_>,
        ctx_index: usize,
        alphabet: &[Proposition],
        assignments: &[Vec<usize>],
    ) -> i64 {
        if let Some(&r) = self.roots.get(&(f.clone(), ctx_index)) {
            return r;
        }
        let row = self.out.num_sets as i64;
        self.out.num_sets += 1;
        let (empty, eps, several) = deepltl_tokens(self.config);
        if f.is_epsilon() {
            self.out.member_set.push(row);
            self.out.member_token.push(eps);
        } else {
            for a in assignments {
                let holds = f.eval(&mut |p| {
                    alphabet
                        .iter()
                        .position(|q| q == p)
                        .is_some_and(|i| a.contains(&i))
                });
                if !holds {
                    continue;
                }
                if a.is_empty() {
                    self.out.member_set.push(row);
                    self.out.member_token.push(empty);
                }
                if a.len() > 1 {
                    self.out.member_set.push(row);
                    self.out.member_token.push(several);
                }
                for &i in a {
                    let t = self.token(&alphabet[i], ctx);
                    self.out.member_set.push(row);
                    self.out.member_token.push(t);
                }
            }
        }
        self.roots.insert((f.clone(), ctx_index), row);
        row
    }
}

/// All subsets of `0..n` with at most `k` elements.
fn small_subsets(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new()];
    let mut frontier = vec![Vec::new()];
    for _ in 0..k {
        let mut next = Vec::new();
        for s in &frontier {
            let start = s.last().map_or(0, |&l| l + 1);
            for i in start..n {
                let mut t: Vec<usize> = s.clone();
                t.push(i);
                next.push(t);
            }
        }
        out.extend(next.iter().cloned());
        frontier = next;
    }
    out
}

/// Encodes distinct contexts for the network of `config`.
pub fn encode(config: &NetConfig, contexts: &[TaskContext<'_>]) -> Encoded {
    let mut b = Builder {
        config,
        vocab: config
            .vocab
            .iter()
            .enumerate()
            .map(|(i, p)| (p, i as i64))
            .collect(),
        out: Encoded {
            num_contexts: contexts.len(),
            groups: vec![PropGroup::default(); config.predicates.len()],
            ..Encoded::default()
        },
        roots: FxHashMap::default(),
        children: Vec::new(),
    };
    // An empty sequence (a finished task) reads as one step (true, false).
    let done = Sequence::new(vec![proto::ReachAvoid {
        reach: BoolFormula::True,
        avoid: BoolFormula::False,
    }]);
    let seqs: Vec<&Sequence> = contexts
        .iter()
        .map(|c| {
            if c.sequence.is_empty() {
                &done
            } else {
                c.sequence
            }
        })
        .collect();
    let max_len = seqs.iter().map(|s| s.len()).max().unwrap_or(1);
    b.out.max_len = max_len;
    b.out.reach_index = vec![0; contexts.len() * max_len];
    b.out.avoid_index = vec![0; contexts.len() * max_len];
    for (ci, (ctx, seq)) in contexts.iter().zip(&seqs).enumerate() {
        let n = seq.len();
        b.out.lens.push(n);
        b.out.last_index.push((ci * max_len + n - 1) as i64);
        let (alphabet, assignments) = if config.method.uses_assignments() {
            let alphabet = seq.propositions();
            let a = small_subsets(alphabet.len(), config.max_true.min(alphabet.len()));
            (alphabet, a)
        } else {
            (Vec::new(), Vec::new())
        };
        // Back to front: position 0 holds the last step, position n-1 the current one.
        for (pos, step) in seq.steps.iter().rev().enumerate() {
            let (r, a) = if config.method.uses_assignments() {
                (
                    b.set(&step.reach, ctx, ci, &alphabet, &assignments),
                    b.set(&step.avoid, ctx, ci, &alphabet, &assignments),
                )
            } else {
                (b.tree(&step.reach, ctx, ci), b.tree(&step.avoid, ctx, ci))
            };
            b.out.reach_index[ci * max_len + pos] = r;
            b.out.avoid_index[ci * max_len + pos] = a;
        }
        if config.method.uses_position_tokens() {
            let w = config.param_width();
            let mut slots = vec![0f32; config.task_params_len()];
            for (i, p) in ctx.props.iter().take(config.max_props).enumerate() {
                let spec = config.predicates.iter().find(|s| s.name == p.name);
                for (j, &v) in p.params.iter().take(w).enumerate() {
                    slots[i * w + j] = spec.map_or(v, |s| s.normalise(j, v)) as f32;
                }
            }
            b.out.task_params.extend(slots);
        }
    }
    // GCN normalisation: d = 1 + number of children.
    let degree: Vec<f32> = b.children.iter().map(|c| 1.0 + c.len() as f32).collect();
    for (parent, kids) in b.children.iter().enumerate() {
        for &child in kids {
            b.out.edge_src.push(child);
            b.out.edge_dst.push(parent as i64);
            b.out
                .edge_w
                .push(1.0 / (degree[parent] * degree[child as usize]).sqrt());
        }
    }
    b.out.self_w = degree.iter().map(|d| 1.0 / d).collect();
    b.out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Sizes;
    use proto::{ActionSpace, ObsSpace, PredicateSpec, ReachAvoid};

    fn config(method: Method) -> NetConfig {
        NetConfig {
            vocab: vec![Proposition::instance("pos", vec![0.0, 0.0, 0.0])],
            max_props: 4,
            sizes: Sizes::tiny(),
            ..NetConfig::new(
                method,
                ObsSpace::Vector { dim: 3 },
                ActionSpace::Continuous { dim: 3 },
                vec![PredicateSpec::new("pos", 3)],
            )
        }
    }

    fn seq(steps: &[(&str, &str)]) -> Sequence {
        Sequence::new(
            steps
                .iter()
                .map(|(r, a)| ReachAvoid {
                    reach: BoolFormula::parse(r).unwrap(),
                    avoid: BoolFormula::parse(a).unwrap(),
                })
                .collect(),
        )
    }

    #[test]
    fn trees_are_shared_and_laid_out_back_to_front() {
        let s1 = seq(&[
            ("pos(1,0,0) | pos(0,1,0)", "false"),
            ("pos(0,0,1)", "!pos(1,0,0)"),
        ]);
        let s2 = seq(&[("pos(0,0,1)", "false")]);
        let props: Vec<Proposition> = s1.propositions();
        let ctxs = [
            TaskContext {
                sequence: &s1,
                props: &props,
                origin: None,
            },
            TaskContext {
                sequence: &s2,
                props: &props,
                origin: None,
            },
        ];
        let e = encode(&config(Method::Plato), &ctxs);
        assert_eq!(e.max_len, 2);
        assert_eq!(e.lens, vec![2, 1]);
        // Nodes: Or(p1, p2), False, p3 (shared), Not(p1) -> p1, p2, or, false, p3, not = 6.
        assert_eq!(e.num_nodes, 6);
        assert_eq!(e.groups[0].nodes.len(), 3);
        // Position 0 of context 0 is its last step (reach pos(0,0,1)), the same root as s2's.
        assert_eq!(e.reach_index[0], e.reach_index[2]);
        assert_eq!(e.last_index, vec![1, 2]);
        // Edges: the Or node's two children, weighted 1/sqrt(3·1), and the Not's child,
        // weighted 1/sqrt(2·1).
        assert_eq!(e.edge_src.len(), 3);
        let mut w: Vec<f32> = e.edge_w.clone();
        w.sort_by(f32::total_cmp);
        let (third, half) = (1.0 / 3f32.sqrt(), 1.0 / 2f32.sqrt());
        assert!(
            (w[0] - third).abs() < 1e-6
                && (w[1] - third).abs() < 1e-6
                && (w[2] - half).abs() < 1e-6
        );
    }

    #[test]
    fn assignment_sets_and_position_tokens() {
        let s = seq(&[("pos(1,0,0)", "!pos(1,0,0)")]);
        let props = vec![
            Proposition::instance("pos", vec![0.5, 0.5, 0.5]),
            Proposition::instance("pos", vec![1.0, 0.0, 0.0]),
        ];
        let ctxs = [TaskContext {
            sequence: &s,
            props: &props,
            origin: None,
        }];
        let e = encode(&config(Method::DeepltlNaive), &ctxs);
        assert_eq!(e.num_sets, 2);
        // reach: {p} -> its position token 1; avoid: the empty assignment only.
        let (empty, _, _) = deepltl_tokens(&config(Method::DeepltlNaive));
        let reach_row = e.reach_index[0];
        let members: Vec<i64> = e
            .member_set
            .iter()
            .zip(&e.member_token)
            .filter(|(s, _)| **s == reach_row)
            .map(|(_, t)| *t)
            .collect();
        assert_eq!(members, vec![1]);
        let avoid_row = e.avoid_index[0];
        assert!(
            e.member_set
                .iter()
                .zip(&e.member_token)
                .any(|(s, t)| *s == avoid_row && *t == empty)
        );
        assert_eq!(
            e.task_params,
            vec![0.5, 0.5, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        );
        assert_eq!(small_subsets(3, 2).len(), 1 + 3 + 3);
    }
}
