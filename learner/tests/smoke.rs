//! A short training on a tiny task: XYZEnv's first curriculum stage (reach one position) with
//! small networks and 60-step episodes. The value loss falls when the learner fits a fixed batch, and the success
//! rate rises over training (a random policy rarely reaches a goal within 60 steps).

use actor::{EnvKind, PropSetKind};
use learner::TrainConfig;
use learner::embedded::{TrainOptions, train};
use policy::Method;

/// burn's CPU device has one process-wide RNG: tests that build networks run one at a time so
/// each stays deterministic.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn tiny_config(updates: u64) -> TrainConfig {
    let mut c = TrainConfig::paper("xyz");
    c.paper_networks = false;
    c.checkpoint_every = 0;
    c.ppo.num_envs = 32;
    c.ppo.num_steps = 64;
    c.ppo.epochs = 4;
    c.ppo.minibatch_size = 256;
    c.ppo.learning_rate = 3e-3;
    c.ppo.max_episode_length = 60;
    c.ppo.gamma = 0.98;
    c.ppo.total_steps = updates * 32 * 64;
    c
}

#[test]
fn success_rises_on_a_tiny_task() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let out = std::env::temp_dir().join(format!("plato-smoke-{}", std::process::id()));
    let summary = train(&TrainOptions {
        env: EnvKind::Xyz,
        method: Method::Plato,
        seed: 3,
        out: out.clone(),
        config: tiny_config(150),
        resume: false,
        props: PropSetKind::Continuous,
        progress: false,
        eval_every: 0,
        eval_episodes: 0,
    })
    .expect("training runs");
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
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn value_loss_falls_on_a_fixed_batch() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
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
