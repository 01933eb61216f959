//! The `--trained-reaches` planning rule: `reaches_literal` is exactly the set of literals the
//! curriculum's sampled reaches hold, and `trained_candidates` on every state of every
//! FalloutWorld template sets aside precisely the plans with an untrained reach, keeping the
//! rest in order (or all of them where none is trained).

use std::collections::BTreeSet;

use actor::curriculum::CurriculumConfig;
use actor::curriculum::sampler::{reaches_literal, sample};
use actor::env::{AnyEnv, Env, EnvKind, EnvRng};
use actor::evaluate::{MAX_SPLIT, local_candidates, reaches_trained, trained_candidates};
use actor::tasks::templates::templates_for;
use proto::Proposition;
use rand::SeedableRng;

/// Sampling every task shape of the paper's curricula: a predicate and polarity occurs in some
/// reach exactly where `reaches_literal` says so (over the predicates the sequences name).
#[test]
fn reaches_literal_is_what_the_curricula_reach() {
    for kind in EnvKind::ALL {
        let curriculum = CurriculumConfig::paper(kind);
        let mut env = AnyEnv::by_kind(kind);
        let mut rng = EnvRng::seed_from_u64(5 + kind as u64);
        let mut seen: BTreeSet<(String, bool)> = BTreeSet::new();
        let mut named: Vec<Proposition> = Vec::new();
        let mut sampled = 0;
        for stage in &curriculum.stages {
            for task in &stage.tasks {
                for _ in 0..30 {
                    env.reset(&mut rng, &[]);
                    let Some(spec) = sample(&task.shape, &mut env, &mut rng) else {
                        continue;
                    };
                    sampled += 1;
                    for step in &spec.sequence.steps {
                        step.avoid.for_each_prop(&mut |p| named.push(p.clone()));
                        if step.reach.is_epsilon() {
                            continue;
                        }
                        step.reach.for_each_prop(&mut |p| named.push(p.clone()));
                        let cubes = step
                            .reach
                            .cube_literals(64)
                            .expect("curriculum reaches are small");
                        for cube in cubes {
                            for (p, positive) in cube {
                                seen.insert((p.predicate().to_string(), positive));
                            }
                        }
                    }
                }
            }
        }
        assert!(sampled > 100, "{kind}: {sampled} sequences");
        let predicates: BTreeSet<&str> = named.iter().map(Proposition::predicate).collect();
        assert!(!predicates.is_empty(), "{kind}");
        for p in &named {
            for positive in [true, false] {
                assert_eq!(
                    reaches_literal(kind, p, positive),
                    seen.contains(&(p.predicate().to_string(), positive)),
                    "{kind}: {}{p}",
                    if positive { "" } else { "!" }
                );
            }
        }
    }
    // The literal that matters: FalloutWorld's radiation is avoided and stayed out of, never
    // reached.
    let rad = Proposition::instance("rad", vec![0.5]);
    assert!(!reaches_literal(EnvKind::Fallout, &rad, true));
    assert!(reaches_literal(EnvKind::Fallout, &rad, false));
}

/// On every state of every FalloutWorld template (bound on fresh maps), the rule keeps the
/// trained candidates in their order and drops the others, each of which has a reach that
/// cannot be met without an untrained literal; where no candidate is trained it keeps all.
#[test]
fn trained_candidates_drop_exactly_the_untrained_plans() {
    let kind = EnvKind::Fallout;
    let mut env = AnyEnv::by_kind(kind);
    let mut rng = EnvRng::seed_from_u64(17);
    let (mut dropped, mut kept_all, mut states) = (0usize, 0usize, 0usize);
    for template in templates_for(kind) {
        for _ in 0..3 {
            env.reset(&mut rng, &[]);
            let inst = template.instantiate(&mut env, &mut rng).unwrap();
            let mut ldba = inst.translate().unwrap();
            for q in 0..ldba.num_states() {
                states += 1;
                let candidates = local_candidates(&mut ldba, q);
                let out = trained_candidates(candidates.clone(), kind);
                let trained: Vec<_> = candidates
                    .iter()
                    .filter(|c| reaches_trained(c, kind))
                    .cloned()
                    .collect();
                if trained.is_empty() {
                    assert_eq!(out, candidates, "{}", inst.formula);
                    kept_all += usize::from(!candidates.is_empty());
                    continue;
                }
                assert_eq!(out, trained, "{} at {q}", inst.formula);
                for c in candidates.iter().filter(|c| !out.contains(c)) {
                    dropped += 1;
                    // Some reach of it has every cube holding a literal no curriculum reach
                    // holds (FalloutWorld: `rad` itself).
                    let untrained = c.sequence.steps.iter().any(|s| {
                        !s.reach.is_epsilon()
                            && s.reach.cube_literals(MAX_SPLIT).is_some_and(|cubes| {
                                cubes.iter().all(|cube| {
                                    cube.iter().any(|(p, pos)| *pos && p.predicate() == "rad")
                                })
                            })
                    });
                    assert!(untrained, "{}: {}", inst.formula, c.sequence);
                }
            }
        }
    }
    // ψ21's `G (rad0 -> F loc0) & …` offers plans that first enter the radiation; every
    // template has trained plans somewhere.
    assert!(
        dropped > 0 && states > 100,
        "{dropped} dropped in {states} states"
    );
    assert!(kept_all < states, "{kept_all} of {states}");
}
