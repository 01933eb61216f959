//! LTL → limit-deterministic Büchi automaton, in the SEJK16 family (Sickert, Esparza, Jaax,
//! Křetínský, CAV 2016), as refined by Owl's asymmetric construction and the Master Theorem of
//! Esparza, Křetínský and Sickert (LICS 2018 / JACM 2020, "EKS20").
//!
//! Shape of the result:
//! - The **initial component** holds af-states: formulae up to propositional equivalence,
//!   eagerly unfolded ([`Translator::unfold`]), stepped by the after-function
//!   ([`Translator::af_successors`]), and each rewritten through its formula by the
//!   simplifier ([`Translator::simplified_state`]). It is deterministic (but for the lazy member of the portfolio below). Edges into syntactic safety states are
//!   accepting, which is how safety and co-safety formulae are accepted without ε; so are the
//!   edges inside accepting SCCs of its obligation region (states whose formulae are syntactic
//!   obligations, [`Translator::obligation_region`]), which need no ε either.
//! - **ε-jumps** guess a set `Y` of ν-subformulae (G, W, R) that hold from now on
//!   ([`Translator::jumps`]): EKS20 Lemma 5.3 and the asymmetric variant of its Theorem 5.5.
//!   After the guess the remainder `q[Y]μ` is co-safety and each `ψ ∈ Y` becomes an obligation
//!   `G(obl(ψ)[Y]μ)` of G(safety) or G(co-safety) type.
//! - The **accepting component** checks a guess deterministically ([`Breakpoint`]): a safety part
//!   stepped by af, the one-shot remainder, and one pending-copies tracker per G(co-safety)
//!   obligation, visited round-robin so that a single Büchi mark (on edges) suffices.
//! - A **portfolio** bypasses the guess where no nondeterminism is needed: safety and co-safety
//!   formulae are their initial component, and conjunctions of safety, co-safety and
//!   G(co-safety) formulae (which covers ∧ GF and G(a → F b)) start directly in the
//!   accepting component ([`Translator::direct_start`]); other obligation formulae (Boolean
//!   combinations of safety and co-safety) are their initial component with each SCC marked
//!   by one of its cycles, a deterministic weak automaton ([`Translator::build_weak`], [`Translator::weak_portfolio`]).
//!   Its last member starts `F θ` (θ not co-safety) lazily (the translator's `lazy` flag): the state
//!   keeps `F θ` pending and an ε-jump into the initial component starts `θ`, so that no state
//!   tracks several attempts of `θ` at once; kept where it is smaller (`automaton.rs`). So is
//!   the split member ([`Translator::build_split`]): a disjunction translated disjunct by
//!   disjunct, entered by an ε-jump into each, where the initial component would track the
//!   disjuncts' product; and the state-split member (the translator's `split_states` flag):
//!   the same choice at every step, a state whose residual is a disjunction reading its
//!   first clause's letters and jumping into the others.
//!
//! The module owns the construction, from an NNF formula to the raw automaton ([`Raw`]) that
//! [`crate::automaton`] cleans up. Its files follow the construction's parts:
//! - `initial.rs`: the initial component (unfolding, the after-function, one-shot obligations);
//! - `jumps.rs`: G-set guesses, the μ-substitution and the ε-jumps they yield;
//! - `accepting.rs`: the accepting component's breakpoint states and their successors;
//! - `portfolio.rs`: direct starts in the accepting component, with no guess;
//! - `split.rs`: disjunctions translated disjunct by disjunct, or split state by state, with
//!   no product;
//! - `weak.rs`: obligation formulae as deterministic weak automata, with no guess;
//! - this file: the shared types, the translator's variable table and [`Translator::build`],
//!   which explores the parts in that order.

mod accepting;
mod initial;
mod jumps;
mod portfolio;
mod split;
mod weak;

use std::collections::VecDeque;

use rustc_hash::{FxHashMap, FxHashSet};

use crate::bdd::{Bdd, MEMO_BYTES, Node, TRUE};
use crate::budget::Meter;
use crate::formula::{Arena, FormulaId, Node as N};

pub use accepting::{Breakpoint, BreakpointEdge};
pub use initial::AfSuccessor;
pub use jumps::Guess;

/// Estimated bytes one interned formula keeps (node, info, index entry).
const FORMULA_BYTES: usize = 96;
/// Estimated bytes one raw edge keeps, with vector slack.
const EDGE_BYTES: usize = 2 * size_of::<RawEdge>();

/// Estimated bytes one raw state keeps: its key twice (state list and index), its
/// per-state vectors and an index slot.
fn state_bytes(key: &StateKey) -> usize {
    let pending = match key {
        StateKey::Initial(_) => 0,
        StateKey::Accepting(st) => st.pending.len() * size_of::<Node>(),
    };
    2 * (size_of::<StateKey>() + pending)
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

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum StateKey {
    /// An af-state of the initial component: the unfolded formula as a BDD.
    Initial(Node),
    /// A breakpoint state of the accepting component.
    Accepting(Breakpoint),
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
    pub origin: Vec<Option<FormulaId>>,
    /// For initial-component states: a residual (next-step obligations) that leads there.
    pub residual: Vec<Option<Node>>,
    /// Whether the portfolio built the automaton without any guess.
    pub deterministic_by_construction: bool,
}

impl Raw {
    /// An automaton with no states yet, for a construction to fill.
    fn empty(deterministic_by_construction: bool) -> Raw {
        Raw {
            states: Vec::new(),
            edges: Vec::new(),
            epsilon: Vec::new(),
            initial: 0,
            origin: Vec::new(),
            residual: Vec::new(),
            deterministic_by_construction,
        }
    }
}

/// The translation context: formula arena, BDD manager and the variable table linking them.
pub struct Translator {
    pub arena: Arena,
    pub bdd: Bdd,
    pub n_atoms: u32,
    /// The alphabet: assignments outside it never occur.
    pub care: Node,
    var_formula: Vec<FormulaId>,
    formula_var: FxHashMap<FormulaId, u32>,
    unfold_memo: FxHashMap<FormulaId, Node>,
    succ_memo: FxHashMap<Node, Node>,
    /// [`Translator::simplified_state`]'s results.
    state_memo: FxHashMap<Node, Node>,
    /// Whether af-states are rewritten by [`crate::simplify`] (off for `--unsimplified`).
    pub simplify_states: bool,
    /// Whether obligation formulae are built as deterministic weak automata (off for
    /// `--no-weak`).
    pub weak: bool,
    cof_memo: FxHashMap<Node, Vec<(Node, Node)>>,
    /// Whether the initial component starts `F θ` (θ not co-safety) lazily: the state keeps
    /// `F θ` as a pending obligation and an ε-jump starts `θ` ([`Translator::lazy_jumps`]),
    /// instead of tracking every attempt of `θ` started so far.
    pub(crate) lazy: bool,
    /// Whether initial-component states whose residual is a disjunction jump into its
    /// clauses instead of tracking them together ([`Translator::state_clauses`]).
    pub(crate) split_states: bool,
    /// The variables of lazily started `F θ`, distinct from the eager variable of `F θ`
    /// (which `X F θ` shares): by formula, and the set of them.
    lazy_var: FxHashMap<FormulaId, u32>,
    lazy_vars: FxHashSet<u32>,
    lazy_unfold_memo: FxHashMap<FormulaId, Node>,
    lazy_succ_memo: FxHashMap<Node, Node>,
    lazy_state_memo: FxHashMap<Node, Node>,
    absorbing_memo: FxHashMap<(u32, usize), bool>,
    /// Temporal subformulae that are co-safety and have only co-safety temporal ancestors:
    /// obligations that are created once and never regenerated.
    one_shot: FxHashSet<FormulaId>,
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
            state_memo: FxHashMap::default(),
            simplify_states: true,
            weak: true,
            cof_memo: FxHashMap::default(),
            lazy: false,
            split_states: false,
            lazy_var: FxHashMap::default(),
            lazy_vars: FxHashSet::default(),
            lazy_unfold_memo: FxHashMap::default(),
            lazy_succ_memo: FxHashMap::default(),
            lazy_state_memo: FxHashMap::default(),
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
    fn var(&mut self, f: FormulaId) -> Node {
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

    /// The variable of lazily started `f = F θ` (created on first use).
    fn lazy_var_of(&mut self, f: FormulaId) -> Node {
        let v = match self.lazy_var.get(&f) {
            Some(&v) => v,
            None => {
                let v = self.n_atoms + self.var_formula.len() as u32;
                self.var_formula.push(f);
                self.lazy_var.insert(f, v);
                self.lazy_vars.insert(v);
                v
            }
        };
        self.bdd.var(v)
    }

    /// The bounds the construction runs under.
    pub fn limits(&self) -> Limits {
        self.limits
    }

    /// Other bounds, for the next [`Self::build`].
    pub fn set_limits(&mut self, limits: Limits) {
        self.limits = limits;
    }

    /// Whether `phi` has an `F θ` with `θ` not co-safety, which `lazy` would start by
    /// an ε-jump.
    pub fn has_lazy_start(&self, phi: FormulaId) -> bool {
        let mut stack = vec![phi];
        let mut seen = FxHashSet::default();
        while let Some(f) = stack.pop() {
            if !seen.insert(f) {
                continue;
            }
            if let N::Fin(a) = *self.arena.node(f)
                && !self.arena.info(a).cosafety
            {
                return true;
            }
            stack.extend(self.arena.children(f));
        }
        false
    }

    /// Whether `v` is the variable of a lazily started `F θ`.
    pub(crate) fn is_lazy_var(&self, v: u32) -> bool {
        self.lazy_vars.contains(&v)
    }

    /// The formula of temporal variable `v`.
    pub fn formula_of_var(&self, v: u32) -> Option<FormulaId> {
        v.checked_sub(self.n_atoms)
            .and_then(|i| self.var_formula.get(i as usize).copied())
    }

    /// What temporal variable `v` requires of the *next* position: `ψ` for `X ψ`, the formula
    /// itself for `F G U W R M` (whose unfolding leaves them as next-step obligations).
    pub fn next_formula(&self, v: u32) -> Option<FormulaId> {
        let f = self.formula_of_var(v)?;
        Some(match self.arena.node(f) {
            N::X(a) => *a,
            _ => f,
        })
    }

    /// Builds the raw automaton for NNF formula `phi`.
    pub fn build(&mut self, phi: FormulaId) -> Result<Raw, TranslateError> {
        if self.weak && self.wants_weak(phi) {
            return self.build_weak(phi);
        }
        self.compute_one_shot(phi);
        let info = self.arena.info(phi);
        let mut auto = Explored::new(self.limits.max_states);

        let direct = if info.safety || info.cosafety {
            None
        } else {
            self.direct_start(phi)
        };
        if let Some(start) = direct {
            auto.raw.deterministic_by_construction = true;
            auto.raw.initial = auto.add(self.bdd.meter(), StateKey::Accepting(start), Some(phi))?;
        } else {
            let q0 = self.unfold_initial(phi);
            let q0 = self.simplified_state(q0);
            auto.raw.deterministic_by_construction = info.safety || info.cosafety;
            auto.raw.initial = auto.add(self.bdd.meter(), StateKey::Initial(q0), Some(phi))?;
        }

        // Explore the initial component first: jumps need its SCCs. `unblocked[i]`: state i
        // is entered through some residual that owes no one-shot obligation.
        let mut initial_ids = Vec::new();
        let mut unblocked: FxHashSet<usize> = FxHashSet::default();
        let phi_next = self.next_bdd(phi);
        if !self.owes_one_shot(phi_next) {
            unblocked.insert(auto.raw.initial);
        }
        while let Some(i) = auto.queue.pop_front() {
            let StateKey::Initial(q) = auto.raw.states[i].clone() else {
                // Accepting states (direct start) are explored below.
                auto.queue.push_front(i);
                break;
            };
            initial_ids.push(i);
            // ε-jumps within the initial component: a split state reads its first clause's
            // letters and jumps into the others; a lazy state starts its pending `F θ`.
            let mut letters_of = q;
            let mut jumps = Vec::new();
            if self.split_states
                && let Some((first, rest)) = self.state_clauses(auto.raw.residual[i], q)
            {
                letters_of = first;
                jumps = rest;
            }
            if self.lazy {
                jumps.extend(self.lazy_jumps(q));
            }
            for t in jumps {
                let j = auto.add(self.bdd.meter(), StateKey::Initial(t), None)?;
                // Blocking is an economy of jumps; an ε-entered state may always jump.
                unblocked.insert(j);
                auto.push_jump(self.bdd.meter(), i, j);
            }
            for succ in self.af_successors(letters_of) {
                let accepting = self.is_safety_state(succ.state);
                let j = auto.add(self.bdd.meter(), StateKey::Initial(succ.state), None)?;
                if auto.raw.residual[j].is_none() {
                    auto.raw.residual[j] = Some(succ.residual);
                }
                if succ.unblocked {
                    unblocked.insert(j);
                }
                let edge = RawEdge {
                    label: succ.label,
                    to: j,
                    accepting,
                };
                auto.push_edge(self.bdd.meter(), i, edge);
            }
        }

        if !auto.raw.deterministic_by_construction {
            // Split states' runs may cycle through their ε-jumps; their letters are not their
            // formulae's after-function, so no SCC verdict marks them (the obligation region).
            let cyclic = cyclic_states(&auto.raw, &initial_ids, self.split_states);
            let region = if self.weak && !self.split_states {
                self.obligation_region(&mut auto.raw, &initial_ids)
            } else {
                FxHashSet::default()
            };
            for &i in &initial_ids {
                let StateKey::Initial(q) = auto.raw.states[i].clone() else {
                    continue;
                };
                if !cyclic.contains(&i)
                    || !unblocked.contains(&i)
                    || region.contains(&i)
                    || self.is_safety_state(q)
                {
                    continue;
                }
                for t in self.jumps(q)? {
                    let j = auto.add(self.bdd.meter(), StateKey::Accepting(t), None)?;
                    auto.push_jump(self.bdd.meter(), i, j);
                }
            }
        }

        while let Some(i) = auto.queue.pop_front() {
            let StateKey::Accepting(st) = auto.raw.states[i].clone() else {
                continue;
            };
            for edge in self.acc_successors(&st) {
                let j = auto.add(self.bdd.meter(), StateKey::Accepting(edge.to), None)?;
                let edge = RawEdge {
                    label: edge.label,
                    to: j,
                    accepting: edge.accepting,
                };
                auto.push_edge(self.bdd.meter(), i, edge);
            }
        }
        Ok(auto.raw)
    }
}

/// The automaton [`Translator::build`] explores: its states by key, and those still to
/// expand, first come first expanded.
struct Explored {
    raw: Raw,
    index: FxHashMap<StateKey, usize>,
    queue: VecDeque<usize>,
    max_states: usize,
}

impl Explored {
    fn new(max_states: usize) -> Self {
        Explored {
            raw: Raw::empty(false),
            index: FxHashMap::default(),
            queue: VecDeque::new(),
            max_states,
        }
    }

    /// The state of `key`, added (and queued) where new; over `max_states` it is an error.
    fn add(
        &mut self,
        meter: &Meter,
        key: StateKey,
        origin: Option<FormulaId>,
    ) -> Result<usize, TranslateError> {
        if let Some(&i) = self.index.get(&key) {
            return Ok(i);
        }
        if self.raw.states.len() >= self.max_states {
            return Err(TranslateError::TooManyStates(self.max_states));
        }
        meter.charge(state_bytes(&key));
        let raw = &mut self.raw;
        let i = raw.states.len();
        raw.states.push(key.clone());
        raw.edges.push(Vec::new());
        raw.epsilon.push(Vec::new());
        raw.origin.push(origin);
        raw.residual.push(None);
        self.index.insert(key, i);
        self.queue.push_back(i);
        Ok(i)
    }

    /// An ε-jump `from → to`, once.
    fn push_jump(&mut self, meter: &Meter, from: usize, to: usize) {
        if !self.raw.epsilon[from].contains(&to) {
            meter.charge(2 * size_of::<usize>());
            self.raw.epsilon[from].push(to);
        }
    }

    /// A letter edge out of `from`.
    fn push_edge(&mut self, meter: &Meter, from: usize, edge: RawEdge) {
        meter.charge(EDGE_BYTES);
        self.raw.edges[from].push(edge);
    }
}

/// States of `ids` that lie on a cycle of the letter-edge graph restricted to `ids` (with
/// `with_epsilon`, of the graph of letter edges and ε-jumps).
fn cyclic_states(raw: &Raw, ids: &[usize], with_epsilon: bool) -> FxHashSet<usize> {
    let set: FxHashSet<usize> = ids.iter().copied().collect();
    let succ = |i: usize| -> Vec<usize> {
        let jumps = raw.epsilon[i].iter().filter(|_| with_epsilon);
        raw.edges[i]
            .iter()
            .map(|e| e.to)
            .chain(jumps.copied())
            .filter(|t| set.contains(t))
            .collect()
    };
    let comps = crate::graph::tarjan(ids, succ);
    let mut out = FxHashSet::default();
    for comp in comps {
        if comp.len() > 1 || succ(comp[0]).contains(&comp[0]) {
            out.extend(comp);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use crate::{Options, translate};

    /// The design doc's "Reference sizes (Owl, transition-based Büchi)", ε kept and the sink
    /// not counted, plus the worked example's shape: these sizes must not drift.
    #[test]
    fn reference_sizes_of_the_design_doc() {
        let cases = [
            ("G F a", 1, true),
            ("G F a & G F b", 2, true),
            ("G F a & G F b & G F c & G F d & G F e", 5, true),
            ("F G a", 2, false),
            ("(F G a) | F b", 3, false),
            ("G (a -> F b)", 2, true),
            ("G F a | F G b", 3, false),
        ];
        for (formula, states, deterministic) in cases {
            let ldba = translate(formula, &Options::default()).expect(formula);
            assert_eq!(ldba.num_live_states(), states, "{formula}");
            // ∧ GF and G(a → F b) are direct starts of the portfolio: no guess, no ε.
            assert_eq!(ldba.deterministic, deterministic, "{formula}");
        }
        // The worked example: one ε-jump, from q0 into the check of the guess {G a}.
        let ldba = translate("(F G a) | F b", &Options::default()).expect("worked example");
        assert_eq!(ldba.num_epsilon(), 1);
    }
}
