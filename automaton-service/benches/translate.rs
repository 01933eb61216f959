//! Translation and sequence-extraction times on the paper's 69 formulae.
//!
//! `cargo bench -p automaton-service --bench translate` prints, per formula, the median over
//! repetitions of (a) LTL → finished LDBA, labels minimised, and (b) reach-avoid sequence
//! extraction from one state (averaged over all states), then the median, maximum and total.
//! Targets: under 1 ms median per formula, under 20 ms for the whole table.

use std::time::Instant;

use automaton_service::{Options, SequenceOptions, sequences, translate};
use proto::specs::paper_specs;

const RABINIZER: &str = include_str!("../../data/rabinizer4_sizes.txt");

/// Rabinizer 4's (states, seconds) for a formula, from the anchor table.
fn rabinizer(name: &str) -> (usize, f64) {
    RABINIZER
        .lines()
        .filter(|l| !l.starts_with('#'))
        .find_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.first() == Some(&name))
                .then(|| (f[2].parse().unwrap_or(0), f[5].parse().unwrap_or(0.0)))
        })
        .unwrap_or((0, 0.0))
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(|a, b| a.total_cmp(b));
    xs[xs.len() / 2]
}

fn main() {
    let reps: usize = std::env::var("REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(31);
    let specs = paper_specs();
    let mut translate_ms = Vec::new();
    let mut seq_ms = Vec::new();
    println!(
        "{:<7} {:>6} {:>11} {:>9} {:>6} {:>12} {:>16} {:>14}",
        "formula",
        "states",
        "unsimplified",
        "rabinizer",
        "eps",
        "translate ms",
        "sequences ms/st",
        "rabinizer ms"
    );
    for spec in &specs {
        let mut t = Vec::with_capacity(reps);
        let mut ldba = None;
        for _ in 0..reps {
            let start = Instant::now();
            let a = translate(&spec.formula, &Options::default()).expect("translates");
            t.push(start.elapsed().as_secs_f64() * 1e3);
            ldba = Some(a);
        }
        let mut ldba = ldba.expect("at least one repetition");
        let mut s = Vec::with_capacity(reps);
        for _ in 0..reps {
            let start = Instant::now();
            let mut n = 0;
            for q in 0..ldba.num_states() {
                n += sequences(&mut ldba, q, &SequenceOptions::default()).len();
            }
            std::hint::black_box(n);
            s.push(start.elapsed().as_secs_f64() * 1e3 / ldba.num_states() as f64);
        }
        let (tm, sm) = (median(t), median(s));
        let (rs, rt) = rabinizer(&spec.name);
        let unsimplified = Options {
            unsimplified: true,
            ..Options::default()
        };
        let raw = translate(&spec.formula, &unsimplified).expect("translates");
        println!(
            "{:<7} {:>6} {:>11} {:>9} {:>6} {:>12.3} {:>16.4} {:>14.0}",
            spec.name,
            ldba.num_live_states(),
            raw.num_live_states(),
            rs,
            ldba.num_epsilon(),
            tm,
            sm,
            rt * 1e3
        );
        translate_ms.push(tm);
        seq_ms.push(sm);
    }
    let total: f64 = translate_ms.iter().sum();
    let max_t = translate_ms.iter().cloned().fold(0.0, f64::max);
    let max_s = seq_ms.iter().cloned().fold(0.0, f64::max);
    println!();
    println!(
        "translate: median {:.3} ms, max {:.3} ms, whole table {:.2} ms",
        median(translate_ms),
        max_t,
        total
    );
    println!(
        "sequences per state: median {:.4} ms, max {:.4} ms",
        median(seq_ms),
        max_s
    );
}
