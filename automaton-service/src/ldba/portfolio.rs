//! The portfolio (the design doc's "Portfolio: direct deterministic constructions, with no
//! ε"): conjunctions of safety, co-safety and G(co-safety) formulae start directly in the
//! accepting component, so their automaton needs no guess.

use super::{Breakpoint, Translator};
use crate::formula::{FormulaId, Node as N};

impl Translator {
    /// `f ≡ G χ` with `χ` co-safety, looking through `X`: returns `χ` (or `X…χ`).
    fn as_g_cosafety(&mut self, f: FormulaId) -> Option<FormulaId> {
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
    pub fn direct_start(&mut self, phi: FormulaId) -> Option<Breakpoint> {
        let before = self.arena.len();
        let start = self.direct_start_uncharged(phi);
        self.charge_formulas(before);
        start
    }

    fn direct_start_uncharged(&mut self, phi: FormulaId) -> Option<Breakpoint> {
        let conjuncts: Vec<FormulaId> = match self.arena.node(phi) {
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
}
