//! The accepting component (SEJK16 Def. 10, EKS20 §6; the design doc's "Accepting component
//! (deterministic, built-in degeneralisation)"): the breakpoint states that check one guess,
//! the round-robin advance that places the single Büchi mark, and their letter successors.

use super::Translator;
use crate::bdd::{FALSE, MEMO_BYTES, Node, TRUE};

/// A state of the accepting component: the check of one guess (SEJK16 Def. 10, EKS20 §6).
///
/// - `safety`: the af-state of the G(safety) obligations; `ff` rejects.
/// - `idx`: 0 while the one-shot remainder is pending, then the round-robin index `1..=k`
///   over the G(co-safety) obligations; the edge that wraps from `k` to `1` is accepting.
/// - `cur`: the copies of the current obligation (or the remainder) that must all be fulfilled
///   before the index moves on.
/// - `pend[j]`: all pending copies of obligation `j`, a fresh one added at every step.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct AccState {
    pub guess: u32,
    pub safety: Node,
    pub idx: u32,
    pub cur: Node,
    pub pend: Box<[Node]>,
}

impl Translator {
    /// The first accepting state of a guess: normalises the remainder against the obligations.
    pub(super) fn start_state(
        &mut self,
        guess: u32,
        safety: Node,
        remainder: Node,
    ) -> Option<AccState> {
        let fresh = self.guesses[guess as usize].fresh.clone();
        let mut pend: Vec<Node> = fresh.clone();
        let mut r = remainder;
        let s_and_r = self.bdd.and(safety, r);
        if s_and_r == FALSE {
            return None;
        }
        if fresh.is_empty() {
            if self.bdd.implies(safety, r) {
                r = TRUE;
            }
            return Some(AccState {
                guess,
                safety,
                idx: 0,
                cur: r,
                pend: Box::new([]),
            });
        }
        let all_pend = self.bdd.and_all(pend.iter().copied());
        let context = self.bdd.and(safety, all_pend);
        if self.bdd.implies(context, r) {
            r = TRUE;
        } else if let Some(j) = (0..pend.len()).find(|&j| self.bdd.implies(r, pend[j])) {
            // The remainder strengthens obligation j's fresh copy: track it as that copy.
            pend[j] = r;
            r = TRUE;
        }
        let arrival: Vec<Option<Node>> = pend.iter().map(|&p| Some(p)).collect();
        let mut st = AccState {
            guess,
            safety,
            idx: 0,
            cur: r,
            pend: pend.into_boxed_slice(),
        };
        // Every arrival is known, so this cannot ask for a split.
        self.advance(&mut st, &arrival).ok()?;
        Some(st)
    }

    /// Moves the round-robin index past every obligation that is already discharged. On
    /// arriving at obligation `j`, `cur` becomes `arrival[j]`: the copies that exist up to the
    /// current position (the fresh copy for the next position waits for the next round, so
    /// progress made by the current letter is kept). Returns whether the index wrapped around,
    /// which makes the edge accepting, or `Err(j)` if `arrival[j]` is needed but unknown.
    fn advance(&mut self, st: &mut AccState, arrival: &[Option<Node>]) -> Result<bool, usize> {
        let k = st.pend.len() as u32;
        if k == 0 {
            if st.cur != TRUE && self.bdd.implies(st.safety, st.cur) {
                st.cur = TRUE;
            }
            return Ok(st.cur == TRUE);
        }
        if st.idx == 0 {
            let all_pend = self.bdd.and_all(st.pend.iter().copied());
            let context = self.bdd.and(st.safety, all_pend);
            if st.cur == TRUE || self.bdd.implies(context, st.cur) {
                st.idx = 1;
                st.cur = arrival[0].ok_or(0usize)?;
            } else {
                return Ok(false);
            }
        }
        let mut wrapped = false;
        for _ in 0..k {
            if st.cur == TRUE || self.bdd.implies(st.safety, st.cur) {
                if st.idx == k {
                    wrapped = true;
                    st.idx = 1;
                } else {
                    st.idx += 1;
                }
                // After a wrap the new round starts from the next position: the current
                // letter already counted for the round that just ended.
                let j = (st.idx - 1) as usize;
                st.cur = if wrapped {
                    st.pend[j]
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

    /// The successors of an accepting state by letter class: `(label, successor, accepting)`.
    pub fn acc_successors(&mut self, st: &AccState) -> Vec<(Node, AccState, bool)> {
        let fresh = self.guesses[st.guess as usize].fresh.clone();
        let k = fresh.len();
        // Obligations that hold only the fresh copy and absorb older ones stay so whatever
        // the letter: split the letters on them only if the round-robin arrives at them.
        let lazy: Vec<bool> = (0..k)
            .map(|j| st.pend[j] == fresh[j] && self.absorbing(st.guess, j))
            .collect();
        let active: Vec<usize> = (0..k).filter(|&j| !lazy[j]).collect();
        let mut comps: Vec<Node> = vec![self.care, st.safety, st.cur];
        comps.extend(active.iter().map(|&j| st.pend[j]));
        // Work items: (label, safety residual, cur residual, residual of each pend if split).
        type Item = (Node, Node, Node, Vec<Option<Node>>);
        let mut work: Vec<Item> = Vec::new();
        for (rs, label) in self.bdd.joint_cofactors_below(&comps, self.n_atoms) {
            let mut pend_r = vec![None; k];
            for (pos, &j) in active.iter().enumerate() {
                pend_r[j] = Some(rs[3 + pos]);
            }
            work.push((label, rs[1], rs[2], pend_r));
        }
        let mut out: Vec<(Node, AccState, bool)> = Vec::new();
        'item: while let Some((label, safety_r, cur_r, pend_r)) = work.pop() {
            self.bdd.meter().tick();
            let safety = self.af_residual(safety_r);
            let cur = self.af_residual(cur_r);
            if safety == FALSE || cur == FALSE {
                continue;
            }
            let mut pend = Vec::with_capacity(k);
            let mut arrival = Vec::with_capacity(k);
            for j in 0..k {
                match pend_r[j] {
                    Some(r) => {
                        let s = self.af_residual(r);
                        let p = self.bdd.and(s, fresh[j]);
                        if p == FALSE {
                            continue 'item;
                        }
                        arrival.push(Some(s));
                        pend.push(p);
                    }
                    None => {
                        arrival.push(None);
                        pend.push(fresh[j]);
                    }
                }
            }
            let mut next = AccState {
                guess: st.guess,
                safety,
                idx: st.idx,
                cur,
                pend: pend.into_boxed_slice(),
            };
            match self.advance(&mut next, &arrival) {
                Ok(acc) => {
                    if let Some(slot) = out.iter_mut().find(|(_, s, a)| *s == next && *a == acc) {
                        slot.0 = self.bdd.or(slot.0, label);
                    } else {
                        self.bdd
                            .meter()
                            .charge(size_of::<(Node, AccState, bool)>() + k * size_of::<Node>());
                        out.push((label, next, acc));
                    }
                }
                Err(j) => {
                    for (r, l) in self.letter_classes(st.pend[j]) {
                        let part = self.bdd.and(l, label);
                        if part != FALSE {
                            self.bdd
                                .meter()
                                .charge(size_of::<Item>() + k * size_of::<Option<Node>>());
                            let mut pr = pend_r.clone();
                            pr[j] = Some(r);
                            work.push((part, safety_r, cur_r, pr));
                        }
                    }
                }
            }
        }
        out
    }

    /// A propositional over-approximation-free encoding of an accepting state's language, for
    /// subsumption between jumps: `safety ∧ cur ∧ ⋀ pend ∧ ⋀ G χⱼ`.
    pub(super) fn language_of(&mut self, st: &AccState) -> Node {
        let live = self.guesses[st.guess as usize].live.clone();
        let mut acc = self.bdd.and(st.safety, st.cur);
        for &p in st.pend.iter() {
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
