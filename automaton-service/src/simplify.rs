//! Language-preserving LTL rewrites applied before translation, so that the construction sees
//! fewer and smaller subformulae (fewer G-sets to guess, fewer states to tell apart).
//!
//! The rules are those of the translators' literature, each sound on every word:
//! - pure eventualities and universalities (Etessami & Holzmann 2000, §4): `F e ≡ e`,
//!   `G u ≡ u`, `φ U e ≡ e`, `φ R u ≡ u`, and `X f ≡ f` for `f` both;
//! - syntactic implication (Somenzi & Bloem 2000, §4.1, Table 1): a conjunct implied by another
//!   goes, a disjunct implying another goes, contradictory conjuncts give `ff`, and the
//!   binary temporal operators collapse when one side implies the other, or when their sides
//!   cover every letter or never meet (`a U b ≡ F b` for `a ∨ b` valid, `a R b ≡ G b` for
//!   `a ∧ b` unsatisfiable, `a W b ≡ tt`, `a M b ≡ ff`), and an operand of the same kind
//!   absorbs the outer operator (`a U G c ≡ G c`, `a U (c U d) ≡ c U d` for `a ⇒ c`, and the
//!   like for `W`, `R`, `M`);
//! - `F`/`G` merging (Spot's `tl_simplifier` basics): `G a ∧ G b ≡ G (a ∧ b)`,
//!   `F a ∨ F b ≡ F (a ∨ b)`, `F G a ∧ F G b ≡ F G (a ∧ b)`, `G F a ∨ G F b ≡ G F (a ∨ b)`;
//! - universal and eventual operands (the same basics): `a M u ≡ u ∧ F a` and
//!   `a W e ≡ e ∨ G a`, which leave the `G`/`F` shapes the portfolio reads; on the left,
//!   `u U b ≡ b ∨ (u ∧ F b)`, `u W b ≡ u ∨ b`, `e R b ≡ b ∧ (e ∨ G b)`, `e M b ≡ e ∧ b`
//!   (the `U` and `R` rules where `b` is not a temporal operator application)
//!   (a universal `u` that holds once holds for ever, an eventuality `e` that holds later
//!   holds now); and in the
//!   implication test, `u ⇒ X b` for a universal `u ⇒ b` (`u ≡ G u`) and `X a ⇒ e` for an
//!   eventuality `e` with `a ⇒ e`;
//! - `X` outermost (the same basics): `F X a ≡ X F a`, `G X a ≡ X G a`,
//!   `X a ∘ X b ≡ X (a ∘ b)` for `∘` in `U W R M`, where `X a` may also be a `∧`/`∨` of
//!   `X`-formulae (the arena keeps `X` inside `∧` and `∨`: `G (X a ∨ X b) ≡ X G (a ∨ b)`).
//!
//! Every rule has an exact-semantics test (`tests/simplify.rs`) on random lasso words.

use rustc_hash::FxHashMap;

use crate::formula::{Arena, FF, FormulaId, Node, TT};

/// How many bottom-up rounds at most: each round can enable rules above it.
const ROUNDS: usize = 4;

/// Pairs `implies` may examine per formula before it answers "not shown" (keeps the pass linear
/// in practice on formulae with many shared subterms).
const IMPLIES_BUDGET: usize = 20_000;

/// `f` rewritten by the rules above: the same language.
pub fn simplify(arena: &mut Arena, f: FormulaId) -> FormulaId {
    simplify_counted(arena, f).0
}

/// [`simplify`], with the work it took (nodes rewritten and implications examined), for
/// callers that meter their work.
pub fn simplify_counted(arena: &mut Arena, f: FormulaId) -> (FormulaId, usize) {
    let mut s = Simplifier {
        arena,
        memo: FxHashMap::default(),
        implies: FxHashMap::default(),
        budget: IMPLIES_BUDGET,
    };
    let mut rewritten = 0;
    let mut f = f;
    for _ in 0..ROUNDS {
        s.memo.clear();
        let g = s.rewrite(f);
        rewritten += s.memo.len();
        if g == f {
            break;
        }
        f = g;
    }
    (f, rewritten + IMPLIES_BUDGET - s.budget)
}

/// Whether `f` is `X a`, or a `∧`/`∨` of such: the arena's form of `X` over a junction.
fn is_next(arena: &Arena, f: FormulaId) -> bool {
    match arena.node(f) {
        Node::X(_) => true,
        Node::And(xs) | Node::Or(xs) => xs.iter().all(|&x| is_next(arena, x)),
        _ => false,
    }
}

/// `F f ≡ f` syntactically (Etessami & Holzmann's pure eventualities).
pub fn is_eventual(arena: &Arena, f: FormulaId) -> bool {
    match arena.node(f) {
        Node::Tt | Node::Ff | Node::Fin(_) => true,
        Node::Lit { .. } => false,
        Node::Glob(g) | Node::X(g) => is_eventual(arena, *g),
        Node::And(xs) | Node::Or(xs) => xs.iter().all(|&x| is_eventual(arena, x)),
        // φ U e ≡ e
        Node::U(_, b) => is_eventual(arena, *b),
        // φ M ψ ≡ ψ U (φ ∧ ψ), ≡ φ ∧ ψ when both are eventual
        Node::M(a, b) => is_eventual(arena, *a) && is_eventual(arena, *b),
        Node::R(..) | Node::W(..) => false,
    }
}

/// `G f ≡ f` syntactically (pure universalities).
pub fn is_universal(arena: &Arena, f: FormulaId) -> bool {
    match arena.node(f) {
        Node::Tt | Node::Ff | Node::Glob(_) => true,
        Node::Lit { .. } => false,
        Node::Fin(g) | Node::X(g) => is_universal(arena, *g),
        Node::And(xs) | Node::Or(xs) => xs.iter().all(|&x| is_universal(arena, x)),
        // φ R u ≡ u
        Node::R(_, b) => is_universal(arena, *b),
        // φ W ψ ≡ ψ R (φ ∨ ψ), ≡ φ ∨ ψ when both are universal
        Node::W(a, b) => is_universal(arena, *a) && is_universal(arena, *b),
        Node::U(..) | Node::M(..) => false,
    }
}

/// The NNF of `¬f` (the dual of every operator).
pub fn negation(arena: &mut Arena, f: FormulaId) -> FormulaId {
    match arena.node(f).clone() {
        Node::Tt => FF,
        Node::Ff => TT,
        Node::Lit { atom, positive } => arena.lit(atom, !positive),
        Node::And(xs) => {
            let ys: Vec<FormulaId> = xs.iter().map(|&x| negation(arena, x)).collect();
            arena.or(ys)
        }
        Node::Or(xs) => {
            let ys: Vec<FormulaId> = xs.iter().map(|&x| negation(arena, x)).collect();
            arena.and(ys)
        }
        Node::X(a) => {
            let x = negation(arena, a);
            arena.next(x)
        }
        Node::Fin(a) => {
            let x = negation(arena, a);
            arena.globally(x)
        }
        Node::Glob(a) => {
            let x = negation(arena, a);
            arena.finally(x)
        }
        Node::U(a, b) => {
            let (x, y) = (negation(arena, a), negation(arena, b));
            arena.release(x, y)
        }
        Node::R(a, b) => {
            let (x, y) = (negation(arena, a), negation(arena, b));
            arena.until(x, y)
        }
        // ¬(a W b) = ¬a M ¬b, ¬(a M b) = ¬a W ¬b
        Node::W(a, b) => {
            let (x, y) = (negation(arena, a), negation(arena, b));
            arena.strong_release(x, y)
        }
        Node::M(a, b) => {
            let (x, y) = (negation(arena, a), negation(arena, b));
            arena.weak_until(x, y)
        }
    }
}

struct Simplifier<'a> {
    arena: &'a mut Arena,
    memo: FxHashMap<FormulaId, FormulaId>,
    implies: FxHashMap<(FormulaId, FormulaId), bool>,
    budget: usize,
}

/// The binary temporal operators, as [`Simplifier::absorbs`] names them.
#[derive(Clone, Copy)]
enum Temporal {
    U,
    W,
    R,
    M,
}

impl Simplifier<'_> {
    fn eventual(&self, f: FormulaId) -> bool {
        is_eventual(self.arena, f)
    }

    fn universal(&self, f: FormulaId) -> bool {
        is_universal(self.arena, f)
    }

    /// `a` with `f ≡ X a` for an `f` of [`is_next`]: `X` taken back out of the junctions.
    fn unnext(&mut self, f: FormulaId) -> FormulaId {
        match self.arena.node(f).clone() {
            Node::And(xs) => {
                let inner: Vec<FormulaId> = xs.iter().map(|&x| self.unnext(x)).collect();
                self.arena.and(inner)
            }
            Node::Or(xs) => {
                let inner: Vec<FormulaId> = xs.iter().map(|&x| self.unnext(x)).collect();
                self.arena.or(inner)
            }
            Node::X(a) => a,
            _ => f,
        }
    }

    /// One bottom-up round: children first, then the rules at the node.
    fn rewrite(&mut self, f: FormulaId) -> FormulaId {
        if let Some(&g) = self.memo.get(&f) {
            return g;
        }
        let node = self.arena.node(f).clone();
        let kids: Vec<FormulaId> = self
            .arena
            .children(f)
            .into_iter()
            .map(|k| self.rewrite(k))
            .collect();
        let g = self.at_node(&node, &kids);
        self.memo.insert(f, g);
        g
    }

    fn at_node(&mut self, node: &Node, kids: &[FormulaId]) -> FormulaId {
        match node {
            Node::Tt | Node::Ff | Node::Lit { .. } => self.arena.rebuild(node, kids),
            Node::X(_) => {
                let a = kids[0];
                // X f ≡ f for f both eventual and universal (suffix- and prefix-closed).
                if self.eventual(a) && self.universal(a) {
                    a
                } else {
                    self.arena.next(a)
                }
            }
            // F e ≡ e
            Node::Fin(_) if self.eventual(kids[0]) => kids[0],
            // G u ≡ u
            Node::Glob(_) if self.universal(kids[0]) => kids[0],
            // F X a ≡ X F a, G X a ≡ X G a: `X` outermost, so equal obligations share a name
            // (`X a` also standing for `X` distributed over `∧`/`∨`: `G (X a ∨ X b) ≡ X G (a ∨ b)`).
            Node::Fin(_) | Node::Glob(_) if is_next(self.arena, kids[0]) => {
                let a = self.unnext(kids[0]);
                let inner = self.at_node(node, &[a]);
                self.arena.next(inner)
            }
            // X a U X b ≡ X (a U b), and the same for W, R, M.
            Node::U(..) | Node::W(..) | Node::R(..) | Node::M(..)
                if is_next(self.arena, kids[0]) && is_next(self.arena, kids[1]) =>
            {
                let (a, b) = (self.unnext(kids[0]), self.unnext(kids[1]));
                let inner = self.at_node(node, &[a, b]);
                self.arena.next(inner)
            }
            Node::Fin(_) | Node::Glob(_) => self.arena.rebuild(node, kids),
            Node::And(_) => self.junction(kids, true),
            Node::Or(_) => self.junction(kids, false),
            Node::U(..) => {
                let (a, b) = (kids[0], kids[1]);
                // φ U e ≡ e; a ⇒ b gives a U b ≡ b; a ⇒ c gives a U G c ≡ G c,
                // a U (c U d) ≡ c U d and a U (c W d) ≡ c W d.
                if self.eventual(b) || self.implies(a, b) || self.absorbs(Temporal::U, a, b) {
                    b
                } else if self.valid_or(b, a) {
                    // a ∨ b valid: a U b ≡ F b
                    self.at_node(&Node::Fin(b), &[b])
                } else if self.universal(a) && !self.arena.is_temporal(b) {
                    // u U b ≡ b ∨ (u ∧ F b): u holding once holds for ever (only where b is
                    // not itself temporal: a temporal b, written twice, costs more states than
                    // the rewrite saves on the random bench)
                    let f = self.at_node(&Node::Fin(b), &[b]);
                    let waits = self.junction(&[a, f], true);
                    self.junction(&[b, waits], false)
                } else {
                    self.arena.until(a, b)
                }
            }
            Node::W(..) => {
                let (a, b) = (kids[0], kids[1]);
                // a ⇒ c gives a W G c ≡ G c and a W (c W d) ≡ c W d.
                if self.implies(a, b) || self.absorbs(Temporal::W, a, b) {
                    b
                } else if self.valid_or(b, a) {
                    // a ∨ b valid: a W b ≡ tt
                    TT
                } else if self.universal(a) {
                    // u W b ≡ b ∨ (u ∧ F b) ∨ G u ≡ u ∨ b
                    self.junction(&[a, b], false)
                } else if self.eventual(b) {
                    // a W e ≡ (a U e) ∨ G a ≡ e ∨ G a
                    let g = self.at_node(&Node::Glob(a), &[a]);
                    self.junction(&[b, g], false)
                } else {
                    self.arena.weak_until(a, b)
                }
            }
            Node::R(..) => {
                let (a, b) = (kids[0], kids[1]);
                // φ R u ≡ u; b ⇒ a gives a R b ≡ b; c ⇒ a gives a R F c ≡ F c,
                // a R (c R d) ≡ c R d and a R (c M d) ≡ c M d.
                if self.universal(b) || self.implies(b, a) || self.absorbs(Temporal::R, a, b) {
                    b
                } else if self.disjoint(a, b) {
                    // a ∧ b unsatisfiable: nothing releases b, a R b ≡ G b
                    self.at_node(&Node::Glob(b), &[b])
                } else if self.eventual(a) && !self.arena.is_temporal(b) {
                    // e R b ≡ b ∧ (e ∨ G b), the dual of u U b (b not temporal, as above)
                    let g = self.at_node(&Node::Glob(b), &[b]);
                    let waits = self.junction(&[a, g], false);
                    self.junction(&[b, waits], true)
                } else {
                    self.arena.release(a, b)
                }
            }
            Node::M(..) => {
                let (a, b) = (kids[0], kids[1]);
                // c ⇒ a gives a M F c ≡ F c and a M (c M d) ≡ c M d.
                if self.implies(b, a) || self.absorbs(Temporal::M, a, b) {
                    b
                } else if self.disjoint(a, b) {
                    // a ∧ b unsatisfiable: a M b ≡ ff
                    FF
                } else if self.eventual(a) {
                    // e M b ≡ e ∧ b, the dual of u W b
                    self.junction(&[a, b], true)
                } else if self.universal(b) {
                    // a M u ≡ (a R u) ∧ F a ≡ u ∧ F a
                    let f = self.at_node(&Node::Fin(a), &[a]);
                    self.junction(&[b, f], true)
                } else {
                    self.arena.strong_release(a, b)
                }
            }
        }
    }

    /// Whether `a op b` is `b` because `b` absorbs it: `b = G c`, `c U d` or `c W d` under
    /// `U`, `G c` or `c W d` under `W`, with `a ⇒ c` (`a` holds only where `c` does, so waiting
    /// for `b` under `a` is waiting under `c`); the duals `F c`, `c R d`, `c M d` under `R` and
    /// `F c`, `c M d` under `M`, with `c ⇒ a`.
    fn absorbs(&mut self, op: Temporal, a: FormulaId, b: FormulaId) -> bool {
        let c = match (op, self.arena.node(b)) {
            (Temporal::U, &(Node::Glob(c) | Node::U(c, _) | Node::W(c, _)))
            | (Temporal::W, &(Node::Glob(c) | Node::W(c, _)))
            | (Temporal::R, &(Node::Fin(c) | Node::R(c, _) | Node::M(c, _)))
            | (Temporal::M, &(Node::Fin(c) | Node::M(c, _))) => c,
            _ => return false,
        };
        match op {
            Temporal::U | Temporal::W => self.implies(a, c),
            Temporal::R | Temporal::M => self.implies(c, a),
        }
    }

    /// Whether `x ∨ y` is valid, shown as `¬x ⇒ y`.
    fn valid_or(&mut self, x: FormulaId, y: FormulaId) -> bool {
        let not_x = negation(self.arena, x);
        self.implies(not_x, y)
    }

    /// Whether `x ∧ y` is unsatisfiable, shown as `y ⇒ ¬x`.
    fn disjoint(&mut self, x: FormulaId, y: FormulaId) -> bool {
        let not_x = negation(self.arena, x);
        self.implies(y, not_x)
    }

    /// `∧` (`conjunction`) or `∨` of `xs`: for `∧`, `G`s and `F G`s merged, implied conjuncts
    /// dropped, `ff` on a contradiction; for `∨` the duals (`F`s and `G F`s, disjuncts implying
    /// others, `tt` on a tautology).
    fn junction(&mut self, xs: &[FormulaId], conjunction: bool) -> FormulaId {
        let flat = if conjunction {
            self.arena.and(xs.iter().copied())
        } else {
            self.arena.or(xs.iter().copied())
        };
        let xs: Vec<FormulaId> = match (self.arena.node(flat), conjunction) {
            (Node::And(ys), true) | (Node::Or(ys), false) => ys.to_vec(),
            _ => return flat,
        };
        // ∧ merges `G a` (outer) and `F G a` (nested); ∨ merges `F a` and `G F a`.
        let (mut outer, mut nested, mut rest) = (Vec::new(), Vec::new(), Vec::new());
        for x in xs {
            match (self.arena.node(x), conjunction) {
                (&Node::Glob(a), true) | (&Node::Fin(a), false) => outer.push(a),
                (&Node::Fin(b), true) | (&Node::Glob(b), false) => {
                    match (self.arena.node(b), conjunction) {
                        (&Node::Glob(a), true) | (&Node::Fin(a), false) => nested.push(a),
                        _ => rest.push(x),
                    }
                }
                _ => rest.push(x),
            }
        }
        // G a ∧ G b ≡ G (a ∧ b), F G a ∧ F G b ≡ F G (a ∧ b); F a ∨ F b ≡ F (a ∨ b),
        // G F a ∨ G F b ≡ G F (a ∨ b).
        for (group, is_nested) in [(outer, false), (nested, true)] {
            if group.len() > 1 {
                let a = self.junction(&group, conjunction);
                rest.push(self.wrap(a, conjunction, is_nested));
            } else {
                for a in group {
                    rest.push(self.wrap(a, conjunction, is_nested));
                }
            }
        }
        let rest = self.drop_implied(rest, conjunction);
        // x ∧ y ≡ ff when y ⇒ ¬x; x ∨ y ≡ tt when ¬x ⇒ y.
        for i in 0..rest.len() {
            let not_i = negation(self.arena, rest[i]);
            for (j, &y) in rest.iter().enumerate() {
                let decided = if conjunction {
                    self.implies(y, not_i)
                } else {
                    self.implies(not_i, y)
                };
                if i != j && decided {
                    return if conjunction { FF } else { TT };
                }
            }
        }
        if conjunction {
            self.arena.and(rest)
        } else {
            self.arena.or(rest)
        }
    }

    /// The merged member of [`Self::junction`]: `G a` or `F G a` in a conjunction, `F a` or
    /// `G F a` in a disjunction.
    fn wrap(&mut self, a: FormulaId, conjunction: bool, nested: bool) -> FormulaId {
        match (conjunction, nested) {
            (true, false) => self.arena.globally(a),
            (false, false) => self.arena.finally(a),
            (true, true) => {
                let g = self.arena.globally(a);
                self.arena.finally(g)
            }
            (false, true) => {
                let f = self.arena.finally(a);
                self.arena.globally(f)
            }
        }
    }

    /// In a conjunction, drops each member another member implies; in a disjunction, each
    /// member that implies another. Of two equivalent members the first stays.
    fn drop_implied(&mut self, xs: Vec<FormulaId>, conjunction: bool) -> Vec<FormulaId> {
        let mut keep = vec![true; xs.len()];
        for i in 0..xs.len() {
            for j in 0..xs.len() {
                if i == j || !keep[j] || !keep[i] {
                    continue;
                }
                let redundant = if conjunction {
                    self.implies(xs[j], xs[i])
                } else {
                    self.implies(xs[i], xs[j])
                };
                if redundant {
                    keep[i] = false;
                }
            }
        }
        xs.into_iter()
            .zip(keep)
            .filter_map(|(x, k)| k.then_some(x))
            .collect()
    }

    /// Whether `f ⇒ g` follows syntactically (Somenzi & Bloem 2000, Table 1, with the monotone
    /// cases of each operator). Sound, not complete: `false` means "not shown".
    fn implies(&mut self, f: FormulaId, g: FormulaId) -> bool {
        if f == g || g == TT || f == FF {
            return true;
        }
        if g == FF || f == TT {
            return false;
        }
        if let Some(&known) = self.implies.get(&(f, g)) {
            return known;
        }
        if self.budget == 0 {
            return false;
        }
        self.budget -= 1;
        let answer = self.implies_uncached(f, g);
        self.implies.insert((f, g), answer);
        answer
    }

    fn implies_uncached(&mut self, f: FormulaId, g: FormulaId) -> bool {
        let (nf, ng) = (self.arena.node(f).clone(), self.arena.node(g).clone());
        // The right side first: conjunctions need every member, disjunctions one.
        match &ng {
            Node::And(gs) => return gs.iter().all(|&x| self.implies(f, x)),
            Node::Or(gs) if gs.iter().any(|&x| self.implies(f, x)) => return true,
            _ => {}
        }
        match &nf {
            Node::Or(fs) => return fs.iter().all(|&x| self.implies(x, g)),
            Node::And(fs) if fs.iter().any(|&x| self.implies(x, g)) => return true,
            _ => {}
        }
        match (&nf, &ng) {
            // Same operator: every operator is monotone in each argument.
            (Node::X(a), Node::X(b))
            | (Node::Fin(a), Node::Fin(b))
            | (Node::Glob(a), Node::Glob(b))
                if self.implies(*a, *b) =>
            {
                return true;
            }
            (Node::U(a1, b1), Node::U(a2, b2))
            | (Node::W(a1, b1), Node::W(a2, b2))
            | (Node::R(a1, b1), Node::R(a2, b2))
            | (Node::M(a1, b1), Node::M(a2, b2))
                if self.implies(*a1, *a2) && self.implies(*b1, *b2) =>
            {
                return true;
            }
            // a U b ⇒ a W b; b M a ⇒ ... (strong forms imply weak ones)
            (Node::U(a1, b1), Node::W(a2, b2)) | (Node::M(a1, b1), Node::R(a2, b2))
                if self.implies(*a1, *a2) && self.implies(*b1, *b2) =>
            {
                return true;
            }
            _ => {}
        }
        // Weakening the right side: f ⇒ ψ gives f ⇒ F ψ, f ⇒ φ U ψ, f ⇒ φ W ψ.
        match ng {
            Node::Fin(b) | Node::U(_, b) | Node::W(_, b) if self.implies(f, b) => return true,
            // f ⇒ a and f ⇒ b give f ⇒ a ∧ b at the first position, which satisfies a R b
            // and a M b.
            Node::R(a, b) | Node::M(a, b) if self.implies(f, a) && self.implies(f, b) => {
                return true;
            }
            // f ≡ G f ⇒ G ψ when f ⇒ ψ
            Node::Glob(b) if self.universal(f) && self.implies(f, b) => return true,
            // f ⇒ φ and f universal: f ⇒ G φ ⇒ φ W ψ
            Node::W(a, _) if self.universal(f) && self.implies(f, a) => return true,
            // f ⇒ ψ and f universal: f ⇒ G ψ ⇒ φ R ψ
            Node::R(_, b) if self.universal(f) && self.implies(f, b) => return true,
            // f ⇒ ψ and f universal: f ≡ G f ⇒ X f ⇒ X ψ
            Node::X(b) if self.universal(f) && self.implies(f, b) => return true,
            _ => {}
        }
        // Strengthening the left side: what f asserts at the first position.
        match nf {
            // G φ ⇒ φ
            Node::Glob(a) if self.implies(a, g) => true,
            // φ U ψ and φ W ψ ⇒ φ ∨ ψ
            Node::U(a, b) | Node::W(a, b) => self.implies(a, g) && self.implies(b, g),
            // φ R ψ and φ M ψ ⇒ ψ
            Node::R(_, b) | Node::M(_, b) if self.implies(b, g) => true,
            // F φ ⇒ F g ≡ g and X φ ⇒ F g ≡ g when φ ⇒ g and g is eventual
            Node::Fin(a) | Node::X(a) => self.eventual(g) && self.implies(a, g),
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proto::parse_ltl;

    fn simplified(text: &str) -> String {
        let mut arena = Arena::new();
        let f = arena.from_ltl(&parse_ltl(text).unwrap(), false);
        let g = simplify(&mut arena, f);
        arena.display(g).to_string()
    }

    #[test]
    fn the_rules_fire_on_their_textbook_cases() {
        for (input, want) in [
            ("F G F a", "G F a"),
            ("b U F a", "F a"),
            ("b R G a", "G a"),
            ("X G F a", "G F a"),
            ("a & F a", "a"),
            ("a | F a", "F a"),
            ("G a & G b", "G (a & b)"),
            ("F a | F b", "F (a | b)"),
            ("a & G !a", "false"),
            ("a | F !a", "true"),
            ("(a & b) U a", "a"),
            ("G a & a", "G a"),
            ("F X a", "X F a"),
            ("G X X a", "X X G a"),
            ("X a U X b", "X (a U b)"),
            ("G (X a | X b & X c)", "X G (a | (b & c))"),
            ("(X a & X b) U X c", "X ((a & b) U c)"),
        ] {
            assert_eq!(simplified(input), want, "{input}");
        }
    }
}
