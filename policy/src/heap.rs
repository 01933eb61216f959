//! Heap settings for processes that run the networks.

/// Keeps freed tensor buffers in the process heap instead of handing them back to the kernel.
///
/// glibc serves every allocation above its mmap threshold (at most 32 MiB) with fresh pages
/// and unmaps them on free, so each training step's large activations and convolution patches
/// fault in and zero their pages again: ≈ 9% of the cycles of the XYZ learner step and ≈ 20%
/// of FalloutWorld's, by `perf`. With mmap and trimming off, freed buffers are reused; the
/// numbers computed are the same, the peak resident memory a little higher. glibc only (a
/// no-op elsewhere); returns whether the settings took.
pub fn keep_freed_tensor_memory() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only changes allocator parameters; called before any threads start.
        unsafe {
            libc::mallopt(libc::M_MMAP_MAX, 0) == 1
                && libc::mallopt(libc::M_TRIM_THRESHOLD, libc::c_int::MAX) == 1
        }
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

/// The environment variable that keeps glibc's default heap settings (`PLATO_HEAP=default`):
/// a lower peak resident memory for slower large-tensor steps.
pub const HEAP_ENV: &str = "PLATO_HEAP";

/// What a network process does at start: [`keep_freed_tensor_memory`], unless
/// `PLATO_HEAP=default` asks for glibc's defaults. Returns whether the settings took; an
/// unknown value is a warning and the settings apply.
pub fn configure_from_env() -> bool {
    match std::env::var(HEAP_ENV).ok().as_deref() {
        Some("default") => {
            tracing::info!("{HEAP_ENV}=default: glibc's default heap settings");
            false
        }
        None | Some("") | Some("keep") => keep_freed_tensor_memory(),
        Some(other) => {
            tracing::warn!("{HEAP_ENV}={other:?} is neither 'default' nor 'keep'; using 'keep'");
            keep_freed_tensor_memory()
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    fn glibc_accepts_the_settings_and_large_buffers_still_work() {
        assert!(super::keep_freed_tensor_memory());
        // A buffer far above the old mmap threshold, freed and taken again, from the heap.
        for round in 0..3u8 {
            let v = vec![round; 64 << 20];
            assert_eq!(v[(64 << 20) - 1], round);
        }
    }
}
