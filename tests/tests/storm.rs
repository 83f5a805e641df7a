//! Faults in storms: a strip sweep of a reduced Goland case through a router
//! (`harness-net router`, what `zenohd` is), a `flutter sweep --connect` coordinator
//! process and three `flutter-worker` processes, while a seeded random schedule
//! SIGKILLs and restarts workers, freezes one for 10-20 s (SIGSTOP, SIGCONT), SIGKILLs
//! the coordinator and restarts it (it resumes from its journal) and SIGKILLs and
//! restarts the router.
//!
//! Each fault fires once the journal holds a seeded number of finished runs (so the
//! schedule means the same on a fast and a slow machine), on a worker that is up at
//! that moment; how long a process stays down is seeded too. The test prints its seed
//! and schedule first and the time each fault fired. Then:
//!
//! * boundary.csv equals the undisturbed sweep's (`flutter sweep --aero strip` with its
//!   embedded workers), byte for byte;
//! * the journal holds exactly the runs of the in-process sweep, once each, every one
//!   completed (none journalled as failed) and equal to it bit for bit: no run lost;
//! * it prints the runs the faults cost: leases made and runs started on the workers
//!   beyond the sweep's own runs.
//!
//! `cargo test -p flutter-tests --test storm -- --nocapture` runs seed 1 (part of
//! `cargo test --workspace`, so of `.ci/run`). Other seeds:
//! `FLUTTER_STORM_SEED=7 FLUTTER_STORM_SEEDS=20 cargo test -p flutter-tests --test storm
//! -- --nocapture` runs seeds 7..=26 in a row and prints one summary line per seed.

use flutter_tests::*;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// SplitMix64: the schedule's random numbers, a function of the seed alone.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi].
    fn int(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next() % (hi - lo + 1) as u64) as usize
    }
    /// Uniform in [lo, hi), to 0.1 s.
    fn secs(&mut self, lo: f64, hi: f64) -> f64 {
        let steps = ((hi - lo) * 10.0) as usize;
        lo + self.int(0, steps.saturating_sub(1)) as f64 / 10.0
    }
}

const WORKERS: usize = 3;

#[derive(Debug, Clone, Copy)]
enum Fault {
    /// SIGKILL of worker `w`, started again (same id) after `down_s`.
    KillWorker { w: usize, down_s: f64 },
    /// SIGSTOP of worker `w`, SIGCONT after `for_s` (10-20 s: past the router's 10 s
    /// link lease, so its runs are taken away while it sleeps).
    FreezeWorker { w: usize, for_s: f64 },
    /// SIGKILL of the coordinator, started again (same command) after `down_s`.
    KillCoordinator { down_s: f64 },
    /// SIGKILL of the router, started again (same endpoint) after `down_s`.
    KillRouter { down_s: f64 },
}

#[derive(Debug, Clone, Copy)]
struct Event {
    /// Fires once the journal holds this many runs.
    after_runs: usize,
    fault: Fault,
}

/// The schedule of `seed` for a sweep of `runs` runs: two worker kills, one freeze,
/// one coordinator kill and one router kill, in a seeded order, at seeded journal
/// counts in 1..=2 runs / 3 (non-decreasing), so that each has runs left to hit.
fn schedule(seed: u64, runs: usize) -> Vec<Event> {
    let mut r = Rng(seed);
    let mut faults = vec![
        Fault::KillWorker {
            w: r.int(0, WORKERS - 1),
            down_s: r.secs(0.5, 3.0),
        },
        Fault::KillWorker {
            w: r.int(0, WORKERS - 1),
            down_s: r.secs(0.5, 3.0),
        },
        Fault::FreezeWorker {
            w: r.int(0, WORKERS - 1),
            for_s: r.secs(10.0, 20.0),
        },
        Fault::KillCoordinator {
            down_s: r.secs(0.5, 3.0),
        },
        Fault::KillRouter {
            down_s: r.secs(0.5, 3.0),
        },
    ];
    // Fisher-Yates.
    for i in (1..faults.len()).rev() {
        faults.swap(i, r.int(0, i));
    }
    let mut at: Vec<usize> = faults
        .iter()
        .map(|_| r.int(1, (2 * runs / 3).max(1)))
        .collect();
    at.sort_unstable();
    at.into_iter()
        .zip(faults)
        .map(|(after_runs, fault)| Event { after_runs, fault })
        .collect()
}

/// What is down and when it comes back.
#[derive(Debug)]
enum Restore {
    Worker(usize),
    Thaw(usize),
    Coordinator,
    Router,
}

/// The processes of one storm; every log of every process ever started is kept.
struct Farm {
    router_ep: String,
    case: String,
    out: PathBuf,
    router: Option<Proc>,
    coord: Option<Proc>,
    coords_started: usize,
    workers: Vec<Option<Proc>>,
    frozen: Vec<bool>,
    logs: Vec<String>,
}

impl Farm {
    fn start_router(&mut self) {
        self.router = Some(spawn_router(&self.router_ep, Duration::from_secs(30)));
    }
    fn start_coordinator(&mut self) {
        self.coords_started += 1;
        let name = format!("coordinator-{}", self.coords_started);
        self.coord = Some(spawn_flutter(
            &name,
            &[
                "sweep",
                &self.case,
                "--aero",
                "strip",
                "--connect",
                &self.router_ep,
                "--out",
                self.out.to_str().unwrap(),
            ],
        ));
    }
    fn start_worker(&mut self, w: usize) {
        self.workers[w] = Some(spawn_worker(&self.router_ep, &format!("s{w}"), 1));
    }
    /// SIGKILLs and reaps `p`, keeping its log.
    fn kill(logs: &mut Vec<String>, p: &mut Option<Proc>) {
        if let Some(mut p) = p.take() {
            p.kill();
            logs.push(format!("==== {}\n{}", p.name, p.stderr()));
        }
    }
    fn signal(p: &Proc, sig: &str) {
        let st = std::process::Command::new("kill")
            .args([sig, &p.id().to_string()])
            .status()
            .expect("kill(1)");
        assert!(st.success(), "kill {sig} {}", p.id());
    }
    /// Every log so far, the living processes' too.
    fn all_logs(&self) -> String {
        let mut s = self.logs.join("\n");
        for p in self
            .workers
            .iter()
            .chain([&self.coord, &self.router])
            .flatten()
        {
            s.push_str(&format!("\n==== {}\n{}", p.name, p.stderr()));
        }
        s
    }
}

/// The figures of one storm.
struct Storm {
    seed: u64,
    runs: usize,
    leases: usize,
    started: usize,
    wall_s: f64,
    fired: usize,
}

/// The undisturbed references of the case: boundary.csv of the embedded sweep and the
/// in-process sweep's runs by id.
struct Reference {
    boundary_csv: String,
    runs: HashMap<u64, flutter_proto::RunRecord>,
}

fn reference(dir: &Path, case_path: &Path, case: &flutter_proto::Case, machs: &[f64]) -> Reference {
    let embedded = dir.join("embedded");
    let mut e = spawn_flutter(
        "embedded sweep",
        &[
            "sweep",
            case_path.to_str().unwrap(),
            "--aero",
            "strip",
            "--out",
            embedded.to_str().unwrap(),
        ],
    );
    assert!(
        e.wait_exit(Duration::from_secs(120)).success(),
        "{}",
        e.stderr()
    );
    let boundary_csv = std::fs::read_to_string(embedded.join("boundary.csv")).unwrap();
    let (setup, model) = strip_setup(case, machs);
    let local = local_sweep(&setup, &model, 2);
    let runs = records(&local).map(|r| (r.job_id, r.clone())).collect();
    Reference { boundary_csv, runs }
}

fn storm(seed: u64, dir: &Path, case_path: &Path, want: &Reference) -> Storm {
    let events = schedule(seed, want.runs.len());
    eprintln!(
        "storm seed {seed} ({} runs undisturbed; rerun: FLUTTER_STORM_SEED={seed} cargo test -p flutter-tests --test storm -- --nocapture):",
        want.runs.len()
    );
    for e in &events {
        eprintln!("  after {:>2} journalled runs: {:?}", e.after_runs, e.fault);
    }
    let out = dir.join(format!("storm-{seed}"));
    let mut farm = Farm {
        router_ep: free_endpoint(),
        case: case_path.to_str().unwrap().to_string(),
        out: out.clone(),
        router: None,
        coord: None,
        coords_started: 0,
        workers: (0..WORKERS).map(|_| None).collect(),
        frozen: vec![false; WORKERS],
        logs: Vec::new(),
    };
    let t0 = Instant::now();
    farm.start_router();
    for w in 0..WORKERS {
        farm.start_worker(w);
    }
    farm.start_coordinator();
    let mut pending: Vec<(f64, Restore)> = Vec::new();
    let mut next = 0;
    let deadline = Duration::from_secs(300);
    loop {
        let now = t0.elapsed().as_secs_f64();
        assert!(
            t0.elapsed() < deadline,
            "seed {seed}: the storm did not end within {deadline:?}; logs:\n{}",
            farm.all_logs()
        );
        if let Some(c) = farm.coord.as_mut() {
            if let Some(st) = c.try_status() {
                assert!(
                    st.success(),
                    "seed {seed}: the coordinator exited with {st}; logs:\n{}",
                    farm.all_logs()
                );
                break;
            }
        }
        // Processes whose time is up come back.
        let (due, later): (Vec<_>, Vec<_>) = pending.into_iter().partition(|(at, _)| *at <= now);
        pending = later;
        for (_, what) in due {
            eprintln!("  {now:6.1} s: restoring {what:?}");
            match what {
                Restore::Worker(w) => farm.start_worker(w),
                Restore::Thaw(w) => {
                    Farm::signal(farm.workers[w].as_ref().unwrap(), "-CONT");
                    farm.frozen[w] = false;
                }
                Restore::Coordinator => farm.start_coordinator(),
                Restore::Router => farm.start_router(),
            }
        }
        // The next faults, once the journal is far enough and their target is up.
        let journalled = journal_entries(&out).map(|v| v.len()).unwrap_or(0);
        while let Some(e) = events.get(next).filter(|e| journalled >= e.after_runs) {
            let up = |w: usize| farm.workers[w].is_some() && !farm.frozen[w];
            let worker = |w: usize| (0..WORKERS).map(|k| (w + k) % WORKERS).find(|&k| up(k));
            let fault = match e.fault {
                Fault::KillWorker { w, down_s } => match worker(w) {
                    Some(w) => Fault::KillWorker { w, down_s },
                    None => break,
                },
                Fault::FreezeWorker { w, for_s } => match worker(w) {
                    Some(w) => Fault::FreezeWorker { w, for_s },
                    None => break,
                },
                f @ Fault::KillCoordinator { .. } if farm.coord.is_some() => f,
                f @ Fault::KillRouter { .. } if farm.router.is_some() => f,
                _ => break,
            };
            eprintln!("  {now:6.1} s: {fault:?} ({journalled} runs journalled)");
            match fault {
                Fault::KillWorker { w, down_s } => {
                    Farm::kill(&mut farm.logs, &mut farm.workers[w]);
                    pending.push((now + down_s, Restore::Worker(w)));
                }
                Fault::FreezeWorker { w, for_s } => {
                    Farm::signal(farm.workers[w].as_ref().unwrap(), "-STOP");
                    farm.frozen[w] = true;
                    pending.push((now + for_s, Restore::Thaw(w)));
                }
                Fault::KillCoordinator { down_s } => {
                    Farm::kill(&mut farm.logs, &mut farm.coord);
                    pending.push((now + down_s, Restore::Coordinator));
                }
                Fault::KillRouter { down_s } => {
                    Farm::kill(&mut farm.logs, &mut farm.router);
                    pending.push((now + down_s, Restore::Router));
                }
            }
            next += 1;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let wall_s = t0.elapsed().as_secs_f64();
    for (w, f) in farm.frozen.iter().enumerate() {
        if *f {
            Farm::signal(farm.workers[w].as_ref().unwrap(), "-CONT");
        }
    }
    let logs = farm.all_logs();
    let fail = |what: String| fail(seed, &what, &logs);

    // The boundary, byte for byte.
    let got = std::fs::read_to_string(out.join("boundary.csv")).unwrap_or_default();
    if got != want.boundary_csv {
        fail(format!(
            "boundary.csv differs from the undisturbed one:\n{got}\nwant:\n{}",
            want.boundary_csv
        ));
    }
    // The journal: the undisturbed runs, once each, completed, bit for bit.
    let journal = journal_entries(&out).unwrap();
    let ids: Vec<u64> = journal.iter().map(|e| e.record.job_id).collect();
    let distinct: HashSet<u64> = ids.iter().copied().collect();
    if ids.len() != distinct.len() {
        fail(format!("a run is journalled twice: {ids:?}"));
    }
    let want_ids: HashSet<u64> = want.runs.keys().copied().collect();
    if distinct != want_ids {
        fail(format!(
            "journalled runs {:?} != undisturbed runs {:?}",
            sorted(&distinct),
            sorted(&want_ids)
        ));
    }
    for e in &journal {
        if e.record.outcome != flutter_proto::RunOutcome::Completed {
            fail(format!(
                "job {} journalled as {:?}",
                e.record.job_id, e.record.outcome
            ));
        }
        assert_same_record(&want.runs[&e.record.job_id], &e.record);
    }
    let leases = logs.matches(" leased to ").count();
    let started = logs
        .lines()
        .filter(|l| l.contains(" of sweep ") && l.contains(" attempt ") && l.contains(" steps"))
        .count();
    let runs = want.runs.len();
    eprintln!(
        "storm seed {seed}: passed in {wall_s:.1} s, {next}/{} faults fired, {} coordinator starts; \
         {runs} runs; {leases} leases made (+{}), {started} runs started on workers (+{})",
        events.len(),
        farm.coords_started,
        leases.saturating_sub(runs),
        started.saturating_sub(runs)
    );
    Storm {
        seed,
        runs,
        leases,
        started,
        wall_s,
        fired: next,
    }
}

fn fail(seed: u64, what: &str, logs: &str) -> ! {
    panic!("seed {seed}: {what}; logs:\n{logs}")
}

fn sorted(s: &HashSet<u64>) -> Vec<u64> {
    let mut v: Vec<u64> = s.iter().copied().collect();
    v.sort_unstable();
    v
}

fn env_u64(name: &str, default: u64) -> u64 {
    match std::env::var(name) {
        Ok(v) => v
            .parse()
            .unwrap_or_else(|_| panic!("{name}={v:?} is not a whole number")),
        Err(_) => default,
    }
}

#[test]
fn a_sweep_through_a_storm_of_kills_freezes_and_restarts_keeps_its_boundary() {
    let _g = serial();
    let first = env_u64("FLUTTER_STORM_SEED", 1);
    let n = env_u64("FLUTTER_STORM_SEEDS", 1).max(1);
    let dir = TempDir::new("storm");
    let machs = [0.0, 0.3, 0.5, 0.6, 0.7];
    let (case_path, case) = small_goland(dir.path(), 12.0, 128, &machs);
    let want = reference(dir.path(), &case_path, &case, &machs);
    let mut done = Vec::new();
    for seed in first..first + n {
        done.push(storm(seed, dir.path(), &case_path, &want));
    }
    eprintln!("seed  runs  leases  extra  started  extra  faults  wall (s)");
    for s in &done {
        eprintln!(
            "{:>4}  {:>4}  {:>6}  {:>5}  {:>7}  {:>5}  {:>6}  {:>8.1}",
            s.seed,
            s.runs,
            s.leases,
            s.leases.saturating_sub(s.runs),
            s.started,
            s.started.saturating_sub(s.runs),
            s.fired,
            s.wall_s
        );
        assert_eq!(s.fired, 5, "seed {}: not every fault fired", s.seed);
    }
}
