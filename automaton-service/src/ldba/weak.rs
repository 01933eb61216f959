//! The portfolio's weak construction (Dax, Eisinger and Klaedtke, "Mechanizing the powerset
//! construction for restricted classes of ω-automata", ATVA 2007, for the idea; Manna and
//! Pnueli's obligation class): where the formula's language is an obligation, the initial
//! component alone, with no guess, is a deterministic weak automaton once each of its SCCs is
//! marked accepting or not.
//!
//! Why an SCC has one verdict: af-states keep their languages (`L(q) = σ⁻¹L(q')` along every
//! edge), so mapping each state to its language is a homomorphism onto the automaton of the
//! formula's residuals. For an obligation language that automaton is weak (all loops in one of
//! its SCCs agree), and an SCC of ours maps into one SCC there.
//!
//! Which formulae: syntactic obligation formulae (safety and co-safety under `∧ ∨ X`) are
//! built weak at once, marking each SCC by one of its cycles. For any other formula the weak
//! candidate is kept only where it is proved exact: random cycles of every SCC must agree first
//! (a cheap refusal), then the products of the candidate with the general automata of `φ` and
//! of `¬φ` must show no SCC where a word of each ends ([`Translator::weak_portfolio`]). The
//! general construction uses the same marking for its obligation region, the af-states whose
//! formulae are syntactic obligations ([`Translator::obligation_region`]). The weak
//! candidate's states are a subset of the general construction's, and being ε-free it lies
//! wholly in [`crate::reduce`]'s deterministic region, where language-equivalent states are
//! merged exactly.

use std::collections::VecDeque;

use rustc_hash::{FxHashMap, FxHashSet};

use super::{Explored, Raw, RawEdge, StateKey, TranslateError, Translator};
use crate::bdd::{FALSE, Node};
use crate::formula::{FormulaId, Node as N};
use crate::graph::tarjan;
use crate::reduce::{SplitMix, random_letter_in};

impl Translator {
    /// The weak automaton of a syntactic obligation formula (see [`Translator::wants_weak`]).
    pub(super) fn build_weak(&mut self, phi: FormulaId) -> Result<Raw, TranslateError> {
        let mut raw = self.af_automaton(phi)?;
        let (comp_of, comps) = sccs(&raw);
        for (ci, comp) in comps.iter().enumerate() {
            if let Some(accepting) = self.cycle_verdict(&raw, &comp_of, comp[0]) {
                mark_scc(&mut raw, &comp_of, comp, ci, accepting);
            }
        }
        Ok(raw)
    }

    /// The deterministic weak automaton of `phi`, where the af-states from `phi` form one
    /// (proved on the product with `general`, the general construction's automaton of `phi`,
    /// and with that of `¬φ`); `None` where they do not, or where a proof would exceed
    /// [`PRODUCT_LIMIT`].
    pub fn weak_portfolio(
        &mut self,
        phi: FormulaId,
        general: &Raw,
    ) -> Result<Option<Raw>, TranslateError> {
        if general.deterministic_by_construction {
            return Ok(None);
        }
        let mut raw = self.af_automaton(phi)?;
        let (comp_of, comps) = sccs(&raw);
        // Cheap refusal: cycles through random states of an SCC that disagree.
        let mut rng = SplitMix(0x3a4b);
        let mut verdicts: Vec<Option<bool>> = Vec::with_capacity(comps.len());
        for comp in &comps {
            let verdict = self.cycle_verdict(&raw, &comp_of, comp[0]);
            if let Some(first) = verdict {
                for _ in 0..SAMPLES {
                    let s = comp[rng.below(comp.len())];
                    let cycle = self.random_cycle(&raw, &comp_of, s, comp.len(), &mut rng);
                    let StateKey::Initial(q) = raw.states[s] else {
                        return Ok(None);
                    };
                    if self.state_holds(q, &cycle) != first {
                        return Ok(None);
                    }
                }
            }
            verdicts.push(verdict);
        }
        // The proof: which SCCs some word of `φ`, and some word of `¬φ`, ends in.
        let Some(with_phi) = self.scc_ends(&raw, &comp_of, comps.len(), general) else {
            return Ok(None);
        };
        // An SCC whose sampled cycle is rejected but where a word of `φ` ends is mixed: no
        // need to build `¬φ`'s automaton to see it.
        if verdicts
            .iter()
            .zip(&with_phi)
            .any(|(&v, &ends)| v.is_some_and(|v| v != ends))
        {
            return Ok(None);
        }
        let neg = crate::simplify::negation(&mut self.arena, phi);
        let neg = crate::simplify::simplify(&mut self.arena, neg);
        let Ok(complement) = self.build(neg) else {
            return Ok(None);
        };
        let Some(with_neg) = self.scc_ends(&raw, &comp_of, comps.len(), &complement) else {
            return Ok(None);
        };
        if with_phi.iter().zip(&with_neg).any(|(&a, &b)| a && b) {
            return Ok(None);
        }
        for (ci, comp) in comps.iter().enumerate() {
            mark_scc(&mut raw, &comp_of, comp, ci, with_phi[ci]);
        }
        Ok(Some(raw))
    }

    /// The obligation region of the initial component among `ids`: the states whose formulae
    /// are syntactic obligations, closed under successors. Its SCCs are marked as in
    /// [`Translator::build_weak`], so those states need no ε-jump: a run that enters the
    /// region stays in it, and is accepted exactly when the SCC it ends in is marked.
    pub(super) fn obligation_region(&mut self, raw: &mut Raw, ids: &[usize]) -> FxHashSet<usize> {
        let mut region: FxHashSet<usize> = ids
            .iter()
            .copied()
            .filter(|&i| match raw.states[i] {
                StateKey::Initial(q) => self.is_obligation_state(q),
                StateKey::Accepting(_) => false,
            })
            .collect();
        loop {
            let leaving: Vec<usize> = region
                .iter()
                .copied()
                .filter(|&i| raw.edges[i].iter().any(|e| !region.contains(&e.to)))
                .collect();
            if leaving.is_empty() {
                break;
            }
            for i in leaving {
                region.remove(&i);
            }
        }
        let members: Vec<usize> = region.iter().copied().collect();
        let comps = tarjan(&members, |v| {
            raw.edges[v]
                .iter()
                .map(|e| e.to)
                .filter(|t| region.contains(t))
                .collect()
        });
        let mut comp_of = vec![usize::MAX; raw.states.len()];
        for (ci, c) in comps.iter().enumerate() {
            for &v in c {
                comp_of[v] = ci;
            }
        }
        for (ci, comp) in comps.iter().enumerate() {
            if self.cycle_verdict(raw, &comp_of, comp[0]) == Some(true) {
                mark_scc(raw, &comp_of, comp, ci, true);
            }
        }
        region
    }

    /// For each SCC of deterministic `weak`, whether some word accepted by `other` has its run
    /// of `weak` end there: an accepting cycle of the product of the two whose `weak` side lies
    /// in the SCC. `None` past [`PRODUCT_LIMIT`] product states.
    fn scc_ends(
        &mut self,
        weak: &Raw,
        comp_of: &[usize],
        n_comps: usize,
        other: &Raw,
    ) -> Option<Vec<bool>> {
        let mut index: FxHashMap<(usize, usize), usize> = FxHashMap::default();
        let mut pairs: Vec<(usize, usize)> = vec![(weak.initial, other.initial)];
        index.insert(pairs[0], 0);
        // Product edges: (target, accepting in `other`).
        let mut succ: Vec<Vec<(usize, bool)>> = vec![Vec::new()];
        let mut i = 0;
        while i < pairs.len() {
            let (a, b) = pairs[i];
            let mut out = Vec::new();
            let mut targets: Vec<((usize, usize), bool)> = Vec::new();
            for ea in &weak.edges[a] {
                for eb in &other.edges[b] {
                    self.bdd.meter().tick();
                    let both = self.bdd.and(ea.label, eb.label);
                    if self.bdd.and(both, self.care) != FALSE {
                        targets.push(((ea.to, eb.to), eb.accepting));
                    }
                }
            }
            targets.extend(other.epsilon[b].iter().map(|&t| ((a, t), false)));
            for (pair, accepting) in targets {
                let j = match index.get(&pair) {
                    Some(&j) => j,
                    None => {
                        if pairs.len() >= PRODUCT_LIMIT {
                            return None;
                        }
                        let j = pairs.len();
                        index.insert(pair, j);
                        pairs.push(pair);
                        succ.push(Vec::new());
                        j
                    }
                };
                out.push((j, accepting));
            }
            succ[i] = out;
            i += 1;
        }
        let ids: Vec<usize> = (0..pairs.len()).collect();
        let comps = tarjan(&ids, |v| succ[v].iter().map(|&(t, _)| t).collect());
        let mut product_comp = vec![0; pairs.len()];
        for (ci, c) in comps.iter().enumerate() {
            for &v in c {
                product_comp[v] = ci;
            }
        }
        let mut ends = vec![false; n_comps];
        for (v, out) in succ.iter().enumerate() {
            if out
                .iter()
                .any(|&(t, accepting)| accepting && product_comp[t] == product_comp[v])
            {
                ends[comp_of[pairs[v].0]] = true;
            }
        }
        Some(ends)
    }

    /// The verdict of the shortest cycle from `p` back to `p` on `p`'s language, or `None` in a
    /// trivial SCC (no run stays there).
    fn cycle_verdict(&mut self, raw: &Raw, comp_of: &[usize], p: usize) -> Option<bool> {
        let cycle = path_within(raw, comp_of, p, p)?;
        let StateKey::Initial(q) = raw.states[p] else {
            return None;
        };
        let letters: Vec<Vec<bool>> = cycle.iter().map(|&label| self.letter_in(label)).collect();
        Some(self.state_holds(q, &letters))
    }

    /// The af-states from `phi` and their edges, none accepting yet.
    fn af_automaton(&mut self, phi: FormulaId) -> Result<Raw, TranslateError> {
        let mut auto = Explored::new(self.limits.max_states);
        auto.raw.deterministic_by_construction = true;
        let q0 = self.unfold(phi);
        let q0 = self.simplified_state(q0);
        auto.add(self.bdd.meter(), StateKey::Initial(q0), Some(phi))?;
        while let Some(i) = auto.queue.pop_front() {
            let StateKey::Initial(q) = auto.raw.states[i] else {
                continue;
            };
            for succ in self.af_successors(q) {
                let j = auto.add(self.bdd.meter(), StateKey::Initial(succ.state), None)?;
                if auto.raw.residual[j].is_none() {
                    auto.raw.residual[j] = Some(succ.residual);
                }
                let edge = RawEdge {
                    label: succ.label,
                    to: j,
                    accepting: false,
                };
                auto.push_edge(self.bdd.meter(), i, edge);
            }
        }
        Ok(auto.raw)
    }

    /// A random cycle from `p` back to `p` inside `p`'s SCC (of `size` states): a random walk
    /// of up to `2·size` random letters, then a shortest path home with random letters.
    fn random_cycle(
        &mut self,
        raw: &Raw,
        comp_of: &[usize],
        p: usize,
        size: usize,
        rng: &mut SplitMix,
    ) -> Vec<Vec<bool>> {
        let steps = 1 + rng.below(2 * size);
        let mut letters = Vec::new();
        let mut at = p;
        for _ in 0..4 * steps {
            if letters.len() == steps {
                break;
            }
            let letter = random_letter_in(self, self.care, rng);
            let edge = raw.edges[at].iter().find(|e| {
                self.bdd.eval(e.label, |v| {
                    letter.get(v as usize).copied().unwrap_or(false)
                })
            });
            if let Some(e) = edge.filter(|e| comp_of[e.to] == comp_of[p]) {
                at = e.to;
                letters.push(letter);
            }
        }
        if at != p || letters.is_empty() {
            for label in path_within(raw, comp_of, at, p).unwrap_or_default() {
                let within = self.bdd.and(label, self.care);
                letters.push(random_letter_in(self, within, rng));
            }
        }
        letters
    }

    /// One letter of `label` within the alphabet, as a truth value per atom.
    fn letter_in(&mut self, label: Node) -> Vec<bool> {
        let within = self.bdd.and(label, self.care);
        let mut letter = vec![false; self.n_atoms as usize];
        for (v, positive) in self.bdd.any_sat(within).unwrap_or_default() {
            if let Some(slot) = letter.get_mut(v as usize) {
                *slot = positive;
            }
        }
        letter
    }

    /// Whether `cycle^ω` satisfies unfolded state `q`: its atoms read at the cycle's first
    /// letter, its temporal variables (next-step obligations) at the second position.
    fn state_holds(&mut self, q: Node, cycle: &[Vec<bool>]) -> bool {
        let next = 1 % cycle.len();
        let support = self.bdd.support(q);
        let mut value: FxHashMap<u32, bool> = FxHashMap::default();
        let mut eval = LassoEval::new(cycle);
        for v in support {
            if v < self.n_atoms {
                continue;
            }
            let truth = self
                .next_formula(v)
                .is_some_and(|g| eval.values(&self.arena, g)[next]);
            value.insert(v, truth);
        }
        self.bdd.eval(q, |v| {
            if v < self.n_atoms {
                cycle[0][v as usize]
            } else {
                value.get(&v).copied().unwrap_or(false)
            }
        })
    }
}

/// Random cycles per SCC that must agree before a candidate is checked exactly.
const SAMPLES: usize = 32;
/// Most product states one exactness proof explores.
const PRODUCT_LIMIT: usize = 100_000;

/// The SCCs of the letter-edge graph: each state's component, and the components.
fn sccs(raw: &Raw) -> (Vec<usize>, Vec<Vec<usize>>) {
    let ids: Vec<usize> = (0..raw.states.len()).collect();
    let comps = tarjan(&ids, |v| raw.edges[v].iter().map(|e| e.to).collect());
    let mut comp_of = vec![0; raw.states.len()];
    for (ci, c) in comps.iter().enumerate() {
        for &v in c {
            comp_of[v] = ci;
        }
    }
    (comp_of, comps)
}

/// Marks the edges inside SCC `ci` accepting (or not).
fn mark_scc(raw: &mut Raw, comp_of: &[usize], comp: &[usize], ci: usize, accepting: bool) {
    for &v in comp {
        for e in raw.edges[v].iter_mut() {
            e.accepting = accepting && comp_of[e.to] == ci;
        }
    }
}

/// The labels along a shortest path of at least one edge from `from` to `to` inside their SCC
/// (breadth first), or `None` if there is none (`from == to` in a trivial SCC).
fn path_within(raw: &Raw, comp_of: &[usize], from: usize, to: usize) -> Option<Vec<Node>> {
    let ci = comp_of[from];
    // parent[v] = (previous state, label of the edge into v)
    let mut parent: FxHashMap<usize, (usize, Node)> = FxHashMap::default();
    let mut queue = VecDeque::from([from]);
    while let Some(v) = queue.pop_front() {
        for e in &raw.edges[v] {
            if comp_of[e.to] != ci {
                continue;
            }
            if e.to == to {
                let mut labels = vec![e.label];
                let mut at = v;
                while at != from {
                    let (prev, label) = parent[&at];
                    labels.push(label);
                    at = prev;
                }
                labels.reverse();
                return Some(labels);
            }
            if let std::collections::hash_map::Entry::Vacant(slot) = parent.entry(e.to) {
                slot.insert((v, e.label));
                queue.push_back(e.to);
            }
        }
    }
    None
}

/// Truth values of NNF formulae at every position of the word `cycle^ω` (the fixpoints of
/// [`crate::semantics::holds`], over the translation's own formulae), memoised per formula.
struct LassoEval<'a> {
    cycle: &'a [Vec<bool>],
    memo: FxHashMap<FormulaId, Vec<bool>>,
}

impl<'a> LassoEval<'a> {
    fn new(cycle: &'a [Vec<bool>]) -> Self {
        LassoEval {
            cycle,
            memo: FxHashMap::default(),
        }
    }

    /// `f`'s truth at each position, its subformulae evaluated first (children are interned
    /// before their parents, so ascending ids are a bottom-up order; no recursion).
    fn values(&mut self, arena: &crate::formula::Arena, f: FormulaId) -> &[bool] {
        if !self.memo.contains_key(&f) {
            let mut pending = vec![f];
            let mut order = Vec::new();
            while let Some(g) = pending.pop() {
                if self.memo.contains_key(&g) || order.contains(&g) {
                    continue;
                }
                order.push(g);
                pending.extend(arena.children(g));
            }
            order.sort_unstable();
            for g in order {
                if !self.memo.contains_key(&g) {
                    let v = self.compute(arena, g);
                    self.memo.insert(g, v);
                }
            }
        }
        &self.memo[&f]
    }

    fn compute(&self, arena: &crate::formula::Arena, f: FormulaId) -> Vec<bool> {
        let n = self.cycle.len();
        let succ = |i: usize| (i + 1) % n;
        let of = |g: &FormulaId| &self.memo[g];
        // Fixpoint of res[i] = step(i, res[i + 1]) from `init` (false: least, true: greatest).
        let fix = |init: bool, step: &dyn Fn(usize, bool) -> bool| -> Vec<bool> {
            let mut res = vec![init; n];
            loop {
                let mut changed = false;
                for i in (0..n).rev() {
                    let v = step(i, res[succ(i)]);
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
        match arena.node(f) {
            N::Tt => vec![true; n],
            N::Ff => vec![false; n],
            N::Lit { atom, positive } => self
                .cycle
                .iter()
                .map(|l| l.get(*atom as usize).copied().unwrap_or(false) == *positive)
                .collect(),
            N::And(xs) => (0..n).map(|i| xs.iter().all(|x| of(x)[i])).collect(),
            N::Or(xs) => (0..n).map(|i| xs.iter().any(|x| of(x)[i])).collect(),
            N::X(a) => (0..n).map(|i| of(a)[succ(i)]).collect(),
            N::Fin(a) => fix(false, &|i, next| of(a)[i] || next),
            N::Glob(a) => fix(true, &|i, next| of(a)[i] && next),
            N::U(a, b) => fix(false, &|i, next| of(b)[i] || (of(a)[i] && next)),
            N::W(a, b) => fix(true, &|i, next| of(b)[i] || (of(a)[i] && next)),
            N::R(a, b) => fix(true, &|i, next| of(b)[i] && (of(a)[i] || next)),
            N::M(a, b) => fix(false, &|i, next| of(b)[i] && (of(a)[i] || next)),
        }
    }
}

impl Translator {
    /// Whether `f` is a syntactic obligation formula that neither the safety nor the co-safety
    /// construction covers: what [`Translator::build_weak`] builds without a proof.
    pub fn wants_weak(&self, f: FormulaId) -> bool {
        let info = self.arena.info(f);
        info.obligation && !info.safety && !info.cosafety
    }
}

#[cfg(test)]
mod tests {
    use crate::{Options, translate};

    /// Obligation formulae get a deterministic automaton with no ε, one state per residual
    /// language (the minimum for a deterministic automaton): `F a | G b` has `φ`, `tt` and
    /// `F a`; `(F a & G b) | (G c & F d)` has itself, `G c & F d`, `G c`, `F a & G b`, `G b`,
    /// `(F a & G b) | G c`, `G b | (G c & F d)` and `G b | G c`.
    #[test]
    fn obligation_formulae_are_deterministic_and_small() {
        let cases = [
            ("F a | G b", 3),
            ("F a & G b", 2),
            ("(F a & G b) | (G c & F d)", 8),
        ];
        for (formula, states) in cases {
            let ldba = translate(formula, &Options::default()).expect(formula);
            assert!(ldba.deterministic, "{formula}");
            assert_eq!(ldba.num_epsilon(), 0, "{formula}");
            assert_eq!(ldba.num_live_states(), states, "{formula}");
        }
    }
}
