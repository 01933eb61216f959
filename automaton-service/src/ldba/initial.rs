//! The initial component (SEJK16 Def. 4–5, EKS20 Def. 3.2 and 3.4; the design doc's "Initial
//! component" and "The after-function"): unfolding, the after-function on unfolded states, and
//! the one-shot co-safety obligations that decide where ε-jumps may wait.

use rustc_hash::{FxHashMap, FxHashSet};

use super::Translator;
use crate::bdd::{FALSE, MEMO_BYTES, Node, TRUE};
use crate::formula::{FormulaId, Node as N};

/// One af-successor of an initial-component state and the letters that lead to it (SEJK16
/// Def. 5, by letter class), what [`Translator::af_successors`] returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AfSuccessor {
    /// The successor, an unfolded af-state; never `ff`.
    pub state: Node,
    /// The letters that lead to it, within the alphabet.
    pub label: Node,
    /// Whether some residual leading to it owes no one-shot obligation, so jumps from it need
    /// not wait for the initial component to discharge one (Owl's "blocking co-safety").
    pub unblocked: bool,
    /// One residual (next-step obligations) leading to it, from which its formula is read back.
    pub residual: Node,
}

impl Translator {
    /// Unfolding (SEJK16 Def. 4, EKS20 Def. 3.4): every `F G U W R M` is expanded once by its
    /// fixpoint law (`F ψ ≡ ψ ∨ X F ψ`, `G ψ ≡ ψ ∧ X G ψ`, …) so the current letter's literals
    /// are explicit; temporal variables then denote next-step obligations.
    pub fn unfold(&mut self, f: FormulaId) -> Node {
        self.unfold_in(f, false)
    }

    /// [`Self::unfold`], and with `lazy`, lazy `F θ` as in [`Self::unfold_initial`].
    fn unfold_in(&mut self, f: FormulaId, lazy: bool) -> Node {
        let memo = if lazy {
            &self.lazy_unfold_memo
        } else {
            &self.unfold_memo
        };
        if let Some(&n) = memo.get(&f) {
            return n;
        }
        let node = self.arena.node(f).clone();
        let r = match node {
            N::Fin(a) if lazy && !self.arena.info(a).cosafety => self.lazy_var_of(f),
            N::Tt => TRUE,
            N::Ff => FALSE,
            N::Lit { atom, positive } => self.bdd.lit(atom, positive),
            N::And(xs) => {
                let mut acc = TRUE;
                for &x in xs.iter() {
                    let u = self.unfold_in(x, lazy);
                    acc = self.bdd.and(acc, u);
                }
                acc
            }
            N::Or(xs) => {
                let mut acc = FALSE;
                for &x in xs.iter() {
                    let u = self.unfold_in(x, lazy);
                    acc = self.bdd.or(acc, u);
                }
                acc
            }
            // `X h` with `h` temporal is `h` as a next-step obligation, which is what the
            // variable of `h` already means: one variable for both keeps states canonical.
            N::X(h)
                if matches!(
                    self.arena.node(h),
                    N::Fin(_) | N::Glob(_) | N::U(..) | N::W(..) | N::R(..) | N::M(..)
                ) =>
            {
                self.var(h)
            }
            N::X(_) => self.var(f),
            N::Fin(a) => {
                let u = self.unfold_in(a, lazy);
                let v = self.var(f);
                self.bdd.or(u, v)
            }
            N::Glob(a) => {
                let u = self.unfold_in(a, lazy);
                let v = self.var(f);
                self.bdd.and(u, v)
            }
            N::U(a, b) | N::W(a, b) => {
                let ua = self.unfold_in(a, lazy);
                let ub = self.unfold_in(b, lazy);
                let v = self.var(f);
                let t = self.bdd.and(ua, v);
                self.bdd.or(ub, t)
            }
            N::R(a, b) | N::M(a, b) => {
                let ua = self.unfold_in(a, lazy);
                let ub = self.unfold_in(b, lazy);
                let v = self.var(f);
                let t = self.bdd.or(ua, v);
                self.bdd.and(ub, t)
            }
        };
        self.bdd.meter().charge(MEMO_BYTES);
        if lazy {
            self.lazy_unfold_memo.insert(f, r);
        } else {
            self.unfold_memo.insert(f, r);
        }
        r
    }

    /// The unfolding of an initial-component state: [`Self::unfold`], or with `lazy`
    /// set, the same with every `F θ` (θ not co-safety) left as its lazy variable, a pending
    /// obligation that only an ε-jump starts ([`Self::lazy_jumps`]).
    pub(super) fn unfold_initial(&mut self, f: FormulaId) -> Node {
        self.unfold_in(f, self.lazy)
    }

    /// The ε-jumps that start a lazy `F θ` of an initial-component state `q` now: `q` with
    /// that variable replaced by the unfolding of `θ`. `q` itself waits (its lazy variable is
    /// `F θ` again after every letter), so `q` and its starts together accept `F θ`'s words:
    /// `q` is monotone in the variable, and `f(θ ∨ X F θ) = f(θ) ∨ f(X F θ)` for monotone `f`.
    pub(super) fn lazy_jumps(&mut self, q: Node) -> Vec<Node> {
        let lazy: Vec<u32> = self
            .bdd
            .support(q)
            .into_iter()
            .filter(|&v| self.is_lazy_var(v))
            .collect();
        let mut out = Vec::new();
        for v in lazy {
            self.bdd.meter().tick();
            let Some(f) = self.formula_of_var(v) else {
                continue;
            };
            let N::Fin(theta) = *self.arena.node(f) else {
                continue;
            };
            let start = self.unfold_initial(theta);
            let t = self.bdd.compose(q, &mut |_, w| (w == v).then_some(start));
            let t = self.simplified_state(t);
            if t != FALSE && t != q && !out.contains(&t) {
                out.push(t);
            }
        }
        out
    }

    /// `f` read as an obligation on the next position, in the variable convention of unfolded
    /// states: `F G U W R M` are their own variables, literals and `X` get an extra `X`.
    pub(super) fn next_bdd(&mut self, f: FormulaId) -> Node {
        match self.arena.node(f).clone() {
            N::Tt => TRUE,
            N::Ff => FALSE,
            N::And(xs) => {
                let mut acc = TRUE;
                for &x in xs.iter() {
                    let b = self.next_bdd(x);
                    acc = self.bdd.and(acc, b);
                }
                acc
            }
            N::Or(xs) => {
                let mut acc = FALSE;
                for &x in xs.iter() {
                    let b = self.next_bdd(x);
                    acc = self.bdd.or(acc, b);
                }
                acc
            }
            N::Lit { .. } | N::X(_) => {
                let x = self.arena.next(f);
                self.var(x)
            }
            _ => self.var(f),
        }
    }

    /// The after-function on a residual (EKS20 Def. 3.2, with eager unfolding): given the
    /// next-step obligations left once the current letter is fixed, the next unfolded state.
    pub(super) fn af_residual(&mut self, residual: Node) -> Node {
        self.af_residual_in(residual, false)
    }

    /// [`Self::af_residual`], and with `lazy`, lazy `F θ` kept pending (their variables map to
    /// themselves) while the others unfold by [`Self::unfold_initial`].
    fn af_residual_in(&mut self, residual: Node, lazy: bool) -> Node {
        if residual <= TRUE {
            return residual;
        }
        let memo = if lazy {
            &self.lazy_succ_memo
        } else {
            &self.succ_memo
        };
        if let Some(&s) = memo.get(&residual) {
            return s;
        }
        let n_atoms = self.n_atoms;
        let mut map = FxHashMap::default();
        for v in self.bdd.support(residual) {
            if v >= n_atoms
                && !self.is_lazy_var(v)
                && let Some(g) = self.next_formula(v)
            {
                let u = self.unfold_in(g, lazy);
                map.insert(v, u);
            }
        }
        let s = self.bdd.compose(residual, &mut |_, v| map.get(&v).copied());
        self.bdd.meter().charge(MEMO_BYTES);
        if lazy {
            self.lazy_succ_memo.insert(residual, s);
        } else {
            self.succ_memo.insert(residual, s);
        }
        s
    }

    /// The letter classes of an unfolded state: `(residual, label)` pairs, labels restricted to
    /// the alphabet and non-empty.
    pub(super) fn letter_classes(&mut self, state: Node) -> Vec<(Node, Node)> {
        if let Some(c) = self.cof_memo.get(&state) {
            return c.clone();
        }
        let raw = self.bdd.cofactors_below(state, self.n_atoms);
        let mut out = Vec::with_capacity(raw.len());
        for (res, label) in raw {
            let l = self.bdd.and(label, self.care);
            if l != FALSE {
                out.push((res, l));
            }
        }
        self.bdd
            .meter()
            .charge(MEMO_BYTES + out.len() * size_of::<(Node, Node)>());
        self.cof_memo.insert(state, out.clone());
        out
    }

    /// The af-successors of an unfolded state, by letter class (SEJK16 Def. 5): one per
    /// successor, with the letters that lead to it. `ff` successors are omitted.
    pub fn af_successors(&mut self, state: Node) -> Vec<AfSuccessor> {
        let mut out: Vec<AfSuccessor> = Vec::new();
        for (res, label) in self.letter_classes(state) {
            self.bdd.meter().tick();
            let s = self.af_residual_in(res, self.lazy);
            let s = self.simplified_state(s);
            if s == FALSE {
                continue;
            }
            let unblocked = !self.owes_one_shot(res);
            if let Some(slot) = out.iter_mut().find(|t| t.state == s) {
                slot.label = self.bdd.or(slot.label, label);
                slot.unblocked |= unblocked;
            } else {
                out.push(AfSuccessor {
                    state: s,
                    label,
                    unblocked,
                    residual: res,
                });
            }
        }
        out
    }

    /// An unfolded state rewritten through its formula by [`crate::simplify`]: states whose
    /// formulae the rewrites prove equal become one state (the same language either way).
    pub(super) fn simplified_state(&mut self, state: Node) -> Node {
        if state <= TRUE || !self.simplify_states {
            return state;
        }
        let memo = if self.lazy {
            &self.lazy_state_memo
        } else {
            &self.state_memo
        };
        if let Some(&s) = memo.get(&state) {
            return s;
        }
        let before = self.arena.len();
        let (cubes, _) = self.bdd.isop(state, state);
        let mut terms = Vec::with_capacity(cubes.len());
        for c in cubes {
            let mut conj = Vec::with_capacity(c.len());
            for (v, positive) in c {
                let f = if v < self.n_atoms {
                    self.arena.lit(v, positive)
                } else if self.is_lazy_var(v) {
                    // A lazy `F θ` stands for `F θ` from now, its starts included.
                    match (positive, self.formula_of_var(v)) {
                        (true, Some(g)) => g,
                        _ => return state,
                    }
                } else {
                    // A temporal variable is its formula at the next position.
                    let Some(g) = self.next_formula(v) else {
                        return state;
                    };
                    let g = if positive {
                        g
                    } else {
                        crate::simplify::negation(&mut self.arena, g)
                    };
                    self.arena.next(g)
                };
                conj.push(f);
            }
            terms.push(self.arena.and(conj));
        }
        let f = self.arena.or(terms);
        let (g, work) = crate::simplify::simplify_counted(&mut self.arena, f);
        // The rewrites create no BDD nodes: their work is ticked here, so that a budget or a
        // work allowance sees it.
        for _ in 0..work {
            self.bdd.meter().tick();
        }
        let s = self.unfold_initial(g);
        self.charge_formulas(before);
        self.bdd.meter().charge(MEMO_BYTES);
        if self.lazy {
            self.lazy_state_memo.insert(state, s);
        } else {
            self.state_memo.insert(state, s);
        }
        s
    }

    /// The formula a residual stands for: its next-step obligations as formulae.
    pub fn refold(&mut self, residual: Node) -> Option<FormulaId> {
        let (cubes, _) = self.bdd.isop(residual, residual);
        let mut terms = Vec::with_capacity(cubes.len());
        for c in cubes {
            let mut conj = Vec::with_capacity(c.len());
            for (v, positive) in c {
                if !positive {
                    return None;
                }
                conj.push(self.next_formula(v)?);
            }
            terms.push(self.arena.and(conj));
        }
        Some(self.arena.or(terms))
    }

    /// Whether an unfolded state is a syntactic safety formula: every temporal variable in it is
    /// a safety formula, so the state can only be left towards `ff`.
    pub fn is_safety_state(&self, state: Node) -> bool {
        self.bdd.meter().tick();
        self.bdd.support(state).into_iter().all(|v| {
            v < self.n_atoms
                || self
                    .formula_of_var(v)
                    .is_some_and(|f| self.arena.info(f).safety)
        })
    }

    /// Whether an unfolded state is a syntactic obligation formula: every temporal variable in
    /// it is one (see [`crate::formula::Info::obligation`]).
    pub fn is_obligation_state(&self, state: Node) -> bool {
        self.bdd.meter().tick();
        self.bdd.support(state).into_iter().all(|v| {
            v < self.n_atoms
                || self
                    .formula_of_var(v)
                    .is_some_and(|f| self.arena.info(f).obligation)
        })
    }

    /// Computes the one-shot obligations of `phi` (see [`Translator::one_shot`]).
    pub(super) fn compute_one_shot(&mut self, phi: FormulaId) {
        let mut seen: FxHashSet<(FormulaId, bool)> = FxHashSet::default();
        let mut stack = vec![(phi, false)];
        let mut blocked: FxHashSet<FormulaId> = FxHashSet::default();
        let mut all: FxHashSet<FormulaId> = FxHashSet::default();
        while let Some((f, under_non_cosafety)) = stack.pop() {
            if !seen.insert((f, under_non_cosafety)) {
                continue;
            }
            let temporal = self.arena.is_temporal(f);
            if temporal {
                all.insert(f);
                if under_non_cosafety || !self.arena.info(f).cosafety {
                    blocked.insert(f);
                }
            }
            let flag = under_non_cosafety || (temporal && !self.arena.info(f).cosafety);
            for c in self.arena.children(f) {
                stack.push((c, flag));
            }
        }
        self.one_shot = all.difference(&blocked).copied().collect();
    }

    /// Whether a formula, given as a residual (next-step variables), still owes a one-shot
    /// co-safety obligation in every disjunct: `r[one-shot := ff] = ff`. Jumps from a state
    /// entered only through such residuals can wait until the initial component has
    /// discharged the obligation (Owl's "blocking co-safety"); on every accepting run that
    /// happens infinitely often, since one-shot obligations are never regenerated.
    pub(super) fn owes_one_shot(&mut self, residual: Node) -> bool {
        if self.one_shot.is_empty() || residual <= TRUE {
            return false;
        }
        let one_shot_vars: FxHashSet<u32> = self
            .bdd
            .support(residual)
            .into_iter()
            .filter(|&v| {
                self.next_formula(v)
                    .is_some_and(|f| self.one_shot.contains(&f))
            })
            .collect();
        if one_shot_vars.is_empty() {
            return false;
        }
        self.bdd.compose(residual, &mut |_, v| {
            one_shot_vars.contains(&v).then_some(FALSE)
        }) == FALSE
    }
}
