//! Action distributions with the ε-action (after DeepLTL's public code).
//!
//! **Continuous**: a diagonal Gaussian over the action, mixed with the ε-action.
//! - `p_ε = sigmoid(ε-logit)`, clamped to `[1e-3, 1 − 1e-3]`.
//! - `log π(ε) = log p_ε`; otherwise `Σ log N(aᵢ; μᵢ, σᵢ) + log(1 − p_ε)` where ε is allowed, and
//!   the plain Gaussian where it is not.
//! - Entropy: the Gaussian entropy times `(1 − p_ε)` where ε is allowed, else the Gaussian's.
//! - Deterministic mode takes ε when `p_ε > 0.7`, else the mean.
//!
//! **Discrete**: a categorical over the actions plus ε, the ε logit masked to −∞ (here −1e9)
//! when no jump is available.
//!
//! The same formulas exist twice: on tensors for the PPO loss, and on plain `f32` slices for
//! sampling in actors, which need the log-probability of what they did. Tests check that both
//! agree.

use burn::prelude::*;
use burn::tensor::Int;
use burn::tensor::activation::{log_softmax, sigmoid};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

pub const EPS_MIN: f32 = 1e-3;
pub const EPS_DETERMINISTIC: f32 = 0.7;
const LN_2PI: f32 = 1.837_877;
const MASKED: f32 = -1e9;

/// What an actor did at one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Taken {
    /// The ε-action: take the automaton's ε-jump, do not step the environment.
    Epsilon,
    /// An environment action (continuous values are written to the caller's buffer).
    Env,
}

/// Continuous log-probabilities `[B]` of `(actions, took_eps)` under `(mean, std, eps_logit)`.
/// `took_eps` and `allowed` are 0/1 masks `[B, 1]`.
pub fn continuous_log_prob(
    mean: Tensor<2>,
    std: Tensor<2>,
    eps_logit: Tensor<2>,
    actions: Tensor<2>,
    took_eps: Tensor<2>,
    allowed: Tensor<2>,
) -> Tensor<1> {
    let p = sigmoid(eps_logit).clamp(EPS_MIN, 1.0 - EPS_MIN);
    let z = (actions - mean) / std.clone();
    let gauss = (z.powf_scalar(2.0).mul_scalar(-0.5) - std.log() - LN_2PI * 0.5).sum_dim(1);
    let not_taken = took_eps.clone().neg().add_scalar(1.0);
    let lp =
        took_eps * p.clone().log() + not_taken * (gauss + allowed * p.neg().add_scalar(1.0).log());
    lp.squeeze_dim(1)
}

/// Continuous entropies `[B]`.
pub fn continuous_entropy(std: Tensor<2>, eps_logit: Tensor<2>, allowed: Tensor<2>) -> Tensor<1> {
    let p = sigmoid(eps_logit).clamp(EPS_MIN, 1.0 - EPS_MIN);
    let gauss = std.log().add_scalar(0.5 + 0.5 * LN_2PI).sum_dim(1);
    let factor = allowed.clone() * p.neg().add_scalar(1.0) + allowed.neg().add_scalar(1.0);
    (gauss * factor).squeeze_dim(1)
}

/// Discrete logits with ε (the last column) masked where not allowed: `[B, n+1]`.
pub fn mask_logits(logits: Tensor<2>, allowed: Tensor<2>) -> Tensor<2> {
    let [b, n1] = logits.dims();
    let device = logits.device();
    let blocked = allowed.neg().add_scalar(1.0).mul_scalar(MASKED);
    let zeros = Tensor::<2>::zeros([b, n1 - 1], &device);
    logits + Tensor::cat(vec![zeros, blocked], 1)
}

/// Discrete log-probabilities `[B]` of `actions` (indices, ε = n) under masked logits.
pub fn discrete_log_prob(masked: Tensor<2>, actions: Tensor<2, Int>) -> Tensor<1> {
    log_softmax(masked, 1).gather(1, actions).squeeze_dim(1)
}

/// Discrete entropies `[B]`.
pub fn discrete_entropy(masked: Tensor<2>) -> Tensor<1> {
    let lsm = log_softmax(masked, 1);
    (lsm.clone().exp() * lsm).sum_dim(1).neg().squeeze_dim(1)
}

fn sigmoid_f(x: f32) -> f32 {
    (1.0 / (1.0 + (-x).exp())).clamp(EPS_MIN, 1.0 - EPS_MIN)
}

/// Samples a continuous action (or ε) and returns it with its log-probability. With
/// `deterministic`, takes ε when `p_ε > 0.7` and the mean otherwise.
pub fn sample_continuous(
    mean: &[f32],
    std: &[f32],
    eps_logit: f32,
    allowed: bool,
    deterministic: bool,
    rng: &mut impl Rng,
    out: &mut [f32],
) -> (Taken, f32) {
    let p = sigmoid_f(eps_logit);
    let take_eps = allowed
        && if deterministic {
            p > EPS_DETERMINISTIC
        } else {
            rng.random::<f32>() < p
        };
    if take_eps {
        out.fill(0.0);
        return (Taken::Epsilon, p.ln());
    }
    for i in 0..mean.len() {
        let n: f32 = if deterministic {
            0.0
        } else {
            StandardNormal.sample(rng)
        };
        out[i] = mean[i] + std[i] * n;
    }
    (
        Taken::Env,
        continuous_log_prob_f(mean, std, eps_logit, out, false, allowed),
    )
}

/// [`continuous_log_prob`] on one sample.
pub fn continuous_log_prob_f(
    mean: &[f32],
    std: &[f32],
    eps_logit: f32,
    action: &[f32],
    took_eps: bool,
    allowed: bool,
) -> f32 {
    let p = sigmoid_f(eps_logit);
    if took_eps {
        return p.ln();
    }
    let mut lp = 0.0;
    for i in 0..mean.len() {
        let z = (action[i] - mean[i]) / std[i];
        lp += -0.5 * z * z - std[i].ln() - 0.5 * LN_2PI;
    }
    if allowed { lp + (1.0 - p).ln() } else { lp }
}

/// Samples a discrete action (index `n` is ε) from unmasked logits `[n+1]`; returns the index
/// and its log-probability.
pub fn sample_discrete(
    logits: &[f32],
    allowed: bool,
    deterministic: bool,
    rng: &mut impl Rng,
) -> (usize, f32) {
    let n1 = logits.len();
    let masked: Vec<f32> = logits
        .iter()
        .enumerate()
        .map(|(i, &l)| {
            if i + 1 == n1 && !allowed {
                l + MASKED
            } else {
                l
            }
        })
        .collect();
    let max = masked.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
    let z: f32 = masked.iter().map(|&l| (l - max).exp()).sum();
    let log_z = max + z.ln();
    let choice = if deterministic {
        masked
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(0, |(i, _)| i)
    } else {
        let u: f32 = rng.random::<f32>() * z;
        let mut acc = 0.0;
        let mut pick = n1 - 1;
        for (i, &l) in masked.iter().enumerate() {
            acc += (l - max).exp();
            if u < acc {
                pick = i;
                break;
            }
        }
        // Never sample a masked ε through rounding.
        if pick + 1 == n1 && !allowed {
            n1 - 2
        } else {
            pick
        }
    };
    (choice, masked[choice] - log_z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layers::{floats, to_vec};
    use rand::SeedableRng;

    fn dev() -> Device {
        crate::cpu_device()
    }

    #[test]
    fn cpu_and_tensor_log_probs_agree() {
        let d = dev();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mean = [0.3f32, -0.5];
        let std = [0.4f32, 1.2];
        for (logit, allowed) in [(0.5f32, true), (-2.0, true), (1.0, false)] {
            for _ in 0..20 {
                let mut a = [0f32; 2];
                let (taken, lp) =
                    sample_continuous(&mean, &std, logit, allowed, false, &mut rng, &mut a);
                let t = continuous_log_prob(
                    floats(mean.to_vec(), [1, 2], &d),
                    floats(std.to_vec(), [1, 2], &d),
                    floats(vec![logit], [1, 1], &d),
                    floats(a.to_vec(), [1, 2], &d),
                    floats(vec![f32::from(taken == Taken::Epsilon)], [1, 1], &d),
                    floats(vec![f32::from(allowed)], [1, 1], &d),
                );
                assert!((to_vec(t)[0] - lp).abs() < 1e-4);
                if !allowed {
                    assert_eq!(taken, Taken::Env);
                }
            }
        }
        let logits = [0.1f32, 2.0, -1.0, 0.5];
        for allowed in [true, false] {
            for _ in 0..20 {
                let (i, lp) = sample_discrete(&logits, allowed, false, &mut rng);
                assert!(allowed || i < 3);
                let m = mask_logits(
                    floats(logits.to_vec(), [1, 4], &d),
                    floats(vec![f32::from(allowed)], [1, 1], &d),
                );
                let idx = Tensor::<2, Int>::from_data(
                    burn::tensor::TensorData::new(vec![i as i64], [1, 1]),
                    &d,
                );
                assert!((to_vec(discrete_log_prob(m, idx))[0] - lp).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn probabilities_normalise() {
        // ∫ over actions plus the ε mass is 1: check by Monte Carlo on the Gaussian part.
        let logit = 0.3f32;
        let p = sigmoid_f(logit);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 20_000;
        let mut eps = 0;
        for _ in 0..n {
            let mut a = [0f32; 1];
            if sample_continuous(&[0.0], &[1.0], logit, true, false, &mut rng, &mut a).0
                == Taken::Epsilon
            {
                eps += 1;
            }
        }
        assert!((eps as f32 / n as f32 - p).abs() < 0.02);
        // Deterministic mode.
        let mut a = [0f32; 1];
        assert_eq!(
            sample_continuous(&[0.2], &[1.0], 2.0, true, true, &mut rng, &mut a).0,
            Taken::Epsilon
        );
        assert_eq!(
            sample_continuous(&[0.2], &[1.0], 0.0, true, true, &mut rng, &mut a),
            (
                Taken::Env,
                continuous_log_prob_f(&[0.2], &[1.0], 0.0, &[0.2], false, true)
            )
        );
        assert_eq!(a[0], 0.2);
    }
}
