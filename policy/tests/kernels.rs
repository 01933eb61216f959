//! The backend's f32 matrix products against an exact reference.
//!
//! The gradient checks run in f64, so they never reach the f32 kernels that training uses, and
//! those kernels change with the backend and its CPU features (AVX2, AVX-512, OpenBLAS). Here
//! every product a network makes (plain, with either operand transposed as autodiff's backward
//! pass does, batched, and at the widths of the paper's and the CPU networks) is compared with
//! an f64 sum over the same f32 inputs, within f32 rounding of the sum of `|a·b|`.

use policy::burn::prelude::Tensor;
use policy::layers::{floats, to_vec};
use proptest::prelude::*;

/// Deterministic values in [-1, 1) with both signs and varied magnitudes.
fn values(n: usize, seed: u64) -> Vec<f32> {
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            ((x >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        })
        .collect()
}

/// `C = A·B` for row-major `a` (m×k) and `b` (k×n), in f64, with `Σ|a·b|` per entry.
fn reference(a: &[f32], b: &[f32], m: usize, k: usize, n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut c = vec![0.0; m * n];
    let mut mag = vec![0.0; m * n];
    for i in 0..m {
        for p in 0..k {
            let x = f64::from(a[i * k + p]);
            for j in 0..n {
                let y = f64::from(b[p * n + j]);
                c[i * n + j] += x * y;
                mag[i * n + j] += (x * y).abs();
            }
        }
    }
    (c, mag)
}

fn transpose(v: &[f32], rows: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0; v.len()];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = v[r * cols + c];
        }
    }
    t
}

/// How an operand reaches the kernel: as stored, as the `.transpose()` view of its transpose
/// (autodiff's backward layouts), or as a column window of a wider tensor (a row stride larger
/// than its width and a start offset, as slices of the GRU's steps and of concatenations are).
#[derive(Clone, Copy, Debug)]
enum Layout {
    Plain,
    Transposed,
    Window { pad: usize, offset: usize },
}

fn operand(v: &[f32], rows: usize, cols: usize, layout: Layout) -> Tensor<2> {
    let d = policy::cpu_device();
    match layout {
        Layout::Plain => floats(v.to_vec(), [rows, cols], &d),
        Layout::Transposed => floats(transpose(v, rows, cols), [cols, rows], &d).transpose(),
        Layout::Window { pad, offset } => {
            let wide_cols = cols + pad;
            let mut wide = values(rows * wide_cols, 77);
            for r in 0..rows {
                wide[r * wide_cols + offset..r * wide_cols + offset + cols]
                    .copy_from_slice(&v[r * cols..(r + 1) * cols]);
            }
            floats(wide, [rows, wide_cols], &d).slice([0..rows, offset..offset + cols])
        }
    }
}

/// Leaves freed heap memory of `len` floats holding NaN: a kernel that reads its output buffer
/// before writing it (burn-flex's outputs are uninitialised) then returns NaN.
fn poison_heap(len: usize) {
    let garbage = vec![f32::NAN; len];
    std::hint::black_box(&garbage);
}

fn backend_matmul(
    a: &[f32],
    b: &[f32],
    (m, k, n): (usize, usize, usize),
    la: Layout,
    lb: Layout,
) -> Vec<f32> {
    let (lhs, rhs) = (operand(a, m, k, la), operand(b, k, n, lb));
    poison_heap(m * n);
    to_vec(lhs.matmul(rhs))
}

fn check(got: &[f32], want: &[f64], mag: &[f64], k: usize, what: &str) -> Result<(), String> {
    if got.len() != want.len() {
        return Err(format!("{what}: {} values, want {}", got.len(), want.len()));
    }
    // Any summation order is within k·ε·Σ|a·b| of the exact value (ε = 2^-24), plus the
    // rounding of the result itself.
    let eps = f64::from(f32::EPSILON) / 2.0;
    for (i, ((&g, &w), &s)) in got.iter().zip(want).zip(mag).enumerate() {
        let tol = (k as f64 + 2.0) * eps * s + eps * w.abs() + 1e-30;
        if (f64::from(g) - w).abs() > tol {
            return Err(format!(
                "{what}: entry {i} is {g}, exact {w} (tolerance {tol:e})"
            ));
        }
    }
    Ok(())
}

fn product_is_exact(
    m: usize,
    k: usize,
    n: usize,
    la: Layout,
    lb: Layout,
    seed: u64,
) -> Result<(), String> {
    let a = values(m * k, seed);
    let b = values(k * n, seed ^ 0xABCD);
    let (want, mag) = reference(&a, &b, m, k, n);
    let got = backend_matmul(&a, &b, (m, k, n), la, lb);
    check(
        &got,
        &want,
        &mag,
        k,
        &format!("{m}x{k} ({la:?}) · {k}x{n} ({lb:?})"),
    )
}

fn layout() -> impl Strategy<Value = Layout> {
    prop_oneof![
        Just(Layout::Plain),
        Just(Layout::Transposed),
        (1usize..40)
            .prop_flat_map(|pad| (Just(pad), 0..=pad))
            .prop_map(|(pad, offset)| Layout::Window { pad, offset }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Small and odd shapes: every microkernel edge (partial rows, partial columns, k
    /// remainders) of a 16×6, 32×6 or 48×8 register tile.
    #[test]
    fn small_products_match_the_exact_sum(
        m in 1usize..80, k in 1usize..80, n in 1usize..80,
        la in layout(), lb in layout(), seed in any::<u64>(),
    ) {
        product_is_exact(m, k, n, la, lb, seed).map_err(TestCaseError::fail)?;
    }
}

/// The layers of the networks that training runs: the first observation layer (k = 3), the
/// paper's widths (256, 320 = 256 + 64, 512), the CPU widths (64, 96) and a minibatch of
/// several thousand rows, which the kernels split across threads and cache blocks; each in the
/// forward layout and both backward layouts.
#[test]
fn network_shaped_products_match_the_exact_sum() {
    let shapes = [
        (4096, 3, 256),
        (2048, 256, 256),
        (1024, 320, 512),
        (1031, 512, 8),
        (3000, 96, 64),
        (4096, 64, 64),
        (4096, 16, 32),
    ];
    for (i, &(m, k, n)) in shapes.iter().enumerate() {
        // Forward x·Wᵀ-style, the weight gradient xᵀ·g and the input gradient g·W.
        use Layout::{Plain, Transposed, Window};
        product_is_exact(m, k, n, Plain, Plain, i as u64).unwrap();
        product_is_exact(k, m, n, Transposed, Plain, i as u64 + 100).unwrap();
        product_is_exact(m, n, k, Plain, Transposed, i as u64 + 200).unwrap();
        let window = Window {
            pad: 64,
            offset: 32,
        };
        product_is_exact(m, k, n, window, Plain, i as u64 + 300).unwrap();
    }
}

/// Batched products (the GCN's and GRU's per-graph and per-step blocks) against the same
/// reference, batch by batch.
#[test]
fn batched_products_match_the_exact_sum() {
    let d = policy::cpu_device();
    for &(batch, m, k, n) in &[
        (3usize, 17usize, 9usize, 33usize),
        (8, 64, 32, 64),
        (5, 1, 70, 7),
    ] {
        let a = values(batch * m * k, 5);
        let b = values(batch * k * n, 6);
        let got = to_vec(floats(a.clone(), [batch, m, k], &d).matmul(floats(
            b.clone(),
            [batch, k, n],
            &d,
        )));
        for t in 0..batch {
            let (want, mag) = reference(
                &a[t * m * k..(t + 1) * m * k],
                &b[t * k * n..(t + 1) * k * n],
                m,
                k,
                n,
            );
            check(
                &got[t * m * n..(t + 1) * m * n],
                &want,
                &mag,
                k,
                &format!("batch {t} of {batch}x{m}x{k}x{n}"),
            )
            .unwrap();
        }
    }
}
