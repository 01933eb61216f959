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

use super::{Raw, StateKey, TranslateError, Translator};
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
}
