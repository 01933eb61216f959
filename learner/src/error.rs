//! The learner's error: why a training run could not start or go on. Refused batches never
//! end a run (they are counted in `learner-stats.json`); these do.

use std::path::PathBuf;

use transport::zenoh;

/// Why a training run stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum LearnerError {
    /// A file of the run directory could not be written or read.
    #[error("{doing} {}: {source}", path.display())]
    Io {
        doing: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A zenoh endpoint could not be declared or used.
    #[error("{doing}: {source}")]
    Zenoh {
        doing: &'static str,
        #[source]
        source: zenoh::Error,
    },
    #[error("opening the zenoh session: {0}")]
    Connect(#[from] transport::ConnectError),
    #[error("starting the automaton service: {0}")]
    AutomatonService(#[from] automaton_service::service::ServiceError),
    /// The training configuration does not fit the environment.
    #[error("training configuration: {0}")]
    Config(String),
    /// A checkpoint could not be written, read or restored.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    #[error("the checkpoint's weights: {0}")]
    Weights(#[from] policy::weights::WeightsError),
    /// `--init-weights` named weights that do not fit the run's network.
    #[error("initial weights {}: {source}", path.display())]
    InitWeights {
        path: PathBuf,
        #[source]
        source: policy::weights::WeightsError,
    },
    /// `--resume` found a checkpoint of another run.
    #[error("checkpoint in {} is {found}, not {wanted}", run.display())]
    OtherRun {
        run: PathBuf,
        found: String,
        wanted: String,
    },
    /// An actor thread of the embedded run could not start.
    #[error("starting actor thread {actor}: {source}")]
    ActorThread {
        actor: usize,
        #[source]
        source: std::io::Error,
    },
}

impl LearnerError {
    /// A failed file operation on `path`.
    pub fn io(
        doing: &'static str,
        path: impl Into<PathBuf>,
    ) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| LearnerError::Io {
            doing,
            path,
            source,
        }
    }

    /// A failed zenoh operation.
    pub fn zenoh(doing: &'static str) -> impl FnOnce(zenoh::Error) -> Self {
        move |source| LearnerError::Zenoh { doing, source }
    }
}
