//! The in-training evaluation (the paper's evaluation curves): `reach_avoid_summary` against
//! the templates evaluated one by one, on the training and the unseen propositions.

use actor::evaluate::{EvalOptions, LocalSequences, evaluate, reach_avoid_summary};
use actor::tasks::SpecKind;
use actor::tasks::templates::templates_for;
use actor::{EnvKind, PropSetKind};
use policy::config::Method;
use policy::inference::InferencePolicy;

#[test]
fn summary_is_the_templates_mean_success_and_length_on_both_sets() {
    let net = learner::setup::net_config(EnvKind::Fallout, Method::Plato, false);
    let mut env = learner::embedded::env_config(EnvKind::Fallout, PropSetKind::Train, 1);
    env.max_steps = Some(60);
    let (episodes, seed) = (6, 11);
    let mut policy = InferencePolicy::new(net.clone(), 5);
    let summary = reach_avoid_summary(&env, &mut policy, &mut LocalSequences, episodes, seed, true)
        .expect("FalloutWorld has reach-avoid templates");

    let direct = |kind: PropSetKind| -> (f64, f64) {
        let mut env = env.clone();
        env.props.kind = kind;
        let opts = EvalOptions {
            env,
            episodes,
            parallel: episodes,
            seed,
            deterministic: false,
            trace_first: false,
            split_disjunctions: false,
        };
        let mut policy = InferencePolicy::new(net.clone(), 5);
        let results: Vec<_> = templates_for(EnvKind::Fallout)
            .filter(|t| t.kind == SpecKind::ReachAvoid)
            .map(|t| evaluate(t, &mut policy, &mut LocalSequences, &opts))
            .collect();
        assert!(!results.is_empty());
        for r in &results {
            assert_eq!(r.episodes, episodes, "{}", r.name);
            assert!(
                r.mean_steps > 0.0 && r.mean_steps <= 60.0,
                "{}: {} steps per episode with a 60-step limit",
                r.name,
                r.mean_steps
            );
            if let Some(s) = r.mean_steps_success {
                assert!(s <= 60.0);
            }
        }
        let n = results.len() as f64;
        (
            results.iter().map(|r| r.success_rate).sum::<f64>() / n,
            results.iter().map(|r| r.mean_steps).sum::<f64>() / n,
        )
    };
    let (success, length) = direct(PropSetKind::Train);
    let (unseen_success, unseen_length) = direct(PropSetKind::Unseen);
    assert_eq!((summary.success, summary.length), (success, length));
    assert_eq!(summary.unseen_success, Some(unseen_success));
    assert_eq!(summary.unseen_length, Some(unseen_length));
    summary.validate().expect("a valid summary");

    // Without `unseen`, the training figures alone, the same.
    let mut policy = InferencePolicy::new(net, 5);
    let only = reach_avoid_summary(
        &env,
        &mut policy,
        &mut LocalSequences,
        episodes,
        seed,
        false,
    )
    .unwrap();
    assert_eq!((only.success, only.length), (success, length));
    assert_eq!((only.unseen_success, only.unseen_length), (None, None));
}
