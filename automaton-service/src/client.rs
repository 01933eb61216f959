//! The Rust client of the automaton service, over the binary envelope.
//!
//! ```no_run
//! # use std::time::Duration;
//! # use automaton_service::client::AutomatonClient;
//! # use proto::wire::AutomatonRequest;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let args = transport::ConnectArgs {
//!     connect: vec!["tcp/127.0.0.1:7447".into()],
//!     ..Default::default()
//! };
//! let session = transport::open(&args)?;
//! let client = AutomatonClient::new(session, args.keys(), Duration::from_secs(5))
//!     .with_sequence_cache(4096);
//! client.wait_for_service(Duration::from_secs(10))?;
//! let request = AutomatonRequest {
//!     formula: "F (at0 & F at1)".into(),
//!     exclusive: true,
//!     constraints: Vec::new(),
//!     state: Some(0),
//! };
//! let sequences = client.sequences(&request)?;
//! # Ok(()) }
//! ```

use std::collections::HashMap;
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

use proto::automaton::{LdbaJson, SequencesJson};
use proto::wire::{self, AutomatonRequest, Message};
use transport::Keys;
use transport::zenoh::bytes::Encoding;
use transport::zenoh::{self, Wait};

/// Why a query got no usable answer.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ClientError {
    /// Nobody serves the key: the query was finished without any reply.
    #[error("no automaton service answers on {key}")]
    NoService { key: String },
    /// A service may exist but did not answer in time.
    #[error("the automaton service did not answer on {key} within {timeout:?}")]
    Timeout { key: String, timeout: Duration },
    /// The service answered with an error: a bad formula, a state that does not exist, ...
    #[error("the automaton service refused the request: {0}")]
    Service(String),
    /// The reply could not be decoded (e.g. a service of another protocol version).
    #[error("undecodable reply from the automaton service: {0}")]
    Decode(String),
    /// zenoh itself failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

/// Queries `P/automaton/ldba` and `P/automaton/sequences`, taking the first reply.
pub struct AutomatonClient {
    session: zenoh::Session,
    keys: Keys,
    timeout: Duration,
    /// Sequences by request, when enabled; cleared when it reaches `cache_capacity`.
    cache: Option<Mutex<HashMap<String, SequencesJson>>>,
    cache_capacity: usize,
}

impl AutomatonClient {
    pub fn new(session: zenoh::Session, keys: Keys, timeout: Duration) -> AutomatonClient {
        AutomatonClient {
            session,
            keys,
            timeout,
            cache: None,
            cache_capacity: 0,
        }
    }

    /// Keeps sequence replies locally, so each (formula, options, state) is asked once. The
    /// cache holds at most `capacity` replies and starts over when full.
    pub fn with_sequence_cache(mut self, capacity: usize) -> AutomatonClient {
        self.cache = (capacity > 0).then(|| Mutex::new(HashMap::new()));
        self.cache_capacity = capacity;
        self
    }

    pub fn keys(&self) -> &Keys {
        &self.keys
    }

    /// Sequence replies held in the local cache.
    pub fn cached_sequences(&self) -> usize {
        self.cache.as_ref().map_or(0, |c| {
            c.lock().unwrap_or_else(PoisonError::into_inner).len()
        })
    }

    /// Waits until the service's liveliness token is visible, or `within` has passed.
    pub fn wait_for_service(&self, within: Duration) -> Result<(), ClientError> {
        let key = self.keys.automaton_alive();
        let deadline = Instant::now() + within;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let replies = self
                .session
                .liveliness()
                .get(key.clone())
                .timeout(left.clamp(Duration::from_millis(10), Duration::from_millis(500)))
                .wait()
                .map_err(|e| ClientError::Zenoh(e.to_string()))?;
            if let Ok(reply) = replies.recv()
                && reply.result().is_ok()
            {
                return Ok(());
            }
            if Instant::now() >= deadline {
                return Err(ClientError::NoService { key });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The automaton for `request.formula` (`request.state` is ignored).
    pub fn ldba(&self, request: &AutomatonRequest) -> Result<LdbaJson, ClientError> {
        let key = self.keys.ldba();
        match self.request(&key, &Message::AutomatonRequest(request.clone()))? {
            Message::Ldba(l) => Ok(*l),
            other => Err(unexpected(&other)),
        }
    }

    /// The sequences from `request.state` (default: the initial state).
    pub fn sequences(&self, request: &AutomatonRequest) -> Result<SequencesJson, ClientError> {
        let cache_key = self
            .cache
            .as_ref()
            .and_then(|_| serde_json::to_string(request).ok());
        if let (Some(cache), Some(k)) = (&self.cache, &cache_key) {
            let cache = cache.lock().unwrap_or_else(PoisonError::into_inner);
            if let Some(s) = cache.get(k) {
                return Ok(s.clone());
            }
        }
        let key = self.keys.sequences();
        let seqs = match self.request(&key, &Message::AutomatonRequest(request.clone()))? {
            Message::Sequences(s) => s,
            other => return Err(unexpected(&other)),
        };
        if let (Some(cache), Some(k)) = (&self.cache, cache_key) {
            let mut cache = cache.lock().unwrap_or_else(PoisonError::into_inner);
            if cache.len() >= self.cache_capacity {
                cache.clear();
            }
            cache.insert(k, seqs.clone());
        }
        Ok(seqs)
    }

    /// Sends one envelope to `key` and decodes the first reply. A [`Message::Error`] reply is
    /// returned as [`ClientError::Service`].
    pub fn request(&self, key: &str, message: &Message) -> Result<Message, ClientError> {
        let replies = self
            .session
            .get(key)
            .payload(wire::encode(message))
            .encoding(Encoding::APPLICATION_OCTET_STREAM)
            .timeout(self.timeout)
            .wait()
            .map_err(|e| ClientError::Zenoh(e.to_string()))?;
        let Ok(reply) = replies.recv() else {
            return Err(ClientError::NoService { key: key.into() });
        };
        drop(replies);
        match reply.into_result() {
            Ok(sample) => match wire::decode(&sample.payload().to_bytes()) {
                Ok(Message::Error(text)) => Err(ClientError::Service(text)),
                Ok(m) => Ok(m),
                Err(e) => Err(ClientError::Decode(e.to_string())),
            },
            Err(err) => {
                let bytes = err.payload().to_bytes();
                match wire::decode(&bytes) {
                    Ok(Message::Error(text)) => Err(ClientError::Service(text)),
                    Ok(other) => Err(unexpected(&other)),
                    // zenoh's own error replies are plain strings; a timeout is one of them.
                    Err(_) => {
                        let text = String::from_utf8_lossy(&bytes).into_owned();
                        if *err.encoding() == Encoding::ZENOH_STRING && text == "Timeout" {
                            Err(ClientError::Timeout {
                                key: key.into(),
                                timeout: self.timeout,
                            })
                        } else {
                            Err(ClientError::Service(text))
                        }
                    }
                }
            }
        }
    }
}

fn unexpected(m: &Message) -> ClientError {
    ClientError::Decode(format!("unexpected {} message in reply", m.kind()))
}
