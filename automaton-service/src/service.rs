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
//! Failures (unparsable request, bad formula, missing state, failed translation, wrong protocol
//! version, garbage) are answered with `reply_err`: a JSON `{"error": "..."}` body in JSON mode,
//! an envelope holding [`Message::Error`] in binary mode. The service keeps serving.
//!
//! Translated automata live in a bounded LRU cache keyed by (formula, exclusive, constraints);
//! the replies rendered from a cached automaton are memoised with it, so a repeated query costs
//! a lookup. Queries are queued by the zenoh callback and answered by a pool of worker threads,
//! so a slow translation does not hold up the others; a worker survives any error, a panic
//! included.
//!
//! [`Engine`] is the part without zenoh: request bytes in, reply bytes out.

use std::borrow::Cow;
use std::collections::HashMap;
use std::num::NonZeroUsize;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

use crossbeam_channel::{Receiver, Sender, TrySendError};
use lru::LruCache;
use proto::wire::{self, AutomatonRequest, Message, WireError};
use transport::zenoh::bytes::Encoding;
use transport::zenoh::liveliness::LivelinessToken;
use transport::zenoh::query::{Query, Queryable};
use transport::zenoh::{self, Wait};
use transport::{Counters, Keys};

use crate::automaton::{Error, Ldba, Options, translate};
use crate::constraints::Constraint;
use crate::output::json;
use crate::sequences::SequenceOptions;

/// Replies memoised per cached automaton, at most.
const MAX_MEMOISED_REPLIES: usize = 256;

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

/// Configuration of a service.
#[derive(Clone, Debug)]
pub struct ServiceConfig {
    /// Translated formulae kept (at least 1).
    pub cache_capacity: usize,
    /// Worker threads answering queries (at least 1).
    pub workers: usize,
    /// Queries waiting for a worker before new ones are refused as busy.
    pub queue_capacity: usize,
    /// How sequences are extracted (the CLI's defaults).
    pub sequence_options: SequenceOptions,
}

impl Default for ServiceConfig {
    fn default() -> Self {
        ServiceConfig {
            cache_capacity: 256,
            workers: 2,
            queue_capacity: 1024,
            sequence_options: SequenceOptions::default(),
        }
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
}

fn bump(c: &AtomicU64) {
    c.fetch_add(1, Ordering::Relaxed);
}

/// A cached translation and the replies rendered from it.
struct Entry {
    ldba: Ldba,
    replies: HashMap<(QueryKind, usize, Mode), Arc<Vec<u8>>>,
}

type Slot = Arc<Mutex<Entry>>;

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The service without zenoh: decodes requests, translates (through the cache) and renders
/// replies. Shared by the workers.
pub struct Engine {
    cache: Mutex<LruCache<String, Slot>>,
    sequence_options: SequenceOptions,
    stats: StatCounters,
    counters: Counters,
}

impl Engine {
    pub fn new(cache_capacity: usize, sequence_options: SequenceOptions) -> Engine {
        let cap = NonZeroUsize::new(cache_capacity).unwrap_or(NonZeroUsize::MIN);
        Engine {
            cache: Mutex::new(LruCache::new(cap)),
            sequence_options,
            stats: StatCounters::default(),
            counters: Counters::default(),
        }
    }

    /// Answers one query: `payload` as received on the key of `kind`.
    pub fn answer(&self, kind: QueryKind, mode: Mode, payload: &[u8]) -> Answer {
        bump(&self.stats.requests);
        bump(match mode {
            Mode::Json => &self.stats.json,
            Mode::Binary => &self.stats.binary,
        });
        let answer = catch_unwind(AssertUnwindSafe(|| self.answer_inner(kind, mode, payload)))
            .unwrap_or_else(|_| {
                bump(&self.stats.panics);
                tracing::error!(
                    "a {} query made the service panic; answered an error",
                    kind.name()
                );
                Answer::error(mode, "internal error in the automaton service")
            });
        bump(if answer.ok {
            &self.stats.ok
        } else {
            &self.stats.errors
        });
        answer
    }

    fn answer_inner(&self, kind: QueryKind, mode: Mode, payload: &[u8]) -> Answer {
        let request = match self.decode(mode, payload) {
            Ok(r) => r,
            Err(text) => return Answer::error(mode, &text),
        };
        tracing::debug!(
            kind = kind.name(),
            mode = mode.name(),
            formula = ?request.formula,
            exclusive = request.exclusive,
            state = ?request.state,
            "automaton request"
        );
        match self.render(kind, mode, &request) {
            Ok(payload) => Answer {
                ok: true,
                mode,
                payload,
            },
            Err(text) => {
                tracing::warn!(
                    kind = kind.name(),
                    formula = ?request.formula,
                    "automaton request failed: {text}"
                );
                Answer::error(mode, &text)
            }
        }
    }

    fn decode(&self, mode: Mode, payload: &[u8]) -> Result<AutomatonRequest, String> {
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
                Err(format!("bad request: {e}"))
            }
        }
    }

    /// The reply bytes for a decoded request, from the cache when possible.
    fn render(
        &self,
        kind: QueryKind,
        mode: Mode,
        request: &AutomatonRequest,
    ) -> Result<Arc<Vec<u8>>, String> {
        let slot = self.slot(request)?;
        let mut entry = lock(&slot);
        let state = match kind {
            QueryKind::Ldba => entry.ldba.initial,
            QueryKind::Sequences => {
                let n = entry.ldba.num_states();
                let q = request.state.unwrap_or(entry.ldba.initial);
                if q >= n {
                    return Err(format!(
                        "state {q} does not exist: the automaton has states 0..{}",
                        n.saturating_sub(1)
                    ));
                }
                q
            }
        };
        if let Some(bytes) = entry.replies.get(&(kind, state, mode)) {
            return Ok(Arc::clone(bytes));
        }
        let bytes = Arc::new(self.render_fresh(&mut entry.ldba, kind, mode, state)?);
        if entry.replies.len() < MAX_MEMOISED_REPLIES {
            entry
                .replies
                .insert((kind, state, mode), Arc::clone(&bytes));
        }
        Ok(bytes)
    }

    fn render_fresh(
        &self,
        ldba: &mut Ldba,
        kind: QueryKind,
        mode: Mode,
        state: usize,
    ) -> Result<Vec<u8>, String> {
        let opts = &self.sequence_options;
        let text = |r: serde_json::Result<String>| {
            r.map(|s| (s + "\n").into_bytes())
                .map_err(|e| format!("rendering the reply: {e}"))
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

    /// The cache slot of a request's formula, translating it on a miss.
    fn slot(&self, request: &AutomatonRequest) -> Result<Slot, String> {
        let key = cache_key(request);
        let cached = lock(&self.cache).get(&key).cloned();
        if let Some(slot) = cached {
            // A slot whose lock was poisoned by a panic may hold a half-updated automaton:
            // translate afresh instead.
            if !slot.is_poisoned() {
                bump(&self.stats.hits);
                return Ok(slot);
            }
        }
        bump(&self.stats.misses);
        let ldba = translate_request(request)?;
        let slot = Arc::new(Mutex::new(Entry {
            ldba,
            replies: HashMap::new(),
        }));
        let mut cache = lock(&self.cache);
        // Another worker may have translated the same formula meanwhile: keep one copy.
        match cache.get(&key) {
            Some(existing) if !existing.is_poisoned() => Ok(Arc::clone(existing)),
            _ => {
                cache.put(key, Arc::clone(&slot));
                Ok(slot)
            }
        }
    }

    pub fn stats(&self) -> Stats {
        let s = &self.stats;
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        let (accepted, wrong_version, malformed, _stale) = self.counters.snapshot();
        Stats {
            requests: get(&s.requests),
            ok: get(&s.ok),
            errors: get(&s.errors),
            json: get(&s.json),
            binary: get(&s.binary),
            cache_hits: get(&s.hits),
            cache_misses: get(&s.misses),
            cached: lock(&self.cache).len(),
            accepted,
            wrong_version,
            malformed,
            busy: get(&s.busy),
            panics: get(&s.panics),
        }
    }

    /// The error answer for a query refused because every worker is busy.
    fn busy(&self, mode: Mode) -> Answer {
        bump(&self.stats.busy);
        bump(&self.stats.requests);
        bump(&self.stats.errors);
        Answer::error(mode, "the automaton service is overloaded; try again")
    }
}

/// The cache key: formula text, exclusivity and constraints, as one string.
fn cache_key(r: &AutomatonRequest) -> String {
    let constraints = serde_json::to_string(&r.constraints).unwrap_or_default();
    format!("{}\u{0}{}\u{0}{constraints}", r.formula, r.exclusive)
}

/// Translates as the CLI does: `exclusive` first, then the request's constraints.
pub fn translate_request(r: &AutomatonRequest) -> Result<Ldba, String> {
    let mut options = Options::default();
    if r.exclusive {
        options.constraints.push(Constraint::Exclusive(Vec::new()));
    }
    options.constraints.extend(r.constraints.iter().cloned());
    translate(&r.formula, &options).map_err(|e| match e {
        Error::Parse(p) => format!("in the formula: {p}"),
        e => e.to_string(),
    })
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
    #[error("starting a worker thread: {0}")]
    Thread(#[from] std::io::Error),
}

enum Job {
    Query(QueryKind, Query),
    Stop,
}

/// A running service. Dropping it stops it (see [`AutomatonService::shutdown`]).
pub struct AutomatonService {
    engine: Arc<Engine>,
    keys: Keys,
    queryables: Vec<Queryable<()>>,
    token: Option<LivelinessToken>,
    workers: Vec<JoinHandle<()>>,
    jobs: Sender<Job>,
}

impl AutomatonService {
    /// Declares the queryables and the liveliness token on `session` and starts the workers.
    pub fn start(
        session: &zenoh::Session,
        keys: &Keys,
        config: ServiceConfig,
    ) -> Result<AutomatonService, ServiceError> {
        let engine = Arc::new(Engine::new(config.cache_capacity, config.sequence_options));
        let (jobs, queue) = crossbeam_channel::bounded::<Job>(config.queue_capacity.max(1));
        let mut service = AutomatonService {
            engine: Arc::clone(&engine),
            keys: keys.clone(),
            queryables: Vec::new(),
            token: None,
            workers: Vec::new(),
            jobs: jobs.clone(),
        };
        for i in 0..config.workers.max(1) {
            let queue = queue.clone();
            let engine = Arc::clone(&engine);
            let handle = std::thread::Builder::new()
                .name(format!("automaton-worker-{i}"))
                .spawn(move || worker(&engine, &queue))?;
            service.workers.push(handle);
        }
        for (kind, key) in [
            (QueryKind::Ldba, keys.ldba()),
            (QueryKind::Sequences, keys.sequences()),
        ] {
            let jobs = jobs.clone();
            let engine = Arc::clone(&engine);
            let queryable = session
                .declare_queryable(key.clone())
                .callback(move |query| enqueue(&jobs, &engine, kind, query))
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
        tracing::info!(
            ldba = %keys.ldba(),
            sequences = %keys.sequences(),
            workers = service.workers.len(),
            cache = config.cache_capacity.max(1),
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

    /// Undeclares the token and the queryables, lets the workers finish the queries already
    /// queued, and joins them.
    pub fn shutdown(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        if let Some(token) = self.token.take()
            && let Err(e) = token.undeclare().wait()
        {
            tracing::warn!("undeclaring the liveliness token: {e}");
        }
        for q in self.queryables.drain(..) {
            if let Err(e) = q.undeclare().wait() {
                tracing::warn!("undeclaring a queryable: {e}");
            }
        }
        for _ in 0..self.workers.len() {
            // Blocks while the queue is full; the workers are draining it.
            let _ = self.jobs.send(Job::Stop);
        }
        for w in self.workers.drain(..) {
            if w.join().is_err() {
                tracing::warn!("an automaton worker thread panicked");
            }
        }
    }
}

impl Drop for AutomatonService {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The queryable callback: runs on zenoh's threads, so it only queues the query.
fn enqueue(jobs: &Sender<Job>, engine: &Engine, kind: QueryKind, query: Query) {
    match jobs.try_send(Job::Query(kind, query)) {
        Ok(()) => {}
        Err(TrySendError::Full(Job::Query(kind, query))) => {
            let payload = payload_of(&query);
            let mode = Mode::detect(query.encoding(), &payload);
            tracing::warn!("{} query refused: the queue is full", kind.name());
            send(&query, &engine.busy(mode));
        }
        // Shutting down: dropping the query finalises it, so the caller does not wait.
        Err(_) => {}
    }
}

fn worker(engine: &Engine, queue: &Receiver<Job>) {
    while let Ok(Job::Query(kind, query)) = queue.recv() {
        let payload = payload_of(&query);
        let mode = Mode::detect(query.encoding(), &payload);
        let answer = engine.answer(kind, mode, &payload);
        send(&query, &answer);
        // The query drops here, which finalises it for the caller (zenoh#1409).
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

    #[test]
    fn engine_caches_and_reports_errors() {
        let engine = Engine::new(2, SequenceOptions::default());
        let q = br#"{"formula": "F a & G !b"}"#;
        let first = engine.answer(QueryKind::Ldba, Mode::Json, q);
        assert!(first.ok);
        let second = engine.answer(QueryKind::Sequences, Mode::Json, q);
        assert!(second.ok);
        let s = engine.stats();
        assert_eq!((s.cache_misses, s.cache_hits, s.cached), (1, 1, 1));

        let bad = engine.answer(QueryKind::Ldba, Mode::Json, br#"{"formula": "F (a"}"#);
        assert!(!bad.ok);
        let v: serde_json::Value = serde_json::from_slice(&bad.payload).unwrap();
        let text = v["error"].as_str().unwrap();
        assert!(text.contains("column"), "{text}");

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
}
