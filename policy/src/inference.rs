//! The policy as actors run it: no gradients, sequence embeddings cached per context for the
//! current weights, actions sampled on the CPU.

use burn::prelude::*;
use proto::{ActionSpace, Context};
use rand::Rng;
use rustc_hash::FxHashMap;

use crate::config::NetConfig;
use crate::dense::{DenseOutput, DensePolicy};
use crate::distribution::{Taken, sample_continuous, sample_discrete};
use crate::encode::{TaskContext, encode};
use crate::layers::{floats, to_vec};
use crate::model::ActorCritic;
use crate::sequence::EncodedTensors;
use crate::weights;

/// What the policy chose for one environment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Choice {
    pub epsilon: bool,
    pub log_prob: f32,
    pub value: f32,
}

/// A context's sequence embedding and appended task parameters.
type Embedded = (Vec<f32>, Vec<f32>);

/// An inference copy of the network.
pub struct InferencePolicy {
    pub net: NetConfig,
    model: ActorCritic,
    /// The model's fused copy for MLP observation embeddings (see [`crate::dense`]), rebuilt at
    /// every load; `None` runs burn's forward.
    dense: Option<DensePolicy>,
    device: Device,
    version: u64,
    /// Per context (and agent cell, for [`NetConfig::relative_predicates`]): the sequence
    /// embedding and the appended task parameters.
    cache: FxHashMap<Context, FxHashMap<Option<u32>, Embedded>>,
    /// Entries in `cache`, over all contexts and cells.
    cached: usize,
    /// Most contexts kept before the cache is cleared.
    cache_limit: usize,
}

impl InferencePolicy {
    /// Freshly initialised weights (version 0); `seed` fixes them.
    pub fn new(net: NetConfig, seed: u64) -> Self {
        let device = crate::cpu_device();
        let model = weights::build(&net, &device, seed);
        let dense = DensePolicy::from_model(&model);
        InferencePolicy {
            net,
            model,
            dense,
            device,
            version: 0,
            cache: FxHashMap::default(),
            cached: 0,
            cache_limit: 100_000,
        }
    }

    /// Whether the batch runs through the fused forward of [`crate::dense`] (MLP observation
    /// embeddings) rather than burn's.
    pub fn fused(&self) -> bool {
        self.dense.is_some()
    }

    pub fn version(&self) -> u64 {
        self.version
    }

    /// Loads versioned weights; clears the embedding cache.
    pub fn load(&mut self, bytes: &[u8]) -> Result<u64, weights::WeightsError> {
        self.version = weights::load(&mut self.model, bytes)?;
        self.dense = DensePolicy::from_model(&self.model);
        self.cache.clear();
        self.cached = 0;
        Ok(self.version)
    }

    /// Each proposition's embedding as the sequence module starts from it (see
    /// [`crate::sequence::SequenceModule::proposition_embeddings`]), one row per proposition.
    pub fn proposition_embeddings(
        &self,
        props: &[proto::Proposition],
    ) -> Result<Vec<Vec<f32>>, String> {
        let t = self
            .model
            .sequence
            .proposition_embeddings(&self.net, props, &self.device)?;
        let [n, d] = t.dims();
        let flat = to_vec(t);
        Ok((0..n).map(|i| flat[i * d..(i + 1) * d].to_vec()).collect())
    }

    /// Each sample's agent cell where embeddings depend on it
    /// ([`NetConfig::relative_predicates`]), else `None`.
    fn cells(&self, obs: &[f32], b: usize) -> Vec<Option<u32>> {
        let len = self.net.obs.len();
        (0..b)
            .map(|i| {
                obs.get(i * len..(i + 1) * len)
                    .and_then(|row| self.net.agent_cell(row))
            })
            .collect()
    }

    fn cached(&self, c: &Context, cell: Option<u32>) -> Option<&Embedded> {
        self.cache.get(c).and_then(|m| m.get(&cell))
    }

    /// Embeds the (context, cell) pairs not cached yet, in one batch.
    fn ensure(&mut self, contexts: &[&Context], cells: &[Option<u32>]) {
        let _time = proto::profile::span(proto::profile::Phase::SequenceEmbedding);
        let mut missing: Vec<(&Context, Option<u32>)> = Vec::new();
        for (&c, &cell) in contexts.iter().zip(cells) {
            if self.cached(c, cell).is_none() && !missing.contains(&(c, cell)) {
                missing.push((c, cell));
            }
        }
        if missing.is_empty() {
            return;
        }
        if self.cached + missing.len() > self.cache_limit {
            // Cleared, the batch's cached pairs are missing too.
            self.cache.clear();
            self.cached = 0;
            missing.clear();
            for (&c, &cell) in contexts.iter().zip(cells) {
                if !missing.contains(&(c, cell)) {
                    missing.push((c, cell));
                }
            }
        }
        let tcs: Vec<TaskContext<'_>> = missing
            .iter()
            .map(|&(c, cell)| TaskContext {
                sequence: &c.sequence,
                props: &c.props,
                origin: cell.map(|cell| self.net.cell_origin(cell)),
            })
            .collect();
        let encoded = encode(&self.net, &tcs);
        let enc = EncodedTensors::new(&self.net, &encoded, &self.device);
        let emb = to_vec(self.model.embed_sequences(&enc));
        let d = self.net.sizes.gru;
        let w = self.net.task_params_len();
        for (i, (c, cell)) in missing.into_iter().enumerate() {
            let params = if encoded.task_params.is_empty() {
                Vec::new()
            } else {
                encoded.task_params[i * w..(i + 1) * w].to_vec()
            };
            self.cache
                .entry(c.clone())
                .or_default()
                .insert(cell, (emb[i * d..(i + 1) * d].to_vec(), params));
            self.cached += 1;
        }
    }

    /// The batch's network outputs: distribution parameters and values.
    pub fn outputs(&mut self, obs: &[f32], contexts: &[&Context]) -> DenseOutput {
        let cells = self.cells(obs, contexts.len());
        self.ensure(contexts, &cells);
        let _time = proto::profile::span(proto::profile::Phase::Inference);
        let b = contexts.len();
        let d = self.net.sizes.gru;
        let w = self.net.task_params_len();
        let mut seq = Vec::with_capacity(b * d);
        let mut params = Vec::with_capacity(b * w);
        for (&c, &cell) in contexts.iter().zip(&cells) {
            let (e, p) = self
                .cached(c, cell)
                .expect("ensure embedded every (context, cell) of the batch");
            seq.extend_from_slice(e);
            params.extend_from_slice(p);
        }
        let obs_len = self.net.obs.len();
        let with_params = self.net.method.uses_position_tokens() && w > 0;
        if let Some(dense) = &self.dense {
            // The observation MLP reads the task parameters appended, FiLM reads them apart.
            let appended = with_params && dense.input_len() == obs_len + w;
            let input = if appended {
                let mut input = Vec::with_capacity(b * (obs_len + w));
                for i in 0..b {
                    input.extend_from_slice(&obs[i * obs_len..(i + 1) * obs_len]);
                    input.extend_from_slice(&params[i * w..(i + 1) * w]);
                }
                input
            } else {
                obs.to_vec()
            };
            let film_params = if with_params && !appended {
                params
            } else {
                Vec::new()
            };
            return dense.forward(&input, &seq, &film_params, b);
        }
        let obs = floats(obs.to_vec(), [b, obs_len], &self.device);
        let seq = floats(seq, [b, d], &self.device);
        let params = with_params.then(|| floats(params, [b, w], &self.device));
        let out = self.model.forward_embedded(obs, seq, params);
        DenseOutput {
            head: to_vec(out.head),
            std: out.std.map(to_vec),
            eps_logit: out.eps_logit.map(to_vec),
            value: to_vec(out.value),
        }
    }

    /// The same batch through burn's forward, for comparisons with the fused one.
    #[doc(hidden)]
    pub fn forward_with_burn(&mut self, obs: &[f32], contexts: &[&Context]) -> DenseOutput {
        let dense = self.dense.take();
        let out = self.outputs(obs, contexts);
        self.dense = dense;
        out
    }

    /// Critic values of `obs` (`B × obs_len`) under `contexts`.
    pub fn values(&mut self, obs: &[f32], contexts: &[&Context]) -> Vec<f32> {
        self.outputs(obs, contexts).value
    }

    /// Samples one action per environment into `actions` (`B × action width`; a discrete
    /// action is its index, ε leaves zeros) given whether ε is allowed.
    pub fn act(
        &mut self,
        obs: &[f32],
        contexts: &[&Context],
        allowed: &[bool],
        deterministic: bool,
        rng: &mut impl Rng,
        actions: &mut [f32],
    ) -> Vec<Choice> {
        let out = self.outputs(obs, contexts);
        let _time = proto::profile::span(proto::profile::Phase::Sampling);
        let values = out.value;
        let head = out.head;
        let b = contexts.len();
        let mut choices = Vec::with_capacity(b);
        match self.net.action {
            ActionSpace::Continuous { dim } => {
                let std = out.std.unwrap_or_default();
                let eps = out.eps_logit.unwrap_or_default();
                for i in 0..b {
                    let (taken, lp) = sample_continuous(
                        &head[i * dim..(i + 1) * dim],
                        &std[i * dim..(i + 1) * dim],
                        eps[i],
                        allowed[i],
                        deterministic,
                        rng,
                        &mut actions[i * dim..(i + 1) * dim],
                    );
                    choices.push(Choice {
                        epsilon: taken == Taken::Epsilon,
                        log_prob: lp,
                        value: values[i],
                    });
                }
            }
            ActionSpace::Discrete { n } => {
                for i in 0..b {
                    let (a, lp) = sample_discrete(
                        &head[i * (n + 1)..(i + 1) * (n + 1)],
                        allowed[i],
                        deterministic,
                        rng,
                    );
                    let epsilon = a == n;
                    actions[i] = if epsilon { 0.0 } else { a as f32 };
                    choices.push(Choice {
                        epsilon,
                        log_prob: lp,
                        value: values[i],
                    });
                }
            }
        }
        choices
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proto::{PredicateSpec, Proposition};

    /// Batched per predicate, the embeddings come back in the order asked, each the one its
    /// proposition gets alone; a nullary predicate and unknown names are handled.
    #[test]
    fn proposition_embeddings_are_per_proposition_in_order() {
        let net = crate::weights::tests::tiny(vec![
            PredicateSpec::new("loc", 2),
            PredicateSpec::new("rad", 1),
            PredicateSpec::new("goal", 0),
        ]);
        let policy = InferencePolicy::new(net, 5);
        let props = vec![
            Proposition::instance("rad", vec![0.3]),
            Proposition::instance("loc", vec![0.5, -0.25]),
            Proposition::instance("goal", vec![]),
            Proposition::instance("rad", vec![0.7]),
            Proposition::instance("loc", vec![-1.0, 1.0]),
        ];
        let all = policy.proposition_embeddings(&props).unwrap();
        assert_eq!(all.len(), props.len());
        for (p, row) in props.iter().zip(&all) {
            let alone = policy
                .proposition_embeddings(std::slice::from_ref(p))
                .unwrap();
            for (a, b) in alone[0].iter().zip(row) {
                assert!(
                    (a - b).abs() <= 1e-6 * (1.0 + a.abs()),
                    "{p}: {a} alone, {b} batched"
                );
            }
        }
        assert_ne!(all[0], all[3], "different thresholds, different embeddings");
        assert!(policy.proposition_embeddings(&[]).unwrap().is_empty());
        let err = policy
            .proposition_embeddings(&[Proposition::instance("pos", vec![0.0; 3])])
            .unwrap_err();
        assert!(err.contains("no predicate 'pos'"), "{err}");
        let err = policy
            .proposition_embeddings(&[Proposition::instance("rad", vec![0.1, 0.2])])
            .unwrap_err();
        assert!(err.contains("takes 1"), "{err}");
    }

    /// A batch that overflows the cache clears it and embeds all of its contexts again, those
    /// it had cached included, and answers as a policy whose cache never filled.
    #[test]
    fn a_full_cache_is_cleared_without_losing_the_batch() {
        let net = crate::weights::tests::tiny(vec![PredicateSpec::new("pos", 3)]);
        let contexts: Vec<Context> = (0..5)
            .map(|i| {
                let s = proto::Sequence::new(vec![proto::ReachAvoid {
                    reach: proto::BoolFormula::Prop(Proposition::instance(
                        "pos",
                        vec![0.1 * i as f64, 0.0, 0.5],
                    )),
                    avoid: proto::BoolFormula::False,
                }]);
                Context {
                    props: s.propositions(),
                    sequence: s,
                }
            })
            .collect();
        let refs: Vec<&Context> = contexts.iter().collect();
        let obs: Vec<f32> = (0..5 * 3).map(|i| i as f32 / 15.0).collect();
        let mut roomy = InferencePolicy::new(net.clone(), 3);
        let want = roomy.outputs(&obs, &refs).value;
        let mut tight = InferencePolicy::new(net, 3);
        tight.cache_limit = 4;
        // Three cached, then a batch of all five: over the limit.
        tight.outputs(&obs[..9], &refs[..3]);
        assert_eq!(tight.cached, 3);
        let got = tight.outputs(&obs, &refs).value;
        assert_eq!(got, want);
        assert_eq!(tight.cached, 5, "the batch's five, after the clear");
    }
}
