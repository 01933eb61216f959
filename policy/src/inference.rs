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

/// An inference copy of the network.
pub struct InferencePolicy {
    pub net: NetConfig,
    model: ActorCritic,
    /// The model's fused copy for MLP observation embeddings (see [`crate::dense`]), rebuilt at
    /// every load; `None` runs burn's forward.
    dense: Option<DensePolicy>,
    device: Device,
    version: u64,
    /// Per context: the sequence embedding and the appended task parameters.
    cache: FxHashMap<Context, (Vec<f32>, Vec<f32>)>,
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

    /// Embeds the contexts not cached yet, in one batch.
    fn ensure(&mut self, contexts: &[&Context]) {
        let _time = proto::profile::span(proto::profile::Phase::SequenceEmbedding);
        let mut missing: Vec<&Context> = Vec::new();
        for &c in contexts {
            if !self.cache.contains_key(c) && !missing.contains(&c) {
                missing.push(c);
            }
        }
        if missing.is_empty() {
            return;
        }
        if self.cache.len() + missing.len() > self.cache_limit {
            self.cache.clear();
        }
        let tcs: Vec<TaskContext<'_>> = missing
            .iter()
            .map(|c| TaskContext {
                sequence: &c.sequence,
                props: &c.props,
            })
            .collect();
        let encoded = encode(&self.net, &tcs);
        let enc = EncodedTensors::new(&self.net, &encoded, &self.device);
        let emb = to_vec(self.model.embed_sequences(&enc));
        let d = self.net.sizes.gru;
        let w = self.net.task_params_len();
        for (i, c) in missing.into_iter().enumerate() {
            let params = if encoded.task_params.is_empty() {
                Vec::new()
            } else {
                encoded.task_params[i * w..(i + 1) * w].to_vec()
            };
            self.cache
                .insert(c.clone(), (emb[i * d..(i + 1) * d].to_vec(), params));
        }
    }

    /// The batch's network outputs: distribution parameters and values.
    pub fn outputs(&mut self, obs: &[f32], contexts: &[&Context]) -> DenseOutput {
        self.ensure(contexts);
        let _time = proto::profile::span(proto::profile::Phase::Inference);
        let b = contexts.len();
        let d = self.net.sizes.gru;
        let w = self.net.task_params_len();
        let mut seq = Vec::with_capacity(b * d);
        let mut params = Vec::with_capacity(b * w);
        for c in contexts {
            let (e, p) = &self.cache[*c];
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
}
