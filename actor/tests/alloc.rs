//! Steps that finish no episode allocate nothing (a counting global allocator, per thread).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use actor::Curriculum;
use actor::env::{ActionSpace, EnvConfig, EnvKind, EnvRng};
use actor::random_episodes::{FixedTask, TaskArg};
use actor::vec_env::{TaskSource, VecEnv};
use rand::{Rng, SeedableRng};

struct Counting;

thread_local! {
    static COUNT: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        COUNT.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        COUNT.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

fn allocations() -> usize {
    COUNT.with(Cell::get)
}

fn check(kind: EnvKind, source: &mut dyn TaskSource) {
    let n = 8;
    let mut v = VecEnv::new(&EnvConfig::new(kind), n, 3, source);
    let w = v.action_space().width();
    let mut rng = EnvRng::seed_from_u64(1);
    let mut actions = vec![0.0f32; n * w];
    let mut eps = vec![false; n];
    let mut quiet = 0;
    for _ in 0..4000 {
        for i in 0..n {
            match v.action_space() {
                ActionSpace::Continuous { .. } => {
                    for a in &mut actions[i * w..(i + 1) * w] {
                        *a = rng.random_range(-1.0..=1.0);
                    }
                }
                ActionSpace::Discrete { n: k } => actions[i] = rng.random_range(0..k) as f32,
            }
            eps[i] = rng.random::<f64>() < 0.02;
        }
        let before = allocations();
        v.step(&actions, &eps, source).unwrap();
        let after = allocations();
        let ended = v.terminated().iter().chain(v.truncated()).any(|&e| e);
        if !ended {
            assert_eq!(
                after, before,
                "{kind}: a step without episode end allocated"
            );
            quiet += 1;
        }
    }
    assert!(
        quiet > 1000,
        "{kind}: only {quiet} steps without an episode end"
    );
}

#[test]
fn stepping_does_not_allocate() {
    for kind in EnvKind::ALL {
        // Sequence tasks (stage 5 has disjunctions, avoids and reach-stay ε steps).
        let mut c = Curriculum::paper(kind, 1);
        c.set_stage(4);
        check(kind, &mut c);
        // LTL tasks through their LDBA.
        let formula = match kind {
            EnvKind::RgbZone => "psi2",
            EnvKind::Xyz => "phi11",
            EnvKind::Xyxy => "psi13",
            EnvKind::Fallout => "phi22",
        };
        let arg = actor::random_episodes::parse_task_arg(formula).unwrap();
        assert!(matches!(arg, TaskArg::Formula(_)));
        check(kind, &mut FixedTask::new(arg));
    }
}
