//! Wiring of the bus executor for `flutter sweep` and of `flutter monitor`.
//!
//! With no endpoint the sweep runs on the embedded default: a peer session on
//! `tcp/127.0.0.1:<free port>` (multicast scouting off) with local workers in this
//! process, each on its own session, so the whole bus path is exercised with no
//! router to install. With `--listen`, `--connect` or `--zenoh-config` it serves
//! remote `flutter-worker`s.

use crate::bus::monitor::{run_monitor, MonitorOptions};
use crate::bus::{BusOptions, ZenohExecutor};
use crate::commands::BusArgs;
use crate::exec::Executor;
use anyhow::{bail, Context, Result};
use flutter_proto::Case;
use flutter_worker::runner::EngineRunner;
use flutter_worker::NetOptions;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;
use zenoh::Wait;

/// How long a distributed sweep waits for its first worker.
const FIRST_WORKER_TIMEOUT: Duration = Duration::from_secs(3600);

/// The executor of a non-`--local` sweep with id `sweep_id`, keeping its steady flows
/// in `out/steady` (so that a resumed sweep does not compute them again).
pub fn executor(
    case: Arc<Case>,
    workers: usize,
    bus: &BusArgs,
    sweep_id: &str,
    out: &std::path::Path,
) -> Result<Box<dyn Executor>> {
    let mut opts = BusOptions::new(sweep_id);
    opts.steady_dir = Some(out.join("steady"));
    if bus.listen.is_empty() && bus.connect.is_empty() && bus.zenoh_config.is_none() {
        let ex = ZenohExecutor::embedded(&case, opts, workers, 1, Arc::new(EngineRunner::new(1)))
            .context("starting the embedded Zenoh session and local workers")?;
        let live = ex.wait_for_workers(workers, Duration::from_secs(30));
        eprintln!(
            "embedded bus on {}: {live} of {workers} local workers up",
            ex.endpoint().unwrap_or("loopback")
        );
        return Ok(Box::new(ex));
    }
    let net = NetOptions {
        config_file: bus.zenoh_config.clone(),
        mode: None,
        connect: bus.connect.clone(),
        listen: bus.listen.clone(),
        multicast_scouting: false,
        retry_connect: true,
    };
    let session = zenoh::open(net.config().context("the Zenoh configuration")?)
        .wait()
        .map_err(|e| anyhow::anyhow!("opening the Zenoh session: {e}"))?;
    let ex = ZenohExecutor::start(session, &case, opts)?;
    eprintln!(
        "sweep {sweep_id}: waiting for workers (listen {:?}, connect {:?})",
        bus.listen, bus.connect
    );
    if ex.wait_for_workers(1, FIRST_WORKER_TIMEOUT) == 0 {
        bail!(
            "no worker joined within {} s",
            FIRST_WORKER_TIMEOUT.as_secs()
        );
    }
    eprintln!("sweep {sweep_id}: {} workers up", ex.live_workers());
    Ok(Box::new(ex))
}

/// `flutter monitor [--connect EP] [--sweep ID] [--seconds S] [--surface-out DIR]`.
pub fn monitor(
    connect: &[String],
    config: Option<PathBuf>,
    sweep: Option<String>,
    seconds: Option<f64>,
    surface_out: Option<PathBuf>,
) -> Result<()> {
    if connect.is_empty() && config.is_none() {
        bail!(
            "--connect: give the endpoint of the coordinator or router (e.g. tcp/127.0.0.1:7447)"
        );
    }
    if let Some(s) = seconds {
        if !(s.is_finite() && s > 0.0) {
            bail!("--seconds {s}: must be positive");
        }
    }
    let net = NetOptions {
        config_file: config,
        mode: Some("client".into()),
        connect: connect.to_vec(),
        listen: Vec::new(),
        multicast_scouting: false,
        retry_connect: true,
    };
    let session = zenoh::open(net.config()?)
        .wait()
        .map_err(|e| anyhow::anyhow!("opening the Zenoh session: {e}"))?;
    let opts = MonitorOptions {
        sweep,
        duration: seconds.map(Duration::from_secs_f64),
        clear: std::io::IsTerminal::is_terminal(&std::io::stdout()),
        surface_out,
        ..MonitorOptions::default()
    };
    if let Some(d) = &opts.surface_out {
        std::fs::create_dir_all(d).with_context(|| format!("--surface-out {}", d.display()))?;
    }
    let stop = AtomicBool::new(false);
    let mut out = std::io::stdout();
    run_monitor(&session, &opts, &mut out, &stop)?;
    Ok(())
}
