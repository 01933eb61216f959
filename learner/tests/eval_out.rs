//! `learner eval --out DIR` leaves the run directory as it was and writes its files to DIR;
//! without `--out` they go into the run.

mod common;

use common::{Scratch, small_xyz, xyz_run};

#[test]
fn eval_out_writes_elsewhere_and_leaves_the_run_alone() {
    let scratch = Scratch::new("eval-out");
    let run = scratch.join("run");
    let mut config = small_xyz(4, 16, 2);
    config.ppo.minibatch_size = 32;
    config.ppo.max_episode_length = 50;
    learner::embedded::train(&xyz_run(&run, 1, config, false)).expect("a tiny run trains");
    let listing = |dir: &std::path::Path| {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    };
    let before = listing(&run);
    let out = scratch.join("elsewhere");
    let eval = |extra: &[&std::ffi::OsStr]| {
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_learner"))
            .arg("eval")
            .arg("--run")
            .arg(&run)
            .args(["--episodes", "2", "--seed", "3"])
            .args(extra)
            .env("RAYON_NUM_THREADS", "1")
            .status()
            .expect("learner eval runs");
        assert!(status.success(), "learner eval failed: {status}");
    };
    eval(&["--out".as_ref(), out.as_os_str()]);
    assert_eq!(listing(&run), before, "the run directory changed");
    let written = listing(&out);
    assert_eq!(written, ["eval-reach_avoid.json", "eval-reach_avoid.md"]);
    let results: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("eval-reach_avoid.json")).unwrap()).unwrap();
    assert_eq!(results.as_array().map(Vec::len), Some(4), "ra3-ra6");
    // Without --out the same evaluation lands in the run, with the same results.
    eval(&[]);
    assert_eq!(
        std::fs::read(run.join("eval-reach_avoid.json")).unwrap(),
        std::fs::read(out.join("eval-reach_avoid.json")).unwrap()
    );
}
