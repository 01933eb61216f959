//! Goal conditioning on FalloutWorld, learned from labels: the observation shows only the
//! agent's cell, so the network must read the goal `loc(x,y)` from the sequence embedding.
//! Fitting the shortest-path move on the training checkerboard by cross-entropy (no RL),
//! - PlatoLTL and LTL-GNN both learn it on training cells;
//! - PlatoLTL also moves correctly towards unseen cells (the inverse checkerboard), which
//!   LTL-GNN's out-of-vocabulary token cannot tell apart: the paper's claim, in small.
//!
//! A policy blind to the goal is right about half the time (two of four moves shorten the path
//! on average), so the thresholds below separate conditioning from guessing.

use actor::EnvKind;
use actor::env::fallout::{CELLS, SIDE};
use actor::propsets::checkerboard;
use policy::burn::optim::{AdamConfig, GradientsParams};
use policy::burn::prelude::*;
use policy::burn::tensor::{Int, TensorData};
use policy::distribution::{discrete_log_prob, mask_logits};
use policy::layers::{floats, ints, to_vec};
use policy::{ActorCritic, EncodedTensors, Method, NetConfig, TaskContext, encode, weights};
use proto::{BoolFormula, Proposition, ReachAvoid, Sequence};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// burn's CPU device has one process-wide RNG: the trainings run one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A batch of single-reach tasks `F loc(goal)` from random cells, goals drawn from `goals`.
struct Batch {
    obs: Vec<f32>,
    sequences: Vec<Sequence>,
    props: Vec<Vec<Proposition>>,
    /// The labelled move: along x first, then y (0 up, 1 down, 2 left, 3 right).
    label: Vec<i64>,
    /// Per sample, which of the five actions shorten the path.
    shortens: Vec<[bool; 5]>,
}

fn batch(n: usize, goals: &[[u8; 2]], rng: &mut ChaCha8Rng) -> Batch {
    let mut b = Batch {
        obs: vec![0.0; n * 2 * CELLS],
        sequences: Vec::with_capacity(n),
        props: Vec::with_capacity(n),
        label: Vec::with_capacity(n),
        shortens: Vec::with_capacity(n),
    };
    for i in 0..n {
        let [gx, gy] = goals[rng.random_range(0..goals.len())].map(usize::from);
        let (ax, ay) = loop {
            let (x, y) = (rng.random_range(0..SIDE), rng.random_range(0..SIDE));
            if (x, y) != (gx, gy) {
                break (x, y);
            }
        };
        b.obs[i * 2 * CELLS + ay * SIDE + ax] = 1.0;
        let shortens = [gy > ay, gy < ay, gx < ax, gx > ax, false];
        b.label.push(if gx != ax {
            if gx > ax { 3 } else { 2 }
        } else if gy > ay {
            0
        } else {
            1
        });
        b.shortens.push(shortens);
        let p = Proposition::instance("loc", vec![gx as f64, gy as f64]);
        b.sequences.push(Sequence::new(vec![ReachAvoid {
            reach: BoolFormula::Prop(p.clone()),
            avoid: BoolFormula::False,
        }]));
        b.props.push(vec![p]);
    }
    b
}

/// Masked logits (no ε) of the network on a batch.
fn logits(model: &ActorCritic, net: &NetConfig, b: &Batch, dev: &Device) -> Tensor<2> {
    let n = b.label.len();
    let contexts: Vec<TaskContext<'_>> = (0..n)
        .map(|i| TaskContext {
            sequence: &b.sequences[i],
            props: &b.props[i],
        })
        .collect();
    let enc = EncodedTensors::new(net, &encode(net, &contexts), dev);
    let out = model.forward(
        floats(b.obs.clone(), [n, 2 * CELLS], dev),
        &enc,
        ints((0..n as i64).collect(), dev),
    );
    mask_logits(out.head, Tensor::zeros([n, 1], dev))
}

/// Fraction of a batch where the most likely action shortens the path.
fn accuracy(model: &ActorCritic, net: &NetConfig, b: &Batch, dev: &Device) -> f64 {
    let l = to_vec(logits(model, net, b, dev));
    let right = b
        .shortens
        .iter()
        .enumerate()
        .filter(|(i, s)| {
            let row = &l[i * 6..i * 6 + 5];
            let best = (0..5)
                .max_by(|&x, &y| row[x].total_cmp(&row[y]))
                .unwrap_or(4);
            s[best]
        })
        .count();
    right as f64 / b.label.len() as f64
}

/// Trains `method`'s small network for `steps` minibatches on the training cells; returns its
/// accuracy on training and on unseen cells.
fn fit(method: Method, steps: usize) -> (f64, f64) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let base = Device::flex();
    base.seed(5);
    let dev = base.autodiff();
    let net = learner::setup::net_config(EnvKind::Fallout, method, false);
    let mut model = weights::build(&net, &dev);
    let mut optimizer = AdamConfig::new().init();
    let (train, unseen) = (checkerboard(0), checkerboard(1));
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for _ in 0..steps {
        let b = batch(256, &train, &mut rng);
        let n = b.label.len();
        let label = Tensor::<2, Int>::from_data(TensorData::new(b.label.clone(), [n, 1]), &dev);
        let loss = discrete_log_prob(logits(&model, &net, &b, &dev), label)
            .mean()
            .neg();
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optimizer.step(1e-3, model, grads);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    (
        accuracy(&model, &net, &batch(1024, &train, &mut rng), &dev),
        accuracy(&model, &net, &batch(1024, &unseen, &mut rng), &dev),
    )
}

#[test]
fn platoltl_moves_towards_unseen_goals() {
    let (train, unseen) = fit(Method::Plato, 500);
    eprintln!("PlatoLTL: training cells {train:.3}, unseen cells {unseen:.3}");
    assert!(train > 0.9, "training cells: {train:.3}");
    assert!(unseen > 0.85, "unseen cells: {unseen:.3}");
}

#[test]
fn ltlgnn_learns_training_goals_only() {
    let (train, unseen) = fit(Method::Ltlgnn, 500);
    eprintln!("LTL-GNN: training cells {train:.3}, unseen cells {unseen:.3}");
    assert!(train > 0.9, "training cells: {train:.3}");
    assert!(unseen < 0.8, "unseen cells: {unseen:.3}");
}
