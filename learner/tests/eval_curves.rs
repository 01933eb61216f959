//! The in-training evaluation (the paper's evaluation curves): `reach_avoid_summary` against
//! the templates evaluated one by one, on the training and the unseen propositions, with the
//! paper's planning rule and with all of ours.

use actor::evaluate::{
    Candidate, EvalOptions, EvalRules, LocalSequences, SequenceSource, evaluate,
    reach_avoid_summary,
};
use actor::tasks::Instance;
use actor::tasks::SpecKind;
use actor::tasks::templates::templates_for;
use actor::{EnvKind, PropSetKind};
use automaton_service::Ldba;
use policy::config::Method;
use policy::inference::InferencePolicy;

#[test]
fn summary_is_the_templates_mean_success_and_length_on_both_sets() {
    let net = learner::setup::net_config(EnvKind::Fallout, Method::Plato, false);
    let mut env = learner::embedded::env_config(EnvKind::Fallout, PropSetKind::Train, 1);
    env.max_steps = Some(60);
    let (episodes, seed) = (6, 11);
    let both = EvalRules {
        map_constraints: true,
        split_disjunctions: true,
        trained_reaches: true,
    };
    let paper = check(&net, &env, episodes, seed, EvalRules::default());
    let ours = check(&net, &env, episodes, seed, both);
    // The map's facts reached the automata: every FalloutWorld reach-avoid template names
    // cells and thresholds, so each instance carries more constraints.
    assert!(
        ours > paper,
        "{ours} constraints with the map's facts, {paper} without"
    );
}

/// `LocalSequences`, counting the alphabet constraints of the instances it is asked about.
struct Counting(usize);

impl SequenceSource for Counting {
    fn sequences(
        &mut self,
        instance: &Instance,
        ldba: &mut Ldba,
        state: usize,
    ) -> Result<Vec<Candidate>, String> {
        self.0 += instance.constraints.len();
        LocalSequences.sequences(instance, ldba, state)
    }
}

/// Checks the summary under `rules` against the templates evaluated one by one; returns how
/// many alphabet constraints the summary's instances carried.
fn check(
    net: &policy::NetConfig,
    env: &actor::EnvConfig,
    episodes: usize,
    seed: u64,
    rules: EvalRules,
) -> usize {
    let mut policy = InferencePolicy::new(net.clone(), 5);
    let mut counting = Counting(0);
    let summary = reach_avoid_summary(env, &mut policy, &mut counting, episodes, seed, true, rules)
        .expect("FalloutWorld has reach-avoid templates");

    let direct = |kind: PropSetKind| -> (f64, f64) {
        let mut env = env.clone();
        env.props.kind = kind;
        env.map_constraints = rules.map_constraints;
        let opts = EvalOptions {
            env,
            episodes,
            parallel: episodes,
            seed,
            deterministic: false,
            trace_first: false,
            split_disjunctions: rules.split_disjunctions,
            trained_reaches: rules.trained_reaches,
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
    let mut policy = InferencePolicy::new(net.clone(), 5);
    let only = reach_avoid_summary(
        env,
        &mut policy,
        &mut LocalSequences,
        episodes,
        seed,
        false,
        rules,
    )
    .unwrap();
    assert_eq!((only.success, only.length), (success, length));
    assert_eq!((only.unseen_success, only.unseen_length), (None, None));
    counting.0
}
