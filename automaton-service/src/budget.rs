//! Per-request budgets: a deadline, a memory allowance and a cancellation flag, checked from
//! inside the construction.
//!
//! A [`Meter`] rides in the BDD manager ([`crate::bdd::Bdd`]), which every step of a
//! translation goes through: each BDD operation ticks it, and each node, cache entry, state
//! and memo entry charges the bytes it keeps (an estimate, see [`crate::bdd`] for the
//! per-entry costs). Loops that create no BDD nodes (guess enumeration, the bisimulation
//! quotient, the sequence search) tick it themselves. So one state whose BDD explodes is
//! stopped as promptly as a translation with too many states.
//!
//! When the deadline passes, the allowance is spent, the cancellation flag is raised or the
//! process heap is above its bound, the meter unwinds the stack with an [`Exceeded`] payload
//! (`std::panic::resume_unwind`, which runs no panic hook and prints nothing), and [`metered`]
//! turns that back into an error at the request's boundary. Unwinding rather than `Result`
//! because the BDD algebra is total and deeply recursive: threading an error through every
//! `and`/`or`/`ite` and their hundreds of callers would bury the construction, while node
//! creation is the one place every runaway passes through (salsa cancels queries the same
//! way). What is left behind stays consistent: a node is charged before it is created and a
//! cache entry is written after its result, so an automaton whose sequence search ran out of
//! budget can still be used. This needs `panic = "unwind"` (the default; the workspace sets
//! nothing else).

// Exceeding a budget unwinds out of the construction; with `panic = "abort"` it would end the
// process instead, so such a build is refused.
#[cfg(panic = "abort")]
compile_error!("automaton-service's request budgets need panic = \"unwind\"");

use std::fmt;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// What one request may spend: wall-clock time and (estimated) memory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget {
    pub time: Duration,
    pub memory: usize,
}

impl fmt::Display for Budget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} / {}", Seconds(self.time), Bytes(self.memory))
    }
}

/// Why a metered computation was stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Overrun {
    /// The deadline passed.
    Time,
    /// The memory allowance was spent.
    Memory,
    /// The cancellation flag was raised (the service is shutting down).
    Cancelled,
    /// The whole process's heap reached `limit` bytes.
    ProcessMemory { heap: usize, limit: usize },
    /// The work allowance ([`Meter::with_work`]) was spent: a bound on an optional attempt,
    /// counted in operations so that where it stops does not depend on the machine.
    Work,
}

/// A metered computation that was stopped, with what it had used by then.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub struct Exceeded {
    /// The budget it ran under (`None`: unlimited, so only cancellation or the process bound
    /// can stop it).
    pub budget: Option<Budget>,
    pub overrun: Overrun,
    /// Time since the budget started (for a service request: since it arrived).
    pub elapsed: Duration,
    /// Estimated bytes charged.
    pub used: usize,
}

impl fmt::Display for Exceeded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (elapsed, used) = (Seconds(self.elapsed), Bytes(self.used));
        match (self.overrun, self.budget) {
            (Overrun::Cancelled, _) => {
                write!(
                    f,
                    "was cancelled after {elapsed}: the service is shutting down"
                )
            }
            (Overrun::ProcessMemory { heap, limit }, _) => write!(
                f,
                "was stopped after {elapsed}: the service's heap ({}) reached its bound of {} \
                 (--max-memory)",
                Bytes(heap),
                Bytes(limit)
            ),
            (Overrun::Time, Some(b)) => write!(
                f,
                "exceeded its budget of {b}: out of time after {elapsed} ({used} used)"
            ),
            (Overrun::Memory, Some(b)) => write!(
                f,
                "exceeded its budget of {b}: out of memory after {elapsed} ({used} used)"
            ),
            (Overrun::Work, _) => write!(
                f,
                "was stopped after {elapsed}: its work allowance was spent"
            ),
            (Overrun::Time | Overrun::Memory, None) => {
                write!(f, "was stopped after {elapsed} ({used} used)")
            }
        }
    }
}

/// Ticks between two looks at the clock, the flag and the process heap: a check costs about
/// as much as a few BDD operations, so this keeps metering under 1% of the work while a
/// deadline is still noticed within microseconds.
const CHECK_EVERY: u32 = 1024;

/// The running allowance of one computation. [`Meter::default`] is unlimited and never
/// stops anything.
///
/// The counters take `&self` so that read-only traversals can tick too. They are atomics
/// only so that structures holding a meter stay `Sync`; one thread uses a meter at a time,
/// so they are read and written with plain relaxed loads and stores (no read-modify-write),
/// which cost what a `Cell` would.
#[derive(Debug)]
pub struct Meter {
    budget: Option<Budget>,
    started: Instant,
    deadline: Option<Instant>,
    memory_limit: usize,
    used: AtomicUsize,
    ticks: AtomicU32,
    /// Full checks so far: one per [`CHECK_EVERY`] ticks, the unit of [`Meter::work`].
    checks: AtomicU32,
    work_limit: Option<u32>,
    cancel: Option<Arc<AtomicBool>>,
    heap_limit: Option<usize>,
}

impl Clone for Meter {
    fn clone(&self) -> Self {
        Meter {
            budget: self.budget,
            started: self.started,
            deadline: self.deadline,
            memory_limit: self.memory_limit,
            used: AtomicUsize::new(self.used()),
            ticks: AtomicU32::new(self.ticks.load(Ordering::Relaxed)),
            checks: AtomicU32::new(self.work()),
            work_limit: self.work_limit,
            cancel: self.cancel.clone(),
            heap_limit: self.heap_limit,
        }
    }
}

impl Default for Meter {
    fn default() -> Self {
        Meter {
            budget: None,
            started: Instant::now(),
            deadline: None,
            memory_limit: usize::MAX,
            used: AtomicUsize::new(0),
            ticks: AtomicU32::new(0),
            checks: AtomicU32::new(0),
            work_limit: None,
            cancel: None,
            heap_limit: None,
        }
    }
}

impl Meter {
    /// A meter for `budget` counted from `started` (a service request: its arrival).
    pub fn new(budget: Budget, started: Instant) -> Meter {
        Meter {
            budget: Some(budget),
            started,
            deadline: started.checked_add(budget.time),
            memory_limit: budget.memory,
            ..Meter::default()
        }
    }

    /// Stops at `deadline` if that comes before the budget's own (a short first attempt).
    pub fn with_deadline(mut self, deadline: Instant) -> Meter {
        self.deadline = Some(self.deadline.map_or(deadline, |d| d.min(deadline)));
        self
    }

    /// Spends at most `memory` bytes if that is less than the budget's own.
    pub fn with_memory(mut self, memory: usize) -> Meter {
        self.memory_limit = self.memory_limit.min(memory);
        self
    }

    /// Stops once [`Meter::work`] reaches `work` (a deterministic bound, unlike time).
    pub fn with_work(mut self, work: u32) -> Meter {
        self.work_limit = Some(self.work_limit.map_or(work, |w| w.min(work)));
        self
    }

    /// Work done so far, in units of [`CHECK_EVERY`] ticks.
    pub fn work(&self) -> u32 {
        self.checks.load(Ordering::Relaxed)
    }

    /// Stops as soon as `flag` is raised.
    pub fn with_cancel(mut self, flag: Arc<AtomicBool>) -> Meter {
        self.cancel = Some(flag);
        self
    }

    /// Stops when the process heap, as counted by [`crate::alloc::CountingAllocator`], is
    /// above `limit` bytes (no effect where that allocator is not installed).
    pub fn with_heap_limit(mut self, limit: usize) -> Meter {
        self.heap_limit = Some(limit);
        self
    }

    /// Estimated bytes charged so far.
    pub fn used(&self) -> usize {
        self.used.load(Ordering::Relaxed)
    }

    /// When the meter stops work for time, if ever.
    pub fn deadline(&self) -> Option<Instant> {
        self.deadline
    }

    /// The budget the meter was made for (`None`: unlimited).
    pub fn budget(&self) -> Option<Budget> {
        self.budget
    }

    /// Time since the meter's start.
    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// One unit of work; every [`CHECK_EVERY`] ticks, a full [`Meter::check`].
    #[inline]
    pub fn tick(&self) {
        let ticks = self.ticks.load(Ordering::Relaxed).wrapping_add(1);
        self.ticks.store(ticks, Ordering::Relaxed);
        if ticks.is_multiple_of(CHECK_EVERY) {
            let checks = self.work().wrapping_add(1);
            self.checks.store(checks, Ordering::Relaxed);
            if self.work_limit.is_some_and(|w| checks >= w) {
                self.stop(Overrun::Work);
            }
            self.check();
        }
    }

    /// `bytes` more are kept; unwinds at once if that spends the allowance.
    #[inline]
    pub fn charge(&self, bytes: usize) {
        let used = self.used().saturating_add(bytes);
        self.used.store(used, Ordering::Relaxed);
        if used > self.memory_limit {
            self.stop(Overrun::Memory);
        }
        self.tick();
    }

    /// `bytes` charged earlier are freed again (a memo that lived for one call).
    #[inline]
    pub fn release(&self, bytes: usize) {
        self.used
            .store(self.used().saturating_sub(bytes), Ordering::Relaxed);
    }

    /// Unwinds with [`Exceeded`] if the flag is raised, the deadline has passed or the process
    /// heap is above its bound.
    pub fn check(&self) {
        if let Some(e) = self.stopped() {
            resume_unwind(Box::new(e));
        }
    }

    /// What [`Meter::check`] would unwind with, for code that waits rather than computes.
    pub fn stopped(&self) -> Option<Exceeded> {
        let cancelled = self
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed));
        let overrun = if cancelled {
            Overrun::Cancelled
        } else if self.deadline.is_some_and(|d| Instant::now() >= d) {
            Overrun::Time
        } else {
            match (self.heap_limit, crate::alloc::heap_bytes()) {
                (Some(limit), Some(heap)) if heap > limit => Overrun::ProcessMemory { heap, limit },
                _ => return None,
            }
        };
        Some(self.exceeded(overrun))
    }

    fn exceeded(&self, overrun: Overrun) -> Exceeded {
        Exceeded {
            budget: self.budget,
            overrun,
            elapsed: self.started.elapsed(),
            used: self.used(),
        }
    }

    fn stop(&self, overrun: Overrun) -> ! {
        resume_unwind(Box::new(self.exceeded(overrun)))
    }
}

/// Runs `f`, turning a meter's unwinding into `Err`. Any other panic continues to unwind.
///
/// `f` must not leave state half-updated across a meter check if that state outlives the
/// call; the BDD manager and the translator keep to that (see the module documentation).
pub fn metered<T>(f: impl FnOnce() -> T) -> Result<T, Exceeded> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(t) => Ok(t),
        Err(payload) => match payload.downcast::<Exceeded>() {
            Ok(e) => Err(*e),
            Err(other) => resume_unwind(other),
        },
    }
}

/// A byte count for people: `256 MB`, `1.5 GB`, `900 B` (binary multiples, 1 MB = 2^20 B).
#[derive(Clone, Copy, Debug)]
pub struct Bytes(pub usize);

impl fmt::Display for Bytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const UNITS: [(&str, usize); 3] = [("GB", 1 << 30), ("MB", 1 << 20), ("KB", 1 << 10)];
        for (unit, size) in UNITS {
            if self.0 >= size {
                let v = self.0 as f64 / size as f64;
                return if self.0.is_multiple_of(size) || v >= 100.0 {
                    write!(f, "{v:.0} {unit}")
                } else {
                    write!(f, "{v:.1} {unit}")
                };
            }
        }
        write!(f, "{} B", self.0)
    }
}

/// A duration for people: `2 s`, `1.25 s`, `25 ms`.
#[derive(Clone, Copy, Debug)]
pub struct Seconds(pub Duration);

impl fmt::Display for Seconds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.0.as_secs_f64();
        if s >= 1.0 {
            // Whole seconds are configured budgets; measured times keep their decimals.
            if self.0.subsec_nanos() == 0 {
                write!(f, "{s:.0} s")
            } else {
                write!(f, "{s:.2} s")
            }
        } else {
            write!(f, "{} ms", self.0.as_millis())
        }
    }
}

/// Parses a byte count: a number with an optional unit `B`, `KB`, `MB`, `GB` (binary
/// multiples; `KiB`, `MiB`, `GiB` and `K`, `M`, `G` mean the same), e.g. `1GB`, `256 MB`.
pub fn parse_bytes(text: &str) -> Result<usize, String> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let value: f64 = number
        .parse()
        .map_err(|_| format!("'{text}' is not a size such as 512MB or 1GB"))?;
    let scale: u64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1,
        "k" | "kb" | "kib" => 1 << 10,
        "m" | "mb" | "mib" => 1 << 20,
        "g" | "gb" | "gib" => 1 << 30,
        other => {
            return Err(format!(
                "'{text}': unknown unit '{other}' (use B, KB, MB or GB)"
            ));
        }
    };
    let bytes = value * scale as f64;
    if !bytes.is_finite() || bytes < 1.0 || bytes > usize::MAX as f64 {
        return Err(format!("'{text}': a size must be at least 1 byte"));
    }
    Ok(bytes as usize)
}

/// Parses a duration: a number with the unit `ms` or `s` (`s` if none), e.g. `2s`, `500ms`.
pub fn parse_duration(text: &str) -> Result<Duration, String> {
    let t = text.trim();
    let (number, scale) = if let Some(n) = t.strip_suffix("ms") {
        (n, 1e-3)
    } else if let Some(n) = t.strip_suffix('s') {
        (n, 1.0)
    } else {
        (t, 1.0)
    };
    let value: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("'{text}' is not a duration such as 2s or 500ms"))?;
    let secs = value * scale;
    if !secs.is_finite() || secs <= 0.0 || secs > 86_400.0 {
        return Err(format!(
            "'{text}': a duration must be positive and at most a day"
        ));
    }
    Ok(Duration::from_secs_f64(secs))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spent_allowance_unwinds_into_an_error() {
        let budget = Budget {
            time: Duration::from_secs(60),
            memory: 1000,
        };
        let meter = Meter::new(budget, Instant::now());
        let r = metered(|| {
            for _ in 0..100 {
                meter.charge(100);
            }
        });
        let e = r.expect_err("1000 bytes allowed, 10000 charged");
        assert_eq!(e.overrun, Overrun::Memory);
        assert_eq!(e.used, 1100);
        let text = e.to_string();
        assert!(text.contains("budget of 60 s / 1000 B"), "{text}");
        assert!(text.contains("out of memory"), "{text}");
    }

    #[test]
    fn the_deadline_and_the_flag_stop_ticking_work() {
        let start = Instant::now();
        let meter = Meter::default().with_deadline(start + Duration::from_millis(20));
        let e = metered(|| {
            loop {
                meter.tick();
            }
        })
        .expect_err("the deadline stops the loop");
        assert_eq!(e.overrun, Overrun::Time);
        // The meter's clock starts after `start`, so its own elapsed time can fall a hair short
        // of 20 ms; the deadline itself must have passed when the loop stopped.
        assert!(Instant::now() >= start + Duration::from_millis(20));
        assert!(e.elapsed <= start.elapsed());

        let flag = Arc::new(AtomicBool::new(false));
        let meter = Meter::default().with_cancel(Arc::clone(&flag));
        let e = metered(|| {
            for i in 0u64.. {
                if i == 5000 {
                    flag.store(true, Ordering::Relaxed);
                }
                meter.tick();
            }
        })
        .expect_err("the flag stops the loop");
        assert_eq!(e.overrun, Overrun::Cancelled);
        assert!(e.to_string().contains("shutting down"));
    }

    /// A work allowance stops after that many checks' worth of ticks, on every machine alike;
    /// a clone carries the count on.
    #[test]
    fn a_work_allowance_counts_ticks() {
        let meter = Meter::default().with_work(3);
        let ticks = std::cell::Cell::new(0u32);
        let e = metered(|| {
            loop {
                meter.tick();
                ticks.set(ticks.get() + 1);
            }
        })
        .expect_err("the allowance stops the loop");
        assert_eq!(e.overrun, Overrun::Work);
        assert_eq!(ticks.get(), 3 * CHECK_EVERY - 1);
        let later = Meter::default();
        for _ in 0..2 * CHECK_EVERY {
            later.tick();
        }
        assert_eq!(later.clone().work(), 2);
        assert!(metered(|| later.clone().with_work(3).tick()).is_ok());
    }

    #[test]
    fn other_panics_pass_through() {
        let r = std::panic::catch_unwind(|| metered(|| panic!("a bug")));
        assert!(r.is_err());
    }

    #[test]
    fn sizes_and_durations_parse_and_print() {
        assert_eq!(parse_bytes("1GB"), Ok(1 << 30));
        assert_eq!(parse_bytes("256 MB"), Ok(256 << 20));
        assert_eq!(parse_bytes("1.5k"), Ok(1536));
        assert_eq!(parse_bytes("4096"), Ok(4096));
        assert!(parse_bytes("12 parsecs").is_err());
        assert!(parse_bytes("0").is_err());
        assert!(parse_bytes("-1MB").is_err());
        assert_eq!(parse_duration("2s"), Ok(Duration::from_secs(2)));
        assert_eq!(parse_duration("250ms"), Ok(Duration::from_millis(250)));
        assert_eq!(parse_duration("1.5"), Ok(Duration::from_millis(1500)));
        assert!(parse_duration("0s").is_err());
        assert!(parse_duration("soon").is_err());
        assert_eq!(Bytes(256 << 20).to_string(), "256 MB");
        assert_eq!(Bytes(1536).to_string(), "1.5 KB");
        assert_eq!(Bytes(12).to_string(), "12 B");
        assert_eq!(Seconds(Duration::from_secs(2)).to_string(), "2 s");
        assert_eq!(Seconds(Duration::from_millis(25)).to_string(), "25 ms");
        assert_eq!(Seconds(Duration::from_millis(2010)).to_string(), "2.01 s");
    }
}
