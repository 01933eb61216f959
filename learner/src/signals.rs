//! SIGINT/SIGTERM as a stop flag: the learner checkpoints and exits cleanly.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// The process-wide stop flag, set by SIGINT or SIGTERM (the handler is installed once).
pub fn stop_flag() -> Arc<AtomicBool> {
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        if let Err(e) = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                // A second signal: give up on a clean stop.
                std::process::exit(130);
            }
            tracing::warn!("stop requested: finishing the current step and checkpointing");
        }) {
            tracing::warn!("no signal handler ({e}); SIGTERM will not checkpoint");
        }
        flag
    })
    .clone()
}
