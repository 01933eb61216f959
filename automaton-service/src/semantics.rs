//! Exact LTL semantics on ultimately periodic words `u·v^ω`, and exact LDBA acceptance of such
//! words. These are the references the translation is tested against.

use proto::{Ltl, Proposition};
use rustc_hash::FxHashMap;

use crate::automaton::Ldba;
use crate::graph::tarjan;

/// The word `letters[..loop_start] · (letters[loop_start..])^ω`. Each letter is the set of true
/// propositions, as a bitmask over a proposition list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lasso {
    pub letters: Vec<u64>,
    pub loop_start: usize,
}

impl Lasso {
    /// Position after `i`.
    pub fn succ(&self, i: usize) -> usize {
        if i + 1 < self.letters.len() {
            i + 1
        } else {
            self.loop_start
        }
    }

    fn valid(&self) -> bool {
        self.loop_start < self.letters.len()
    }
}

/// Whether `word` (over `props`: bit `i` of a letter is `props[i]`) satisfies `f`.
pub fn holds(f: &Ltl, props: &[Proposition], word: &Lasso) -> bool {
    assert!(word.valid(), "a lasso needs a non-empty loop");
    let index: FxHashMap<&Proposition, usize> =
        props.iter().enumerate().map(|(i, p)| (p, i)).collect();
    eval(f, &index, word)[0]
}

fn eval(f: &Ltl, index: &FxHashMap<&Proposition, usize>, w: &Lasso) -> Vec<bool> {
    let n = w.letters.len();
    let pointwise2 = |a: Vec<bool>, b: Vec<bool>, op: fn(bool, bool) -> bool| -> Vec<bool> {
        a.into_iter().zip(b).map(|(x, y)| op(x, y)).collect()
    };
    // Fixpoint of res[i] = base(i) ∘ step(i, res[succ i]), from `init` (false: least, true: greatest).
    let fix = |init: bool, f: &dyn Fn(usize, bool) -> bool| -> Vec<bool> {
        let mut res = vec![init; n];
        loop {
            let mut changed = false;
            for i in (0..n).rev() {
                let v = f(i, res[w.succ(i)]);
                if v != res[i] {
                    res[i] = v;
                    changed = true;
                }
            }
            if !changed {
                return res;
            }
        }
    };
    match f {
        Ltl::True => vec![true; n],
        Ltl::False => vec![false; n],
        Ltl::Atom(p) => match index.get(p) {
            Some(&bit) => w.letters.iter().map(|l| l >> bit & 1 == 1).collect(),
            None => vec![false; n],
        },
        Ltl::Not(a) => eval(a, index, w).into_iter().map(|x| !x).collect(),
        Ltl::And(xs) => xs.iter().fold(vec![true; n], |acc, x| {
            pointwise2(acc, eval(x, index, w), |a, b| a && b)
        }),
        Ltl::Or(xs) => xs.iter().fold(vec![false; n], |acc, x| {
            pointwise2(acc, eval(x, index, w), |a, b| a || b)
        }),
        Ltl::Xor(a, b) => pointwise2(eval(a, index, w), eval(b, index, w), |a, b| a != b),
        Ltl::Implies(a, b) => pointwise2(eval(a, index, w), eval(b, index, w), |a, b| !a || b),
        Ltl::Equiv(a, b) => pointwise2(eval(a, index, w), eval(b, index, w), |a, b| a == b),
        Ltl::Next(a) => {
            let v = eval(a, index, w);
            (0..n).map(|i| v[w.succ(i)]).collect()
        }
        Ltl::Finally(a) => {
            let v = eval(a, index, w);
            fix(false, &|i, next| v[i] || next)
        }
        Ltl::Globally(a) => {
            let v = eval(a, index, w);
            fix(true, &|i, next| v[i] && next)
        }
        Ltl::Until(a, b) | Ltl::WeakUntil(a, b) => {
            let (va, vb) = (eval(a, index, w), eval(b, index, w));
            fix(matches!(f, Ltl::WeakUntil(..)), &|i, next| {
                vb[i] || (va[i] && next)
            })
        }
        Ltl::Release(a, b) | Ltl::StrongRelease(a, b) => {
            let (va, vb) = (eval(a, index, w), eval(b, index, w));
            fix(matches!(f, Ltl::Release(..)), &|i, next| {
                vb[i] && (va[i] || next)
            })
        }
    }
}

/// Whether the LDBA accepts `word` (over `props`): some run, choosing ε-jumps freely, takes
/// accepting edges infinitely often. Decided on the finite product of states and positions.
pub fn accepts(ldba: &Ldba, props: &[Proposition], word: &Lasso) -> bool {
    assert!(word.valid(), "a lasso needs a non-empty loop");
    let n = word.letters.len();
    let truth: Vec<Vec<bool>> = word
        .letters
        .iter()
        .map(|l| {
            ldba.atoms
                .iter()
                .map(|a| {
                    props
                        .iter()
                        .position(|p| p == a)
                        .is_some_and(|bit| l >> bit & 1 == 1)
                })
                .collect()
        })
        .collect();
    // Product node (q, i) = q * n + i. Letter moves carry the acceptance mark.
    let node = |q: usize, i: usize| q * n + i;
    let total = ldba.num_states() * n;
    let mut succ: Vec<Vec<(usize, bool)>> = vec![Vec::new(); total];
    for q in 0..ldba.num_states() {
        for i in 0..n {
            if let Ok(step) = ldba.step(q, &truth[i]) {
                succ[node(q, i)].push((node(step.next, word.succ(i)), step.accepting));
            }
            for &t in ldba.epsilon(q) {
                succ[node(q, i)].push((node(t, i), false));
            }
        }
    }
    // Reachable part from (initial, 0).
    let mut reach = vec![false; total];
    let mut stack = vec![node(ldba.initial, 0)];
    let mut order = Vec::new();
    while let Some(v) = stack.pop() {
        if reach[v] {
            continue;
        }
        reach[v] = true;
        order.push(v);
        stack.extend(succ[v].iter().map(|&(t, _)| t));
    }
    let comps = tarjan(&order, |v| succ[v].iter().map(|&(t, _)| t).collect());
    let mut comp = vec![usize::MAX; total];
    for (ci, c) in comps.iter().enumerate() {
        for &v in c {
            comp[v] = ci;
        }
    }
    order
        .iter()
        .any(|&v| succ[v].iter().any(|&(t, acc)| acc && comp[t] == comp[v]))
}
