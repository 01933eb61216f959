//! A resumed run continues exactly: training 4 updates with a checkpoint after update 2, then
//! resuming a copy of that checkpoint, gives the same metrics for updates 3 and 4 and the same
//! final weights as the uninterrupted run.

use actor::{EnvKind, PropSetKind};
use learner::TrainConfig;
use learner::train::{TrainOptions, train};
use policy::Method;

fn tensors(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    let st = safetensors::SafeTensors::deserialize(bytes).unwrap();
    let mut v: Vec<(String, Vec<u8>)> = st
        .tensors()
        .into_iter()
        .map(|(n, t)| (n, t.data().to_vec()))
        .collect();
    v.sort();
    v
}

#[test]
fn resumed_run_matches_the_uninterrupted_one() {
    let base = std::env::temp_dir().join(format!("plato-resume-{}", std::process::id()));
    let (a, b) = (base.join("a"), base.join("b"));
    let mut config = TrainConfig::paper("xyz");
    config.paper_networks = false;
    config.checkpoint_every = 2;
    config.ppo.num_envs = 8;
    config.ppo.num_steps = 32;
    config.ppo.minibatch_size = 64;
    config.ppo.epochs = 2;
    config.ppo.total_steps = 4 * 8 * 32;
    let opts = |out: std::path::PathBuf, resume: bool| TrainOptions {
        env: EnvKind::Xyz,
        method: Method::Plato,
        seed: 7,
        out,
        config: config.clone(),
        resume,
        props: PropSetKind::Continuous,
        progress: false,
        eval_every: 0,
        eval_episodes: 0,
    };
    let full = train(&opts(a.clone(), false)).unwrap();
    assert_eq!(full.updates, 4);
    // The checkpoint left after update 2, as a crashed run would have left it.
    std::fs::create_dir_all(b.join("checkpoint")).unwrap();
    for f in ["weights.safetensors", "optimizer.bpk", "state.json"] {
        std::fs::copy(a.join("checkpoint").join(f), b.join("checkpoint").join(f)).unwrap();
    }
    let resumed = train(&opts(b.clone(), true)).unwrap();
    assert_eq!(resumed.updates, 4);
    let rows = |r: &learner::train::TrainSummary| -> Vec<(u64, usize, String)> {
        r.history
            .iter()
            .filter(|x| x.update > 2)
            .map(|x| {
                (
                    x.step,
                    x.episodes,
                    format!(
                        "{:.6} {:.6} {:.6}",
                        x.success_rate, x.policy_loss, x.value_loss
                    ),
                )
            })
            .collect()
    };
    assert_eq!(rows(&full), rows(&resumed));
    let wa = std::fs::read(a.join("final.safetensors")).unwrap();
    let wb = std::fs::read(b.join("final.safetensors")).unwrap();
    assert_eq!(tensors(&wa), tensors(&wb));
    std::fs::remove_dir_all(&base).ok();
}
