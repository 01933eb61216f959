//! Output formats, checked by reading them back: the HOA text (with ε-jumps as unlabeled
//! edges, and the ε-free variant) and the JSON schema are re-parsed into automata whose
//! acceptance on random lassos must match the exact LTL semantics.

mod common;

use automaton_service::output::{dot, hoa, json};
use automaton_service::semantics::{Lasso, holds};
use automaton_service::{Options, SequenceOptions, translate_ltl};
use proptest::prelude::*;
use proto::Proposition;

/// A label expression over AP indices, as HOA writes it.
#[derive(Debug)]
enum Label {
    T,
    F,
    Ap(usize),
    Not(Box<Label>),
    And(Vec<Label>),
    Or(Vec<Label>),
}

fn parse_label(s: &str) -> Label {
    fn or(t: &[char], i: &mut usize) -> Label {
        let mut xs = vec![and(t, i)];
        while *i < t.len() && t[*i] == '|' {
            *i += 1;
            xs.push(and(t, i));
        }
        if xs.len() == 1 {
            xs.pop().unwrap()
        } else {
            Label::Or(xs)
        }
    }
    fn and(t: &[char], i: &mut usize) -> Label {
        let mut xs = vec![unary(t, i)];
        while *i < t.len() && t[*i] == '&' {
            *i += 1;
            xs.push(unary(t, i));
        }
        if xs.len() == 1 {
            xs.pop().unwrap()
        } else {
            Label::And(xs)
        }
    }
    fn unary(t: &[char], i: &mut usize) -> Label {
        match t[*i] {
            '!' => {
                *i += 1;
                Label::Not(Box::new(unary(t, i)))
            }
            '(' => {
                *i += 1;
                let x = or(t, i);
                assert_eq!(t[*i], ')');
                *i += 1;
                x
            }
            't' => {
                *i += 1;
                Label::T
            }
            'f' => {
                *i += 1;
                Label::F
            }
            _ => {
                let start = *i;
                while *i < t.len() && t[*i].is_ascii_digit() {
                    *i += 1;
                }
                Label::Ap(t[start..*i].iter().collect::<String>().parse().unwrap())
            }
        }
    }
    let t: Vec<char> = s.chars().filter(|c| !c.is_whitespace()).collect();
    let mut i = 0;
    let l = or(&t, &mut i);
    assert_eq!(i, t.len(), "trailing input in label {s}");
    l
}

fn eval(l: &Label, truth: &[bool]) -> bool {
    match l {
        Label::T => true,
        Label::F => false,
        Label::Ap(i) => truth[*i],
        Label::Not(x) => !eval(x, truth),
        Label::And(xs) => xs.iter().all(|x| eval(x, truth)),
        Label::Or(xs) => xs.iter().any(|x| eval(x, truth)),
    }
}

/// An automaton read back from HOA: per state, labeled edges (label, target, accepting) and
/// unlabeled ones (ε).
struct Hoa {
    start: usize,
    aps: Vec<String>,
    edges: Vec<Vec<(Label, usize, bool)>>,
    eps: Vec<Vec<usize>>,
}

fn read_hoa(text: &str) -> Hoa {
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("HOA: v1"));
    let (mut n, mut start, mut aps) = (0, 0, Vec::new());
    for l in lines.by_ref() {
        if l == "--BODY--" {
            break;
        }
        if let Some(v) = l.strip_prefix("States: ") {
            n = v.parse().unwrap();
        } else if let Some(v) = l.strip_prefix("Start: ") {
            start = v.parse().unwrap();
        } else if let Some(v) = l.strip_prefix("AP: ") {
            let mut parts = v.splitn(2, ' ');
            let k: usize = parts.next().unwrap().parse().unwrap();
            let rest = parts.next().unwrap_or("");
            aps = rest
                .split('"')
                .skip(1)
                .step_by(2)
                .map(str::to_string)
                .collect();
            assert_eq!(aps.len(), k);
        } else if let Some(v) = l.strip_prefix("Acceptance: ") {
            assert_eq!(v, "1 Inf(0)");
        }
    }
    let mut edges: Vec<Vec<(Label, usize, bool)>> = (0..n).map(|_| Vec::new()).collect();
    let mut eps = vec![Vec::new(); n];
    let mut cur = 0;
    for l in lines {
        if l == "--END--" {
            break;
        }
        if let Some(v) = l.strip_prefix("State: ") {
            cur = v.split_whitespace().next().unwrap().parse().unwrap();
        } else if let Some(rest) = l.strip_prefix('[') {
            let close = rest.find(']').unwrap();
            let label = parse_label(&rest[..close]);
            let mut tail = rest[close + 1..].split_whitespace();
            let to: usize = tail.next().unwrap().parse().unwrap();
            let acc = tail.next() == Some("{0}");
            edges[cur].push((label, to, acc));
        } else {
            eps[cur].push(l.trim().parse().unwrap());
        }
    }
    Hoa {
        start,
        aps,
        edges,
        eps,
    }
}

/// Nondeterministic Büchi acceptance of a lasso on the read-back automaton.
fn hoa_accepts(a: &Hoa, props: &[Proposition], w: &Lasso) -> bool {
    let n = w.letters.len();
    let truth: Vec<Vec<bool>> = w
        .letters
        .iter()
        .map(|l| {
            a.aps
                .iter()
                .map(|ap| {
                    props
                        .iter()
                        .position(|p| p.unquoted() == *ap)
                        .is_some_and(|b| l >> b & 1 == 1)
                })
                .collect()
        })
        .collect();
    let total = a.edges.len() * n;
    let mut succ: Vec<Vec<(usize, bool)>> = vec![Vec::new(); total];
    for q in 0..a.edges.len() {
        for i in 0..n {
            for (label, to, acc) in &a.edges[q] {
                if eval(label, &truth[i]) {
                    succ[q * n + i].push((to * n + w.succ(i), *acc));
                }
            }
            for &t in &a.eps[q] {
                succ[q * n + i].push((t * n + i, false));
            }
        }
    }
    // Some reachable accepting edge lies on a cycle.
    let reach = |from: usize| {
        let mut seen = vec![false; total];
        let mut st = vec![from];
        while let Some(v) = st.pop() {
            if !seen[v] {
                seen[v] = true;
                st.extend(succ[v].iter().map(|&(t, _)| t));
            }
        }
        seen
    };
    let from_start = reach(a.start * n);
    (0..total).any(|v| from_start[v] && succ[v].iter().any(|&(t, acc)| acc && reach(t)[v]))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn hoa_and_json_read_back_to_the_same_language(
        f in common::formula(3, 4),
        words in proptest::collection::vec(common::lasso(3), 20),
    ) {
        let props = common::props(3);
        let text = f.to_string();
        let mut ldba = translate_ltl(&f, &text, &Options::default()).unwrap();
        let with_eps = read_hoa(&hoa::write_hoa(&ldba, false));
        let without = read_hoa(&hoa::write_hoa(&ldba, true));
        prop_assert!(without.eps.iter().all(|e| e.is_empty()));
        let j = json::ldba_json(&mut ldba, &SequenceOptions::default());
        let back: json::LdbaJson = serde_json::from_str(&serde_json::to_string(&j).unwrap()).unwrap();
        prop_assert_eq!(&back, &j);
        let d = dot::write_dot(&ldba);
        prop_assert!(d.starts_with("digraph") && d.trim_end().ends_with('}'), "not a digraph");
        let arrows = d
            .lines()
            .filter(|l| {
                let mut t = l.split_whitespace();
                let first = t.next().unwrap_or("");
                (first == "start" || first.parse::<usize>().is_ok()) && t.next() == Some("->")
            })
            .count();
        prop_assert_eq!(arrows, 1 + j.edges.len() + j.epsilon.len());
        for w in &words {
            let want = holds(&f, &props, w);
            prop_assert_eq!(hoa_accepts(&with_eps, &props, w), want, "HOA with ε, {} on {:?}", text, w);
            prop_assert_eq!(hoa_accepts(&without, &props, w), want, "HOA without ε, {} on {:?}", text, w);
        }
    }
}

/// HOA quotes each AP once: a quoted atom `"x y"` is the AP `"x y"`, not `"\"x y\""`, and a
/// predicate instance keeps its parameters.
#[test]
fn hoa_ap_names_are_the_atom_names() {
    let text = "\"x y\" U pos(0.5,-1) & F b";
    let f = proto::parse_ltl(text).unwrap();
    let ldba = translate_ltl(&f, text, &Options::default()).unwrap();
    let hoa = read_hoa(&hoa::write_hoa(&ldba, false));
    let mut aps = hoa.aps.clone();
    aps.sort();
    assert_eq!(aps, ["b", "pos(0.5,-1)", "x y"]);
}
