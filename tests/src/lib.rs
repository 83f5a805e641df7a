//! Shared loopback harness of the flutter integration tests.
//!
//! * Zenoh on `tcp/127.0.0.1:<free port>` only, multicast scouting off.
//! * Every wait is bounded: [`ztimeout!`] runs a blocking expression on its own thread
//!   and panics with the expression's text when it overruns; [`wait_until`] polls a
//!   condition against a deadline.
//! * [`Proc`] guards a real `flutter-worker` or `flutter` process: SIGKILL and reap on
//!   drop, standard error collected line by line (for assertions and, on failure, for
//!   diagnosis: the text is printed when a guard is dropped during a panic).
//! * Sweep helpers: a reduced Goland case file, the in-process reference sweep
//!   ([`LocalExecutor`]) and the bit-for-bit comparison of two sweeps.
//!
//! The binaries are looked up next to the test executable
//! (`target/<profile>/deps/<test>` -> `target/<profile>/flutter-worker`);
//! `cargo test --workspace` builds them.

use anyhow::{anyhow, Context, Result};
use flutter_analysis::search::SearchStatus;
use flutter_coordinator::driver::{run_sweep, MachOutcome, SweepEnd, SweepEvent, SweepSetup};
use flutter_coordinator::exec::Executor;
use flutter_coordinator::local::LocalExecutor;
use flutter_engine::aeroelastic::RunContext;
use flutter_engine::structure::{modal_model, ModalModel};
use flutter_proto::{AeroModel, Case, RunRecord};
use flutter_worker::NetOptions;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use zenoh::{Session, Wait};

/// Default bound of one blocking step of a test.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(60);

/// Runs `f` on its own thread and returns its value, or panics naming `what` once
/// `timeout` has passed (the thread is left behind: the test has failed anyway).
pub fn bounded<T: Send + 'static>(
    what: &str,
    timeout: Duration,
    f: impl FnOnce() -> T + Send + 'static,
) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::Builder::new()
        .name(format!(
            "bounded: {}",
            what.chars().take(40).collect::<String>()
        ))
        .spawn(move || {
            let _ = tx.send(f());
        })
        .expect("spawning a bounded thread");
    match rx.recv_timeout(timeout) {
        Ok(v) => v,
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
            panic!("timed out after {timeout:?}: {what}")
        }
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
            panic!("{what}: panicked (see above)")
        }
    }
}

/// `ztimeout!(expr)` / `ztimeout!(expr, duration)`: evaluates `expr` (moved onto a
/// thread) within [`DEFAULT_TIMEOUT`] or `duration`, else panics with its text.
#[macro_export]
macro_rules! ztimeout {
    ($e:expr) => {
        $crate::ztimeout!($e, $crate::DEFAULT_TIMEOUT)
    };
    ($e:expr, $t:expr) => {
        $crate::bounded(stringify!($e), $t, move || $e)
    };
}

/// Polls `cond` every 10 ms until it holds; panics naming `what` after `timeout`.
pub fn wait_until(what: &str, timeout: Duration, mut cond: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !cond() {
        assert!(
            t0.elapsed() < timeout,
            "timed out after {timeout:?} waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// One multi-process scenario at a time: the machine has two cores.
pub fn serial() -> MutexGuard<'static, ()> {
    static SERIAL: Mutex<()> = Mutex::new(());
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

/// `tcp/127.0.0.1:<port>` with a port that was free a moment ago.
pub fn free_endpoint() -> String {
    let port = flutter_worker::net::free_local_port().expect("binding 127.0.0.1:0");
    format!("tcp/127.0.0.1:{port}")
}

/// A Zenoh router listening on `endpoint` (`harness-net router`: what `zenohd -c
/// deploy/router.json5` is, with that file's session limit), up once it says so.
pub fn spawn_router(endpoint: &str, timeout: Duration) -> Proc {
    let r = Proc::spawn(
        "router",
        &bin_path("net"),
        &["router", endpoint],
        &[("RUST_LOG", "warn")],
    );
    r.wait_for_stderr("router listening", timeout);
    r
}

/// A peer session listening on a free loopback port (scouting off) and its endpoint.
pub fn listening_peer() -> (Session, String) {
    flutter_coordinator::bus::open_loopback_peer().expect("a loopback peer session")
}

/// An embedded executor of `case` (as `flutter sweep` with no endpoint starts it): a
/// loopback peer session and `workers` local engine workers of one slot each.
pub fn embedded_executor(
    case: &Case,
    opts: flutter_coordinator::bus::BusOptions,
    workers: usize,
) -> Result<flutter_coordinator::bus::ZenohExecutor> {
    let runner: Arc<dyn flutter_worker::Runner> =
        Arc::new(flutter_worker::runner::EngineRunner::new(1));
    flutter_coordinator::bus::ZenohExecutor::embedded(
        case,
        opts,
        workers,
        1,
        &mut |session, id, slots| {
            let w = flutter_worker::Worker::start(
                session,
                runner.clone(),
                flutter_worker::WorkerOptions {
                    id: Some(id),
                    slots,
                    ..flutter_worker::WorkerOptions::default()
                },
            )?;
            Ok(Box::new(move || w.stop()) as flutter_coordinator::bus::StopWorker)
        },
    )
}

/// A client session connected to `endpoint`, scouting off.
pub fn client_session(endpoint: &str) -> Session {
    let cfg = NetOptions::client(endpoint)
        .config()
        .expect("client config");
    let ep = endpoint.to_string();
    ztimeout!(zenoh::open(cfg).wait(), Duration::from_secs(10))
        .unwrap_or_else(|e| panic!("client session to {ep}: {e}"))
}

/// Path of a binary under test (`flutter-worker` or `flutter`): this package builds
/// them from their own sources as `harness-<name>` next to the test executable, so that
/// `cargo test` always runs the current code.
pub fn bin_path(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("current_exe");
    let mut dir = exe.parent().expect("test binary directory").to_path_buf();
    if dir.ends_with("deps") {
        dir.pop();
    }
    let p = dir.join(format!("harness-{name}{}", std::env::consts::EXE_SUFFIX));
    assert!(
        p.is_file(),
        "binary {} not found: it is built by `cargo test -p flutter-tests` (a [[bin]] of this package)",
        p.display()
    );
    p
}

/// A child process that is SIGKILLed and reaped when dropped; its standard error is
/// collected line by line.
#[derive(Debug)]
pub struct Proc {
    pub name: String,
    child: Child,
    stderr: Arc<Mutex<String>>,
    reader: Option<JoinHandle<()>>,
}

impl Proc {
    /// Starts `bin args...` with standard error piped into the log.
    pub fn spawn(name: &str, bin: &Path, args: &[&str], env: &[(&str, &str)]) -> Proc {
        let mut cmd = Command::new(bin);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name} ({}): {e}", bin.display()));
        let stderr = Arc::new(Mutex::new(String::new()));
        let pipe = child.stderr.take().expect("piped stderr");
        let (buf, tag) = (stderr.clone(), name.to_string());
        let reader = std::thread::Builder::new()
            .name(format!("stderr of {tag}"))
            .spawn(move || {
                for line in BufReader::new(pipe).lines() {
                    let Ok(line) = line else { break };
                    if std::env::var_os("FLUTTER_TEST_ECHO").is_some() {
                        eprintln!("[{tag}] {line}");
                    }
                    let mut b = buf.lock().unwrap();
                    b.push_str(&line);
                    b.push('\n');
                }
            })
            .expect("stderr reader thread");
        Proc {
            name: name.to_string(),
            child,
            stderr,
            reader: Some(reader),
        }
    }

    /// Process id.
    pub fn id(&self) -> u32 {
        self.child.id()
    }

    /// Standard error so far.
    pub fn stderr(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// Waits until standard error contains `pattern`; returns the text.
    pub fn wait_for_stderr(&self, pattern: &str, timeout: Duration) -> String {
        let t0 = Instant::now();
        loop {
            let s = self.stderr();
            if s.contains(pattern) {
                return s;
            }
            assert!(
                t0.elapsed() < timeout,
                "{}: {pattern:?} not on stderr within {timeout:?}; stderr:\n{s}",
                self.name
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// `None` while it runs.
    pub fn try_status(&mut self) -> Option<ExitStatus> {
        self.child.try_wait().expect("try_wait")
    }

    /// Waits for the process to exit by itself within `timeout` (else kills it and
    /// panics with its standard error).
    pub fn wait_exit(&mut self, timeout: Duration) -> ExitStatus {
        let t0 = Instant::now();
        loop {
            if let Some(st) = self.try_status() {
                if let Some(r) = self.reader.take() {
                    let _ = r.join();
                }
                return st;
            }
            if t0.elapsed() >= timeout {
                let _ = self.child.kill();
                let _ = self.child.wait();
                panic!(
                    "{} did not exit within {timeout:?}; stderr:\n{}",
                    self.name,
                    self.stderr()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGKILL and reap.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
        if std::thread::panicking() {
            eprintln!("---- stderr of {} ----\n{}", self.name, self.stderr());
        }
    }
}

/// A `flutter-worker --connect EP --threads N --id ID` process.
pub fn spawn_worker(endpoint: &str, id: &str, threads: usize) -> Proc {
    spawn_worker_with(endpoint, id, threads, &[])
}

/// As [`spawn_worker`], with `extra` options (e.g. `--surface-every 100`).
pub fn spawn_worker_with(endpoint: &str, id: &str, threads: usize, extra: &[&str]) -> Proc {
    let bin = bin_path("flutter-worker");
    let t = threads.to_string();
    let mut args = vec![
        "--connect",
        endpoint,
        "--threads",
        &t,
        "--id",
        id,
        "--claim-wait-ms",
        "2000",
    ];
    args.extend_from_slice(extra);
    Proc::spawn(id, &bin, &args, &[("RUST_LOG", "info,zenoh=warn")])
}

/// `cases/goland-transonic.toml` on the coarse TSD mesh, written into `dir`; returns
/// its path and the parsed case.
pub fn coarse_goland_transonic(dir: &Path) -> (PathBuf, Case) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/goland-transonic.toml");
    let text = std::fs::read_to_string(&p).expect("reading cases/goland-transonic.toml");
    assert!(
        text.contains("grid = \"paper\""),
        "cases/goland-transonic.toml lost its grid line"
    );
    let text = text.replace("grid = \"paper\"", "grid = \"coarse\"");
    let out = dir.join("goland-transonic-coarse.toml");
    std::fs::write(&out, text).expect("writing the test case");
    let case = Case::from_file(&out).expect("the coarse case parses");
    (out, case)
}

/// A `flutter ARGS...` process.
pub fn spawn_flutter(name: &str, args: &[&str]) -> Proc {
    let bin = bin_path("flutter");
    Proc::spawn(
        name,
        &bin,
        args,
        &[("RUST_LOG", "warn,flutter_coordinator=info,zenoh=warn")],
    )
}

/// A fresh directory under the system temp directory, removed on drop.
#[derive(Debug)]
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let p = std::env::temp_dir().join(format!("flutter-it-{tag}-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("creating a temp dir");
        TempDir(p)
    }
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// `cases/goland.toml` of the repository.
pub fn goland_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/goland.toml")
}

/// Writes a reduced Goland case into `dir` (`[run] cycles`, `steps_per_period`,
/// `[sweep] machs` replaced) and returns its path and the parsed case.
pub fn small_goland(
    dir: &Path,
    cycles: f64,
    steps_per_period: usize,
    machs: &[f64],
) -> (PathBuf, Case) {
    let text = std::fs::read_to_string(goland_path()).expect("reading cases/goland.toml");
    let mut out = String::new();
    let (mut c, mut s, mut m) = (false, false, false);
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with("cycles") {
            out.push_str(&format!("cycles = {cycles:?}\n"));
            c = true;
        } else if t.starts_with("steps_per_period") {
            out.push_str(&format!("steps_per_period = {steps_per_period}\n"));
            s = true;
        } else if t.starts_with("machs") {
            out.push_str(&format!("machs = {machs:?}\n"));
            m = true;
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    assert!(
        c && s && m,
        "cases/goland.toml lost its cycles/steps_per_period/machs lines"
    );
    let p = dir.join("goland-small.toml");
    std::fs::write(&p, out).expect("writing the test case");
    let case = Case::from_file(&p).expect("the reduced Goland case parses");
    (p, case)
}

/// The strip sweep of `case` at `machs` with linear p-k hints (as `flutter sweep`).
pub fn strip_setup(case: &Case, machs: &[f64]) -> (SweepSetup, ModalModel) {
    let model = modal_model(case).expect("structural model");
    let setup = SweepSetup {
        case: case.clone(),
        aero: AeroModel::Strip,
        machs: machs.to_vec(),
        hints_q_pa: flutter_coordinator::linear::pk_hints(case, &model, machs),
        full_records: false,
    };
    (setup, model)
}

/// Runs a whole sweep on `ex` with no journal.
pub fn sweep_on(
    setup: &SweepSetup,
    model: &ModalModel,
    ex: &mut dyn Executor,
) -> Result<Vec<MachOutcome>> {
    run_sweep(
        setup,
        model,
        ex,
        None,
        Vec::new(),
        &mut |_: SweepEvent<'_>| {},
        std::future::pending(),
    )
    .and_then(SweepEnd::into_outcomes)
}

/// The reference: the same sweep on the in-process executor.
pub fn local_sweep(setup: &SweepSetup, model: &ModalModel, threads: usize) -> Vec<MachOutcome> {
    let mut ex = LocalExecutor::new(Arc::new(setup.case.clone()), threads, RunContext::default())
        .expect("local executor");
    sweep_on(setup, model, &mut ex).expect("the local sweep")
}

/// The flutter dynamic pressure of a converged search, Pa.
pub fn q_flutter(o: &MachOutcome) -> Result<f64> {
    match o.search.status() {
        SearchStatus::Converged(fp) => Ok(fp.q_flutter_pa),
        other => Err(anyhow!("Mach {}: not converged: {other:?}", o.mach)),
    }
}

/// Every record in an outcome list.
pub fn records(out: &[MachOutcome]) -> impl Iterator<Item = &RunRecord> {
    out.iter().flat_map(|o| o.runs.iter().map(|(r, _)| r))
}

/// Checks that two sweeps proposed the same runs (same job ids and specifications) and that every run is identical bit
/// for bit (every sample's step, t, q, qdot and force), and that the boundaries agree
/// bit for bit. Returns the number of runs compared.
pub fn assert_same_sweep(a: &[MachOutcome], b: &[MachOutcome]) -> usize {
    assert_eq!(a.len(), b.len(), "Mach count");
    let mut n = 0;
    for (oa, ob) in a.iter().zip(b) {
        assert_eq!(oa.mach.to_bits(), ob.mach.to_bits());
        assert_eq!(oa.runs.len(), ob.runs.len(), "Mach {}: run count", oa.mach);
        // `runs` is in completion order, which depends on the executor: compare by id.
        fn sorted(o: &MachOutcome) -> Vec<&RunRecord> {
            let mut v: Vec<&RunRecord> = o.runs.iter().map(|(r, _)| r).collect();
            v.sort_by_key(|r| r.job_id);
            v
        }
        for (ra, rb) in sorted(oa).into_iter().zip(sorted(ob)) {
            assert_same_record(ra, rb);
            n += 1;
        }
        let (qa, qb) = (q_flutter(oa).unwrap(), q_flutter(ob).unwrap());
        assert_eq!(
            qa.to_bits(),
            qb.to_bits(),
            "Mach {}: Q_f {qa} vs {qb}",
            oa.mach
        );
    }
    n
}

/// Two records of the same run agree bit for bit.
pub fn assert_same_record(a: &RunRecord, b: &RunRecord) {
    let j = a.job_id;
    assert_eq!(a.job_id, b.job_id);
    assert_eq!(a.spec, b.spec, "job {j}: spec");
    assert_eq!(a.outcome, b.outcome, "job {j}: outcome");
    assert_eq!(a.step, b.step, "job {j}: steps");
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.t_s), bits(&b.t_s), "job {j}: t");
    for i in 0..a.len() {
        assert_eq!(bits(&a.q[i]), bits(&b.q[i]), "job {j} sample {i}: q");
        assert_eq!(
            bits(&a.qdot[i]),
            bits(&b.qdot[i]),
            "job {j} sample {i}: qdot"
        );
        assert_eq!(
            bits(&a.force[i]),
            bits(&b.force[i]),
            "job {j} sample {i}: force"
        );
    }
    assert_eq!(bits(&a.lift_n), bits(&b.lift_n), "job {j}: lift");
}

/// A completed record holds every sample 0..=steps by the stride, in order, once.
pub fn assert_every_sample_once_in_order(r: &RunRecord) {
    let stride = r.spec.sample_stride.max(1) as usize;
    let want: Vec<u64> = (0..=r.spec.steps).step_by(stride).collect();
    assert_eq!(r.step.len(), want.len(), "job {}: sample count", r.job_id);
    assert_eq!(r.step, want, "job {}: step sequence", r.job_id);
    for v in [&r.q, &r.qdot, &r.force] {
        assert_eq!(v.len(), want.len());
    }
    assert_eq!(r.t_s.len(), want.len());
}

/// Log lines of this process's `tracing`, kept for assertions (installed once).
pub fn captured_log() -> Arc<Mutex<Vec<u8>>> {
    static LOG: std::sync::OnceLock<Arc<Mutex<Vec<u8>>>> = std::sync::OnceLock::new();
    LOG.get_or_init(|| {
        let buf = Arc::new(Mutex::new(Vec::new()));
        let b = buf.clone();
        let _ = tracing_subscriber::fmt()
            .with_env_filter(tracing_subscriber::EnvFilter::new(
                "warn,flutter_coordinator=info",
            ))
            .with_ansi(false)
            .with_writer(move || LogWriter(b.clone()))
            .try_init();
        buf
    })
    .clone()
}

/// The captured log as text.
pub fn log_text() -> String {
    String::from_utf8_lossy(&captured_log().lock().unwrap()).into_owned()
}

struct LogWriter(Arc<Mutex<Vec<u8>>>);

impl std::io::Write for LogWriter {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Reads the journal of `dir` (`journal.bin`); missing = empty.
pub fn journal_entries(dir: &Path) -> Result<Vec<flutter_proto::record::JournalEntry>> {
    let p = dir.join("journal.bin");
    let bytes = match std::fs::read(&p) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| p.display().to_string()),
    };
    Ok(flutter_proto::record::decode_journal(&bytes).0)
}

/// The shipped TLS material on loopback (`tests/tests/tls.rs`, the bus bench): the
/// certificates of `deploy/tls/gen-certs.sh` and client files made from
/// `deploy/tls/client-tls.json5`.
pub mod tls {
    use std::path::{Path, PathBuf};

    /// A file of `deploy/tls/`.
    pub fn deploy(file: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../deploy/tls")
            .join(file)
    }

    /// Runs `deploy/tls/gen-certs.sh HOST` into `dir` (a CA, the router's pair for
    /// localhost and 127.0.0.1, a client pair).
    pub fn gen_certs(dir: &Path) {
        std::fs::create_dir_all(dir).unwrap();
        let out = std::process::Command::new("sh")
            .arg(deploy("gen-certs.sh"))
            .arg("localhost")
            .env("CERT_DIR", dir)
            .env("CERT_SAN", "DNS:localhost,IP:127.0.0.1")
            .output()
            .expect("sh deploy/tls/gen-certs.sh (needs sh and openssl)");
        assert!(
            out.status.success(),
            "deploy/tls/gen-certs.sh failed (is openssl installed?): {}",
            String::from_utf8_lossy(&out.stderr)
        );
        for f in [
            "ca.pem",
            "router.pem",
            "router-key.pem",
            "client.pem",
            "client-key.pem",
        ] {
            assert!(dir.join(f).is_file(), "gen-certs.sh made no {f}");
        }
    }

    /// `text` with `from` replaced by `to`, which must occur in it.
    fn subst(text: &str, from: &str, to: &str, file: &str) -> String {
        assert!(text.contains(from), "{file} no longer contains {from:?}");
        text.replace(from, to)
    }

    /// The shipped client configuration `shipped` (`client-tls.json5` or
    /// `coordinator-tls.json5`) for `endpoint`, with the certificates of `certs` and
    /// the given user and password, written to `dir/<name>.json5`.
    pub fn client_file(
        dir: &Path,
        name: &str,
        shipped: &str,
        endpoint: &str,
        certs: &Path,
        user: &str,
        password: &str,
    ) -> PathBuf {
        let shipped = deploy(shipped);
        let what = shipped.display().to_string();
        let text = std::fs::read_to_string(&shipped).unwrap_or_else(|e| panic!("{what}: {e}"));
        let text = subst(&text, "tls/router.example:7447", endpoint, &what);
        let text = subst(
            &text,
            "deploy/tls/certs/",
            &format!("{}/", certs.display()),
            &what,
        );
        let lines: Vec<String> = text
            .lines()
            .map(|l| {
                if l.trim_start().starts_with("usrpwd: {") {
                    format!("      usrpwd: {{ user: {user:?}, password: {password:?} }},")
                } else {
                    l.to_string()
                }
            })
            .collect();
        assert!(
            lines.iter().any(|l| l.contains(&format!("user: {user:?}"))),
            "{what} has no `usrpwd: {{ ... }}` line"
        );
        let p = dir.join(format!("{name}.json5"));
        std::fs::write(&p, lines.join("\n")).unwrap();
        p
    }
}
