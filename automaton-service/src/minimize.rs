//! Small Boolean formulae for sets of assignments.
//!
//! Each reach and avoid of a reach-avoid sequence is a set of assignments, given as a BDD over
//! the atoms. The policy reads it as a formula, so it should be as small as we can make it, with
//! assignments the environment can never produce treated as don't-cares (the paper's Appendix
//! "Boolean Formula Construction"). We take the smallest of:
//! - an irredundant sum of products of the set (Minato–Morreale ISOP within the don't-care
//!   interval), algebraically factored;
//! - the negation of the same for the complement (so "everything but a" prints as `!a`);
//! - for at most [`EXACT_VARS`] relevant atoms, an exhaustive search for the smallest formula
//!   built from literals, `&` and `|` that lies in the interval.

use proto::{BoolFormula, Proposition};
use rustc_hash::FxHashMap;

use crate::bdd::{Bdd, Cube, FALSE, Node, TRUE};

/// Above this many relevant atoms, only the ISOP-based candidates are tried.
pub const EXACT_VARS: usize = 3;

/// The smallest formula `f` found with `label ∧ care ⇒ f ⇒ label ∨ ¬care`.
pub fn minimize(bdd: &mut Bdd, label: Node, care: Node, atoms: &[Proposition]) -> BoolFormula {
    let lower = bdd.and(label, care);
    let not_care = bdd.not(care);
    let upper = bdd.or(label, not_care);
    if lower == FALSE {
        return BoolFormula::False;
    }
    if upper == TRUE {
        return BoolFormula::True;
    }
    let (cubes, _) = bdd.isop(lower, upper);
    let mut best = factor(&cubes, atoms);
    let not_label = bdd.not(label);
    let clower = bdd.and(not_label, care);
    let cupper = bdd.or(not_label, not_care);
    let (ccubes, _) = bdd.isop(clower, cupper);
    let complement = negate(factor(&ccubes, atoms));
    if complement.size() < best.size() {
        best = complement;
    }
    let mut relevant = bdd.support(lower);
    for v in bdd.support(upper) {
        if !relevant.contains(&v) {
            relevant.push(v);
        }
    }
    relevant.sort_unstable();
    if relevant.len() <= EXACT_VARS
        && best.size() > 3
        && let Some(f) = exact(bdd, lower, upper, &relevant, atoms, best.size())
        && f.size() < best.size()
    {
        best = f;
    }
    best
}

fn literal(v: u32, positive: bool, atoms: &[Proposition]) -> BoolFormula {
    let p = BoolFormula::Prop(atoms[v as usize].clone());
    if positive { p } else { !p }
}

/// Greedy algebraic factoring of a sum of products: pull out the most frequent literal.
fn factor(cubes: &[Cube], atoms: &[Proposition]) -> BoolFormula {
    if cubes.is_empty() {
        return BoolFormula::False;
    }
    if cubes.iter().any(|c| c.is_empty()) {
        return BoolFormula::True;
    }
    if cubes.len() == 1 {
        return BoolFormula::and(cubes[0].iter().map(|&(v, p)| literal(v, p, atoms)));
    }
    let mut counts: FxHashMap<(u32, bool), usize> = FxHashMap::default();
    for c in cubes {
        for &l in c {
            *counts.entry(l).or_default() += 1;
        }
    }
    let best = counts
        .iter()
        .max_by_key(|(l, n)| (**n, std::cmp::Reverse(**l)))
        .map(|(l, n)| (*l, *n));
    match best {
        Some((lit, n)) if n > 1 => {
            let (with, without): (Vec<Cube>, Vec<Cube>) =
                cubes.iter().cloned().partition(|c| c.contains(&lit));
            let inner: Vec<Cube> = with
                .into_iter()
                .map(|c| c.into_iter().filter(|l| *l != lit).collect())
                .collect();
            let factored = BoolFormula::and([literal(lit.0, lit.1, atoms), factor(&inner, atoms)]);
            if without.is_empty() {
                factored
            } else {
                BoolFormula::or([factored, factor(&without, atoms)])
            }
        }
        _ => BoolFormula::or(
            cubes
                .iter()
                .map(|c| BoolFormula::and(c.iter().map(|&(v, p)| literal(v, p, atoms)))),
        ),
    }
}

/// Negation pushed through one level when that is smaller: `!(a | b)` vs `!a & !b`.
fn negate(f: BoolFormula) -> BoolFormula {
    let plain = !f.clone();
    let pushed = match &f {
        BoolFormula::Or(xs) => BoolFormula::and(xs.iter().cloned().map(|x| !x)),
        BoolFormula::And(xs) => BoolFormula::or(xs.iter().cloned().map(|x| !x)),
        _ => plain.clone(),
    };
    if pushed.size() < plain.size() {
        pushed
    } else {
        plain
    }
}

/// Exhaustive search, by increasing size, over formulae on `vars` built from literals with
/// binary `&` and `|` (and a negation on top), for one inside `[lower, upper]`. Truth tables
/// over at most [`EXACT_VARS`] variables fit a `u16`.
fn exact(
    bdd: &mut Bdd,
    lower: Node,
    upper: Node,
    vars: &[u32],
    atoms: &[Proposition],
    bound: usize,
) -> Option<BoolFormula> {
    let n = vars.len();
    let rows = 1usize << n;
    let mask: u32 = if rows == 32 {
        u32::MAX
    } else {
        (1u32 << rows) - 1
    };
    let table = |bdd: &Bdd, f: Node| -> u32 {
        let mut t = 0u32;
        for m in 0..rows {
            let val = bdd.eval(f, |v| {
                vars.iter()
                    .position(|&x| x == v)
                    .is_some_and(|i| m >> i & 1 == 1)
            });
            if val {
                t |= 1 << m;
            }
        }
        t
    };
    let lo = table(bdd, lower);
    let hi = table(bdd, upper);
    let fits = |t: u32| t & lo == lo && t & !hi & mask == 0;
    // by_size[s]: truth table -> a formula with s nodes (the first found).
    struct Search<'a> {
        by_size: Vec<Vec<(u32, BoolFormula)>>,
        seen: FxHashMap<u32, usize>,
        best: Option<BoolFormula>,
        bound: usize,
        fits: &'a dyn Fn(u32) -> bool,
    }
    impl Search<'_> {
        fn insert(&mut self, t: u32, f: BoolFormula) {
            let s = f.size();
            if s >= self.bound || self.seen.contains_key(&t) {
                return;
            }
            self.seen.insert(t, s);
            if (self.fits)(t) && self.best.as_ref().is_none_or(|b| b.size() > s) {
                self.best = Some(f.clone());
            }
            self.by_size[s].push((t, f));
        }
    }
    let mut search = Search {
        by_size: vec![Vec::new(); bound + 1],
        seen: FxHashMap::default(),
        best: None,
        bound,
        fits: &fits,
    };
    for (i, &v) in vars.iter().enumerate() {
        let mut t = 0u32;
        for m in 0..rows {
            if m >> i & 1 == 1 {
                t |= 1 << m;
            }
        }
        search.insert(t, literal(v, true, atoms));
        search.insert(!t & mask, literal(v, false, atoms));
    }
    for size in 1..bound {
        // Every formula of at most `size` nodes has been generated by now.
        if search.best.as_ref().is_some_and(|b| b.size() <= size) {
            break;
        }
        let negs: Vec<(u32, BoolFormula)> = search.by_size[size]
            .iter()
            .filter(|(_, f)| !matches!(f, BoolFormula::Not(_) | BoolFormula::Prop(_)))
            .map(|(t, f)| (!t & mask, !f.clone()))
            .collect();
        for (t, f) in negs {
            search.insert(t, f);
        }
        for sa in 1..=size / 2 {
            let sb = size - sa;
            let left = search.by_size[sa].clone();
            let right = search.by_size[sb].clone();
            for (ta, fa) in &left {
                for (tb, fb) in &right {
                    search.insert(ta & tb, BoolFormula::and([fa.clone(), fb.clone()]));
                    search.insert(ta | tb, BoolFormula::or([fa.clone(), fb.clone()]));
                }
            }
        }
    }
    search.best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn atoms(n: usize) -> Vec<Proposition> {
        (0..n).map(|i| Proposition::atom(format!("p{i}"))).collect()
    }

    fn exclusive(bdd: &mut Bdd, n: u32) -> Node {
        // at most one of 0..n
        let mut care = TRUE;
        for i in 0..n {
            for j in i + 1..n {
                let a = bdd.var(i);
                let b = bdd.var(j);
                let both = bdd.and(a, b);
                let nb = bdd.not(both);
                care = bdd.and(care, nb);
            }
        }
        care
    }

    #[test]
    fn dont_cares_shrink_labels() {
        let mut bdd = Bdd::new();
        let at = atoms(3);
        let care = exclusive(&mut bdd, 3);
        // p0 & !p1 & !p2 under exclusivity is just p0.
        let cube = bdd.cube(&[(0, true), (1, false), (2, false)]);
        assert_eq!(minimize(&mut bdd, cube, care, &at).to_string(), "p0");
        // !p0 & !p1 & !p2 (nothing true) stays a conjunction of negations or its complement.
        let none = bdd.cube(&[(0, false), (1, false), (2, false)]);
        let f = minimize(&mut bdd, none, care, &at);
        assert!(f.size() <= 6, "{f}");
        // Without constraints, p0 | p1 is found as such.
        let a = bdd.var(0);
        let b = bdd.var(1);
        let ab = bdd.or(a, b);
        assert_eq!(minimize(&mut bdd, ab, TRUE, &at).to_string(), "p0 | p1");
        let nab = bdd.not(ab);
        assert_eq!(minimize(&mut bdd, nab, TRUE, &at).to_string(), "!(p0 | p1)");
    }

    #[test]
    fn result_always_lies_in_the_interval() {
        let at = atoms(5);
        let mut bdd = Bdd::new();
        let mut rng = 0x9e3779b97f4a7c15u64;
        for _ in 0..300 {
            let mut f = FALSE;
            for m in 0..32u32 {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                if rng.is_multiple_of(3) {
                    let lits: Vec<(u32, bool)> = (0..5).map(|v| (v, m >> v & 1 == 1)).collect();
                    let c = bdd.cube(&lits);
                    f = bdd.or(f, c);
                }
            }
            let care = if rng.is_multiple_of(2) {
                TRUE
            } else {
                exclusive(&mut bdd, 5)
            };
            let g = minimize(&mut bdd, f, care, &at);
            for m in 0..32u32 {
                let assignment = |v: u32| m >> v & 1 == 1;
                if !bdd.eval(care, assignment) {
                    continue;
                }
                let want = bdd.eval(f, assignment);
                let got = g.eval(&mut |p| {
                    let i: u32 = p.name[1..].parse().unwrap();
                    m >> i & 1 == 1
                });
                assert_eq!(want, got, "{g}");
            }
        }
    }
}
