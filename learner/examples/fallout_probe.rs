//! How goal-directed is a FalloutWorld policy? For (agent cell, goal cell) pairs on an empty
//! radiation map and the task `F loc(goal)` (every cell one or two cells from each goal, 4,000
//! random pairs for the farther distances), it prints, by Manhattan distance, how often
//! the most likely action shortens the path, the probability mass on such actions next to the
//! mass a uniform policy puts there (0.2 per shortening move), and the critic's value (mean ±
//! std over the states: a critic that tells the distance falls by about a factor γ per cell).
//!
//! With `--fit STEPS`, the weights file gives only the network's configuration: a fresh
//! network of that shape is fitted to the shortest-path moves on the training cells by
//! cross-entropy (`STEPS` Adam steps of `--batch` samples, default 1024, at `--lr`, default
//! 5·10⁻⁴) and measured instead: what the network can represent, apart from what RL taught it
//! (with `--disjunction`, fitted to tasks of one or two goals). `--net NET.json` fits a network
//! of that configuration (a `net.json`, e.g. with other sizes) instead.
//!
//! With `--disjunction`, the same states carry two goals instead, the task `F (loc(g) | loc(h))`
//! with `g` the nearer: by the distance to `g`, how often the greedy move heads for `g`
//! (what shortens the path), for `h` only, or for neither, beside `F loc(g)` on the same
//! states; and each task's mass on the moves towards `g` and critic's value.
//!
//! `cargo run --release -p learner --example fallout_probe -- RUN/final.safetensors [--unseen] [--disjunction] [--fit STEPS [--batch N] [--lr X] [--net NET.json]]`

use actor::env::fallout::ACTIONS;
use actor::propsets::checkerboard;
use learner::probe::{GoalBatch, GoalPair, HEAD, fit_shortest_moves};
use policy::burn::prelude::Device;
use policy::burn::tensor::activation::softmax;
use policy::layers::to_vec;
use policy::weights;
use policy::{ActorCritic, NetConfig};
use rand::SeedableRng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: fallout_probe WEIGHTS.safetensors [--unseen] [--disjunction] [--fit STEPS [--batch N] [--lr X] [--net NET.json]]";
    let option = |name: &str| -> Result<Option<&str>, String> {
        match args.iter().position(|a| a == name) {
            None => Ok(None),
            Some(i) => match args.get(i + 1) {
                Some(v) => Ok(Some(v.as_str())),
                None => Err(format!("{name} needs a value; {usage}")),
            },
        }
    };
    let number = |name: &str, default: f64| -> Result<f64, String> {
        option(name)?.map_or(Ok(default), |v| {
            v.parse().map_err(|e| format!("{name} {v}: {e}; {usage}"))
        })
    };
    let fit = option("--fit")?
        .map(|v| v.parse::<usize>().map_err(|e| format!("--fit {v}: {e}")))
        .transpose()?;
    let (fit_batch, lr) = (number("--batch", 1024.0)? as usize, number("--lr", 5e-4)?);
    let values = [
        option("--fit")?,
        option("--batch")?,
        option("--lr")?,
        option("--net")?,
    ];
    let path = args
        .iter()
        .find(|a| !a.starts_with("--") && !values.contains(&Some(a.as_str())))
        .ok_or(usage)?;
    let unseen = args.iter().any(|a| a == "--unseen");
    let disjunctions = args.iter().any(|a| a == "--disjunction");
    let goals = checkerboard(usize::from(unseen));
    let bytes = std::fs::read(path).map_err(|e| format!("{path}: {e}"))?;
    let (_, mut net) = weights::read_header(&bytes)?;
    // A network configuration to fit instead of the weights file's (a variant's sizes).
    if let Some(file) = option("--net")? {
        if fit.is_none() {
            return Err(format!("--net {file} needs --fit; {usage}").into());
        }
        let text = std::fs::read_to_string(file).map_err(|e| format!("{file}: {e}"))?;
        net = serde_json::from_str(&text).map_err(|e| format!("{file}: {e}"))?;
    }

    let (dev, model) = match fit {
        None => {
            let dev = policy::cpu_device();
            let mut model = weights::build(&net, &dev, 0);
            weights::load(&mut model, &bytes)?;
            (dev, model)
        }
        Some(steps) => {
            let dev = policy::cpu_device().autodiff();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
            let fresh = weights::build(&net, &dev, 5);
            let train = checkerboard(0);
            // With --disjunction the fit sees one or two goals per task, as it is tested.
            let max_goals = if disjunctions { 2 } else { 1 };
            let fitted = fit_shortest_moves(
                fresh, &net, &dev, &train, max_goals, steps, fit_batch, lr, &mut rng,
            );
            println!(
                "a fresh network of {path}'s shape, fitted to the shortest moves on the training cells (up to {max_goals} goals per task): {steps} steps of {fit_batch} at lr {lr}"
            );
            (dev, fitted)
        }
    };

    if disjunctions {
        // A fitted network is measured on the cells it was fitted on as well.
        if fit.is_some() && unseen {
            println!("training cells:");
            disjunction(&model, &net, &dev, &checkerboard(0));
            println!("unseen cells:");
        }
        disjunction(&model, &net, &dev, &goals);
        return Ok(());
    }

    // Per row: greedy right, shortening mass, uniform's mass, value sum, value square sum, states.
    let mut rows = [(0f64, 0f64, 0f64, 0f64, 0f64, 0usize); 6];
    // Rows 1 and 2 from every cell near each goal, the farther rows from a uniform sample (whose
    // few near-goal states are skipped).
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let near = GoalBatch::near(&goals, 2);
    let far = GoalBatch::sample(4000, &goals, &mut rng);
    for (batch, rows_of) in [(&near, 0..2), (&far, 2..6)] {
        let (logits, value) = batch.logits_and_values(&model, &net, &dev);
        let (probs, value) = (to_vec(softmax(logits, 1)), to_vec(value));
        let greedy = batch.greedy_shortens(&probs);
        for i in 0..batch.len() {
            let p = &probs[i * HEAD..i * HEAD + ACTIONS];
            let shortens = batch.shortens[i];
            let mass: f32 = (0..ACTIONS).filter(|&k| shortens[k]).map(|k| p[k]).sum();
            let row = row_of(batch.distance[i]);
            if !rows_of.contains(&row) {
                continue;
            }
            let v = f64::from(value[i]);
            let r = &mut rows[row];
            r.0 += f64::from(u8::from(greedy[i]));
            r.1 += f64::from(mass);
            r.2 += shortens.iter().filter(|&&s| s).count() as f64 / ACTIONS as f64;
            r.3 += v;
            r.4 += v * v;
            r.5 += 1;
        }
    }
    println!(
        "| distance | greedy move shortens | mass on shortening moves | uniform policy's | critic's value | states |"
    );
    println!("|---|---|---|---|---|---|");
    for (name, (g, m, u, vs, vs2, c)) in NAMES.iter().zip(rows) {
        let c1 = c.max(1) as f64;
        let mean = vs / c1;
        let critic = match fit {
            Some(_) => "— (not fitted)".to_string(),
            None => format!(
                "{mean:.3} ± {:.3}",
                (vs2 / c1 - mean * mean).max(0.0).sqrt()
            ),
        };
        println!(
            "| {name} | {:.3} | {:.3} | {:.3} | {critic} | {c} |",
            g / c1,
            m / c1,
            u / c1
        );
    }
    Ok(())
}

/// The table's distance rows.
const NAMES: [&str; 6] = ["1", "2", "3–4", "5–8", "9–14", "15+"];

fn row_of(distance: usize) -> usize {
    match distance {
        0..=1 => 0,
        2 => 1,
        3..=4 => 2,
        5..=8 => 3,
        9..=14 => 4,
        _ => 5,
    }
}

/// The most likely of the five moves in each row of `probs` `[n, HEAD]`.
fn greedy(probs: &[f32]) -> Vec<usize> {
    probs
        .chunks(HEAD)
        .map(|p| {
            (0..ACTIONS)
                .max_by(|&x, &y| p[x].total_cmp(&p[y]))
                .unwrap_or(ACTIONS - 1)
        })
        .collect()
}

/// The `--disjunction` table: `F (loc(g) | loc(h))` against `F loc(g)` on the same states.
fn disjunction(model: &ActorCritic, net: &NetConfig, dev: &Device, goals: &[[u8; 2]]) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut pairs = GoalPair::near(goals, 2, &mut rng);
    let near = pairs.len();
    pairs.extend(GoalPair::sample(4000, goals, &mut rng));
    let [any, nearer, farther] = GoalPair::batches(&pairs);
    let run = |b: &GoalBatch| {
        let (logits, value) = b.logits_and_values(model, net, dev);
        (to_vec(softmax(logits, 1)), to_vec(value))
    };
    let ((p_any, v_any), (p_one, v_one)) = (run(&any), run(&nearer));
    let (g_any, g_one) = (greedy(&p_any), greedy(&p_one));
    // Per row: single right, disjunction to g, to h only, neither, mass single, mass
    // disjunction, value single, value disjunction, states.
    let mut rows = [[0f64; 9]; 6];
    for i in 0..pairs.len() {
        let row = row_of(any.distance[i]);
        // Rows 1 and 2 from every cell near each goal, the farther rows from the sample.
        if (i < near) != (row < 2) {
            continue;
        }
        let to_g = nearer.shortens[i];
        let to_h = farther.shortens[i];
        let mass = |p: &[f32]| -> f64 {
            (0..ACTIONS)
                .filter(|&k| to_g[k])
                .map(|k| f64::from(p[i * HEAD + k]))
                .sum()
        };
        let r = &mut rows[row];
        r[0] += f64::from(u8::from(to_g[g_one[i]]));
        let k = g_any[i];
        r[1] += f64::from(u8::from(to_g[k]));
        r[2] += f64::from(u8::from(!to_g[k] && to_h[k]));
        r[3] += f64::from(u8::from(!to_g[k] && !to_h[k]));
        r[4] += mass(&p_one);
        r[5] += mass(&p_any);
        r[6] += f64::from(v_one[i]);
        r[7] += f64::from(v_any[i]);
        r[8] += 1.0;
    }
    println!(
        "| distance to g | F loc(g): greedy towards g | F (loc(g) \\| loc(h)): greedy towards g | towards h only | neither | mass towards g, F loc(g) / disjunction | critic, F loc(g) / disjunction | states |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (name, r) in NAMES.iter().zip(rows) {
        let c = r[8].max(1.0);
        println!(
            "| {name} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} / {:.3} | {:.3} / {:.3} | {} |",
            r[0] / c,
            r[1] / c,
            r[2] / c,
            r[3] / c,
            r[4] / c,
            r[5] / c,
            r[6] / c,
            r[7] / c,
            r[8]
        );
    }
}
