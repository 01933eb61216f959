//! Guessing G-sets and ε-jumps (SEJK16 Def. 11, EKS20 Def. 5.1 and Thm. 5.5; the design doc's
//! "Guessing G-sets and ε-jumps"): the candidate sets `Y` of ν-subformulae, the μ-substitution
//! `φ[Y]μ`, the obligations a guess leaves, and the maximal jumps from an initial-component
//! state.

use rustc_hash::{FxHashMap, FxHashSet};

use super::{Breakpoint, TranslateError, Translator};
use crate::bdd::{FALSE, MEMO_BYTES, Node};
use crate::formula::{FF, FormulaId, Node as N, TT};

/// The obligations of one guess `Y`, shared by the accepting states that check it.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Guess {
    /// The ν-subformulae guessed to hold from the jump on (empty for direct starts).
    pub y: Vec<FormulaId>,
    /// The G(co-safety) operands χⱼ.
    pub live: Vec<FormulaId>,
    /// `unfold(χⱼ)`, the fresh copy added at every step.
    pub fresh: Vec<Node>,
}

impl Translator {
    /// `φ[Y]μ` (EKS20 Def. 5.1, the μ-substitution): each ν-subformula in `Y` becomes `tt`;
    /// one outside `Y` becomes its strongest μ-counterpart (`G ψ ↦ ff`, `ψ W χ ↦ ψ U χ`,
    /// `ψ R χ ↦ ψ M χ`). The result is co-safety.
    pub fn subst_mu(
        &mut self,
        f: FormulaId,
        y: &FxHashSet<FormulaId>,
        memo: &mut FxHashMap<FormulaId, FormulaId>,
    ) -> FormulaId {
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
                let kids: Vec<FormulaId> = self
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
    fn obligation(&mut self, psi: FormulaId) -> FormulaId {
        match self.arena.node(psi).clone() {
            N::Glob(a) => a,
            N::W(a, b) => self.arena.or([a, b]),
            N::R(_, b) => b,
            _ => TT,
        }
    }

    /// Interns the obligations of a guess.
    pub(super) fn intern_guess(&mut self, y: Vec<FormulaId>, mut live: Vec<FormulaId>) -> u32 {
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
    pub(super) fn split_obligations(
        &mut self,
        obligations: &[FormulaId],
    ) -> (FormulaId, Vec<FormulaId>) {
        let mut finite = Vec::new();
        let mut live = Vec::new();
        for &o in obligations {
            let conj: Vec<FormulaId> = match self.arena.node(o) {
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
    /// state's temporal variables, at any depth. Those only under a lazy `F θ` are left to the
    /// states that start `θ`: a guess holds from any later position too, so the jump can wait.
    fn relevant_nu(&mut self, state: Node) -> Vec<FormulaId> {
        let mut out = Vec::new();
        let mut seen = FxHashSet::default();
        let mut stack: Vec<FormulaId> = self
            .bdd
            .support(state)
            .into_iter()
            .filter(|&v| !self.is_lazy_var(v))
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
    pub fn jumps(&mut self, q: Node) -> Result<Vec<Breakpoint>, TranslateError> {
        let nu = self.relevant_nu(q);
        let roots: Vec<FormulaId> = self
            .bdd
            .support(q)
            .into_iter()
            .filter_map(|v| self.formula_of_var(v))
            .collect();
        let mut candidates: Vec<Vec<FormulaId>> = Vec::new();
        self.enumerate_guesses(
            &roots,
            &nu,
            0,
            &mut Vec::new(),
            &mut FxHashSet::default(),
            &mut candidates,
        )?;
        let mut targets: Vec<Breakpoint> = Vec::new();
        for y in candidates {
            if let Some(t) = self.jump_target(q, y)
                && !targets.contains(&t)
            {
                self.bdd
                    .meter()
                    .charge(size_of::<Breakpoint>() + t.pending.len() * size_of::<Node>());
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
        roots: &[FormulaId],
        nu: &[FormulaId],
        i: usize,
        y: &mut Vec<FormulaId>,
        excluded: &mut FxHashSet<FormulaId>,
        out: &mut Vec<Vec<FormulaId>>,
    ) -> Result<(), TranslateError> {
        if out.len() > self.limits.max_guesses {
            return Err(TranslateError::TooManyGuesses(self.limits.max_guesses));
        }
        self.bdd.meter().tick();
        if i == nu.len() {
            if !y.is_empty() {
                self.bdd
                    .meter()
                    .charge(size_of::<Vec<FormulaId>>() + y.len() * size_of::<FormulaId>());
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
    fn reachable_avoiding(
        &self,
        roots: &[FormulaId],
        target: FormulaId,
        blocked: &FxHashSet<FormulaId>,
    ) -> bool {
        let mut seen = FxHashSet::default();
        let mut stack: Vec<FormulaId> = roots.to_vec();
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
    fn jump_target(&mut self, q: Node, y: Vec<FormulaId>) -> Option<Breakpoint> {
        let before = self.arena.len();
        let target = self.jump_target_uncharged(q, y);
        self.charge_formulas(before);
        target
    }

    fn jump_target_uncharged(&mut self, q: Node, y: Vec<FormulaId>) -> Option<Breakpoint> {
        let yset: FxHashSet<FormulaId> = y.iter().copied().collect();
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
}
