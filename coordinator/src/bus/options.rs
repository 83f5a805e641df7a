//! The coordinator side's tunables.

use std::time::Duration;

/// Tunables of the coordinator side.
#[derive(Debug, Clone)]
pub struct BusOptions {
    /// Sweep id (a key chunk, not "coord" or "workers").
    pub sweep: String,
    /// Delay before the second retry of a job lost to the infrastructure (the first
    /// retry is immediate); it doubles with every further loss.
    pub retry_backoff: Duration,
    /// The longest delay between retries.
    pub retry_backoff_max: Duration,
    /// A lease with no message for this long is revoked.
    pub stall_timeout: Duration,
    /// A claim is answered this long before the worker's stated wait runs out.
    pub claim_margin: Duration,
    /// A result whose batches are still missing after this long revokes the lease.
    pub incomplete_grace: Duration,
    /// Interval of the monitor view.
    pub view_interval: Duration,
    /// Finished runs listed in the view.
    pub finished_in_view: usize,
    /// Fixed parallelism; `None` = the slots of the live workers.
    pub parallelism: Option<usize>,
    /// Directory of the persisted steady flows (the sweep's `steady/`); `None`: kept
    /// in memory only.
    pub steady_dir: Option<std::path::PathBuf>,
    /// A steady-flow lease older than this passes to the next worker that asks.
    pub steady_lease_timeout: Duration,
    /// The delay a waiting worker is told to leave between its steady requests.
    pub steady_retry: Duration,
    /// The host name this coordinator announces on `keys::coordinator` (the binary
    /// gives the machine's; default "unknown").
    pub host: String,
}

impl BusOptions {
    pub fn new(sweep: impl Into<String>) -> BusOptions {
        BusOptions {
            sweep: sweep.into(),
            retry_backoff: Duration::from_secs(1),
            retry_backoff_max: Duration::from_secs(30),
            stall_timeout: Duration::from_secs(120),
            claim_margin: Duration::from_millis(300),
            incomplete_grace: Duration::from_secs(5),
            view_interval: Duration::from_millis(250),
            finished_in_view: 20,
            parallelism: None,
            steady_dir: None,
            steady_lease_timeout: Duration::from_secs(600),
            steady_retry: Duration::from_millis(500),
            host: "unknown".into(),
        }
    }
}
