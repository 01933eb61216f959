//! The zenoh query service: LDBAs and reach-avoid sequences on request.
//!
//! [`AutomatonService::start`] declares two queryables on a session, `P/automaton/ldba` and
//! `P/automaton/sequences` (see [`transport::keys`]), and a liveliness token on `P/automaton`.
//! Each query is answered in the mode it was asked in:
//!
//! - **JSON**, when the query's encoding is `application/json` (or `text/json`) or its payload
//!   starts with `{` after whitespace. The request is [`AutomatonRequest`] in JSON
//!   (`{"formula": "...", "exclusive": false}`, plus `"state": N` for sequences); the reply is
//!   exactly what the CLI prints (`ldba --format json`, `sequences`), with encoding
//!   `application/json`.
//! - **Binary** otherwise: the request is a [`proto::wire`] envelope holding
//!   [`Message::AutomatonRequest`]; the reply is an envelope holding [`Message::Ldba`] or
//!   [`Message::Sequences`], encoding `application/octet-stream`.
//!
//! Failures (unparsable request, bad formula, missing state, failed translation, spent budget,
//! wrong protocol version, garbage) are answered with `reply_err`: a JSON `{"error": "..."}`
//! body in JSON mode, an envelope holding [`Message::Error`] in binary mode ([`RequestError`]
//! lists them). The service keeps serving.
//!
//! Translated automata live in an LRU cache keyed by (formula, exclusive, constraints) and
//! bounded both in entries and in estimated bytes ([`Ldba::heap_bytes`] plus the replies
//! memoised with each automaton), so a repeated query costs a lookup.
//!
//! **Under load and abuse.** Every query the cache cannot answer runs under a [`Budget`]
//! counted from its arrival ([`ServiceConfig::request_budget`], 2 s / 256 MB by default),
//! metered inside the construction ([`crate::budget`]), and gets an error reply when the budget
//! is spent. Cheap queries do not wait behind expensive ones:
//! - memoised replies and refusals (bad requests, oversized payloads, a full queue) are sent
//!   from the zenoh callback itself;
//! - every other query first gets a *probe*, a short attempt under
//!   [`ServiceConfig::probe_budget`] (25 ms / 32 MB). A dedicated thread serves the probe lane,
//!   and the workers serve it before anything else, newest first: under a backlog a cheap query
//!   then waits for the probes already running, not for the backlog, and the newest callers
//!   are the ones still waiting (the "adaptive LIFO" of Maurer, "Fail at Scale", 2015);
//! - a query whose probe runs out moves to the full lane, which the workers serve oldest first
//!   with what is left of its budget.
//!
//! A reaper answers queries whose budget runs out while they wait. The queue is bounded in
//! queries and in payload bytes; beyond either, queries are refused as overloaded. Shutting
//! down raises a flag every meter checks, so in-flight translations stop within microseconds,
//! and answers what is still queued.
//!
//! [`Engine`] is the part without zenoh: request bytes in, reply bytes out.

use std::borrow::Cow;
use std::collections::{HashMap, VecDeque};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError, TryLockError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use lru::LruCache;
use proto::ParseError;
use proto::wire::{self, AutomatonRequest, Message, WireError};
use transport::zenoh::bytes::Encoding;
use transport::zenoh::liveliness::LivelinessToken;
use transport::zenoh::query::{Query, Queryable};
use transport::zenoh::{self, Wait};
use transport::{Abbrev, CounterSnapshot, Counters, Keys};

use crate::automaton::{Error, Ldba, Options, translate};
use crate::bdd::MEMO_BYTES;
use crate::budget::{Budget, Bytes, Meter, Overrun, Seconds, metered};
use crate::constraints::Constraint;
use crate::output::json;
use crate::sequences::{OutOfRange, SequenceOptions};

/// The two queries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum QueryKind {
    /// `P/automaton/ldba`: the automaton, with the sequences from its initial state.
    Ldba,
    /// `P/automaton/sequences`: the reach-avoid sequences from a state.
    Sequences,
}

impl QueryKind {
    pub fn name(self) -> &'static str {
        match self {
            QueryKind::Ldba => "ldba",
            QueryKind::Sequences => "sequences",
        }
    }
}

/// How a query was asked, and so how it is answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mode {
    /// JSON request, JSON reply (`application/json`).
    Json,
    /// Envelope request, envelope reply (`application/octet-stream`).
    Binary,
}

impl Mode {
    /// JSON when the encoding says so or the payload looks like a JSON object.
    pub fn detect(encoding: Option<&Encoding>, payload: &[u8]) -> Mode {
        let json_encoding = encoding.is_some_and(|e| {
            let e = e.to_string();
            e.starts_with("application/json") || e.starts_with("text/json")
        });
        let looks_json = payload
            .iter()
            .find(|b| !b.is_ascii_whitespace())
            .is_some_and(|&b| b == b'{');
        if json_encoding || looks_json {
            Mode::Json
        } else {
            Mode::Binary
        }
    }

    pub fn encoding(self) -> Encoding {
        match self {
            Mode::Json => Encoding::APPLICATION_JSON,
            Mode::Binary => Encoding::APPLICATION_OCTET_STREAM,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Mode::Json => "json",
            Mode::Binary => "binary",
        }
    }
}

/// What to send back: `ok` replies go out with `reply`, the others with `reply_err`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Answer {
    pub ok: bool,
    pub mode: Mode,
    pub payload: Arc<Vec<u8>>,
}

impl Answer {
    fn error(mode: Mode, text: &str) -> Answer {
        let payload = match mode {
            Mode::Json => serde_json::json!({ "error": text })
                .to_string()
                .into_bytes(),
            Mode::Binary => wire::encode(&Message::Error(text.to_string())),
        };
        Answer {
            ok: false,
            mode,
            payload: Arc::new(payload),
        }
    }
}

/// Why a query was answered with an error. The texts are part of the API
/// (`deploy/AUTOMATON_API.md`).
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// Not a request: invalid JSON, a bad envelope, another protocol version.
    #[error("bad request: {}", Abbrev::with_chars(&.0.to_string(), 500))]
    BadRequest(#[source] WireError),
    #[error("bad request: the payload of {size} bytes exceeds the limit of {limit}")]
    TooLarge { size: usize, limit: Bytes },
    #[error("in the formula: {0}")]
    Formula(#[source] ParseError),
    #[error("state {state} does not exist: the automaton has states 0..{last}")]
    NoState { state: usize, last: usize },
    /// Invalid constraints, too many states or guesses, or a spent budget.
    #[error(transparent)]
    Translation(Error),
    /// The sequence search spent the budget.
    #[error("computing the sequences {0}")]
    Sequences(#[source] crate::budget::Exceeded),
    /// The budget ran out before a worker (or the automaton, busy with another request) was
    /// free.
    #[error("the request waited {} for {waited_for}, past its budget of {budget}", Seconds(*waited))]
    Expired {
        waited: Duration,
        waited_for: &'static str,
        budget: Budget,
    },
    #[error("the automaton service is overloaded; try again")]
    Overloaded,
    #[error("the automaton service is shutting down")]
    ShuttingDown,
    #[error("rendering the reply: {0}")]
    Render(#[source] serde_json::Error),
    /// A bug: the request made the service panic.
    #[error("internal error in the automaton service")]
    Internal,
}

impl RequestError {
    /// What stopped the work, if a meter did.
    pub fn overrun(&self) -> Option<Overrun> {
        match self {
            RequestError::Translation(Error::Budget(e)) | RequestError::Sequences(e) => {
                Some(e.overrun)
            }
            _ => None,
        }
    }

    /// Whether the request ran out of its budget (time or memory, running or waiting).
    pub fn is_budget(&self) -> bool {
        matches!(self, RequestError::Expired { .. })
            || matches!(
                self.overrun(),
                Some(Overrun::Time | Overrun::Memory | Overrun::ProcessMemory { .. })
            )
    }
}

impl From<Error> for RequestError {
    fn from(e: Error) -> Self {
        match e {
            Error::Parse(p) => RequestError::Formula(p),
            e => RequestError::Translation(e),
        }
    }
}

/// The default bound on the process heap: 1 GB.
pub const DEFAULT_MAX_MEMORY: usize = 1 << 30;
/// The default time a request may take from its arrival to its reply. Well inside the
/// clients' own timeouts (10 s for actors), so a caller sees the service's error rather than
/// a timeout, and long enough for every formula of the paper (the slowest translates in
/// milliseconds).
pub const DEFAULT_REQUEST_TIME: Duration = Duration::from_secs(2);
/// The most memory one request gets by default, whatever the heap bound.
pub const DEFAULT_REQUEST_MEMORY: usize = 256 << 20;
/// The default probe: short enough that a cheap query stuck behind one probe is still
/// answered within 50 ms, long enough that nearly every real formula finishes in its probe.
pub const DEFAULT_PROBE: Budget = Budget {
    time: Duration::from_millis(25),
    memory: 32 << 20,
};

/// Configuration of a service.
#[derive(Clone, Debug)]
pub struct ServiceConfig {
    /// Translated formulae kept (at least 1).
    pub cache_capacity: usize,
    /// Estimated bytes the cache may hold: automata and their memoised replies.
    pub cache_memory: usize,
    /// Worker threads answering queries (at least 1), besides the probe thread.
    pub workers: usize,
    /// Queries waiting for a thread before new ones are refused as overloaded.
    pub queue_capacity: usize,
    /// Payload bytes waiting for a thread before new queries are refused as overloaded.
    pub queue_memory: usize,
    /// Largest request payload accepted.
    pub max_request_bytes: usize,
    /// What one request may spend, counted from its arrival.
    pub request_budget: Budget,
    /// The first, short attempt at every query the cache cannot answer.
    pub probe_budget: Budget,
    /// Bound on the process heap: work stops when the heap is above it (where the binary
    /// installs [`crate::alloc::CountingAllocator`]), and the memory plan must fit it.
    pub max_memory: usize,
    /// How sequences are extracted (the CLI's defaults).
    pub sequence_options: SequenceOptions,
}

impl Default for ServiceConfig {
    fn default() -> Self {
        ServiceConfig::with_memory(DEFAULT_MAX_MEMORY, 2)
    }
}

impl ServiceConfig {
    /// The defaults for `workers` workers within a heap of `max_memory` bytes: an eighth for
    /// the cache, a sixteenth for the queue, a quarter kept for zenoh and the rest, one probe,
    /// and what is left shared by the workers (at most [`DEFAULT_REQUEST_MEMORY`] each).
    pub fn with_memory(max_memory: usize, workers: usize) -> ServiceConfig {
        let workers = workers.max(1);
        let cache_memory = max_memory / 8;
        let queue_memory = max_memory / 16;
        let probe_memory = DEFAULT_PROBE.memory.min(max_memory / 32);
        let reserve = max_memory / 4;
        let for_workers = max_memory.saturating_sub(cache_memory + queue_memory + reserve);
        let request_memory =
            (for_workers.saturating_sub(probe_memory) / workers).clamp(1, DEFAULT_REQUEST_MEMORY);
        ServiceConfig {
            cache_capacity: 4096,
            cache_memory,
            workers,
            queue_capacity: 1024,
            queue_memory,
            max_request_bytes: proto::ltl::MAX_INPUT_BYTES + (1 << 20),
            request_budget: Budget {
                time: DEFAULT_REQUEST_TIME,
                memory: request_memory,
            },
            probe_budget: Budget {
                time: DEFAULT_PROBE.time,
                memory: probe_memory.max(1),
            },
            max_memory,
            sequence_options: SequenceOptions::default(),
        }
    }

    /// The most memory the plan can use at once: one probe, every worker at its full
    /// budget, a full cache and a full queue.
    pub fn planned_memory(&self) -> usize {
        self.probe_budget.memory
            + self.workers.max(1) * self.request_budget.memory
            + self.cache_memory
            + self.queue_memory
    }

    /// Checks the configuration: the sequence options within their bounds, the probe within
    /// the request budget, and the memory plan within seven eighths of
    /// [`ServiceConfig::max_memory`] (the rest is for zenoh, the code and allocator slack).
    pub fn validate(&self) -> Result<(), ServiceError> {
        self.sequence_options.validate()?;
        let (p, r) = (self.probe_budget, self.request_budget);
        if p.time > r.time || p.memory > r.memory {
            return Err(ServiceError::Config(format!(
                "the probe budget ({p}) exceeds the request budget ({r})"
            )));
        }
        let plan = self.planned_memory();
        let room = self.max_memory - self.max_memory / 8;
        if plan > room {
            return Err(ServiceError::Config(format!(
                "the memory plan needs {}: {} workers × {} per request, {} for the probe, {} of \
                 cache and {} of queue; that is more than 7/8 of --max-memory {}. Lower \
                 --request-memory, --cache-memory or --workers, or raise --max-memory",
                Bytes(plan),
                self.workers.max(1),
                Bytes(r.memory),
                Bytes(p.memory),
                Bytes(self.cache_memory),
                Bytes(self.queue_memory),
                Bytes(self.max_memory)
            )));
        }
        Ok(())
    }
}

/// What a service has done so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Queries answered, successfully or not.
    pub requests: u64,
    /// Of those, answered with a result.
    pub ok: u64,
    /// Of those, answered with an error.
    pub errors: u64,
    /// Queries asked in JSON.
    pub json: u64,
    /// Queries asked in the binary envelope.
    pub binary: u64,
    /// Requests whose formula was in the cache.
    pub cache_hits: u64,
    /// Requests whose formula had to be translated.
    pub cache_misses: u64,
    /// Formulae in the cache now.
    pub cached: usize,
    /// Estimated bytes the cache holds now.
    pub cache_bytes: usize,
    /// Requests that could be decoded (from [`Counters::accepted`]).
    pub accepted: u64,
    /// Envelopes from another protocol version.
    pub wrong_version: u64,
    /// Requests that were neither a valid envelope nor valid JSON.
    pub malformed: u64,
    /// Queries refused because the queue was full.
    pub busy: u64,
    /// Requests whose handling panicked (answered with an internal error).
    pub panics: u64,
    /// Requests answered from the cache on arrival, without queueing.
    pub answered_on_arrival: u64,
    /// Probes that ran out and moved their request to the full lane.
    pub demoted: u64,
    /// Requests that ran out of their budget (time or memory), running or waiting.
    pub budget_exceeded: u64,
    /// Of those, requests whose budget ran out while they waited.
    pub expired: u64,
    /// Requests stopped or refused because the service was shutting down.
    pub cancelled: u64,
}

#[derive(Default)]
struct StatCounters {
    requests: AtomicU64,
    ok: AtomicU64,
    errors: AtomicU64,
    json: AtomicU64,
    binary: AtomicU64,
    hits: AtomicU64,
    misses: AtomicU64,
    busy: AtomicU64,
    panics: AtomicU64,
    on_arrival: AtomicU64,
    demoted: AtomicU64,
    budget: AtomicU64,
    expired: AtomicU64,
    cancelled: AtomicU64,
}

fn bump(c: &AtomicU64) {
    c.fetch_add(1, Ordering::Relaxed);
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

type ReplyKey = (QueryKind, usize, Mode);

/// A cached translation and the replies rendered from it.
struct Entry {
    initial: usize,
    states: usize,
    ldba: Mutex<Ldba>,
    /// Apart from the automaton, so a memoised reply is found without waiting for a
    /// request that is searching sequences in it.
    replies: Mutex<HashMap<ReplyKey, Arc<Vec<u8>>>>,
    /// Bytes charged to the cache for this entry.
    charged: AtomicUsize,
}

type Slot = Arc<Entry>;

/// Estimated bytes a cache entry holds: its key (twice: the cache's and the request's), the
/// automaton and the memoised replies.
fn entry_bytes(key: &str, ldba_bytes: usize, replies: &HashMap<ReplyKey, Arc<Vec<u8>>>) -> usize {
    let replies: usize = replies.values().map(|r| r.len() + 2 * MEMO_BYTES).sum();
    size_of::<Entry>() + 2 * MEMO_BYTES + 2 * key.len() + ldba_bytes + replies
}

/// The translation cache: least recently used first out, bounded in entries and in
/// estimated bytes.
struct Cache {
    lru: LruCache<String, Slot>,
    bytes: usize,
    max_entries: usize,
    max_bytes: usize,
}

impl Cache {
    fn new(max_entries: usize, max_bytes: usize) -> Cache {
        Cache {
            lru: LruCache::unbounded(),
            bytes: 0,
            max_entries: max_entries.max(1),
            max_bytes,
        }
    }

    /// The usable entry under `key`. One whose automaton lock was poisoned by a panic may
    /// hold a half-updated automaton: it is dropped, to be translated afresh.
    fn get(&mut self, key: &str) -> Option<Slot> {
        let slot = self.lru.get(key).cloned()?;
        if slot.ldba.is_poisoned() {
            self.remove(key);
            return None;
        }
        Some(slot)
    }

    fn remove(&mut self, key: &str) {
        if let Some(slot) = self.lru.pop(key) {
            self.bytes -= slot.charged.load(Ordering::Relaxed);
        }
    }

    /// Caches `slot`, of `bytes` bytes, under `key`, unless another worker cached the same
    /// formula meanwhile: returns the copy to use.
    fn insert(&mut self, key: &str, slot: Slot, bytes: usize) -> Slot {
        if let Some(existing) = self.get(key) {
            return existing;
        }
        slot.charged.store(bytes, Ordering::Relaxed);
        self.bytes += bytes;
        self.lru.put(key.to_string(), Arc::clone(&slot));
        self.evict();
        slot
    }

    /// The entry `slot` under `key` now holds `bytes` bytes (a memoised reply, a grown BDD).
    fn resize(&mut self, key: &str, slot: &Slot, bytes: usize) {
        match self.lru.peek(key) {
            Some(current) if Arc::ptr_eq(current, slot) => {}
            // Evicted or replaced meanwhile: nothing is charged for it.
            _ => return,
        }
        let old = slot.charged.swap(bytes, Ordering::Relaxed);
        self.bytes = self.bytes - old + bytes;
        self.evict();
    }

    /// Drops least recently used entries until both bounds hold. An entry larger than the
    /// whole byte bound goes too: it is answered once and not kept.
    fn evict(&mut self) {
        while self.lru.len() > self.max_entries || self.bytes > self.max_bytes {
            let Some((_, slot)) = self.lru.pop_lru() else {
                break;
            };
            self.bytes -= slot.charged.load(Ordering::Relaxed);
        }
    }
}

/// A decoded query that needs work: a translation, a sequence search or a rendering.
struct Work {
    id: u64,
    kind: QueryKind,
    mode: Mode,
    request: AutomatonRequest,
    key: String,
    arrived: Instant,
    /// When its budget runs out.
    deadline: Instant,
    /// Whether the last attempt found the automaton cached (`None`: no attempt yet).
    cache_hit: Option<bool>,
}

/// What the service decided about a query on its arrival.
enum Admission {
    /// Answered at once: from the cache, or refused.
    Answered(Answer),
    /// Needs work on a thread.
    Work(Box<Work>),
}

/// The service without zenoh: decodes requests, translates (through the cache) and renders
/// replies. Shared by the callback and the threads.
pub struct Engine {
    cache: Mutex<Cache>,
    config: ServiceConfig,
    /// Raised on shutdown; every request's meter checks it.
    cancel: Arc<AtomicBool>,
    next_id: AtomicU64,
    stats: StatCounters,
    counters: Counters,
}

impl Engine {
    pub fn new(config: ServiceConfig) -> Engine {
        Engine {
            cache: Mutex::new(Cache::new(config.cache_capacity, config.cache_memory)),
            config,
            cancel: Arc::new(AtomicBool::new(false)),
            next_id: AtomicU64::new(1),
            stats: StatCounters::default(),
            counters: Counters::default(),
        }
    }

    pub fn config(&self) -> &ServiceConfig {
        &self.config
    }

    /// Answers one query, `payload` as received on the key of `kind`, on the calling thread
    /// and under the full request budget from now.
    pub fn answer(&self, kind: QueryKind, mode: Mode, payload: &[u8]) -> Answer {
        match self.admit(kind, mode, payload, Instant::now()) {
            Admission::Answered(answer) => answer,
            Admission::Work(mut work) => {
                let meter = self.full_meter(&work);
                let result = self.attempt(&mut work, meter);
                self.conclude(&work, result)
            }
        }
    }

    /// Stops every metered computation at its next check and refuses new work.
    pub fn cancel_all(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Decodes a query and answers it at once where the cache or a refusal can.
    fn admit(&self, kind: QueryKind, mode: Mode, payload: &[u8], arrived: Instant) -> Admission {
        let limit = self.config.max_request_bytes;
        if payload.len() > limit {
            tracing::warn!(
                kind = kind.name(),
                bytes = payload.len(),
                "refused a request larger than {}",
                Bytes(limit)
            );
            let e = RequestError::TooLarge {
                size: payload.len(),
                limit: Bytes(limit),
            };
            return Admission::Answered(self.refuse(mode, e));
        }
        let request = match self.decode(mode, payload) {
            Ok(r) => r,
            Err(e) => return Admission::Answered(self.refuse(mode, e)),
        };
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        tracing::debug!(
            id,
            kind = kind.name(),
            mode = mode.name(),
            formula = %Abbrev::new(&request.formula),
            exclusive = request.exclusive,
            state = ?request.state,
            "automaton request"
        );
        let key = cache_key(&request);
        let mut work = Box::new(Work {
            id,
            kind,
            mode,
            request,
            key,
            arrived,
            deadline: arrived + self.config.request_budget.time,
            cache_hit: None,
        });
        match self.memoised(&work) {
            Some(result) => {
                bump(&self.stats.on_arrival);
                work.cache_hit = Some(true);
                Admission::Answered(self.conclude(&work, result))
            }
            None => Admission::Work(work),
        }
    }

    fn decode(&self, mode: Mode, payload: &[u8]) -> Result<AutomatonRequest, RequestError> {
        let decoded = match mode {
            Mode::Json => serde_json::from_slice::<AutomatonRequest>(payload)
                .map_err(|e| WireError::Decode(e.to_string())),
            Mode::Binary => match wire::decode(payload) {
                Ok(Message::AutomatonRequest(r)) => Ok(r),
                Ok(other) => Err(WireError::Invalid(format!(
                    "expected an automaton request, got a {} message",
                    other.kind()
                ))),
                Err(e) => Err(e),
            },
        };
        match decoded {
            Ok(r) => {
                bump(&self.counters.accepted);
                Ok(r)
            }
            Err(e) => {
                self.counters.reject("automaton request", &e);
                Err(RequestError::BadRequest(e))
            }
        }
    }

    /// The reply to `work` if the cache holds it (or knows the state is missing), without
    /// waiting for anything but the cache's and the entry's short locks.
    fn memoised(&self, work: &Work) -> Option<Result<Arc<Vec<u8>>, RequestError>> {
        let slot = lock(&self.cache).get(&work.key)?;
        let state = match reply_state(work, &slot) {
            Ok(q) => q,
            Err(e) => return Some(Err(e)),
        };
        let reply = lock(&slot.replies)
            .get(&(work.kind, state, work.mode))
            .cloned()?;
        Some(Ok(reply))
    }

    /// The meter of a request's full attempt: its budget from its arrival.
    fn full_meter(&self, work: &Work) -> Meter {
        Meter::new(self.config.request_budget, work.arrived)
            .with_cancel(Arc::clone(&self.cancel))
            .with_heap_limit(self.config.max_memory)
    }

    /// The meter of a request's probe: the full meter, cut to the probe budget from now.
    fn probe_meter(&self, work: &Work) -> Meter {
        let probe = self.config.probe_budget;
        self.full_meter(work)
            .with_deadline(Instant::now() + probe.time)
            .with_memory(probe.memory)
    }

    /// One attempt at a request under `meter`; a panic is an internal error.
    fn attempt(&self, work: &mut Work, meter: Meter) -> Result<Arc<Vec<u8>>, RequestError> {
        catch_unwind(AssertUnwindSafe(|| self.compute(work, meter))).unwrap_or_else(|_| {
            bump(&self.stats.panics);
            tracing::error!(
                id = work.id,
                kind = work.kind.name(),
                formula = %Abbrev::new(&work.request.formula),
                "a query made the service panic; answered an internal error"
            );
            Err(RequestError::Internal)
        })
    }

    /// The reply bytes for a request: the automaton from the cache or translated, then the
    /// reply memoised or rendered, all under `meter`.
    fn compute(&self, work: &mut Work, meter: Meter) -> Result<Arc<Vec<u8>>, RequestError> {
        let cached = lock(&self.cache).get(&work.key);
        work.cache_hit = Some(cached.is_some());
        let slot = match cached {
            Some(slot) => slot,
            None => self.translate_into_cache(work, meter.clone())?,
        };
        let state = reply_state(work, &slot)?;
        let reply_key = (work.kind, state, work.mode);
        if let Some(bytes) = lock(&slot.replies).get(&reply_key) {
            return Ok(Arc::clone(bytes));
        }
        let mut ldba = lock_before(&slot.ldba, &meter, work.deadline)?;
        let previous = ldba.set_meter(meter);
        let opts = &self.config.sequence_options;
        let rendered = metered(|| render_fresh(&mut ldba, work.kind, work.mode, state, opts));
        ldba.set_meter(previous);
        let ldba_bytes = ldba.heap_bytes();
        drop(ldba);
        let bytes = Arc::new(rendered.map_err(RequestError::Sequences)??);
        let size = {
            let mut replies = lock(&slot.replies);
            replies.insert(reply_key, Arc::clone(&bytes));
            entry_bytes(&work.key, ldba_bytes, &replies)
        };
        lock(&self.cache).resize(&work.key, &slot, size);
        Ok(bytes)
    }

    fn translate_into_cache(&self, work: &Work, meter: Meter) -> Result<Slot, RequestError> {
        let started = Instant::now();
        let ldba = translate_request(&work.request, meter)?;
        tracing::debug!(
            id = work.id,
            states = ldba.num_states(),
            estimated = %Bytes(ldba.construction_bytes),
            ms = started.elapsed().as_millis() as u64,
            "translated"
        );
        let bytes = entry_bytes(&work.key, ldba.heap_bytes(), &HashMap::new());
        let slot = Arc::new(Entry {
            initial: ldba.initial,
            states: ldba.num_states(),
            ldba: Mutex::new(ldba),
            replies: Mutex::new(HashMap::new()),
            charged: AtomicUsize::new(0),
        });
        Ok(lock(&self.cache).insert(&work.key, slot, bytes))
    }

    /// Counts an answered request and turns its result into the answer to send.
    fn conclude(&self, work: &Work, result: Result<Arc<Vec<u8>>, RequestError>) -> Answer {
        match work.cache_hit {
            Some(true) => bump(&self.stats.hits),
            Some(false) => bump(&self.stats.misses),
            None => {}
        }
        match result {
            Ok(payload) => {
                self.record(work.mode, true);
                Answer {
                    ok: true,
                    mode: work.mode,
                    payload,
                }
            }
            Err(e) => {
                self.record_error(&e);
                self.record(work.mode, false);
                // Budget errors name the request, so a client with many in flight knows
                // which one it was.
                let text = if e.is_budget() || matches!(e, RequestError::Translation(_)) {
                    format!(
                        "{e}; request {}, {} of '{}'",
                        work.id,
                        work.kind.name(),
                        Abbrev::with_chars(&work.request.formula, 60)
                    )
                } else {
                    e.to_string()
                };
                tracing::warn!(
                    id = work.id,
                    kind = work.kind.name(),
                    formula = %Abbrev::new(&work.request.formula),
                    "automaton request failed: {e}"
                );
                Answer::error(work.mode, &text)
            }
        }
    }

    /// Counts a query refused before it became a request (unreadable, too large, overloaded).
    fn refuse(&self, mode: Mode, e: RequestError) -> Answer {
        self.record_error(&e);
        self.record(mode, false);
        Answer::error(mode, &e.to_string())
    }

    fn record(&self, mode: Mode, ok: bool) {
        bump(&self.stats.requests);
        bump(match mode {
            Mode::Json => &self.stats.json,
            Mode::Binary => &self.stats.binary,
        });
        bump(if ok {
            &self.stats.ok
        } else {
            &self.stats.errors
        });
    }

    fn record_error(&self, e: &RequestError) {
        if e.is_budget() {
            bump(&self.stats.budget);
        }
        match e {
            RequestError::Expired { .. } => bump(&self.stats.expired),
            RequestError::Overloaded => bump(&self.stats.busy),
            RequestError::ShuttingDown => bump(&self.stats.cancelled),
            _ if e.overrun() == Some(Overrun::Cancelled) => bump(&self.stats.cancelled),
            _ => {}
        }
    }

    pub fn stats(&self) -> Stats {
        let s = &self.stats;
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        let CounterSnapshot {
            accepted,
            wrong_version,
            malformed,
            ..
        } = self.counters.snapshot();
        let (cached, cache_bytes) = {
            let cache = lock(&self.cache);
            (cache.lru.len(), cache.bytes)
        };
        Stats {
            requests: get(&s.requests),
            ok: get(&s.ok),
            errors: get(&s.errors),
            json: get(&s.json),
            binary: get(&s.binary),
            cache_hits: get(&s.hits),
            cache_misses: get(&s.misses),
            cached,
            cache_bytes,
            accepted,
            wrong_version,
            malformed,
            busy: get(&s.busy),
            panics: get(&s.panics),
            answered_on_arrival: get(&s.on_arrival),
            demoted: get(&s.demoted),
            budget_exceeded: get(&s.budget),
            expired: get(&s.expired),
            cancelled: get(&s.cancelled),
        }
    }
}

/// The state a request's reply starts from, checked against the automaton.
fn reply_state(work: &Work, slot: &Entry) -> Result<usize, RequestError> {
    match work.kind {
        QueryKind::Ldba => Ok(slot.initial),
        QueryKind::Sequences => {
            let q = work.request.state.unwrap_or(slot.initial);
            if q >= slot.states {
                return Err(RequestError::NoState {
                    state: q,
                    last: slot.states.saturating_sub(1),
                });
            }
            Ok(q)
        }
    }
}

/// Locks an automaton that another request may be searching, unless the meter stops first.
/// Polls, since a `Mutex` cannot be waited on with a timeout; the other request holds it at
/// most for the rest of its own budget. A probe that runs out while waiting is an overrun
/// like any other (and moves on to the full lane); a request whose own `deadline` passed
/// expired.
fn lock_before<'a>(
    m: &'a Mutex<Ldba>,
    meter: &Meter,
    deadline: Instant,
) -> Result<MutexGuard<'a, Ldba>, RequestError> {
    loop {
        match m.try_lock() {
            Ok(guard) => return Ok(guard),
            Err(TryLockError::Poisoned(p)) => return Ok(p.into_inner()),
            Err(TryLockError::WouldBlock) => {}
        }
        if let Some(e) = meter.stopped() {
            return Err(match (e.overrun, e.budget) {
                (Overrun::Time, Some(budget)) if Instant::now() >= deadline => {
                    RequestError::Expired {
                        waited: e.elapsed,
                        waited_for: "another request on the same automaton",
                        budget,
                    }
                }
                _ => RequestError::Sequences(e),
            });
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn render_fresh(
    ldba: &mut Ldba,
    kind: QueryKind,
    mode: Mode,
    state: usize,
    opts: &SequenceOptions,
) -> Result<Vec<u8>, RequestError> {
    let text = |r: serde_json::Result<String>| {
        r.map(|s| (s + "\n").into_bytes())
            .map_err(RequestError::Render)
    };
    match (kind, mode) {
        (QueryKind::Ldba, Mode::Json) => {
            text(serde_json::to_string_pretty(&json::ldba_json(ldba, opts)))
        }
        (QueryKind::Ldba, Mode::Binary) => Ok(wire::encode(&Message::Ldba(Box::new(
            json::ldba_json(ldba, opts),
        )))),
        (QueryKind::Sequences, Mode::Json) => text(serde_json::to_string_pretty(
            &json::sequences_json(ldba, state, opts),
        )),
        (QueryKind::Sequences, Mode::Binary) => Ok(wire::encode(&Message::Sequences(
            json::sequences_json(ldba, state, opts),
        ))),
    }
}

/// The cache key: formula text, exclusivity and constraints, as one string.
fn cache_key(r: &AutomatonRequest) -> String {
    let constraints = serde_json::to_string(&r.constraints).unwrap_or_default();
    format!("{}\u{0}{}\u{0}{constraints}", r.formula, r.exclusive)
}

/// Translates as the CLI does, `exclusive` first, then the request's constraints, under
/// `meter`.
pub fn translate_request(r: &AutomatonRequest, meter: Meter) -> Result<Ldba, RequestError> {
    let mut options = Options {
        meter,
        ..Options::default()
    };
    if r.exclusive {
        options.constraints.push(Constraint::Exclusive(Vec::new()));
    }
    options.constraints.extend(r.constraints.iter().cloned());
    Ok(translate(&r.formula, &options)?)
}

/// Why a service could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServiceError {
    #[error("declaring {what} on {key}: {reason}")]
    Declare {
        what: &'static str,
        key: String,
        reason: String,
    },
    #[error("starting a thread: {0}")]
    Thread(#[from] std::io::Error),
    #[error("invalid configuration: {0}")]
    Config(String),
    #[error("invalid sequence options: {0}")]
    Sequences(#[from] OutOfRange),
}

/// A query waiting for a thread.
struct Job {
    work: Box<Work>,
    query: Query,
    /// Bytes it holds while it waits: the payload in the query and the decoded request.
    bytes: usize,
}

/// The two lanes (see the module documentation).
#[derive(Default)]
struct Queue {
    /// New queries, for their probe; served newest first.
    probe: VecDeque<Job>,
    /// Queries whose probe ran out; served oldest first.
    full: VecDeque<Job>,
    bytes: usize,
    stopping: bool,
}

impl Queue {
    fn len(&self) -> usize {
        self.probe.len() + self.full.len()
    }

    /// Takes the jobs whose budget has run out by `now` out of both lanes.
    fn take_expired(&mut self, now: Instant) -> Vec<Job> {
        let mut expired = Vec::new();
        for lane in [&mut self.probe, &mut self.full] {
            if lane.iter().any(|j| j.work.deadline <= now) {
                let (gone, kept): (VecDeque<Job>, VecDeque<Job>) = std::mem::take(lane)
                    .into_iter()
                    .partition(|j| j.work.deadline <= now);
                *lane = kept;
                expired.extend(gone);
            }
        }
        self.bytes -= expired.iter().map(|j| j.bytes).sum::<usize>();
        expired
    }

    fn next_deadline(&self) -> Option<Instant> {
        self.probe
            .iter()
            .chain(&self.full)
            .map(|j| j.work.deadline)
            .min()
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Lane {
    Probe,
    Full,
}

/// The queue of a running service, with its bounds, and the condition its threads wait on.
struct Lanes {
    queue: Mutex<Queue>,
    changed: Condvar,
    capacity: usize,
    max_bytes: usize,
}

impl Lanes {
    fn new(config: &ServiceConfig) -> Lanes {
        Lanes {
            queue: Mutex::new(Queue::default()),
            changed: Condvar::new(),
            capacity: config.queue_capacity.max(1),
            max_bytes: config.queue_memory,
        }
    }

    /// Queues a job on `lane`, or gives it back with the reason it cannot wait. New queries
    /// go to the probe lane within the bounds; a query whose probe ran out was admitted
    /// already, so the bounds do not refuse its move to the full lane.
    fn push(&self, job: Job, lane: Lane) -> Result<(), Box<(Job, RequestError)>> {
        let mut q = lock(&self.queue);
        if q.stopping {
            return Err(Box::new((job, RequestError::ShuttingDown)));
        }
        let full = q.len() >= self.capacity || q.bytes + job.bytes > self.max_bytes;
        if lane == Lane::Probe && full {
            return Err(Box::new((job, RequestError::Overloaded)));
        }
        q.bytes += job.bytes;
        match lane {
            Lane::Probe => q.probe.push_back(job),
            Lane::Full => q.full.push_back(job),
        }
        drop(q);
        self.changed.notify_all();
        Ok(())
    }

    /// Waits for a job: the newest probe, else (unless `probes_only`) the oldest full one.
    /// `None` once the service is stopping.
    fn take(&self, probes_only: bool) -> Option<(Job, Lane)> {
        let mut q = lock(&self.queue);
        loop {
            if q.stopping {
                return None;
            }
            let job = match q.probe.pop_back() {
                Some(j) => Some((j, Lane::Probe)),
                None if !probes_only => q.full.pop_front().map(|j| (j, Lane::Full)),
                None => None,
            };
            if let Some((job, lane)) = job {
                q.bytes -= job.bytes;
                return Some((job, lane));
            }
            q = self.changed.wait(q).unwrap_or_else(PoisonError::into_inner);
        }
    }

    /// Waits until some queued jobs' budgets have run out and takes them; `None` once the
    /// service is stopping.
    fn wait_expired(&self) -> Option<Vec<Job>> {
        let mut q = lock(&self.queue);
        loop {
            if q.stopping {
                return None;
            }
            let now = Instant::now();
            let expired = q.take_expired(now);
            if !expired.is_empty() {
                return Some(expired);
            }
            let wait = q.next_deadline().map_or(Duration::from_secs(3600), |d| {
                d.saturating_duration_since(now)
            });
            q = self
                .changed
                .wait_timeout(q, wait)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
    }

    /// Refuses new jobs, wakes every thread, and returns the jobs still queued.
    fn stop(&self) -> Vec<Job> {
        let mut q = lock(&self.queue);
        q.stopping = true;
        q.bytes = 0;
        let mut left: Vec<Job> = q.probe.drain(..).collect();
        left.extend(q.full.drain(..));
        drop(q);
        self.changed.notify_all();
        left
    }
}

/// A running service. Dropping it stops it (see [`AutomatonService::shutdown`]).
pub struct AutomatonService {
    engine: Arc<Engine>,
    lanes: Arc<Lanes>,
    keys: Keys,
    queryables: Vec<Queryable<()>>,
    token: Option<LivelinessToken>,
    threads: Vec<JoinHandle<()>>,
}

impl AutomatonService {
    /// Checks the configuration, starts the threads (one for probes, `workers` workers, one
    /// reaper) and declares the queryables and the liveliness token on `session`.
    pub fn start(
        session: &zenoh::Session,
        keys: &Keys,
        config: ServiceConfig,
    ) -> Result<AutomatonService, ServiceError> {
        config.validate()?;
        let lanes = Arc::new(Lanes::new(&config));
        let workers = config.workers.max(1);
        let engine = Arc::new(Engine::new(config));
        let mut service = AutomatonService {
            engine: Arc::clone(&engine),
            lanes: Arc::clone(&lanes),
            keys: keys.clone(),
            queryables: Vec::new(),
            token: None,
            threads: Vec::new(),
        };
        let spawn = |name: String, run: Box<dyn FnOnce() + Send>| {
            std::thread::Builder::new().name(name).spawn(run)
        };
        let (e, l) = (Arc::clone(&engine), Arc::clone(&lanes));
        let probe = spawn(
            "automaton-probe".into(),
            Box::new(move || serve_lanes(&e, &l, true)),
        )?;
        service.threads.push(probe);
        for i in 0..workers {
            let (e, l) = (Arc::clone(&engine), Arc::clone(&lanes));
            let worker = spawn(
                format!("automaton-worker-{i}"),
                Box::new(move || serve_lanes(&e, &l, false)),
            )?;
            service.threads.push(worker);
        }
        let (e, l) = (Arc::clone(&engine), Arc::clone(&lanes));
        let reaper = spawn(
            "automaton-reaper".into(),
            Box::new(move || answer_expired(&e, &l)),
        )?;
        service.threads.push(reaper);
        for (kind, key) in [
            (QueryKind::Ldba, keys.ldba()),
            (QueryKind::Sequences, keys.sequences()),
        ] {
            let (e, l) = (Arc::clone(&engine), Arc::clone(&lanes));
            let queryable = session
                .declare_queryable(key.clone())
                .callback(move |query| on_query(&e, &l, kind, query))
                .wait()
                .map_err(|e| ServiceError::Declare {
                    what: "a queryable",
                    key: key.clone(),
                    reason: e.to_string(),
                })?;
            service.queryables.push(queryable);
        }
        // The token last: whoever sees it can query.
        let alive = keys.automaton_alive();
        let token = session
            .liveliness()
            .declare_token(alive.clone())
            .wait()
            .map_err(|e| ServiceError::Declare {
                what: "the liveliness token",
                key: alive,
                reason: e.to_string(),
            })?;
        service.token = Some(token);
        let c = engine.config();
        tracing::info!(
            ldba = %keys.ldba(),
            sequences = %keys.sequences(),
            workers,
            budget = %c.request_budget,
            probe = %c.probe_budget,
            cache = %Bytes(c.cache_memory),
            max_memory = %Bytes(c.max_memory),
            "automaton service ready"
        );
        Ok(service)
    }

    pub fn stats(&self) -> Stats {
        self.engine.stats()
    }

    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    pub fn keys(&self) -> &Keys {
        &self.keys
    }

    /// Stops the service (see [`AutomatonService::stop`]) and frees it; returns the final
    /// statistics.
    pub fn shutdown(mut self) -> Stats {
        self.stop()
    }

    /// Undeclares the token, cancels the translations in flight, answers the queries still
    /// queued with "shutting down", joins the threads and undeclares the queryables. Returns
    /// the final statistics. The cache stays until the service is dropped.
    pub fn stop(&mut self) -> Stats {
        if let Some(token) = self.token.take()
            && let Err(e) = token.undeclare().wait()
        {
            tracing::warn!("undeclaring the liveliness token: {e}");
        }
        self.engine.cancel_all();
        let left = self.lanes.stop();
        if !left.is_empty() {
            tracing::info!(
                queued = left.len(),
                "answering queued queries: shutting down"
            );
        }
        for job in left {
            send(
                &job.query,
                &self
                    .engine
                    .conclude(&job.work, Err(RequestError::ShuttingDown)),
            );
        }
        for t in self.threads.drain(..) {
            if t.join().is_err() {
                tracing::warn!("an automaton service thread panicked");
            }
        }
        tracing::debug!("automaton service threads joined");
        for q in self.queryables.drain(..) {
            if let Err(e) = q.undeclare().wait() {
                tracing::warn!("undeclaring a queryable: {e}");
            }
        }
        tracing::debug!("automaton service queryables undeclared");
        self.engine.stats()
    }
}

impl Drop for AutomatonService {
    fn drop(&mut self) {
        if self.token.is_some() || !self.threads.is_empty() {
            self.stop();
        }
    }
}

/// The queryable callback, on zenoh's threads: answers from the cache or refuses at once,
/// and queues the rest for a probe.
fn on_query(engine: &Engine, lanes: &Lanes, kind: QueryKind, query: Query) {
    let arrived = Instant::now();
    let (mode, admission) = {
        let payload = payload_of(&query);
        let mode = Mode::detect(query.encoding(), &payload);
        (mode, engine.admit(kind, mode, &payload, arrived))
    };
    let work = match admission {
        Admission::Answered(answer) => return send(&query, &answer),
        Admission::Work(work) => work,
    };
    let size = query.payload().map_or(0, |p| p.len());
    let bytes = 2 * size + size_of::<Job>() + size_of::<Work>();
    if let Err(refused) = lanes.push(Job { work, query, bytes }, Lane::Probe) {
        let (job, e) = *refused;
        if matches!(e, RequestError::Overloaded) {
            tracing::warn!(
                "{} query refused: the queue is full ({} {} queries)",
                kind.name(),
                lanes.capacity,
                mode.name()
            );
        }
        send(&job.query, &engine.conclude(&job.work, Err(e)));
    }
}

/// A probe or worker thread: takes jobs until the service stops.
fn serve_lanes(engine: &Engine, lanes: &Lanes, probes_only: bool) {
    while let Some((job, lane)) = lanes.take(probes_only) {
        let Job {
            mut work,
            query,
            bytes,
        } = job;
        let result = match lane {
            Lane::Probe => {
                let meter = engine.probe_meter(&work);
                let result = engine.attempt(&mut work, meter);
                let ran_out = result.as_ref().err().and_then(RequestError::overrun);
                if matches!(ran_out, Some(Overrun::Time | Overrun::Memory))
                    && Instant::now() < work.deadline
                {
                    bump(&engine.stats.demoted);
                    tracing::debug!(id = work.id, "probe ran out; to the full lane");
                    match lanes.push(Job { work, query, bytes }, Lane::Full) {
                        Ok(()) => continue,
                        Err(refused) => {
                            let (job, e) = *refused;
                            send(&job.query, &engine.conclude(&job.work, Err(e)));
                            continue;
                        }
                    }
                }
                result
            }
            Lane::Full => {
                let meter = engine.full_meter(&work);
                engine.attempt(&mut work, meter)
            }
        };
        send(&query, &engine.conclude(&work, result));
        // The query drops here, which finalises it for the caller (zenoh#1409).
    }
}

/// The reaper thread: answers queued queries whose budget ran out while they waited.
fn answer_expired(engine: &Engine, lanes: &Lanes) {
    while let Some(expired) = lanes.wait_expired() {
        for job in expired {
            let e = RequestError::Expired {
                waited: job.work.arrived.elapsed(),
                waited_for: "a worker",
                budget: engine.config.request_budget,
            };
            send(&job.query, &engine.conclude(&job.work, Err(e)));
        }
    }
}

fn payload_of(query: &Query) -> Cow<'_, [u8]> {
    query
        .payload()
        .map(|p| p.to_bytes())
        .unwrap_or(Cow::Borrowed(&[]))
}

fn send(query: &Query, answer: &Answer) {
    let bytes = answer.payload.as_slice().to_vec();
    let result = if answer.ok {
        query
            .reply(query.key_expr().clone(), bytes)
            .encoding(answer.mode.encoding())
            .wait()
    } else {
        query
            .reply_err(bytes)
            .encoding(answer.mode.encoding())
            .wait()
    };
    if let Err(e) = result {
        tracing::warn!("sending a reply on {}: {e}", query.key_expr());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mode_detection() {
        assert_eq!(Mode::detect(None, b"  \n{\"formula\": \"a\"}"), Mode::Json);
        assert_eq!(
            Mode::detect(Some(&Encoding::APPLICATION_JSON), b"[]"),
            Mode::Json
        );
        assert_eq!(Mode::detect(None, b"PLTL\x01\x00"), Mode::Binary);
        assert_eq!(Mode::detect(None, b""), Mode::Binary);
        assert_eq!(
            Mode::detect(Some(&Encoding::APPLICATION_OCTET_STREAM), b"xyz"),
            Mode::Binary
        );
    }

    fn error_text(answer: &Answer) -> String {
        assert!(!answer.ok);
        let v: serde_json::Value = serde_json::from_slice(&answer.payload).unwrap();
        v["error"].as_str().unwrap().to_string()
    }

    #[test]
    fn engine_caches_and_reports_errors() {
        let engine = Engine::new(ServiceConfig {
            cache_capacity: 2,
            ..ServiceConfig::default()
        });
        let q = br#"{"formula": "F a & G !b"}"#;
        let first = engine.answer(QueryKind::Ldba, Mode::Json, q);
        assert!(first.ok);
        let second = engine.answer(QueryKind::Sequences, Mode::Json, q);
        assert!(second.ok);
        // The same query again is answered on arrival, from the memoised reply.
        let third = engine.answer(QueryKind::Sequences, Mode::Json, q);
        assert_eq!(third, second);
        let s = engine.stats();
        assert_eq!((s.cache_misses, s.cache_hits, s.cached), (1, 2, 1));
        assert_eq!(s.answered_on_arrival, 1);

        let bad = engine.answer(QueryKind::Ldba, Mode::Json, br#"{"formula": "F (a"}"#);
        assert!(error_text(&bad).contains("column"));

        // Eviction: capacity 2, three formulae.
        for f in ["G a", "F b", "a U b"] {
            let body = serde_json::json!({ "formula": f }).to_string();
            assert!(
                engine
                    .answer(QueryKind::Ldba, Mode::Json, body.as_bytes())
                    .ok
            );
        }
        assert_eq!(engine.stats().cached, 2);
    }

    #[test]
    fn the_cache_is_bounded_in_bytes() {
        let config = ServiceConfig {
            cache_memory: 256 << 10,
            ..ServiceConfig::default()
        };
        let engine = Engine::new(config);
        for i in 0..200 {
            let body = serde_json::json!({ "formula": format!("G (a{i} -> F (b{i} & X c{i}))") });
            let answer = engine.answer(QueryKind::Ldba, Mode::Json, body.to_string().as_bytes());
            assert!(answer.ok);
            let s = engine.stats();
            assert!(s.cache_bytes <= 256 << 10, "{s:?}");
        }
        let s = engine.stats();
        assert!(s.cached >= 1 && s.cached < 200, "{s:?}");
        // Entries are counted with their memoised reply: each is more than the reply.
        assert!(s.cache_bytes / s.cached > 2000, "{s:?}");
    }

    #[test]
    fn a_configuration_beyond_its_memory_bound_is_refused() {
        assert!(ServiceConfig::default().validate().is_ok());
        let config = ServiceConfig::with_memory(1 << 30, 16);
        assert!(config.validate().is_ok(), "{config:?}");
        assert!(config.request_budget.memory < DEFAULT_REQUEST_MEMORY);
        let greedy = ServiceConfig {
            workers: 8,
            ..ServiceConfig::default()
        };
        let e = greedy.validate().expect_err("8 × 256 MB > 1 GB");
        let text = e.to_string();
        assert!(text.contains("8 workers × 256 MB"), "{text}");
        let loops = ServiceConfig {
            sequence_options: SequenceOptions {
                loops: 10_000_000,
                ..SequenceOptions::default()
            },
            ..ServiceConfig::default()
        };
        let text = loops.validate().expect_err("too many loops").to_string();
        assert!(text.contains("loops must be between 1 and 16"), "{text}");
    }
}
