//! The finished LDBA: explicit states and edges, rejecting sink, SCC facts, and stepping.
//!
//! [`translate`] runs the construction of [`crate::ldba`] and then cleans the result up:
//! - states that cannot reach an accepting cycle are merged into one rejecting **sink**, the
//!   target of every assignment no other edge takes;
//! - bisimilar states are merged (same labels to the same classes with the same marks), which
//!   preserves the language and limit-determinism;
//! - states are numbered breadth-first from the initial state, the sink last;
//! - edge labels get small Boolean formulae ([`crate::minimize`]).

use std::collections::VecDeque;

use proto::{BoolFormula, Ltl, ParseError, Proposition};
use rustc_hash::FxHashMap;

use crate::bdd::{Bdd, FALSE, MEMO_BYTES, Node, TRUE};
use crate::budget::{Exceeded, Meter, metered};
use crate::constraints::{Constraint, care_set};
use crate::formula::Arena;
use crate::graph::tarjan;
use crate::ldba::{Limits, Raw, StateKey, TranslateError, Translator};
use crate::minimize::minimize;
use crate::reduce::add_edge;

/// Options of one translation.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// What the environment can produce.
    pub constraints: Vec<Constraint>,
    pub limits: Limits,
    /// The time, memory and cancellation the translation runs under (default: unlimited).
    pub meter: Meter,
    /// Translate the formula as written, without the rewrites of [`crate::simplify`], of the
    /// formula or of the states (for comparison; the default simplifies).
    pub unsimplified: bool,
    /// Stop at the bisimulation quotient, without the language-equivalence merges of
    /// [`crate::reduce`] (for comparison; the default reduces).
    pub unreduced: bool,
    /// Translate obligation formulae by the general construction too, not as deterministic
    /// weak automata (for comparison; the default builds them weak).
    pub no_weak: bool,
    /// Whether `F θ` (θ not co-safety) may be started by an ε-jump in the initial component
    /// instead of eagerly by the after-function ([`Member`]; the default keeps the smaller).
    pub lazy: Member,
    /// Whether a disjunction may be translated disjunct by disjunct, entered by an ε-jump
    /// into each ([`Translator::build_split`]; the default keeps the smaller).
    pub split: Member,
    /// Whether initial-component states whose residual is a disjunction may jump into its
    /// clauses instead of tracking them together (`Translator::split_states`; the default
    /// keeps the smaller).
    pub split_states: Member,
}

/// The portfolio's choice for a member that adds ε-jumps to save states: the lazy start
/// (the eager initial component tracks every attempt of `θ` in `F θ` started so far in one
/// state, the lazy one waits and offers an ε-jump that starts `θ` now: one attempt per run, no
/// subsets) and the split (the eager one tracks a disjunction's disjuncts together, the split
/// one jumps into one of them, at the start or, splitting states, at every step).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Member {
    /// Build both and keep the member's automaton where it has fewer states.
    #[default]
    Smaller,
    /// Without the member (the construction as in the papers).
    Never,
    /// The member's automaton wherever the formula has its shape (to test and compare it).
    Always,
}

impl Options {
    /// At most one of the formula's propositions true at once.
    pub fn exclusive() -> Self {
        Options {
            constraints: vec![Constraint::Exclusive(Vec::new())],
            ..Options::default()
        }
    }
}

/// Everything that can go wrong between a formula text and an automaton.
#[derive(Clone, Debug, thiserror::Error)]
pub enum Error {
    #[error("{0}")]
    Parse(#[from] ParseError),
    #[error("translation failed: {0}")]
    Translate(#[from] TranslateError),
    #[error("invalid alphabet constraint: {0}")]
    Constraint(String),
    #[error("translation {0}")]
    Budget(#[source] Exceeded),
}

pub use proto::automaton::Component;

/// A letter-edge. Within the alphabet, the labels of a state's edges partition it.
#[derive(Clone, Debug)]
pub struct Edge {
    pub to: usize,
    /// The assignments that take this edge, as a BDD over [`Ldba::atoms`].
    pub label: Node,
    /// The same set as a small formula (impossible assignments as don't-cares).
    pub formula: BoolFormula,
    /// Whether the edge carries the Büchi mark.
    pub accepting: bool,
}

#[derive(Clone, Debug)]
pub struct State {
    pub edges: Vec<Edge>,
    /// ε-jump targets.
    pub epsilon: Vec<usize>,
    pub component: Component,
    /// What the state still has to satisfy, for people.
    pub description: String,
    /// Index of the state's strongly connected component (letters and ε).
    pub scc: usize,
    /// Whether the state's SCC contains an accepting edge (so it is on an accepting cycle).
    pub accepting_scc: bool,
}

/// The outcome of reading one assignment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Step {
    pub next: usize,
    /// Whether the transition carries the Büchi mark.
    pub accepting: bool,
    /// Whether the transition enters the rejecting sink.
    pub sink: bool,
}

/// An assignment outside the declared alphabet.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the assignment violates the automaton's alphabet constraints")]
pub struct OutsideAlphabet;

/// A limit-deterministic Büchi automaton with transition-based acceptance.
#[derive(Clone)]
pub struct Ldba {
    /// The formula as given.
    pub formula: String,
    /// The propositions, indexed by atom number (HOA's AP list).
    pub atoms: Vec<Proposition>,
    pub initial: usize,
    pub states: Vec<State>,
    /// The rejecting sink, numbered last, if any assignment leads there.
    pub sink: Option<usize>,
    /// A finite specification: one accepting SCC, a single bottom state all of whose edges
    /// accept. Episodes end at the first accepting transition.
    pub finite: bool,
    /// The constraints the automaton was built under.
    pub constraints: Vec<Constraint>,
    /// Whether the portfolio produced it without any ε-jump.
    pub deterministic: bool,
    pub(crate) bdd: Bdd,
    /// The allowed assignments.
    pub(crate) care: Node,
    /// Minimised formulae by label, since sequences reuse the same sets over and over.
    pub(crate) formulas: FxHashMap<Node, BoolFormula>,
    /// Bytes the construction charged to its meter: its working memory, estimated.
    pub construction_bytes: usize,
}

impl Ldba {
    pub fn num_states(&self) -> usize {
        self.states.len()
    }

    /// States excluding the rejecting sink: the count Owl and Rabinizer print, since their
    /// automata leave the sink implicit.
    pub fn num_live_states(&self) -> usize {
        self.states.len() - usize::from(self.sink.is_some())
    }

    /// Letter-edges excluding those into the sink.
    pub fn num_live_edges(&self) -> usize {
        self.states
            .iter()
            .flat_map(|s| s.edges.iter())
            .filter(|e| Some(e.to) != self.sink)
            .count()
    }

    pub fn num_epsilon(&self) -> usize {
        self.states.iter().map(|s| s.epsilon.len()).sum()
    }

    /// The atom number of a proposition.
    pub fn atom_index(&self, p: &Proposition) -> Option<usize> {
        self.atoms.iter().position(|a| a == p)
    }

    /// Whether an assignment (truth of each atom) is one the environment can produce.
    pub fn allowed(&self, truth: &[bool]) -> bool {
        self.bdd.eval(self.care, |v| {
            truth.get(v as usize).copied().unwrap_or(false)
        })
    }

    /// Whether an edge's label holds under an assignment.
    pub fn label_holds(&self, edge: &Edge, truth: &[bool]) -> bool {
        self.bdd.eval(edge.label, |v| {
            truth.get(v as usize).copied().unwrap_or(false)
        })
    }

    /// Reads one assignment in state `q`: `truth[i]` says whether atom `i` holds.
    pub fn step(&self, q: usize, truth: &[bool]) -> Result<Step, OutsideAlphabet> {
        if !self.allowed(truth) {
            return Err(OutsideAlphabet);
        }
        for e in &self.states[q].edges {
            if self.label_holds(e, truth) {
                return Ok(Step {
                    next: e.to,
                    accepting: e.accepting,
                    sink: Some(e.to) == self.sink,
                });
            }
        }
        // Unreachable: within the alphabet a state's labels partition the assignments.
        Err(OutsideAlphabet)
    }

    /// Reads an assignment given as the set of true propositions; unknown ones are ignored.
    pub fn step_props<'a>(
        &self,
        q: usize,
        true_props: impl IntoIterator<Item = &'a Proposition>,
    ) -> Result<Step, OutsideAlphabet> {
        let mut truth = vec![false; self.atoms.len()];
        for p in true_props {
            if let Some(i) = self.atom_index(p) {
                truth[i] = true;
            }
        }
        self.step(q, &truth)
    }

    /// The ε-jumps available in state `q`.
    pub fn epsilon(&self, q: usize) -> &[usize] {
        &self.states[q].epsilon
    }

    /// Whether `q` is the rejecting sink.
    pub fn is_sink(&self, q: usize) -> bool {
        Some(q) == self.sink
    }

    /// The set of assignments of an edge label, restricted to the alphabet, as a BDD node of
    /// this automaton's manager (for exactness checks).
    pub fn allowed_label(&mut self, label: Node) -> Node {
        self.bdd.and(label, self.care)
    }

    /// The BDD manager holding the labels.
    pub fn bdd(&mut self) -> &mut Bdd {
        &mut self.bdd
    }

    /// The allowed assignments, as a BDD node.
    pub fn care(&self) -> Node {
        self.care
    }

    /// A small formula for an arbitrary set of assignments (BDD over the atoms).
    pub fn formula_of(&mut self, set: Node) -> BoolFormula {
        if let Some(f) = self.formulas.get(&set) {
            return f.clone();
        }
        let f = minimize(&mut self.bdd, set, self.care, &self.atoms);
        self.bdd.meter().charge(MEMO_BYTES + formula_bytes(&f));
        self.formulas.insert(set, f.clone());
        f
    }

    /// Estimated bytes the automaton holds: states, edges, labels, descriptions and its BDD
    /// manager. What a cache of automata counts.
    pub fn heap_bytes(&self) -> usize {
        let states: usize = self
            .states
            .iter()
            .map(|s| {
                size_of::<State>()
                    + s.edges.capacity() * size_of::<Edge>()
                    + s.edges
                        .iter()
                        .map(|e| formula_bytes(&e.formula))
                        .sum::<usize>()
                    + s.epsilon.capacity() * size_of::<usize>()
                    + s.description.capacity()
            })
            .sum();
        let formulas: usize = self
            .formulas
            .values()
            .map(|f| MEMO_BYTES + formula_bytes(f))
            .sum();
        let atoms: usize = self
            .atoms
            .iter()
            .map(|p| size_of::<Proposition>() + p.name.capacity() + p.params.capacity() * 8)
            .sum();
        size_of::<Ldba>()
            + self.formula.capacity()
            + atoms
            + states
            + formulas
            + self.constraints.len() * size_of::<Constraint>()
            + self.bdd.heap_bytes()
    }

    /// Installs the meter that operations on the automaton (sequences, labels) charge;
    /// returns the previous one.
    pub fn set_meter(&mut self, meter: Meter) -> Meter {
        self.bdd.set_meter(meter)
    }
}

/// Estimated bytes a label formula holds: its nodes and their propositions.
fn formula_bytes(f: &BoolFormula) -> usize {
    f.size() * (size_of::<BoolFormula>() + 32)
}

/// Translates an LTL formula in Spot syntax.
pub fn translate(formula: &str, options: &Options) -> Result<Ldba, Error> {
    let ltl = proto::parse_ltl(formula)?;
    translate_ltl(&ltl, formula, options)
}

/// Translates a parsed formula; `text` is kept as the automaton's name. Runs under
/// `options.meter`: a spent budget is [`Error::Budget`].
pub fn translate_ltl(ltl: &Ltl, text: &str, options: &Options) -> Result<Ldba, Error> {
    metered(|| {
        let mut arena = Arena::new();
        let mut phi = arena.from_ltl(ltl, false);
        if !options.unsimplified {
            phi = crate::simplify::simplify(&mut arena, phi);
        }
        let mut tr = Translator::new(arena, options.limits);
        tr.simplify_states = !options.unsimplified;
        tr.weak = !options.no_weak;
        tr.bdd.set_meter(options.meter.clone());
        let work_before = tr.bdd.meter().work();
        let care = care_set(&mut tr.bdd, &tr.arena.atoms, &options.constraints)
            .map_err(Error::Constraint)?;
        tr.care = care;
        let raw = tr.build(phi)?;
        let mut reduced = reduce_raw(&mut tr, &raw, options);
        let mut raw = raw;
        if !options.no_weak
            && let Some(weak) = tr.weak_portfolio(phi, &raw)?
        {
            // The portfolio keeps the smaller automaton (the weak one on a tie: no ε).
            let weak_reduced = reduce_raw(&mut tr, &weak, options);
            if weak_reduced.blocks.count <= reduced.blocks.count {
                (raw, reduced) = (weak, weak_reduced);
            }
        }
        let mut lazy = false;
        if options.lazy != Member::Never
            && !raw.deterministic_by_construction
            && (raw.states.len() <= MEMBER_MAX_STATES || options.lazy == Member::Always)
            && tr.has_lazy_start(phi)
            && let Some((lazy_raw, lazy_reduced)) =
                rebuild_attempt(&mut tr, phi, &raw, work_before, options, Rebuild::Lazy)
        {
            // The lazy start is kept only where it is strictly smaller: it adds ε-jumps.
            if options.lazy == Member::Always || lazy_reduced.blocks.count < reduced.blocks.count {
                (raw, reduced) = (lazy_raw, lazy_reduced);
                lazy = true;
            }
        }
        // The splits are tried only where the automaton guesses anyway (a deterministic one
        // stays deterministic, so its policy never guesses), and kept only where strictly
        // smaller by reachable states, like the lazy start: they add ε-jumps.
        let mut size = reachable_blocks(&raw, &reduced);
        if options.split != Member::Never
            && (options.split == Member::Always || has_jumps(&reduced))
            && (raw.states.len() <= MEMBER_MAX_STATES || options.split == Member::Always)
            && let Some(clauses) = tr.disjuncts(phi)
            && let Some((split, split_reduced)) =
                split_attempt(&mut tr, phi, &clauses, &raw, work_before, options)
        {
            let split_size = reachable_blocks(&split, &split_reduced);
            if options.split == Member::Always || split_size < size {
                (raw, reduced, size) = (split, split_reduced, split_size);
                lazy = false;
            }
        }
        if options.split_states != Member::Never
            && (options.split_states == Member::Always
                || (has_jumps(&reduced) && raw.states.len() <= MEMBER_MAX_STATES))
            && let Some((split, split_reduced)) = rebuild_attempt(
                &mut tr,
                phi,
                &raw,
                work_before,
                options,
                Rebuild::SplitStates,
            )
            && (options.split_states == Member::Always
                || reachable_blocks(&split, &split_reduced) < size)
        {
            (raw, reduced) = (split, split_reduced);
            lazy = false;
        }
        // `finish` reads lazy states back in the lazy convention.
        tr.lazy = lazy;
        Ok(finish(&mut tr, raw, reduced, text, options))
    })
    .map_err(Error::Budget)?
}

/// The portfolio's members that build `phi` again with a construction flag set.
#[derive(Clone, Copy)]
enum Rebuild {
    /// `Translator::lazy`: every `F θ` (θ not co-safety) started by an ε-jump, with a quarter
    /// of the eager build's work (where it wins it is the cheaper by far: it tracks no subsets
    /// of attempts).
    Lazy,
    /// `Translator::split_states`: every initial-component state whose residual is a
    /// disjunction jumping into its clauses, with the eager build's whole work allowance.
    SplitStates,
}

/// `phi` built again as `member` says, under [`capped_attempt`]'s caps; the flag is unset
/// afterwards.
fn rebuild_attempt(
    tr: &mut Translator,
    phi: crate::formula::FormulaId,
    eager: &Raw,
    work_before: u32,
    options: &Options,
    member: Rebuild,
) -> Option<(Raw, Reduced)> {
    let (choice, work_divisor) = match member {
        Rebuild::Lazy => (options.lazy, 4),
        Rebuild::SplitStates => (options.split_states, 1),
    };
    let caps = Caps {
        capped: choice != Member::Always,
        work_divisor,
    };
    let set = |tr: &mut Translator, on: bool| match member {
        Rebuild::Lazy => tr.lazy = on,
        Rebuild::SplitStates => tr.split_states = on,
    };
    set(tr, true);
    let attempt = capped_attempt(tr, eager, work_before, caps, options, |tr| tr.build(phi));
    set(tr, false);
    attempt
}

/// The portfolio's split member ([`Translator::build_split`]): `phi ≡ ⋁ clauses` built
/// clause by clause, under [`capped_attempt`]'s caps.
fn split_attempt(
    tr: &mut Translator,
    phi: crate::formula::FormulaId,
    clauses: &[crate::formula::FormulaId],
    eager: &Raw,
    work_before: u32,
    options: &Options,
) -> Option<(Raw, Reduced)> {
    let capped = options.split != Member::Always;
    // The clauses' automata cost about what the eager one did where the split wins (it saves
    // a product, not a subset construction): the eager build's work, not a quarter of it.
    let caps = Caps {
        capped,
        work_divisor: 1,
    };
    capped_attempt(tr, eager, work_before, caps, options, |tr| {
        tr.build_split(phi, clauses)
    })
}

/// How far a portfolio member may go before [`capped_attempt`] gives it up.
#[derive(Clone, Copy)]
struct Caps {
    /// Whether any cap but the request's budget applies (not for `Member::Always`).
    capped: bool,
    /// The member's share of the eager build's work: one over this.
    work_divisor: u32,
}

/// Runs `build` and reduces its automaton: a portfolio member competing with `eager`, under
/// caps that keep it from costing much more than the eager build did: fewer raw states than
/// that build (its savings are the subsets or products the eager states track, so they show
/// before the reductions, which cost most of the time and are spared otherwise), a share of its
/// work, twice its memory and half of what is left of a request's budget, so that a
/// translation that fitted still fits (without `caps.capped`, only the budget's). `None` where
/// it stopped at a cap.
fn capped_attempt(
    tr: &mut Translator,
    eager: &Raw,
    work_before: u32,
    Caps {
        capped,
        work_divisor,
    }: Caps,
    options: &Options,
    build: impl FnOnce(&mut Translator) -> Result<Raw, TranslateError>,
) -> Option<(Raw, Reduced)> {
    let outer = tr.bdd.meter().clone();
    let used = outer.used();
    let work = outer.work().saturating_sub(work_before);
    let left = outer
        .budget()
        .map_or(usize::MAX, |b| b.memory)
        .saturating_sub(used);
    let room = if capped {
        (left / 2).min(2 * used.max(1 << 20))
    } else {
        left
    };
    let mut inner = outer.clone().with_memory(used.saturating_add(room));
    if capped {
        // The member's share of the work the eager automaton took.
        inner = inner.with_work(outer.work().saturating_add((work / work_divisor).max(16)));
    }
    if let Some(deadline) = outer.deadline() {
        let now = std::time::Instant::now();
        inner = inner.with_deadline(now + deadline.saturating_duration_since(now) / 2);
    }
    let outer = tr.bdd.set_meter(inner);
    let limits = tr.limits();
    tr.set_limits(Limits {
        max_states: if capped {
            limits.max_states.min(eager.states.len())
        } else {
            limits.max_states
        },
        ..limits
    });
    let attempt = metered(|| {
        let raw = build(tr).ok()?;
        if capped && raw.states.len() >= eager.states.len() {
            return None;
        }
        let reduced = reduce_raw(tr, &raw, options);
        Some((raw, reduced))
    });
    tr.set_limits(limits);
    let spent = tr.bdd.meter().used().saturating_sub(used);
    tr.bdd.set_meter(outer);
    // What the attempt keeps in the BDD and the memos stays charged.
    tr.bdd.meter().charge(spent);
    attempt.ok().flatten()
}

/// Eager automata above this many raw states get no lazy, split or split-states attempt
/// (except with [`Member::Always`]): on the random-formula benchmark the lazy member never
/// won there, and building it doubled the slowest translation.
const MEMBER_MAX_STATES: usize = 4096;

/// The raw automaton's live part and its quotient: passes 1–3b below.
struct Reduced {
    live: Vec<bool>,
    graph: LiveGraph,
    blocks: Blocks,
}

/// Dead-state removal, sink, bisimulation quotient and language merges: the passes below, in
/// order.
fn reduce_raw(tr: &mut Translator, raw: &Raw, options: &Options) -> Reduced {
    let live = live_states(raw);
    let mut graph = live_graph(tr, raw, &live);
    let mut blocks = bisimulation_blocks(tr, &graph);
    if !options.unreduced {
        blocks = language_quotient(tr, &mut graph, &blocks);
    }
    Reduced {
        live,
        graph,
        blocks,
    }
}

/// Whether the reduced automaton keeps an ε-jump.
fn has_jumps(reduced: &Reduced) -> bool {
    reduced
        .blocks
        .rep
        .iter()
        .any(|&r| !reduced.graph.epsilon[r].is_empty())
}

/// How many states the reduced automaton has (the blocks reachable from its start): what the
/// portfolio compares, as some blocks may have lost their last entering edge to the merges.
fn reachable_blocks(raw: &Raw, reduced: &Reduced) -> usize {
    number_blocks(raw, &reduced.live, &reduced.graph, &reduced.blocks)
        .order
        .len()
}

/// Numbering and labelling of the reduced automaton: passes 4–5 below.
fn finish(tr: &mut Translator, raw: Raw, reduced: Reduced, text: &str, options: &Options) -> Ldba {
    let Reduced {
        live,
        graph,
        blocks,
    } = reduced;
    let numbering = number_blocks(&raw, &live, &graph, &blocks);
    let (mut states, formulas) = explicit_states(tr, &raw, &graph, &blocks, &numbering);
    let (comps, accepting_comps) = mark_sccs(&mut states);
    let finite = is_finite_specification(&states, &comps, &accepting_comps);

    // The operation caches only saved time during the construction: drop them, and the
    // translation's meter, before the automaton outlives it.
    let care = tr.care;
    let mut bdd = std::mem::take(&mut tr.bdd);
    let construction_bytes = bdd.set_meter(Meter::default()).used();
    bdd.clear_caches();
    Ldba {
        formula: text.to_string(),
        atoms: tr.arena.atoms.clone(),
        initial: if live[raw.initial] {
            0
        } else {
            numbering.sink.unwrap_or(0)
        },
        states,
        sink: numbering.sink,
        finite,
        constraints: options.constraints.clone(),
        deterministic: raw.deterministic_by_construction
            || raw.epsilon.iter().all(|e| e.is_empty()),
        bdd,
        care,
        formulas,
        construction_bytes,
    }
}

/// The block standing for the rejecting sink in the bisimulation quotient.
const SINK: usize = usize::MAX;

/// The raw automaton restricted to its live states, indexed by raw state.
struct LiveGraph {
    /// The live states, in raw order.
    ids: Vec<usize>,
    /// Letter-edges among live states, merged by target and mark: `(target, mark, label)`.
    edges: Vec<Vec<(usize, bool, Node)>>,
    /// The assignments that lead each live state into the sink.
    sink_label: Vec<Node>,
    /// ε-jumps among live states.
    epsilon: Vec<Vec<usize>>,
}

/// Pass 2, dead-state removal: the edges and ε-jumps among live states, and the sink's share.
fn live_graph(tr: &mut Translator, raw: &Raw, live: &[bool]) -> LiveGraph {
    let n = raw.states.len();
    let care = tr.care;
    let mut edges: Vec<Vec<(usize, bool, Node)>> = vec![Vec::new(); n];
    let mut sink_label: Vec<Node> = vec![FALSE; n];
    for i in 0..n {
        if !live[i] {
            continue;
        }
        let mut covered = FALSE;
        for e in &raw.edges[i] {
            if !live[e.to] {
                continue;
            }
            covered = tr.bdd.or(covered, e.label);
            add_edge(tr, &mut edges[i], (e.to, e.accepting, e.label));
        }
        sink_label[i] = tr.bdd.diff(care, covered);
    }
    let epsilon: Vec<Vec<usize>> = (0..n)
        .map(|i| {
            if live[i] {
                raw.epsilon[i]
                    .iter()
                    .copied()
                    .filter(|&t| live[t])
                    .collect()
            } else {
                Vec::new()
            }
        })
        .collect();
    LiveGraph {
        ids: (0..n).filter(|&i| live[i]).collect(),
        edges,
        sink_label,
        epsilon,
    }
}

/// The partition of the live states into bisimulation classes.
struct Blocks {
    /// The block of each raw state ([`SINK`] for dead ones).
    block: Vec<usize>,
    /// How many blocks there are.
    count: usize,
    /// A live raw state of each block, whose edges stand for the block's.
    rep: Vec<usize>,
}

/// Pass 3, bisimulation quotient: splits the live states by signature until no block splits.
fn bisimulation_blocks(tr: &mut Translator, graph: &LiveGraph) -> Blocks {
    let n = graph.edges.len();
    let mut block: Vec<usize> = vec![SINK; n];
    for &i in &graph.ids {
        block[i] = 0;
    }
    let mut nblocks = 1;
    // A state's signature: (block of target, mark, label) per edge, and ε-target blocks.
    type Signature = (Vec<(usize, bool, Node)>, Vec<usize>);
    loop {
        let mut sigs: FxHashMap<Signature, usize> = FxHashMap::default();
        let mut next = vec![SINK; n];
        for &i in &graph.ids {
            tr.bdd.meter().tick();
            let mut sig: Vec<(usize, bool, Node)> = Vec::new();
            for &(t, a, l) in &graph.edges[i] {
                add_edge(tr, &mut sig, (block[t], a, l));
            }
            if graph.sink_label[i] != FALSE {
                sig.push((SINK, false, graph.sink_label[i]));
            }
            sig.sort_unstable();
            let mut eps: Vec<usize> = graph.epsilon[i].iter().map(|&t| block[t]).collect();
            eps.sort_unstable();
            eps.dedup();
            // Keep the old block in the signature so blocks only ever split.
            sig.push((block[i], true, TRUE));
            let len = sigs.len();
            next[i] = *sigs.entry((sig, eps)).or_insert(len);
        }
        let count = sigs.len();
        block = next;
        if count == nblocks {
            break;
        }
        nblocks = count;
    }
    let mut rep: Vec<usize> = vec![usize::MAX; nblocks];
    for &i in &graph.ids {
        if rep[block[i]] == usize::MAX {
            rep[block[i]] = i;
        }
    }
    Blocks {
        block,
        count: nblocks,
        rep,
    }
}

/// Pass 3b, language-equivalence merges ([`crate::reduce`]) on the bisimulation quotient: the
/// coarser partition, each block standing for the representative the merges kept, and the
/// representatives' pruned ε-jumps and redirected letter edges written back into `graph`.
fn language_quotient(tr: &mut Translator, graph: &mut LiveGraph, blocks: &Blocks) -> Blocks {
    let (block, rep) = (&blocks.block, &blocks.rep);
    let mut edges: Vec<Vec<(usize, bool, Node)>> = Vec::with_capacity(blocks.count);
    let mut epsilon: Vec<Vec<usize>> = Vec::with_capacity(blocks.count);
    for &r in rep {
        let mut out: Vec<(usize, bool, Node)> = Vec::new();
        for &(t, a, l) in &graph.edges[r] {
            add_edge(tr, &mut out, (block[t], a, l));
        }
        if graph.sink_label[r] != FALSE {
            out.push((crate::reduce::SINK, false, graph.sink_label[r]));
        }
        edges.push(out);
        let mut eps: Vec<usize> = graph.epsilon[r].iter().map(|&t| block[t]).collect();
        eps.sort_unstable();
        eps.dedup();
        epsilon.push(eps);
    }
    let mut q = crate::reduce::Quotient::new(edges, epsilon);
    crate::reduce::reduce(tr, &mut q);
    // The eager guesses' redirected letters, onto the representatives' edges.
    for &(b, letters, c) in &q.redirected {
        // A deterministic state reads the letters on one edge only: the one they leave by.
        crate::reduce::redirect_letters(tr, &mut graph.edges[rep[b]], |_| true, letters, rep[c]);
    }
    // Renumber the kept blocks; write the kept jumps back into the representatives.
    let mut new_id: Vec<usize> = vec![usize::MAX; blocks.count];
    let mut new_rep: Vec<usize> = Vec::new();
    for b in 0..blocks.count {
        if q.find(b) == b {
            new_id[b] = new_rep.len();
            new_rep.push(rep[b]);
            let kept: Vec<usize> = q.epsilon[b].iter().map(|&t| q.find(t)).collect();
            graph.epsilon[rep[b]].retain(|&t| kept.contains(&q.find(block[t])));
        }
    }
    let merged: Vec<usize> = block
        .iter()
        .map(|&b| if b == SINK { SINK } else { new_id[q.find(b)] })
        .collect();
    Blocks {
        block: merged,
        count: new_rep.len(),
        rep: new_rep,
    }
}

/// The state numbers the blocks get.
struct Numbering {
    /// A live raw state of each block, whose edges stand for the block's.
    rep: Vec<usize>,
    /// The blocks reachable from the initial state, in state-number order.
    order: Vec<usize>,
    /// The state number of each block (`usize::MAX` where unreachable).
    id_of_block: Vec<usize>,
    /// The sink's number, numbered last, if any assignment leads there.
    sink: Option<usize>,
}

/// Pass 4, numbering: the blocks breadth-first from the initial state, the sink last.
fn number_blocks(raw: &Raw, live: &[bool], graph: &LiveGraph, blocks: &Blocks) -> Numbering {
    let block = &blocks.block;
    let rep = blocks.rep.clone();
    let mut order: Vec<usize> = Vec::new();
    let mut id_of_block: Vec<usize> = vec![usize::MAX; blocks.count];
    let mut queue = VecDeque::new();
    if live[raw.initial] {
        let b = block[raw.initial];
        id_of_block[b] = 0;
        order.push(b);
        queue.push_back(b);
    }
    // ε-targets first, then letter-targets in label order.
    while let Some(b) = queue.pop_front() {
        let r = rep[b];
        let mut succ: Vec<usize> = graph.epsilon[r].iter().map(|&t| block[t]).collect();
        let mut letter: Vec<(usize, Node)> = graph.edges[r]
            .iter()
            .map(|&(t, _, l)| (block[t], l))
            .collect();
        letter.sort_by_key(|&(t, l)| (l, t));
        succ.extend(letter.into_iter().map(|(t, _)| t));
        for nb in succ {
            if id_of_block[nb] == usize::MAX {
                id_of_block[nb] = order.len();
                order.push(nb);
                queue.push_back(nb);
            }
        }
    }
    let needs_sink = !live[raw.initial] || order.iter().any(|&b| graph.sink_label[rep[b]] != FALSE);
    let sink = needs_sink.then_some(order.len());
    Numbering {
        rep,
        order,
        id_of_block,
        sink,
    }
}

/// Pass 5, labelling: the explicit states, edges merged by target and mark, with small labels.
fn explicit_states(
    tr: &mut Translator,
    raw: &Raw,
    graph: &LiveGraph,
    blocks: &Blocks,
    numbering: &Numbering,
) -> (Vec<State>, FxHashMap<Node, BoolFormula>) {
    let care = tr.care;
    let (block, id_of_block, sink) = (&blocks.block, &numbering.id_of_block, numbering.sink);
    let total = numbering.order.len() + usize::from(sink.is_some());
    let mut states: Vec<State> = Vec::with_capacity(total);
    let mut formulas: FxHashMap<Node, BoolFormula> = FxHashMap::default();
    for &b in &numbering.order {
        let r = numbering.rep[b];
        let mut merged: Vec<(usize, bool, Node)> = Vec::new();
        for &(t, a, l) in &graph.edges[r] {
            add_edge(tr, &mut merged, (id_of_block[block[t]], a, l));
        }
        if let Some(s) = sink
            && graph.sink_label[r] != FALSE
        {
            merged.push((s, false, graph.sink_label[r]));
        }
        merged.sort_by_key(|&(t, a, _)| (t, a));
        let state_edges: Vec<Edge> = merged
            .into_iter()
            .map(|(to, accepting, label)| Edge {
                to,
                label,
                formula: formulas
                    .entry(label)
                    .or_insert_with(|| minimize(&mut tr.bdd, label, care, &tr.arena.atoms))
                    .clone(),
                accepting,
            })
            .collect();
        let mut eps: Vec<usize> = graph.epsilon[r]
            .iter()
            .map(|&t| id_of_block[block[t]])
            .collect();
        eps.sort_unstable();
        eps.dedup();
        let (component, description) = describe(tr, raw, r);
        tr.bdd.meter().charge(
            size_of::<State>()
                + description.len()
                + state_edges_bytes(&state_edges)
                + eps.len() * size_of::<usize>(),
        );
        states.push(State {
            edges: state_edges,
            epsilon: eps,
            component,
            description,
            scc: 0,
            accepting_scc: false,
        });
    }
    if let Some(s) = sink {
        states.push(State {
            edges: vec![Edge {
                to: s,
                label: care,
                formula: BoolFormula::True,
                accepting: false,
            }],
            epsilon: Vec::new(),
            component: Component::Sink,
            description: "false".to_string(),
            scc: 0,
            accepting_scc: false,
        });
    }
    (states, formulas)
}

/// Pass 6, SCC facts: each state's SCC and acceptance; returns the SCCs and the accepting ones.
fn mark_sccs(states: &mut [State]) -> (Vec<Vec<usize>>, Vec<usize>) {
    let ids: Vec<usize> = (0..states.len()).collect();
    let comps = tarjan(&ids, |v| {
        let s = &states[v];
        s.edges
            .iter()
            .map(|e| e.to)
            .chain(s.epsilon.iter().copied())
            .collect()
    });
    let mut accepting_comps = Vec::new();
    for (ci, comp) in comps.iter().enumerate() {
        let acc = comp.iter().any(|&v| {
            states[v]
                .edges
                .iter()
                .any(|e| e.accepting && comp.binary_search(&e.to).is_ok())
        });
        for &v in comp {
            states[v].scc = ci;
            states[v].accepting_scc = acc;
        }
        if acc {
            accepting_comps.push(ci);
        }
    }
    // An edge between SCCs is taken at most once, so its mark never decides Büchi acceptance;
    // but episodes of a finite specification end at the first accepting edge, and evaluation
    // counts accepting edges as visits. Keep marks only on edges into accepting SCCs (`X !a`
    // marked its first edge, which would have ended the episode before `!a` was read).
    let accepting_scc: Vec<bool> = states.iter().map(|s| s.accepting_scc).collect();
    let scc_of: Vec<usize> = states.iter().map(|s| s.scc).collect();
    for s in states.iter_mut() {
        for e in &mut s.edges {
            if scc_of[e.to] != s.scc && !accepting_scc[e.to] {
                e.accepting = false;
            }
        }
    }
    (comps, accepting_comps)
}

/// Pass 7, the finite-specification test (see [`Ldba::finite`]).
fn is_finite_specification(
    states: &[State],
    comps: &[Vec<usize>],
    accepting_comps: &[usize],
) -> bool {
    // DeepLTL's test (one accepting SCC, a single bottom state) plus: every edge of that state
    // accepts. Without it `G F a`, one state with an accepting and a rejecting self-loop,
    // would count as finite and its episodes would end at the first visit.
    accepting_comps.len() == 1 && {
        let comp = &comps[accepting_comps[0]];
        comp.len() == 1
            && states[comp[0]].epsilon.is_empty()
            && states[comp[0]]
                .edges
                .iter()
                .all(|e| e.to == comp[0] && e.accepting)
    }
}

fn state_edges_bytes(edges: &[Edge]) -> usize {
    edges
        .iter()
        .map(|e| size_of::<Edge>() + formula_bytes(&e.formula))
        .sum()
}

/// Pass 1, liveness: the states from which an accepting cycle is reachable (letters and ε).
fn live_states(raw: &Raw) -> Vec<bool> {
    let n = raw.states.len();
    let ids: Vec<usize> = (0..n).collect();
    let succ = |v: usize| -> Vec<usize> {
        raw.edges[v]
            .iter()
            .map(|e| e.to)
            .chain(raw.epsilon[v].iter().copied())
            .collect()
    };
    let comps = tarjan(&ids, succ);
    let mut comp_of = vec![0; n];
    for (ci, c) in comps.iter().enumerate() {
        for &v in c {
            comp_of[v] = ci;
        }
    }
    // Reverse topological order: successors' components come first.
    let mut live_comp = vec![false; comps.len()];
    for (ci, c) in comps.iter().enumerate() {
        let accepting_cycle = c.iter().any(|&v| {
            raw.edges[v]
                .iter()
                .any(|e| e.accepting && comp_of[e.to] == ci)
        });
        let reaches_live = c.iter().any(|&v| {
            raw.edges[v]
                .iter()
                .map(|e| e.to)
                .chain(raw.epsilon[v].iter().copied())
                .any(|t| comp_of[t] != ci && live_comp[comp_of[t]])
        });
        live_comp[ci] = accepting_cycle || reaches_live;
    }
    (0..n).map(|v| live_comp[comp_of[v]]).collect()
}

/// The component and a human-readable description of raw state `i`.
fn describe(tr: &mut Translator, raw: &Raw, i: usize) -> (Component, String) {
    match &raw.states[i] {
        StateKey::Initial(q) => {
            let origin = raw.origin[i].or_else(|| raw.residual[i].and_then(|r| tr.refold(r)));
            let text = match origin {
                Some(f) => tr.arena.display(f).to_string(),
                None => show_unfolded(tr, *q),
            };
            (Component::Initial, text)
        }
        StateKey::Accepting(st) => {
            let g = &tr.guesses[st.guess as usize];
            let y: Vec<String> =
                g.y.iter()
                    .map(|&f| tr.arena.display(f).to_string())
                    .collect();
            let live: Vec<String> = g
                .live
                .iter()
                .map(|&f| tr.arena.display(f).to_string())
                .collect();
            let (safety, current, index) = (st.safety, st.current, st.index);
            let mut parts = Vec::new();
            if !y.is_empty() {
                parts.push(format!("guess {{{}}}", y.join(", ")));
            }
            if safety != TRUE {
                parts.push(format!("safety {}", show_unfolded(tr, safety)));
            }
            if index == 0 {
                if current != TRUE {
                    parts.push(format!("remainder {}", show_unfolded(tr, current)));
                }
            } else {
                parts.push(format!(
                    "round {index}/{}: G({}) pending {}",
                    live.len(),
                    live[(index - 1) as usize],
                    show_unfolded(tr, current)
                ));
            }
            if parts.is_empty() {
                parts.push("true".to_string());
            }
            (Component::Accepting, parts.join("; "))
        }
    }
}

/// An unfolded state as a formula: literals are the current letter, `X …` the next step.
fn show_unfolded(tr: &mut Translator, q: Node) -> String {
    if q == TRUE {
        return "true".into();
    }
    if q == FALSE {
        return "false".into();
    }
    let (cubes, _) = tr.bdd.isop(q, q);
    let n_atoms = tr.n_atoms;
    let terms: Vec<String> = cubes
        .iter()
        .map(|c| {
            let lits: Vec<String> = c
                .iter()
                .map(|&(v, pos)| {
                    let body = if v < n_atoms {
                        tr.arena.atoms[v as usize].to_string()
                    } else {
                        match tr.next_formula(v) {
                            Some(f) => format!("X({})", tr.arena.display(f)),
                            None => format!("v{v}"),
                        }
                    };
                    if pos { body } else { format!("!{body}") }
                })
                .collect();
            if lits.is_empty() {
                "true".to_string()
            } else {
                lits.join(" & ")
            }
        })
        .collect();
    if terms.len() == 1 {
        terms[0].clone()
    } else {
        terms
            .iter()
            .map(|t| {
                if t.contains(" & ") {
                    format!("({t})")
                } else {
                    t.clone()
                }
            })
            .collect::<Vec<_>>()
            .join(" | ")
    }
}
