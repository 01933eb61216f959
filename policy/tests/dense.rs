//! The actors' fused forward ([`policy::dense`]) against burn's forward of the same weights, for
//! every method, both standard-deviation heads and both action spaces: every output within f32
//! rounding, at batch sizes that cut the row blocks unevenly, and the same numbers whatever the
//! batch a row comes in.

use burn::module::{Module, ModuleMapper, Param};
use burn::prelude::*;
use burn::tensor::TensorData;
use policy::config::{MeanHead, Method, NetConfig, Sizes, StdHead};
use policy::inference::InferencePolicy;
use policy::weights;
use proto::{
    ActionSpace, BoolFormula, Context, ObsSpace, PredicateSpec, Proposition, ReachAvoid, Sequence,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn config(method: Method, action: ActionSpace, std_head: StdHead) -> NetConfig {
    NetConfig {
        vocab: (0..4)
            .map(|i| Proposition::instance("pos", vec![0.1 * i as f64, -0.2, 0.3]))
            .collect(),
        max_props: 4,
        sizes: Sizes::tiny(),
        std_head,
        ..NetConfig::new(
            method,
            ObsSpace::Vector { dim: 3 },
            action,
            vec![PredicateSpec::new("pos", 3)],
        )
    }
}

/// Every float parameter moved by a seeded uniform amount, so biases and output layers are not
/// the initialisation's zeros and small gains.
struct Jitter(ChaCha8Rng);

impl ModuleMapper for Jitter {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let rng = &mut self.0;
        param.map(|t| {
            let dims: [usize; D] = t.dims();
            let n: usize = dims.iter().product();
            let shift: Vec<f32> = (0..n).map(|_| rng.random_range(-0.5f32..0.5)).collect();
            let device = t.device();
            (t + Tensor::<D>::from_data(TensorData::new(shift, dims), &device)).detach()
        })
    }
}

fn contexts(n: usize) -> Vec<Context> {
    (0..n)
        .map(|i| {
            let props: Vec<Proposition> = (0..3)
                .map(|j| Proposition::instance("pos", vec![0.1 * (i + j) as f64, 0.5, -0.3]))
                .collect();
            let step = |r: &str, a: &str| ReachAvoid {
                reach: BoolFormula::parse(r).unwrap(),
                avoid: BoolFormula::parse(a).unwrap(),
            };
            let sequence = Sequence::new(match i % 3 {
                0 => vec![step("p0", "false")],
                1 => vec![step("p0 | p1", "p2"), step("p2", "false")],
                _ => vec![
                    step("p1", "p0"),
                    step("p0 & !p2", "false"),
                    step("p2", "p1"),
                ],
            });
            Context { sequence, props }
        })
        .collect()
}

fn policy_with_random_weights(net: &NetConfig, seed: u64) -> InferencePolicy {
    let device = policy::cpu_device();
    let model =
        weights::build(net, &device, seed).map(&mut Jitter(ChaCha8Rng::seed_from_u64(seed)));
    let bytes = weights::to_bytes(&model, net, 3).expect("weights");
    let mut p = InferencePolicy::new(net.clone(), seed);
    p.load(&bytes).expect("load");
    p
}

fn close(name: &str, got: &[f32], want: &[f32]) {
    assert_eq!(got.len(), want.len(), "{name}: lengths");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= 1e-5 * (1.0 + w.abs()),
            "{name}[{i}]: fused {g}, burn {w}"
        );
    }
}

#[test]
fn the_fused_forward_equals_burns() {
    let continuous = ActionSpace::Continuous { dim: 3 };
    let discrete = ActionSpace::Discrete { n: 4 };
    let cases = [
        (Method::Plato, continuous, StdHead::Bounded, MeanHead::Tanh),
        (Method::Plato, continuous, StdHead::LogStd, MeanHead::Tanh),
        (
            Method::Plato,
            continuous,
            StdHead::StateLogStd,
            MeanHead::Tanh,
        ),
        (Method::Plato, continuous, StdHead::LogStd, MeanHead::Linear),
        (Method::Plato, discrete, StdHead::Bounded, MeanHead::Tanh),
        (Method::Deepltl, continuous, StdHead::LogStd, MeanHead::Tanh),
        (Method::Ltlgnn, continuous, StdHead::LogStd, MeanHead::Tanh),
        (
            Method::DeepltlNaive,
            continuous,
            StdHead::LogStd,
            MeanHead::Tanh,
        ),
        (
            Method::LtlgnnNaive,
            continuous,
            StdHead::Bounded,
            MeanHead::Tanh,
        ),
        (Method::Siams, continuous, StdHead::LogStd, MeanHead::Tanh),
        (
            Method::Siams,
            continuous,
            StdHead::StateLogStd,
            MeanHead::Linear,
        ),
    ];
    let ctxs = contexts(5);
    for (k, (method, action, std_head, mean_head)) in cases.into_iter().enumerate() {
        let net = NetConfig {
            mean_head,
            ..config(method, action, std_head)
        };
        let mut p = policy_with_random_weights(&net, 40 + k as u64);
        assert!(
            p.fused(),
            "{method:?}: an MLP observation embedding runs fused"
        );
        for b in [1usize, 7, 300, 513] {
            let refs: Vec<&Context> = (0..b).map(|i| &ctxs[i % ctxs.len()]).collect();
            let obs: Vec<f32> = (0..b * 3)
                .map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0)
                .collect();
            let fused = p.outputs(&obs, &refs);
            let burn = p.forward_with_burn(&obs, &refs);
            let name = format!("{method:?} {action:?} {std_head:?} {mean_head:?} batch {b}");
            close(&format!("{name} head"), &fused.head, &burn.head);
            close(&format!("{name} value"), &fused.value, &burn.value);
            match (&fused.std, &burn.std) {
                (Some(f), Some(w)) => close(&format!("{name} std"), f, w),
                (None, None) => {}
                other => panic!("{name}: std {other:?}"),
            }
            match (&fused.eps_logit, &burn.eps_logit) {
                (Some(f), Some(w)) => close(&format!("{name} eps"), f, w),
                (None, None) => {}
                other => panic!("{name}: eps {other:?}"),
            }
            // A row's numbers do not depend on the batch it is in.
            let alone = p.outputs(&obs[b * 3 - 3..], &refs[b - 1..]);
            let per_row = fused.value.len() / b;
            assert_eq!(
                alone.value[..],
                fused.value[(b - 1) * per_row..],
                "{name}: last row alone"
            );
            let width = fused.head.len() / b;
            assert_eq!(
                alone.head[..],
                fused.head[(b - 1) * width..],
                "{name}: head"
            );
        }
    }
}

#[test]
fn the_linear_mean_is_the_tanh_means_argument() {
    let continuous = ActionSpace::Continuous { dim: 3 };
    let ctxs = contexts(3);
    let refs: Vec<&Context> = ctxs.iter().collect();
    let obs: Vec<f32> = (0..9).map(|i| (i as f32 / 4.0) - 1.0).collect();
    let tanh_net = config(Method::Plato, continuous, StdHead::LogStd);
    let linear_net = NetConfig {
        mean_head: MeanHead::Linear,
        ..tanh_net.clone()
    };
    // Same seed, same weights: only the output of the mean differs.
    let mut bounded = policy_with_random_weights(&tanh_net, 7);
    let mut linear = policy_with_random_weights(&linear_net, 7);
    for (b, l) in [
        (bounded.outputs(&obs, &refs), linear.outputs(&obs, &refs)),
        (
            bounded.forward_with_burn(&obs, &refs),
            linear.forward_with_burn(&obs, &refs),
        ),
    ] {
        let squashed: Vec<f32> = l.head.iter().map(|v| v.tanh()).collect();
        close("tanh of the linear mean", &squashed, &b.head);
        assert!(l.head.iter().any(|v| v.abs() > 1.0), "{:?}", l.head);
        close("value", &l.value, &b.value);
    }
}
