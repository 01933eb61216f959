use automaton_service::{Options, translate};
fn main() {
    let text = std::fs::read_to_string("../../shared/paper/formulas.toml").unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let anchors = std::fs::read_to_string("../../shared/anchors/rabinizer4_sizes.txt").unwrap();
    let mut rab = std::collections::HashMap::new();
    for l in anchors.lines().filter(|l| !l.starts_with('#')) {
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() >= 6 {
            rab.insert(
                f[0].to_string(),
                (
                    f[2].parse::<usize>().unwrap(),
                    f[4].parse::<usize>().unwrap(),
                ),
            );
        }
    }
    let args: Vec<String> = std::env::args().collect();
    for spec in v["spec"].as_array().unwrap() {
        let name = spec["name"].as_str().unwrap();
        if args.len() > 1 && !args[1..].iter().any(|a| a == name) {
            continue;
        }
        let f = spec["formula"].as_str().unwrap();
        let t = std::time::Instant::now();
        let a = translate(f, &Options::default()).unwrap();
        let dt = t.elapsed();
        let (rs, re) = rab[name];
        let mark = if a.num_live_states() > rs {
            "WORSE"
        } else {
            ""
        };
        println!(
            "{name:6} live {:3} (rab {rs:3}) eps {} (rab {re}) edges {:3} {:8.3}ms finite={} {mark}",
            a.num_live_states(),
            a.num_epsilon(),
            a.num_live_edges(),
            dt.as_secs_f64() * 1e3,
            a.finite
        );
        if args.len() > 1 {
            for (i, s) in a.states.iter().enumerate() {
                println!(
                    "  {i} [{:?}] {}  eps={:?}",
                    s.component, s.description, s.epsilon
                );
                for e in &s.edges {
                    println!(
                        "     -> {} [{}]{}",
                        e.to,
                        e.formula,
                        if e.accepting { " {0}" } else { "" }
                    );
                }
            }
        }
    }
}
