#[path = "../tests/common/mod.rs"]
mod common;
use automaton_service::{Options, translate_ltl};
use proptest::strategy::{Strategy, ValueTree};
use proptest::test_runner::TestRunner;
fn main() {
    let mut runner = TestRunner::deterministic();
    let strat = common::formula(4, 5);
    let (mut eps, mut states, mut maxs, mut n, mut det) = (0, 0, 0, 0, 0);
    let mut worst = (0.0, String::new());
    let t0 = std::time::Instant::now();
    for _ in 0..5000 {
        let f = strat.new_tree(&mut runner).unwrap().current();
        let t = std::time::Instant::now();
        let a = translate_ltl(&f, "", &Options::default()).unwrap();
        let dt = t.elapsed().as_secs_f64();
        if dt > worst.0 {
            worst = (dt, f.to_string());
        }
        n += 1;
        states += a.num_states();
        maxs = maxs.max(a.num_states());
        if a.num_epsilon() > 0 {
            eps += 1;
        }
        if a.deterministic {
            det += 1;
        }
    }
    println!(
        "n={n} mean states {:.2} max {maxs} with-eps {eps} det {det} total {:.2}s worst {:.2}ms {}",
        states as f64 / n as f64,
        t0.elapsed().as_secs_f64(),
        worst.0 * 1e3,
        worst.1
    );
}
