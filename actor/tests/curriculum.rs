//! Curricula: stage advance and fallback, checkpoint/resume, and the validity of every sampled
//! task (Fallout tasks checked for feasibility by an independent breadth-first search).

use std::collections::VecDeque;

use actor::curriculum::{
    ConfigError, CurriculumConfig, CurriculumSpec, Fallback, Metric, ReachAvoidShape, Span, Stage,
    StageTask, TaskShape,
};
use actor::env::fallout::{self, CELLS, SIDE};
use actor::env::{AnyEnv, Env, EnvKind, EnvRng, FalloutWorld};
use actor::{Curriculum, CurriculumState, SequenceSpec};
use proto::{BoolFormula, Proposition};
use rand::SeedableRng;

fn simple(kappas: &[Option<f64>], window: usize, fallback: Option<Fallback>) -> CurriculumConfig {
    let shape = TaskShape::ReachAvoid(ReachAvoidShape::plain(1, 1, 0));
    CurriculumConfig {
        env: EnvKind::Xyz,
        window,
        metric: Metric::SuccessRate,
        fallback,
        stages: kappas
            .iter()
            .map(|&kappa| Stage {
                kappa,
                tasks: vec![StageTask {
                    p: 1.0,
                    shape: shape.clone(),
                }],
            })
            .collect(),
    }
}

#[test]
fn advances_when_window_full_and_kappa_met() {
    let mut c = Curriculum::new(simple(&[Some(0.75), Some(0.9), None], 4, None), 0).unwrap();
    // Three successes: window not full yet.
    for _ in 0..3 {
        assert_eq!(c.record(Some(0), 1.0, true), None);
    }
    assert_eq!(c.stage(), 0);
    // A failure fills the window at exactly κ = 0.75: advances (>=).
    let ch = c.record(Some(0), 0.0, false).unwrap();
    assert_eq!((ch.from, ch.to, ch.metric), (0, 1, 0.75));
    assert_eq!(c.stage(), 1);
    assert!(c.window().is_empty());
    // Stragglers sampled in stage 0 and episodes of no stage are ignored.
    for _ in 0..10 {
        assert_eq!(c.record(Some(0), 1.0, true), None);
        assert_eq!(c.record(None, 1.0, true), None);
    }
    assert!(c.window().is_empty());
    // The window rolls: an early failure leaves it after 4 newer episodes.
    c.record(Some(1), 0.0, false);
    for _ in 0..3 {
        assert_eq!(c.record(Some(1), 1.0, true), None);
    }
    assert_eq!(c.metric(), Some(0.75));
    let ch = c.record(Some(1), 1.0, true).unwrap();
    assert_eq!((ch.from, ch.to), (1, 2));
    // The final stage never advances.
    for _ in 0..20 {
        assert_eq!(c.record(Some(2), 1.0, true), None);
    }
    assert_eq!(c.stage(), 2);
    assert_eq!(c.changes().len(), 2);
}

#[test]
fn below_kappa_stays() {
    let mut c = Curriculum::new(simple(&[Some(0.9), None], 10, None), 0).unwrap();
    for i in 0..100 {
        // 80 % success: never reaches 0.9.
        assert_eq!(c.record(Some(0), 0.0, i % 5 != 0), None);
    }
    assert_eq!(c.stage(), 0);
    assert_eq!(c.window().len(), 10);
}

#[test]
fn falls_back_one_stage() {
    let fb = Fallback {
        below: 0.3,
        min_episodes: 6,
    };
    let mut c = Curriculum::new(simple(&[Some(0.5), Some(0.9), None], 4, Some(fb)), 0).unwrap();
    // Stage 0 never falls back, whatever its score.
    for _ in 0..10 {
        assert_eq!(c.record(Some(0), -1.0, false), None);
    }
    c.set_stage(2);
    // Full window of failures, but only 4 episodes in the stage (< min_episodes).
    for _ in 0..5 {
        assert_eq!(c.record(Some(2), 0.0, false), None);
    }
    let ch = c.record(Some(2), 0.0, false).unwrap();
    assert_eq!((ch.from, ch.to, ch.metric), (2, 1, 0.0));
    assert_eq!(c.stage(), 1);
    assert!(c.window().is_empty());
    // 1 success in 4 (0.25 < 0.3) after enough episodes: falls back again.
    for k in 0..5 {
        assert_eq!(c.record(Some(1), 0.0, k == 4), None);
    }
    let ch = c.record(Some(1), 0.0, false).unwrap();
    assert_eq!((ch.from, ch.to), (1, 0));
    // Between the thresholds: neither.
    c.set_stage(1);
    for k in 0..40 {
        assert_eq!(c.record(Some(1), 0.0, k % 2 == 0), None);
    }
    assert_eq!(c.stage(), 1);
    // Scoring κ advances even with fallback configured.
    for _ in 0..4 {
        c.record(Some(1), 1.0, true);
    }
    assert_eq!(c.stage(), 2);
}

#[test]
fn mean_return_metric() {
    let mut cfg = simple(&[Some(0.5), None], 4, None);
    cfg.metric = Metric::MeanReturn;
    let mut c = Curriculum::new(cfg, 0).unwrap();
    // 3 successes and a violation: success rate 0.75 but mean return 0.5.
    for (r, s) in [(1.0, true), (1.0, true), (-1.0, false)] {
        assert_eq!(c.record(Some(0), r, s), None);
    }
    c.record(Some(0), 1.0, true);
    assert_eq!(c.stage(), 1);
    let mut cfg = simple(&[Some(0.6), None], 4, None);
    cfg.metric = Metric::MeanReturn;
    let mut c = Curriculum::new(cfg, 0).unwrap();
    for (r, s) in [(1.0, true), (1.0, true), (-1.0, false), (1.0, true)] {
        c.record(Some(0), r, s);
    }
    assert_eq!(c.stage(), 0);
}

#[test]
fn invalid_configs_are_rejected() {
    assert!(Curriculum::new(simple(&[], 4, None), 0).is_err());
    assert!(Curriculum::new(simple(&[None], 0, None), 0).is_err());
    let mut cfg = simple(&[None], 4, None);
    cfg.stages[0].tasks[0].p = 0.0;
    assert!(Curriculum::new(cfg, 0).is_err());
    assert!(CurriculumConfig::parse_all("curriculum = 3").is_err());
}

#[test]
fn checkpoint_resumes_exactly() {
    for kind in EnvKind::ALL {
        let mut env = AnyEnv::by_kind(kind);
        let mut rng = EnvRng::seed_from_u64(1);
        let mut c = Curriculum::paper(kind, 99);
        c.set_stage(4);
        for k in 0..50 {
            env.reset(&mut rng, &[]);
            c.sample(&mut env);
            c.record(Some(4), 1.0, k % 3 == 0);
        }
        let json = serde_json::to_string(&c.state()).unwrap();
        let state: CurriculumState = serde_json::from_str(&json).unwrap();
        assert_eq!(state, c.state());
        // The rng's position survives as data: a state that does not fit is refused.
        let mut beyond = state.clone();
        beyond.stage = c.num_stages();
        assert!(Curriculum::from_state(c.config().clone(), beyond).is_err());
        let mut d = Curriculum::from_state(c.config().clone(), state).unwrap();
        let mut env2 = env.clone();
        let mut rng2 = rng.clone();
        for _ in 0..30 {
            env.reset(&mut rng, &[]);
            env2.reset(&mut rng2, &[]);
            let a = c.sample_spec(&mut env);
            let b = d.sample_spec(&mut env2);
            assert_eq!(a, b, "{kind}");
        }
        assert_eq!(c.state(), d.state());
    }
}

/// The propositions occurring in a formula.
fn atoms(f: &BoolFormula) -> Vec<Proposition> {
    f.propositions()
}

/// Top-level disjuncts of a formula.
fn disjuncts(f: &BoolFormula) -> Vec<BoolFormula> {
    match f {
        BoolFormula::Or(xs) => xs.clone(),
        BoolFormula::False => Vec::new(),
        f => vec![f.clone()],
    }
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

fn in_span(n: usize, s: Span) -> bool {
    (s.lo as usize..=s.hi as usize).contains(&n)
}

fn check_rgb(env: &AnyEnv, spec: &SequenceSpec, shape: &TaskShape) {
    let e = env.as_rgb_zone().unwrap();
    let colours: Vec<Proposition> = e
        .colours()
        .iter()
        .map(|c| Proposition::instance("at", c.to_vec()))
        .collect();
    for p in spec.sequence.propositions() {
        assert!(colours.contains(&p), "{p} is not a zone colour");
    }
    let steps = &spec.sequence.steps;
    match shape {
        TaskShape::ReachAvoid(s) => {
            assert!(in_span(steps.len(), s.n));
            let mut last: Vec<Proposition> = Vec::new();
            for st in steps {
                let r = atoms(&st.reach);
                let a = atoms(&st.avoid);
                assert!(!r.is_empty() && r.len() <= s.reach.hi as usize);
                assert!(a.len() <= s.avoid.hi as usize);
                assert!(r.iter().all(|p| !a.contains(p) && !last.contains(p)));
                assert!(a.iter().all(|p| !last.contains(p)));
                assert_eq!(disjuncts(&st.reach).len(), r.len());
                last = r;
            }
            assert_eq!(spec.repeat_last, 0);
        }
        TaskShape::ReachStay(s) => {
            assert_eq!(steps.len(), 2);
            assert!(steps[0].reach.is_epsilon());
            let p = atoms(&steps[1].reach);
            assert_eq!(p.len(), 1);
            assert_eq!(steps[1].avoid, !steps[1].reach.clone());
            let a = atoms(&steps[0].avoid);
            assert!(in_span(a.len(), s.avoid) && !a.contains(&p[0]));
            assert_eq!(spec.repeat_last, s.stay);
        }
        TaskShape::RadStay(_) => panic!("rad_stay in RGB"),
    }
}

fn check_points(env: &AnyEnv, spec: &SequenceSpec, shape: &TaskShape) {
    let (agents, min_d): (Vec<Vec<f64>>, f64) = match env {
        AnyEnv::Xyz(e) => (vec![e.position().as_slice().to_vec()], 0.5),
        AnyEnv::Xyxy(e) => (
            e.points().iter().map(|p| p.as_slice().to_vec()).collect(),
            0.35,
        ),
        _ => unreachable!(),
    };
    let props = spec.sequence.propositions();
    for (i, p) in props.iter().enumerate() {
        assert!(p.params.iter().all(|x| (-1.0..=1.0).contains(x)));
        for a in &agents {
            assert!(
                dist(&p.params, a) >= min_d - 1e-9,
                "{p} too close to the agent"
            );
        }
        for q in &props[i + 1..] {
            assert!(
                dist(&p.params, &q.params) >= min_d - 1e-9,
                "{p} and {q} too close"
            );
        }
        // Nothing holds at the start.
        assert!(!env.holds(p));
    }
    let TaskShape::ReachAvoid(s) = shape else {
        panic!("point envs only have reach-avoid tasks")
    };
    let steps = &spec.sequence.steps;
    assert!(in_span(steps.len(), s.n));
    for (i, st) in steps.iter().enumerate() {
        let d = disjuncts(&st.reach);
        let singles = d
            .iter()
            .filter(|f| matches!(f, BoolFormula::Prop(_)))
            .count();
        let conj: Vec<&BoolFormula> = d
            .iter()
            .filter(|f| matches!(f, BoolFormula::And(_)))
            .collect();
        assert_eq!(singles + conj.len(), d.len());
        assert!(conj.iter().all(|f| atoms(f).len() == 2));
        if s.scaffold {
            if i == 0 {
                assert_eq!((singles, conj.len()), (1, 0));
            } else {
                assert_eq!((singles, conj.len()), (0, 1));
                let first = atoms(&steps[0].reach);
                assert!(
                    atoms(conj[0]).contains(&first[0]),
                    "scaffold reuses step 1's xy"
                );
            }
        } else {
            assert!(in_span(conj.len(), s.reach_conj));
            assert!(
                in_span(singles, s.reach) || (singles == 1 && s.reach.lo == 0 && conj.is_empty())
            );
        }
        let a = disjuncts(&st.avoid);
        let aconj = a
            .iter()
            .filter(|f| matches!(f, BoolFormula::And(_)))
            .count();
        assert!(in_span(a.len() - aconj, s.avoid));
        assert!(in_span(aconj, s.avoid_conj));
    }
}

/// Independent feasibility check for a Fallout task: labels each cell with the environment's
/// own labeling function, then searches step by step over the 4-neighbourhood.
fn fallout_feasible(world: &FalloutWorld, spec: &SequenceSpec) -> Result<(), String> {
    let mut w = world.clone();
    let start = world.agent();
    let sat = |w: &mut FalloutWorld, c: usize, f: &BoolFormula| {
        w.set_agent(c);
        f.eval(&mut |p| w.holds(p))
    };
    let neighbours = |c: usize| {
        let (x, y) = ((c % SIDE) as i32, (c / SIDE) as i32);
        [(1, 0), (-1, 0), (0, 1), (0, -1)]
            .into_iter()
            .map(move |(dx, dy)| (x + dx, y + dy))
            .filter(|&(x, y)| (0..SIDE as i32).contains(&x) && (0..SIDE as i32).contains(&y))
            .map(|(x, y)| y as usize * SIDE + x as usize)
    };
    let steps = &spec.sequence.steps;
    if steps[0].reach.is_epsilon() {
        // Radiation reach-stay: the start is safe, so the agent can stay there.
        return if sat(&mut w, start, &steps[1].reach) {
            Ok(())
        } else {
            Err("start violates the stay".into())
        };
    }
    // The paper's rule: start and goals under the lowest threshold, goals reachable under it.
    let tols: Vec<f64> = spec
        .sequence
        .propositions()
        .iter()
        .filter(|p| p.name == "rad")
        .map(|p| p.params[0])
        .collect();
    let tol = tols.iter().copied().fold(f64::INFINITY, f64::min);
    let safe = |c: usize| world.radiation()[c] <= tol as f32;
    if !safe(start) {
        return Err("start above the lowest threshold".into());
    }
    let mut seen = vec![false; CELLS];
    let mut q = VecDeque::from([start]);
    seen[start] = true;
    while let Some(c) = q.pop_front() {
        for n in neighbours(c) {
            if !seen[n] && safe(n) {
                seen[n] = true;
                q.push_back(n);
            }
        }
    }
    for st in steps {
        for p in atoms(&st.reach) {
            let c = p.params[1] as usize * SIDE + p.params[0] as usize;
            if !safe(c) || !seen[c] {
                return Err(format!("goal {p} unsafe or unreachable under {tol}"));
            }
        }
    }
    // Step by step: reach the step's goal without ever meeting its avoid.
    let mut frontier = vec![start];
    for (i, st) in steps.iter().enumerate() {
        let avoid: Vec<bool> = (0..CELLS).map(|c| sat(&mut w, c, &st.avoid)).collect();
        let reach: Vec<bool> = (0..CELLS).map(|c| sat(&mut w, c, &st.reach)).collect();
        let mut seen = vec![false; CELLS];
        let mut q: VecDeque<usize> = frontier.iter().copied().filter(|&c| !avoid[c]).collect();
        for &c in &q {
            seen[c] = true;
        }
        while let Some(c) = q.pop_front() {
            for n in neighbours(c) {
                if !seen[n] && !avoid[n] {
                    seen[n] = true;
                    q.push_back(n);
                }
            }
        }
        frontier = (0..CELLS).filter(|&c| seen[c] && reach[c]).collect();
        if frontier.is_empty() {
            return Err(format!("step {i} cannot be met"));
        }
    }
    Ok(())
}

#[test]
fn sampled_tasks_are_valid() {
    for kind in EnvKind::ALL {
        let mut env = AnyEnv::by_kind(kind);
        let mut rng = EnvRng::seed_from_u64(kind as u64);
        let mut c = Curriculum::paper(kind, 5);
        let stages = c.config().stages.clone();
        for (si, stage) in stages.iter().enumerate() {
            c.set_stage(si);
            let per = if kind == EnvKind::Fallout { 300 } else { 150 };
            let mut kinds_seen = vec![0usize; stage.tasks.len()];
            for _ in 0..per {
                env.reset(&mut rng, &[]);
                let spec = c.sample_spec(&mut env);
                // Which shape of the stage produced it.
                let shape_idx = stage
                    .tasks
                    .iter()
                    .position(|t| {
                        matches!(
                            (&t.shape, spec.sequence.steps[0].reach.is_epsilon()),
                            (TaskShape::ReachAvoid(_), false)
                                | (TaskShape::ReachStay(_) | TaskShape::RadStay(_), true)
                        )
                    })
                    .expect("shape of the stage");
                kinds_seen[shape_idx] += 1;
                let shape = &stage.tasks[shape_idx].shape;
                match kind {
                    EnvKind::RgbZone => check_rgb(&env, &spec, shape),
                    EnvKind::Xyz | EnvKind::Xyxy => check_points(&env, &spec, shape),
                    EnvKind::Fallout => {
                        let w = env.as_fallout().unwrap();
                        if let Err(e) = fallout_feasible(w, &spec) {
                            panic!("stage {}: infeasible {}: {e}", si + 1, spec.sequence);
                        }
                        if let TaskShape::ReachAvoid(s) = shape {
                            assert!(in_span(spec.sequence.len(), s.n));
                            if s.p_rad == 0.0 {
                                assert!(
                                    spec.sequence.propositions().iter().all(|p| p.name == "loc")
                                );
                            }
                            // Goals and avoided cells come from the training checkerboard.
                            for p in spec.sequence.propositions() {
                                if p.name == "loc" {
                                    assert_eq!((p.params[0] + p.params[1]) as usize % 2, 0);
                                } else {
                                    assert!(
                                        [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8].contains(&p.params[0])
                                    );
                                }
                            }
                        }
                    }
                }
            }
            // Every task type of a stage is sampled, roughly at its P_seq.
            for (k, t) in stage.tasks.iter().enumerate() {
                let frac = kinds_seen[k] as f64 / per as f64;
                assert!(
                    (frac - t.p).abs() < 0.12,
                    "{kind} stage {}: {frac} vs {}",
                    si + 1,
                    t.p
                );
            }
        }
    }
}

#[test]
fn fallout_rad_probability() {
    let mut env = AnyEnv::by_kind(EnvKind::Fallout);
    let mut rng = EnvRng::seed_from_u64(3);
    let mut c = Curriculum::paper(EnvKind::Fallout, 1);
    for (stage, p_rad) in [(1usize, 0.0), (2, 0.25), (3, 0.5), (4, 0.75)] {
        c.set_stage(stage);
        let (mut with, mut steps) = (0, 0);
        for _ in 0..400 {
            env.reset(&mut rng, &[]);
            let spec = c.sample_spec(&mut env);
            for st in &spec.sequence.steps {
                steps += 1;
                with += usize::from(atoms(&st.avoid).iter().any(|p| p.name == "rad"));
            }
        }
        let frac = with as f64 / steps as f64;
        // Redrawing infeasible maps biases slightly towards no rad; allow for it.
        assert!(
            (frac - p_rad).abs() < 0.1,
            "stage {}: {frac} vs {p_rad}",
            stage + 1
        );
    }
}

#[test]
fn feasibility_checker_rejects_walled_goals() {
    let AnyEnv::Fallout(mut w) = AnyEnv::by_kind(EnvKind::Fallout) else {
        unreachable!()
    };
    // A radiation wall at x = 10 cuts the grid in two.
    let mut rad = [0.0f32; CELLS];
    for y in 0..SIDE {
        rad[y * SIDE + 10] = 0.9;
    }
    w.set_radiation(&rad);
    w.set_agent(2 * SIDE + 2);
    let spec = |reach: &str, avoid: &str| SequenceSpec {
        sequence: proto::Sequence::new(vec![proto::ReachAvoid {
            reach: BoolFormula::parse(reach).unwrap(),
            avoid: BoolFormula::parse(avoid).unwrap(),
        }]),
        repeat_last: 0,
    };
    assert!(fallout_feasible(&w, &spec("loc(4,4)", "rad(0.5)")).is_ok());
    assert!(fallout_feasible(&w, &spec("loc(14,4)", "rad(0.5)")).is_err());
    // Without the threshold the wall can be crossed.
    assert!(fallout_feasible(&w, &spec("loc(14,4)", "false")).is_ok());
    // An avoided ring of cells around the goal blocks it too.
    assert!(fallout_feasible(&w, &spec("loc(0,20)", "loc(1,20) | loc(0,19)")).is_err());
    assert!(!w.task_feasible(&[4 * SIDE + 14], &[0.5]));
    assert!(w.task_feasible(&[4 * SIDE + 4], &[0.5]));
}

/// A curriculum without its environment (a training configuration's `[curriculum]` table)
/// gives back the paper's on the environment it came from, and refuses the environments whose
/// sampler has no such task.
#[test]
fn a_spec_is_a_curriculum_on_the_environments_that_sample_its_shapes() {
    for env in EnvKind::ALL {
        let paper = CurriculumConfig::paper(env);
        let spec = CurriculumSpec {
            window: paper.window,
            metric: paper.metric,
            fallback: paper.fallback,
            stages: paper.stages.clone(),
        };
        let text = toml::to_string(&spec).unwrap();
        let back: CurriculumSpec = toml::from_str(&text).unwrap();
        assert_eq!(back.for_env(env).unwrap(), paper, "{env}");
        let has = |name: &str| {
            paper
                .stages
                .iter()
                .flat_map(|s| &s.tasks)
                .any(|t| t.shape.name() == name)
        };
        for other in EnvKind::ALL {
            let fits = (!has("reach_stay") || other == EnvKind::RgbZone)
                && (!has("rad_stay") || other == EnvKind::Fallout);
            match spec.for_env(other) {
                Ok(c) => assert!(fits && c.env == other, "{env} on {other}"),
                Err(ConfigError::Shape {
                    env: e,
                    stage,
                    shape,
                }) => {
                    assert!(!fits && e == other, "{env} on {other}");
                    let t = &paper.stages[stage - 1].tasks;
                    assert!(
                        t.iter().any(|t| t.shape.name() == shape),
                        "{env} on {other}"
                    );
                }
                Err(e) => panic!("{env} on {other}: {e}"),
            }
        }
    }
    let empty = CurriculumSpec {
        window: 4,
        metric: Metric::SuccessRate,
        fallback: None,
        stages: Vec::new(),
    };
    assert!(matches!(
        empty.for_env(EnvKind::Xyz),
        Err(ConfigError::NoStages(EnvKind::Xyz))
    ));
}

/// `TaskShape::applies_to` is exactly where the sampler draws a shape itself: elsewhere it
/// falls back to a one-step reach without repetition, which a three-step reach-avoid or a
/// five-step stay never is.
#[test]
fn applies_to_is_where_the_sampler_draws_the_shape() {
    let shapes = [
        TaskShape::ReachAvoid(ReachAvoidShape::plain(3, 1, 0)),
        TaskShape::ReachStay(actor::curriculum::ReachStayShape {
            stay: 5,
            avoid: Span::one(1),
        }),
        TaskShape::RadStay(actor::curriculum::RadStayShape { stay: 5 }),
    ];
    for kind in EnvKind::ALL {
        let mut env = AnyEnv::by_kind(kind);
        let mut rng = EnvRng::seed_from_u64(11 + kind as u64);
        for shape in &shapes {
            for _ in 0..20 {
                env.reset(&mut rng, &[]);
                let Some(spec) = actor::curriculum::sampler::sample(shape, &mut env, &mut rng)
                else {
                    continue; // a Fallout map that admits none, redrawn 100 times
                };
                let fallback = spec.repeat_last == 0 && spec.sequence.len() == 1;
                assert_eq!(
                    !fallback,
                    shape.applies_to(kind),
                    "{} on {kind}: {spec:?}",
                    shape.name()
                );
            }
        }
    }
}

/// Breadth-first distances from `from` through cells where `open` holds.
fn distances(from: usize, open: impl Fn(usize) -> bool) -> Vec<Option<usize>> {
    let mut d = vec![None; CELLS];
    let mut q = VecDeque::from([from]);
    d[from] = Some(0);
    while let Some(c) = q.pop_front() {
        let (x, y) = (c % SIDE, c / SIDE);
        let next = [
            (x + 1 < SIDE).then(|| c + 1),
            (x > 0).then(|| c - 1),
            (y + 1 < SIDE).then(|| c + SIDE),
            (y > 0).then(|| c - SIDE),
        ];
        for n in next.into_iter().flatten() {
            if d[n].is_none() && open(n) {
                d[n] = Some(d[c].unwrap() + 1);
                q.push_back(n);
            }
        }
    }
    d
}

/// A FalloutWorld task's step, decoded: its first goal cell, every goal cell, the avoided
/// cells and the threshold.
struct OneStep {
    goal: usize,
    goals: Vec<usize>,
    avoided: Vec<usize>,
    tol: Option<f64>,
}

/// Calls `visit` on 300 sampled tasks of `shape` (each checked for feasibility) with the map
/// they were drawn on and their steps.
fn fallout_tasks(
    shape: ReachAvoidShape,
    seed: u64,
    mut visit: impl FnMut(&FalloutWorld, &[OneStep]),
) {
    let shape = TaskShape::ReachAvoid(shape);
    let mut env = AnyEnv::by_kind(EnvKind::Fallout);
    let mut rng = EnvRng::seed_from_u64(seed);
    let mut n = 0;
    while n < 300 {
        env.reset(&mut rng, &[]);
        let Some(spec) = actor::curriculum::sampler::sample(&shape, &mut env, &mut rng) else {
            continue;
        };
        let w = env.as_fallout().unwrap();
        fallout_feasible(w, &spec).unwrap_or_else(|e| panic!("{}: {e}", spec.sequence));
        let cell = |p: &Proposition| p.params[1] as usize * SIDE + p.params[0] as usize;
        let steps: Vec<OneStep> = spec
            .sequence
            .steps
            .iter()
            .map(|step| {
                let goals: Vec<usize> = atoms(&step.reach).iter().map(cell).collect();
                let avoid = atoms(&step.avoid);
                OneStep {
                    goal: goals[0],
                    goals,
                    avoided: avoid.iter().filter(|p| p.name == "loc").map(cell).collect(),
                    tol: avoid.iter().find(|p| p.name == "rad").map(|p| p.params[0]),
                }
            })
            .collect();
        visit(w, &steps);
        n += 1;
    }
}

/// [`fallout_tasks`] for one-step shapes: `visit` sees the only step.
fn one_step_tasks(
    shape: ReachAvoidShape,
    seed: u64,
    mut visit: impl FnMut(&FalloutWorld, OneStep),
) {
    fallout_tasks(shape, seed, |w, steps| {
        let mut steps = steps.iter();
        let (Some(step), None) = (steps.next(), steps.next()) else {
            panic!("a one-step shape gave another length");
        };
        visit(
            w,
            OneStep {
                goal: step.goal,
                goals: step.goals.clone(),
                avoided: step.avoided.clone(),
                tol: step.tol,
            },
        );
    });
}

/// Share of one-step tasks whose avoided cell lies on a shortest path from the start to the
/// goal (through cells under the step's threshold).
fn share_in_the_way(p_block: f64, seed: u64) -> f64 {
    let shape = ReachAvoidShape {
        p_rad: 0.5,
        p_block,
        ..ReachAvoidShape::plain(1, 1, 1)
    };
    let (mut in_way, mut n) = (0, 0);
    one_step_tasks(shape, seed, |w, task| {
        let open = |c: usize| task.tol.is_none_or(|t| w.radiation()[c] <= t as f32);
        let blocked = task.avoided[0];
        let (from_start, from_goal) = (distances(w.agent(), open), distances(task.goal, open));
        let on_shortest = match (
            from_start[blocked],
            from_goal[blocked],
            from_start[task.goal],
        ) {
            (Some(a), Some(b), Some(d)) => a + b == d,
            _ => false,
        };
        in_way += usize::from(on_shortest);
        n += 1;
    });
    in_way as f64 / n as f64
}

#[test]
fn fallout_blocking_cells_lie_in_the_way() {
    let (blocking, random) = (share_in_the_way(1.0, 11), share_in_the_way(0.0, 11));
    // Where the goal is a neighbour of the start, or every path runs through one cell, there
    // is no cell to move; everywhere else the avoided cell is on a shortest path.
    assert!(blocking > 0.85, "p_block 1: {blocking}");
    assert!(random < 0.3, "p_block 0: {random}");
}

#[test]
fn shortest_paths_are_shortest_and_connected() {
    let AnyEnv::Fallout(mut w) = AnyEnv::by_kind(EnvKind::Fallout) else {
        unreachable!()
    };
    let mut rng = EnvRng::seed_from_u64(5);
    for _ in 0..50 {
        w.redraw_until(&mut rng, |_| true);
        let tol = 0.4;
        let open = |c: usize| w.radiation()[c] <= tol;
        let from = w.agent();
        if !open(from) {
            // A source off the passable cells is not expanded.
            assert_eq!(fallout::shortest_path(&[from], from, open), None);
            continue;
        }
        let d = distances(from, open);
        for target in [0, CELLS / 2, CELLS - 1, 37] {
            let path = fallout::shortest_path(&[from], target, open);
            match (path, d[target]) {
                (None, None) => {}
                (Some(p), Some(n)) => {
                    assert_eq!((p[0], p[p.len() - 1], p.len() - 1), (from, target, n));
                    for s in p.windows(2) {
                        let (a, b) = (s[0].min(s[1]), s[0].max(s[1]));
                        assert!(b - a == SIDE || (b - a == 1 && b % SIDE != 0), "{a}-{b}");
                        assert!(open(s[1]));
                    }
                }
                (p, n) => panic!("path {p:?} against distance {n:?}"),
            }
        }
    }
}

/// Over one-step tasks with a threshold: the share whose shortest path to the goal (around
/// the avoided cells, as `fallout::shortest_path` takes it) crosses the threshold, and the
/// mean margin by which it does.
fn crossings(p_near: f64, seed: u64) -> (f64, f64) {
    let shape = ReachAvoidShape {
        p_rad: 1.0,
        p_near,
        ..ReachAvoidShape::plain(1, 1, 1)
    };
    let (mut crossing, mut margin, mut n) = (0, 0.0, 0);
    one_step_tasks(shape, seed, |w, task| {
        let around = |c: usize| !task.avoided.contains(&c);
        let path = fallout::shortest_path(&[w.agent()], task.goal, around).unwrap();
        let peak = path
            .iter()
            .map(|&c| f64::from(w.radiation()[c]))
            .fold(0.0, f64::max);
        let tol = task.tol.unwrap();
        if peak > tol {
            crossing += 1;
            margin += peak - tol;
        }
        n += 1;
    });
    (crossing as f64 / n as f64, margin / crossing.max(1) as f64)
}

#[test]
fn fallout_near_thresholds_cross_the_way_closely() {
    let ((near, near_margin), (drawn, drawn_margin)) = (crossings(1.0, 13), crossings(0.0, 13));
    // Many goals lie where no threshold of the set is in the way; where one is, it is used.
    assert!(
        near > drawn + 0.1,
        "paths crossing: p_near 1 {near}, 0 {drawn}"
    );
    assert!(
        near_margin < 0.75 * drawn_margin,
        "margins: p_near 1 {near_margin}, 0 {drawn_margin}"
    );
}

/// Shares of two- and three-step tasks where (a) a step's goal was avoided first at the step
/// before (of the steps that avoid a cell first),
/// (b) a step avoids again every cell that the step before avoided (but its goal), (c) every
/// step's threshold is one and the same.
fn chain_shares(p_avoid_next: f64, p_keep_avoid: f64, p_same_rad: f64, seed: u64) -> [f64; 3] {
    let shape = ReachAvoidShape {
        n: Span::new(2, 3),
        avoid: Span::new(1, 2),
        p_rad: 1.0,
        p_avoid_next,
        p_keep_avoid,
        p_same_rad,
        ..ReachAvoidShape::plain(2, 1, 1)
    };
    let (mut next, mut kept, mut same) = (0, 0, 0);
    let (mut promising, mut carrying, mut tasks) = (0, 0, 0);
    fallout_tasks(shape, seed, |_, steps| {
        for step in steps {
            let mut cells = step.avoided.clone();
            cells.sort_unstable();
            cells.dedup();
            assert_eq!(
                cells.len(),
                step.avoided.len(),
                "a cell avoided twice in one step"
            );
            assert!(step.goals.iter().all(|g| !step.avoided.contains(g)));
        }
        for (k, pair) in steps.windows(2).enumerate() {
            let (before, after) = (&pair[0], &pair[1]);
            // A goal is promised by a cell first avoided at the step before.
            let fresh = |c: &usize| k == 0 || !steps[k - 1].avoided.contains(c);
            if before.avoided.iter().any(fresh) {
                next += usize::from(after.goals.iter().any(|g| before.avoided.contains(g)));
                promising += 1;
            }
            // A promised goal leaves the avoided set when it becomes the goal; the share
            // counts the pairs where other cells were avoided before.
            let carried: Vec<usize> = (before.avoided.iter().copied())
                .filter(|c| !after.goals.contains(c))
                .collect();
            if !carried.is_empty() {
                kept += usize::from(carried.iter().all(|c| after.avoided.contains(c)));
                carrying += 1;
            }
        }
        same += usize::from(steps.iter().all(|s| s.tol == steps[0].tol));
        tasks += 1;
    });
    let share = |k: usize, n: usize| k as f64 / n as f64;
    [
        share(next, promising),
        share(kept, carrying),
        share(same, tasks),
    ]
}

#[test]
fn fallout_chains_reach_avoided_cells_and_keep_avoids_and_thresholds() {
    // Each knob alone: what it asks for always happens, and never without it.
    let [next, kept, same] = chain_shares(1.0, 0.0, 0.0, 21);
    assert_eq!(next, 1.0, "p_avoid_next 1");
    assert_eq!(kept, 0.0, "p_keep_avoid 0 (fresh cells every step)");
    assert!(same < 0.3, "p_same_rad 0: {same}");
    let [next, kept, _] = chain_shares(0.0, 1.0, 0.0, 22);
    assert_eq!(next, 0.0, "p_avoid_next 0");
    assert_eq!(kept, 1.0, "p_keep_avoid 1");
    let [next, _, same] = chain_shares(0.0, 0.0, 1.0, 23);
    assert_eq!(next, 0.0, "p_avoid_next 0");
    assert_eq!(same, 1.0, "p_same_rad 1");
    // All three at once, as ra18 (keep the threshold, avoid a cell, then reach it); every
    // task is still feasible (checked by `fallout_tasks`).
    let [next, kept, same] = chain_shares(1.0, 1.0, 1.0, 24);
    assert_eq!([next, kept, same], [1.0, 1.0, 1.0]);
    // At one half, each happens about half the time.
    let [next, kept, same] = chain_shares(0.5, 0.5, 0.5, 25);
    for (name, share) in [("next", next), ("kept", kept), ("same", same)] {
        assert!((0.15..0.85).contains(&share), "{name} at 0.5: {share}");
    }
}

#[test]
fn sampler_probabilities_outside_the_unit_interval_are_rejected() {
    for (name, value) in [
        ("p_keep_avoid", 1.5),
        ("p_avoid_next", -0.1),
        ("p_rad", 2.0),
    ] {
        let mut shape = ReachAvoidShape::plain(2, 1, 1);
        match name {
            "p_keep_avoid" => shape.p_keep_avoid = value,
            "p_avoid_next" => shape.p_avoid_next = value,
            _ => shape.p_rad = value,
        }
        let mut cfg = simple(&[Some(0.9), None], 4, None);
        cfg.env = EnvKind::Fallout;
        cfg.stages[1].tasks.push(StageTask {
            p: 0.5,
            shape: TaskShape::ReachAvoid(shape),
        });
        let err = cfg.validate().unwrap_err();
        assert!(
            matches!(err, ConfigError::Probability { stage: 1, task: 1, name: n, .. } if n == name),
            "{err}"
        );
        assert!(err.to_string().contains(name), "{err}");
    }
}
