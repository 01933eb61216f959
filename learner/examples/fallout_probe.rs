//! How goal-directed is a FalloutWorld policy? For random (agent cell, goal cell) pairs on an
//! empty radiation map and the task `F loc(goal)`, it prints, by Manhattan distance, how often
//! the most likely action shortens the path and the probability mass on such actions, next to
//! the mass a uniform policy puts there (0.2 per shortening move).
//!
//! `cargo run --release -p learner --example fallout_probe -- RUN/checkpoint/weights.safetensors [--unseen]`

use actor::env::fallout::ACTIONS;
use actor::propsets::checkerboard;
use learner::probe::{GoalBatch, HEAD};
use policy::burn::tensor::activation::softmax;
use policy::layers::to_vec;
use policy::weights;
use rand::SeedableRng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .ok_or("usage: fallout_probe WEIGHTS.safetensors [--unseen]")?;
    let goals = checkerboard(usize::from(args.iter().any(|a| a == "--unseen")));
    let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    let (_, net) = weights::read_header(&bytes)?;
    let dev = policy::cpu_device();
    let mut model = weights::build(&net, &dev, 0);
    weights::load(&mut model, &bytes)?;

    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let batch = GoalBatch::sample(4000, &goals, &mut rng);
    let probs = to_vec(softmax(batch.logits(&model, &net, &dev), 1));
    let greedy = batch.greedy_shortens(&probs);

    let names = ["1", "2", "3–4", "5–8", "9–14", "15+"];
    let mut rows = [(0f64, 0f64, 0f64, 0usize); 6];
    for i in 0..batch.len() {
        let p = &probs[i * HEAD..i * HEAD + ACTIONS];
        let shortens = batch.shortens[i];
        let mass: f32 = (0..ACTIONS).filter(|&k| shortens[k]).map(|k| p[k]).sum();
        let row = match batch.distance[i] {
            1 => 0,
            2 => 1,
            3..=4 => 2,
            5..=8 => 3,
            9..=14 => 4,
            _ => 5,
        };
        rows[row].0 += f64::from(u8::from(greedy[i]));
        rows[row].1 += f64::from(mass);
        rows[row].2 += shortens.iter().filter(|&&s| s).count() as f64 / ACTIONS as f64;
        rows[row].3 += 1;
    }
    println!(
        "| distance | greedy move shortens | mass on shortening moves | uniform policy's | states |"
    );
    println!("|---|---|---|---|---|");
    for (name, (g, m, u, c)) in names.iter().zip(rows) {
        let c1 = c.max(1) as f64;
        println!(
            "| {name} | {:.3} | {:.3} | {:.3} | {c} |",
            g / c1,
            m / c1,
            u / c1
        );
    }
    Ok(())
}
