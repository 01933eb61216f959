//! Reach-avoid sequences from an automaton state: the paper's Appendix "Computing Paths to
//! Accepting Cycles" (Algorithm 1, after DeepLTL), with transition-based acceptance.
//!
//! A depth-first search enumerates simple paths from the state that end by closing an
//! accepting cycle. Along a path, step `i` goes from `qᵢ` to `qᵢ₊₁`:
//! - its **reach** is the label of that transition, or `EPSILON` for an ε-jump;
//! - its **avoid** collects the transitions out of `qᵢ` that lead into the rejecting sink,
//!   that regress to an earlier state of the path without closing an accepting cycle, or
//!   whose subtree yields no path. Self-loops are never avoided; other ε-jumps are ignored.
//!
//! The loop of a lasso is unrolled until it has made `k` accepting visits (`k = 2` by
//! default); finite specifications end where they reach their accepting sink. Paths whose
//! reach sets contain those of a shorter path in order are pruned as dominated.
//!
//! The search ticks the automaton's meter (see [`crate::budget`]) at every move and step, so a
//! budget bounds it where the automaton has one installed.

use proto::{BoolFormula, ReachAvoid, Sequence};
use serde::Serialize;

use crate::automaton::Ldba;
use crate::bdd::{FALSE, Node};

/// Most accepting visits an unrolled loop may be asked to make: each visit repeats the cycle,
/// so the output grows with it, and the policy reads a handful at most.
pub const MAX_LOOPS: usize = 16;
/// Most complete paths one search may be asked for.
pub const MAX_PATHS: usize = 4096;
/// Longest simple path one search may be asked to explore.
pub const MAX_DEPTH: usize = 256;

/// A [`SequenceOptions`] field outside its allowed range.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{name} must be between 1 and {max}, got {value}")]
pub struct OutOfRange {
    pub name: &'static str,
    pub value: usize,
    pub max: usize,
}

/// Knobs of the search.
#[derive(Clone, Copy, Debug)]
pub struct SequenceOptions {
    /// Accepting visits the unrolled loop must make (ignored for finite specifications).
    pub loops: usize,
    /// Stop after this many complete paths.
    pub max_paths: usize,
    /// Longest simple path explored.
    pub max_depth: usize,
}

impl Default for SequenceOptions {
    fn default() -> Self {
        SequenceOptions {
            loops: 2,
            max_paths: 256,
            max_depth: 64,
        }
    }
}

impl SequenceOptions {
    /// Checks every field against its maximum ([`MAX_LOOPS`], [`MAX_PATHS`], [`MAX_DEPTH`]),
    /// so that a caller's numbers cannot make one search unbounded.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        for (name, value, max) in [
            ("loops", self.loops, MAX_LOOPS),
            ("max_paths", self.max_paths, MAX_PATHS),
            ("max_depth", self.max_depth, MAX_DEPTH),
        ] {
            if value == 0 || value > max {
                return Err(OutOfRange { name, value, max });
            }
        }
        Ok(())
    }
}

/// One transition of a path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Transition {
    /// The `edge`-th letter edge of the state.
    Letter { edge: usize },
    /// An ε-jump to `to`.
    Epsilon { to: usize },
}

/// A reach-avoid sequence together with the automaton path it follows.
#[derive(Clone, Debug, Serialize)]
pub struct PathSequence {
    #[serde(flatten)]
    pub sequence: Sequence,
    /// States visited: `path[i]` is where step `i` starts, so `path.len() = steps + 1`.
    pub path: Vec<usize>,
    pub transitions: Vec<Transition>,
    /// Step index where the (unrolled) loop starts; `None` when a finite specification's
    /// path stops at its accepting sink.
    pub loop_start: Option<usize>,
    /// Accepting transitions taken by the sequence.
    pub accepting_visits: usize,
}

/// A path found by the search, before unrolling: steps from the start, and where the final
/// transition returns to.
struct Found {
    steps: Vec<(usize, Transition, Node)>,
    loop_to: usize,
}

/// All reach-avoid sequences from state `q`, dominated ones pruned, shortest first.
pub fn sequences(ldba: &mut Ldba, q: usize, opts: &SequenceOptions) -> Vec<PathSequence> {
    if q >= ldba.num_states() || ldba.is_sink(q) {
        return Vec::new();
    }
    let mut path = vec![q];
    let mut trans: Vec<(usize, Transition)> = Vec::new();
    let mut budget = opts.max_paths;
    let found = dfs(ldba, &mut path, &mut trans, opts, &mut budget);
    let mut out: Vec<PathSequence> = found.into_iter().map(|f| unroll(ldba, f, opts)).collect();
    out.sort_by_key(|s| s.sequence.len());
    out.dedup_by(|a, b| a.sequence == b.sequence);
    prune_dominated(ldba, out)
}

/// Explores from the last state of `path`; returns the paths found below it, each as the
/// suffix of steps starting at this state (avoid sets filled in on the way back up).
fn dfs(
    ldba: &mut Ldba,
    path: &mut Vec<usize>,
    trans: &mut Vec<(usize, Transition)>,
    opts: &SequenceOptions,
    budget: &mut usize,
) -> Vec<Found> {
    let q = *path.last().unwrap_or(&0);
    let depth = path.len() - 1;
    let mut local: Vec<Found> = Vec::new();
    // Avoid candidates by target; a target some other edge reaches on a path is not avoided
    // (a non-accepting edge to the path's next state is no regression).
    let mut rejected: Vec<(usize, Node)> = Vec::new();
    let mut yielding: Vec<usize> = Vec::new();
    let edges: Vec<(usize, usize, bool, Node)> = ldba.states[q]
        .edges
        .iter()
        .enumerate()
        .map(|(i, e)| (i, e.to, e.accepting, e.label))
        .collect();
    let eps: Vec<usize> = ldba.states[q].epsilon.clone();
    let moves = edges
        .into_iter()
        .map(|(i, to, acc, label)| (Transition::Letter { edge: i }, to, acc, Some(label)))
        .chain(
            eps.into_iter()
                .map(|to| (Transition::Epsilon { to }, to, false, None)),
        );
    for (t, to, accepting, label) in moves {
        if *budget == 0 {
            break;
        }
        ldba.bdd.meter().tick();
        let mut add_avoid = |_: &mut Ldba, label: Option<Node>| {
            if let Some(l) = label {
                rejected.push((to, l));
            }
        };
        if to == q {
            // A self-loop: never avoided; closes an accepting cycle on its own if marked.
            if accepting {
                *budget -= 1;
                local.push(Found {
                    steps: vec![(q, t, FALSE)],
                    loop_to: depth,
                });
            }
            continue;
        }
        if ldba.is_sink(to) {
            add_avoid(ldba, label);
            continue;
        }
        if let Some(k) = path.iter().position(|&s| s == to) {
            let closes_accepting = accepting
                || trans[k..].iter().any(|&(from, tr)| match tr {
                    Transition::Letter { edge } => ldba.states[from].edges[edge].accepting,
                    Transition::Epsilon { .. } => false,
                });
            if closes_accepting {
                *budget -= 1;
                yielding.push(to);
                local.push(Found {
                    steps: vec![(q, t, FALSE)],
                    loop_to: k,
                });
            } else {
                add_avoid(ldba, label);
            }
            continue;
        }
        if depth + 1 >= opts.max_depth {
            continue;
        }
        path.push(to);
        trans.push((q, t));
        let below = dfs(ldba, path, trans, opts, budget);
        path.pop();
        trans.pop();
        if below.is_empty() {
            add_avoid(ldba, label);
        } else {
            yielding.push(to);
        }
        for mut f in below {
            ldba.bdd
                .meter()
                .charge(size_of::<(usize, Transition, Node)>());
            f.steps.insert(0, (q, t, FALSE));
            local.push(f);
        }
    }
    let mut avoid = FALSE;
    for (to, l) in rejected {
        if !yielding.contains(&to) {
            avoid = ldba.bdd().or(avoid, l);
        }
    }
    // Every path through this state at this depth shares its avoid set.
    for f in &mut local {
        f.steps[0].2 = avoid;
    }
    local
}

/// Turns a found path into a sequence: prefix, then the loop unrolled to `k` accepting visits
/// (or no loop at all for finite specifications).
fn unroll(ldba: &mut Ldba, f: Found, opts: &SequenceOptions) -> PathSequence {
    let accepting_of = |ldba: &Ldba, from: usize, t: Transition| match t {
        Transition::Letter { edge } => ldba.states[from].edges[edge].accepting,
        Transition::Epsilon { .. } => false,
    };
    let (prefix, cycle) = f.steps.split_at(f.loop_to);
    let mut steps: Vec<(usize, Transition, Node)> = prefix.to_vec();
    let loop_start;
    if ldba.finite {
        loop_start = None;
    } else {
        loop_start = Some(steps.len());
        let mut visits = 0;
        'unroll: loop {
            for &s in cycle {
                ldba.bdd
                    .meter()
                    .charge(size_of::<(usize, Transition, Node)>());
                steps.push(s);
                if accepting_of(ldba, s.0, s.1) {
                    visits += 1;
                    if visits >= opts.loops.max(1) {
                        break 'unroll;
                    }
                }
            }
        }
    }
    let mut path = Vec::with_capacity(steps.len() + 1);
    let mut transitions = Vec::with_capacity(steps.len());
    let mut ra = Vec::with_capacity(steps.len());
    let mut accepting_visits = 0;
    for &(from, t, avoid) in &steps {
        path.push(from);
        transitions.push(t);
        let reach = match t {
            Transition::Letter { edge } => {
                let e = &ldba.states[from].edges[edge];
                accepting_visits += usize::from(e.accepting);
                e.formula.clone()
            }
            Transition::Epsilon { .. } => BoolFormula::Epsilon,
        };
        let avoid = ldba.formula_of(avoid);
        ra.push(ReachAvoid { reach, avoid });
    }
    let end = match steps.last() {
        Some(&(from, Transition::Letter { edge }, _)) => ldba.states[from].edges[edge].to,
        Some(&(_, Transition::Epsilon { to }, _)) => to,
        None => f.steps.first().map_or(0, |s| s.0),
    };
    path.push(end);
    PathSequence {
        sequence: Sequence::new(ra),
        path,
        transitions,
        loop_start,
        accepting_visits,
    }
}

/// The assignments of one reach, with ε apart.
#[derive(Clone, Copy, PartialEq, Eq)]
enum ReachSet {
    Epsilon,
    Letters(Node),
}

fn reach_sets(ldba: &mut Ldba, s: &PathSequence) -> Vec<ReachSet> {
    s.transitions
        .iter()
        .zip(&s.path)
        .map(|(&t, &from)| match t {
            Transition::Letter { edge } => {
                let l = ldba.states[from].edges[edge].label;
                ReachSet::Letters(ldba.allowed_label(l))
            }
            Transition::Epsilon { .. } => ReachSet::Epsilon,
        })
        .collect()
}

/// Drops every sequence that contains a shorter one: the shorter one's reach sets, in order,
/// are each a subset of a later-matched reach set of the longer one (DeepLTL's pruning).
fn prune_dominated(ldba: &mut Ldba, seqs: Vec<PathSequence>) -> Vec<PathSequence> {
    let sets: Vec<Vec<ReachSet>> = seqs.iter().map(|s| reach_sets(ldba, s)).collect();
    let mut keep = vec![true; seqs.len()];
    for i in 0..seqs.len() {
        for j in 0..seqs.len() {
            ldba.bdd.meter().tick();
            if i == j || !keep[j] || sets[j].len() >= sets[i].len() {
                continue;
            }
            if contained(ldba, &sets[j], &sets[i]) {
                keep[i] = false;
                break;
            }
        }
    }
    seqs.into_iter()
        .zip(keep)
        .filter_map(|(s, k)| k.then_some(s))
        .collect()
}

/// Whether `short` embeds into `long` in order, each step a subset of its match.
fn contained(ldba: &mut Ldba, short: &[ReachSet], long: &[ReachSet]) -> bool {
    let mut j = 0;
    for s in short {
        loop {
            if j >= long.len() {
                return false;
            }
            let ok = match (s, &long[j]) {
                (ReachSet::Epsilon, ReachSet::Epsilon) => true,
                (ReachSet::Letters(a), ReachSet::Letters(b)) => ldba.bdd().implies(*a, *b),
                _ => false,
            };
            j += 1;
            if ok {
                break;
            }
        }
    }
    true
}
