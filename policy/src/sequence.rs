//! Sequence modules: from reach-avoid sequences to one embedding per task context.
//!
//! - **PlatoLTL**: a proposition `f(x)` is embedded as `fusion_f(token(f) ‖ param_f(x))`, with a
//!   learnable predicate token and predicate-specific linear layers, so unseen parameters get
//!   meaningful embeddings.
//! - **LTL-GNN** and the position-token baselines: a learnable token per proposition (or per
//!   position in the task).
//! - Operators (`& | ! true false EPSILON`) get learnable embeddings; a GCN over each formula's
//!   syntax tree, edges child → parent, gives the root embedding.
//! - **DeepLTL**: a formula is its set of satisfying assignments; assignment tokens are summed and
//!   passed through the set network ρ.
//!
//! At each step the reach and avoid embeddings are concatenated, and a GRU reads the sequence
//! back to front, so its last input is the current step.

use burn::module::{Module, Param};
use burn::nn::{Gru, GruConfig, Initializer, Linear};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::{IndexingUpdateOp, Int};

use crate::config::{Method, NetConfig};
use crate::encode::{Encoded, NUM_OPS};
use crate::layers::{Mlp, floats, ints, linear};

/// The encoding of a batch, as tensors on the network's device.
pub struct EncodedTensors {
    pub num_nodes: usize,
    pub num_sets: usize,
    pub num_contexts: usize,
    pub max_len: usize,
    pub op_nodes: Tensor<1, Int>,
    pub op_ids: Tensor<1, Int>,
    pub group_nodes: Vec<Option<Tensor<1, Int>>>,
    pub group_params: Vec<Option<Tensor<2>>>,
    pub token_nodes: Option<Tensor<1, Int>>,
    pub token_ids: Option<Tensor<1, Int>>,
    pub edges: Option<(Tensor<1, Int>, Tensor<1, Int>, Tensor<2>)>,
    pub self_w: Tensor<2>,
    pub member_set: Option<Tensor<1, Int>>,
    pub member_token: Option<Tensor<1, Int>>,
    pub reach_index: Tensor<1, Int>,
    pub avoid_index: Tensor<1, Int>,
    pub last_index: Tensor<1, Int>,
    /// `[contexts, max_props × param_width]`, for the naive baselines and SIAMS.
    pub task_params: Option<Tensor<2>>,
}

impl EncodedTensors {
    pub fn new(config: &NetConfig, e: &Encoded, device: &Device) -> Self {
        let nonempty = |v: &Vec<i64>| (!v.is_empty()).then(|| ints(v.clone(), device));
        let group_nodes = e.groups.iter().map(|g| nonempty(&g.nodes)).collect();
        let group_params = e
            .groups
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let width = config.param_input_width(i);
                (!g.nodes.is_empty() && width > 0)
                    .then(|| floats(g.params.clone(), [g.nodes.len(), width], device))
            })
            .collect();
        let edges = (!e.edge_src.is_empty()).then(|| {
            (
                ints(e.edge_src.clone(), device),
                ints(e.edge_dst.clone(), device),
                floats(e.edge_w.clone(), [e.edge_w.len(), 1], device),
            )
        });
        let width = config.task_params_len();
        let task_params = (config.method.uses_position_tokens() && width > 0)
            .then(|| floats(e.task_params.clone(), [e.num_contexts, width], device));
        EncodedTensors {
            num_nodes: e.num_nodes,
            num_sets: e.num_sets,
            num_contexts: e.num_contexts,
            max_len: e.max_len,
            op_nodes: ints(e.op_nodes.clone(), device),
            op_ids: ints(e.op_ids.clone(), device),
            group_nodes,
            group_params,
            token_nodes: nonempty(&e.token_nodes),
            token_ids: nonempty(&e.token_ids),
            edges,
            self_w: if e.self_w.is_empty() {
                floats(vec![1.0], [1, 1], device)
            } else {
                floats(e.self_w.clone(), [e.self_w.len(), 1], device)
            },
            member_set: nonempty(&e.member_set),
            member_token: nonempty(&e.member_token),
            reach_index: ints(e.reach_index.clone(), device),
            avoid_index: ints(e.avoid_index.clone(), device),
            last_index: ints(e.last_index.clone(), device),
            task_params,
        }
    }
}

#[derive(Module, Debug)]
pub struct SequenceModule {
    /// PlatoLTL: predicate tokens `[predicates, 16]`.
    pub predicate_tokens: Option<Param<Tensor<2>>>,
    /// PlatoLTL: per predicate, parameters → 16.
    pub param_embeddings: Vec<Linear>,
    /// PlatoLTL: per predicate, token ‖ parameters → proposition embedding.
    pub fusions: Vec<Linear>,
    /// Token methods: proposition (or position, or assignment) tokens.
    pub tokens: Option<Param<Tensor<2>>>,
    /// Tree methods: operator embeddings `[6, proposition]`.
    pub ops: Option<Param<Tensor<2>>>,
    pub gcn: Vec<Linear>,
    /// DeepLTL's set network.
    pub rho: Option<Mlp>,
    pub gru: Gru,
    pub width: usize,
}

impl SequenceModule {
    pub fn new(config: &NetConfig, device: &Device) -> Self {
        let s = &config.sizes;
        let gain = 2f64.sqrt();
        let embed = |n: usize, d: usize| {
            Initializer::Normal {
                mean: 0.0,
                std: 1.0,
            }
            .init([n, d], device)
        };
        let plato = config.method == Method::Plato;
        let (predicate_tokens, param_embeddings, fusions) = if plato {
            (
                Some(embed(config.predicates.len().max(1), s.predicate_token)),
                (0..config.predicates.len())
                    .map(|g| {
                        linear(
                            config.param_input_width(g).max(1),
                            s.param_embedding,
                            gain,
                            device,
                        )
                    })
                    .collect(),
                config
                    .predicates
                    .iter()
                    .map(|_| {
                        linear(
                            s.predicate_token + s.param_embedding,
                            s.proposition,
                            gain,
                            device,
                        )
                    })
                    .collect(),
            )
        } else {
            (None, Vec::new(), Vec::new())
        };
        let tokens = (!plato).then(|| {
            let extra = if config.method.uses_assignments() {
                3
            } else {
                0
            };
            embed(config.num_tokens() + extra, s.proposition)
        });
        let (ops, gcn, rho, step_width) = if config.method.uses_assignments() {
            let mut sizes = vec![s.proposition];
            sizes.extend(&s.rho);
            let rho = Mlp::new(&sizes, false, gain, device);
            let w = rho.out_dim();
            (None, Vec::new(), Some(rho), w)
        } else {
            let mut sizes = vec![s.proposition];
            sizes.extend(&s.gcn_hidden);
            sizes.push(s.gcn_out);
            let gcn = sizes
                .windows(2)
                .map(|w| linear(w[0], w[1], gain, device))
                .collect();
            (Some(embed(NUM_OPS, s.proposition)), gcn, None, s.gcn_out)
        };
        let gru = GruConfig::new(2 * step_width, s.gru, true).init(device);
        SequenceModule {
            predicate_tokens,
            param_embeddings,
            fusions,
            tokens,
            ops,
            gcn,
            rho,
            gru,
            width: step_width,
        }
    }

    /// The embedding each proposition enters the formula graph with, `[props, proposition]`:
    /// PlatoLTL's `fusion_f(token(f) ‖ param_f(x))` (parameters normalised as the encoder
    /// does; a relative predicate's as seen from its own cell, offset 0); LTL-GNN's and DeepLTL's vocabulary token (the out-of-vocabulary one for a
    /// proposition outside the training set). Position tokens (the naive baselines, SIAMS)
    /// stand for places in a task, not propositions: an error.
    pub fn proposition_embeddings(
        &self,
        config: &NetConfig,
        props: &[proto::Proposition],
        device: &Device,
    ) -> Result<Tensor<2>, String> {
        if config.method.uses_position_tokens() {
            return Err(format!(
                "{:?} embeds positions in a task, not propositions: it has no proposition embeddings",
                config.method
            ));
        }
        if let Some(tokens) = &self.tokens {
            let oov = config.vocab.len() as i64;
            let ids = props
                .iter()
                .map(|p| {
                    config
                        .vocab
                        .iter()
                        .position(|q| q == p)
                        .map_or(oov, |i| i as i64)
                })
                .collect();
            return Ok(tokens.val().select(0, ints(ids, device)));
        }
        let pred = self
            .predicate_tokens
            .as_ref()
            .ok_or("the network has neither predicate nor proposition tokens")?;
        let dim = self.fusions.first().map_or(0, |f| f.weight.dims()[1]);
        // Each predicate's instances in one forward pass, as `node_features` does.
        let mut groups: Vec<(Vec<usize>, Vec<f32>)> =
            vec![(Vec::new(), Vec::new()); config.predicates.len()];
        for (i, p) in props.iter().enumerate() {
            let g = config
                .predicates
                .iter()
                .position(|s| s.name == p.name)
                .ok_or_else(|| format!("the network has no predicate '{}' (for '{p}')", p.name))?;
            let spec = &config.predicates[g];
            if p.params.len() != spec.arity {
                return Err(format!(
                    "'{p}' has {} parameters, predicate '{}' takes {}",
                    p.params.len(),
                    spec.name,
                    spec.arity
                ));
            }
            groups[g].0.push(i);
            if spec.arity == 0 {
                groups[g].1.push(0.0);
            } else {
                groups[g]
                    .1
                    .extend((0..spec.arity).map(|j| spec.normalise(j, p.params[j]) as f32));
                if config.is_relative(g) {
                    // Seen from the cell itself: offset 0.
                    groups[g].1.extend(std::iter::repeat_n(0.0, spec.arity));
                }
            }
        }
        let mut parts = Vec::new();
        let mut row_of = vec![0i64; props.len()];
        let mut next_row = 0i64;
        for (g, (members, params)) in groups.into_iter().enumerate() {
            let n = members.len();
            if n == 0 {
                continue;
            }
            let width = config.param_input_width(g).max(1);
            let pe = self.param_embeddings[g].forward(floats(params, [n, width], device));
            let tok = pred.val().select(0, ints(vec![g as i64; n], device));
            parts.push(relu(self.fusions[g].forward(Tensor::cat(vec![tok, pe], 1))));
            for i in members {
                row_of[i] = next_row;
                next_row += 1;
            }
        }
        if parts.is_empty() {
            return Ok(Tensor::<2>::zeros([0, dim], device));
        }
        // Back to the order of `props`.
        Ok(Tensor::cat(parts, 0).select(0, ints(row_of, device)))
    }

    /// Initial node features of the formula graph.
    fn node_features(&self, e: &EncodedTensors, dim: usize, device: &Device) -> Tensor<2> {
        let mut h = Tensor::<2>::zeros([e.num_nodes.max(1), dim], device);
        if let Some(ops) = &self.ops
            && e.op_nodes.dims()[0] > 0
        {
            let x = ops.val().select(0, e.op_ids.clone());
            h = h.select_assign(0, e.op_nodes.clone(), x, IndexingUpdateOp::Add);
        }
        if let (Some(tokens), Some(nodes), Some(ids)) = (&self.tokens, &e.token_nodes, &e.token_ids)
        {
            let x = tokens.val().select(0, ids.clone());
            h = h.select_assign(0, nodes.clone(), x, IndexingUpdateOp::Add);
        }
        if let Some(pred) = &self.predicate_tokens {
            for (g, nodes) in e.group_nodes.iter().enumerate() {
                let Some(nodes) = nodes else { continue };
                let n = nodes.dims()[0];
                let params = match &e.group_params[g] {
                    Some(p) => p.clone(),
                    None => Tensor::<2>::zeros([n, 1], device),
                };
                let pe = self.param_embeddings[g].forward(params);
                let tok = pred.val().select(0, ints(vec![g as i64; n], device));
                let fused = relu(self.fusions[g].forward(Tensor::cat(vec![tok, pe], 1)));
                h = h.select_assign(0, nodes.clone(), fused, IndexingUpdateOp::Add);
            }
        }
        h
    }

    /// Graph convolution (Kipf & Welling) over the formula graph, edges child → parent.
    fn gcn(&self, mut h: Tensor<2>, e: &EncodedTensors) -> Tensor<2> {
        let n = self.gcn.len();
        for (i, layer) in self.gcn.iter().enumerate() {
            let hw = layer.forward(h);
            let mut agg = hw.clone() * e.self_w.clone();
            if let Some((src, dst, w)) = &e.edges {
                let msgs = hw.select(0, src.clone()) * w.clone();
                agg = agg.select_assign(0, dst.clone(), msgs, IndexingUpdateOp::Add);
            }
            h = if i + 1 < n { relu(agg) } else { agg };
        }
        h
    }

    /// One embedding per context: `[contexts, gru]`.
    pub fn forward(&self, e: &EncodedTensors) -> Tensor<2> {
        let device = e.reach_index.device();
        let step_inputs = if let Some(rho) = &self.rho {
            let tokens = self.tokens.as_ref().map(|t| t.val());
            let dim = tokens.as_ref().map_or(1, |t| t.dims()[1]);
            let mut sets = Tensor::<2>::zeros([e.num_sets.max(1), dim], &device);
            if let (Some(t), Some(rows), Some(ids)) = (tokens, &e.member_set, &e.member_token) {
                sets = sets.select_assign(
                    0,
                    rows.clone(),
                    t.select(0, ids.clone()),
                    IndexingUpdateOp::Add,
                );
            }
            rho.forward(sets)
        } else {
            let dim = self.ops.as_ref().map_or(1, |o| o.val().dims()[1]);
            let h = self.node_features(e, dim, &device);
            self.gcn(h, e)
        };
        let reach = step_inputs.clone().select(0, e.reach_index.clone());
        let avoid = step_inputs.select(0, e.avoid_index.clone());
        let x =
            Tensor::cat(vec![reach, avoid], 1).reshape([e.num_contexts, e.max_len, 2 * self.width]);
        let hidden = self.gru.forward(x, None);
        let h = hidden.dims()[2];
        hidden
            .reshape([e.num_contexts * e.max_len, h])
            .select(0, e.last_index.clone())
    }
}
