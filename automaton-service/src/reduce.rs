//! Language-equivalence reductions after the bisimulation quotient: states that accept the same
//! words but are not bisimilar (their breakpoint bookkeeping or their G-set guesses differ) are
//! merged where that provably keeps every state's language.
//!
//! Two facts make the merges sound:
//! - **Redirection** (the classic quotient argument for ω-automata, e.g. Etessami, Wilke and
//!   Schuller's "Fair simulation relations, parity games and state space reduction", §5):
//!   with `L(p) = L(q)` and `q` unreachable from `p`, sending every edge that entered `q` to `p`
//!   changes no state's language. Nothing reachable from `p` entered `q`, so a run takes a
//!   redirected edge at most once and from then on runs in an unchanged automaton. (Without the
//!   reachability condition a cycle through `p` and `q` can lose its Büchi mark.)
//! - **Bisimulation up to language** on the nondeterministic part: there no edge is accepting
//!   (edges into safety states lead into the deterministic region below), so an accepting run
//!   leaves it after finitely many steps; two states whose letter edges match up to related
//!   targets and whose ε-jumps reach the same set of language classes accept the same words.
//!
//! Languages of the deterministic region (the accepting component and the initial component's
//! safety states: ε-free and closed) are compared exactly, on the product of two runs: `L(a) ⊆
//! L(b)` fails iff some reachable cycle takes `a`'s mark and never `b`'s, or `b` falls into the
//! rejecting sink while `a` is still live. Random lasso words only pick the candidate pairs.
//! The same test prunes ε-jumps whose target language lies inside another jump's, and (on the
//! product with the initial component, against unions of jump targets) drops the jumps that
//! can wait for a later one: the **delayed guess** of `postpone_jumps`. Its mirror, the
//! **eager guess** of `redirect_covered_edges`, sends a letter edge to a smaller state where the
//! source's own jumps already accept the difference.

use rustc_hash::{FxHashMap, FxHashSet};

use crate::bdd::{FALSE, Node};
use crate::graph::tarjan;
use crate::ldba::Translator;

/// A target standing for the rejecting sink.
pub(crate) const SINK: usize = usize::MAX;

/// Words per signature: enough that unequal languages almost never share one.
const WORDS: usize = 48;
/// Longest lasso (prefix and loop together) of a signature word.
const WORD_LEN: usize = 8;
/// Product pairs one exact comparison may explore before it answers "not shown".
const PAIR_LIMIT: usize = 50_000;

/// The bisimulation quotient as a graph of blocks, with the merges made so far.
pub(crate) struct Quotient {
    /// Letter edges `(target block or SINK, mark, label)`, labels within the alphabet.
    pub edges: Vec<Vec<(usize, bool, Node)>>,
    /// ε-jump targets.
    pub epsilon: Vec<Vec<usize>>,
    /// Union-find parent: a merged block points at the block that stands for it.
    alias: Vec<usize>,
    /// Letter edges sent elsewhere by [`redirect_covered_edges`], in order: `(block, letters,
    /// new target block)`, for the caller to apply to the states the blocks stand for.
    pub redirected: Vec<(usize, Node, usize)>,
}

impl Quotient {
    pub fn new(edges: Vec<Vec<(usize, bool, Node)>>, epsilon: Vec<Vec<usize>>) -> Self {
        let n = edges.len();
        Quotient {
            edges,
            epsilon,
            alias: (0..n).collect(),
            redirected: Vec::new(),
        }
    }

    /// The block that now stands for `b`.
    pub fn find(&self, b: usize) -> usize {
        find(&self.alias, b)
    }

    fn len(&self) -> usize {
        self.edges.len()
    }

    fn successors(&self, b: usize) -> impl Iterator<Item = usize> + '_ {
        self.edges[b]
            .iter()
            .map(|e| e.0)
            .chain(self.epsilon[b].iter().copied())
            .filter(|&t| t != SINK)
            .map(|t| self.find(t))
    }

    /// The blocks reachable from `p` (itself included) in the current graph.
    fn reachable(&self, p: usize) -> FxHashSet<usize> {
        let mut seen = FxHashSet::default();
        let mut stack = vec![p];
        while let Some(v) = stack.pop() {
            if seen.insert(v) {
                stack.extend(self.successors(v));
            }
        }
        seen
    }
}

/// Adds the letter edge `(target, mark, label)` to `edges`, or-ing its label into an edge with
/// the same target and mark: the edge lists of states and signatures, kept one per pair.
pub(crate) fn add_edge(
    tr: &mut Translator,
    edges: &mut Vec<(usize, bool, Node)>,
    (target, mark, label): (usize, bool, Node),
) {
    if let Some(slot) = edges.iter_mut().find(|e| e.0 == target && e.1 == mark) {
        slot.2 = tr.bdd.or(slot.2, label);
    } else {
        edges.push((target, mark, label));
    }
}

/// Sends `letters` of the edges of `edges` that `from` selects to `target` instead (unmarked):
/// the write of a redirect, on blocks and on the states they stand for alike.
pub(crate) fn redirect_letters(
    tr: &mut Translator,
    edges: &mut Vec<(usize, bool, Node)>,
    from: impl Fn(&(usize, bool, Node)) -> bool,
    letters: Node,
    target: usize,
) {
    for e in edges.iter_mut() {
        if from(e) {
            e.2 = tr.bdd.diff(e.2, letters);
        }
    }
    edges.retain(|e| e.2 != FALSE);
    add_edge(tr, edges, (target, false, letters));
}

/// The block standing for `b` under the merges of `alias`.
fn find(alias: &[usize], mut b: usize) -> usize {
    if b == SINK {
        return SINK;
    }
    while alias[b] != b {
        b = alias[b];
    }
    b
}

/// Runs the reductions; afterwards [`Quotient::find`] gives each block's representative and
/// `epsilon` has lost the pruned jumps.
pub(crate) fn reduce(tr: &mut Translator, q: &mut Quotient) {
    let det = deterministic_region(q);
    let classes = language_classes(tr, q, &det);
    merge_by_redirection(tr, q, &classes);
    merge_verified(tr, q, &classes);
    prune_jumps(tr, q, &det);
    merge_into_jump_targets(tr, q, &det);
    merge_nondeterministic(tr, q, &det, &classes);
    postpone_jumps(tr, q, &det);
    merge_nondeterministic(tr, q, &det, &classes);
    redirect_covered_edges(tr, q, &det);
    merge_nondeterministic(tr, q, &det, &classes);
    postpone_jumps(tr, q, &det);
    merge_nondeterministic(tr, q, &det, &classes);
}

/// The blocks with no ε-jump all of whose successors are such blocks (greatest fixpoint): the
/// deterministic, closed region whose languages can be compared exactly.
fn deterministic_region(q: &Quotient) -> Vec<bool> {
    let n = q.len();
    let mut det: Vec<bool> = (0..n).map(|b| q.epsilon[b].is_empty()).collect();
    loop {
        let mut changed = false;
        for b in 0..n {
            if det[b] && q.successors(b).any(|t| !det[t]) {
                det[b] = false;
                changed = true;
            }
        }
        if !changed {
            return det;
        }
    }
}

/// A small deterministic generator (SplitMix64): signatures must not depend on a global seed.
pub(crate) struct SplitMix(pub u64);

impl SplitMix {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// A random letter of the alphabet: a random walk down the alphabet's BDD, free atoms random.
fn random_letter(tr: &Translator, rng: &mut SplitMix) -> Vec<bool> {
    random_letter_in(tr, tr.care, rng)
}

/// A random letter of `set` (a non-empty set of letters over the atoms): a random walk down its
/// BDD, free atoms random.
pub(crate) fn random_letter_in(tr: &Translator, set: Node, rng: &mut SplitMix) -> Vec<bool> {
    let n = tr.n_atoms as usize;
    let mut letter: Vec<bool> = (0..n).map(|_| rng.next() & 1 == 1).collect();
    let mut f = set;
    while !tr.bdd.is_terminal(f) {
        let Some(v) = tr.bdd.top(f) else { break };
        let (lo, hi) = (tr.bdd.low(f), tr.bdd.high(f));
        let take_hi = if lo == FALSE {
            true
        } else if hi == FALSE {
            false
        } else {
            rng.next() & 1 == 1
        };
        if let Some(slot) = letter.get_mut(v as usize) {
            *slot = take_hi;
        }
        f = if take_hi { hi } else { lo };
    }
    letter
}

/// The partition of the deterministic region by language: candidates share a signature on
/// random lasso words, then each is compared exactly with its class's first member.
/// `classes[b]` is the class of block `b` (`usize::MAX` outside the region).
fn language_classes(tr: &mut Translator, q: &Quotient, det: &[bool]) -> Vec<usize> {
    let n = q.len();
    let members: Vec<usize> = (0..n).filter(|&b| det[b]).collect();
    let mut classes = vec![usize::MAX; n];
    if members.len() < 2 {
        for (i, &b) in members.iter().enumerate() {
            classes[b] = i;
        }
        return classes;
    }
    let mut rng = SplitMix(0x5eed);
    let mut signature: Vec<Vec<u64>> = vec![vec![0; WORDS.div_ceil(64)]; n];
    for w in 0..WORDS {
        let len = 1 + rng.below(WORD_LEN);
        let loop_start = rng.below(len);
        let letters: Vec<Vec<bool>> = (0..len).map(|_| random_letter(tr, &mut rng)).collect();
        for (b, accepted) in accepting_runs(tr, q, det, &letters, loop_start) {
            if accepted {
                signature[b][w / 64] |= 1 << (w % 64);
            }
        }
    }
    let mut by_signature: FxHashMap<&[u64], Vec<usize>> = FxHashMap::default();
    for &b in &members {
        by_signature.entry(&signature[b]).or_default().push(b);
    }
    let mut groups: Vec<Vec<usize>> = by_signature.into_values().collect();
    groups.sort_unstable();
    let mut next_class = 0;
    for group in groups {
        // Representatives of the classes found in this group so far.
        let mut reps: Vec<usize> = Vec::new();
        for b in group {
            let class = reps
                .iter()
                .find(|&&r| compare(tr, q, r, b) == Some((true, true)))
                .map(|&r| classes[r]);
            match class {
                Some(c) => classes[b] = c,
                None => {
                    classes[b] = next_class;
                    next_class += 1;
                    reps.push(b);
                }
            }
        }
    }
    classes
}

/// Whether each block of the deterministic region accepts the lasso `letters[..loop_start] ·
/// letters[loop_start..]^ω`: each run is a path in the finite graph of (block, position).
fn accepting_runs(
    tr: &mut Translator,
    q: &Quotient,
    det: &[bool],
    letters: &[Vec<bool>],
    loop_start: usize,
) -> Vec<(usize, bool)> {
    let len = letters.len();
    let n = q.len();
    let node = |b: usize, i: usize| b * len + i;
    // Successor of each product node, with the mark; None: the sink.
    let mut next: Vec<Option<(usize, bool)>> = vec![None; n * len];
    for b in (0..n).filter(|&b| det[b]) {
        for (i, letter) in letters.iter().enumerate() {
            tr.bdd.meter().tick();
            let succ_i = if i + 1 < len { i + 1 } else { loop_start };
            let edge = q.edges[b].iter().find(|e| {
                tr.bdd
                    .eval(e.2, |v| letter.get(v as usize).copied().unwrap_or(false))
            });
            next[node(b, i)] = match edge {
                Some(&(t, mark, _)) if t != SINK => Some((node(q.find(t), succ_i), mark)),
                _ => None,
            };
        }
    }
    // 0: unknown, 1: on the current path, 2: decided.
    let mut state = vec![0u8; n * len];
    let mut value = vec![false; n * len];
    for b in (0..n).filter(|&b| det[b]) {
        let start = node(b, 0);
        let mut path: Vec<usize> = Vec::new();
        let mut v = Some(start);
        let result = loop {
            let Some(x) = v else { break false };
            match state[x] {
                2 => break value[x],
                1 => {
                    // A cycle: from x's place on the path to its end.
                    let at = path.iter().position(|&y| y == x).unwrap_or(0);
                    let acc = path[at..].iter().any(|&y| next[y].is_some_and(|(_, m)| m));
                    for &y in &path[at..] {
                        state[y] = 2;
                        value[y] = acc;
                    }
                    path.truncate(at);
                    break acc;
                }
                _ => {
                    state[x] = 1;
                    path.push(x);
                    v = next[x].map(|(t, _)| t);
                }
            }
        };
        for y in path {
            state[y] = 2;
            value[y] = result;
        }
    }
    (0..n)
        .filter(|&b| det[b])
        .map(|b| (b, value[node(b, 0)]))
        .collect()
}

/// Exact language inclusion both ways between two blocks of the deterministic region:
/// `(L(a) ⊆ L(b), L(b) ⊆ L(a))`, or `None` past [`PAIR_LIMIT`] product pairs.
fn compare(tr: &mut Translator, q: &Quotient, a: usize, b: usize) -> Option<(bool, bool)> {
    if a == b {
        return Some((true, true));
    }
    compare_views(tr, q, (&q.alias, a), (&q.alias, b))
}

/// [`compare`] between block `a` of the automaton merged by `alias_a` and block `b` of the
/// one merged by `alias_b` (the same edges, other merges).
fn compare_views(
    tr: &mut Translator,
    q: &Quotient,
    (alias_a, a): (&[usize], usize),
    (alias_b, b): (&[usize], usize),
) -> Option<(bool, bool)> {
    let mut index: FxHashMap<(usize, usize), usize> = FxHashMap::default();
    let mut pairs: Vec<(usize, usize)> = vec![(a, b)];
    index.insert((a, b), 0);
    // (from, to, a's mark, b's mark)
    let mut edges: Vec<(usize, usize, bool, bool)> = Vec::new();
    let (mut a_in_b, mut b_in_a) = (true, true);
    let mut i = 0;
    while i < pairs.len() {
        let (x, y) = pairs[i];
        tr.bdd.meter().tick();
        for ex in q.edges[x].clone() {
            for ey in q.edges[y].clone() {
                if tr.bdd.and(ex.2, ey.2) == FALSE {
                    continue;
                }
                let (tx, ty) = (find(alias_a, ex.0), find(alias_b, ey.0));
                match (tx == SINK, ty == SINK) {
                    (true, true) => continue,
                    // The other side is live, so its language is not empty.
                    (true, false) => {
                        b_in_a = false;
                        continue;
                    }
                    (false, true) => {
                        a_in_b = false;
                        continue;
                    }
                    _ => {}
                }
                let j = match index.get(&(tx, ty)) {
                    Some(&j) => j,
                    None => {
                        if pairs.len() >= PAIR_LIMIT {
                            return None;
                        }
                        index.insert((tx, ty), pairs.len());
                        pairs.push((tx, ty));
                        pairs.len() - 1
                    }
                };
                edges.push((i, j, ex.1, ey.1));
            }
        }
        if !a_in_b && !b_in_a {
            return Some((false, false));
        }
        i += 1;
    }
    let mut out: Vec<Vec<(usize, bool, bool)>> = vec![Vec::new(); pairs.len()];
    for &(f, t, ma, mb) in &edges {
        out[f].push((t, ma, mb));
    }
    // L(a) ⊄ L(b) iff a cycle avoiding b's marks takes one of a's (and the dual).
    let has_cycle_with =
        |use_edge: &dyn Fn(bool, bool) -> bool, wanted: &dyn Fn(bool, bool) -> bool| -> bool {
            let ids: Vec<usize> = (0..pairs.len()).collect();
            let comps = tarjan(&ids, |v| {
                out[v]
                    .iter()
                    .filter(|e| use_edge(e.1, e.2))
                    .map(|e| e.0)
                    .collect()
            });
            let mut comp = vec![0; pairs.len()];
            for (ci, c) in comps.iter().enumerate() {
                for &v in c {
                    comp[v] = ci;
                }
            }
            (0..pairs.len()).any(|v| {
                out[v]
                    .iter()
                    .any(|e| use_edge(e.1, e.2) && wanted(e.1, e.2) && comp[e.0] == comp[v])
            })
        };
    if a_in_b && has_cycle_with(&|_, mb| !mb, &|ma, _| ma) {
        a_in_b = false;
    }
    if b_in_a && has_cycle_with(&|ma, _| !ma, &|_, mb| mb) {
        b_in_a = false;
    }
    Some((a_in_b, b_in_a))
}

/// Merges each language class of the deterministic region by redirection: a member `p` that
/// reaches no other member takes over every member it cannot reach; the members it reaches
/// (its own SCC's, which redirection would not keep) try again among themselves.
fn merge_by_redirection(tr: &mut Translator, q: &mut Quotient, classes: &[usize]) {
    let mut by_class: FxHashMap<usize, Vec<usize>> = FxHashMap::default();
    for (b, &c) in classes.iter().enumerate() {
        if c != usize::MAX {
            by_class.entry(c).or_default().push(b);
        }
    }
    let mut groups: Vec<Vec<usize>> = by_class.into_values().filter(|g| g.len() > 1).collect();
    groups.sort_unstable();
    for mut group in groups {
        while group.len() > 1 {
            tr.bdd.meter().tick();
            let reach: Vec<FxHashSet<usize>> = group.iter().map(|&p| q.reachable(p)).collect();
            let bottom = (0..group.len()).find(|&i| {
                group
                    .iter()
                    .enumerate()
                    .all(|(j, &m)| j == i || !reach[i].contains(&m))
            });
            // Members that all reach each other (one SCC): none can take the others over.
            let Some(i) = bottom.or_else(|| {
                (0..group.len()).find(|&i| group.iter().any(|&m| !reach[i].contains(&m)))
            }) else {
                break;
            };
            let p = group[i];
            let (merged, rest): (Vec<usize>, Vec<usize>) = group
                .iter()
                .partition(|&&m| m != p && !reach[i].contains(&m));
            if merged.is_empty() {
                break;
            }
            for m in merged {
                q.alias[m] = p;
            }
            group = rest;
        }
    }
}

/// Merges the equivalent members that redirection left (they reach each other) where an exact
/// check passes: with `m`'s incoming edges sent to `p`, `p` must keep its language. That
/// suffices for every state, because a deterministic run that took a redirected edge goes on
/// from `p` exactly as the old run went on from `m`, whose language is `p`'s.
fn merge_verified(tr: &mut Translator, q: &mut Quotient, classes: &[usize]) {
    let mut by_class: FxHashMap<usize, Vec<usize>> = FxHashMap::default();
    for (b, &c) in classes.iter().enumerate() {
        if c != usize::MAX && q.find(b) == b {
            by_class.entry(c).or_default().push(b);
        }
    }
    let mut groups: Vec<Vec<usize>> = by_class.into_values().filter(|g| g.len() > 1).collect();
    groups.sort_unstable();
    for group in groups {
        let p = group[0];
        for &m in &group[1..] {
            let before = q.alias.clone();
            q.alias[m] = p;
            let kept = compare_views(tr, q, (&q.alias, p), (&before, p)) == Some((true, true));
            if !kept {
                q.alias = before;
            }
        }
    }
}

/// Drops each ε-jump whose target's language lies within another jump's target's (for equal
/// languages, the later one): the union, which is all a jump set means, stays the same.
fn prune_jumps(tr: &mut Translator, q: &mut Quotient, det: &[bool]) {
    for b in 0..q.len() {
        if q.find(b) != b || q.epsilon[b].len() < 2 {
            continue;
        }
        let mut targets: Vec<usize> = q.epsilon[b].iter().map(|&t| q.find(t)).collect();
        targets.sort_unstable();
        targets.dedup();
        let mut keep = vec![true; targets.len()];
        for i in 0..targets.len() {
            for j in 0..targets.len() {
                if i == j || !keep[j] || !det[targets[i]] || !det[targets[j]] {
                    continue;
                }
                if let Some((i_in_j, j_in_i)) = compare(tr, q, targets[i], targets[j])
                    && i_in_j
                    && (!j_in_i || j < i)
                {
                    keep[i] = false;
                    break;
                }
            }
        }
        q.epsilon[b] = targets
            .into_iter()
            .zip(keep)
            .filter_map(|(t, k)| k.then_some(t))
            .collect();
    }
}

/// Merges a state of the initial component into one of its own ε-jump targets when the jump
/// already accepts everything the state does (`L(t) ⊆ L(b)` holds for every jump target, so
/// `L(b) ⊆ L(t)` makes them equal): the state becomes the target, entered by letter instead
/// of by a guess. The target lies in the deterministic region, which never reaches `b`, so
/// this is a redirection.
fn merge_into_jump_targets(tr: &mut Translator, q: &mut Quotient, det: &[bool]) {
    for b in 0..q.len() {
        if det[b] || q.find(b) != b {
            continue;
        }
        let targets: Vec<usize> = q.epsilon[b].iter().map(|&t| q.find(t)).collect();
        for t in targets {
            if det[t] && included_in_deterministic(tr, q, det, b, t) == Some(true) {
                q.alias[b] = t;
                break;
            }
        }
    }
}

/// Drops each ε-jump `b –ε→ t` that can wait ([`can_wait`]): every word of `t` is accepted
/// by reading some letters in the initial component first and jumping later into a superset
/// (the delayed-guess argument: a run that jumped at `b` does that instead, so no state's
/// language changes). Accepting states that only such jumps entered become unreachable and
/// are dropped with them.
fn postpone_jumps(tr: &mut Translator, q: &mut Quotient, det: &[bool]) {
    // `L(x) ⊆ L(y)` for blocks of the deterministic region, by the exact product test.
    let mut inclusion: FxHashMap<(usize, usize), bool> = FxHashMap::default();
    let mut included = |tr: &mut Translator, q: &Quotient, x: usize, y: usize| -> bool {
        *inclusion
            .entry((x, y))
            .or_insert_with(|| compare(tr, q, x, y).is_some_and(|(x_in_y, _)| x_in_y))
    };
    for b in 0..q.len() {
        if det[b] || q.find(b) != b || q.epsilon[b].is_empty() {
            continue;
        }
        let mut jumps: Vec<usize> = q.epsilon[b].iter().map(|&t| q.find(t)).collect();
        jumps.sort_unstable();
        jumps.dedup();
        let mut i = 0;
        while i < jumps.len() {
            let t = jumps[i];
            let rest: Vec<usize> = jumps.iter().copied().filter(|&u| u != t).collect();
            if det[t] && can_wait(tr, q, det, (b, t, &rest), &mut included) {
                jumps.remove(i);
                q.epsilon[b] = jumps.clone();
            } else {
                i += 1;
            }
        }
    }
}

/// Whether the jump `b –ε→ t` may be dropped in favour of reading letters in the initial
/// component first (see [`postpone_jumps`]); `rest` are `b`'s other jumps, which stay.
///
/// On the product of `t`'s one run with the initial component's runs from `b`, a pair `(x, y)`
/// is *covered* when `L(x)` lies within a jump target's of `y` (or within `L(y)`, `y`
/// deterministic). The jump may wait iff every pair reached through uncovered pairs has
/// successors for all of `x`'s letters and those uncovered pairs form no cycle: then every
/// word of `t` meets a covered pair after finitely many letters (the least fixpoint; a cycle
/// would postpone the jump forever).
fn can_wait(
    tr: &mut Translator,
    q: &Quotient,
    det: &[bool],
    (b, t, rest): (usize, usize, &[usize]),
    included: &mut impl FnMut(&mut Translator, &Quotient, usize, usize) -> bool,
) -> bool {
    let mut index: FxHashMap<(usize, usize), usize> = FxHashMap::default();
    let mut pairs: Vec<(usize, usize)> = vec![(t, b)];
    index.insert((t, b), 0);
    // Successor pairs of each uncovered pair (covered ones get none).
    let mut next: Vec<Vec<usize>> = Vec::new();
    let mut i = 0;
    while i < pairs.len() {
        let (x, y, cur) = (pairs[i].0, pairs[i].1, i);
        next.push(Vec::new());
        i += 1;
        if det[y] {
            // No jumps there: `y` itself must accept all of `x`.
            if !included(tr, q, x, y) {
                return false;
            }
            continue;
        }
        let mut jumps: Vec<usize> = if y == b {
            rest.to_vec()
        } else {
            q.epsilon[y].iter().map(|&u| q.find(u)).collect()
        };
        jumps.retain(|&u| det[u]);
        jumps.sort_unstable();
        jumps.dedup();
        // One target first (cached), then their union.
        if jumps.iter().any(|&u| included(tr, q, x, u))
            || (jumps.len() > 1 && included_in_union(tr, q, x, &jumps) == Some(true))
        {
            continue;
        }
        for &(tx, _, lx) in &q.edges[x] {
            let tx = q.find(tx);
            if tx == SINK {
                continue;
            }
            let mut seen = FALSE;
            for &(ty, _, ly) in &q.edges[y] {
                tr.bdd.meter().tick();
                let both = tr.bdd.and(lx, ly);
                if both == FALSE {
                    continue;
                }
                let ty = q.find(ty);
                if ty == SINK {
                    // `x` still accepts some word here that `y` cannot.
                    return false;
                }
                let j = match index.get(&(tx, ty)) {
                    Some(&j) => j,
                    None => {
                        if pairs.len() >= WAIT_LIMIT {
                            return false;
                        }
                        index.insert((tx, ty), pairs.len());
                        pairs.push((tx, ty));
                        pairs.len() - 1
                    }
                };
                next[cur].push(j);
                seen = tr.bdd.or(seen, both);
            }
            // Letters `y` has no edge for lead it nowhere, while `x` still accepts something.
            let lx = tr.bdd.and(lx, tr.care);
            if tr.bdd.diff(lx, seen) != FALSE {
                return false;
            }
        }
    }
    // Acyclic iff every strongly connected component is a single pair without a self-loop.
    let ids: Vec<usize> = (0..pairs.len()).collect();
    let comps = tarjan(&ids, |v| next[v].clone());
    comps
        .iter()
        .all(|c| c.len() == 1 && !next[c[0]].contains(&c[0]))
}

/// `L(t) ⊆ L(u_1) ∪ … ∪ L(u_k)` for blocks of the deterministic region, as decided so far.
type UnionCache = FxHashMap<(usize, Vec<usize>), bool>;

/// Product tuples one lockstep check ([`lockstep_covered`]) may explore before it answers no.
const LOCKSTEP_LIMIT: usize = 4_096;

/// The **eager guess**: sends the letters of an edge `b –σ→ p` of the initial component to
/// another state `p'` of it where `L(p') ⊆ L(p)` and every word of `p` that `p'` lacks is
/// accepted by one of `b`'s own jumps reading `σ` first. A state that remembers a disjunct
/// only a guess can make good (`G c ∨ (a U (b ∧ G c))` after `a U (b ∧ G c)` reads `a ∧ b ∧ c`)
/// gives way to the state without it, and drops out when nothing enters it any more.
///
/// Both conditions are shown in lockstep ([`lockstep_covered`]): every accepting run of the
/// one side is matched at the same step by the other side or by a jump of `b`'s, so no state's
/// language changes (soundness by induction on the new runs' steps in the initial component,
/// completeness on the old runs', where the match at the same step keeps the induction going).
/// Candidates for `p'` are `b` itself and `b`'s other targets in the initial component.
fn redirect_covered_edges(tr: &mut Translator, q: &mut Quotient, det: &[bool]) {
    let initial = |q: &Quotient, t: usize| t != SINK && !det[q.find(t)];
    // The argument needs runs that stay in the initial component to be rejecting.
    for b in (0..q.len()).filter(|&b| !det[b]) {
        if q.edges[b].iter().any(|e| e.1 && initial(q, e.0)) {
            return;
        }
    }
    // Inclusions tried so far: language facts (or their absence), which every redirection
    // keeps, as it keeps `L(t) ⊆ ⋃ L(u)` for deterministic blocks.
    let mut smaller: FxHashMap<(usize, usize), bool> = FxHashMap::default();
    let mut unions = UnionCache::default();
    for b in 0..q.len() {
        if det[b] || q.find(b) != b {
            continue;
        }
        let jumps: Vec<usize> = q.epsilon[b].iter().map(|&t| q.find(t)).collect();
        if jumps.is_empty() || jumps.iter().any(|&t| !det[t]) {
            continue;
        }
        // Each edge is looked at once, as it was; letters moved onto a target stay there.
        let original: Vec<(usize, Node)> = q.edges[b]
            .iter()
            .filter(|e| !e.1 && initial(q, e.0))
            .map(|e| (q.find(e.0), e.2))
            .collect();
        let mut candidates: Vec<usize> = std::iter::once(b)
            .chain(original.iter().map(|e| e.0))
            .collect();
        candidates.sort_unstable();
        candidates.dedup();
        for &(p, label) in &original {
            for &c in candidates.iter().filter(|&&c| c != p) {
                let c_in_p = match smaller.get(&(c, p)) {
                    Some(&known) => known,
                    None => {
                        let shown =
                            lockstep_covered(tr, q, det, &mut unions, (c, p), &[]) == Some(true);
                        smaller.insert((c, p), shown);
                        shown
                    }
                };
                if !c_in_p {
                    continue;
                }
                let covered = covered_letters(tr, q, det, &mut unions, (p, c), label, &jumps);
                if covered != FALSE {
                    move_letters(tr, q, b, (p, c), covered);
                    break;
                }
            }
        }
    }
}

/// Sends the `letters` of `b`'s unmarked edges into `p` to `c` instead, and records it.
fn move_letters(
    tr: &mut Translator,
    q: &mut Quotient,
    b: usize,
    (p, c): (usize, usize),
    letters: Node,
) {
    let mut edges = std::mem::take(&mut q.edges[b]);
    let into_p = |e: &(usize, bool, Node)| !e.1 && e.0 != SINK && q.find(e.0) == p;
    redirect_letters(tr, &mut edges, into_p, letters, c);
    q.edges[b] = edges;
    q.redirected.push((b, letters, c));
}

/// Splits each part `(letters, targets)` by the edges of the deterministic blocks `blocks`,
/// adding each block's target after those letters (none for the sink).
fn split_by_edges(
    tr: &mut Translator,
    q: &Quotient,
    mut parts: Vec<(Node, Vec<usize>)>,
    blocks: &[usize],
) -> Vec<(Node, Vec<usize>)> {
    for &u in blocks {
        let mut next = Vec::new();
        for (l, targets) in parts {
            let mut seen = FALSE;
            for &(tu, _, lu) in &q.edges[u] {
                tr.bdd.meter().tick();
                let both = tr.bdd.and(l, lu);
                if both == FALSE {
                    continue;
                }
                seen = tr.bdd.or(seen, both);
                let mut t = targets.clone();
                if tu != SINK {
                    t.push(q.find(tu));
                }
                next.push((both, t));
            }
            let rest = tr.bdd.diff(l, seen);
            if rest != FALSE {
                next.push((rest, targets));
            }
        }
        parts = next;
    }
    for part in parts.iter_mut() {
        part.1.sort_unstable();
        part.1.dedup();
    }
    parts
}

/// The letters `σ` of `label` for which `L(p) ⊆ L(c) ∪ ⋃ L(δ(j, σ))` over the jumps `j`,
/// shown in lockstep: `label` is split by the jumps' edges and each part checked on its own.
fn covered_letters(
    tr: &mut Translator,
    q: &Quotient,
    det: &[bool],
    unions: &mut UnionCache,
    (p, c): (usize, usize),
    label: Node,
    jumps: &[usize],
) -> Node {
    let mut covered = FALSE;
    for (l, cover) in split_by_edges(tr, q, vec![(label, Vec::new())], jumps) {
        if lockstep_covered(tr, q, det, unions, (p, c), &cover) == Some(true) {
            covered = tr.bdd.or(covered, l);
        }
    }
    covered
}

/// Whether every accepting run of `x` is matched **at the same step** by a run of `y` or of
/// one of the deterministic blocks `cover` (which proves `L(x) ⊆ L(y) ∪ ⋃ L(cover)`): on the
/// product of the runs, at each reachable tuple every jump target of `x` (or `x` itself, once
/// in the deterministic region) lies within the union of `y`'s jump targets and the cover.
/// Both sides are letter-deterministic in the initial component, so the product follows one
/// run of each; `y` entering the deterministic region joins the cover. `None` past
/// [`LOCKSTEP_LIMIT`] tuples.
fn lockstep_covered(
    tr: &mut Translator,
    q: &Quotient,
    det: &[bool],
    unions: &mut UnionCache,
    (x, y): (usize, usize),
    cover: &[usize],
) -> Option<bool> {
    // (x, y or SINK once it has left the initial component, sorted cover)
    type Tuple = (usize, usize, Vec<usize>);
    let start: Tuple = (x, y, cover.to_vec());
    let mut index: FxHashSet<Tuple> = FxHashSet::default();
    index.insert(start.clone());
    let mut stack: Vec<Tuple> = vec![start];
    while let Some((x, y, cover)) = stack.pop() {
        // The targets a run of `x` may be matched by, all in the deterministic region.
        let mut us = cover.clone();
        if y != SINK {
            for &u in &q.epsilon[y] {
                let u = q.find(u);
                if !det[u] {
                    return Some(false);
                }
                us.push(u);
            }
        }
        us.sort_unstable();
        us.dedup();
        let mut within = |tr: &mut Translator, t: usize| {
            us.contains(&t)
                || (!us.is_empty()
                    && *unions
                        .entry((t, us.clone()))
                        .or_insert_with(|| included_in_union(tr, q, t, &us) == Some(true)))
        };
        if det[x] {
            if !within(tr, x) {
                return Some(false);
            }
            continue;
        }
        for &t in &q.epsilon[x] {
            let t = q.find(t);
            if !det[t] || !within(tr, t) {
                return Some(false);
            }
        }
        // One step: split `x`'s letters by `y`'s edges and the cover's.
        for &(tx, _, lx) in &q.edges[x] {
            let tx = q.find(tx);
            if tx == SINK {
                continue;
            }
            let lx = tr.bdd.and(lx, tr.care);
            let y_moves: Vec<(Node, usize)> = if y == SINK {
                vec![(lx, SINK)]
            } else {
                let mut moves = Vec::new();
                let mut seen = FALSE;
                for &(ty, _, ly) in &q.edges[y] {
                    tr.bdd.meter().tick();
                    let both = tr.bdd.and(lx, ly);
                    if both != FALSE {
                        seen = tr.bdd.or(seen, both);
                        moves.push((both, if ty == SINK { SINK } else { q.find(ty) }));
                    }
                }
                let rest = tr.bdd.diff(lx, seen);
                if rest != FALSE {
                    moves.push((rest, SINK));
                }
                moves
            };
            for (ly, ty) in y_moves {
                let first = if ty != SINK && det[ty] {
                    vec![ty]
                } else {
                    Vec::new()
                };
                let parts = split_by_edges(tr, q, vec![(ly, first)], &cover);
                let ny = if ty != SINK && !det[ty] { ty } else { SINK };
                for (_, c) in parts {
                    let tuple = (tx, ny, c);
                    if index.insert(tuple.clone()) {
                        if index.len() > LOCKSTEP_LIMIT {
                            return None;
                        }
                        stack.push(tuple);
                    }
                }
            }
        }
    }
    Some(true)
}

/// Product pairs one postponement check may explore before it keeps the jump.
const WAIT_LIMIT: usize = 4_096;

/// Exact `L(x) ⊆ L(u_1) ∪ … ∪ L(u_k)` for blocks of the deterministic region, on the product
/// of their runs: it fails iff a reachable cycle takes `x`'s mark and none of the `u_i`'s, or
/// every `u_i` is in the sink while `x` is live. `None` past [`PAIR_LIMIT`] tuples.
fn included_in_union(tr: &mut Translator, q: &Quotient, x: usize, us: &[usize]) -> Option<bool> {
    let start: Vec<usize> = std::iter::once(x).chain(us.iter().copied()).collect();
    let mut index: FxHashMap<Vec<usize>, usize> = FxHashMap::default();
    index.insert(start.clone(), 0);
    let mut tuples: Vec<Vec<usize>> = vec![start];
    // (to, x's mark) along the edges that take no `u_i`'s mark: where a bad cycle must lie.
    let mut unmarked: Vec<Vec<(usize, bool)>> = Vec::new();
    let mut i = 0;
    while i < tuples.len() {
        let tuple = tuples[i].clone();
        unmarked.push(Vec::new());
        if tuple[1..].iter().all(|&u| u == SINK) {
            // Every block is live: `x` accepts some word that no `u_i` does.
            return Some(false);
        }
        for &(tx, mx, lx) in &q.edges[tuple[0]] {
            let tx = q.find(tx);
            if tx == SINK {
                continue;
            }
            // (letters, targets so far, some u_i marked)
            let mut partial: Vec<(Node, Vec<usize>, bool)> = vec![(lx, vec![tx], false)];
            for &u in &tuple[1..] {
                let mut next = Vec::new();
                for (l, targets, marked) in partial {
                    tr.bdd.meter().tick();
                    let mut seen = FALSE;
                    if u != SINK {
                        for &(tu, mu, lu) in &q.edges[u] {
                            let both = tr.bdd.and(l, lu);
                            if both == FALSE {
                                continue;
                            }
                            seen = tr.bdd.or(seen, both);
                            let mut t = targets.clone();
                            t.push(q.find(tu));
                            next.push((both, t, marked || mu));
                        }
                    }
                    let l = tr.bdd.and(l, tr.care);
                    let rest = tr.bdd.diff(l, seen);
                    if rest != FALSE {
                        let mut t = targets;
                        t.push(SINK);
                        next.push((rest, t, marked));
                    }
                }
                partial = next;
            }
            for (_, targets, marked) in partial {
                let j = match index.get(&targets) {
                    Some(&j) => j,
                    None => {
                        if tuples.len() >= PAIR_LIMIT {
                            return None;
                        }
                        index.insert(targets.clone(), tuples.len());
                        tuples.push(targets);
                        tuples.len() - 1
                    }
                };
                if !marked {
                    unmarked[i].push((j, mx));
                }
            }
        }
        i += 1;
    }
    Some(!marked_cycle(&unmarked))
}

/// Exact `L(a) ⊆ L(b)` for any block `a` and a block `b` of the deterministic region, on the
/// product of `a`'s runs (ε-jumps included) with `b`'s one run: inclusion fails iff a reachable
/// cycle takes `a`'s mark and never `b`'s, or `b` falls into the sink while `a` is live.
/// `None` past [`PAIR_LIMIT`] pairs.
fn included_in_deterministic(
    tr: &mut Translator,
    q: &Quotient,
    det: &[bool],
    a: usize,
    b: usize,
) -> Option<bool> {
    let mut index: FxHashMap<(usize, usize), usize> = FxHashMap::default();
    let mut pairs: Vec<(usize, usize)> = vec![(a, b)];
    index.insert((a, b), 0);
    // (to, a's mark) along the edges that avoid b's mark: where a cycle must lie. Every edge
    // counts for reachability, which the exploration itself covers.
    let mut unmarked: Vec<Vec<(usize, bool)>> = vec![Vec::new()];
    let mut i = 0;
    while i < pairs.len() {
        let (x, y) = pairs[i];
        tr.bdd.meter().tick();
        // (x', y', a's mark, b's mark)
        let mut moves: Vec<(usize, usize, bool, bool)> = Vec::new();
        for &t in &q.epsilon[x] {
            moves.push((q.find(t), y, false, false));
        }
        for &(tx, mx, lx) in &q.edges[x] {
            let tx = q.find(tx);
            if tx == SINK {
                continue;
            }
            for &(ty, my, ly) in &q.edges[y] {
                if tr.bdd.and(lx, ly) == FALSE {
                    continue;
                }
                let ty = q.find(ty);
                if ty == SINK {
                    // Every block is live: `a` accepts some word here that `b` rejects.
                    return Some(false);
                }
                moves.push((tx, ty, mx, my));
            }
        }
        for (tx, ty, mx, my) in moves {
            if !det[ty] {
                return None;
            }
            let j = match index.get(&(tx, ty)) {
                Some(&j) => j,
                None => {
                    if pairs.len() >= PAIR_LIMIT {
                        return None;
                    }
                    index.insert((tx, ty), pairs.len());
                    pairs.push((tx, ty));
                    unmarked.push(Vec::new());
                    pairs.len() - 1
                }
            };
            if !my {
                unmarked[i].push((j, mx));
            }
        }
        i += 1;
    }
    Some(!marked_cycle(&unmarked))
}

/// Whether some cycle of the graph `edges` (`(to, marked)` per node) takes a marked edge.
fn marked_cycle(edges: &[Vec<(usize, bool)>]) -> bool {
    let ids: Vec<usize> = (0..edges.len()).collect();
    let comps = tarjan(&ids, |v| edges[v].iter().map(|e| e.0).collect());
    let mut comp = vec![0; edges.len()];
    for (ci, c) in comps.iter().enumerate() {
        for &v in c {
            comp[v] = ci;
        }
    }
    (0..edges.len()).any(|v| edges[v].iter().any(|&(t, m)| m && comp[t] == comp[v]))
}

/// Bisimulation up to language on the blocks outside the deterministic region: targets inside
/// it count by language class, ε-jumps as the set of their classes. Each class of the result
/// merges into its first block.
fn merge_nondeterministic(tr: &mut Translator, q: &mut Quotient, det: &[bool], classes: &[usize]) {
    let n = q.len();
    let ids: Vec<usize> = (0..n).filter(|&b| !det[b] && q.find(b) == b).collect();
    if ids.len() < 2 {
        return;
    }
    // Keys: nondeterministic blocks by their current partition block, deterministic ones by
    // language class (offset past any block number), the sink apart.
    let mut part: Vec<usize> = vec![0; n];
    let key = |part: &[usize], t: usize| -> usize {
        if t == SINK {
            SINK
        } else if det[t] {
            n + classes[t]
        } else {
            part[t]
        }
    };
    let mut count = 1;
    type Signature = (Vec<(usize, bool, Node)>, Vec<usize>, usize);
    loop {
        let mut sigs: FxHashMap<Signature, usize> = FxHashMap::default();
        let mut next = part.clone();
        for &b in &ids {
            tr.bdd.meter().tick();
            let mut sig: Vec<(usize, bool, Node)> = Vec::new();
            for &(t, m, l) in &q.edges[b] {
                add_edge(tr, &mut sig, (key(&part, q.find(t)), m, l));
            }
            sig.sort_unstable();
            let mut eps: Vec<usize> = q.epsilon[b]
                .iter()
                .map(|&t| key(&part, q.find(t)))
                .collect();
            eps.sort_unstable();
            eps.dedup();
            let len = sigs.len();
            next[b] = *sigs.entry((sig, eps, part[b])).or_insert(len);
        }
        let new_count = sigs.len();
        part = next;
        if new_count == count {
            break;
        }
        count = new_count;
    }
    let mut first: FxHashMap<usize, usize> = FxHashMap::default();
    for &b in &ids {
        let p = *first.entry(part[b]).or_insert(b);
        if p != b {
            q.alias[b] = p;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formula::Arena;
    use crate::ldba::Limits;
    use proto::Proposition;

    /// A translator over one atom `a`, and the labels `a` and `!a`.
    fn one_atom() -> (Translator, Node, Node) {
        let mut arena = Arena::new();
        arena.atom_id(&Proposition::atom("a"));
        let mut tr = Translator::new(arena, Limits::default());
        let a = tr.bdd.var(0);
        let not_a = tr.bdd.not(a);
        (tr, a, not_a)
    }

    /// The cycle that breaks a plain quotient by language: `p –a→ q` unmarked, `q –a→ p`
    /// marked. Both accept `a^ω`, but sending `q`'s incoming edge to `p` would leave `p` an
    /// unmarked self-loop accepting nothing. Neither pass may merge them.
    #[test]
    fn equivalent_states_on_one_cycle_stay_apart() {
        let (mut tr, a, not_a) = one_atom();
        let mut q = Quotient::new(
            vec![
                vec![(1, false, a), (SINK, false, not_a)],
                vec![(0, true, a), (SINK, false, not_a)],
            ],
            vec![Vec::new(), Vec::new()],
        );
        assert_eq!(compare(&mut tr, &q, 0, 1), Some((true, true)));
        reduce(&mut tr, &mut q);
        assert_ne!(q.find(0), q.find(1));
    }

    /// `q –a→ p` with `p` the `G a` loop: the same language, `q` unreachable from `p`, so `q`
    /// is merged into `p`; an unequal state (`G F a`) is not.
    #[test]
    fn equivalent_states_in_other_sccs_merge() {
        let (mut tr, a, not_a) = one_atom();
        let mut q = Quotient::new(
            vec![
                vec![(0, true, a), (SINK, false, not_a)],
                vec![(0, false, a), (SINK, false, not_a)],
                vec![(2, true, a), (2, false, not_a)],
            ],
            vec![Vec::new(); 3],
        );
        reduce(&mut tr, &mut q);
        assert_eq!(q.find(1), 0);
        assert_eq!(q.find(2), 2);
    }

    /// Inclusion both ways, decided on the product: `G a` ⊆ `G F a` and not the converse.
    #[test]
    fn exact_inclusion_on_the_product() {
        let (mut tr, a, not_a) = one_atom();
        let q = Quotient::new(
            vec![
                // 0: G a
                vec![(0, true, a), (SINK, false, not_a)],
                // 1: G F a
                vec![(1, true, a), (1, false, not_a)],
                // 2 (with 3): marked only on an `a` right after an `a`, so it accepts the
                // words with infinitely many `a a`: inside G F a, not equal to it.
                vec![(2, true, a), (3, false, not_a)],
                vec![(2, false, a), (3, false, not_a)],
            ],
            vec![Vec::new(); 4],
        );
        assert_eq!(compare(&mut tr, &q, 0, 1), Some((true, false)));
        assert_eq!(compare(&mut tr, &q, 1, 0), Some((false, true)));
        assert_eq!(compare(&mut tr, &q, 2, 1), Some((true, false)));
        assert_eq!(compare(&mut tr, &q, 0, 2), Some((true, false)));
    }

    /// A jump into `G a` next to a jump into `G F a` adds nothing: it is pruned.
    #[test]
    fn jumps_into_included_languages_are_pruned() {
        let (mut tr, a, not_a) = one_atom();
        let any = tr.bdd.or(a, not_a);
        let mut q = Quotient::new(
            vec![
                vec![(0, false, any)],
                vec![(1, true, a), (SINK, false, not_a)],
                vec![(2, true, a), (2, false, not_a)],
            ],
            vec![vec![1, 2], Vec::new(), Vec::new()],
        );
        reduce(&mut tr, &mut q);
        assert_eq!(q.epsilon[0], vec![2]);
    }

    /// `b –a→ b` that jumps into the `G a` check accepts `a^ω` only: exactly its target's
    /// language, so it becomes the target. `c`, looping on every letter before the same jump
    /// (`F G a`), accepts more and stays.
    #[test]
    fn a_state_equal_to_its_jump_target_becomes_it() {
        let (mut tr, a, not_a) = one_atom();
        let any = tr.bdd.or(a, not_a);
        let mut q = Quotient::new(
            vec![
                vec![(0, false, a), (SINK, false, not_a)],
                vec![(1, false, any)],
                vec![(2, true, a), (SINK, false, not_a)],
            ],
            vec![vec![2], vec![2], Vec::new()],
        );
        reduce(&mut tr, &mut q);
        assert_eq!(q.find(0), 2);
        assert_eq!(q.find(1), 1);
    }

    /// Two nondeterministic states that differ only in jumping to different but equivalent
    /// accepting states are merged; a third jumping to another language is not.
    #[test]
    fn bisimulation_up_to_language_merges_guesses() {
        let (mut tr, a, not_a) = one_atom();
        let any = tr.bdd.or(a, not_a);
        let mut q = Quotient::new(
            vec![
                vec![(0, false, any)],
                vec![(1, false, any)],
                vec![(2, false, any)],
                // 3 and 4: G a, one of them through a transient first step; 5: G F a.
                vec![(3, true, a), (SINK, false, not_a)],
                vec![(3, false, a), (SINK, false, not_a)],
                vec![(5, true, a), (5, false, not_a)],
            ],
            vec![
                vec![3],
                vec![4],
                vec![5],
                Vec::new(),
                Vec::new(),
                Vec::new(),
            ],
        );
        reduce(&mut tr, &mut q);
        assert_eq!(q.find(0), q.find(1));
        assert_ne!(q.find(0), q.find(2));
    }

    /// `0 –·→ 1`, `1` looping on every letter; `0` jumps into `X G a` (2, then 3), `1` into
    /// `G a` (3). Reading the letter first and jumping from `1` accepts the same words, so
    /// `0`'s jump goes (and with it the state it alone entered); `1`'s, which could only wait
    /// for itself forever, stays.
    #[test]
    fn a_jump_that_can_wait_for_a_later_one_is_dropped() {
        let (mut tr, a, not_a) = one_atom();
        let any = tr.bdd.or(a, not_a);
        let mut q = Quotient::new(
            vec![
                vec![(1, false, any)],
                vec![(1, false, any)],
                vec![(3, false, any)],
                vec![(3, true, a), (SINK, false, not_a)],
            ],
            vec![vec![2], vec![3], Vec::new(), Vec::new()],
        );
        reduce(&mut tr, &mut q);
        assert!(q.epsilon[0].is_empty());
        assert_eq!(q.epsilon[1], vec![3]);
    }

    /// A later jump that accepts less does not replace an earlier one: `0`'s jump into
    /// `G F a` stays beside `1`'s into `G a`, and so does a jump on a cycle (`F G a`'s).
    #[test]
    fn jumps_that_cannot_wait_stay() {
        let (mut tr, a, not_a) = one_atom();
        let any = tr.bdd.or(a, not_a);
        let mut q = Quotient::new(
            vec![
                vec![(1, false, any)],
                vec![(1, false, any)],
                vec![(2, true, a), (2, false, not_a)],
                vec![(3, true, a), (SINK, false, not_a)],
                vec![(4, false, any)],
            ],
            vec![vec![2], vec![3], Vec::new(), Vec::new(), vec![3]],
        );
        reduce(&mut tr, &mut q);
        assert_eq!(q.epsilon[0], vec![2]);
        assert_eq!(q.epsilon[4], vec![3]);
    }

    /// Inclusion in a union, decided on the product of all runs: every word has infinitely
    /// many `a` or infinitely many `!a` (`G F a` ∪ `G F !a`), but `G a` ∪ `G !a` misses most
    /// of `G F a`.
    #[test]
    fn inclusion_in_a_union_on_the_product() {
        let (mut tr, a, not_a) = one_atom();
        let any = tr.bdd.or(a, not_a);
        let q = Quotient::new(
            vec![
                // 0: G a; 1: G !a; 2: G F a; 3: true^ω (every word)
                vec![(0, true, a), (SINK, false, not_a)],
                vec![(1, true, not_a), (SINK, false, a)],
                vec![(2, true, a), (2, false, not_a)],
                vec![(3, true, any)],
                // 4: G F !a
                vec![(4, true, not_a), (4, false, a)],
            ],
            vec![Vec::new(); 5],
        );
        assert_eq!(included_in_union(&mut tr, &q, 2, &[0, 1]), Some(false));
        assert_eq!(included_in_union(&mut tr, &q, 3, &[2, 4]), Some(true));
        assert_eq!(included_in_union(&mut tr, &q, 3, &[0, 1]), Some(false));
        assert_eq!(included_in_union(&mut tr, &q, 0, &[1, 2]), Some(true));
        assert_eq!(included_in_union(&mut tr, &q, 0, &[1, 4]), Some(false));
    }
    /// `a U (b ∧ G c)` as the initial component builds it: `0` is the formula, `3` is
    /// `G c ∨ a U (b ∧ G c)`, entered on `a ∧ b ∧ c`; `1` is the jump `G c ∧ (a U b)`, `2` is
    /// `G c`. `3`'s extra disjunct is what `0`'s jump accepts after that letter, so the letter
    /// goes back to `0` and `3` drops out; `3`'s own loop goes to `0` too (its jump into `G c`
    /// covers the difference), and no other edge moves. With a jump that does not accept `G c`,
    /// `0`'s edge stays.
    #[test]
    fn a_disjunct_the_jump_covers_is_not_remembered() {
        let mut arena = Arena::new();
        for name in ["a", "b", "c"] {
            arena.atom_id(&Proposition::atom(name));
        }
        let mut tr = Translator::new(arena, Limits::default());
        let (a, b, c) = (tr.bdd.var(0), tr.bdd.var(1), tr.bdd.var(2));
        let (not_a, not_b, not_c) = (tr.bdd.not(a), tr.bdd.not(b), tr.bdd.not(c));
        let mut and = |xs: &[Node]| tr.bdd.and_all(xs.iter().copied());
        let bc = and(&[b, c]);
        let abc = and(&[a, b, c]);
        let not_a_bc = and(&[not_a, b, c]);
        let a_not_bc = {
            let x = tr.bdd.not(bc);
            tr.bdd.and(a, x)
        };
        let a_not_b_c = tr.bdd.and_all([a, not_b, c]);
        let a_not_c = tr.bdd.and(a, not_c);
        let not_a_c = tr.bdd.and(not_a, c);
        let a_c = tr.bdd.and(a, c);
        let rest = |tr: &mut Translator, ls: &[Node]| {
            let any = tr.bdd.or_all(ls.iter().copied());
            tr.bdd.not(any)
        };
        let sink0 = rest(&mut tr, &[a_not_bc, not_a_bc, abc]);
        let sink1 = rest(&mut tr, &[a_not_b_c, bc]);
        let sink3 = rest(&mut tr, &[a_not_c, not_a_c, a_c]);
        let not_bc = tr.bdd.not(bc);
        let edges = vec![
            vec![
                (0, false, a_not_bc),
                (2, true, not_a_bc),
                (3, false, abc),
                (SINK, false, sink0),
            ],
            vec![(1, false, a_not_b_c), (2, true, bc), (SINK, false, sink1)],
            vec![(2, true, c), (SINK, false, not_c)],
            vec![
                (0, false, a_not_c),
                (2, true, not_a_c),
                (3, false, a_c),
                (SINK, false, sink3),
            ],
            // 4: G (b ∧ c), a jump that does not cover `G c`.
            vec![(4, true, bc), (SINK, false, not_bc)],
        ];
        let mut q = Quotient::new(
            edges.clone(),
            vec![vec![1], Vec::new(), Vec::new(), vec![2], Vec::new()],
        );
        reduce(&mut tr, &mut q);
        assert_eq!(q.redirected, vec![(0, abc, 0), (3, a_c, 0)]);
        let target = |q: &Quotient, tr: &Translator, letter: [bool; 3]| {
            q.edges[0]
                .iter()
                .find(|e| tr.bdd.eval(e.2, |v| letter[v as usize]))
                .map(|e| if e.0 == SINK { SINK } else { q.find(e.0) })
        };
        assert_eq!(target(&q, &tr, [true, true, true]), Some(0));
        assert_eq!(target(&q, &tr, [true, false, true]), Some(0));
        assert_eq!(target(&q, &tr, [false, true, true]), Some(2));
        assert!(!q.reachable(0).contains(&3));
        // With a jump into `G (b ∧ c)` instead, `c^ω` after `a ∧ b ∧ c` is `3`'s alone.
        let mut q = Quotient::new(
            edges,
            vec![vec![4], Vec::new(), Vec::new(), vec![2], Vec::new()],
        );
        reduce(&mut tr, &mut q);
        assert!(q.redirected.iter().all(|r| r.0 != 0), "{:?}", q.redirected);
        assert_eq!(target(&q, &tr, [true, true, true]), Some(3));
    }
}
