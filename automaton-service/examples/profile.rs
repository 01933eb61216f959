use automaton_service::{Options, translate};
fn main() {
    let specs = proto::specs::paper_specs();
    let names: Vec<String> = std::env::args().skip(1).collect();
    for _ in 0..200 {
        for s in &specs {
            if names.is_empty() || names.contains(&s.name) {
                std::hint::black_box(translate(&s.formula, &Options::default()).unwrap());
            }
        }
    }
}
