//! LTL → limit-deterministic Büchi automaton, in the SEJK16 family (Sickert, Esparza, Jaax,
//! Křetínský, CAV 2016), as refined by Owl's asymmetric construction and the Master Theorem of
//! Esparza, Křetínský and Sickert (LICS 2018 / JACM 2020, "EKS20").
//!
//! Shape of the result:
//! - The **initial component** holds af-states: formulae up to propositional equivalence,
//!   eagerly unfolded ([`Translator::unfold`]), stepped by the after-function
//!   ([`Translator::af_successors`]). It is deterministic. Edges into syntactic safety states are
//!   accepting, which is how safety and co-safety formulae are accepted without ε.
//! - **ε-jumps** guess a set `Y` of ν-subformulae (G, W, R) that hold from now on
//!   ([`Translator::jumps`]): EKS20 Lemma 5.3 and the asymmetric variant of its Theorem 5.5.
//!   After the guess the remainder `q[Y]μ` is co-safety and each `ψ ∈ Y` becomes an obligation
//!   `G(obl(ψ)[Y]μ)` of G(safety) or G(co-safety) type.
//! - The **accepting component** checks a guess deterministically ([`AccState`]): a safety part
//!   stepped by af, the one-shot remainder, and one pending-copies tracker per G(co-safety)
//!   obligation, visited round-robin so that a single Büchi mark (on edges) suffices.
//! - A **portfolio** bypasses the guess where no nondeterminism is needed: safety and co-safety
//!   formulae are their initial component, and conjunctions of safety, co-safety and
//!   G(co-safety) formulae (which covers ∧ GF and G(a → F b)) start directly in the
//!   accepting component ([`Translator::direct_start`]).

use std::collections::VecDeque;

use rustc_hash::{FxHashMap, FxHashSet};

use crate::bdd::{Bdd, FALSE, MEMO_BYTES, Node, TRUE};
use crate::budget::Meter;
use crate::formula::{Arena, F, FF, Node as N, TT};

/// Estimated bytes one interned formula keeps (node, info, index entry).
const FORMULA_BYTES: usize = 96;
/// Estimated bytes one raw edge keeps, with vector slack.
const EDGE_BYTES: usize = 2 * size_of::<RawEdge>();

/// Estimated bytes one raw state keeps: its key twice (state list and index), its
/// per-state vectors and an index slot.
fn state_bytes(key: &StateKey) -> usize {
    let pend = match key {
        StateKey::Initial(_) => 0,
        StateKey::Accepting(st) => st.pend.len() * size_of::<Node>(),
    };
    2 * (size_of::<StateKey>() + pend)
        + 2 * size_of::<Vec<usize>>()
        + 4 * size_of::<usize>()
        + MEMO_BYTES
}

/// Bounds that keep one translation from running away on adversarial input.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Most automaton states before the translation gives up.
    pub max_states: usize,
    /// Most G-sets tried per initial-component state.
    pub max_guesses: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_states: 20_000,
            max_guesses: 1 << 14,
        }
    }
}

/// Why a translation did not produce an automaton.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TranslateError {
    #[error("the automaton exceeds {0} states")]
    TooManyStates(usize),
    #[error("a state needs more than {0} G-set guesses")]
    TooManyGuesses(usize),
}

/// A state of the accepting component: the check of one guess (SEJK16 Def. 10, EKS20 §6).
///
/// - `safety`: the af-state of the G(safety) obligations; `ff` rejects.
/// - `idx`: 0 while the one-shot remainder is pending, then the round-robin index `1..=k`
///   over the G(co-safety) obligations; the edge that wraps from `k` to `1` is accepting.
/// - `cur`: the copies of the current obligation (or the remainder) that must all be fulfilled
///   before the index moves on.
/// - `pend[j]`: all pending copies of obligation `j`, a fresh one added at every step.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct AccState {
    pub guess: u32,
    pub safety: Node,
    pub idx: u32,
    pub cur: Node,
    pub pend: Box<[Node]>,
}

/// The obligations of one guess `Y`, shared by the accepting states that check it.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Guess {
    /// The ν-subformulae guessed to hold from the jump on (empty for direct starts).
    pub y: Vec<F>,
    /// The G(co-safety) operands χⱼ.
    pub live: Vec<F>,
    /// `unfold(χⱼ)`, the fresh copy added at every step.
    pub fresh: Vec<Node>,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum StateKey {
    /// An af-state of the initial component: the unfolded formula as a BDD.
    Initial(Node),
    Accepting(AccState),
}

/// One letter-edge of the raw automaton. `label` is a BDD over the atoms.
#[derive(Clone, Copy, Debug)]
pub struct RawEdge {
    pub label: Node,
    pub to: usize,
    pub accepting: bool,
}

/// The automaton as constructed, before dead-state removal and renumbering.
pub struct Raw {
    pub states: Vec<StateKey>,
    pub edges: Vec<Vec<RawEdge>>,
    pub epsilon: Vec<Vec<usize>>,
    pub initial: usize,
    /// Display formula of each initial-component state, where known.
    pub origin: Vec<Option<F>>,
    /// For initial-component states: a residual (next-step obligations) that leads there.
    pub residual: Vec<Option<Node>>,
    /// Whether the portfolio built the automaton without any guess.
    pub deterministic_by_construction: bool,
}

/// The translation context: formula arena, BDD manager and the variable table linking them.
pub struct Translator {
    pub arena: Arena,
    pub bdd: Bdd,
    pub n_atoms: u32,
    /// The alphabet: assignments outside it never occur.
    pub care: Node,
    var_formula: Vec<F>,
    formula_var: FxHashMap<F, u32>,
    unfold_memo: FxHashMap<F, Node>,
    succ_memo: FxHashMap<Node, Node>,
    cof_memo: FxHashMap<Node, Vec<(Node, Node)>>,
    absorbing_memo: FxHashMap<(u32, usize), bool>,
    /// Temporal subformulae that are co-safety and have only co-safety temporal ancestors:
    /// obligations that are created once and never regenerated.
    one_shot: FxHashSet<F>,
    pub guesses: Vec<Guess>,
    guess_index: FxHashMap<Guess, u32>,
    limits: Limits,
}

impl Translator {
    /// A translator for formulae over `arena.atoms` (all atoms must be registered already).
    pub fn new(arena: Arena, limits: Limits) -> Self {
        let n_atoms = arena.atoms.len() as u32;
        let mut bdd = Bdd::new();
        // Create the atom variables first so they sit at the top of the order.
        for v in 0..n_atoms {
            bdd.var(v);
        }
        Translator {
            arena,
            bdd,
            n_atoms,
            care: TRUE,
            var_formula: Vec::new(),
            formula_var: FxHashMap::default(),
            unfold_memo: FxHashMap::default(),
            succ_memo: FxHashMap::default(),
            cof_memo: FxHashMap::default(),
            absorbing_memo: FxHashMap::default(),
            one_shot: FxHashSet::default(),
            guesses: Vec::new(),
            guess_index: FxHashMap::default(),
            limits,
        }
    }

    /// Charges the formulae interned since the arena held `before` of them.
    fn charge_formulas(&self, before: usize) {
        let grown = self.arena.len().saturating_sub(before);
        self.bdd.meter().charge(grown * FORMULA_BYTES);
    }

    /// The BDD variable standing for temporal formula `f` (created on first use).
    fn var(&mut self, f: F) -> Node {
        let v = match self.formula_var.get(&f) {
            Some(&v) => v,
            None => {
                let v = self.n_atoms + self.var_formula.len() as u32;
                self.var_formula.push(f);
                self.formula_var.insert(f, v);
                v
            }
        };
        self.bdd.var(v)
    }

    /// The formula of temporal variable `v`.
    pub fn formula_of_var(&self, v: u32) -> Option<F> {
        v.checked_sub(self.n_atoms)
            .and_then(|i| self.var_formula.get(i as usize).copied())
    }

    /// What temporal variable `v` requires of the *next* position: `ψ` for `X ψ`, the formula
    /// itself for `F G U W R M` (whose unfolding leaves them as next-step obligations).
    pub fn next_formula(&self, v: u32) -> Option<F> {
        let f = self.formula_of_var(v)?;
        Some(match self.arena.node(f) {
            N::X(a) => *a,
            _ => f,
        })
    }

    /// Unfolding (SEJK16 Def. 4, EKS20 Def. 3.4): every `F G U W R M` is expanded once by its
    /// fixpoint law (`F ψ ≡ ψ ∨ X F ψ`, `G ψ ≡ ψ ∧ X G ψ`, …) so the current letter's literals
    /// are explicit; temporal variables then denote next-step obligations.
    pub fn unfold(&mut self, f: F) -> Node {
        if let Some(&n) = self.unfold_memo.get(&f) {
            return n;
        }
        let node = self.arena.node(f).clone();
        let r = match node {
            N::Tt => TRUE,
            N::Ff => FALSE,
            N::Lit { atom, positive } => self.bdd.lit(atom, positive),
            N::And(xs) => {
                let mut acc = TRUE;
                for &x in xs.iter() {
                    let u = self.unfold(x);
                    acc = self.bdd.and(acc, u);
                }
                acc
            }
            N::Or(xs) => {
                let mut acc = FALSE;
                for &x in xs.iter() {
                    let u = self.unfold(x);
                    acc = self.bdd.or(acc, u);
                }
                acc
            }
            N::X(_) => self.var(f),
            N::Fin(a) => {
                let u = self.unfold(a);
                let v = self.var(f);
                self.bdd.or(u, v)
            }
            N::Glob(a) => {
                let u = self.unfold(a);
                let v = self.var(f);
                self.bdd.and(u, v)
            }
            N::U(a, b) | N::W(a, b) => {
                let ua = self.unfold(a);
                let ub = self.unfold(b);
                let v = self.var(f);
                let t = self.bdd.and(ua, v);
                self.bdd.or(ub, t)
            }
            N::R(a, b) | N::M(a, b) => {
                let ua = self.unfold(a);
                let ub = self.unfold(b);
                let v = self.var(f);
                let t = self.bdd.or(ua, v);
                self.bdd.and(ub, t)
            }
        };
        self.bdd.meter().charge(MEMO_BYTES);
        self.unfold_memo.insert(f, r);
        r
    }

    /// `f` read as an obligation on the next position, in the variable convention of unfolded
    /// states: `F G U W R M` are their own variables, literals and `X` get an extra `X`.
    fn next_bdd(&mut self, f: F) -> Node {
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
    fn af_residual(&mut self, residual: Node) -> Node {
        if residual <= TRUE {
            return residual;
        }
        if let Some(&s) = self.succ_memo.get(&residual) {
            return s;
        }
        let n_atoms = self.n_atoms;
        let mut map = FxHashMap::default();
        for v in self.bdd.support(residual) {
            if v >= n_atoms
                && let Some(g) = self.next_formula(v)
            {
                let u = self.unfold(g);
                map.insert(v, u);
            }
        }
        let s = self.bdd.compose(residual, &mut |_, v| map.get(&v).copied());
        self.bdd.meter().charge(MEMO_BYTES);
        self.succ_memo.insert(residual, s);
        s
    }

    /// The letter classes of an unfolded state: `(residual, label)` pairs, labels restricted to
    /// the alphabet and non-empty.
    fn letter_classes(&mut self, state: Node) -> Vec<(Node, Node)> {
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

    /// The af-successors of an unfolded state, by letter class (SEJK16 Def. 5): each successor
    /// with the letters that lead to it, and whether some residual leading to it owes no
    /// one-shot obligation. `ff` successors are omitted.
    pub fn af_successors(&mut self, state: Node) -> Vec<(Node, Node, bool, Node)> {
        let mut out: Vec<(Node, Node, bool, Node)> = Vec::new();
        for (res, label) in self.letter_classes(state) {
            self.bdd.meter().tick();
            let s = self.af_residual(res);
            if s == FALSE {
                continue;
            }
            let free = !self.owes_one_shot(res);
            if let Some(slot) = out.iter_mut().find(|(t, _, _, _)| *t == s) {
                slot.1 = self.bdd.or(slot.1, label);
                slot.2 |= free;
            } else {
                out.push((s, label, free, res));
            }
        }
        out
    }

    /// The formula a residual stands for: its next-step obligations as formulae.
    pub fn refold(&mut self, residual: Node) -> Option<F> {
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

    /// Computes the one-shot obligations of `phi` (see [`Translator::one_shot`]).
    fn compute_one_shot(&mut self, phi: F) {
        let mut seen: FxHashSet<(F, bool)> = FxHashSet::default();
        let mut stack = vec![(phi, false)];
        let mut blocked: FxHashSet<F> = FxHashSet::default();
        let mut all: FxHashSet<F> = FxHashSet::default();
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
    fn owes_one_shot(&mut self, residual: Node) -> bool {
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

    // ---------------------------------------------------------------------------------------
    // Guesses

    /// `φ[Y]μ` (EKS20 Def. 5.1, the μ-substitution): each ν-subformula in `Y` becomes `tt`;
    /// one outside `Y` becomes its strongest μ-counterpart (`G ψ ↦ ff`, `ψ W χ ↦ ψ U χ`,
    /// `ψ R χ ↦ ψ M χ`). The result is co-safety.
    pub fn subst_mu(&mut self, f: F, y: &FxHashSet<F>, memo: &mut FxHashMap<F, F>) -> F {
        if self.arena.info(f).cosafety {
            return f;
        }
        if let Some(&g) = memo.get(&f) {
            return g;
        }
        let node = self.arena.node(f).clone();
        let g = match node {
            N::Glob(_) if y.contains(&f) => TT,
            N::Glob(_) => FF,
            N::W(..) | N::R(..) if y.contains(&f) => TT,
            N::W(a, b) => {
                let (a, b) = (self.subst_mu(a, y, memo), self.subst_mu(b, y, memo));
                self.arena.until(a, b)
            }
            N::R(a, b) => {
                let (a, b) = (self.subst_mu(a, y, memo), self.subst_mu(b, y, memo));
                self.arena.strong_release(a, b)
            }
            _ => {
                let kids: Vec<F> = self
                    .arena
                    .children(f)
                    .into_iter()
                    .map(|c| self.subst_mu(c, y, memo))
                    .collect();
                self.arena.rebuild(&node, &kids)
            }
        };
        memo.insert(f, g);
        g
    }

    /// What `ψ ∈ Y` demands at every position from the jump on, before substitution:
    /// `G α ↦ α`, `α W β ↦ α ∨ β`, `α R β ↦ β` (since `G(α W β) ≡ G(α ∨ β)` and
    /// `G(α R β) ≡ G β`).
    fn obligation(&mut self, psi: F) -> F {
        match self.arena.node(psi).clone() {
            N::Glob(a) => a,
            N::W(a, b) => self.arena.or([a, b]),
            N::R(_, b) => b,
            _ => TT,
        }
    }

    /// Interns the obligations of a guess.
    fn intern_guess(&mut self, y: Vec<F>, mut live: Vec<F>) -> u32 {
        live.sort_unstable();
        live.dedup();
        let fresh: Vec<Node> = live.iter().map(|&c| self.unfold(c)).collect();
        let g = Guess { y, live, fresh };
        if let Some(&i) = self.guess_index.get(&g) {
            return i;
        }
        let ids = g.y.len() + g.live.len() + g.fresh.len();
        self.bdd
            .meter()
            .charge(2 * (size_of::<Guess>() + ids * size_of::<u32>()) + MEMO_BYTES);
        let i = self.guesses.len() as u32;
        self.guess_index.insert(g.clone(), i);
        self.guesses.push(g);
        i
    }

    /// Splits co-safety obligations into G(safety) conjuncts (finite ones: `G` of them is a
    /// safety formula) and G(co-safety) operands.
    fn split_obligations(&mut self, obligations: &[F]) -> (F, Vec<F>) {
        let mut finite = Vec::new();
        let mut live = Vec::new();
        for &o in obligations {
            let conj: Vec<F> = match self.arena.node(o) {
                N::And(xs) => xs.to_vec(),
                _ => vec![o],
            };
            for c in conj {
                if self.arena.info(c).finite {
                    finite.push(self.arena.globally(c));
                } else {
                    live.push(c);
                }
            }
        }
        (self.arena.and(finite), live)
    }

    /// The ν-subformulae that a guess from `state` must decide on: those occurring in the
    /// state's temporal variables, at any depth.
    fn relevant_nu(&mut self, state: Node) -> Vec<F> {
        let mut out = Vec::new();
        let mut seen = FxHashSet::default();
        let mut stack: Vec<F> = self
            .bdd
            .support(state)
            .into_iter()
            .filter_map(|v| self.formula_of_var(v))
            .collect();
        while let Some(f) = stack.pop() {
            if !seen.insert(f) || self.arena.info(f).cosafety {
                continue;
            }
            self.bdd.meter().tick();
            if matches!(self.arena.node(f), N::Glob(_) | N::W(..) | N::R(..)) {
                out.push(f);
            }
            stack.extend(self.arena.children(f));
        }
        // Outermost first, so pruning on G ∉ Y skips whole subtrees.
        out.sort_by_key(|&f| std::cmp::Reverse(self.arena.info(f).height));
        out
    }

    /// The ε-jumps from initial state `q` (SEJK16 Def. 11; EKS20 Thm. 5.5, asymmetric form):
    /// one accepting start state per useful guess `Y`, keeping only those not subsumed by
    /// another jump from `q`.
    pub fn jumps(&mut self, q: Node) -> Result<Vec<AccState>, TranslateError> {
        let nu = self.relevant_nu(q);
        let roots: Vec<F> = self
            .bdd
            .support(q)
            .into_iter()
            .filter_map(|v| self.formula_of_var(v))
            .collect();
        let mut candidates: Vec<Vec<F>> = Vec::new();
        self.enumerate_guesses(
            &roots,
            &nu,
            0,
            &mut Vec::new(),
            &mut FxHashSet::default(),
            &mut candidates,
        )?;
        let mut targets: Vec<AccState> = Vec::new();
        for y in candidates {
            if let Some(t) = self.jump_target(q, y)
                && !targets.contains(&t)
            {
                self.bdd
                    .meter()
                    .charge(size_of::<AccState>() + t.pend.len() * size_of::<Node>());
                targets.push(t);
            }
        }
        // Keep the jumps that are maximal by (propositional, hence language) inclusion.
        let langs: Vec<Node> = targets.iter().map(|t| self.language_of(t)).collect();
        let mut keep = vec![true; targets.len()];
        for i in 0..targets.len() {
            for j in 0..targets.len() {
                self.bdd.meter().tick();
                if i != j
                    && keep[j]
                    && self.bdd.implies(langs[i], langs[j])
                    && (langs[i] != langs[j] || j < i)
                {
                    keep[i] = false;
                    break;
                }
            }
        }
        Ok(targets
            .into_iter()
            .zip(keep)
            .filter_map(|(t, k)| k.then_some(t))
            .collect())
    }

    /// Enumerates the guesses `Y ⊆ nu` (outermost first). A ν-subformula that occurs only
    /// inside `G`s guessed false is irrelevant, since those become `ff` entirely, so it is not
    /// branched on.
    fn enumerate_guesses(
        &mut self,
        roots: &[F],
        nu: &[F],
        i: usize,
        y: &mut Vec<F>,
        excluded: &mut FxHashSet<F>,
        out: &mut Vec<Vec<F>>,
    ) -> Result<(), TranslateError> {
        if out.len() > self.limits.max_guesses {
            return Err(TranslateError::TooManyGuesses(self.limits.max_guesses));
        }
        self.bdd.meter().tick();
        if i == nu.len() {
            if !y.is_empty() {
                self.bdd
                    .meter()
                    .charge(size_of::<Vec<F>>() + y.len() * size_of::<F>());
                out.push(y.clone());
            }
            return Ok(());
        }
        let f = nu[i];
        if !excluded.is_empty() && !self.reachable_avoiding(roots, f, excluded) {
            return self.enumerate_guesses(roots, nu, i + 1, y, excluded, out);
        }
        y.push(f);
        self.enumerate_guesses(roots, nu, i + 1, y, excluded, out)?;
        y.pop();
        let is_g = matches!(self.arena.node(f), N::Glob(_));
        if is_g {
            excluded.insert(f);
        }
        self.enumerate_guesses(roots, nu, i + 1, y, excluded, out)?;
        if is_g {
            excluded.remove(&f);
        }
        Ok(())
    }

    /// Whether `target` occurs below `roots` on a path that enters no formula of `blocked`.
    fn reachable_avoiding(&self, roots: &[F], target: F, blocked: &FxHashSet<F>) -> bool {
        let mut seen = FxHashSet::default();
        let mut stack: Vec<F> = roots.to_vec();
        while let Some(f) = stack.pop() {
            if f == target {
                return true;
            }
            if !seen.insert(f) || blocked.contains(&f) {
                continue;
            }
            self.bdd.meter().tick();
            stack.extend(self.arena.children(f));
        }
        false
    }

    /// The accepting state a jump with guess `y` leads to from `q`, if the guess is consistent.
    fn jump_target(&mut self, q: Node, y: Vec<F>) -> Option<AccState> {
        let before = self.arena.len();
        let target = self.jump_target_uncharged(q, y);
        self.charge_formulas(before);
        target
    }

    fn jump_target_uncharged(&mut self, q: Node, y: Vec<F>) -> Option<AccState> {
        let yset: FxHashSet<F> = y.iter().copied().collect();
        let mut memo = FxHashMap::default();
        let mut obligations = Vec::new();
        for &psi in &y {
            let o = self.obligation(psi);
            let o = self.subst_mu(o, &yset, &mut memo);
            if o == FF {
                return None;
            }
            obligations.push(o);
        }
        // The remainder q[Y]μ, in the next-step convention of unfolded states.
        let n_atoms = self.n_atoms;
        let mut map = FxHashMap::default();
        for v in self.bdd.support(q) {
            if v < n_atoms {
                continue;
            }
            let g = self.next_formula(v)?;
            let rewritten = self.subst_mu(g, &yset, &mut memo);
            let b = self.next_bdd(rewritten);
            map.insert(v, b);
        }
        let remainder = self.bdd.compose(q, &mut |_, v| map.get(&v).copied());
        if remainder == FALSE {
            return None;
        }
        let (safety_f, live) = self.split_obligations(&obligations);
        let safety = self.unfold(safety_f);
        if safety == FALSE {
            return None;
        }
        let guess = self.intern_guess(y, live);
        self.start_state(guess, safety, remainder)
    }

    /// The first accepting state of a guess: normalises the remainder against the obligations.
    fn start_state(&mut self, guess: u32, safety: Node, remainder: Node) -> Option<AccState> {
        let fresh = self.guesses[guess as usize].fresh.clone();
        let mut pend: Vec<Node> = fresh.clone();
        let mut r = remainder;
        let s_and_r = self.bdd.and(safety, r);
        if s_and_r == FALSE {
            return None;
        }
        if fresh.is_empty() {
            if self.bdd.implies(safety, r) {
                r = TRUE;
            }
            return Some(AccState {
                guess,
                safety,
                idx: 0,
                cur: r,
                pend: Box::new([]),
            });
        }
        let all_pend = self.bdd.and_all(pend.iter().copied());
        let context = self.bdd.and(safety, all_pend);
        if self.bdd.implies(context, r) {
            r = TRUE;
        } else if let Some(j) = (0..pend.len()).find(|&j| self.bdd.implies(r, pend[j])) {
            // The remainder strengthens obligation j's fresh copy: track it as that copy.
            pend[j] = r;
            r = TRUE;
        }
        let arrival: Vec<Option<Node>> = pend.iter().map(|&p| Some(p)).collect();
        let mut st = AccState {
            guess,
            safety,
            idx: 0,
            cur: r,
            pend: pend.into_boxed_slice(),
        };
        // Every arrival is known, so this cannot ask for a split.
        self.advance(&mut st, &arrival).ok()?;
        Some(st)
    }

    /// Moves the round-robin index past every obligation that is already discharged. On
    /// arriving at obligation `j`, `cur` becomes `arrival[j]`: the copies that exist up to the
    /// current position (the fresh copy for the next position waits for the next round, so
    /// progress made by the current letter is kept). Returns whether the index wrapped around,
    /// which makes the edge accepting, or `Err(j)` if `arrival[j]` is needed but unknown.
    fn advance(&mut self, st: &mut AccState, arrival: &[Option<Node>]) -> Result<bool, usize> {
        let k = st.pend.len() as u32;
        if k == 0 {
            if st.cur != TRUE && self.bdd.implies(st.safety, st.cur) {
                st.cur = TRUE;
            }
            return Ok(st.cur == TRUE);
        }
        if st.idx == 0 {
            let all_pend = self.bdd.and_all(st.pend.iter().copied());
            let context = self.bdd.and(st.safety, all_pend);
            if st.cur == TRUE || self.bdd.implies(context, st.cur) {
                st.idx = 1;
                st.cur = arrival[0].ok_or(0usize)?;
            } else {
                return Ok(false);
            }
        }
        let mut wrapped = false;
        for _ in 0..k {
            if st.cur == TRUE || self.bdd.implies(st.safety, st.cur) {
                if st.idx == k {
                    wrapped = true;
                    st.idx = 1;
                } else {
                    st.idx += 1;
                }
                // After a wrap the new round starts from the next position: the current
                // letter already counted for the round that just ended.
                let j = (st.idx - 1) as usize;
                st.cur = if wrapped {
                    st.pend[j]
                } else {
                    arrival[j].ok_or(j)?
                };
            } else {
                break;
            }
        }
        Ok(wrapped)
    }

    /// Whether obligation `j` of a guess absorbs its older copies: from the fresh copy alone,
    /// every letter leads back to exactly the fresh copy (true of `F`-type operands).
    fn absorbing(&mut self, guess: u32, j: usize) -> bool {
        if let Some(&a) = self.absorbing_memo.get(&(guess, j)) {
            return a;
        }
        let fresh = self.guesses[guess as usize].fresh[j];
        let mut a = true;
        for (r, _) in self.letter_classes(fresh) {
            let s = self.af_residual(r);
            if self.bdd.and(s, fresh) != fresh {
                a = false;
                break;
            }
        }
        self.bdd.meter().charge(MEMO_BYTES);
        self.absorbing_memo.insert((guess, j), a);
        a
    }

    /// The successors of an accepting state by letter class: `(label, successor, accepting)`.
    pub fn acc_successors(&mut self, st: &AccState) -> Vec<(Node, AccState, bool)> {
        let fresh = self.guesses[st.guess as usize].fresh.clone();
        let k = fresh.len();
        // Obligations that hold only the fresh copy and absorb older ones stay so whatever
        // the letter: split the letters on them only if the round-robin arrives at them.
        let lazy: Vec<bool> = (0..k)
            .map(|j| st.pend[j] == fresh[j] && self.absorbing(st.guess, j))
            .collect();
        let active: Vec<usize> = (0..k).filter(|&j| !lazy[j]).collect();
        let mut comps: Vec<Node> = vec![self.care, st.safety, st.cur];
        comps.extend(active.iter().map(|&j| st.pend[j]));
        // Work items: (label, safety residual, cur residual, residual of each pend if split).
        type Item = (Node, Node, Node, Vec<Option<Node>>);
        let mut work: Vec<Item> = Vec::new();
        for (rs, label) in self.bdd.joint_cofactors_below(&comps, self.n_atoms) {
            let mut pend_r = vec![None; k];
            for (pos, &j) in active.iter().enumerate() {
                pend_r[j] = Some(rs[3 + pos]);
            }
            work.push((label, rs[1], rs[2], pend_r));
        }
        let mut out: Vec<(Node, AccState, bool)> = Vec::new();
        'item: while let Some((label, safety_r, cur_r, pend_r)) = work.pop() {
            self.bdd.meter().tick();
            let safety = self.af_residual(safety_r);
            let cur = self.af_residual(cur_r);
            if safety == FALSE || cur == FALSE {
                continue;
            }
            let mut pend = Vec::with_capacity(k);
            let mut arrival = Vec::with_capacity(k);
            for j in 0..k {
                match pend_r[j] {
                    Some(r) => {
                        let s = self.af_residual(r);
                        let p = self.bdd.and(s, fresh[j]);
                        if p == FALSE {
                            continue 'item;
                        }
                        arrival.push(Some(s));
                        pend.push(p);
                    }
                    None => {
                        arrival.push(None);
                        pend.push(fresh[j]);
                    }
                }
            }
            let mut next = AccState {
                guess: st.guess,
                safety,
                idx: st.idx,
                cur,
                pend: pend.into_boxed_slice(),
            };
            match self.advance(&mut next, &arrival) {
                Ok(acc) => {
                    if let Some(slot) = out.iter_mut().find(|(_, s, a)| *s == next && *a == acc) {
                        slot.0 = self.bdd.or(slot.0, label);
                    } else {
                        self.bdd
                            .meter()
                            .charge(size_of::<(Node, AccState, bool)>() + k * size_of::<Node>());
                        out.push((label, next, acc));
                    }
                }
                Err(j) => {
                    for (r, l) in self.letter_classes(st.pend[j]) {
                        let part = self.bdd.and(l, label);
                        if part != FALSE {
                            self.bdd
                                .meter()
                                .charge(size_of::<Item>() + k * size_of::<Option<Node>>());
                            let mut pr = pend_r.clone();
                            pr[j] = Some(r);
                            work.push((part, safety_r, cur_r, pr));
                        }
                    }
                }
            }
        }
        out
    }

    /// A propositional over-approximation-free encoding of an accepting state's language, for
    /// subsumption between jumps: `safety ∧ cur ∧ ⋀ pend ∧ ⋀ G χⱼ`.
    fn language_of(&mut self, st: &AccState) -> Node {
        let live = self.guesses[st.guess as usize].live.clone();
        let mut acc = self.bdd.and(st.safety, st.cur);
        for &p in st.pend.iter() {
            acc = self.bdd.and(acc, p);
        }
        for c in live {
            let g = self.arena.globally(c);
            let v = self.var(g);
            acc = self.bdd.and(acc, v);
        }
        acc
    }

    // ---------------------------------------------------------------------------------------
    // Portfolio

    /// `f ≡ G χ` with `χ` co-safety, looking through `X`: returns `χ` (or `X…χ`).
    fn as_g_cosafety(&mut self, f: F) -> Option<F> {
        match self.arena.node(f).clone() {
            N::Glob(c) if self.arena.info(c).cosafety => Some(c),
            N::X(g) => {
                let c = self.as_g_cosafety(g)?;
                Some(self.arena.next(c))
            }
            _ => None,
        }
    }

    /// For a conjunction of safety, co-safety and G(co-safety) formulae, the accepting state
    /// that checks it from the first position: a deterministic automaton with no guess.
    pub fn direct_start(&mut self, phi: F) -> Option<AccState> {
        let before = self.arena.len();
        let start = self.direct_start_uncharged(phi);
        self.charge_formulas(before);
        start
    }

    fn direct_start_uncharged(&mut self, phi: F) -> Option<AccState> {
        let conjuncts: Vec<F> = match self.arena.node(phi) {
            N::And(xs) => xs.to_vec(),
            _ => vec![phi],
        };
        let mut safety = Vec::new();
        let mut cosafety = Vec::new();
        let mut live_ops = Vec::new();
        for c in conjuncts {
            let info = self.arena.info(c);
            if info.safety {
                safety.push(c);
            } else if info.cosafety {
                cosafety.push(c);
            } else if let Some(chi) = self.as_g_cosafety(c) {
                live_ops.push(chi);
            } else {
                return None;
            }
        }
        if live_ops.is_empty() {
            return None;
        }
        let (g_safety, live) = self.split_obligations(&live_ops);
        safety.push(g_safety);
        let safety_f = self.arena.and(safety);
        let safety = self.unfold(safety_f);
        let remainder_f = self.arena.and(cosafety);
        let remainder = self.unfold(remainder_f);
        let guess = self.intern_guess(Vec::new(), live);
        self.start_state(guess, safety, remainder)
    }

    // ---------------------------------------------------------------------------------------
    // Whole construction

    /// Builds the raw automaton for NNF formula `phi`.
    pub fn build(&mut self, phi: F) -> Result<Raw, TranslateError> {
        self.compute_one_shot(phi);
        let info = self.arena.info(phi);
        let mut raw = Raw {
            states: Vec::new(),
            edges: Vec::new(),
            epsilon: Vec::new(),
            initial: 0,
            origin: Vec::new(),
            residual: Vec::new(),
            deterministic_by_construction: false,
        };
        let mut index: FxHashMap<StateKey, usize> = FxHashMap::default();
        let mut queue: VecDeque<usize> = VecDeque::new();
        let max_states = self.limits.max_states;
        let add = |meter: &Meter,
                   raw: &mut Raw,
                   index: &mut FxHashMap<StateKey, usize>,
                   queue: &mut VecDeque<usize>,
                   key: StateKey,
                   origin: Option<F>|
         -> Result<usize, TranslateError> {
            if let Some(&i) = index.get(&key) {
                return Ok(i);
            }
            if raw.states.len() >= max_states {
                return Err(TranslateError::TooManyStates(max_states));
            }
            meter.charge(state_bytes(&key));
            let i = raw.states.len();
            raw.states.push(key.clone());
            raw.edges.push(Vec::new());
            raw.epsilon.push(Vec::new());
            raw.origin.push(origin);
            raw.residual.push(None);
            index.insert(key, i);
            queue.push_back(i);
            Ok(i)
        };

        let direct = if info.safety || info.cosafety {
            None
        } else {
            self.direct_start(phi)
        };
        if let Some(start) = direct {
            raw.deterministic_by_construction = true;
            raw.initial = add(
                self.bdd.meter(),
                &mut raw,
                &mut index,
                &mut queue,
                StateKey::Accepting(start),
                Some(phi),
            )?;
        } else {
            let q0 = self.unfold(phi);
            raw.deterministic_by_construction = info.safety || info.cosafety;
            raw.initial = add(
                self.bdd.meter(),
                &mut raw,
                &mut index,
                &mut queue,
                StateKey::Initial(q0),
                Some(phi),
            )?;
        }

        // Explore the initial component first: jumps need its SCCs. `unblocked[i]`: state i
        // is entered through some residual that owes no one-shot obligation.
        let mut initial_ids = Vec::new();
        let mut unblocked: FxHashSet<usize> = FxHashSet::default();
        let phi_next = self.next_bdd(phi);
        if !self.owes_one_shot(phi_next) {
            unblocked.insert(raw.initial);
        }
        while let Some(i) = queue.pop_front() {
            let StateKey::Initial(q) = raw.states[i].clone() else {
                // Accepting states (direct start) are explored below.
                queue.push_front(i);
                break;
            };
            initial_ids.push(i);
            for (succ, label, free, residual) in self.af_successors(q) {
                let safe = self.is_safety_state(succ);
                let origin = None;
                let j = add(
                    self.bdd.meter(),
                    &mut raw,
                    &mut index,
                    &mut queue,
                    StateKey::Initial(succ),
                    origin,
                )?;
                if raw.residual[j].is_none() {
                    raw.residual[j] = Some(residual);
                }
                if free {
                    unblocked.insert(j);
                }
                self.bdd.meter().charge(EDGE_BYTES);
                raw.edges[i].push(RawEdge {
                    label,
                    to: j,
                    accepting: safe,
                });
            }
        }

        if !raw.deterministic_by_construction {
            let cyclic = cyclic_states(&raw, &initial_ids);
            for &i in &initial_ids {
                let StateKey::Initial(q) = raw.states[i].clone() else {
                    continue;
                };
                if !cyclic.contains(&i) || !unblocked.contains(&i) || self.is_safety_state(q) {
                    continue;
                }
                for t in self.jumps(q)? {
                    let j = add(
                        self.bdd.meter(),
                        &mut raw,
                        &mut index,
                        &mut queue,
                        StateKey::Accepting(t),
                        None,
                    )?;
                    if !raw.epsilon[i].contains(&j) {
                        self.bdd.meter().charge(2 * size_of::<usize>());
                        raw.epsilon[i].push(j);
                    }
                }
            }
        }

        while let Some(i) = queue.pop_front() {
            let StateKey::Accepting(st) = raw.states[i].clone() else {
                continue;
            };
            for (label, next, acc) in self.acc_successors(&st) {
                let j = add(
                    self.bdd.meter(),
                    &mut raw,
                    &mut index,
                    &mut queue,
                    StateKey::Accepting(next),
                    None,
                )?;
                self.bdd.meter().charge(EDGE_BYTES);
                raw.edges[i].push(RawEdge {
                    label,
                    to: j,
                    accepting: acc,
                });
            }
        }
        Ok(raw)
    }
}

/// States of `ids` that lie on a cycle of the letter-edge graph restricted to `ids`.
fn cyclic_states(raw: &Raw, ids: &[usize]) -> FxHashSet<usize> {
    let set: FxHashSet<usize> = ids.iter().copied().collect();
    let succ = |i: usize| -> Vec<usize> {
        raw.edges[i]
            .iter()
            .map(|e| e.to)
            .filter(|t| set.contains(t))
            .collect()
    };
    let comps = crate::graph::tarjan(ids, succ);
    let mut out = FxHashSet::default();
    for comp in comps {
        if comp.len() > 1 || raw.edges[comp[0]].iter().any(|e| e.to == comp[0]) {
            out.extend(comp);
        }
    }
    out
}
