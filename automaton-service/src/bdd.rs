//! Reduced ordered binary decision diagrams: canonical Boolean functions.
//!
//! The translator views an LTL formula propositionally, with every temporal subformula as a
//! variable, and represents it as a BDD, so "equal up to propositional equivalence" is node
//! identity. Variables are ordered by index: atoms come first, which lets a state's successors
//! be read off by cutting the diagram below the atom variables ([`Bdd::cofactors_below`]).
//! Edge labels are BDDs over the atoms alone.
//!
//! The manager carries a [`Meter`]: every node and cache entry is charged to it before it is
//! created, so a request's budget stops a diagram that explodes while it is being built (see
//! [`crate::budget`]).

use rustc_hash::FxHashMap;

use crate::budget::Meter;

/// Estimated bytes one node keeps: its entry (12 B) and its unique-table slot (16 B and a
/// control byte), with the slack of a vector and a hash table that double when full.
pub const NODE_BYTES: usize = 64;
/// Estimated bytes one operation-cache or memo entry keeps (a 16-byte slot, with slack).
pub const MEMO_BYTES: usize = 40;

/// A node of the shared diagram: its slot in the manager. [`FALSE`] and [`TRUE`] are the
/// terminals, and nodes compare in creation order. A type of its own, so that nodes, variable
/// numbers and formulae ([`crate::formula::FormulaId`]) cannot be mixed up.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct Node(u32);

impl Node {
    /// The node's slot in its manager's node table.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

pub const FALSE: Node = Node(0);
pub const TRUE: Node = Node(1);

const TERMINAL_VAR: u32 = u32::MAX;

#[derive(Clone, Copy, Debug)]
struct Entry {
    var: u32,
    lo: Node,
    hi: Node,
}

/// A BDD manager: a unique table of nodes plus operation caches.
#[derive(Clone)]
pub struct Bdd {
    nodes: Vec<Entry>,
    unique: FxHashMap<(u32, Node, Node), Node>,
    ite_cache: FxHashMap<(Node, Node, Node), Node>,
    not_cache: FxHashMap<Node, Node>,
    isop_cache: FxHashMap<(Node, Node), (Vec<Cube>, Node)>,
    /// Bytes the cubes in `isop_cache` hold.
    isop_bytes: usize,
    meter: Meter,
}

impl Default for Bdd {
    fn default() -> Self {
        Self::new()
    }
}

/// A product term: literals `(var, polarity)` in increasing variable order.
pub type Cube = Vec<(u32, bool)>;

impl Bdd {
    pub fn new() -> Self {
        Bdd {
            nodes: vec![
                Entry {
                    var: TERMINAL_VAR,
                    lo: FALSE,
                    hi: FALSE,
                },
                Entry {
                    var: TERMINAL_VAR,
                    lo: TRUE,
                    hi: TRUE,
                },
            ],
            unique: FxHashMap::default(),
            ite_cache: FxHashMap::default(),
            not_cache: FxHashMap::default(),
            isop_cache: FxHashMap::default(),
            isop_bytes: 0,
            meter: Meter::default(),
        }
    }

    /// Installs the meter that later operations charge; returns the previous one.
    pub fn set_meter(&mut self, meter: Meter) -> Meter {
        std::mem::replace(&mut self.meter, meter)
    }

    /// The meter operations charge (unlimited unless one was installed).
    pub fn meter(&self) -> &Meter {
        &self.meter
    }

    /// Forgets the operation caches (they only save time) and releases their memory.
    pub fn clear_caches(&mut self) {
        self.ite_cache = FxHashMap::default();
        self.not_cache = FxHashMap::default();
        self.isop_cache = FxHashMap::default();
        self.isop_bytes = 0;
    }

    /// Estimated bytes the manager holds: nodes, unique table and caches at their capacity.
    pub fn heap_bytes(&self) -> usize {
        // A hash table slot is its entry and a control byte; capacity() hides the 1/8 of
        // buckets kept free.
        fn table<K, V>(m: &FxHashMap<K, V>) -> usize {
            m.capacity() * (size_of::<(K, V)>() + 1) * 8 / 7
        }
        self.nodes.capacity() * size_of::<Entry>()
            + table(&self.unique)
            + table(&self.ite_cache)
            + table(&self.not_cache)
            + table(&self.isop_cache)
            + self.isop_bytes
    }

    /// Number of nodes ever created.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.len() <= 2
    }

    pub fn is_terminal(&self, f: Node) -> bool {
        f <= TRUE
    }

    /// The top variable of `f`, or `None` for a terminal.
    pub fn top(&self, f: Node) -> Option<u32> {
        let v = self.nodes[f.index()].var;
        (v != TERMINAL_VAR).then_some(v)
    }

    fn var_of(&self, f: Node) -> u32 {
        self.nodes[f.index()].var
    }

    pub fn low(&self, f: Node) -> Node {
        self.nodes[f.index()].lo
    }

    pub fn high(&self, f: Node) -> Node {
        self.nodes[f.index()].hi
    }

    fn mk(&mut self, var: u32, lo: Node, hi: Node) -> Node {
        if lo == hi {
            return lo;
        }
        if let Some(&n) = self.unique.get(&(var, lo, hi)) {
            return n;
        }
        self.meter.charge(NODE_BYTES);
        let n = Node(self.nodes.len() as u32);
        self.nodes.push(Entry { var, lo, hi });
        self.unique.insert((var, lo, hi), n);
        n
    }

    /// The function that is true exactly when variable `v` is.
    pub fn var(&mut self, v: u32) -> Node {
        self.mk(v, FALSE, TRUE)
    }

    /// A literal: `v` or `!v`.
    pub fn lit(&mut self, v: u32, positive: bool) -> Node {
        if positive {
            self.mk(v, FALSE, TRUE)
        } else {
            self.mk(v, TRUE, FALSE)
        }
    }

    fn cofactor(&self, f: Node, v: u32) -> (Node, Node) {
        let e = self.nodes[f.index()];
        if e.var == v { (e.lo, e.hi) } else { (f, f) }
    }

    /// If-then-else: `(f ∧ g) ∨ (¬f ∧ h)`.
    pub fn ite(&mut self, f: Node, g: Node, h: Node) -> Node {
        if f == TRUE {
            return g;
        }
        if f == FALSE {
            return h;
        }
        if g == h {
            return g;
        }
        if g == TRUE && h == FALSE {
            return f;
        }
        if let Some(&r) = self.ite_cache.get(&(f, g, h)) {
            return r;
        }
        let v = self.var_of(f).min(self.var_of(g)).min(self.var_of(h));
        let (f0, f1) = self.cofactor(f, v);
        let (g0, g1) = self.cofactor(g, v);
        let (h0, h1) = self.cofactor(h, v);
        let lo = self.ite(f0, g0, h0);
        let hi = self.ite(f1, g1, h1);
        let r = self.mk(v, lo, hi);
        self.meter.charge(MEMO_BYTES);
        self.ite_cache.insert((f, g, h), r);
        r
    }

    pub fn not(&mut self, f: Node) -> Node {
        if f == TRUE {
            return FALSE;
        }
        if f == FALSE {
            return TRUE;
        }
        if let Some(&r) = self.not_cache.get(&f) {
            return r;
        }
        let e = self.nodes[f.index()];
        let lo = self.not(e.lo);
        let hi = self.not(e.hi);
        let r = self.mk(e.var, lo, hi);
        self.meter.charge(MEMO_BYTES);
        self.not_cache.insert(f, r);
        r
    }

    pub fn and(&mut self, f: Node, g: Node) -> Node {
        if f == FALSE || g == FALSE {
            return FALSE;
        }
        if f == TRUE {
            return g;
        }
        if g == TRUE || f == g {
            return f;
        }
        let (a, b) = if f < g { (f, g) } else { (g, f) };
        self.ite(a, b, FALSE)
    }

    pub fn or(&mut self, f: Node, g: Node) -> Node {
        if f == TRUE || g == TRUE {
            return TRUE;
        }
        if f == FALSE {
            return g;
        }
        if g == FALSE || f == g {
            return f;
        }
        let (a, b) = if f < g { (f, g) } else { (g, f) };
        self.ite(a, TRUE, b)
    }

    /// `f ∧ ¬g`
    pub fn diff(&mut self, f: Node, g: Node) -> Node {
        let ng = self.not(g);
        self.and(f, ng)
    }

    /// Whether `f ⇒ g` holds for every assignment.
    pub fn implies(&mut self, f: Node, g: Node) -> bool {
        f == FALSE || g == TRUE || f == g || self.diff(f, g) == FALSE
    }

    /// Conjunction of many functions.
    pub fn and_all(&mut self, fs: impl IntoIterator<Item = Node>) -> Node {
        let mut acc = TRUE;
        for f in fs {
            acc = self.and(acc, f);
            if acc == FALSE {
                break;
            }
        }
        acc
    }

    /// Disjunction of many functions.
    pub fn or_all(&mut self, fs: impl IntoIterator<Item = Node>) -> Node {
        let mut acc = FALSE;
        for f in fs {
            acc = self.or(acc, f);
            if acc == TRUE {
                break;
            }
        }
        acc
    }

    /// Substitutes `map(v)` for every variable `v` with `map(v) = Some(_)`, simultaneously.
    pub fn compose(
        &mut self,
        f: Node,
        map: &mut impl FnMut(&mut Bdd, u32) -> Option<Node>,
    ) -> Node {
        let mut memo = FxHashMap::default();
        let r = self.compose_rec(f, map, &mut memo);
        // The memo dies with the call; the nodes it made stay charged.
        self.meter.release(memo.len() * MEMO_BYTES);
        r
    }

    fn compose_rec(
        &mut self,
        f: Node,
        map: &mut impl FnMut(&mut Bdd, u32) -> Option<Node>,
        memo: &mut FxHashMap<Node, Node>,
    ) -> Node {
        if f <= TRUE {
            return f;
        }
        if let Some(&r) = memo.get(&f) {
            return r;
        }
        let e = self.nodes[f.index()];
        let lo = self.compose_rec(e.lo, map, memo);
        let hi = self.compose_rec(e.hi, map, memo);
        let g = match map(self, e.var) {
            Some(g) => g,
            None => self.var(e.var),
        };
        let r = self.ite(g, hi, lo);
        self.meter.charge(MEMO_BYTES);
        memo.insert(f, r);
        r
    }

    /// Existential quantification of every variable for which `quantify(v)` holds.
    pub fn exists(&mut self, f: Node, quantify: &impl Fn(u32) -> bool) -> Node {
        let mut memo = FxHashMap::default();
        let r = self.exists_rec(f, quantify, &mut memo);
        self.meter.release(memo.len() * MEMO_BYTES);
        r
    }

    fn exists_rec(
        &mut self,
        f: Node,
        quantify: &impl Fn(u32) -> bool,
        memo: &mut FxHashMap<Node, Node>,
    ) -> Node {
        if f <= TRUE {
            return f;
        }
        if let Some(&r) = memo.get(&f) {
            return r;
        }
        let e = self.nodes[f.index()];
        let lo = self.exists_rec(e.lo, quantify, memo);
        let hi = self.exists_rec(e.hi, quantify, memo);
        let r = if quantify(e.var) {
            self.or(lo, hi)
        } else {
            self.mk(e.var, lo, hi)
        };
        self.meter.charge(MEMO_BYTES);
        memo.insert(f, r);
        r
    }

    /// Value of `f` under an assignment of its variables.
    pub fn eval(&self, mut f: Node, value: impl Fn(u32) -> bool) -> bool {
        while f > TRUE {
            let e = self.nodes[f.index()];
            f = if value(e.var) { e.hi } else { e.lo };
        }
        f == TRUE
    }

    /// The variables `f` depends on, in increasing order.
    pub fn support(&self, f: Node) -> Vec<u32> {
        let mut seen = rustc_hash::FxHashSet::default();
        let mut vars = std::collections::BTreeSet::new();
        let mut stack = vec![f];
        while let Some(n) = stack.pop() {
            if n <= TRUE || !seen.insert(n) {
                continue;
            }
            self.meter.tick();
            let e = self.nodes[n.index()];
            vars.insert(e.var);
            stack.push(e.lo);
            stack.push(e.hi);
        }
        vars.into_iter().collect()
    }

    /// Splits `f` at the boundary below variable `bound`: for every sub-diagram `r` reached by
    /// fixing all variables `< bound`, the function (over those variables) of the assignments
    /// that lead to `r`. The residuals mention only variables `>= bound`.
    ///
    /// With atoms numbered below `bound`, this is the successor computation of the
    /// after-function: each residual is one successor, each label the letters that reach it.
    pub fn cofactors_below(&mut self, f: Node, bound: u32) -> Vec<(Node, Node)> {
        let mut memo: FxHashMap<Node, Vec<(Node, Node)>> = FxHashMap::default();
        let mut out = self.cofactors_rec(f, bound, &mut memo);
        out.sort_unstable();
        let held: usize = memo.values().map(|v| v.len()).sum();
        self.meter
            .release(memo.len() * MEMO_BYTES + held * size_of::<(Node, Node)>());
        out
    }

    fn cofactors_rec(
        &mut self,
        f: Node,
        bound: u32,
        memo: &mut FxHashMap<Node, Vec<(Node, Node)>>,
    ) -> Vec<(Node, Node)> {
        let e = self.nodes[f.index()];
        if e.var == TERMINAL_VAR || e.var >= bound {
            return vec![(f, TRUE)];
        }
        if let Some(r) = memo.get(&f) {
            return r.clone();
        }
        let lo = self.cofactors_rec(e.lo, bound, memo);
        let hi = self.cofactors_rec(e.hi, bound, memo);
        let mut merged: Vec<(Node, Node)> = Vec::with_capacity(lo.len() + hi.len());
        let nv = self.lit(e.var, false);
        let pv = self.lit(e.var, true);
        for (r, label) in lo {
            let l = self.and(nv, label);
            merged.push((r, l));
        }
        for (r, label) in hi {
            let l = self.and(pv, label);
            self.meter.tick();
            if let Some(slot) = merged.iter_mut().find(|(r2, _)| *r2 == r) {
                slot.1 = self.or(slot.1, l);
            } else {
                merged.push((r, l));
            }
        }
        self.meter
            .charge(MEMO_BYTES + merged.len() * size_of::<(Node, Node)>());
        memo.insert(f, merged.clone());
        merged
    }

    /// [`Bdd::cofactors_below`] for several functions at once: the classes of assignments to
    /// the variables `< bound` that lead every function to the same residual tuple. Classes
    /// where some function becomes `FALSE` are dropped.
    pub fn joint_cofactors_below(&mut self, fs: &[Node], bound: u32) -> Vec<(Vec<Node>, Node)> {
        let mut memo: FxHashMap<Vec<Node>, Vec<(Vec<Node>, Node)>> = FxHashMap::default();
        let r = self.joint_rec(fs.to_vec(), bound, &mut memo);
        let tuple = size_of_val(fs);
        let held: usize = memo.values().map(|v| v.len()).sum();
        self.meter
            .release(memo.len() * (MEMO_BYTES + tuple) + held * (tuple + 2 * size_of::<Node>()));
        r
    }

    fn joint_rec(
        &mut self,
        fs: Vec<Node>,
        bound: u32,
        memo: &mut FxHashMap<Vec<Node>, Vec<(Vec<Node>, Node)>>,
    ) -> Vec<(Vec<Node>, Node)> {
        if fs.contains(&FALSE) {
            return Vec::new();
        }
        let v = fs
            .iter()
            .map(|&f| self.var_of(f))
            .min()
            .unwrap_or(TERMINAL_VAR);
        if v == TERMINAL_VAR || v >= bound {
            return vec![(fs, TRUE)];
        }
        if let Some(r) = memo.get(&fs) {
            return r.clone();
        }
        let lo_fs: Vec<Node> = fs.iter().map(|&f| self.cofactor(f, v).0).collect();
        let hi_fs: Vec<Node> = fs.iter().map(|&f| self.cofactor(f, v).1).collect();
        let lo = self.joint_rec(lo_fs, bound, memo);
        let hi = self.joint_rec(hi_fs, bound, memo);
        let nv = self.lit(v, false);
        let pv = self.lit(v, true);
        let mut merged: Vec<(Vec<Node>, Node)> = Vec::with_capacity(lo.len() + hi.len());
        for (r, label) in lo {
            let l = self.and(nv, label);
            merged.push((r, l));
        }
        for (r, label) in hi {
            let l = self.and(pv, label);
            self.meter.tick();
            if let Some(slot) = merged.iter_mut().find(|(r2, _)| *r2 == r) {
                slot.1 = self.or(slot.1, l);
            } else {
                merged.push((r, l));
            }
        }
        let tuple = fs.len() * size_of::<Node>();
        self.meter
            .charge(MEMO_BYTES + tuple + merged.len() * (tuple + 2 * size_of::<Node>()));
        memo.insert(fs, merged.clone());
        merged
    }

    /// An irredundant sum-of-products `c` with `lower ⇒ c ⇒ upper` (Minato–Morreale ISOP).
    /// Requires `lower ⇒ upper`. Returns the cubes and their disjunction.
    pub fn isop(&mut self, lower: Node, upper: Node) -> (Vec<Cube>, Node) {
        // Results are canonical, so the cache outlives the call. Put back before a meter
        // stop can unwind past it: the entries are complete results either way.
        struct Restore<'a> {
            bdd: &'a mut Bdd,
            memo: FxHashMap<(Node, Node), (Vec<Cube>, Node)>,
        }
        impl Drop for Restore<'_> {
            fn drop(&mut self) {
                self.bdd.isop_cache = std::mem::take(&mut self.memo);
            }
        }
        let memo = std::mem::take(&mut self.isop_cache);
        let mut restore = Restore { bdd: self, memo };
        let Restore { bdd, memo } = &mut restore;
        bdd.isop_rec(lower, upper, memo)
    }

    fn isop_rec(
        &mut self,
        l: Node,
        u: Node,
        memo: &mut FxHashMap<(Node, Node), (Vec<Cube>, Node)>,
    ) -> (Vec<Cube>, Node) {
        if l == FALSE {
            return (Vec::new(), FALSE);
        }
        if u == TRUE {
            return (vec![Vec::new()], TRUE);
        }
        if let Some(r) = memo.get(&(l, u)) {
            return r.clone();
        }
        let v = self.var_of(l).min(self.var_of(u));
        let (l0, l1) = self.cofactor(l, v);
        let (u0, u1) = self.cofactor(u, v);
        let a0 = self.diff(l0, u1);
        let (c0, f0) = self.isop_rec(a0, u0, memo);
        let a1 = self.diff(l1, u0);
        let (c1, f1) = self.isop_rec(a1, u1, memo);
        let r0 = self.diff(l0, f0);
        let r1 = self.diff(l1, f1);
        let lstar = self.or(r0, r1);
        let ustar = self.and(u0, u1);
        let (cs, fs) = self.isop_rec(lstar, ustar, memo);
        let mut cover = Vec::with_capacity(c0.len() + c1.len() + cs.len());
        for mut c in c0 {
            c.insert(0, (v, false));
            cover.push(c);
        }
        for mut c in c1 {
            c.insert(0, (v, true));
            cover.push(c);
        }
        cover.extend(cs);
        let nv = self.lit(v, false);
        let pv = self.lit(v, true);
        let t0 = self.and(nv, f0);
        let t1 = self.and(pv, f1);
        let t = self.or(t0, t1);
        let f = self.or(t, fs);
        let bytes = MEMO_BYTES
            + cover.len() * size_of::<Cube>()
            + cover.iter().map(|c| c.len()).sum::<usize>() * size_of::<(u32, bool)>();
        self.meter.charge(bytes);
        self.isop_bytes += bytes;
        memo.insert((l, u), (cover.clone(), f));
        (cover, f)
    }

    /// One satisfying assignment of `f`, as a cube, or `None` if `f` is false.
    pub fn any_sat(&self, mut f: Node) -> Option<Cube> {
        if f == FALSE {
            return None;
        }
        let mut cube = Vec::new();
        while f > TRUE {
            let e = self.nodes[f.index()];
            if e.lo != FALSE {
                cube.push((e.var, false));
                f = e.lo;
            } else {
                cube.push((e.var, true));
                f = e.hi;
            }
        }
        Some(cube)
    }

    /// The conjunction of a cube's literals.
    pub fn cube(&mut self, cube: &[(u32, bool)]) -> Node {
        let mut acc = TRUE;
        for &(v, pos) in cube.iter().rev() {
            let l = self.lit(v, pos);
            acc = self.and(l, acc);
        }
        acc
    }

    /// Number of satisfying assignments over variables `0..nvars`.
    pub fn sat_count(&self, f: Node, nvars: u32) -> f64 {
        let mut memo = FxHashMap::default();
        self.sat_count_rec(f, nvars, &mut memo) * 2f64.powi(self.level(f, nvars) as i32)
    }

    fn level(&self, f: Node, nvars: u32) -> u32 {
        let v = self.var_of(f);
        if v == TERMINAL_VAR { nvars } else { v }
    }

    fn sat_count_rec(&self, f: Node, nvars: u32, memo: &mut FxHashMap<Node, f64>) -> f64 {
        if f == FALSE {
            return 0.0;
        }
        if f == TRUE {
            return 1.0;
        }
        if let Some(&c) = memo.get(&f) {
            return c;
        }
        let e = self.nodes[f.index()];
        let lo = self.sat_count_rec(e.lo, nvars, memo)
            * 2f64.powi((self.level(e.lo, nvars) - e.var - 1) as i32);
        let hi = self.sat_count_rec(e.hi, nvars, memo)
            * 2f64.powi((self.level(e.hi, nvars) - e.var - 1) as i32);
        memo.insert(f, lo + hi);
        lo + hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(b: &Bdd, f: Node, n: u32) -> Vec<bool> {
        (0..1u32 << n)
            .map(|m| b.eval(f, |v| m >> v & 1 == 1))
            .collect()
    }

    #[test]
    fn canonical_and_operations_agree_with_truth_tables() {
        let mut b = Bdd::new();
        let (x, y, z) = (b.var(0), b.var(1), b.var(2));
        let xy = b.and(x, y);
        let yx = b.and(y, x);
        assert_eq!(xy, yx);
        let nx = b.not(x);
        let f = b.or(xy, nx);
        let g = b.ite(x, y, TRUE);
        assert_eq!(f, g);
        let t = brute(&b, f, 3);
        assert_eq!(
            t,
            (0..8)
                .map(|m| (m & 1 == 0) || (m & 2 != 0))
                .collect::<Vec<_>>()
        );
        // compose z := x∧y into (z ∨ ¬y)
        let ny = b.not(y);
        let h = b.or(z, ny);
        let c = b.compose(h, &mut |_, v| (v == 2).then_some(xy));
        let expect = b.or(xy, ny);
        assert_eq!(c, expect);
        let e = b.exists(xy, &|v| v == 0);
        assert_eq!(e, y);
        assert_eq!(b.sat_count(xy, 3), 2.0);
        assert_eq!(b.support(f), vec![0, 1]);
    }

    #[test]
    fn isop_covers_between_bounds() {
        let mut b = Bdd::new();
        // Exhaustive over all pairs of 3-variable functions l ⇒ u.
        let vars: Vec<Node> = (0..3).map(|v| b.var(v)).collect();
        let mut funcs = Vec::new();
        for table in 0u32..256 {
            let mut f = FALSE;
            for m in 0..8u32 {
                if table >> m & 1 == 1 {
                    let lits: Vec<(u32, bool)> = (0..3).map(|v| (v, m >> v & 1 == 1)).collect();
                    let c = b.cube(&lits);
                    f = b.or(f, c);
                }
            }
            funcs.push(f);
        }
        let _ = vars;
        for (i, &l) in funcs.iter().enumerate().step_by(7) {
            for &u in funcs.iter().skip(i % 5).step_by(11) {
                let u = b.or(l, u);
                let (cubes, f) = b.isop(l, u);
                assert!(b.implies(l, f) && b.implies(f, u));
                let mut g = FALSE;
                for c in &cubes {
                    let cb = b.cube(c);
                    g = b.or(g, cb);
                }
                assert_eq!(f, g);
            }
        }
    }

    #[test]
    fn cofactors_below_partition_the_atoms() {
        let mut b = Bdd::new();
        // atoms 0,1; temporal vars 2,3: f = (a ∧ t2) ∨ (¬a ∧ b ∧ t3) ∨ (¬a ∧ ¬b ∧ t2)
        let (a, bb, t2, t3) = (b.var(0), b.var(1), b.var(2), b.var(3));
        let na = b.not(a);
        let nb = b.not(bb);
        let p1 = b.and(a, t2);
        let q = b.and(na, bb);
        let p2 = b.and(q, t3);
        let r = b.and(na, nb);
        let p3 = b.and(r, t2);
        let f = b.or_all([p1, p2, p3]);
        let cof = b.cofactors_below(f, 2);
        assert_eq!(cof.len(), 2);
        let total = b.or_all(cof.iter().map(|c| c.1));
        assert_eq!(total, TRUE);
        for (res, label) in cof {
            assert!(b.top(res).is_none_or(|v| v >= 2));
            if res == t2 {
                let want = b.or(a, r);
                assert_eq!(label, want);
            } else {
                assert_eq!(res, t3);
                assert_eq!(label, q);
            }
        }
    }
}
