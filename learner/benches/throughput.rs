//! Network throughput next to the machine's FLOP bound.
//!
//! `cargo bench -p learner --bench throughput` prints:
//! - sgemm GFLOP/s (matrixmultiply, 4096×512×512, a block of rows per core) and burn-flex's matmul on the
//!   same shape;
//! - learner samples/s: one PPO minibatch step (forward, backward, global clip, Adam) on
//!   32,768 XYZEnv samples with paper-size PlatoLTL networks, and the ratio of its dense FLOP
//!   rate to sgemm's;
//! - actor inference samples/s: the forward pass for a batch of environments, with the
//!   sequence embeddings cached as actors do: burn's forward, and the fused one actors run
//!   (`policy::dense`), which the PyTorch ratios use.
//!
//! With `PLATO_TORCH_PYTHON=/path/to/python` (an environment with `bench/requirements.txt`),
//! it then runs `bench/torch_reference.py`, the same networks and step in PyTorch, on as many
//! threads (`RAYON_NUM_THREADS`, default: all cores), and prints ours as a ratio of PyTorch's
//! float32 and bfloat16 figures, measured back to back in one run.

use std::time::Instant;

use learner::{Ppo, PpoConfig};
use policy::burn::prelude::*;
use policy::dense::DensePolicy;
use policy::layers::{floats, ints, to_vec};
use policy::{ActorCritic, EncodedTensors, Method, NetConfig, TaskContext, encode, weights};
use proto::{BoolFormula, Context, Proposition, ReachAvoid, Sequence, TrajectoryBatch};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// sgemm on every core: matrixmultiply's single-threaded kernel on one block of rows per rayon
/// thread, the way `policy::dense` runs it (matrixmultiply's own threading stays off, as in the
/// product, so the fused forward is measured as actors run it).
fn sgemm_gflops() -> f64 {
    use rayon::prelude::*;
    let (m, k, n) = (4096usize, 512usize, 512usize);
    let a = vec![0.5f32; m * k];
    let b = vec![0.25f32; k * n];
    let mut c = vec![0f32; m * n];
    let rows = m.div_ceil(rayon::current_num_threads());
    let mut times = Vec::new();
    for _ in 0..7 {
        let t = Instant::now();
        c.par_chunks_mut(rows * n)
            .zip(a.par_chunks(rows * k))
            .for_each(|(c, a)| {
                let r = a.len() / k;
                // SAFETY: the pointers and strides describe live buffers of `r × k`, `k × n`
                // and `r × n` values.
                unsafe {
                    matrixmultiply::sgemm(
                        r,
                        k,
                        n,
                        1.0,
                        a.as_ptr(),
                        k as isize,
                        1,
                        b.as_ptr(),
                        n as isize,
                        1,
                        0.0,
                        c.as_mut_ptr(),
                        n as isize,
                        1,
                    );
                }
            });
        times.push(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(&c);
    2.0 * (m * k * n) as f64 / median(times) / 1e9
}

fn burn_matmul_gflops() -> f64 {
    let d = policy::cpu_device();
    let a = Tensor::<2>::ones([4096, 512], &d);
    let b = Tensor::<2>::ones([512, 512], &d);
    let mut times = Vec::new();
    for _ in 0..7 {
        let t = Instant::now();
        let c = a.clone().matmul(b.clone());
        std::hint::black_box(to_vec(c.slice([0..1, 0..1])));
        times.push(t.elapsed().as_secs_f64());
    }
    2.0 * (4096.0 * 512.0 * 512.0) / median(times) / 1e9
}

/// The paper-size PlatoLTL network for XYZEnv, as training builds it.
fn xyz_config() -> NetConfig {
    learner::setup::net_config(actor::EnvKind::Xyz, Method::Plato, true)
}

/// Multiply-accumulates per sample of the dense layers (observation MLP, actor, critic, heads).
fn dense_macs(c: &NetConfig) -> f64 {
    let s = &c.sizes;
    let mut macs = 0.0;
    let mut prev = c.obs.len();
    for &w in &s.obs_mlp {
        macs += (prev * w) as f64;
        prev = w;
    }
    let joint = prev + s.gru;
    for _ in 0..2 {
        let mut p = joint;
        for &w in &s.actor_critic {
            macs += (p * w) as f64;
            p = w;
        }
    }
    let h = *s.actor_critic.last().unwrap_or(&joint);
    macs + (h * (3 + 3 + 1 + 1)) as f64
}

fn random_sequence(i: usize) -> Sequence {
    let p = |j: usize| {
        let x = ((i * 7 + j * 13) % 17) as f64 / 8.5 - 1.0;
        Proposition::instance("pos", vec![x, -x * 0.5, 0.3])
    };
    let steps = (0..1 + i % 3)
        .map(|j| ReachAvoid {
            reach: BoolFormula::Prop(p(j)),
            avoid: if j % 2 == 0 {
                BoolFormula::False
            } else {
                BoolFormula::Prop(p(j + 5))
            },
        })
        .collect();
    Sequence::new(steps)
}

/// Runs the PyTorch reference with `python` on `threads` threads; its last line is JSON.
fn torch_reference(python: &str, threads: usize) -> Result<serde_json::Value, String> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../bench/torch_reference.py");
    let out = std::process::Command::new(python)
        .args([script, "--threads", &threads.to_string()])
        .output()
        .map_err(|e| format!("running {python} {script}: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "{script} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last().unwrap_or("");
    serde_json::from_str(last).map_err(|e| format!("reading {script}'s output: {e}"))
}

fn main() {
    // As the learner and actor binaries run.
    let kept = policy::heap::keep_freed_tensor_memory();
    let threads = std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    println!("threads: {threads}; freed tensor memory kept in the heap: {kept}");
    let one = sgemm_gflops();
    let burn_mm = burn_matmul_gflops();
    println!("sgemm 4096x512x512 (matrixmultiply): {one:.1} GFLOP/s");
    println!("burn-flex matmul 4096x512x512:       {burn_mm:.1} GFLOP/s");

    // Learner: one PPO minibatch step on 32,768 samples.
    let net = xyz_config();
    let n = 32_768;
    let contexts: Vec<Context> = (0..2_000)
        .map(|i| {
            let sequence = random_sequence(i);
            let props = sequence.propositions();
            Context { sequence, props }
        })
        .collect();
    let batch = TrajectoryBatch {
        num_envs: 128,
        num_steps: n / 128,
        obs_len: 3,
        action_width: 3,
        obs: (0..n * 3)
            .map(|i| ((i % 200) as f32 / 100.0) - 1.0)
            .collect(),
        actions: (0..n * 3).map(|i| ((i % 97) as f32 / 48.5) - 1.0).collect(),
        took_eps: vec![false; n],
        eps_allowed: vec![false; n],
        log_probs: vec![-2.0; n],
        values: vec![0.1; n],
        rewards: (0..n)
            .map(|i| if i % 50 == 0 { 1.0 } else { 0.0 })
            .collect(),
        dones: (0..n).map(|i| i % 50 == 0).collect(),
        truncated: vec![false; n],
        final_values: vec![0.0; n],
        context_of: (0..n).map(|i| (i % contexts.len()) as u32).collect(),
        contexts,
        next_values: vec![0.0; 128],
        ..TrajectoryBatch::default()
    };
    let ppo_config = PpoConfig {
        num_envs: 128,
        num_steps: n / 128,
        epochs: 1,
        minibatch_size: n,
        ..PpoConfig::paper_continuous()
    };
    let mut ppo = Ppo::new(ppo_config, net.clone(), 1);
    let mut times = Vec::new();
    // The first update also allocates; the median of five is the steady state.
    for _ in 0..5 {
        let stats = ppo.update(std::slice::from_ref(&batch));
        times.push(f64::from(stats.seconds));
    }
    let sps = n as f64 / median(times);
    let macs = dense_macs(&net);
    let train_gflops = sps * macs * 2.0 * 3.0 / 1e9;
    println!(
        "learner (PPO minibatch 32768, fwd+bwd+Adam, paper nets): {sps:.0} samples/s = {train_gflops:.1} GFLOP/s dense = {:.0}% of sgemm",
        100.0 * train_gflops / one
    );

    let learner_sps = sps;
    let mut inference_sps = Vec::new();

    // Actor inference with cached sequence embeddings.
    let device = policy::cpu_device();
    let model: ActorCritic = weights::build(&net, &device, 0);
    for b in [128usize, 1024] {
        let seqs: Vec<Sequence> = (0..16).map(random_sequence).collect();
        let props: Vec<Vec<Proposition>> = seqs.iter().map(|s| s.propositions()).collect();
        let ctxs: Vec<TaskContext<'_>> = seqs
            .iter()
            .zip(&props)
            .map(|(s, p)| TaskContext {
                sequence: s,
                props: p,
                origin: None,
            })
            .collect();
        let enc = EncodedTensors::new(&net, &encode(&net, &ctxs), &device);
        let emb = model.embed_sequences(&enc);
        let ctx_of = ints((0..b as i64).map(|i| i % 16).collect(), &device);
        let obs = floats(vec![0.1; b * 3], [b, 3], &device);
        let mut times = Vec::new();
        for _ in 0..20 {
            let t = Instant::now();
            let out =
                model.forward_embedded(obs.clone(), emb.clone().select(0, ctx_of.clone()), None);
            std::hint::black_box(to_vec(out.head));
            times.push(t.elapsed().as_secs_f64());
        }
        let burn_sps = b as f64 / median(times);
        println!(
            "actor inference, burn's forward (batch {b}): {burn_sps:.0} samples/s = {:.1} GFLOP/s = {:.0}% of sgemm",
            burn_sps * macs * 2.0 / 1e9,
            100.0 * burn_sps * macs * 2.0 / 1e9 / one
        );
        // What actors run (`policy::dense`): the same weights fused, the cached embeddings
        // gathered per sample inside the timing.
        let dense = DensePolicy::from_model(&model).expect("XYZEnv's MLP observation embedding");
        let table = to_vec(emb.clone());
        let gru = net.sizes.gru;
        let obs = vec![0.1f32; b * 3];
        let mut times = Vec::new();
        for _ in 0..20 {
            let t = Instant::now();
            let seq: Vec<f32> = (0..b)
                .flat_map(|i| table[(i % 16) * gru..(i % 16 + 1) * gru].iter().copied())
                .collect();
            std::hint::black_box(dense.forward(&obs, &seq, &[], b));
            times.push(t.elapsed().as_secs_f64());
        }
        let isps = b as f64 / median(times);
        inference_sps.push((b, isps));
        println!(
            "actor inference, fused as actors run it (batch {b}): {isps:.0} samples/s = {:.1} GFLOP/s = {:.0}% of sgemm; {:.2}x burn's",
            isps * macs * 2.0 / 1e9,
            100.0 * isps * macs * 2.0 / 1e9 / one,
            isps / burn_sps
        );
    }
    println!(
        "FLOP bound for XYZ training (≈{:.1} MFLOP/step: rollout + 5 epochs): {:.0} steps/s",
        macs * 2.0 * 16.0 / 1e6,
        one * 1e9 / (macs * 2.0 * 16.0)
    );
    let Ok(python) = std::env::var("PLATO_TORCH_PYTHON") else {
        return;
    };
    match torch_reference(&python, threads) {
        Err(e) => println!("PyTorch reference not run: {e}"),
        Ok(t) => {
            let get = |k: &str| t.get(k).and_then(serde_json::Value::as_f64);
            println!(
                "PyTorch {} on {threads} threads (same step, run just after):",
                t.get("torch").and_then(|v| v.as_str()).unwrap_or("?")
            );
            for precision in ["f32", "bf16"] {
                if let Some(x) = get(&format!("learner_{precision}")) {
                    println!(
                        "  learner {precision}: {x:.0} samples/s; ours = {:.2}x",
                        learner_sps / x
                    );
                }
                for (b, ours) in &inference_sps {
                    if let Some(x) = get(&format!("inference{b}_{precision}")) {
                        println!(
                            "  inference batch {b} {precision}: {x:.0} samples/s; ours = {:.2}x",
                            ours / x
                        );
                    }
                }
            }
            if let Some(g) = get("matmul_f32_gflops") {
                println!("  matmul 4096x512x512 f32: {g:.1} GFLOP/s");
            }
        }
    }
}
