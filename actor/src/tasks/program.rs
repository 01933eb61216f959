//! Boolean formulae compiled to postfix programs over proposition indices.
//!
//! A reach or avoid formula is evaluated on every step of every environment, so it is compiled
//! once per episode: propositions become indices into the task's truth vector, and the tree
//! becomes a postfix program run on a fixed-size stack (no allocation, no pointer chasing).
//! Formulae deeper than the stack fall back to a recursive walk of an index tree.

use proto::{BoolFormula, Proposition};

/// Stack slots of the postfix evaluator.
const STACK: usize = 32;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Op {
    Const(bool),
    Prop(u32),
    Not,
    And,
    Or,
}

#[derive(Clone, Debug, PartialEq, Eq)]
enum Tree {
    Const(bool),
    Prop(u32),
    Not(Box<Tree>),
    And(Vec<Tree>),
    Or(Vec<Tree>),
}

impl Tree {
    fn eval(&self, truth: &[bool]) -> bool {
        match self {
            Tree::Const(b) => *b,
            Tree::Prop(i) => truth.get(*i as usize).copied().unwrap_or(false),
            Tree::Not(t) => !t.eval(truth),
            Tree::And(xs) => xs.iter().all(|x| x.eval(truth)),
            Tree::Or(xs) => xs.iter().any(|x| x.eval(truth)),
        }
    }
}

/// A compiled Boolean formula.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Program {
    ops: Vec<Op>,
    tree: Option<Tree>,
    epsilon: bool,
}

impl Program {
    /// Compiles `f`; `index` maps a proposition to its slot in the truth vector. Propositions
    /// without a slot are false; `EPSILON` is false on every assignment (it is reached by the
    /// ε-action only) and marks the program as an ε-reach.
    pub fn compile(f: &BoolFormula, index: &impl Fn(&Proposition) -> Option<usize>) -> Program {
        let mut ops = Vec::new();
        let mut depth = 0usize;
        let mut max_depth = 0usize;
        emit(f, index, &mut ops, &mut depth, &mut max_depth);
        let tree = (max_depth > STACK).then(|| to_tree(f, index));
        Program {
            ops,
            tree,
            epsilon: f.is_epsilon(),
        }
    }

    /// Compiles `f` against a proposition list (slot = position in `props`).
    pub fn compile_for(f: &BoolFormula, props: &[Proposition]) -> Program {
        Program::compile(f, &|p| props.iter().position(|q| q == p))
    }

    /// Whether the formula is `EPSILON`.
    pub fn is_epsilon(&self) -> bool {
        self.epsilon
    }

    /// Evaluates on a truth vector (`truth[i]`: whether proposition `i` holds).
    #[inline]
    pub fn eval(&self, truth: &[bool]) -> bool {
        if let Some(t) = &self.tree {
            return t.eval(truth);
        }
        let mut stack = [false; STACK];
        let mut sp = 0usize;
        for op in &self.ops {
            match *op {
                Op::Const(b) => {
                    stack[sp] = b;
                    sp += 1;
                }
                Op::Prop(i) => {
                    stack[sp] = truth.get(i as usize).copied().unwrap_or(false);
                    sp += 1;
                }
                Op::Not => stack[sp - 1] = !stack[sp - 1],
                Op::And => {
                    sp -= 1;
                    stack[sp - 1] &= stack[sp];
                }
                Op::Or => {
                    sp -= 1;
                    stack[sp - 1] |= stack[sp];
                }
            }
        }
        sp > 0 && stack[sp - 1]
    }
}

fn emit(
    f: &BoolFormula,
    index: &impl Fn(&Proposition) -> Option<usize>,
    ops: &mut Vec<Op>,
    depth: &mut usize,
    max_depth: &mut usize,
) {
    let mut push = |ops: &mut Vec<Op>, op: Op, depth: &mut usize| {
        ops.push(op);
        *depth += 1;
        *max_depth = (*max_depth).max(*depth);
    };
    match f {
        BoolFormula::True => push(ops, Op::Const(true), depth),
        BoolFormula::False | BoolFormula::Epsilon => push(ops, Op::Const(false), depth),
        BoolFormula::Prop(p) => match index(p) {
            Some(i) => push(ops, Op::Prop(i as u32), depth),
            None => push(ops, Op::Const(false), depth),
        },
        BoolFormula::Not(g) => {
            emit(g, index, ops, depth, max_depth);
            ops.push(Op::Not);
        }
        BoolFormula::And(xs) | BoolFormula::Or(xs) => {
            let (op, unit) = if matches!(f, BoolFormula::And(_)) {
                (Op::And, true)
            } else {
                (Op::Or, false)
            };
            if xs.is_empty() {
                push(ops, Op::Const(unit), depth);
                return;
            }
            // Left fold: the stack grows by one per nesting level, not per operand.
            for (k, x) in xs.iter().enumerate() {
                emit(x, index, ops, depth, max_depth);
                if k > 0 {
                    ops.push(op);
                    *depth -= 1;
                }
            }
        }
    }
}

fn to_tree(f: &BoolFormula, index: &impl Fn(&Proposition) -> Option<usize>) -> Tree {
    match f {
        BoolFormula::True => Tree::Const(true),
        BoolFormula::False | BoolFormula::Epsilon => Tree::Const(false),
        BoolFormula::Prop(p) => index(p).map_or(Tree::Const(false), |i| Tree::Prop(i as u32)),
        BoolFormula::Not(g) => Tree::Not(Box::new(to_tree(g, index))),
        BoolFormula::And(xs) => Tree::And(xs.iter().map(|x| to_tree(x, index)).collect()),
        BoolFormula::Or(xs) => Tree::Or(xs.iter().map(|x| to_tree(x, index)).collect()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn props(n: usize) -> Vec<Proposition> {
        (0..n).map(|i| Proposition::atom(format!("p{i}"))).collect()
    }

    fn formula(n: usize) -> impl Strategy<Value = BoolFormula> {
        let leaf = prop_oneof![
            Just(BoolFormula::True),
            Just(BoolFormula::False),
            (0..n).prop_map(|i| BoolFormula::atom(&format!("p{i}"))),
            // A proposition outside the list: always false.
            Just(BoolFormula::atom("zz")),
        ];
        leaf.prop_recursive(6, 48, 4, |inner| {
            prop_oneof![
                inner.clone().prop_map(|f| BoolFormula::Not(Box::new(f))),
                prop::collection::vec(inner.clone(), 0..4).prop_map(BoolFormula::And),
                prop::collection::vec(inner, 0..4).prop_map(BoolFormula::Or),
            ]
        })
    }

    proptest! {
        #[test]
        fn program_matches_tree_eval(f in formula(5), bits in 0u32..32) {
            let ps = props(5);
            let truth: Vec<bool> = (0..5).map(|i| bits >> i & 1 == 1).collect();
            let prog = Program::compile_for(&f, &ps);
            let expect = f.eval(&mut |p| ps.iter().position(|q| q == p).is_some_and(|i| truth[i]));
            prop_assert_eq!(prog.eval(&truth), expect);
        }
    }

    #[test]
    fn deep_formula_falls_back() {
        // Right-nested conjunction 100 deep: more stack than the postfix evaluator has.
        let ps = props(2);
        let mut f = BoolFormula::atom("p0");
        for _ in 0..100 {
            f = BoolFormula::And(vec![BoolFormula::atom("p1"), f]);
        }
        let prog = Program::compile_for(&f, &ps);
        assert!(prog.tree.is_some());
        assert!(prog.eval(&[true, true]));
        assert!(!prog.eval(&[true, false]));
        assert!(!prog.eval(&[false, true]));
    }

    #[test]
    fn epsilon() {
        let p = Program::compile_for(&BoolFormula::Epsilon, &[]);
        assert!(p.is_epsilon());
        assert!(!p.eval(&[]));
    }
}
