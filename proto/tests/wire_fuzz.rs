//! Fuzzing `proto::wire::decode` on stable Rust (cargo-fuzz needs nightly).
//!
//! Inputs start from the committed corpus, `proto/fuzz/corpus/*.bin` (valid messages of every
//! kind). Each round applies either structured mutations to a decoded batch (proptest
//! strategies over the fields an attacker controls: header products that wrap, lengths,
//! indices, non-finite and huge floats, episode statistics, contexts) or byte-level mutations
//! to an encoding, then decodes. It asserts that decoding never panics and that every accepted
//! batch has the properties the learner relies on, re-checked here independently of
//! `validate`; `validate_for` must not panic either, and what it accepts fits the limits.
//!
//! `PLATO_FUZZ_SECONDS` bounds the run (default 3; CI runs 60), `PLATO_FUZZ_SEED` replays one.
//! A panicking input is written to `target/fuzz-crashes/` before the test fails.
//! `PLATO_WRITE_CORPUS=1` rewrites the seeds after a protocol change.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use proto::curriculum::{CurriculumState, MAX_WINDOW, Outcome, RngState};
use proto::rejections::RejectCounts;
use proto::wire::{self, AutomatonRequest, Message, Reseed, Weights};
use proto::{
    ActionSpace, BatchLimits, BoolFormula, Context, EpisodeStats, EvalSummary, PredicateSpec,
    Proposition, ReachAvoid, Sequence, TrajectoryBatch,
};

fn curriculum_state() -> CurriculumState {
    CurriculumState {
        stage: 0,
        window: vec![
            Outcome {
                ret: 1.0,
                success: true,
            };
            3
        ]
        .into(),
        episodes: 3,
        stage_episodes: 3,
        rng: RngState {
            seed: [1; 32],
            stream: 0,
            word_pos: 96,
        },
        changes: Vec::new(),
    }
}

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus")
}

fn context(name: &str, params: Vec<f64>) -> Context {
    let p = Proposition::instance(name, params);
    Context {
        sequence: Sequence::new(vec![ReachAvoid {
            reach: BoolFormula::Prop(p.clone()),
            avoid: BoolFormula::Not(Box::new(BoolFormula::Prop(p.clone()))),
        }]),
        props: vec![p],
    }
}

/// A valid batch: `envs × steps` transitions, discrete (`n` actions) or continuous.
fn batch(envs: usize, steps: usize, discrete: Option<usize>) -> TrajectoryBatch {
    let n = envs * steps;
    let (width, obs_len) = if discrete.is_some() { (1, 5) } else { (3, 4) };
    let contexts = if discrete.is_some() {
        vec![context("loc", vec![3.0, 4.0]), context("rad", vec![0.5])]
    } else {
        vec![context("pos", vec![0.1, -0.2, 0.3])]
    };
    TrajectoryBatch {
        actor_id: 1,
        policy_version: 3,
        num_envs: envs,
        num_steps: steps,
        obs_len,
        action_width: width,
        obs: (0..n * obs_len).map(|i| (i % 7) as f32 / 7.0).collect(),
        actions: (0..n * width)
            .map(|i| match discrete {
                Some(k) => (i % k) as f32,
                None => (i % 5) as f32 / 5.0 - 0.5,
            })
            .collect(),
        took_eps: vec![false; n],
        eps_allowed: (0..n).map(|i| i % 2 == 0).collect(),
        log_probs: vec![-1.5; n],
        values: vec![0.25; n],
        rewards: (0..n).map(|i| if i % 4 == 3 { 1.0 } else { 0.0 }).collect(),
        dones: (0..n).map(|i| i % 4 == 3).collect(),
        truncated: vec![false; n],
        final_values: vec![0.0; n],
        context_of: (0..n).map(|i| (i % contexts.len()) as u32).collect(),
        contexts,
        next_values: vec![0.5; envs],
        episodes: vec![EpisodeStats {
            ret: 1.0,
            length: 4,
            success: true,
            stage: 0,
        }],
        curriculum: Some(curriculum_state()),
        stage: 0,
        eval: Some(EvalSummary {
            success: 0.5,
            length: 120.5,
            unseen_success: Some(0.25),
            unseen_length: Some(300.0),
        }),
        weights_refused: RejectCounts::default(),
    }
}

/// The seeds, as committed under `fuzz/corpus/`.
fn seeds() -> Vec<(&'static str, Message)> {
    vec![
        (
            "trajectory-continuous",
            Message::Trajectory(Box::new(batch(2, 3, None))),
        ),
        (
            "trajectory-discrete",
            Message::Trajectory(Box::new(batch(3, 2, Some(5)))),
        ),
        (
            "weights",
            Message::Weights(Weights {
                version: 7,
                instance: 0x1234,
                safetensors: vec![8, 0, 0, 0, 0, 0, 0, 0, b'{', b'}', b' ', b' '],
                reseed: Some(Reseed {
                    epoch: 2,
                    curricula: vec![(0, curriculum_state())],
                }),
                evaluate: true,
            }),
        ),
        (
            "automaton-request",
            Message::AutomatonRequest(AutomatonRequest {
                formula: "F pos(0.1,0.2,0.3) & G !pos(0,0,0)".into(),
                exclusive: false,
                constraints: Vec::new(),
                state: Some(1),
            }),
        ),
        ("error", Message::Error("no such state".into())),
    ]
}

fn limits(discrete: bool) -> BatchLimits {
    if discrete {
        BatchLimits {
            obs_len: 5,
            action: ActionSpace::Discrete { n: 5 },
            predicates: vec![PredicateSpec::new("loc", 2), PredicateSpec::new("rad", 1)],
            max_episode_length: 300,
            num_stages: 4,
        }
    } else {
        BatchLimits {
            obs_len: 4,
            action: ActionSpace::Continuous { dim: 3 },
            predicates: vec![PredicateSpec::new("pos", 3)],
            max_episode_length: 1000,
            num_stages: 4,
        }
    }
}

fn load_corpus() -> Vec<Vec<u8>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .expect("proto/fuzz/corpus exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bin"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| std::fs::read(p).expect("corpus file"))
        .collect()
}

#[test]
fn corpus_seeds_are_valid_messages() {
    if std::env::var_os("PLATO_WRITE_CORPUS").is_some() {
        for (name, msg) in seeds() {
            std::fs::write(corpus_dir().join(format!("{name}.bin")), wire::encode(&msg))
                .expect("writing the corpus");
        }
    }
    for (name, msg) in seeds() {
        let path = corpus_dir().join(format!("{name}.bin"));
        let bytes = std::fs::read(&path).unwrap_or_default();
        assert_eq!(
            wire::decode(&bytes).as_ref(),
            Ok(&msg),
            "{} is stale: rerun with PLATO_WRITE_CORPUS=1",
            path.display()
        );
    }
    // The seed batches also fit their environments, so mutations start from accepted input.
    for (discrete, b) in [(false, batch(2, 3, None)), (true, batch(3, 2, Some(5)))] {
        assert_eq!(b.validate_for(&limits(discrete)), Ok(()));
    }
}

/// Values that break arithmetic and bounds.
fn edgy_usize() -> impl Strategy<Value = usize> {
    prop_oneof![
        Just(0usize),
        Just(1),
        Just(2),
        Just(1 << 32),
        Just(1 << 63),
        Just(usize::MAX),
        Just(usize::MAX / 2 + 1),
        0usize..64,
        any::<usize>(),
    ]
}

fn edgy_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(3e38f32),
        Just(-3e38f32),
        Just(1e9f32),
        Just(1.000_001e6f32),
        Just(1e6f32),
        Just(-0.0f32),
        Just(f32::MIN_POSITIVE),
        Just(4.5f32),
        Just(5.0f32),
        Just(-1.0f32),
        -2.0f32..2.0,
        any::<f32>(),
    ]
}

fn edgy_u32() -> impl Strategy<Value = u32> {
    prop_oneof![
        Just(0u32),
        Just(1),
        Just(4),
        Just(u32::MAX),
        Just(1 << 31),
        0u32..8,
        any::<u32>(),
    ]
}

/// One structured change to a batch.
#[derive(Clone, Debug)]
enum Mutation {
    /// num_envs, num_steps, obs_len or action_width.
    Dim(u8, usize),
    /// Truncates or extends one array.
    Resize(u8, usize),
    /// Empties every per-transition array (with a wrapping header, the first attack).
    Clear,
    /// One float of one array.
    Float(u8, usize, f32),
    ContextOf(usize, u32),
    /// Flips one flag of one boolean array.
    Flag(u8, usize),
    Episode(f32, u32, u32),
    /// Many well-formed episode ends (a batch may carry those held back, within bounds).
    Episodes(usize),
    Ids(u32, u64, u32),
    /// Evaluation figures: success, length, and the unseen ones (either may be missing).
    Eval(f64, f64, Option<(f64, Option<f64>)>),
    /// One parameter of a context's proposition, or a renamed predicate.
    Param(usize, f64, bool),
    /// A sequence with many steps or a huge formula.
    LongSequence(usize),
    /// No curriculum state, an oversized window, a non-finite return, or another stage.
    Curriculum(usize),
    Refused(usize),
}

fn edgy_rate() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1.5),
        Just(-0.1),
        0.0f64..1.0
    ]
}

fn edgy_length() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::NEG_INFINITY),
        Just(-1.0),
        Just(2e6),
        0.0f64..1000.0
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0u8..4, edgy_usize()).prop_map(|(w, v)| Mutation::Dim(w, v)),
        (0u8..12, 0usize..40).prop_map(|(f, l)| Mutation::Resize(f, l)),
        Just(Mutation::Clear),
        (0u8..7, any::<usize>(), edgy_f32()).prop_map(|(f, i, v)| Mutation::Float(f, i, v)),
        (any::<usize>(), edgy_u32()).prop_map(|(i, v)| Mutation::ContextOf(i, v)),
        (0u8..4, any::<usize>()).prop_map(|(f, i)| Mutation::Flag(f, i)),
        (edgy_f32(), edgy_u32(), edgy_u32()).prop_map(|(r, l, s)| Mutation::Episode(r, l, s)),
        (edgy_u32(), any::<u64>(), edgy_u32()).prop_map(|(a, v, s)| Mutation::Ids(a, v, s)),
        (0usize..3000).prop_map(Mutation::Episodes),
        (
            edgy_rate(),
            edgy_length(),
            proptest::option::of((edgy_rate(), proptest::option::of(edgy_length())))
        )
            .prop_map(|(s, l, u)| Mutation::Eval(s, l, u)),
        (
            any::<usize>(),
            prop_oneof![
                Just(f64::NAN),
                Just(f64::INFINITY),
                Just(1e300),
                -2.0f64..2.0
            ],
            any::<bool>()
        )
            .prop_map(|(i, v, r)| Mutation::Param(i, v, r)),
        (60usize..300).prop_map(Mutation::LongSequence),
        (0usize..4).prop_map(Mutation::Curriculum),
        (200usize..400).prop_map(Mutation::Refused),
    ]
}

fn at<T>(v: &mut [T], i: usize) -> Option<&mut T> {
    let n = v.len();
    if n == 0 { None } else { v.get_mut(i % n) }
}

fn resize<T: Clone + Default>(v: &mut Vec<T>, len: usize) {
    // Around the current length: off by a few, or empty.
    let target = match len {
        0 => 0,
        l => (v.len() + l).saturating_sub(20),
    };
    v.resize(target, T::default());
}

fn apply(b: &mut TrajectoryBatch, m: &Mutation) {
    match *m {
        Mutation::Dim(w, v) => match w {
            0 => b.num_envs = v,
            1 => b.num_steps = v,
            2 => b.obs_len = v,
            _ => b.action_width = v,
        },
        Mutation::Resize(f, l) => match f {
            0 => resize(&mut b.obs, l),
            1 => resize(&mut b.actions, l),
            2 => resize(&mut b.took_eps, l),
            3 => resize(&mut b.eps_allowed, l),
            4 => resize(&mut b.log_probs, l),
            5 => resize(&mut b.values, l),
            6 => resize(&mut b.rewards, l),
            7 => resize(&mut b.dones, l),
            8 => resize(&mut b.truncated, l),
            9 => resize(&mut b.final_values, l),
            10 => resize(&mut b.context_of, l),
            _ => resize(&mut b.next_values, l),
        },
        Mutation::Clear => {
            b.obs.clear();
            b.actions.clear();
            b.took_eps.clear();
            b.eps_allowed.clear();
            b.log_probs.clear();
            b.values.clear();
            b.rewards.clear();
            b.dones.clear();
            b.truncated.clear();
            b.final_values.clear();
            b.context_of.clear();
        }
        Mutation::Float(f, i, v) => {
            let arr = match f {
                0 => &mut b.obs,
                1 => &mut b.actions,
                2 => &mut b.log_probs,
                3 => &mut b.values,
                4 => &mut b.rewards,
                5 => &mut b.final_values,
                _ => &mut b.next_values,
            };
            if let Some(x) = at(arr, i) {
                *x = v;
            }
        }
        Mutation::ContextOf(i, v) => {
            if let Some(x) = at(&mut b.context_of, i) {
                *x = v;
            }
        }
        Mutation::Flag(f, i) => {
            let arr = match f {
                0 => &mut b.took_eps,
                1 => &mut b.eps_allowed,
                2 => &mut b.dones,
                _ => &mut b.truncated,
            };
            if let Some(x) = at(arr, i) {
                *x = !*x;
            }
        }
        Mutation::Episode(ret, length, stage) => b.episodes.push(EpisodeStats {
            ret,
            length,
            success: false,
            stage,
        }),
        Mutation::Episodes(k) => b.episodes.extend((0..k).map(|_| EpisodeStats {
            ret: 0.0,
            length: 5,
            success: false,
            stage: 0,
        })),
        Mutation::Ids(actor, version, stage) => {
            b.actor_id = actor;
            b.policy_version = version;
            b.stage = stage;
        }
        Mutation::Eval(e, l, unseen) => {
            b.eval = Some(EvalSummary {
                success: e,
                length: l,
                unseen_success: unseen.map(|(s, _)| s),
                unseen_length: unseen.and_then(|(_, l)| l),
            })
        }
        Mutation::Param(i, v, rename) => {
            if let Some(c) = at(&mut b.contexts, i)
                && let Some(p) = c.props.first_mut()
            {
                if rename {
                    p.name = "zzz".into();
                } else if let Some(x) = p.params.first_mut() {
                    *x = v;
                }
            }
        }
        Mutation::LongSequence(len) => {
            if let Some(c) = b.contexts.first_mut() {
                let step = c.sequence.steps[0].clone();
                c.sequence = Sequence::new(vec![step; len]);
            }
        }
        Mutation::Curriculum(kind) => match (kind, b.curriculum.as_mut()) {
            (0, _) => b.curriculum = None,
            (1, Some(c)) => {
                c.window = curriculum_state()
                    .window
                    .into_iter()
                    .cycle()
                    .take(MAX_WINDOW + 1)
                    .collect()
            }
            (2, Some(c)) => c.window.push_back(Outcome {
                ret: f32::NAN,
                success: false,
            }),
            (_, Some(c)) => c.stage += 1,
            _ => {}
        },
        Mutation::Refused(senders) => {
            for s in 0..senders {
                b.weights_refused.add(&s.to_string(), "invalid");
            }
            // Past the ledger's own bounds, as only a forger would send.
            b.weights_refused
                .0
                .insert("y".repeat(100), Default::default());
        }
    }
}

/// One byte-level change to an encoding.
#[derive(Clone, Debug)]
enum ByteEdit {
    Flip(usize, u8),
    Set(usize, u8),
    Insert(usize, Vec<u8>),
    Remove(usize, usize),
    Truncate(usize),
    /// A maximal varint (`0xfd` + 8 bytes of `0xff` is u64::MAX in bincode's encoding).
    HugeVarint(usize),
}

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(i, b)| ByteEdit::Flip(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| ByteEdit::Set(i, b)),
        (any::<usize>(), prop::collection::vec(any::<u8>(), 1..12))
            .prop_map(|(i, v)| ByteEdit::Insert(i, v)),
        (any::<usize>(), 1usize..16).prop_map(|(i, n)| ByteEdit::Remove(i, n)),
        any::<usize>().prop_map(ByteEdit::Truncate),
        any::<usize>().prop_map(ByteEdit::HugeVarint),
    ]
}

fn edit(bytes: &mut Vec<u8>, e: &ByteEdit) {
    let n = bytes.len().max(1);
    match e {
        ByteEdit::Flip(i, b) => {
            if let Some(x) = bytes.get_mut(i % n) {
                *x ^= 1 << b;
            }
        }
        ByteEdit::Set(i, b) => {
            if let Some(x) = bytes.get_mut(i % n) {
                *x = *b;
            }
        }
        ByteEdit::Insert(i, v) => {
            let at = i % (bytes.len() + 1);
            bytes.splice(at..at, v.iter().copied());
        }
        ByteEdit::Remove(i, k) => {
            let at = i % n;
            let end = (at + k).min(bytes.len());
            if at < end {
                bytes.drain(at..end);
            }
        }
        ByteEdit::Truncate(i) => bytes.truncate(i % n),
        ByteEdit::HugeVarint(i) => {
            let at = i % (bytes.len() + 1);
            bytes.splice(
                at..at,
                [0xfd, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff],
            );
        }
    }
}

/// What the learner relies on in an accepted batch, checked without `validate`.
fn check_invariants(b: &TrajectoryBatch) {
    let n = b.num_envs as u128 * b.num_steps as u128;
    assert!(n > 0, "an empty batch was accepted");
    for (name, len, want) in [
        ("obs", b.obs.len(), n * b.obs_len as u128),
        ("actions", b.actions.len(), n * b.action_width as u128),
        ("took_eps", b.took_eps.len(), n),
        ("eps_allowed", b.eps_allowed.len(), n),
        ("log_probs", b.log_probs.len(), n),
        ("values", b.values.len(), n),
        ("rewards", b.rewards.len(), n),
        ("dones", b.dones.len(), n),
        ("truncated", b.truncated.len(), n),
        ("final_values", b.final_values.len(), n),
        ("context_of", b.context_of.len(), n),
        ("next_values", b.next_values.len(), b.num_envs as u128),
    ] {
        assert_eq!(len as u128, want, "{name} accepted with a wrong length");
    }
    for v in [
        &b.obs,
        &b.actions,
        &b.log_probs,
        &b.values,
        &b.rewards,
        &b.final_values,
        &b.next_values,
    ] {
        assert!(
            v.iter().all(|x| x.is_finite() && x.abs() <= 1e6),
            "a non-finite or huge float was accepted"
        );
    }
    assert!(
        b.context_of
            .iter()
            .all(|&c| (c as usize) < b.contexts.len())
    );
    assert!(b.episodes.iter().all(|e| e.ret.is_finite() && e.length > 0));
    assert!(b.eval.is_none_or(|e| {
        (0.0..=1.0).contains(&e.success)
            && (0.0..=1e6).contains(&e.length)
            && e.unseen_success.is_some() == e.unseen_length.is_some()
            && e.unseen_success.is_none_or(|s| (0.0..=1.0).contains(&s))
            && e.unseen_length.is_none_or(|l| (0.0..=1e6).contains(&l))
    }));
    assert!(b.curriculum.as_ref().is_none_or(|c| {
        c.window.len() <= MAX_WINDOW
            && c.window.iter().all(|o| o.ret.is_finite())
            && c.stage == b.stage as usize
    }));
    assert!(b.contexts.iter().all(|c| {
        c.props
            .iter()
            .all(|p| p.params.iter().all(|x| x.is_finite()))
    }));
    for discrete in [false, true] {
        let l = limits(discrete);
        if b.validate_for(&l).is_ok() {
            assert_eq!(b.obs_len, l.obs_len);
            assert!(b.stage < l.num_stages);
            assert!(b.episodes.iter().all(|e| e.length <= l.max_episode_length));
            let window = (b.num_steps as u128 + l.max_episode_length as u128) * b.num_envs as u128;
            assert!(b.episodes.len() as u128 <= window);
            if let ActionSpace::Discrete { n } = l.action {
                assert!(b.actions.iter().zip(&b.took_eps).all(|(&a, &eps)| {
                    a.fract() == 0.0 && a >= 0.0 && (a < n as f32 || eps && a == n as f32)
                }));
            }
        }
    }
}

/// Decodes `bytes`; panics (the failure) if decoding panics or accepts a bad batch.
fn decode_checked(bytes: &[u8]) {
    if let Ok(Message::Trajectory(b)) = wire::decode(bytes) {
        check_invariants(&b);
    }
}

#[derive(Clone, Debug)]
enum Round {
    Structured(usize, Vec<Mutation>),
    Bytes(usize, Vec<ByteEdit>),
}

fn round(seeds: usize) -> impl Strategy<Value = Round> {
    prop_oneof![
        (0..seeds, prop::collection::vec(mutation(), 1..4))
            .prop_map(|(s, m)| Round::Structured(s, m)),
        (0..seeds, prop::collection::vec(byte_edit(), 1..6)).prop_map(|(s, e)| Round::Bytes(s, e)),
    ]
}

fn input(corpus: &[Vec<u8>], r: &Round) -> Vec<u8> {
    match r {
        Round::Structured(s, muts) => match wire::decode(&corpus[*s]) {
            Ok(Message::Trajectory(mut b)) => {
                for m in muts {
                    apply(&mut b, m);
                }
                wire::encode(&Message::Trajectory(b))
            }
            // Other kinds get byte edits only.
            _ => corpus[*s].clone(),
        },
        Round::Bytes(s, edits) => {
            let mut bytes = corpus[*s].clone();
            for e in edits {
                edit(&mut bytes, e);
            }
            bytes
        }
    }
}

#[test]
fn decode_survives_mutated_messages() {
    let seconds: f64 = std::env::var("PLATO_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3.0);
    let seed: u64 = std::env::var("PLATO_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64)
        });
    let corpus = load_corpus();
    assert!(corpus.len() >= 5, "the corpus lost its seeds");
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &key),
    );
    let strategy = round(corpus.len());
    let deadline = Instant::now() + Duration::from_secs_f64(seconds);
    let (mut rounds, mut accepted) = (0u64, 0u64);
    while Instant::now() < deadline {
        let r = strategy.new_tree(&mut runner).expect("a round").current();
        let bytes = input(&corpus, &r);
        if catch_unwind(AssertUnwindSafe(|| decode_checked(&bytes))).is_err() {
            let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/fuzz-crashes");
            let _ = std::fs::create_dir_all(&dir);
            let path = dir.join(format!("crash-{seed}-{rounds}.bin"));
            let _ = std::fs::write(&path, &bytes);
            panic!(
                "round {rounds} (PLATO_FUZZ_SEED={seed}) failed on {r:?}; input in {}",
                path.display()
            );
        }
        if wire::decode(&bytes).is_ok() {
            accepted += 1;
        }
        rounds += 1;
    }
    eprintln!("wire fuzz: {rounds} rounds in {seconds} s, {accepted} accepted, seed {seed}");
    assert!(rounds > 0);
}
