//! Graphviz DOT for pictures: accepting edges bold with a ● mark, ε-jumps dashed, the sink
//! grey, states of accepting SCCs doubled.

use std::fmt::Write;

use crate::automaton::{Component, Ldba};

fn esc(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

pub fn write_dot(ldba: &Ldba) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "digraph ldba {{");
    let _ = writeln!(out, "  rankdir=LR;");
    let _ = writeln!(out, "  label=\"{}\"; labelloc=t;", esc(&ldba.formula));
    let _ = writeln!(out, "  node [shape=circle, fontname=\"Helvetica\"];");
    let _ = writeln!(out, "  edge [fontname=\"Helvetica\"];");
    let _ = writeln!(out, "  start [shape=point];");
    let _ = writeln!(out, "  start -> {};", ldba.initial);
    for (q, s) in ldba.states.iter().enumerate() {
        let style = match s.component {
            Component::Sink => ", style=filled, fillcolor=\"#dddddd\"",
            Component::Accepting => ", style=filled, fillcolor=\"#fff2cc\"",
            Component::Initial => "",
        };
        let shape = if s.accepting_scc {
            ", shape=doublecircle"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "  {q} [label=\"{q}\", tooltip=\"{}\"{style}{shape}];",
            esc(&s.description)
        );
    }
    for (q, s) in ldba.states.iter().enumerate() {
        for e in &s.edges {
            let (mark, bold) = if e.accepting {
                (" ●", ", penwidth=2")
            } else {
                ("", "")
            };
            let _ = writeln!(
                out,
                "  {q} -> {} [label=\"{}{mark}\"{bold}];",
                e.to,
                esc(&e.formula.to_string())
            );
        }
        for t in &s.epsilon {
            let _ = writeln!(out, "  {q} -> {t} [label=\"ε\", style=dashed];");
        }
    }
    let _ = writeln!(out, "}}");
    out
}
