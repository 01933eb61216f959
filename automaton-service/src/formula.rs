//! Hash-consed LTL formulae in negation normal form (NNF), the input language of the translation.
//!
//! NNF: `tt ff a ¬a ∧ ∨ X F G U W R M`, negation on atoms only (SEJK16 §2, EKS20 §2). Every
//! formula is interned once, so a formula is a [`FormulaId`] and equal formulae are equal
//! indices. Constructors apply the usual local simplifications (`F F φ = F φ`, `φ U ff = ff`, …),
//! and `X` distributes over `∧` and `∨`, so each state has one spelling.

use std::fmt;

use proto::{Ltl, Proposition};
use rustc_hash::FxHashMap;

/// An interned NNF formula: its slot in the [`Arena`]. A type of its own, so that formulae,
/// BDD nodes ([`crate::bdd::Node`]) and variable numbers cannot be mixed up.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct FormulaId(u32);

impl FormulaId {
    /// The formula's slot in its arena's tables.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    Tt,
    Ff,
    /// Atom `atom` (an index into [`Arena::atoms`]), negated when `!positive`.
    Lit {
        atom: u32,
        positive: bool,
    },
    And(Box<[FormulaId]>),
    Or(Box<[FormulaId]>),
    X(FormulaId),
    Fin(FormulaId),
    Glob(FormulaId),
    U(FormulaId, FormulaId),
    W(FormulaId, FormulaId),
    R(FormulaId, FormulaId),
    M(FormulaId, FormulaId),
}

/// Static facts about a formula, computed once at interning.
#[derive(Clone, Copy, Debug)]
pub struct Info {
    /// No `F U M`: a syntactic safety formula (the ν-fragment).
    pub safety: bool,
    /// No `G W R`: a syntactic co-safety formula (the μ-fragment).
    pub cosafety: bool,
    /// No `F G U W R M`: only `X` and Boolean operators (both safety and co-safety).
    pub finite: bool,
    /// Safety and co-safety formulae under `∧ ∨ X`: a syntactic obligation formula (Manna and
    /// Pnueli's obligation class), whose language a deterministic weak automaton accepts.
    pub obligation: bool,
    pub height: u32,
}

/// The formula store of one translation.
#[derive(Clone)]
pub struct Arena {
    nodes: Vec<Node>,
    info: Vec<Info>,
    index: FxHashMap<Node, FormulaId>,
    /// The atomic propositions, in order of first occurrence.
    pub atoms: Vec<Proposition>,
    atom_index: FxHashMap<Proposition, u32>,
}

pub const TT: FormulaId = FormulaId(0);
pub const FF: FormulaId = FormulaId(1);

impl Default for Arena {
    fn default() -> Self {
        Self::new()
    }
}

impl Arena {
    pub fn new() -> Self {
        let mut a = Arena {
            nodes: Vec::new(),
            info: Vec::new(),
            index: FxHashMap::default(),
            atoms: Vec::new(),
            atom_index: FxHashMap::default(),
        };
        a.intern(Node::Tt);
        a.intern(Node::Ff);
        a
    }

    pub fn node(&self, f: FormulaId) -> &Node {
        &self.nodes[f.index()]
    }

    pub fn info(&self, f: FormulaId) -> Info {
        self.info[f.index()]
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.len() <= 2
    }

    /// Whether `f` is a temporal operator application, i.e. a variable of the propositional
    /// view.
    pub fn is_temporal(&self, f: FormulaId) -> bool {
        !matches!(
            self.node(f),
            Node::Tt | Node::Ff | Node::Lit { .. } | Node::And(_) | Node::Or(_)
        )
    }

    /// The atom index of `p`, registering it if new.
    pub fn atom_id(&mut self, p: &Proposition) -> u32 {
        if let Some(&i) = self.atom_index.get(p) {
            return i;
        }
        let i = self.atoms.len() as u32;
        self.atoms.push(p.clone());
        self.atom_index.insert(p.clone(), i);
        i
    }

    fn intern(&mut self, n: Node) -> FormulaId {
        if let Some(&f) = self.index.get(&n) {
            return f;
        }
        let info = self.compute_info(&n);
        let f = FormulaId(self.nodes.len() as u32);
        self.nodes.push(n.clone());
        self.info.push(info);
        self.index.insert(n, f);
        f
    }

    fn compute_info(&self, n: &Node) -> Info {
        let kids: Vec<FormulaId> = children_of(n);
        let mut safety = kids.iter().all(|&k| self.info[k.index()].safety);
        let mut cosafety = kids.iter().all(|&k| self.info[k.index()].cosafety);
        let mut finite = kids.iter().all(|&k| self.info[k.index()].finite);
        let height = 1 + kids
            .iter()
            .map(|&k| self.info[k.index()].height)
            .max()
            .unwrap_or(0);
        match n {
            Node::Fin(_) | Node::U(..) | Node::M(..) => {
                safety = false;
                finite = false;
            }
            Node::Glob(_) | Node::W(..) | Node::R(..) => {
                cosafety = false;
                finite = false;
            }
            _ => {}
        }
        let obligation = safety
            || cosafety
            || (matches!(n, Node::And(_) | Node::Or(_) | Node::X(_))
                && kids.iter().all(|&k| self.info[k.index()].obligation));
        Info {
            safety,
            cosafety,
            finite,
            obligation,
            height,
        }
    }

    pub fn lit(&mut self, atom: u32, positive: bool) -> FormulaId {
        self.intern(Node::Lit { atom, positive })
    }

    /// Conjunction with flattening, deduplication, sorting, and `ff` on complementary literals.
    pub fn and(&mut self, xs: impl IntoIterator<Item = FormulaId>) -> FormulaId {
        self.junction(xs, true)
    }

    /// Disjunction with flattening, deduplication, sorting, and `tt` on complementary literals.
    pub fn or(&mut self, xs: impl IntoIterator<Item = FormulaId>) -> FormulaId {
        self.junction(xs, false)
    }

    fn junction(&mut self, xs: impl IntoIterator<Item = FormulaId>, is_and: bool) -> FormulaId {
        let (unit, zero) = if is_and { (TT, FF) } else { (FF, TT) };
        let mut out: Vec<FormulaId> = Vec::new();
        for x in xs {
            if x == unit {
                continue;
            }
            if x == zero {
                return zero;
            }
            match (self.node(x), is_and) {
                (Node::And(ys), true) | (Node::Or(ys), false) => out.extend(ys.iter().copied()),
                _ => out.push(x),
            }
        }
        out.sort_unstable();
        out.dedup();
        for &x in &out {
            if let Node::Lit { atom, positive } = *self.node(x) {
                let neg = Node::Lit {
                    atom,
                    positive: !positive,
                };
                if let Some(&y) = self.index.get(&neg)
                    && out.binary_search(&y).is_ok()
                {
                    return zero;
                }
            }
        }
        match out.len() {
            0 => unit,
            1 => out[0],
            _ => {
                let b = out.into_boxed_slice();
                self.intern(if is_and { Node::And(b) } else { Node::Or(b) })
            }
        }
    }

    /// `X φ`, distributed over `∧`/`∨`.
    pub fn next(&mut self, a: FormulaId) -> FormulaId {
        match self.node(a).clone() {
            Node::Tt | Node::Ff => a,
            Node::And(xs) => {
                let ys: Vec<FormulaId> = xs.iter().map(|&x| self.next(x)).collect();
                self.and(ys)
            }
            Node::Or(xs) => {
                let ys: Vec<FormulaId> = xs.iter().map(|&x| self.next(x)).collect();
                self.or(ys)
            }
            _ => self.intern(Node::X(a)),
        }
    }

    /// Strips leading `X`s: `X X φ ↦ φ`.
    fn strip_next(&self, mut a: FormulaId) -> FormulaId {
        while let Node::X(b) = self.node(a) {
            a = *b;
        }
        a
    }

    /// `F φ`
    pub fn finally(&mut self, a: FormulaId) -> FormulaId {
        match self.node(a) {
            Node::Tt | Node::Ff | Node::Fin(_) => a,
            // F G F φ = G F φ
            Node::Glob(b) if matches!(self.node(*b), Node::Fin(_)) => a,
            // F G X φ = F G φ, and F G (φ ∨ G ψ) = F G φ ∨ F G ψ (also with X before G ψ).
            Node::Glob(b) => {
                let b = self.strip_next(*b);
                let disjuncts: Vec<FormulaId> = match self.node(b) {
                    Node::Or(xs) => xs.to_vec(),
                    _ => vec![b],
                };
                let (gs, rest): (Vec<FormulaId>, Vec<FormulaId>) = disjuncts
                    .into_iter()
                    .partition(|&x| matches!(self.node(self.strip_next(x)), Node::Glob(_)));
                if gs.is_empty() {
                    let g = self.globally(b);
                    return self.intern(Node::Fin(g));
                }
                let rest = self.or(rest);
                let g = self.globally(rest);
                let mut parts = vec![self.finally(g)];
                for x in gs {
                    let Node::Glob(inner) = *self.node(self.strip_next(x)) else {
                        continue;
                    };
                    let g = self.globally(inner);
                    parts.push(self.finally(g));
                }
                self.or(parts)
            }
            // F (φ U ψ) = F ψ
            Node::U(_, b) => {
                let b = *b;
                self.finally(b)
            }
            // F (φ M ψ) = F (φ ∧ ψ)
            Node::M(x, y) => {
                let (x, y) = (*x, *y);
                let c = self.and([x, y]);
                self.finally(c)
            }
            _ => self.intern(Node::Fin(a)),
        }
    }

    /// `G φ`
    pub fn globally(&mut self, a: FormulaId) -> FormulaId {
        match self.node(a) {
            Node::Tt | Node::Ff | Node::Glob(_) => a,
            // G F G φ = F G φ
            Node::Fin(b) if matches!(self.node(*b), Node::Glob(_)) => a,
            // G F X φ = G F φ, and G F (φ ∧ F ψ) = G F φ ∧ G F ψ (also with X before F ψ).
            Node::Fin(b) => {
                let b = self.strip_next(*b);
                let conjuncts: Vec<FormulaId> = match self.node(b) {
                    Node::And(xs) => xs.to_vec(),
                    _ => vec![b],
                };
                let (fs, rest): (Vec<FormulaId>, Vec<FormulaId>) = conjuncts
                    .into_iter()
                    .partition(|&x| matches!(self.node(self.strip_next(x)), Node::Fin(_)));
                if fs.is_empty() {
                    let f = self.finally(b);
                    return self.intern(Node::Glob(f));
                }
                let rest = self.and(rest);
                let f = self.finally(rest);
                let mut parts = vec![self.globally(f)];
                for x in fs {
                    let Node::Fin(inner) = *self.node(self.strip_next(x)) else {
                        continue;
                    };
                    let f = self.finally(inner);
                    parts.push(self.globally(f));
                }
                self.and(parts)
            }
            // G (φ R ψ) = G ψ
            Node::R(_, b) => {
                let b = *b;
                self.globally(b)
            }
            // G (φ W ψ) = G (φ ∨ ψ)
            Node::W(x, y) => {
                let (x, y) = (*x, *y);
                let c = self.or([x, y]);
                self.globally(c)
            }
            _ => self.intern(Node::Glob(a)),
        }
    }

    /// `φ U ψ`
    pub fn until(&mut self, a: FormulaId, b: FormulaId) -> FormulaId {
        if b == TT || b == FF || a == FF || a == b {
            return b;
        }
        if a == TT {
            return self.finally(b);
        }
        self.intern(Node::U(a, b))
    }

    /// `φ W ψ`
    pub fn weak_until(&mut self, a: FormulaId, b: FormulaId) -> FormulaId {
        if b == TT || a == TT {
            return TT;
        }
        if a == FF || a == b {
            return b;
        }
        if b == FF {
            return self.globally(a);
        }
        self.intern(Node::W(a, b))
    }

    /// `φ R ψ`
    pub fn release(&mut self, a: FormulaId, b: FormulaId) -> FormulaId {
        if b == TT || b == FF || a == TT || a == b {
            return b;
        }
        if a == FF {
            return self.globally(b);
        }
        self.intern(Node::R(a, b))
    }

    /// `φ M ψ`
    pub fn strong_release(&mut self, a: FormulaId, b: FormulaId) -> FormulaId {
        if b == FF || a == FF {
            return FF;
        }
        if a == TT || a == b {
            return b;
        }
        if b == TT {
            return self.finally(a);
        }
        self.intern(Node::M(a, b))
    }

    /// Rebuilds a node from (possibly new) children through the simplifying constructors.
    pub fn rebuild(&mut self, n: &Node, kids: &[FormulaId]) -> FormulaId {
        match n {
            Node::Tt => TT,
            Node::Ff => FF,
            Node::Lit { atom, positive } => self.lit(*atom, *positive),
            Node::And(_) => self.and(kids.iter().copied()),
            Node::Or(_) => self.or(kids.iter().copied()),
            Node::X(_) => self.next(kids[0]),
            Node::Fin(_) => self.finally(kids[0]),
            Node::Glob(_) => self.globally(kids[0]),
            Node::U(..) => self.until(kids[0], kids[1]),
            Node::W(..) => self.weak_until(kids[0], kids[1]),
            Node::R(..) => self.release(kids[0], kids[1]),
            Node::M(..) => self.strong_release(kids[0], kids[1]),
        }
    }

    /// The direct subformulae.
    pub fn children(&self, f: FormulaId) -> Vec<FormulaId> {
        children_of(self.node(f))
    }

    /// Converts a parsed formula to NNF (negated when `negate`), registering its atoms.
    pub fn from_ltl(&mut self, f: &Ltl, negate: bool) -> FormulaId {
        match f {
            Ltl::True => {
                if negate {
                    FF
                } else {
                    TT
                }
            }
            Ltl::False => {
                if negate {
                    TT
                } else {
                    FF
                }
            }
            Ltl::Atom(p) => {
                let a = self.atom_id(p);
                self.lit(a, !negate)
            }
            Ltl::Not(a) => self.from_ltl(a, !negate),
            Ltl::And(xs) | Ltl::Or(xs) => {
                let ys: Vec<FormulaId> = xs.iter().map(|x| self.from_ltl(x, negate)).collect();
                if matches!(f, Ltl::And(_)) != negate {
                    self.and(ys)
                } else {
                    self.or(ys)
                }
            }
            Ltl::Implies(a, b) => {
                // a → b = ¬a ∨ b; ¬(a → b) = a ∧ ¬b
                let x = self.from_ltl(a, !negate);
                let y = self.from_ltl(b, negate);
                if negate {
                    self.and([x, y])
                } else {
                    self.or([x, y])
                }
            }
            Ltl::Equiv(a, b) | Ltl::Xor(a, b) => {
                // a ↔ b = (a ∧ b) ∨ (¬a ∧ ¬b); a xor b = (a ∧ ¬b) ∨ (¬a ∧ b)
                let equiv = matches!(f, Ltl::Equiv(..)) != negate;
                let pa = self.from_ltl(a, false);
                let na = self.from_ltl(a, true);
                let pb = self.from_ltl(b, false);
                let nb = self.from_ltl(b, true);
                let (l, r) = if equiv {
                    (self.and([pa, pb]), self.and([na, nb]))
                } else {
                    (self.and([pa, nb]), self.and([na, pb]))
                };
                self.or([l, r])
            }
            Ltl::Next(a) => {
                let x = self.from_ltl(a, negate);
                self.next(x)
            }
            Ltl::Finally(a) => {
                let x = self.from_ltl(a, negate);
                if negate {
                    self.globally(x)
                } else {
                    self.finally(x)
                }
            }
            Ltl::Globally(a) => {
                let x = self.from_ltl(a, negate);
                if negate {
                    self.finally(x)
                } else {
                    self.globally(x)
                }
            }
            Ltl::Until(a, b) => {
                let x = self.from_ltl(a, negate);
                let y = self.from_ltl(b, negate);
                // ¬(a U b) = ¬a R ¬b
                if negate {
                    self.release(x, y)
                } else {
                    self.until(x, y)
                }
            }
            Ltl::Release(a, b) => {
                let x = self.from_ltl(a, negate);
                let y = self.from_ltl(b, negate);
                if negate {
                    self.until(x, y)
                } else {
                    self.release(x, y)
                }
            }
            Ltl::WeakUntil(a, b) => {
                let x = self.from_ltl(a, negate);
                let y = self.from_ltl(b, negate);
                // ¬(a W b) = ¬a M ¬b
                if negate {
                    self.strong_release(x, y)
                } else {
                    self.weak_until(x, y)
                }
            }
            Ltl::StrongRelease(a, b) => {
                let x = self.from_ltl(a, negate);
                let y = self.from_ltl(b, negate);
                if negate {
                    self.weak_until(x, y)
                } else {
                    self.strong_release(x, y)
                }
            }
        }
    }

    /// A printable view of `f`.
    pub fn display(&self, f: FormulaId) -> Display<'_> {
        Display { arena: self, f }
    }
}

fn children_of(n: &Node) -> Vec<FormulaId> {
    match n {
        Node::Tt | Node::Ff | Node::Lit { .. } => vec![],
        Node::And(xs) | Node::Or(xs) => xs.to_vec(),
        Node::X(a) | Node::Fin(a) | Node::Glob(a) => vec![*a],
        Node::U(a, b) | Node::W(a, b) | Node::R(a, b) | Node::M(a, b) => vec![*a, *b],
    }
}

/// Prints a formula in Spot syntax, fully parenthesised below the top.
pub struct Display<'a> {
    arena: &'a Arena,
    f: FormulaId,
}

impl fmt::Display for Display<'_> {
    fn fmt(&self, out: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.arena;
        let sub = |g: FormulaId| Display { arena: a, f: g };
        let atomic = |g: FormulaId| {
            matches!(
                a.node(g),
                Node::Tt | Node::Ff | Node::Lit { .. } | Node::X(_) | Node::Fin(_) | Node::Glob(_)
            )
        };
        let wrap = |out: &mut fmt::Formatter<'_>, g: FormulaId| {
            if atomic(g) {
                write!(out, "{}", sub(g))
            } else {
                write!(out, "({})", sub(g))
            }
        };
        match a.node(self.f) {
            Node::Tt => out.write_str("true"),
            Node::Ff => out.write_str("false"),
            Node::Lit { atom, positive } => {
                if !positive {
                    out.write_str("!")?;
                }
                write!(out, "{}", a.atoms[*atom as usize])
            }
            Node::And(xs) | Node::Or(xs) => {
                let op = if matches!(a.node(self.f), Node::And(_)) {
                    " & "
                } else {
                    " | "
                };
                for (i, &x) in xs.iter().enumerate() {
                    if i > 0 {
                        out.write_str(op)?;
                    }
                    wrap(out, x)?;
                }
                Ok(())
            }
            Node::X(x) => {
                out.write_str("X ")?;
                wrap(out, *x)
            }
            Node::Fin(x) => {
                out.write_str("F ")?;
                wrap(out, *x)
            }
            Node::Glob(x) => {
                out.write_str("G ")?;
                wrap(out, *x)
            }
            Node::U(x, y) | Node::W(x, y) | Node::R(x, y) | Node::M(x, y) => {
                let op = match a.node(self.f) {
                    Node::U(..) => "U",
                    Node::W(..) => "W",
                    Node::R(..) => "R",
                    _ => "M",
                };
                wrap(out, *x)?;
                write!(out, " {op} ")?;
                wrap(out, *y)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nnf(s: &str) -> (Arena, FormulaId) {
        let mut a = Arena::new();
        let f = proto::parse_ltl(s).unwrap();
        let g = a.from_ltl(&f, false);
        (a, g)
    }

    #[test]
    fn negation_normal_form() {
        let (a, f) = nnf("!(a U b)");
        assert_eq!(a.display(f).to_string(), "!a R !b");
        let (a, f) = nnf("!(a W b)");
        assert_eq!(a.display(f).to_string(), "!a M !b");
        let (a, f) = nnf("!G F a");
        assert_eq!(a.display(f).to_string(), "F G !a");
        let (a, f) = nnf("!(a -> X b)");
        assert_eq!(a.display(f).to_string(), "a & X !b");
    }

    #[test]
    fn simplifications() {
        let (a, f) = nnf("F F a & G G b & (a & !a | c)");
        assert_eq!(a.display(f).to_string(), "F a & G b & c");
        let (a, f) = nnf("X (a & b)");
        assert_eq!(a.display(f).to_string(), "X a & X b");
        let (_, f) = nnf("a U false");
        assert_eq!(f, FF);
        let (a, f) = nnf("true U b");
        assert_eq!(a.display(f).to_string(), "F b");
        let (a, f) = nnf("G (a R b)");
        assert_eq!(a.display(f).to_string(), "G b");
    }

    #[test]
    fn fragments() {
        let (a, f) = nnf("G (a -> X b)");
        assert!(a.info(f).safety && !a.info(f).cosafety);
        let (a, f) = nnf("a U (b & F c)");
        assert!(a.info(f).cosafety && !a.info(f).safety);
        let (a, f) = nnf("X X a & !b");
        assert!(a.info(f).finite);
    }
}
