//! The actor-critic: observation and sequence embeddings, concatenated, into an actor MLP and
//! a critic MLP ([512, 512], ReLU). Orthogonal initialisation with zero biases; the actor's
//! output layers use gain 0.01 and the critic's 1, as in CleanRL.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::prelude::*;
use burn::tensor::Int;
use burn::tensor::activation::{softplus, tanh};
use proto::ActionSpace;

use crate::config::squashed_log_std_inverse;
use crate::config::{LOG_STD_MAX, LOG_STD_MIN, MeanHead, Method, NetConfig, StdHead};
use crate::layers::{Mlp, linear};
use crate::observation::ObservationModule;
use crate::sequence::{EncodedTensors, SequenceModule};

/// The policy network of any method.
#[derive(Module, Debug)]
pub struct ActorCritic {
    pub sequence: SequenceModule,
    pub observation: ObservationModule,
    /// SIAMS: task parameters → FiLM scale and offset of the observation embedding.
    pub film: Option<Mlp>,
    pub actor: Mlp,
    /// Continuous: mean (through tanh unless `linear_mean`); discrete: the logits of the
    /// actions and ε.
    pub head: Linear,
    /// Continuous, [`MeanHead::Linear`]: the mean is the head's output as it is.
    pub linear_mean: bool,
    /// Continuous, [`StdHead::Bounded`]: standard deviation, `softplus(tanh(·))`.
    pub std_head: Option<Linear>,
    /// Continuous, [`StdHead::LogStd`]: the state-independent log standard deviations `[A]`.
    pub log_std: Option<Param<Tensor<1>>>,
    /// Continuous, [`StdHead::StateLogStd`]: the log standard deviation before its `tanh`
    /// squashing into [`LOG_STD_MIN`, `LOG_STD_MAX`].
    pub log_std_head: Option<Linear>,
    /// Continuous: the ε logit.
    pub eps_head: Option<Linear>,
    pub critic: Mlp,
    pub action_dim: usize,
}

/// Distribution parameters and values for a batch.
pub struct PolicyOutput {
    /// Continuous: `[B, A]`. Discrete: the unmasked logits `[B, n+1]`.
    pub head: Tensor<2>,
    /// Continuous only: `[B, A]`.
    pub std: Option<Tensor<2>>,
    /// Continuous only: `[B, 1]`.
    pub eps_logit: Option<Tensor<2>>,
    /// `[B]`
    pub value: Tensor<1>,
}

impl ActorCritic {
    pub fn new(config: &NetConfig, device: &Device) -> Self {
        let s = &config.sizes;
        let gain = 2f64.sqrt();
        let sequence = SequenceModule::new(config, device);
        let observation = ObservationModule::new(config, device);
        let obs_dim = observation.out_dim;
        let film = (config.method == Method::Siams).then(|| {
            Mlp::new(
                &[config.task_params_len().max(1), s.film_hidden, 2 * obs_dim],
                false,
                gain,
                device,
            )
        });
        let joint = obs_dim + s.gru;
        let mut sizes = vec![joint];
        sizes.extend(&s.actor_critic);
        let actor = Mlp::new(&sizes, true, gain, device);
        let critic_body = Mlp::new(&sizes, true, gain, device);
        let hidden = *sizes.last().unwrap_or(&joint);
        let mut critic = critic_body;
        critic.layers.push(linear(hidden, 1, 1.0, device));
        critic.relu_out = false;
        // By default softplus(0) = ln 2: the bounded head's deviation at initialisation.
        let start = config.initial_std.unwrap_or(std::f32::consts::LN_2).ln();
        let (head, std_head, log_std, log_std_head, eps_head, action_dim) = match config.action {
            ActionSpace::Continuous { dim } => {
                let (std_head, log_std, log_std_head) = match config.std_head {
                    StdHead::Bounded => (Some(linear(hidden, dim, 0.01, device)), None, None),
                    StdHead::LogStd => {
                        let v = Tensor::<1>::full([dim], start, device);
                        (None, Some(Param::from_tensor(v)), None)
                    }
                    StdHead::StateLogStd => {
                        let mut l = linear(hidden, dim, 0.01, device);
                        let b = Tensor::<1>::full([dim], squashed_log_std_inverse(start), device);
                        l.bias = Some(Param::from_tensor(b));
                        (None, None, Some(l))
                    }
                };
                (
                    linear(hidden, dim, 0.01, device),
                    std_head,
                    log_std,
                    log_std_head,
                    Some(linear(hidden, 1, 0.01, device)),
                    dim,
                )
            }
            ActionSpace::Discrete { n } => (
                linear(hidden, n + 1, 0.01, device),
                None,
                None,
                None,
                None,
                n,
            ),
        };
        ActorCritic {
            sequence,
            observation,
            film,
            actor,
            head,
            linear_mean: config.mean_head == MeanHead::Linear,
            std_head,
            log_std,
            log_std_head,
            eps_head,
            critic,
            action_dim,
        }
    }

    /// The sequence embedding of each context: `[contexts, gru]`.
    pub fn embed_sequences(&self, enc: &EncodedTensors) -> Tensor<2> {
        self.sequence.forward(enc)
    }

    /// Runs the network on `obs` `[B, obs_len]`, sample `i` conditioned on context
    /// `context_of[i]`.
    pub fn forward(
        &self,
        obs: Tensor<2>,
        enc: &EncodedTensors,
        context_of: Tensor<1, Int>,
    ) -> PolicyOutput {
        let seq = self.embed_sequences(enc).select(0, context_of.clone());
        self.forward_embedded(
            obs,
            seq,
            enc.task_params.clone().map(|p| p.select(0, context_of)),
        )
    }

    /// Like [`ActorCritic::forward`], with the per-sample sequence embeddings `[B, gru]` and task
    /// parameters given.
    pub fn forward_embedded(
        &self,
        obs: Tensor<2>,
        seq: Tensor<2>,
        params: Option<Tensor<2>>,
    ) -> PolicyOutput {
        let appended = if self.film.is_none() {
            params.clone()
        } else {
            None
        };
        let mut o = self
            .observation
            .forward_with_task(obs, appended, Some(seq.clone()));
        if let (Some(film), Some(p)) = (&self.film, params) {
            let d = o.dims()[1];
            let b = o.dims()[0];
            let gb = film.forward(p);
            let gamma = gb.clone().slice([0..b, 0..d]);
            let beta = gb.slice([0..b, d..2 * d]);
            o = o.clone() * gamma.add_scalar(1.0) + beta;
        }
        let x = Tensor::cat(vec![o, seq], 1);
        let h = self.actor.forward(x.clone());
        let value = self.critic.forward(x).squeeze_dim(1);
        let b = h.dims()[0];
        let std = match (&self.std_head, &self.log_std, &self.log_std_head) {
            // The paper's actor: a tanh output layer for mean and standard deviation, the
            // latter through a softplus, which bounds it to (0.31, 1.31).
            (Some(sh), _, _) => Some(softplus(tanh(sh.forward(h.clone())), 1.0)),
            (None, Some(log_std), _) => {
                Some(log_std.val().exp().unsqueeze_dim::<2>(0).repeat_dim(0, b))
            }
            (None, None, Some(lh)) => {
                let half = 0.5 * (LOG_STD_MAX - LOG_STD_MIN);
                let log_std = tanh(lh.forward(h.clone())).add_scalar(1.0).mul_scalar(half);
                Some(log_std.add_scalar(LOG_STD_MIN).exp())
            }
            (None, None, None) => None,
        };
        match (std, &self.eps_head) {
            (Some(std), Some(eh)) => PolicyOutput {
                head: match self.linear_mean {
                    true => self.head.forward(h.clone()),
                    false => tanh(self.head.forward(h.clone())),
                },
                std: Some(std),
                eps_logit: Some(eh.forward(h)),
                value,
            },
            _ => PolicyOutput {
                head: self.head.forward(h),
                std: None,
                eps_logit: None,
                value,
            },
        }
    }
}
