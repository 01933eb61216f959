//! LDBA sizes on random formulae: the automaton service's real workload, beyond the paper's 69.
//!
//! `cargo bench -p automaton-service --bench random` generates `RANDOM_N` formulae (default 400)
//! from a seeded generator shaped like Spot's `randltl` (4 atoms, tree size 15–30, every LTL
//! operator at equal priority, atoms at three times that), translates each and prints the total
//! number of live states, the time per formula and the largest automata. Where Spot's
//! `ltl2tgba` is on `PATH` (or named by `SPOT_LTL2TGBA`) it also runs `ltl2tgba -D -B` on the
//! same formulae and prints the ratios, split by whether Spot's automaton is deterministic (ours
//! are, but for ε-jumps: the policy follows one run); Spot is never needed to build or test.
//! Without Spot the comparison reads Spot's sizes recorded in `data/spot_sizes.txt` (Spot
//! 2.10.6 on seeds 1 and 2, matched by formula text); `RANDOM_SPOT_TABLE=FILE` appends the
//! set's rows from the installed Spot to FILE, in that file's form.
//! `RANDOM_SEED` picks another set; `RANDOM_CSV=FILE` writes one row per formula;
//! `RANDOM_UNSIMPLIFIED=1` translates without the formula and state rewrites and
//! `RANDOM_UNREDUCED=1` without the language-equivalence merges after the bisimulation and
//! `RANDOM_NO_WEAK=1` with obligation formulae built by the general construction and
//! `RANDOM_LAZY=never|always` with `F θ` started only eagerly or only by ε-jumps and
//! `RANDOM_SPLIT=never|always` with disjunctions never or always translated disjunct by
//! disjunct and `RANDOM_SPLIT_STATES=never|always` with states never or always jumping into
//! their residuals' clauses (the defaults keep the smaller), for comparison.

use std::io::Write;
use std::process::{Command, Stdio};
use std::time::Instant;

use automaton_service::{Member, Options, translate_ltl};
use proto::Ltl;

#[path = "../tests/common/randltl.rs"]
mod randltl;

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// One formula's automaton from Spot's `ltl2tgba -D -B`.
#[derive(Clone, Copy)]
struct Spot {
    states: usize,
    /// `-D` only prefers determinism: where no deterministic Büchi automaton is found, Spot's
    /// uses letter-nondeterminism, which the policy's automata cannot (their only choices are
    /// ε-jumps).
    deterministic: bool,
}

/// Spot's automata for `ltl2tgba ARGS` (`-D -B`, or `-D -P`), one per formula, or `None`
/// without Spot.
fn spot_sizes(texts: &[String], args: &[&str]) -> Option<Vec<Option<Spot>>> {
    let program = std::env::var("SPOT_LTL2TGBA").unwrap_or_else(|_| "ltl2tgba".into());
    let mut child = Command::new(&program)
        .args(args)
        .args(["-F", "-", "--stats=%s %d"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let mut stdin = child.stdin.take()?;
    let input = texts.join("\n") + "\n";
    std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let out = child.wait_with_output().ok()?;
    let sizes: Vec<Option<Spot>> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| {
            let (states, det) = l.trim().split_once(' ')?;
            Some(Spot {
                states: states.parse().ok()?,
                deterministic: det == "1",
            })
        })
        .collect();
    (sizes.len() == texts.len()).then_some(sizes)
}

/// Spot's sizes recorded in `data/spot_sizes.txt` for `seed`'s formulae, `-D -B` and `-D -P`,
/// or `None` where any formula is missing (another generator, another `RANDOM_N`).
type Recorded = (Vec<Option<Spot>>, Vec<Option<Spot>>);

fn recorded_spot_sizes(seed: u64, texts: &[String]) -> Option<Recorded> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../data/spot_sizes.txt");
    let table = std::fs::read_to_string(path).ok()?;
    let mut rows = std::collections::HashMap::new();
    for line in table
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let mut cells = line.splitn(5, ' ');
        let (Some(s), Some(b), Some(d), Some(p), Some(f)) = (
            cells.next(),
            cells.next(),
            cells.next(),
            cells.next(),
            cells.next(),
        ) else {
            continue;
        };
        if s.parse() != Ok(seed) {
            continue;
        }
        let (Ok(b), Ok(p)) = (b.parse(), p.parse()) else {
            continue;
        };
        rows.insert(f.to_string(), (b, d == "1", p));
    }
    let mut buchi = Vec::with_capacity(texts.len());
    let mut parity = Vec::with_capacity(texts.len());
    for t in texts {
        let &(states, deterministic, p) = rows.get(t)?;
        buchi.push(Some(Spot {
            states,
            deterministic,
        }));
        parity.push(Some(Spot {
            states: p,
            deterministic: true,
        }));
    }
    Some((buchi, parity))
}

fn main() {
    let n: usize = env_or("RANDOM_N", 400);
    let seed: u64 = env_or("RANDOM_SEED", 1);
    let formulas: Vec<Ltl> = randltl::random_formulas(seed, n);
    let texts: Vec<String> = formulas.iter().map(|f| f.to_string()).collect();

    let mut ours = Vec::with_capacity(n);
    let mut millis = Vec::with_capacity(n);
    let mut failed = 0;
    for (f, text) in formulas.iter().zip(&texts) {
        let start = Instant::now();
        let options = Options {
            unsimplified: std::env::var_os("RANDOM_UNSIMPLIFIED").is_some(),
            unreduced: std::env::var_os("RANDOM_UNREDUCED").is_some(),
            no_weak: std::env::var_os("RANDOM_NO_WEAK").is_some(),
            lazy: member("RANDOM_LAZY"),
            split: member("RANDOM_SPLIT"),
            split_states: member("RANDOM_SPLIT_STATES"),
            ..Options::default()
        };
        let states = match translate_ltl(f, text, &options) {
            Ok(a) => Some(a.num_live_states()),
            Err(e) => {
                failed += 1;
                println!("not translated: {text}: {e}");
                None
            }
        };
        millis.push(start.elapsed().as_secs_f64() * 1e3);
        ours.push(states);
    }
    let mut spot = spot_sizes(&texts, &["-D", "-B"]);
    // Only where Spot's Büchi automaton is there: the comparison below needs both.
    let mut spot_det = spot
        .as_ref()
        .and_then(|_| spot_sizes(&texts, &["-D", "-P"]));
    if let (Ok(path), Some(b), Some(p)) = (std::env::var("RANDOM_SPOT_TABLE"), &spot, &spot_det) {
        let mut rows = String::new();
        for i in 0..n {
            if let (Some(b), Some(p)) = (b[i], p[i]) {
                let det = usize::from(b.deterministic);
                rows += &format!("{seed} {} {det} {} {}\n", b.states, p.states, texts[i]);
            }
        }
        let appended = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .and_then(|mut f| f.write_all(rows.as_bytes()));
        if let Err(e) = appended {
            eprintln!("cannot append to {path}: {e}");
        }
    }
    if spot.is_none()
        && let Some((b, p)) = recorded_spot_sizes(seed, &texts)
    {
        println!("(Spot not found: its sizes recorded in data/spot_sizes.txt)");
        spot = Some(b);
        spot_det = Some(p);
    }

    if let Ok(path) = std::env::var("RANDOM_CSV") {
        let mut csv = String::from("formula,ours,spot_d_b,spot_deterministic,spot_d_p,ms\n");
        for i in 0..n {
            let cell = |x: Option<usize>| x.map(|s| s.to_string()).unwrap_or_default();
            let theirs = spot.as_ref().and_then(|s| s[i]);
            let det = spot_det.as_ref().and_then(|s| s[i]);
            csv += &format!(
                "\"{}\",{},{},{},{},{:.3}\n",
                texts[i],
                cell(ours[i]),
                cell(theirs.map(|t| t.states)),
                cell(theirs.map(|t| usize::from(t.deterministic))),
                cell(det.map(|t| t.states)),
                millis[i]
            );
        }
        if let Err(e) = std::fs::write(&path, csv) {
            eprintln!("cannot write {path}: {e}");
        }
    }

    let total: usize = ours.iter().flatten().sum();
    let mut sorted = millis.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    println!(
        "{n} random formulae (seed {seed}, 4 atoms, tree size 15–30): {total} live states in all, \
         {failed} not translated; translate median {:.3} ms, p99 {:.1} ms, max {:.1} ms",
        sorted[n / 2],
        sorted[(n * 99 / 100).min(n - 1)],
        sorted[n - 1]
    );
    let mut largest: Vec<usize> = (0..n).filter(|&i| ours[i].is_some()).collect();
    largest.sort_by_key(|&i| std::cmp::Reverse(ours[i]));
    println!("largest:");
    for &i in largest.iter().take(5) {
        println!("  {:>5} states  {}", ours[i].unwrap_or(0), texts[i]);
    }
    let Some(spot) = spot else {
        println!("(Spot's ltl2tgba not found and no recorded sizes for this set: no comparison)");
        return;
    };
    let both: Vec<(usize, usize, Spot)> = (0..n)
        .filter_map(|i| Some((i, ours[i]?, spot[i]?)))
        .collect();
    let summary = |rows: &[&(usize, usize, Spot)]| {
        let (mine, theirs) = rows
            .iter()
            .fold((0, 0), |(a, b), &&(_, x, y)| (a + x, b + y.states));
        let larger = rows.iter().filter(|&&&(_, x, y)| x > y.states).count();
        let smaller = rows.iter().filter(|&&&(_, x, y)| x < y.states).count();
        let twice = rows.iter().filter(|&&&(_, x, y)| x > 2 * y.states).count();
        format!(
            "{} formulae: {mine} states vs {theirs} ({:.3}×); larger on {larger}, smaller on {smaller}, more than 2× on {twice}",
            rows.len(),
            mine as f64 / theirs.max(1) as f64
        )
    };
    let all: Vec<_> = both.iter().collect();
    let (det, nondet): (Vec<_>, Vec<_>) = both.iter().partition(|r| r.2.deterministic);
    println!("against ltl2tgba -D -B on {}", summary(&all));
    println!("  where Spot's is deterministic, {}", summary(&det));
    println!("  where Spot's is not, {}", summary(&nondet));
    if let Some(spot_det) = &spot_det {
        // The same formulae against Spot's deterministic automata: ours are deterministic but
        // for ε-jumps.
        let against_det = |rows: &[&(usize, usize, Spot)]| {
            let rows: Vec<(usize, usize, Spot)> = rows
                .iter()
                .filter_map(|&&(i, x, _)| Some((i, x, spot_det[i]?)))
                .collect();
            summary(&rows.iter().collect::<Vec<_>>())
        };
        println!(
            "against ltl2tgba -D -P (deterministic parity) on {}",
            against_det(&all)
        );
        println!(
            "  where Spot's Büchi automaton is not deterministic, {}",
            against_det(&nondet)
        );
    }
    let mut worst = both.clone();
    worst.sort_by(|a, b| (b.1 * a.2.states).cmp(&(a.1 * b.2.states)));
    println!("worst ratios:");
    for &(i, x, y) in worst.iter().take(5) {
        let kind = if y.deterministic {
            "deterministic"
        } else {
            "nondeterministic"
        };
        println!("  {x:>5} vs {:>4} ({kind})  {}", y.states, texts[i]);
    }
}

/// A portfolio member's choice from the environment: `never`, `always`, or the default
/// `smaller`.
fn member(var: &str) -> Member {
    match std::env::var(var).as_deref() {
        Ok("never") => Member::Never,
        Ok("always") => Member::Always,
        _ => Member::Smaller,
    }
}
