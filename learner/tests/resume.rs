//! A resumed run continues exactly: a run of 2 updates, extended with `--resume` to 4, gives
//! the same metrics for updates 3 and 4 and the same final weights as a run of 4 updates in
//! one go (checkpoints every 2 updates, so both pass a checkpoint boundary at update 2).

mod common;

use common::{Scratch, small_xyz, xyz_run};
use learner::embedded::train;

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
    let base = Scratch::new("resume");
    let (a, b) = (base.join("a"), base.join("b"));
    let opts = |out: &std::path::Path, resume: bool, updates: u64| {
        let mut config = small_xyz(8, 32, updates);
        config.checkpoint_every = 2;
        config.ppo.minibatch_size = 64;
        config.ppo.epochs = 2;
        xyz_run(out, 7, config, resume)
    };
    let full = train(&opts(&a, false, 4)).unwrap();
    assert_eq!(full.updates, 4);
    let short = train(&opts(&b, false, 2)).unwrap();
    assert_eq!(short.updates, 2);
    let resumed = train(&opts(&b, true, 4)).unwrap();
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
}
