//! The coordinator under load: one coordinator (this process: the real
//! `ZenohExecutor` on a listening peer session, the real driver `run_sweep` with its
//! group-committed journal) against many workers in a second process (the real
//! `flutter_worker::Worker`s, one Zenoh client session each, claiming, sealing and
//! streaming and fitting their own runs as in production) whose runner emits, at once,
//! the sample stream of a
//! TSD run of the Goland wing (6 modes, about 900 samples, batches of 256) from a
//! synthetic two-mode response whose damping falls linearly with Q, so that every
//! search brackets and converges as a real one does.
//!
//! The coordinator's CPU (user + system, from /proc/self/task/*/stat, by thread:
//! the lease core, the driver and journal (main thread), Zenoh's threads) is read
//! before and after the sweep, the journal's fsyncs counted, the bus bytes from the
//! kernel's TCP counters of the coordinator's sockets (`ss -ti`), and the parts are
//! timed alone: a sealed 256-sample batch decoded and its seal verified, one journal
//! append with its fsync, one fit of a finished run (now the worker's cost).
//!
//! Before the sweep, the CPU a second with the workers connected and no run is read
//! over `FLUTTER_LOAD_IDLE_S` seconds (default 10), so that the per-second part of the
//! cost (claims long-polled, the core's ticks and views, Zenoh's keepalives) is told
//! apart from what the runs themselves cost.
//!
//! Run: `cargo bench -p flutter-tests --profile release --bench coordinator_load`
//! (`FLUTTER_LOAD_WORKERS` workers, default 16; `FLUTTER_LOAD_MACHS` Mach numbers,
//! default 40). The workers' process is this executable again (`FLUTTER_LOAD_ROLE=workers`).

use flutter_coordinator::bus::{BusOptions, ZenohExecutor};
use flutter_coordinator::driver::{run_sweep, SweepSetup};
use flutter_coordinator::journal::Journal;
use flutter_engine::aeroelastic::{Sample, Sink};
use flutter_engine::structure::modal_model;
use flutter_proto::codec;
use flutter_proto::record::JournalEntry;
use flutter_proto::wire::{Ending, LeaseSecret, Message, SampleBatch};
use flutter_proto::{AeroModel, Case, RunRecord, RunSpec};
use flutter_tests::{
    client_session, coarse_goland_transonic, free_endpoint, listening_peer, spawn_router, TempDir,
};
use flutter_worker::{NetOptions, Runner, Worker, WorkerOptions};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// Samples of a synthetic run at most (a TSD run of the Goland wing on the coarse mesh
/// stops early after about 900 steps: bench/boundary-tsd.md).
const RUN_STEPS: u64 = 900;

/// The synthetic flutter Q at Mach `m`, Pa (a smooth transonic dip).
fn q_flutter(m: f64) -> f64 {
    12_000.0 * (1.0 - 0.6 * (-(m - 0.88).powi(2) / 0.004).exp())
}

/// Two modes in six generalised coordinates: a lightly damped stable one and one
/// whose damping ratio is 0.04 (1 - Q / Q_f), so neutral at Q_f.
fn synthetic_runner() -> Arc<dyn Runner> {
    Arc::new(|_case: &Case, spec: &RunSpec, sink: &mut dyn Sink| {
        let n = spec.initial_q.len();
        let steps = spec.steps.min(RUN_STEPS);
        // Eight cycles of the lower mode over the planned record, as the plan does.
        let w1 = 2.0 * std::f64::consts::PI * 8.0 / (spec.steps as f64 * spec.dt_s);
        let w2 = 1.7 * w1;
        let (z1, z2) = (0.03, 0.04 * (1.0 - spec.q_pa / q_flutter(spec.mach)));
        let (mut q, mut qd, mut f) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let stride = spec.sample_stride.max(1) as u64;
        for step in (0..=steps).step_by(stride as usize) {
            let t = step as f64 * spec.dt_s;
            let m1 = (-z1 * w1 * t).exp();
            let m2 = (-z2 * w2 * t).exp();
            let (x1, v1) = (m1 * (w1 * t).cos(), -m1 * w1 * (w1 * t).sin());
            let (x2, v2) = (m2 * (w2 * t + 0.3).cos(), -m2 * w2 * (w2 * t + 0.3).sin());
            for i in 0..n {
                let (a, b) = (1.0 / (1.0 + i as f64), 0.5 * (i as f64 + 1.0).sqrt());
                q[i] = 0.0254 * (a * x1 + b * x2);
                qd[i] = 0.0254 * (a * v1 + b * v2);
                f[i] = -spec.q_pa * q[i];
            }
            let s = Sample {
                step,
                t_s: t,
                q: &q,
                qdot: &qd,
                force: &f,
                lift_n: 1e3 * q[0],
                moment_n_m: -1e2 * q[1 % n],
            };
            if sink.sample(&s).is_break() {
                return Ending::Cancelled { step };
            }
        }
        Ending::Completed { steps }
    })
}

/// The workers' process: `n` workers of one slot, each on its own client session to
/// `endpoint`, until killed.
fn workers_main(endpoint: &str, n: usize) {
    let runner = synthetic_runner();
    // FLUTTER_LOAD_SURFACE_EVERY=0: no surface publisher (the worker's default declares
    // one a slot and sweep, with a liveliness token and a cache queryable; the synthetic
    // runner publishes no frame on it).
    let surface_every = std::env::var("FLUTTER_LOAD_SURFACE_EVERY")
        .ok()
        .map(|v| v.parse().expect("FLUTTER_LOAD_SURFACE_EVERY"))
        .unwrap_or(WorkerOptions::default().surface_every);
    let mut ws = Vec::new();
    for i in 0..n {
        let s = zenoh::open(NetOptions::client(endpoint).config().unwrap())
            .wait()
            .expect("a worker session");
        ws.push(
            Worker::start(
                s,
                runner.clone(),
                WorkerOptions {
                    id: Some(format!("load-{i}")),
                    slots: 1,
                    surface_every,
                    ..WorkerOptions::default()
                },
            )
            .expect("a worker"),
        );
    }
    eprintln!("{n} workers up");
    loop {
        std::thread::sleep(Duration::from_secs(3600));
    }
}

/// CPU seconds (user + system) of this process's threads, by group.
fn cpu_by_thread() -> BTreeMap<&'static str, f64> {
    let tick = 100.0; // USER_HZ on Linux
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir("/proc/self/task").unwrap().flatten() {
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else {
            continue;
        };
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let comm = &stat[open + 1..close];
        let f: Vec<&str> = stat[close + 2..].split_whitespace().collect();
        // Fields 14 and 15 of stat (utime, stime): 11 and 12 after the comm.
        let cpu = (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / tick;
        let group = if comm.starts_with("coord-") {
            "lease core"
        } else if comm.starts_with("coordinator_loa") {
            "driver + journal (main)"
        } else {
            "zenoh + other"
        };
        *out.entry(group).or_insert(0.0) += cpu;
    }
    out
}

/// CPU seconds (user + system) of this process, threads that ended included.
fn cpu_total() -> f64 {
    stat_cpu("/proc/self/stat")
}

/// CPU seconds (user + system) of process `pid`.
fn process_cpu(pid: u32) -> f64 {
    stat_cpu(&format!("/proc/{pid}/stat"))
}

fn stat_cpu(path: &str) -> f64 {
    let stat = std::fs::read_to_string(path).unwrap();
    let close = stat.rfind(')').unwrap();
    let f: Vec<&str> = stat[close + 2..].split_whitespace().collect();
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}

/// Bytes (sent, received) on the established TCP connections of local port `port`.
fn tcp_bytes(port: u16) -> (u64, u64) {
    let out = Command::new("ss")
        .args([
            "-tinH",
            "state",
            "established",
            &format!("( sport = :{port} )"),
        ])
        .output()
        .expect("ss (iproute2)");
    let text = String::from_utf8_lossy(&out.stdout);
    let sum = |key: &str| -> u64 {
        text.split_whitespace()
            .filter_map(|w| w.strip_prefix(key))
            .filter_map(|v| v.parse::<u64>().ok())
            .sum()
    };
    (sum("bytes_sent:"), sum("bytes_received:"))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A finished synthetic run of `spec` (what the coordinator reassembles).
fn synthetic_record(spec: &RunSpec) -> RunRecord {
    let mut c = Collect(RunRecord::new(1, spec.clone(), "bench"));
    let _ = synthetic_runner().run(&Case::from_file(goland()).unwrap(), spec, &mut c);
    c.0
}

/// One real TSD run of `spec` (the production runner, one solver thread; the steady
/// flow computed first and cached, as a worker's first run of a Mach number does):
/// its CPU seconds (this thread) and its samples. What the synthetic stream stands for.
fn real_run(case: &Case, spec: &RunSpec) -> (f64, usize) {
    let runner = flutter_worker::runner::EngineRunner::new(1);
    let run = || {
        let mut c = Collect(RunRecord::new(1, spec.clone(), "bench"));
        let t = thread_cpu();
        let end = runner.run(case, spec, &mut c);
        assert!(
            matches!(end, Ending::Completed { .. }),
            "the real run: {end:?}"
        );
        (thread_cpu() - t, c.0.len())
    };
    let _first = run(); // the steady flow into the cache
    run()
}

/// Collects a run's samples into a record, as the coordinator reassembles them.
struct Collect(RunRecord);

impl Sink for Collect {
    fn sample(&mut self, s: &Sample<'_>) -> std::ops::ControlFlow<()> {
        let r = &mut self.0;
        if r.push_modal(s.q, s.qdot, s.force).is_err() {
            return std::ops::ControlFlow::Break(());
        }
        r.step.push(s.step);
        r.t_s.push(s.t_s);
        r.lift_n.push(s.lift_n);
        r.moment_n_m.push(s.moment_n_m);
        std::ops::ControlFlow::Continue(())
    }
}

/// The workers' process, killed when the bench ends, a panic included (else it
/// outlives the bench, holding its output pipe open).
struct Child(std::process::Child);

impl Drop for Child {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn goland() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/goland.toml")
}

/// The parts alone, medians, seconds: decode of a sealed batch of 256 samples, its
/// seal verified (CPU), its bytes; one journal append with its fsync (wall, CPU); one
/// fit of a run (CPU).
fn parts(dir: &Path, spec: &RunSpec) -> (f64, f64, usize, f64, f64, f64) {
    let rec = synthetic_record(spec);
    let modes = spec.initial_q.len();
    let mut b = SampleBatch::new(1, 1, 0, modes);
    for i in 0..256.min(rec.len()) {
        b.push(
            rec.step[i],
            rec.t_s[i],
            &rec.q[i],
            &rec.qdot[i],
            &rec.force[i],
            rec.lift_n[i],
            rec.moment_n_m[i],
        );
    }
    let secret = LeaseSecret([7; 32]);
    let frame = codec::encode_sealed(&Message::SampleBatch(b), &secret).unwrap();
    // CPU time of this thread (the machine is shared: wall time would count the
    // others' load), except for the journal, whose fsync waits for the disk.
    // The thread's CPU clock advances at scheduler ticks: each of 5 figures is the mean
    // over `n` calls, the median of the 5 is taken.
    let time = |n: usize, f: &mut dyn FnMut()| {
        median(
            (0..5)
                .map(|_| {
                    let t = thread_cpu();
                    for _ in 0..n {
                        f();
                    }
                    (thread_cpu() - t) / n as f64
                })
                .collect(),
        )
    };
    let wall = |n: usize, f: &mut dyn FnMut()| {
        median(
            (0..n)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_secs_f64()
                })
                .collect(),
        )
    };
    let decode = time(400, &mut || {
        std::hint::black_box(codec::decode(&frame).unwrap());
    });
    let verify = time(400, &mut || {
        assert!(std::hint::black_box(codec::verify_seal(&frame, &secret)));
    });
    let (mut j, _) = Journal::open(&dir.join("parts-journal.bin")).unwrap();
    let entry = JournalEntry {
        sweep_key: "bench".into(),
        mach_index: 0,
        record: rec.clone(),
        fit: Some(flutter_analysis::evaluate::evaluate_run(&rec)),
    };
    let append = wall(50, &mut || j.append(&entry).unwrap());
    let append_cpu = time(10, &mut || j.append(&entry).unwrap());
    let fit = time(4, &mut || {
        std::hint::black_box(flutter_analysis::evaluate::evaluate_run(&rec));
    });
    (decode, verify, frame.len(), append, append_cpu, fit)
}

/// CPU seconds of the calling thread (/proc/thread-self/schedstat, nanoseconds).
fn thread_cpu() -> f64 {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    s.split_whitespace().next().unwrap().parse::<f64>().unwrap() * 1e-9
}

fn main() {
    if std::env::var("FLUTTER_LOAD_ROLE").as_deref() == Ok("workers") {
        let ep = std::env::var("FLUTTER_LOAD_ENDPOINT").unwrap();
        let n: usize = std::env::var("FLUTTER_LOAD_N").unwrap().parse().unwrap();
        return workers_main(&ep, n);
    }
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let env = |k: &str, d: usize| {
        std::env::var(k)
            .ok()
            .map(|v| v.parse().unwrap_or_else(|_| panic!("{k}={v:?}")))
            .unwrap_or(d)
    };
    let n_workers = env("FLUTTER_LOAD_WORKERS", 16);
    let n_machs = env("FLUTTER_LOAD_MACHS", 40);
    // On the disk, not a tmpfs: the journal's fsync is part of the cost.
    let dir = TempDir::new("coordinator-load");
    let (_, case) = coarse_goland_transonic(dir.path());
    let machs: Vec<f64> = (0..n_machs)
        .map(|i| 0.60 + 0.35 * i as f64 / (n_machs.max(2) - 1) as f64)
        .map(|m| (m * 1e4).round() / 1e4)
        .collect();
    let model = modal_model(&case).unwrap();
    let setup = SweepSetup {
        case: case.clone(),
        aero: AeroModel::Tsd,
        machs: machs.clone(),
        hints_q_pa: machs.iter().map(|&m| Some(0.9 * q_flutter(m))).collect(),
        full_records: false,
    };

    // The parts alone, on a spec of the sweep.
    let spec = flutter_engine::plan::run_spec(&case, &model, machs[0], 8000.0, AeroModel::Tsd)
        .expect("a TSD spec");
    let (decode, verify, batch_bytes, append, append_cpu, fit) = parts(dir.path(), &spec);
    // A real run of the shipped case (the paper mesh, what a farm runs) at that point.
    let shipped = Case::from_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/goland-transonic.toml"),
    )
    .unwrap();
    let shipped_spec = flutter_engine::plan::run_spec(
        &shipped,
        &modal_model(&shipped).unwrap(),
        machs[0],
        8000.0,
        AeroModel::Tsd,
    )
    .expect("a TSD spec of the shipped case");
    let (real_cpu, real_samples) = real_run(&shipped, &shipped_spec);

    // The coordinator and the workers' process: the workers connect to the
    // coordinator's listening peer session (`flutter sweep --listen`: the coordinator
    // routes for its workers), or with FLUTTER_LOAD_ROUTER=1 all connect to a router in
    // a third process (a farm's layout, deploy/README.md: `zenohd` routes, the
    // coordinator is one more client).
    let via_router = std::env::var("FLUTTER_LOAD_ROUTER").as_deref() == Ok("1");
    let (session, endpoint, router) = if via_router {
        let ep = free_endpoint();
        let router = spawn_router(&ep, Duration::from_secs(30));
        (client_session(&ep), ep, Some(router))
    } else {
        let (s, ep) = listening_peer();
        (s, ep, None)
    };
    let port: u16 = endpoint.rsplit(':').next().unwrap().parse().unwrap();
    let router_pid = router.as_ref().map(|r| r.id());
    let mut bus_opts = BusOptions::new(setup.sweep_id());
    // FLUTTER_LOAD_STALL_S: the lease core's stall timeout (default BusOptions', 120 s):
    // how long a leased run may stay silent before it is revoked and run again.
    if let Ok(v) = std::env::var("FLUTTER_LOAD_STALL_S") {
        bus_opts.stall_timeout = Duration::from_secs(v.parse().expect("FLUTTER_LOAD_STALL_S"));
    }
    let ex = ZenohExecutor::start(session, &case, bus_opts).unwrap();
    let child = Command::new(std::env::current_exe().unwrap())
        .env("FLUTTER_LOAD_ROLE", "workers")
        .env("FLUTTER_LOAD_ENDPOINT", &endpoint)
        .env("FLUTTER_LOAD_N", n_workers.to_string())
        .env("RUST_LOG", "error")
        .stdin(Stdio::null())
        .spawn()
        .expect("the workers' process");
    let child = Child(child);
    let up = ex.wait_for_workers(n_workers, Duration::from_secs(120));
    assert_eq!(up, n_workers, "workers up");
    std::thread::sleep(Duration::from_secs(2));
    // The cost with the workers connected and no run (their claims long-polled, the
    // core's ticks and views, Zenoh's keepalives and timers): CPU a second, by thread.
    let idle_s = env("FLUTTER_LOAD_IDLE_S", 10) as f64;
    let (idle0, idle_total0, ti) = (cpu_by_thread(), cpu_total(), Instant::now());
    std::thread::sleep(Duration::from_secs_f64(idle_s));
    let (idle1, idle_total1, idle_wall) =
        (cpu_by_thread(), cpu_total(), ti.elapsed().as_secs_f64());
    let idle_rate = (idle_total1 - idle_total0) / idle_wall;
    let journal_path = dir.path().join("journal.bin");
    let (mut journal, _) = Journal::open(&journal_path).unwrap();
    let (cpu0, total0, bytes0, t0) = (
        cpu_by_thread(),
        cpu_total(),
        tcp_bytes(port),
        Instant::now(),
    );
    let router0 = router_pid.map(process_cpu);
    let mut ex = ex;
    let end = run_sweep(
        &setup,
        &model,
        &mut ex,
        Some(&mut journal),
        Vec::new(),
        &mut |_| {},
        std::future::pending(),
    )
    .expect("the sweep");
    let wall = t0.elapsed().as_secs_f64();
    // Threads that ended during the sweep (none is expected: the driver has no fit
    // pool any more) count as the process's total less that of the threads that remain.
    let (cpu1, total1, bytes1) = (cpu_by_thread(), cpu_total(), tcp_bytes(port));
    let router_cpu = router_pid.map(process_cpu).zip(router0).map(|(b, a)| b - a);
    let syncs = journal.syncs();
    drop(child);
    drop(router);
    ex.shutdown();
    let outcomes = end.into_outcomes().expect("a finished sweep");
    let runs: usize = outcomes.iter().map(|o| o.runs.len()).sum();
    let samples: usize = outcomes
        .iter()
        .flat_map(|o| o.runs.iter().map(|(r, _)| r.len()))
        .sum();
    let batches: usize = outcomes
        .iter()
        .flat_map(|o| o.runs.iter().map(|(r, _)| r.len().div_ceil(256)))
        .sum();
    let converged = outcomes
        .iter()
        .filter(|o| {
            matches!(
                o.search.status(),
                flutter_analysis::search::SearchStatus::Converged(_)
            )
        })
        .count();
    let mut cpu: BTreeMap<&str, f64> = cpu1
        .iter()
        .map(|(k, v)| (*k, v - cpu0.get(k).copied().unwrap_or(0.0)))
        .collect();
    let total = total1 - total0;
    let rest: f64 = cpu.values().sum();
    cpu.insert("threads that ended", (total - rest).max(0.0));
    let (sent, recv) = (bytes1.0 - bytes0.0, bytes1.1 - bytes0.1);
    let per_run = total / runs as f64;
    println!(
        "coordinator load: {n_workers} workers, {n_machs} Mach numbers ({converged} converged), \
         {runs} runs, {samples} samples ({:.0} a run), {batches} batches; wall {wall:.2} s \
         ({:.1} runs/s)",
        samples as f64 / runs as f64,
        runs as f64 / wall
    );
    println!(
        "coordinator CPU {total:.2} s: {:.2} ms a run ({})",
        1e3 * per_run,
        if via_router {
            "a client of a router in another process"
        } else {
            "the workers' listening peer: it routes for them"
        }
    );
    if let Some(r) = router_cpu {
        println!(
            "the router's CPU (not the coordinator's): {r:.2} s, {:.2} ms a run",
            1e3 * r / runs as f64
        );
    }
    for (k, v) in &cpu {
        println!(
            "  {k:<24} {v:7.2} s  {:7.3} ms a run",
            1e3 * v / runs as f64
        );
    }
    // Through a router, the sockets on `port` are the router's, every worker's
    // included: the coordinator's own bytes are not told apart there.
    if !via_router {
        println!(
            "bus bytes at the coordinator: {:.0} received and {:.0} sent a run ({:.1} MB in, {:.1} MB out)",
            recv as f64 / runs as f64,
            sent as f64 / runs as f64,
            recv as f64 / 1e6,
            sent as f64 / 1e6
        );
    }
    println!(
        "parts alone (medians, CPU): decode of a sealed batch of 256 samples ({batch_bytes} B) \
         {:.1} us, its seal verified {:.1} us; journal append + fsync of a run {:.2} ms \
         wall, {:.2} ms CPU; fit of a run {:.2} ms (on the worker: {:.1} % of a 1.5 s run)",
        1e6 * decode,
        1e6 * verify,
        1e3 * append,
        1e3 * append_cpu,
        1e3 * fit,
        100.0 * fit / 1.5
    );
    println!(
        "journal: {syncs} fsyncs for {runs} runs ({:.2} runs a group commit)",
        runs as f64 / syncs.max(1) as f64
    );
    println!(
        "lease core: {:.3} ms a batch received ({:.1} batches a run)",
        1e3 * cpu["lease core"] / batches as f64,
        batches as f64 / runs as f64
    );
    // The sweep's CPU less the idle rate over its wall time: what the runs themselves
    // cost (the idle part is paid per second, not per run; with more workers it grows
    // with them, at most in proportion, and the runs a second with them).
    let net_per_run = (total - idle_rate * wall) / runs as f64;
    println!(
        "idle, {n_workers} workers connected and no run ({idle_wall:.1} s): {:.2} ms CPU a second \
         ({:.3} ms a second a worker); the sweep's CPU less that over its wall: {:.2} ms a run",
        1e3 * idle_rate,
        1e3 * idle_rate / n_workers as f64,
        1e3 * net_per_run
    );
    for (k, v) in &idle1 {
        println!(
            "  idle {k:<24} {:7.2} ms CPU a second",
            1e3 * (v - idle0.get(k).copied().unwrap_or(0.0)) / idle_wall
        );
    }
    let per = |v: f64| if v > 0.0 { 1.5 / v } else { f64::INFINITY };
    // W workers of 1.5 s runs cost W (idle a worker + net a run / 1.5 s) a second.
    println!(
        "workers of 1.5 s runs one core feeds, by the runs' own CPU and the idle cost \
         counted in proportion to the workers: {:.0}",
        1.0 / (idle_rate / n_workers as f64 + net_per_run / 1.5)
    );
    println!(
        "workers of 1.5 s runs one core feeds, by the measured CPU a run: {:.0}",
        per(per_run)
    );
    for (k, v) in &cpu {
        println!(
            "  if {k} were the only cost on its core: {:.0}",
            per(v / runs as f64)
        );
    }
    println!(
        "  the journal's fsync alone (serial, on the driver's thread), one a run: {:.0}; \
         as grouped here ({:.2} runs a fsync): {:.0}",
        per(append),
        runs as f64 / syncs.max(1) as f64,
        per(append * syncs as f64 / runs as f64)
    );
    // The same against a real run on this machine: what a worker's run costs here
    // against what the coordinator spends on it, so that the count does not depend on
    // the host's speed (a slower host slows both alike).
    println!(
        "a real TSD run of cases/goland-transonic.toml at the sweep's first point (M {}, \
         Q {} Pa, its paper mesh, one solver thread, its steady flow cached): \
         {real_cpu:.2} s CPU, {real_samples} samples \
         (the synthetic stream: {:.0}); workers of such runs one core feeds, by the measured \
         CPU a run: {:.0}; by the runs' own CPU and the idle cost in proportion: {:.0}",
        shipped_spec.mach,
        shipped_spec.q_pa,
        samples as f64 / runs as f64,
        real_cpu / per_run,
        1.0 / (idle_rate / n_workers as f64 + net_per_run / real_cpu)
    );
}
