//! `flutter-worker`: serves flutter-point runs to the coordinators on the bus.

use clap::Parser;
use flutter_worker::runner::EngineRunner;
use flutter_worker::signal::StopSignal;
use flutter_worker::{NetOptions, Worker, WorkerOptions};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;
use zenoh::Wait;

/// Claims flutter-point jobs from coordinators over Zenoh, runs each coupled time
/// integration on its own OS thread and streams q(t) back.
#[derive(Debug, Parser)]
#[command(name = "flutter-worker", version)]
struct Args {
    /// Zenoh json5 configuration file (e.g. deploy/client.json5).
    #[arg(long, value_name = "FILE", visible_alias = "zenoh-config")]
    config: Option<PathBuf>,
    /// Endpoint to connect to, e.g. tcp/10.0.0.5:7447 (repeatable).
    #[arg(long, value_name = "EP")]
    connect: Vec<String>,
    /// Endpoint to listen on, e.g. tcp/0.0.0.0:7451 (repeatable).
    #[arg(long, value_name = "EP")]
    listen: Vec<String>,
    /// Zenoh mode: client, peer or router (default: client with --connect, else the
    /// configuration file's).
    #[arg(long)]
    mode: Option<String>,
    /// Enable multicast scouting (off by default).
    #[arg(long)]
    multicast_scouting: bool,
    /// Runs executed at once, one OS thread each (default: the number of CPUs).
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Threads of the flow solver within one TSD run.
    #[arg(long, value_name = "M", default_value_t = 1)]
    solver_threads: usize,
    /// Worker id (letters, digits, '-', '_', '.'); default w-<zenoh id>.
    #[arg(long)]
    id: Option<String>,
    /// Longest a claim waits for a job at the coordinator, ms.
    #[arg(long, value_name = "MS", default_value_t = 5000)]
    claim_wait_ms: u64,
    /// Steps between the surface-pressure frames of TSD runs published for monitors
    /// (`flutter monitor --surface-out`); 0: none.
    #[arg(long, value_name = "N", default_value_t = 20)]
    surface_every: u64,
    /// Give up if the router (a tcp/ or tls/ connect endpoint) does not answer within
    /// this many seconds (default: keep retrying every 2 s, saying so).
    #[arg(long, value_name = "S")]
    connect_timeout: Option<f64>,
}

/// Every argument checked before the bus is opened; returns the slot count.
fn check_args(a: &Args) -> anyhow::Result<usize> {
    let max = flutter_proto::limits::MAX_SLOTS as usize;
    let slots = match a.threads {
        Some(n) if n == 0 || n > max => {
            anyhow::bail!("--threads {n}: must be from 1 to {max}")
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if a.solver_threads == 0 || a.solver_threads > 1024 {
        anyhow::bail!(
            "--solver-threads {}: must be from 1 to 1024",
            a.solver_threads
        );
    }
    if a.claim_wait_ms == 0 || a.claim_wait_ms > flutter_proto::limits::MAX_WAIT_MS as u64 {
        anyhow::bail!(
            "--claim-wait-ms {}: must be from 1 to {}",
            a.claim_wait_ms,
            flutter_proto::limits::MAX_WAIT_MS
        );
    }
    if let Some(id) = &a.id {
        flutter_proto::keys::check_chunk("worker id", id)
            .map_err(|e| anyhow::anyhow!("--id: {e}"))?;
    }
    if let Some(t) = a.connect_timeout {
        if !(t.is_finite() && t > 0.0) {
            anyhow::bail!("--connect-timeout {t}: must be a positive number of seconds");
        }
    }
    Ok(slots)
}

fn run(a: Args) -> anyhow::Result<()> {
    if a.config.is_none() && a.connect.is_empty() && a.listen.is_empty() && !a.multicast_scouting {
        anyhow::bail!("give --connect EP (e.g. tcp/HOST:7447) or --zenoh-config FILE");
    }
    let slots = check_args(&a)?;
    let mode = a
        .mode
        .clone()
        .or_else(|| (a.config.is_none() && !a.connect.is_empty()).then(|| "client".to_string()));
    let net = NetOptions {
        config_file: a.config.clone(),
        mode,
        connect: a.connect.clone(),
        listen: a.listen.clone(),
        multicast_scouting: a.multicast_scouting,
        // Workers may start before the router or coordinator: wait for it.
        retry_connect: !a.connect.is_empty(),
    };
    let config = net.config()?;
    flutter_worker::net::wait_for_router(&config, a.connect_timeout.map(Duration::from_secs_f64))?;
    let session = zenoh::open(config)
        .wait()
        .map_err(|e| anyhow::anyhow!("cannot open the Zenoh session: {e}"))?;
    let worker = Worker::start(
        session.clone(),
        Arc::new(EngineRunner::new(a.solver_threads)),
        WorkerOptions {
            id: a.id.clone(),
            slots,
            claim_wait: Duration::from_millis(a.claim_wait_ms),
            surface_every: a.surface_every,
            ..WorkerOptions::default()
        },
    )?;
    eprintln!(
        "flutter-worker {} serving with {slots} slot(s); Ctrl-C to stop",
        worker.id()
    );
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    let why = rt.block_on(async {
        let stop = flutter_worker::signal::stop_signal();
        tokio::pin!(stop);
        let mut tick = tokio::time::interval(Duration::from_millis(500));
        loop {
            tokio::select! {
                s = &mut stop => return s.map(|s| match s {
                    StopSignal::Interrupt => "interrupted",
                    StopSignal::Terminate => "terminated",
                }),
                _ = tick.tick() => if worker.is_finished() { return Ok("a slot thread ended") },
            }
        }
    })?;
    eprintln!("flutter-worker: {why}; stopping");
    worker.stop();
    drop(rt);
    session
        .close()
        .wait()
        .map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    Ok(())
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("flutter-worker: {e:#}");
            ExitCode::from(2)
        }
    }
}
