//! How goal-directed is a FalloutWorld policy? For random (agent cell, goal cell) pairs on an
//! empty radiation map and the task `F loc(goal)`, it prints, by Manhattan distance, how often
//! the most likely action shortens the path and the probability mass on such actions, next to
//! the mass a uniform policy puts there (0.2 per shortening move).
//!
//! `cargo run --release -p learner --example fallout_probe -- RUN/checkpoint/weights.safetensors [--unseen]`

use actor::env::fallout::{CELLS, SIDE};
use actor::propsets::checkerboard;
use policy::burn::prelude::*;
use policy::burn::tensor::activation::softmax;
use policy::distribution::mask_logits;
use policy::layers::{floats, ints, to_vec};
use policy::{EncodedTensors, TaskContext, encode, weights};
use proto::{BoolFormula, Proposition, ReachAvoid, Sequence};
use rand::{Rng, SeedableRng};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .ok_or("usage: fallout_probe WEIGHTS.safetensors [--unseen]")?;
    let goals = checkerboard(usize::from(args.iter().any(|a| a == "--unseen")));
    let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    let (_, net) = weights::read_header(&bytes)?;
    let dev = Device::flex();
    let mut model = weights::build(&net, &dev);
    weights::load(&mut model, &bytes)?;

    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let n = 4000;
    let mut obs = vec![0f32; n * 2 * CELLS];
    let (mut sequences, mut props, mut shortens, mut dist) = (vec![], vec![], vec![], vec![]);
    for i in 0..n {
        let [gx, gy] = goals[rng.random_range(0..goals.len())].map(usize::from);
        let (ax, ay) = loop {
            let (x, y) = (rng.random_range(0..SIDE), rng.random_range(0..SIDE));
            if (x, y) != (gx, gy) {
                break (x, y);
            }
        };
        obs[i * 2 * CELLS + ay * SIDE + ax] = 1.0;
        shortens.push([gy > ay, gy < ay, gx < ax, gx > ax, false]);
        dist.push(ax.abs_diff(gx) + ay.abs_diff(gy));
        let p = Proposition::instance("loc", vec![gx as f64, gy as f64]);
        sequences.push(Sequence::new(vec![ReachAvoid {
            reach: BoolFormula::Prop(p.clone()),
            avoid: BoolFormula::False,
        }]));
        props.push(vec![p]);
    }
    let contexts: Vec<TaskContext<'_>> = (0..n)
        .map(|i| TaskContext {
            sequence: &sequences[i],
            props: &props[i],
        })
        .collect();
    let enc = EncodedTensors::new(&net, &encode(&net, &contexts), &dev);
    let out = model.forward(
        floats(obs, [n, 2 * CELLS], &dev),
        &enc,
        ints((0..n as i64).collect(), &dev),
    );
    let probs = to_vec(softmax(
        mask_logits(out.head, Tensor::zeros([n, 1], &dev)),
        1,
    ));

    let names = ["1", "2", "3–4", "5–8", "9–14", "15+"];
    let mut rows = [(0f64, 0f64, 0f64, 0usize); 6];
    for i in 0..n {
        let p = &probs[i * 6..i * 6 + 5];
        let best = (0..5).max_by(|&x, &y| p[x].total_cmp(&p[y])).unwrap_or(4);
        let mass: f32 = (0..5).filter(|&k| shortens[i][k]).map(|k| p[k]).sum();
        let row = match dist[i] {
            1 => 0,
            2 => 1,
            3..=4 => 2,
            5..=8 => 3,
            9..=14 => 4,
            _ => 5,
        };
        rows[row].0 += f64::from(u8::from(shortens[i][best]));
        rows[row].1 += f64::from(mass);
        rows[row].2 += shortens[i].iter().filter(|&&s| s).count() as f64 / 5.0;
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
