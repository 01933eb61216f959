//! The accepting component (SEJK16 Def. 10, EKS20 §6; the design doc's "Accepting component
//! (deterministic, built-in degeneralisation)"): the breakpoint states that check one guess,
//! the round-robin advance that places the single Büchi mark, and their letter successors.

use super::Translator;
use crate::bdd::{FALSE, MEMO_BYTES, Node, TRUE};

/// A breakpoint state of the accepting component: the deterministic check of one guess
/// (SEJK16 Def. 10, EKS20 §6), the tuple `(S, C, N[1..k], i)` of the design doc's "Accepting
/// component" (`ldba-construction.md`), in Owl's naming. Its round-robin index is the built-in
/// degeneralisation: an edge is accepting when the index wraps around.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Breakpoint {
    /// The guess 𝒢 being checked, an index into `Translator::guesses` ("Guessing G-sets").
    pub guess: u32,
    /// `S`: the af-state of the G(safety) conjunction; reaching `ff` rejects the run.
    pub safety: Node,
    /// `i`: 0 while `C` is the jump's remainder, then the round-robin index `1..=k`; wraps accept.
    pub index: u32,
    /// `C`: the remainder while `i` is 0, then the copies of obligation `i` still to be met.
    pub current: Node,
    /// `N[j]`: the pending copies of the `j`-th G(co-safety) operand, `af(N[j]) ∧ ψⱼ` each step.
    pub pending: Box<[Node]>,
}

/// One letter-edge of the accepting component, what [`Translator::acc_successors`] returns.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BreakpointEdge {
    /// The letters that take it, within the alphabet.
    pub label: Node,
    /// The successor breakpoint state.
    pub to: Breakpoint,
    /// Whether it carries the Büchi mark: the round-robin index wrapped around.
    pub accepting: bool,
}

impl Translator {
    /// The first breakpoint state of a guess, entered by its jump (design doc, "Guessing G-sets
    /// and ε-jumps", step 4): `C` is the remainder `r`, or `tt` where `S ∧ L(𝒢)` implies it or
    /// `r` stands in for an obligation's fresh copy.
    pub(super) fn start_state(
        &mut self,
        guess: u32,
        safety: Node,
        remainder: Node,
    ) -> Option<Breakpoint> {
        let fresh = self.guesses[guess as usize].fresh.clone();
        let mut pending: Vec<Node> = fresh.clone();
        let mut r = remainder;
        let s_and_r = self.bdd.and(safety, r);
        if s_and_r == FALSE {
            return None;
        }
        if fresh.is_empty() {
            if self.bdd.implies(safety, r) {
                r = TRUE;
            }
            return Some(Breakpoint {
                guess,
                safety,
                index: 0,
                current: r,
                pending: Box::new([]),
            });
        }
        let all_pending = self.bdd.and_all(pending.iter().copied());
        let context = self.bdd.and(safety, all_pending);
        if self.bdd.implies(context, r) {
            r = TRUE;
        } else if let Some(j) = (0..pending.len()).find(|&j| self.bdd.implies(r, pending[j])) {
            // The remainder strengthens obligation j's fresh copy: track it as that copy.
            pending[j] = r;
            r = TRUE;
        }
        let arrival: Vec<Option<Node>> = pending.iter().map(|&p| Some(p)).collect();
        let mut st = Breakpoint {
            guess,
            safety,
            index: 0,
            current: r,
            pending: pending.into_boxed_slice(),
        };
        // Every arrival is known, so this cannot ask for a split.
        self.advance(&mut st, &arrival).ok()?;
        Some(st)
    }

    /// Moves the round-robin index past every obligation that is already discharged. On
    /// arriving at obligation `j`, `current` becomes `arrival[j]`: the copies that exist up to the
    /// current position (the fresh copy for the next position waits for the next round, so
    /// progress made by the current letter is kept). Returns whether the index wrapped around,
    /// which makes the edge accepting, or `Err(j)` if `arrival[j]` is needed but unknown.
    fn advance(&mut self, st: &mut Breakpoint, arrival: &[Option<Node>]) -> Result<bool, usize> {
        let k = st.pending.len() as u32;
        if k == 0 {
            if st.current != TRUE && self.bdd.implies(st.safety, st.current) {
                st.current = TRUE;
            }
            return Ok(st.current == TRUE);
        }
        if st.index == 0 {
            let all_pending = self.bdd.and_all(st.pending.iter().copied());
            let context = self.bdd.and(st.safety, all_pending);
            if st.current == TRUE || self.bdd.implies(context, st.current) {
                st.index = 1;
                st.current = arrival[0].ok_or(0usize)?;
            } else {
                return Ok(false);
            }
        }
        let mut wrapped = false;
        for _ in 0..k {
            if st.current == TRUE || self.bdd.implies(st.safety, st.current) {
                if st.index == k {
                    wrapped = true;
                    st.index = 1;
                } else {
                    st.index += 1;
                }
                // After a wrap the new round starts from the next position: the current
                // letter already counted for the round that just ended.
                let j = (st.index - 1) as usize;
                st.current = if wrapped {
                    st.pending[j]
                } else {
                    arrival[j].ok_or(j)?
                };
            } else {
                break;
            }
        }
        Ok(wrapped)
    }

    /// Whether obligation `j` of a guess absorbs its older copies: from the fresh copy alone,
    /// every letter leads back to exactly the fresh copy (true of `F`-type operands).
    fn absorbing(&mut self, guess: u32, j: usize) -> bool {
        if let Some(&a) = self.absorbing_memo.get(&(guess, j)) {
            return a;
        }
        let fresh = self.guesses[guess as usize].fresh[j];
        let mut a = true;
        for (r, _) in self.letter_classes(fresh) {
            let s = self.af_residual(r);
            if self.bdd.and(s, fresh) != fresh {
                a = false;
                break;
            }
        }
        self.bdd.meter().charge(MEMO_BYTES);
        self.absorbing_memo.insert((guess, j), a);
        a
    }

    /// The successors of a breakpoint state by letter class, one edge per successor and mark.
    pub fn acc_successors(&mut self, st: &Breakpoint) -> Vec<BreakpointEdge> {
        let fresh = self.guesses[st.guess as usize].fresh.clone();
        let k = fresh.len();
        // Obligations that hold only the fresh copy and absorb older ones stay so whatever
        // the letter: split the letters on them only if the round-robin arrives at them.
        let lazy: Vec<bool> = (0..k)
            .map(|j| st.pending[j] == fresh[j] && self.absorbing(st.guess, j))
            .collect();
        let active: Vec<usize> = (0..k).filter(|&j| !lazy[j]).collect();
        let mut comps: Vec<Node> = vec![self.care, st.safety, st.current];
        comps.extend(active.iter().map(|&j| st.pending[j]));
        // Work items: (label, safety residual, current residual, residual of each pending if
        // split).
        type Item = (Node, Node, Node, Vec<Option<Node>>);
        let mut work: Vec<Item> = Vec::new();
        for (rs, label) in self.bdd.joint_cofactors_below(&comps, self.n_atoms) {
            let mut pending_r = vec![None; k];
            for (pos, &j) in active.iter().enumerate() {
                pending_r[j] = Some(rs[3 + pos]);
            }
            work.push((label, rs[1], rs[2], pending_r));
        }
        let mut out: Vec<BreakpointEdge> = Vec::new();
        'item: while let Some((label, safety_r, current_r, pending_r)) = work.pop() {
            self.bdd.meter().tick();
            let safety = self.af_residual(safety_r);
            let current = self.af_residual(current_r);
            if safety == FALSE || current == FALSE {
                continue;
            }
            let mut pending = Vec::with_capacity(k);
            let mut arrival = Vec::with_capacity(k);
            for j in 0..k {
                match pending_r[j] {
                    Some(r) => {
                        let s = self.af_residual(r);
                        let p = self.bdd.and(s, fresh[j]);
                        if p == FALSE {
                            continue 'item;
                        }
                        arrival.push(Some(s));
                        pending.push(p);
                    }
                    None => {
                        arrival.push(None);
                        pending.push(fresh[j]);
                    }
                }
            }
            let mut next = Breakpoint {
                guess: st.guess,
                safety,
                index: st.index,
                current,
                pending: pending.into_boxed_slice(),
            };
            match self.advance(&mut next, &arrival) {
                Ok(acc) => {
                    if let Some(slot) = out.iter_mut().find(|e| e.to == next && e.accepting == acc)
                    {
                        slot.label = self.bdd.or(slot.label, label);
                    } else {
                        self.bdd
                            .meter()
                            .charge(size_of::<BreakpointEdge>() + k * size_of::<Node>());
                        out.push(BreakpointEdge {
                            label,
                            to: next,
                            accepting: acc,
                        });
                    }
                }
                Err(j) => {
                    for (r, l) in self.letter_classes(st.pending[j]) {
                        let part = self.bdd.and(l, label);
                        if part != FALSE {
                            self.bdd
                                .meter()
                                .charge(size_of::<Item>() + k * size_of::<Option<Node>>());
                            let mut pr = pending_r.clone();
                            pr[j] = Some(r);
                            work.push((part, safety_r, current_r, pr));
                        }
                    }
                }
            }
        }
        out
    }

    /// A propositional over-approximation-free encoding of a breakpoint state's language, for
    /// subsumption between jumps: `S ∧ C ∧ ⋀ N[j] ∧ ⋀ G χⱼ`.
    pub(super) fn language_of(&mut self, st: &Breakpoint) -> Node {
        let live = self.guesses[st.guess as usize].live.clone();
        let mut acc = self.bdd.and(st.safety, st.current);
        for &p in st.pending.iter() {
            acc = self.bdd.and(acc, p);
        }
        for c in live {
            let g = self.arena.globally(c);
            let v = self.var(g);
            acc = self.bdd.and(acc, v);
        }
        acc
    }
}
