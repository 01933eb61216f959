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
    if best.size() <= 2 {
        // A literal: nothing is smaller.
        return best;
    }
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
/// `&`, `|` and `!`, for one inside `[lower, upper]`. Truth tables over at most
/// [`EXACT_VARS`] variables fit a `u32`; each truth table is kept once, at its smallest size.
fn exact(
    bdd: &mut Bdd,
    lower: Node,
    upper: Node,
    vars: &[u32],
    atoms: &[Proposition],
    bound: usize,
) -> Option<BoolFormula> {
    #[derive(Clone, Copy)]
    enum E {
        Lit(u32, bool),
        Not(usize),
        And(usize, usize),
        Or(usize, usize),
    }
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

    // Expression arena: node, truth table, size as a flattened BoolFormula, and kind
    // (1: conjunction, 2: disjunction) so that nested same-kind nodes merge when sized.
    struct Search<'a> {
        nodes: Vec<(E, u32, usize, u8)>,
        by_size: Vec<Vec<usize>>,
        seen: rustc_hash::FxHashSet<u32>,
        best: Option<usize>,
        bound: usize,
        fits: &'a dyn Fn(u32) -> bool,
    }
    impl Search<'_> {
        fn insert(&mut self, e: E, t: u32, size: usize, kind: u8) {
            if size >= self.bound || !self.seen.insert(t) {
                return;
            }
            self.nodes.push((e, t, size, kind));
            let id = self.nodes.len() - 1;
            if (self.fits)(t) && self.best.is_none_or(|b| self.nodes[b].2 > size) {
                self.best = Some(id);
            }
            self.by_size[size].push(id);
        }
    }
    let mut sr = Search {
        nodes: Vec::new(),
        by_size: vec![Vec::new(); bound + 1],
        seen: rustc_hash::FxHashSet::default(),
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
        sr.insert(E::Lit(v, true), t, 1, 0);
        sr.insert(E::Lit(v, false), !t & mask, 2, 0);
    }
    for size in 1..bound {
        if sr.best.is_some_and(|b| sr.nodes[b].2 <= size) {
            break;
        }
        let current = sr.by_size[size].clone();
        for id in current {
            let (e, t, s, _) = sr.nodes[id];
            if !matches!(e, E::Lit(..) | E::Not(_)) {
                sr.insert(E::Not(id), !t & mask, s + 1, 0);
            }
        }
        for sa in 1..=size / 2 {
            let (left, right) = (sr.by_size[sa].clone(), sr.by_size[size - sa].clone());
            for &a in &left {
                for &b in &right {
                    let (ta, ka) = (sr.nodes[a].1, sr.nodes[a].3);
                    let (tb, kb) = (sr.nodes[b].1, sr.nodes[b].3);
                    let and_size = size + 1 - usize::from(ka == 1) - usize::from(kb == 1);
                    let or_size = size + 1 - usize::from(ka == 2) - usize::from(kb == 2);
                    sr.insert(E::And(a, b), ta & tb, and_size, 1);
                    sr.insert(E::Or(a, b), ta | tb, or_size, 2);
                }
            }
        }
    }
    fn build(nodes: &[(E, u32, usize, u8)], id: usize, atoms: &[Proposition]) -> BoolFormula {
        match nodes[id].0 {
            E::Lit(v, p) => literal(v, p, atoms),
            E::Not(a) => !build(nodes, a, atoms),
            E::And(a, b) => BoolFormula::and([build(nodes, a, atoms), build(nodes, b, atoms)]),
            E::Or(a, b) => BoolFormula::or([build(nodes, a, atoms), build(nodes, b, atoms)]),
        }
    }
    sr.best.map(|b| build(&sr.nodes, b, atoms))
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
