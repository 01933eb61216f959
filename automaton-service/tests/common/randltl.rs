//! A seeded generator of random LTL formulae shaped like Spot's `randltl` (4 atoms, every
//! operator at equal priority, atoms at three times that): the random-formula benchmark's
//! workload, and the reduction test's.

use proto::Ltl;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The operators of the generator, each at priority 1 (`randltl`'s default), atoms at 3.
#[derive(Clone, Copy)]
enum Op {
    Not,
    X,
    F,
    G,
    And,
    Or,
    Implies,
    Equiv,
    Xor,
    U,
    R,
    W,
    M,
}

const UNARY: [Op; 4] = [Op::Not, Op::X, Op::F, Op::G];
const ALL: [Op; 13] = [
    Op::Not,
    Op::X,
    Op::F,
    Op::G,
    Op::And,
    Op::Or,
    Op::Implies,
    Op::Equiv,
    Op::Xor,
    Op::U,
    Op::R,
    Op::W,
    Op::M,
];
const ATOMS: [&str; 4] = ["a", "b", "c", "d"];

/// A random formula of exactly `size` nodes (a leaf is 1, an operator 1 plus its operands).
pub fn random_formula(rng: &mut ChaCha8Rng, size: usize) -> Ltl {
    if size <= 1 {
        // Atoms at priority 3 each, true and false at 1.
        let k = rng.random_range(0..ATOMS.len() * 3 + 2);
        return match k {
            k if k < ATOMS.len() * 3 => Ltl::atom(ATOMS[k / 3]),
            k if k == ATOMS.len() * 3 => Ltl::True,
            _ => Ltl::False,
        };
    }
    let op = if size == 2 {
        UNARY[rng.random_range(0..UNARY.len())]
    } else {
        ALL[rng.random_range(0..ALL.len())]
    };
    let b = Box::new;
    let unary = |rng: &mut ChaCha8Rng| b(random_formula(rng, size - 1));
    let binary = |rng: &mut ChaCha8Rng| {
        let left = rng.random_range(1..size - 1);
        (
            b(random_formula(rng, left)),
            b(random_formula(rng, size - 1 - left)),
        )
    };
    match op {
        Op::Not => Ltl::Not(unary(rng)),
        Op::X => Ltl::Next(unary(rng)),
        Op::F => Ltl::Finally(unary(rng)),
        Op::G => Ltl::Globally(unary(rng)),
        _ => {
            let (x, y) = binary(rng);
            match op {
                Op::And => Ltl::And(vec![*x, *y]),
                Op::Or => Ltl::Or(vec![*x, *y]),
                Op::Implies => Ltl::Implies(x, y),
                Op::Equiv => Ltl::Equiv(x, y),
                Op::Xor => Ltl::Xor(x, y),
                Op::U => Ltl::Until(x, y),
                Op::R => Ltl::Release(x, y),
                Op::W => Ltl::WeakUntil(x, y),
                _ => Ltl::StrongRelease(x, y),
            }
        }
    }
}

/// `n` formulae of tree size 15–30 from `seed`, the benchmark's set for the same seed.
pub fn random_formulas(seed: u64, n: usize) -> Vec<Ltl> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let size = rng.random_range(15..=30);
            random_formula(&mut rng, size)
        })
        .collect()
}
