//! The actors' fused forward ([`policy::dense`]) against burn's forward of the same weights, for
//! every method, both standard-deviation heads and both action spaces: every output within f32
//! rounding, at batch sizes that cut the row blocks unevenly, and the same numbers whatever the
//! batch a row comes in.

use burn::module::{Module, ModuleMapper, Param};
use burn::prelude::*;
use burn::tensor::TensorData;
use policy::config::{Method, NetConfig, Sizes, StdHead};
use policy::inference::InferencePolicy;
use policy::weights;
use proto::{
    ActionSpace, BoolFormula, Context, ObsSpace, PredicateSpec, Proposition, ReachAvoid, Sequence,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn config(method: Method, action: ActionSpace, std_head: StdHead) -> NetConfig {
    NetConfig {
        method,
        obs: ObsSpace::Vector { dim: 3 },
        action,
        predicates: vec![PredicateSpec::new("pos", 3)],
        vocab: (0..4)
            .map(|i| Proposition::instance("pos", vec![0.1 * i as f64, -0.2, 0.3]))
            .collect(),
        max_props: 4,
        max_true: 1,
        sizes: Sizes::tiny(),
        std_head,
        initial_std: None,
        grid_coordinates: false,
        grid_window: 0,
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
        (Method::Plato, continuous, StdHead::Bounded),
        (Method::Plato, continuous, StdHead::LogStd),
        (Method::Plato, discrete, StdHead::Bounded),
        (Method::Deepltl, continuous, StdHead::LogStd),
        (Method::Ltlgnn, continuous, StdHead::LogStd),
        (Method::DeepltlNaive, continuous, StdHead::LogStd),
        (Method::LtlgnnNaive, continuous, StdHead::Bounded),
        (Method::Siams, continuous, StdHead::LogStd),
    ];
    let ctxs = contexts(5);
    for (k, (method, action, std_head)) in cases.into_iter().enumerate() {
        let net = config(method, action, std_head);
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
            let name = format!("{method:?} {action:?} {std_head:?} batch {b}");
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
