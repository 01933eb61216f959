//! The portfolio's split member: a formula whose Boolean skeleton is a disjunction, translated
//! disjunct by disjunct (the tableau's choice of a disjunct, as Gerth, Peled, Vardi and
//! Wolper's construction and Spot's make it on their first step, made here by one ε-jump).
//!
//! Why: the deterministic initial component tracks every disjunct of a state at once, so a
//! disjunction of two formulae with m and n af-states costs up to m·n states where the
//! disjuncts' automata side by side cost m + n. The start state copies one disjunct's first
//! letter edges and jumps into each other disjunct's automaton; nothing enters it again, so it
//! accepts `L(φ) = ⋃ L(clause)` and every other state keeps its language. The accepting
//! components stay deterministic and closed: the automaton is still limit-deterministic.
//!
//! The state-split member makes the same choice after every letter: an initial-component
//! state whose residual has several clauses reads the first clause's letters and jumps into
//! the others' states ([`Translator::state_clauses`]).

use super::{Raw, StateKey, TranslateError, Translator};
use crate::bdd::{FALSE, Node, TRUE};
use crate::formula::{FormulaId, Node as N};

/// Most clauses a split may have: each is a translation of its own.
pub const MAX_CLAUSES: usize = 8;

impl Translator {
    /// The clauses of `phi`'s disjunctive normal form over its non-Boolean subformulae
    /// (temporal formulae and literals as atoms), each simplified; `None` where there are
    /// fewer than two or more than [`MAX_CLAUSES`].
    pub fn disjuncts(&mut self, phi: FormulaId) -> Option<Vec<FormulaId>> {
        let before = self.arena.len();
        let clauses = self.dnf(phi)?;
        let mut out: Vec<FormulaId> = Vec::with_capacity(clauses.len());
        for clause in clauses {
            let mut c = self.arena.and(clause);
            if self.simplify_states {
                c = crate::simplify::simplify(&mut self.arena, c);
            }
            if c != crate::formula::FF && !out.contains(&c) {
                out.push(c);
            }
        }
        self.charge_formulas(before);
        (out.len() >= 2).then_some(out)
    }

    /// The DNF of `f` as conjunct lists, `None` past [`MAX_CLAUSES`] clauses. Looks through
    /// the operators that distribute over a disjunction: `X`, `F`, the right side of `U` and
    /// the left side of `M` (`F (a ∨ b) ≡ F a ∨ F b`, `(a ∨ b) M c ≡ a M c ∨ b M c`).
    fn dnf(&mut self, f: FormulaId) -> Option<Vec<Vec<FormulaId>>> {
        match self.arena.node(f).clone() {
            N::Or(xs) => {
                let mut out = Vec::new();
                for &x in xs.iter() {
                    out.extend(self.dnf(x)?);
                    if out.len() > MAX_CLAUSES {
                        return None;
                    }
                }
                Some(out)
            }
            N::And(xs) => {
                let mut out: Vec<Vec<FormulaId>> = vec![Vec::new()];
                for &x in xs.iter() {
                    let part = self.dnf(x)?;
                    if out.len() * part.len() > MAX_CLAUSES {
                        return None;
                    }
                    out = out
                        .iter()
                        .flat_map(|c| {
                            part.iter().map(move |d| {
                                let mut e = c.clone();
                                e.extend_from_slice(d);
                                e
                            })
                        })
                        .collect();
                }
                Some(out)
            }
            N::X(a) => self.distribute(f, a, |arena, c| {
                let c = arena.and(c);
                arena.next(c)
            }),
            N::Fin(a) => self.distribute(f, a, |arena, c| {
                let c = arena.and(c);
                arena.finally(c)
            }),
            N::U(a, b) => self.distribute(f, b, |arena, c| {
                let c = arena.and(c);
                arena.until(a, c)
            }),
            N::M(a, b) => self.distribute(f, a, |arena, c| {
                let c = arena.and(c);
                arena.strong_release(c, b)
            }),
            _ => Some(vec![vec![f]]),
        }
    }

    /// `f`, an operator that distributes over disjunctions in its operand `inner`, as one
    /// clause per clause of `inner` (each rebuilt by `wrap`), or as itself where `inner` has one.
    fn distribute(
        &mut self,
        f: FormulaId,
        inner: FormulaId,
        wrap: impl Fn(&mut crate::formula::Arena, Vec<FormulaId>) -> FormulaId,
    ) -> Option<Vec<Vec<FormulaId>>> {
        let clauses = self.dnf(inner)?;
        if clauses.len() < 2 {
            return Some(vec![vec![f]]);
        }
        Some(
            clauses
                .into_iter()
                .map(|c| vec![wrap(&mut self.arena, c)])
                .collect(),
        )
    }

    /// The split automaton of `phi ≡ ⋁ clauses`: each clause's automaton ([`Self::build`]),
    /// side by side, and a start state (keyed as `phi`'s) with the letter edges of the first
    /// clause whose start lies in the initial component and an ε-jump into each other clause's
    /// start.
    pub fn build_split(
        &mut self,
        phi: FormulaId,
        clauses: &[FormulaId],
    ) -> Result<Raw, TranslateError> {
        let max_states = self.limits.max_states;
        let mut raw = Raw::empty(false);
        let q0 = self.unfold_initial(phi);
        let q0 = self.simplified_state(q0);
        raw.states.push(StateKey::Initial(q0));
        raw.edges.push(Vec::new());
        raw.epsilon.push(Vec::new());
        raw.origin.push(Some(phi));
        raw.residual.push(None);
        raw.initial = 0;
        let mut starts = Vec::with_capacity(clauses.len());
        for &c in clauses {
            let part = self.build(c)?;
            let offset = raw.states.len();
            if offset + part.states.len() > max_states {
                return Err(TranslateError::TooManyStates(max_states));
            }
            let initial_component = matches!(part.states[part.initial], StateKey::Initial(_));
            starts.push((offset + part.initial, initial_component));
            raw.states.extend(part.states);
            raw.edges.extend(part.edges.into_iter().map(|es| {
                es.into_iter()
                    .map(|mut e| {
                        e.to += offset;
                        e
                    })
                    .collect()
            }));
            raw.epsilon.extend(
                part.epsilon
                    .into_iter()
                    .map(|ts| ts.into_iter().map(|t| t + offset).collect()),
            );
            raw.origin.extend(part.origin);
            raw.residual.extend(part.residual);
        }
        let donor = starts
            .iter()
            .position(|&(_, initial_component)| initial_component)
            .unwrap_or(0);
        for (k, &(start, _)) in starts.iter().enumerate() {
            if k == donor {
                raw.edges[0] = raw.edges[start].clone();
                // The start takes the donor's first step: its jumps from there are the start's.
                let jumps = raw.epsilon[start].clone();
                raw.epsilon[0].extend(jumps);
            } else {
                raw.epsilon[0].push(start);
            }
        }
        let mut seen = rustc_hash::FxHashSet::default();
        raw.epsilon[0].retain(|&t| seen.insert(t));
        Ok(raw)
    }

    /// The clauses of a state's residual, as states: the first, whose letters a split state
    /// reads, and the others, which it jumps into (the split member's
    /// [`Translator::split_states`], the tableau's choice of a disjunct at every step).
    /// `None` where the residual (one that leads to `q`) has one clause, or more than
    /// [`MAX_CLAUSES`], or a clause that is `q` itself. Sound and complete because the clauses'
    /// languages make up `q`'s: `L(q) = L(r) = ⋃ L(c)` for a residual `r` of `q` with prime
    /// implicants `c` (states are monotone in their temporal variables).
    pub(super) fn state_clauses(
        &mut self,
        residual: Option<Node>,
        q: Node,
    ) -> Option<(Node, Vec<Node>)> {
        let r = residual?;
        let (cubes, _) = self.bdd.isop(r, r);
        if cubes.len() < 2 || cubes.len() > MAX_CLAUSES {
            return None;
        }
        let mut states: Vec<Node> = Vec::with_capacity(cubes.len());
        for cube in cubes {
            self.bdd.meter().tick();
            let mut c = TRUE;
            for (v, positive) in cube {
                let mut l = self.bdd.var(v);
                if !positive {
                    l = self.bdd.not(l);
                }
                c = self.bdd.and(c, l);
            }
            let t = self.af_residual(c);
            let t = self.simplified_state(t);
            if t == q {
                return None;
            }
            if t != FALSE && !states.contains(&t) {
                states.push(t);
            }
        }
        if states.len() < 2 {
            return None;
        }
        let first = states.remove(0);
        Some((first, states))
    }
}
