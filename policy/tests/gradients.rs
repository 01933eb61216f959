//! Finite-difference gradient checks, in f64, for every module: embeddings (predicate tokens,
//! parameter embeddings, fusion, proposition and assignment tokens), GCN, GRU, the set network,
//! the observation modules, the heads, and the mixed distribution's log-probability and
//! entropy.
//!
//! Each check compares the directional derivative `⟨∇L, v⟩` from autodiff with the central
//! difference `(L(θ + hv) − L(θ − hv)) / 2h` for random directions `v` restricted to one
//! module's parameters. The loss is piecewise smooth (ReLU), and a unit that switches inside
//! `[θ − hv, θ + hv]` bends the difference; at the sizes here one does for a few percent of
//! seeds. So the step shrinks tenfold until two successive differences agree, which a segment
//! with a switch in it does not do, and autodiff is held to the smaller one. The weights are
//! jittered first: a layer whose units are all off for some input feeds the next one its
//! zero-initialised bias, a pre-activation of exactly 0, where the loss has no derivative.

use std::collections::HashMap;
use std::sync::Once;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param, ParamId};
use burn::prelude::*;
use burn::tensor::{FloatDType, Int, TensorData};
use policy::config::{Method, NetConfig, Sizes};
use policy::distribution::{
    continuous_entropy, continuous_log_prob, discrete_entropy, discrete_log_prob, mask_logits,
};
use policy::encode::{TaskContext, encode};
use policy::{ActorCritic, EncodedTensors};
use proto::{ActionSpace, BoolFormula, ObsSpace, PredicateSpec, Proposition, ReachAvoid, Sequence};

static F64: Once = Once::new();

fn device() -> Device {
    F64.call_once(|| {
        let mut d = policy::cpu_device();
        d.configure(FloatDType::F64)
            .expect("f64 on the flex device");
    });
    policy::cpu_device().autodiff()
}

/// Seeds each check runs at.
const SEEDS: [u64; 3] = [11, 12, 13];

/// Uniform draws in [-1, 1) from a xorshift, so inputs do not share burn's process-wide
/// random source with the checks on other test threads.
struct Xorshift(u64);

impl Xorshift {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    fn tensor(&mut self, dims: [usize; 2], dev: &Device) -> Tensor<2> {
        self.uniform(dims, -1.0, 1.0, dev)
    }

    fn uniform(&mut self, dims: [usize; 2], low: f64, high: f64, dev: &Device) -> Tensor<2> {
        let n = dims[0] * dims[1];
        let values: Vec<f64> = (0..n)
            .map(|_| low + (high - low) * (self.next() + 1.0) / 2.0)
            .collect();
        Tensor::<2>::from_data(TensorData::new(values, dims), dev)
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

fn config(method: Method, obs: ObsSpace, action: ActionSpace) -> NetConfig {
    let predicates = vec![PredicateSpec::new("pos", 3), PredicateSpec::new("rad", 1)];
    NetConfig {
        vocab: vec![
            Proposition::instance("pos", vec![0.1, 0.2, 0.3]),
            Proposition::instance("pos", vec![-0.5, 0.0, 0.5]),
            Proposition::instance("rad", vec![0.4]),
        ],
        max_props: 3,
        max_true: 2,
        sizes: Sizes::tiny(),
        ..NetConfig::new(method, obs, action, predicates)
    }
}

/// Collects parameter ids and shapes whose module path starts with `prefix`.
struct Collect {
    path: Vec<String>,
    prefix: &'static str,
    found: Vec<(ParamId, Vec<usize>)>,
}

impl ModuleVisitor for Collect {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.path.pop();
    }
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if self.path.join(".").starts_with(self.prefix) {
            self.found.push((param.id, param.val().dims().to_vec()));
        }
    }
}

/// Adds `h · v` to the parameters listed in `dirs`.
struct Shift<'a> {
    dirs: &'a HashMap<ParamId, Vec<f64>>,
    h: f64,
}

impl ModuleMapper for Shift<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let Some(v) = self.dirs.get(&param.id) else {
            return param;
        };
        let h = self.h;
        param.map(|t| {
            let dims: [usize; D] = t.dims();
            let shift =
                Tensor::<D>::from_data(TensorData::new(v.clone(), dims), &t.device()).mul_scalar(h);
            (t.detach() + shift).detach()
        })
    }
}

/// Moves every parameter by a uniform draw in `[-scale, scale)`, tracked for gradients.
struct Jitter {
    rng: Xorshift,
    scale: f64,
}

impl ModuleMapper for Jitter {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        param.map(|t| {
            let dims: [usize; D] = t.dims();
            let n: usize = dims.iter().product();
            let shift: Vec<f64> = (0..n).map(|_| self.scale * self.rng.next()).collect();
            let device = t.device();
            (t.detach() + Tensor::<D>::from_data(TensorData::new(shift, dims), &device))
                .detach()
                .require_grad()
        })
    }
}

fn scalar(t: Tensor<1>) -> f64 {
    t.into_data().convert::<f64>().try_to_vec::<f64>().unwrap()[0]
}

/// The loss: fixed random weights against every output.
fn loss(
    model: &ActorCritic,
    obs: &Tensor<2>,
    enc: &EncodedTensors,
    ctx: &Tensor<1, Int>,
    weights: &[Tensor<2>],
) -> Tensor<1> {
    let out = model.forward(obs.clone(), enc, ctx.clone());
    let mut total = (out.value.clone() * weights[0].clone().squeeze_dim(1)).sum();
    total = total + (out.head.clone().tanh() * weights[1].clone()).sum();
    if let Some(s) = out.std {
        total = total + (s * weights[2].clone()).sum();
    }
    if let Some(e) = out.eps_logit {
        total = total + (e.tanh() * weights[3].clone()).sum();
    }
    total
}

fn check(method: Method, obs: ObsSpace, action: ActionSpace, prefixes: &[&'static str]) {
    check_config(config(method, obs, action), prefixes);
}

fn check_config(cfg: NetConfig, prefixes: &[&'static str]) {
    for seed in SEEDS {
        check_seeded(&cfg, seed, prefixes);
    }
}

fn check_seeded(cfg: &NetConfig, seed: u64, prefixes: &[&'static str]) {
    let (method, obs) = (cfg.method, cfg.obs);
    let dev = device();
    let model: ActorCritic = policy::weights::build(cfg, &dev, seed).map(&mut Jitter {
        rng: Xorshift(seed ^ 0x6a09_e667_f3bc_c908),
        scale: 0.1,
    });
    let s1 = seq(&[
        ("pos(0.1,0.2,0.3) | pos(0.7,0.1,0.0)", "rad(0.4)"),
        ("EPSILON", "!pos(-0.5,0,0.5)"),
    ]);
    let s2 = seq(&[("pos(-0.5,0,0.5) & !rad(0.4)", "false")]);
    let props = s1.propositions();
    let contexts = [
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
    let enc = EncodedTensors::new(cfg, &encode(cfg, &contexts), &dev);
    let b = 4;
    let mut rng = Xorshift(0x2545f4914f6cdd1d ^ seed.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let obs_t = rng.tensor([b, obs.len()], &dev);
    let ctx = Tensor::<1, Int>::from_data(TensorData::new(vec![0i64, 1, 1, 0], [b]), &dev);
    let width = model.head.weight.val().dims()[1];
    let weights = vec![
        rng.tensor([b, 1], &dev),
        rng.tensor([b, width], &dev),
        rng.tensor([b, width], &dev),
        rng.tensor([b, 1], &dev),
    ];
    let l = loss(&model, &obs_t, &enc, &ctx, &weights);
    let grads = l.backward();
    for prefix in prefixes {
        let mut c = Collect {
            path: Vec::new(),
            prefix,
            found: Vec::new(),
        };
        model.visit(&mut c);
        assert!(
            !c.found.is_empty(),
            "{method}: no parameters under {prefix}"
        );
        let mut dirs = HashMap::new();
        let mut analytic = 0.0;
        // Gradients of the parameters, read off the original model.
        let mut grad_of: HashMap<ParamId, Vec<f64>> = HashMap::new();
        struct Grads<'a> {
            grads: &'a burn::tensor::Gradients,
            out: &'a mut HashMap<ParamId, Vec<f64>>,
        }
        impl ModuleVisitor for Grads<'_> {
            fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
                if let Some(g) = param.val().grad(self.grads) {
                    self.out.insert(
                        param.id,
                        g.into_data().convert::<f64>().try_to_vec::<f64>().unwrap(),
                    );
                }
            }
        }
        model.visit(&mut Grads {
            grads: &grads,
            out: &mut grad_of,
        });
        for (id, shape) in &c.found {
            let n: usize = shape.iter().product();
            let v: Vec<f64> = (0..n).map(|_| rng.next()).collect();
            if let Some(g) = grad_of.get(id) {
                analytic += g.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>();
            }
            dirs.insert(*id, v);
        }
        let central = |h: f64| {
            let plus = model.clone().map(&mut Shift { dirs: &dirs, h });
            let minus = model.clone().map(&mut Shift { dirs: &dirs, h: -h });
            (scalar(loss(&plus, &obs_t, &enc, &ctx, &weights))
                - scalar(loss(&minus, &obs_t, &enc, &ctx, &weights)))
                / (2.0 * h)
        };
        // Steps 1e-4 down to 1e-9: f64 rounding of the loss stays below 1e-6 of the difference
        // there; units within 1e-7 of switching turn up in about one check in 500.
        let mut differences = vec![central(1e-4)];
        let mut smooth = None;
        for h in [1e-5, 1e-6, 1e-7, 1e-8, 1e-9] {
            let (coarse, fine) = (differences[differences.len() - 1], central(h));
            differences.push(fine);
            if (coarse - fine).abs() / coarse.abs().max(fine.abs()).max(1e-3) < 1e-5 {
                smooth = Some(fine);
                break;
            }
        }
        let fd = smooth.unwrap_or_else(|| {
            panic!("{method} {prefix} seed {seed}: no step without a switch, {differences:?}")
        });
        let scale = analytic.abs().max(fd.abs()).max(1e-3);
        assert!(
            (analytic - fd).abs() / scale < 1e-4,
            "{method} {prefix} seed {seed}: autodiff {analytic} vs finite difference {fd}"
        );
        assert!(
            analytic.abs() > 1e-8,
            "{method} {prefix} seed {seed}: zero gradient, the check is vacuous"
        );
    }
}

#[test]
fn platoltl_embeddings_gcn_gru_and_heads() {
    check(
        Method::Plato,
        ObsSpace::Vector { dim: 3 },
        ActionSpace::Continuous { dim: 3 },
        &[
            "sequence.predicate_tokens",
            "sequence.param_embeddings",
            "sequence.fusions",
            "sequence.ops",
            "sequence.gcn",
            "sequence.gru",
            "observation",
            "actor",
            "head",
            "std_head",
            "eps_head",
            "critic",
        ],
    );
}

/// A PlatoLTL network over XYZ-like spaces with these actor heads.
fn continuous_heads(std_head: policy::StdHead, mean_head: policy::MeanHead) -> NetConfig {
    NetConfig {
        std_head,
        mean_head,
        ..config(
            Method::Plato,
            ObsSpace::Vector { dim: 3 },
            ActionSpace::Continuous { dim: 3 },
        )
    }
}

#[test]
fn state_independent_log_std() {
    let cfg = continuous_heads(policy::StdHead::LogStd, policy::MeanHead::Tanh);
    check_config(cfg, &["log_std", "head", "eps_head", "actor"]);
}

#[test]
fn state_dependent_log_std() {
    let cfg = continuous_heads(policy::StdHead::StateLogStd, policy::MeanHead::Tanh);
    check_config(cfg, &["log_std_head", "head", "eps_head", "actor"]);
}

#[test]
fn linear_mean() {
    let cfg = continuous_heads(policy::StdHead::LogStd, policy::MeanHead::Linear);
    check_config(cfg, &["log_std", "head", "actor"]);
}

#[test]
fn ltlgnn_tokens_and_lidar() {
    check(
        Method::Ltlgnn,
        ObsSpace::Lidar {
            bins: 8,
            channels: 5,
            proprio: 3,
        },
        ActionSpace::Continuous { dim: 2 },
        &[
            "sequence.tokens",
            "sequence.gcn",
            "sequence.gru",
            "observation.convs1d",
            "observation.proprio",
            "observation.head",
        ],
    );
}

#[test]
fn deepltl_assignment_tokens_set_network_and_grid() {
    check(
        Method::Deepltl,
        ObsSpace::Grid {
            channels: 2,
            height: 11,
            width: 11,
        },
        ActionSpace::Discrete { n: 5 },
        &[
            "sequence.tokens",
            "sequence.rho",
            "sequence.gru",
            "observation.convs2d",
            "head",
        ],
    );
}

#[test]
fn naive_baselines_and_film() {
    check(
        Method::LtlgnnNaive,
        ObsSpace::Vector { dim: 4 },
        ActionSpace::Continuous { dim: 4 },
        &["sequence.tokens", "observation"],
    );
    check(
        Method::DeepltlNaive,
        ObsSpace::Vector { dim: 4 },
        ActionSpace::Continuous { dim: 4 },
        &["sequence.rho", "observation"],
    );
    check(
        Method::Siams,
        ObsSpace::Vector { dim: 3 },
        ActionSpace::Continuous { dim: 3 },
        &["film", "observation", "sequence.gcn"],
    );
}

#[test]
fn distribution_log_prob_and_entropy() {
    let dev = device();
    let mut rng = Xorshift(0x9e37_79b9_7f4a_7c15);
    let b = 6;
    let a = 3;
    let mean = rng.uniform([b, a], -0.8, 0.8, &dev).require_grad();
    let std = rng.uniform([b, a], 0.3, 1.5, &dev).require_grad();
    let logit = rng.uniform([b, 1], -2.0, 2.0, &dev).require_grad();
    let actions = rng.uniform([b, a], -1.0, 1.0, &dev);
    let took = Tensor::<2>::from_data(
        TensorData::new(vec![0.0f64, 1.0, 0.0, 0.0, 1.0, 0.0], [b, 1]),
        &dev,
    );
    let allowed = Tensor::<2>::from_data(
        TensorData::new(vec![1.0f64, 1.0, 0.0, 1.0, 1.0, 0.0], [b, 1]),
        &dev,
    );
    let f = |m: Tensor<2>, s: Tensor<2>, l: Tensor<2>| {
        continuous_log_prob(
            m,
            s.clone(),
            l.clone(),
            actions.clone(),
            took.clone(),
            allowed.clone(),
        )
        .sum()
            + continuous_entropy(s, l, allowed.clone())
                .sum()
                .mul_scalar(0.7)
    };
    let grads = f(mean.clone(), std.clone(), logit.clone()).backward();
    let h = 1e-6;
    for (which, t) in [("mean", &mean), ("std", &std), ("logit", &logit)] {
        let g = t
            .grad(&grads)
            .unwrap()
            .into_data()
            .convert::<f64>()
            .try_to_vec::<f64>()
            .unwrap();
        let dims = t.dims();
        let n = dims[0] * dims[1];
        for i in [0, n / 2, n - 1] {
            let mut e = vec![0.0f64; n];
            e[i] = h;
            let d = Tensor::<2>::from_data(TensorData::new(e, dims), &dev);
            let shifted = |sign: f64| {
                let dd = d.clone().mul_scalar(sign);
                let (m, s, l) = match which {
                    "mean" => (
                        mean.clone().detach() + dd,
                        std.clone().detach(),
                        logit.clone().detach(),
                    ),
                    "std" => (
                        mean.clone().detach(),
                        std.clone().detach() + dd,
                        logit.clone().detach(),
                    ),
                    _ => (
                        mean.clone().detach(),
                        std.clone().detach(),
                        logit.clone().detach() + dd,
                    ),
                };
                scalar(f(m, s, l))
            };
            let fd = (shifted(1.0) - shifted(-1.0)) / (2.0 * h);
            assert!(
                (g[i] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                "{which}[{i}]: {} vs {fd}",
                g[i]
            );
        }
    }
    // Discrete: log-prob and entropy with the ε logit masked.
    let logits = rng.uniform([b, 6], -2.0, 2.0, &dev).require_grad();
    let acts =
        Tensor::<2, Int>::from_data(TensorData::new(vec![5i64, 0, 2, 5, 1, 4], [b, 1]), &dev);
    let g = |l: Tensor<2>| {
        let m = mask_logits(l, allowed.clone());
        discrete_log_prob(m.clone(), acts.clone()).sum() + discrete_entropy(m).sum()
    };
    // Samples 2 and 5 forbid ε; sample 0 took it where allowed.
    let grads = g(logits.clone()).backward();
    let gl = logits
        .grad(&grads)
        .unwrap()
        .into_data()
        .convert::<f64>()
        .try_to_vec::<f64>()
        .unwrap();
    for i in [0, 7, 17, 35] {
        let mut e = vec![0.0f64; b * 6];
        e[i] = h;
        let d = Tensor::<2>::from_data(TensorData::new(e, [b, 6]), &dev);
        let fd = (scalar(g(logits.clone().detach() + d.clone()))
            - scalar(g(logits.clone().detach() - d)))
            / (2.0 * h);
        assert!(
            (gl[i] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
            "logits[{i}]: {} vs {fd}",
            gl[i]
        );
    }
}

/// Makes every parameter require gradients again (after [`Shift`] detached some).
struct Track;

impl ModuleMapper for Track {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        param.map(|t| t.detach().require_grad())
    }
}

/// The grid CNN's gathered convolutions (patch gather + matmul) against burn's `Conv2d` on
/// FalloutWorld's 2 × 21 × 21 maps with the paper's channels: the same features and the same
/// gradients for every convolution weight and bias.
#[test]
fn gathered_grid_convolutions_equal_burn_conv2d() {
    let dev = device();
    let mut cfg = config(
        Method::Plato,
        ObsSpace::Grid {
            channels: 2,
            height: 21,
            width: 21,
        },
        ActionSpace::Discrete { n: 5 },
    );
    cfg.sizes.grid_channels = vec![16, 32, 32, 64];
    let module = policy::weights::build_seeded(&dev, 7, || {
        policy::observation::ObservationModule::new(&cfg, &dev)
    });
    // The convolutions start with zero biases; give them some so they are compared too.
    let dirs: HashMap<ParamId, Vec<f64>> = module
        .convs2d
        .iter()
        .filter_map(|c| c.bias.as_ref())
        .map(|b| {
            let n = b.val().dims()[0];
            (
                b.id,
                (0..n)
                    .map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.02)
                    .collect(),
            )
        })
        .collect();
    let module = module
        .map(&mut Shift {
            dirs: &dirs,
            h: 1.0,
        })
        .map(&mut Track);
    let b = 5;
    let mut rng = Xorshift(0x2545f4914f6cdd1d);
    let obs = rng.uniform([b, 2 * 21 * 21], 0.0, 1.0, &dev);
    let fast = module.forward(obs.clone(), None);
    let reference = module.grid_convolutions_reference(obs);
    assert_eq!(fast.dims(), reference.dims());
    assert_eq!(fast.dims(), [b, 64 * 3 * 3]);
    let w = rng.tensor(fast.dims(), &dev);
    let max_diff = scalar((fast.clone() - reference.clone()).abs().max());
    assert!(max_diff < 1e-10, "features differ by {max_diff}");
    let g_fast = (fast * w.clone()).sum().backward();
    let g_ref = (reference * w).sum().backward();
    for conv in &module.convs2d {
        let (a, r) = (
            conv.weight.grad(&g_fast).expect("weight gradient"),
            conv.weight.grad(&g_ref).expect("weight gradient"),
        );
        let scale = scalar(r.clone().abs().max().reshape([1])).max(1e-12);
        let diff = scalar((a - r).abs().max().reshape([1]));
        assert!(diff / scale < 1e-9, "weight gradients differ by {diff}");
        let bias = conv.bias.as_ref().expect("bias");
        let (a, r) = (
            bias.grad(&g_fast).expect("bias gradient"),
            bias.grad(&g_ref).expect("bias gradient"),
        );
        let diff = scalar((a - r).abs().max());
        assert!(diff < 1e-9, "bias gradients differ by {diff}");
    }
}

/// A PlatoLTL network for two-channel `h × w` grids (FalloutWorld's layout) and 5 actions.
fn grid_config(h: usize, w: usize) -> NetConfig {
    config(
        Method::Plato,
        ObsSpace::Grid {
            channels: 2,
            height: h,
            width: w,
        },
        ActionSpace::Discrete { n: 5 },
    )
}

#[test]
fn grid_coordinates_reach_the_heads_and_keep_exact_gradients() {
    let mut cfg = grid_config(11, 11);
    cfg.grid_coordinates = true;
    let plain = policy::observation::ObservationModule::new(
        &NetConfig {
            grid_coordinates: false,
            ..cfg.clone()
        },
        &device(),
    );
    let with = policy::observation::ObservationModule::new(&cfg, &device());
    assert_eq!(with.out_dim, plain.out_dim + 4, "two numbers per channel");
    check_config(
        cfg,
        &["observation.convs2d", "sequence.gru", "actor", "head"],
    );
}

#[test]
fn grid_centroids_are_each_channels_mean_cell() {
    let dev = device();
    let (h, w) = (11usize, 13usize);
    let mut cfg = grid_config(h, w);
    cfg.grid_coordinates = true;
    let module = policy::weights::build_seeded(&dev, 7, || {
        policy::observation::ObservationModule::new(&cfg, &dev)
    });
    let mut rows = Vec::new();
    let mut expected = Vec::new();
    let mut r = 0x9e3779b97f4a7c15u64;
    for (ax, ay) in [(0, 0), (w - 1, h - 1), (3, 5), (8, 0), (4, 3)] {
        let mut obs = vec![0f64; 2 * h * w];
        obs[ay * w + ax] = 1.0;
        let (mut mass, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for y in 0..h {
            for x in 0..w {
                r ^= r << 13;
                r ^= r >> 7;
                r ^= r << 17;
                // Sparse intensities, zero on most cells, as FalloutWorld's radiation.
                let v = if r.is_multiple_of(3) {
                    (r >> 40) as f64 / (1u64 << 24) as f64
                } else {
                    0.0
                };
                obs[(h + y) * w + x] = v;
                mass += v;
                sx += v * (2.0 * x as f64 / (w - 1) as f64 - 1.0);
                sy += v * (2.0 * y as f64 / (h - 1) as f64 - 1.0);
            }
        }
        expected.extend([
            2.0 * ax as f64 / (w - 1) as f64 - 1.0,
            2.0 * ay as f64 / (h - 1) as f64 - 1.0,
            sx / mass,
            sy / mass,
        ]);
        rows.extend(obs);
    }
    // An empty grid: every centroid at the centre, nothing divided by zero.
    rows.extend(vec![0f64; 2 * h * w]);
    expected.extend([0.0; 4]);
    let n = expected.len() / 4;
    let obs = Tensor::<2>::from_data(TensorData::new(rows, [n, 2 * h * w]), &dev);
    let got = module
        .grid_centroids(obs.clone())
        .into_data()
        .convert::<f64>()
        .try_to_vec::<f64>()
        .unwrap();
    for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert!(
            (g - e).abs() < 1e-5,
            "row {} value {}: {g} vs {e}",
            i / 4,
            i % 4
        );
    }
    // The observation embedding ends with them.
    let emb = module.forward(obs, None);
    let d = emb.dims()[1];
    let tail = emb
        .slice([0..n, d - 4..d])
        .into_data()
        .convert::<f64>()
        .try_to_vec::<f64>()
        .unwrap();
    assert_eq!(tail, got);
}

#[test]
fn grid_window_is_the_cells_around_the_agent_with_the_walls_marked() {
    let dev = device();
    let (h, w, r) = (11usize, 13usize, 2usize);
    let mut cfg = grid_config(h, w);
    cfg.grid_window = r;
    cfg.grid_coordinates = true;
    let module = policy::weights::build_seeded(&dev, 7, || {
        policy::observation::ObservationModule::new(&cfg, &dev)
    });
    let side = 2 * r + 1;
    let mut rows = Vec::new();
    let mut expected = Vec::new();
    let mut state = 0x2545f4914f6cdd1du64;
    let cells = [(0, 0), (w - 1, h - 1), (1, 9), (12, 0), (6, 5), (0, 10)];
    for (ax, ay) in cells {
        let mut obs = vec![0f64; 2 * h * w];
        obs[ay * w + ax] = 1.0;
        for v in obs[h * w..].iter_mut() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            *v = (state >> 11) as f64 / (1u64 << 53) as f64;
        }
        // The reference: every channel's window, then the inside flags.
        let mut want = Vec::new();
        for ch in 0..3 {
            for dy in -(r as i64)..=r as i64 {
                for dx in -(r as i64)..=r as i64 {
                    let (x, y) = (ax as i64 + dx, ay as i64 + dy);
                    let inside = x >= 0 && y >= 0 && x < w as i64 && y < h as i64;
                    want.push(match (inside, ch) {
                        (false, _) => 0.0,
                        (true, 2) => 1.0,
                        (true, _) => obs[(ch * h + y as usize) * w + x as usize],
                    });
                }
            }
        }
        rows.extend(obs);
        expected.push(want);
    }
    let n = cells.len();
    let obs = Tensor::<2>::from_data(TensorData::new(rows, [n, 2 * h * w]), &dev);
    let got = module.grid_window(obs.clone());
    assert_eq!(got.dims(), [n, 3 * side * side]);
    let got = got
        .into_data()
        .convert::<f64>()
        .try_to_vec::<f64>()
        .unwrap();
    for (i, want) in expected.iter().enumerate() {
        assert_eq!(
            &got[i * want.len()..(i + 1) * want.len()],
            &want[..],
            "agent {:?}",
            cells[i]
        );
    }
    // The embedding ends with the window, after the centroids.
    let emb = module.forward(obs, None);
    let d = emb.dims()[1];
    let k = 3 * side * side;
    let tail = emb
        .slice([0..n, d - k..d])
        .into_data()
        .convert::<f64>()
        .try_to_vec::<f64>()
        .unwrap();
    assert_eq!(tail, got);
    assert_eq!(module.out_dim, d);
    // And gradients stay exact through the joined features.
    check_config(cfg, &["observation.convs2d", "actor", "critic", "head"]);
}

/// A tensor's values in f64.
fn values<const D: usize>(t: Tensor<D>) -> Vec<f64> {
    t.into_data().convert::<f64>().try_to_vec::<f64>().unwrap()
}

/// The task FiLM of the first convolution against burn's `Conv2d` with the position term and
/// the scale and offset added by a loop; every task alike before training (the FiLM starts at
/// zero), told apart after; gradients exact through it.
#[test]
fn grid_task_film_shifts_the_first_convolution_and_keeps_exact_gradients() {
    let dev = device();
    let (h, w) = (11usize, 13usize);
    let mut cfg = grid_config(h, w);
    cfg.grid_task_film = true;
    cfg.grid_window = 1;
    let fresh = policy::weights::build_seeded(&dev, 7, || {
        policy::observation::ObservationModule::new(&cfg, &dev)
    });
    let module = fresh.clone().map(&mut Jitter {
        rng: Xorshift(0x853c_49e6_748f_ea9b),
        scale: 0.3,
    });
    let g = cfg.sizes.gru;
    let n = 5;
    let mut rng = Xorshift(0xda3e_39cb_94b9_5bdb);
    let mut rows = Vec::new();
    for i in 0..n {
        let mut obs = vec![0f64; 2 * h * w];
        obs[(3 * i + 1) % (h * w)] = 1.0;
        for v in obs[h * w..].iter_mut() {
            *v = 0.5 * (rng.next() + 1.0);
        }
        rows.extend(obs);
    }
    let obs = Tensor::<2>::from_data(TensorData::new(rows, [n, 2 * h * w]), &dev);
    let seq_rows: Vec<f64> = (0..n * g).map(|_| rng.next()).collect();
    let seq = Tensor::<2>::from_data(TensorData::new(seq_rows.clone(), [n, g]), &dev);

    // The reference: burn's first convolution, then per sample, channel and cell the position
    // term, the scale and the offset, the ReLU, and burn's other convolutions.
    let film = values(module.grid_task_film(seq.clone()).expect("task FiLM"));
    let position = values(module.task_position.as_ref().expect("position").val());
    let first = &module.convs2d[0];
    let pre = first.forward(obs.clone().reshape([n, 2, h, w]));
    let [_, c1, ho, wo] = pre.dims();
    let pre = values(pre);
    let coord = |i: usize, len: usize| 2.0 * i as f64 / (len - 1) as f64 - 1.0;
    let mut out = Vec::with_capacity(pre.len());
    for smp in 0..n {
        for j in 0..c1 {
            let (gamma, beta) = (film[smp * 2 * c1 + j], film[smp * 2 * c1 + c1 + j]);
            for oy in 0..ho {
                for ox in 0..wo {
                    let at = ((smp * c1 + j) * ho + oy) * wo + ox;
                    let (x, y) = (coord(2 * ox + 2, w), coord(2 * oy + 2, h));
                    let v = pre[at] + position[j] * x + position[c1 + j] * y;
                    out.push(((1.0 + gamma) * v + beta).max(0.0));
                }
            }
        }
    }
    let mut x = Tensor::<4>::from_data(TensorData::new(out, [n, c1, ho, wo]), &dev);
    for conv in &module.convs2d[1..] {
        x = burn::tensor::activation::relu(conv.forward(x));
    }
    let want = values(
        x.clone()
            .reshape([n, x.dims()[1..].iter().product::<usize>()]),
    );
    let k = want.len() / n;
    let emb = module.forward_with_task(obs.clone(), None, Some(seq.clone()));
    assert_eq!(emb.dims()[1], module.out_dim);
    let got = values(emb.slice([0..n, 0..k]));
    for (i, (a, b)) in got.iter().zip(&want).enumerate() {
        // The coordinates are f32 (1e-8 off in f64).
        assert!((a - b).abs() < 1e-6, "value {i}: {a} vs {b}");
    }
    assert!(want.iter().any(|&v| v > 0.0), "every unit off: vacuous");

    // A fresh module's FiLM and position weights are zero: every sequence gives the plain CNN's
    // embedding. The jittered one's differ by task.
    let other = Tensor::<2>::from_data(
        TensorData::new(seq_rows.iter().map(|v| -v).collect::<Vec<_>>(), [n, g]),
        &dev,
    );
    let emb = |module: &policy::observation::ObservationModule, seq: &Tensor<2>| {
        values(module.forward_with_task(obs.clone(), None, Some(seq.clone())))
    };
    assert_eq!(emb(&fresh, &seq), emb(&fresh, &other));
    assert_eq!(emb(&fresh, &seq), values(fresh.forward(obs.clone(), None)));
    let (a, b) = (emb(&module, &seq), emb(&module, &other));
    assert!(a.iter().zip(&b).any(|(x, y)| (x - y).abs() > 1e-6));

    check_config(
        cfg,
        &[
            "observation.task_film",
            "observation.task_position",
            "observation.convs2d",
            "sequence.gru",
        ],
    );
}
