//! A resumed run continues exactly: a run of 2 updates, extended with `--resume` to 4, gives
//! the same metrics for updates 3 and 4 and the same final weights as a run of 4 updates in
//! one go (checkpoints every 2 updates, so both pass a checkpoint boundary at update 2).

use actor::{EnvKind, PropSetKind};
use learner::TrainConfig;
use learner::embedded::{TrainOptions, train};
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
    let opts = |out: std::path::PathBuf, resume: bool, updates: u64| TrainOptions {
        env: EnvKind::Xyz,
        method: Method::Plato,
        seed: 7,
        out,
        config: {
            let mut c = config.clone();
            c.ppo.total_steps = updates * 8 * 32;
            c
        },
        resume,
        props: PropSetKind::Continuous,
        progress: false,
        eval_every: 0,
        eval_episodes: 0,
    };
    let full = train(&opts(a.clone(), false, 4)).unwrap();
    assert_eq!(full.updates, 4);
    let short = train(&opts(b.clone(), false, 2)).unwrap();
    assert_eq!(short.updates, 2);
    let resumed = train(&opts(b.clone(), true, 4)).unwrap();
    assert_eq!(resumed.updates, 4);
    let rows = |r: &learner::embedded::TrainSummary| -> Vec<(u64, usize, String)> {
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
