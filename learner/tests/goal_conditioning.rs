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
use actor::propsets::checkerboard;
use learner::probe::{GoalBatch, fit_shortest_moves};
use policy::{Method, weights};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// burn's CPU device has one process-wide RNG: the trainings run one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Trains `method`'s small network for `steps` minibatches on the training cells; returns its
/// accuracy on training and on unseen cells.
fn fit(method: Method, steps: usize) -> (f64, f64) {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dev = policy::cpu_device().autodiff();
    let net = learner::setup::net_config(EnvKind::Fallout, method, false);
    let (train, unseen) = (checkerboard(0), checkerboard(1));
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let model = weights::build(&net, &dev, 5);
    let model = fit_shortest_moves(model, &net, &dev, &train, 1, steps, 256, 1e-3, &mut rng);
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    (
        GoalBatch::sample(1024, &train, &mut rng).accuracy(&model, &net, &dev),
        GoalBatch::sample(1024, &unseen, &mut rng).accuracy(&model, &net, &dev),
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
