//! HOA v1 (<https://adl.github.io/hoaf/>), as Owl and Rabinizer print LDBAs: transition-based
//! Büchi acceptance `Inf(0)`, explicit labels over AP indices, and each ε-jump as an unlabeled
//! edge. The rejecting sink is left implicit, as those tools do. `no_epsilon` removes ε by
//! closure instead (every ε-target's edges are copied to the source), giving a plain
//! nondeterministic automaton any HOA tool reads.

use std::fmt::Write;

use proto::BoolFormula;

use crate::automaton::Ldba;

fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push(' '),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A label in HOA syntax, atoms by AP index.
pub fn label(ldba: &Ldba, f: &BoolFormula) -> String {
    fn go(ldba: &Ldba, f: &BoolFormula, out: &mut String, top: bool) {
        match f {
            BoolFormula::True => out.push('t'),
            BoolFormula::False | BoolFormula::Epsilon => out.push('f'),
            BoolFormula::Prop(p) => {
                let i = ldba.atom_index(p).unwrap_or(usize::MAX);
                let _ = write!(out, "{i}");
            }
            BoolFormula::Not(g) => {
                out.push('!');
                go(ldba, g, out, false);
            }
            BoolFormula::And(xs) | BoolFormula::Or(xs) => {
                let op = if matches!(f, BoolFormula::And(_)) {
                    '&'
                } else {
                    '|'
                };
                if !top {
                    out.push('(');
                }
                for (i, x) in xs.iter().enumerate() {
                    if i > 0 {
                        out.push(op);
                    }
                    go(ldba, x, out, false);
                }
                if !top {
                    out.push(')');
                }
            }
        }
    }
    let mut s = String::new();
    go(ldba, f, &mut s, true);
    s
}

/// The automaton in HOA v1.
pub fn write_hoa(ldba: &Ldba, no_epsilon: bool) -> String {
    let shown: Vec<usize> = (0..ldba.num_states())
        .filter(|&q| !ldba.is_sink(q))
        .collect();
    // The sink is numbered last, so hiding it keeps the other numbers.
    let empty = shown.is_empty();
    let n = if empty { 1 } else { shown.len() };
    let mut out = String::new();
    let _ = writeln!(out, "HOA: v1");
    let _ = writeln!(out, "name: {}", quote(&ldba.formula));
    let _ = writeln!(out, "States: {n}");
    let _ = writeln!(out, "Start: {}", if empty { 0 } else { ldba.initial });
    let _ = write!(out, "AP: {}", ldba.atoms.len());
    for a in &ldba.atoms {
        // HOA quotes the AP itself: `"x y"`, not `"\"x y\""`.
        let _ = write!(out, " {}", quote(&a.unquoted()));
    }
    out.push('\n');
    let _ = writeln!(out, "acc-name: Buchi");
    let _ = writeln!(out, "Acceptance: 1 Inf(0)");
    let mut props = vec!["trans-labels", "explicit-labels", "trans-acc"];
    if ldba.num_epsilon() == 0 {
        props.push("deterministic");
    }
    let _ = writeln!(out, "properties: {}", props.join(" "));
    let _ = writeln!(out, "--BODY--");
    if empty {
        let _ = writeln!(out, "State: 0");
    }
    for &q in &shown {
        let s = &ldba.states[q];
        let _ = writeln!(out, "State: {q} {}", quote(&s.description));
        let mut lines: Vec<String> = Vec::new();
        let mut edge_line = |to: usize, f: &BoolFormula, acc: bool| {
            if ldba.is_sink(to) {
                return;
            }
            let mark = if acc { " {0}" } else { "" };
            let line = format!("[{}] {to}{mark}", label(ldba, f));
            if !lines.contains(&line) {
                lines.push(line);
            }
        };
        for e in &s.edges {
            edge_line(e.to, &e.formula, e.accepting);
        }
        if no_epsilon {
            for t in epsilon_closure(ldba, q) {
                for e in &ldba.states[t].edges {
                    edge_line(e.to, &e.formula, e.accepting);
                }
            }
        } else {
            for &t in &s.epsilon {
                lines.push(format!("{t}"));
            }
        }
        for l in lines {
            let _ = writeln!(out, "{l}");
        }
    }
    let _ = writeln!(out, "--END--");
    out
}

/// States reachable from `q` by one or more ε-jumps.
fn epsilon_closure(ldba: &Ldba, q: usize) -> Vec<usize> {
    let mut seen = vec![false; ldba.num_states()];
    let mut stack: Vec<usize> = ldba.epsilon(q).to_vec();
    let mut out = Vec::new();
    while let Some(t) = stack.pop() {
        if seen[t] {
            continue;
        }
        seen[t] = true;
        out.push(t);
        stack.extend(ldba.epsilon(t).iter().copied());
    }
    out.sort_unstable();
    out
}
