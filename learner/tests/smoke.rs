//! A short training on a tiny task: XYZEnv's first curriculum stage (reach one position) with
//! small networks and 60-step episodes. The value loss falls when the learner fits a fixed batch, and the success
//! rate rises over training (a random policy rarely reaches a goal within 60 steps).

mod common;

use actor::EnvKind;
use common::{Scratch, serial, small_xyz, xyz_run};
use learner::TrainConfig;
use learner::embedded::train;
use policy::Method;

fn tiny_config(updates: u64) -> TrainConfig {
    let mut c = small_xyz(32, 64, updates);
    c.ppo.epochs = 4;
    c.ppo.minibatch_size = 256;
    c.ppo.learning_rate = 3e-3;
    c.ppo.max_episode_length = 60;
    c.ppo.gamma = 0.98;
    c
}

#[test]
fn success_rises_on_a_tiny_task() {
    let _serial = serial();
    let out = Scratch::new("smoke");
    let summary = train(&xyz_run(out.path(), 3, tiny_config(150), false)).expect("training runs");
    let h = &summary.history;
    assert_eq!(h.len(), 150);
    let rate = |rows: &[learner::metrics::Row]| {
        let (s, n) = rows.iter().fold((0.0, 0usize), |(s, n), r| {
            (s + r.success_rate * r.episodes as f64, n + r.episodes)
        });
        s / n.max(1) as f64
    };
    let early = rate(&h[..20]);
    let late = rate(&h[h.len() - 20..]);
    assert!(
        late > early + 0.2 && late > 0.4,
        "success {early:.2} early, {late:.2} late"
    );
    // The run left its artefacts.
    for f in [
        "metrics.csv",
        "final.safetensors",
        "net.json",
        "run.json",
        "curves.png",
    ] {
        assert!(out.join(f).exists(), "missing {f}");
    }
}

#[test]
fn value_loss_falls_on_a_fixed_batch() {
    let _serial = serial();
    use actor::collector::Collector;
    use actor::{Curriculum, EnvConfig};
    let c = tiny_config(1);
    let net = learner::setup::net_config(EnvKind::Xyz, Method::Plato, false);
    let mut collector = Collector::new(
        &EnvConfig::new(EnvKind::Xyz),
        Curriculum::paper(EnvKind::Xyz, 1),
        net.clone(),
        32,
        5,
        0,
    );
    let batch = collector.collect(64);
    let mut ppo = learner::Ppo::new(c.ppo, net, 9);
    let first = ppo.update(std::slice::from_ref(&batch));
    let mut last = first.clone();
    for _ in 0..15 {
        last = ppo.update(std::slice::from_ref(&batch));
    }
    assert!(
        last.value_loss < 0.5 * first.value_loss,
        "value loss {} -> {}",
        first.value_loss,
        last.value_loss
    );
    assert_eq!(last.version, 16);
}
