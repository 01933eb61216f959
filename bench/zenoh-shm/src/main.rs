//! Does zenoh's shared-memory transport speed up PlatoLTL's single-host multi-process path?
//!
//! `cargo run --release --manifest-path bench/zenoh-shm/Cargo.toml` runs, for each message
//! size, a subscriber process and a publisher process on tcp loopback, once with
//! `transport/shared_memory/enabled = false` (today's product) and once with it true (zenoh's
//! implicit large-message optimisation copies each payload into a shared segment and sends a
//! descriptor). The publisher puts fresh `Vec<u8>`s with `CongestionControl::Block`, as
//! `transport::Reliable` does; the subscriber reads every payload. Prints MB/s and ms/message.
//! Sizes: an XYZ trajectory batch (0.39 MB, `cargo bench -p learner --bench wire`), paper-size
//! PlatoLTL XYZ weights (4.11 MB), and 16 and 64 MB.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use zenoh::qos::CongestionControl;
use zenoh::{Config, Wait};

const SIZES: [(&str, usize); 4] = [
    ("XYZ trajectory batch", 390_000),
    ("XYZ PlatoLTL weights", 4_110_000),
    ("16 MB", 16 << 20),
    ("64 MB", 64 << 20),
];

fn config(endpoint: &str, listen: bool, shm: bool) -> Result<Config, String> {
    let mut c = Config::default();
    let set =
        |c: &mut Config, k: &str, v: &str| c.insert_json5(k, v).map_err(|e| format!("{k}: {e}"));
    set(&mut c, "scouting/multicast/enabled", "false")?;
    let key = if listen {
        "listen/endpoints"
    } else {
        "connect/endpoints"
    };
    set(&mut c, key, &format!(r#"["{endpoint}"]"#))?;
    set(
        &mut c,
        "transport/shared_memory/enabled",
        if shm { "true" } else { "false" },
    )?;
    // The default 16 MB pool cannot hold a 64 MB message.
    set(
        &mut c,
        "transport/shared_memory/transport_optimization/pool_size",
        "268435456",
    )?;
    Ok(c)
}

fn subscribe(endpoint: &str, shm: bool, count: usize) -> Result<(), String> {
    let s = zenoh::open(config(endpoint, true, shm)?)
        .wait()
        .map_err(|e| e.to_string())?;
    let sub = s
        .declare_subscriber("bench/data")
        .wait()
        .map_err(|e| e.to_string())?;
    let mut checksum = 0u64;
    for _ in 0..count {
        let sample = sub.recv().map_err(|e| e.to_string())?;
        let bytes = sample.payload().to_bytes();
        // Read the payload, as decoding would (one byte per page is enough to fault it in).
        checksum += bytes
            .iter()
            .step_by(4096)
            .map(|&b| u64::from(b))
            .sum::<u64>();
    }
    s.put("bench/done", checksum.to_string())
        .congestion_control(CongestionControl::Block)
        .wait()
        .map_err(|e| e.to_string())?;
    std::thread::sleep(Duration::from_millis(300));
    Ok(())
}

fn publish(endpoint: &str, shm: bool, size: usize, count: usize) -> Result<f64, String> {
    let s = zenoh::open(config(endpoint, false, shm)?)
        .wait()
        .map_err(|e| e.to_string())?;
    let done = s
        .declare_subscriber("bench/done")
        .wait()
        .map_err(|e| e.to_string())?;
    let publisher = s
        .declare_publisher("bench/data")
        .congestion_control(CongestionControl::Block)
        .wait()
        .map_err(|e| e.to_string())?;
    // Let the subscriber's declaration arrive; puts before it would be routed nowhere.
    std::thread::sleep(Duration::from_millis(1500));
    let payload: Vec<u8> = (0..size).map(|i| (i % 251) as u8).collect();
    let start = Instant::now();
    for _ in 0..count {
        publisher
            .put(payload.clone())
            .wait()
            .map_err(|e| e.to_string())?;
    }
    done.recv_timeout(Duration::from_secs(120))
        .map_err(|e| e.to_string())?
        .ok_or("the subscriber never reported")?;
    Ok(start.elapsed().as_secs_f64())
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() == 5 && args[1] == "sub" {
        let count = args[4].parse().map_err(|e| format!("count: {e}"))?;
        return subscribe(&args[2], args[3] == "on", count);
    }
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    println!(
        "| message | bytes | tcp MB/s | tcp ms/msg | shared memory MB/s | shared memory ms/msg | ratio |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (k, (name, size)) in (0u16..).zip(SIZES) {
        let count = (512 << 20) / size;
        let count = count.clamp(8, 1000);
        let mut secs = [0.0; 2];
        for (i, shm) in [false, true].into_iter().enumerate() {
            let endpoint = format!("tcp/127.0.0.1:{}", 17_900 + 2 * k + i as u16);
            let mut child = Command::new(&exe)
                .args([
                    "sub",
                    &endpoint,
                    if shm { "on" } else { "off" },
                    &count.to_string(),
                ])
                .stdout(Stdio::null())
                .spawn()
                .map_err(|e| e.to_string())?;
            std::thread::sleep(Duration::from_millis(300));
            secs[i] = publish(&endpoint, shm, size, count)?;
            child.wait().map_err(|e| e.to_string())?;
        }
        let mbs = |s: f64| (size * count) as f64 / s / 1e6;
        let ms = |s: f64| s * 1e3 / count as f64;
        println!(
            "| {name} | {size} | {:.0} | {:.2} | {:.0} | {:.2} | ×{:.2} |",
            mbs(secs[0]),
            ms(secs[0]),
            mbs(secs[1]),
            ms(secs[1]),
            secs[0] / secs[1]
        );
    }
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("zenoh-shm-bench: {e}");
        std::process::exit(1);
    }
}
