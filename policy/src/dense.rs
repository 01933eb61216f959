//! The actors' forward pass for networks whose observation embedding is an MLP (XYZEnv,
//! XYXYEnv): each layer one f32 matrix product (matrixmultiply's sgemm) into an output that
//! already holds the bias, with the activation applied in place, and no tensors, allocations per
//! op or autodiff graph in between. The batch is cut into row blocks that run the whole network
//! on rayon's threads, so a row's numbers never depend on the batch size or the thread count.
//!
//! Inference only: the learner trains the burn [`ActorCritic`], and [`crate::inference`] takes a
//! [`DensePolicy`] copy of it at every weights load, falling back to burn for the grid and
//! LiDAR CNNs. `tests/dense.rs` checks it against burn's forward for every method.

use burn::nn::Linear;
use rayon::prelude::*;

use crate::config::squashed_std;
use crate::layers::{Mlp, to_vec};
use crate::model::ActorCritic;

/// Most rows per block: past this a block gains nothing from sgemm's packing.
const BLOCK_ROWS: usize = 256;
/// Fewest rows per block: below this the per-block packing of the weights costs more than a
/// second thread saves.
const MIN_BLOCK_ROWS: usize = 32;

/// One linear layer, `y = x W + b`, with `W` row-major `[d_in, d_out]` as burn stores it.
#[derive(Clone, Debug)]
struct Layer {
    weight: Vec<f32>,
    bias: Vec<f32>,
    d_in: usize,
    d_out: usize,
}

impl Layer {
    fn from_linear(l: &Linear) -> Self {
        let [d_in, d_out] = l.weight.val().dims();
        let weight = to_vec(l.weight.val());
        let bias = l
            .bias
            .as_ref()
            .map(|b| to_vec(b.val()))
            .unwrap_or_else(|| vec![0.0; d_out]);
        Layer {
            weight,
            bias,
            d_in,
            d_out,
        }
    }

    /// `out = x W + b` for the `rows` rows of `x` (`rows × d_in`); `out` is resized.
    fn apply(&self, x: &[f32], rows: usize, out: &mut Vec<f32>) {
        debug_assert_eq!(x.len(), rows * self.d_in);
        out.clear();
        for _ in 0..rows {
            out.extend_from_slice(&self.bias);
        }
        if rows == 0 || self.d_in == 0 || self.d_out == 0 {
            return;
        }
        // SAFETY: the slices hold exactly `rows × d_in`, `d_in × d_out` and `rows × d_out`
        // row-major values (checked above and by construction), which are the extents and
        // strides passed; `out` does not alias `x` or the weights.
        unsafe {
            matrixmultiply::sgemm(
                rows,
                self.d_in,
                self.d_out,
                1.0,
                x.as_ptr(),
                self.d_in as isize,
                1,
                self.weight.as_ptr(),
                self.d_out as isize,
                1,
                1.0,
                out.as_mut_ptr(),
                self.d_out as isize,
                1,
            );
        }
    }
}

/// ReLU layers as [`Mlp`] runs them.
#[derive(Clone, Debug)]
struct Stack {
    layers: Vec<Layer>,
    relu_out: bool,
}

impl Stack {
    fn from_mlp(m: &Mlp) -> Self {
        Stack {
            layers: m.layers.iter().map(Layer::from_linear).collect(),
            relu_out: m.relu_out,
        }
    }

    /// Runs the layers on `x` (`rows × d_in`); the result is left in `x`.
    fn apply(&self, x: &mut Vec<f32>, rows: usize, scratch: &mut Vec<f32>) {
        let n = self.layers.len();
        for (i, l) in self.layers.iter().enumerate() {
            l.apply(x, rows, scratch);
            if i + 1 < n || self.relu_out {
                scratch.iter_mut().for_each(|v| *v = v.max(0.0));
            }
            std::mem::swap(x, scratch);
        }
    }
}

/// What the network gives for a batch, as flat row-major values (see
/// [`crate::model::PolicyOutput`] for each field's meaning).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DenseOutput {
    pub head: Vec<f32>,
    pub std: Option<Vec<f32>>,
    pub eps_logit: Option<Vec<f32>>,
    pub value: Vec<f32>,
}

/// An inference copy of an [`ActorCritic`] with an MLP observation embedding.
#[derive(Clone, Debug)]
pub struct DensePolicy {
    observation: Stack,
    film: Option<Stack>,
    actor: Stack,
    critic: Stack,
    head: Layer,
    /// The bounded head's layer, `softplus(tanh(·))`.
    std_head: Option<Layer>,
    /// The state-independent deviations, `exp(log_std)`.
    std: Option<Vec<f32>>,
    /// The per-state log deviation's layer, squashed into the range by `tanh`.
    log_std_head: Option<Layer>,
    eps_head: Option<Layer>,
    /// Continuous actions (a deviation and an ε logit come with the mean).
    continuous: bool,
    /// Continuous actions: the mean goes through `tanh` ([`crate::MeanHead::Tanh`]).
    tanh_mean: bool,
    obs_dim: usize,
    seq_dim: usize,
    params_dim: usize,
}

impl DensePolicy {
    /// The copy of `model`, or `None` where its observation embedding is not an MLP.
    pub fn from_model(model: &ActorCritic) -> Option<Self> {
        let mlp = model.observation.mlp.as_ref()?;
        let observation = Stack::from_mlp(mlp);
        let film = model.film.as_ref().map(Stack::from_mlp);
        let actor = Stack::from_mlp(&model.actor);
        let critic = Stack::from_mlp(&model.critic);
        let joint = actor.layers.first()?.d_in;
        let obs_out = observation.layers.last()?.d_out;
        let obs_in = observation.layers.first()?.d_in;
        let params_dim = match &film {
            Some(f) => f.layers.first()?.d_in,
            None => 0,
        };
        let std = model
            .log_std
            .as_ref()
            .map(|p| to_vec(p.val()).into_iter().map(f32::exp).collect());
        let continuous = model.eps_head.is_some();
        Some(DensePolicy {
            observation,
            film,
            actor,
            critic,
            head: Layer::from_linear(&model.head),
            std_head: model.std_head.as_ref().map(Layer::from_linear),
            std,
            log_std_head: model.log_std_head.as_ref().map(Layer::from_linear),
            eps_head: model.eps_head.as_ref().map(Layer::from_linear),
            continuous,
            tanh_mean: !model.linear_mean,
            obs_dim: obs_in,
            seq_dim: joint.checked_sub(obs_out)?,
            params_dim,
        })
    }

    /// The width of the observation MLP's input: the observation, then the appended task
    /// parameters where the method appends them.
    pub fn input_len(&self) -> usize {
        self.obs_dim
    }

    /// Runs `b` samples: `input` `b × input_len()` (observation and appended parameters), `seq`
    /// `b × gru` (the sequence embeddings), `params` `b × task parameters` for SIAMS's FiLM.
    pub fn forward(&self, input: &[f32], seq: &[f32], params: &[f32], b: usize) -> DenseOutput {
        // At least one block per thread where the batch allows.
        let rows = b
            .div_ceil(rayon::current_num_threads())
            .clamp(MIN_BLOCK_ROWS, BLOCK_ROWS);
        let blocks: Vec<DenseOutput> = (0..b.div_ceil(rows))
            .into_par_iter()
            .map(|k| {
                let (lo, hi) = (k * rows, ((k + 1) * rows).min(b));
                self.forward_block(
                    &input[lo * self.obs_dim..hi * self.obs_dim],
                    &seq[lo * self.seq_dim..hi * self.seq_dim],
                    &params[lo * self.params_dim..(hi * self.params_dim).min(params.len())],
                    hi - lo,
                )
            })
            .collect();
        let mut out = DenseOutput {
            std: self.continuous.then(Vec::new),
            eps_logit: self.continuous.then(Vec::new),
            ..DenseOutput::default()
        };
        for block in blocks {
            out.head.extend(block.head);
            out.value.extend(block.value);
            if let (Some(all), Some(part)) = (&mut out.std, block.std) {
                all.extend(part);
            }
            if let (Some(all), Some(part)) = (&mut out.eps_logit, block.eps_logit) {
                all.extend(part);
            }
        }
        out
    }

    fn forward_block(
        &self,
        input: &[f32],
        seq: &[f32],
        params: &[f32],
        rows: usize,
    ) -> DenseOutput {
        let mut scratch = Vec::new();
        let mut o = input.to_vec();
        self.observation.apply(&mut o, rows, &mut scratch);
        let d = o.len() / rows.max(1);
        if let Some(film) = &self.film {
            // o ← o · (1 + γ) + β, with [γ, β] = film(params).
            let mut gb = params.to_vec();
            film.apply(&mut gb, rows, &mut scratch);
            for r in 0..rows {
                let (gamma, beta) = gb[r * 2 * d..(r + 1) * 2 * d].split_at(d);
                for ((v, g), bt) in o[r * d..(r + 1) * d].iter_mut().zip(gamma).zip(beta) {
                    *v = *v * (g + 1.0) + bt;
                }
            }
        }
        // x = [o, seq] per row
        let mut x = Vec::with_capacity(rows * (d + self.seq_dim));
        for r in 0..rows {
            x.extend_from_slice(&o[r * d..(r + 1) * d]);
            x.extend_from_slice(&seq[r * self.seq_dim..(r + 1) * self.seq_dim]);
        }
        let mut value = x.clone();
        self.critic.apply(&mut value, rows, &mut scratch);
        let mut h = x;
        self.actor.apply(&mut h, rows, &mut scratch);
        let mut head = Vec::new();
        self.head.apply(&h, rows, &mut head);
        if !self.continuous {
            return DenseOutput {
                head,
                std: None,
                eps_logit: None,
                value,
            };
        }
        if self.tanh_mean {
            head.iter_mut().for_each(|v| *v = v.tanh());
        }
        let dim = self.head.d_out;
        let std = match (&self.std_head, &self.std, &self.log_std_head) {
            (Some(l), _, _) => {
                let mut s = Vec::new();
                l.apply(&h, rows, &mut s);
                // softplus(tanh(·)), as burn's `softplus(·, 1)`: ln(1 + eˣ)
                s.iter_mut().for_each(|v| *v = v.tanh().exp().ln_1p());
                s
            }
            (None, Some(std), _) => std.iter().copied().cycle().take(rows * dim).collect(),
            (None, None, Some(l)) => {
                let mut s = Vec::new();
                l.apply(&h, rows, &mut s);
                s.iter_mut().for_each(|v| *v = squashed_std(*v));
                s
            }
            (None, None, None) => Vec::new(),
        };
        let mut eps = Vec::new();
        if let Some(l) = &self.eps_head {
            l.apply(&h, rows, &mut eps);
        }
        DenseOutput {
            head,
            std: Some(std),
            eps_logit: Some(eps),
            value,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One layer against a direct f64 sum, on a shape with partial sgemm tiles.
    #[test]
    fn a_layer_is_its_matrix_product_plus_bias() {
        let (d_in, d_out, rows) = (7, 5, 3);
        let weight: Vec<f32> = (0..d_in * d_out).map(|i| (i as f32 * 0.37).sin()).collect();
        let bias: Vec<f32> = (0..d_out).map(|i| i as f32 * 0.1 - 0.2).collect();
        let x: Vec<f32> = (0..rows * d_in).map(|i| (i as f32 * 0.71).cos()).collect();
        let l = Layer {
            weight: weight.clone(),
            bias: bias.clone(),
            d_in,
            d_out,
        };
        let mut out = Vec::new();
        l.apply(&x, rows, &mut out);
        for r in 0..rows {
            for j in 0..d_out {
                let want: f64 = bias[j] as f64
                    + (0..d_in)
                        .map(|k| x[r * d_in + k] as f64 * weight[k * d_out + j] as f64)
                        .sum::<f64>();
                let got = out[r * d_out + j] as f64;
                assert!(
                    (want - got).abs() < 1e-5,
                    "({r}, {j}): {got} against {want}"
                );
            }
        }
    }
}
