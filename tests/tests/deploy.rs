//! What deploy/ ships works with the binaries as built:
//!
//! * every systemd unit's `ExecStart` is accepted by the binary it starts: the
//!   harness build of `flutter` / `flutter-worker` is run with the unit's own
//!   arguments (site paths mapped into the repository) followed by `--help`, which the
//!   argument parser reaches only if every flag before it exists and takes its value;
//!   every file a unit names under /etc/flutter is shipped in the repository;
//! * the Slurm batch script passes `bash -n`, refuses a call without a router, and,
//!   run with a stand-in `srun` (one node: it runs the command once), starts a
//!   worker that joins a coordinator under the script's name for it.
//!
//! (`zenohd` is not installed here, so its unit's `-c FILE` is checked only for the
//! file; `systemd-analyze verify` is a manual step, deploy/README.md.)

use flutter_coordinator::bus::{BusOptions, ZenohExecutor};
use flutter_tests::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The `ExecStart=` command line of a unit file, split at white space (the shipped
/// units quote nothing).
fn exec_start(unit: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(unit).unwrap();
    for section in ["[Unit]", "[Service]"] {
        assert!(text.contains(section), "{}: no {section}", unit.display());
    }
    let lines: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("ExecStart="))
        .collect();
    assert_eq!(lines.len(), 1, "{}: one ExecStart", unit.display());
    lines[0].split_whitespace().map(str::to_string).collect()
}

#[test]
fn every_systemd_unit_starts_its_binary_with_flags_it_has_and_files_we_ship() {
    let dir = repo().join("deploy/systemd");
    let mut units: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "service"))
        .collect();
    units.sort();
    let names: Vec<String> = units
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "flutter-sweep@.service",
            "flutter-worker.service",
            "zenohd.service"
        ]
    );
    let tmp = TempDir::new("units");
    for unit in &units {
        let name = unit.file_name().unwrap().to_string_lossy().into_owned();
        // The instance of a template unit: a shipped case.
        let argv: Vec<String> = exec_start(unit)
            .into_iter()
            .map(|a| a.replace("%i", "goland"))
            .collect();
        let bin = argv[0]
            .strip_prefix("/usr/local/bin/")
            .unwrap_or_else(|| panic!("{name}: ExecStart {} not in /usr/local/bin", argv[0]));
        let mut args = Vec::new();
        for a in &argv[1..] {
            if let Some(rest) = a.strip_prefix("/etc/flutter/") {
                let shipped = repo().join(rest);
                assert!(
                    shipped.is_file(),
                    "{name}: {a}: no {rest} in the repository"
                );
                args.push(shipped.display().to_string());
            } else if a.starts_with("/var/lib/flutter/") {
                args.push(tmp.path().join("out").display().to_string());
            } else if a.starts_with('$') {
                // An options variable, empty by default (Environment=...=).
                let var = a.trim_start_matches('$');
                let text = std::fs::read_to_string(unit).unwrap();
                assert!(
                    text.contains(&format!("Environment={var}=\n")),
                    "{name}: {a}"
                );
            } else {
                args.push(a.clone());
            }
        }
        if bin == "zenohd" {
            assert_eq!(argv[1], "-c", "{name}");
            continue;
        }
        let harness = match bin {
            "flutter" | "flutter-worker" => bin_path(bin),
            other => panic!("{name}: starts {other}, which this repository does not build"),
        };
        args.push("--help".into());
        let out = Command::new(&harness).args(&args).output().unwrap();
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && help.contains("Usage:"),
            "{name}: {bin} {} was refused: {}{}",
            args.join(" "),
            help,
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!("{name}: {bin} accepts {}", argv[1..].join(" "));
    }
}

#[test]
fn the_slurm_script_starts_a_worker_that_joins_the_router() {
    let script = repo().join("deploy/slurm/flutter-workers.sbatch");
    let st = Command::new("bash")
        .arg("-n")
        .arg(&script)
        .status()
        .unwrap();
    assert!(st.success(), "bash -n {}", script.display());
    let out = Command::new("bash").arg(&script).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("usage: sbatch"));

    // A stand-in srun for a one-node allocation: drops srun's options, runs the rest.
    let tmp = TempDir::new("slurm");
    let bin = tmp.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let srun = bin.join("srun");
    std::fs::write(
        &srun,
        "#!/bin/sh\nwhile [ \"${1#-}\" != \"$1\" ]; do shift; done\nexec \"$@\"\n",
    )
    .unwrap();
    assert!(Command::new("chmod")
        .arg("+x")
        .arg(&srun)
        .status()
        .unwrap()
        .success());
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let _g = serial();
    let (session, ep) = listening_peer();
    let case = flutter_proto::Case::from_file(goland_path()).unwrap();
    let ex = ZenohExecutor::start(session, &case, BusOptions::new("slurm-test")).unwrap();
    let worker = bin_path("flutter-worker");
    let job = Proc::spawn(
        "sbatch script",
        Path::new("bash"),
        &[script.to_str().unwrap(), &ep],
        &[
            ("PATH", &path),
            ("FLUTTER_WORKER", worker.to_str().unwrap()),
            ("SLURM_JOB_ID", "4242"),
            ("SLURM_CPUS_ON_NODE", "2"),
            ("FLUTTER_CONNECT_TIMEOUT", "30"),
            ("RUST_LOG", "info,zenoh=warn"),
        ],
    );
    assert_eq!(
        ex.wait_for_workers(1, Duration::from_secs(30)),
        1,
        "the script's worker did not join; its output:\n{}",
        job.stderr()
    );
    let log = job.wait_for_stderr("serving with", Duration::from_secs(10));
    assert!(
        log.contains("flutter-worker slurm-4242-") && log.contains("serving with 2 slot(s)"),
        "{log}"
    );
    drop(job);
    ex.shutdown();
}

/// The campaign array (`deploy/slurm/flutter-campaign.sbatch`) as three array tasks on
/// this machine against a router: tasks 1 and 2 start workers with the slots of their
/// `SLURM_CPUS_PER_TASK` (2 and 1), task 0 runs the coordinator command given after
/// `--` (a strip sweep of a reduced Goland case) with the router appended; the sweep
/// completes on those workers and task 0 then cancels the worker tasks 1-2 (a
/// stand-in `scancel` records its arguments).
#[test]
fn the_slurm_campaign_array_runs_a_coordinator_task_and_worker_tasks_sized_by_their_cpus() {
    let script = repo().join("deploy/slurm/flutter-campaign.sbatch");
    let st = Command::new("bash")
        .arg("-n")
        .arg(&script)
        .status()
        .unwrap();
    assert!(st.success(), "bash -n {}", script.display());
    // Refused: no router, no `--`, no command, not an array task.
    for args in [
        &[][..],
        &["tcp/127.0.0.1:1"][..],
        &["tcp/127.0.0.1:1", "--"][..],
        &["tcp/127.0.0.1:1", "flutter", "sweep"][..],
    ] {
        let out = Command::new("bash")
            .arg(&script)
            .args(args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("usage: sbatch --array"),
            "{args:?}"
        );
    }
    let out = Command::new("bash")
        .arg(&script)
        .args(["tcp/127.0.0.1:1", "--", "true"])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not an array task"));

    let _g = serial();
    let tmp = TempDir::new("slurm-array");
    let bin = tmp.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let called = tmp.path().join("scancel.args");
    std::fs::write(
        bin.join("scancel"),
        format!("#!/bin/sh\necho \"$@\" >> '{}'\n", called.display()),
    )
    .unwrap();
    assert!(Command::new("chmod")
        .arg("+x")
        .arg(bin.join("scancel"))
        .status()
        .unwrap()
        .success());
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let machs = [0.0, 0.5];
    let (case, _) = small_goland(tmp.path(), 4.0, 24, &machs);
    let out_dir = tmp.path().join("out");
    let router_ep = free_endpoint();
    let router = spawn_router(&router_ep, Duration::from_secs(20));
    let worker = bin_path("flutter-worker");
    let task = |n: &str, cpus: &str, cmd: &[&str]| {
        let mut args = vec![script.to_str().unwrap(), router_ep.as_str(), "--"];
        args.extend_from_slice(cmd);
        Proc::spawn(
            &format!("array task {n}"),
            Path::new("bash"),
            &args,
            &[
                ("PATH", &path),
                ("FLUTTER_WORKER", worker.to_str().unwrap()),
                ("SLURM_ARRAY_JOB_ID", "4343"),
                ("SLURM_ARRAY_TASK_ID", n),
                ("SLURM_ARRAY_TASK_MAX", "2"),
                ("SLURM_CPUS_PER_TASK", cpus),
                ("FLUTTER_CONNECT_TIMEOUT", "30"),
                ("RUST_LOG", "info,zenoh=warn,flutter_coordinator=info"),
            ],
        )
    };
    let w1 = task("1", "2", &["flutter", "sweep", "CASE"]);
    let w2 = task("2", "1", &["flutter", "sweep", "CASE"]);
    for (w, slots) in [(&w1, 2), (&w2, 1)] {
        w.wait_for_stderr(
            &format!("serving with {slots} slot(s)"),
            Duration::from_secs(30),
        );
    }
    let flutter = bin_path("flutter");
    let mut coord = task(
        "0",
        "1",
        &[
            flutter.to_str().unwrap(),
            "sweep",
            case.to_str().unwrap(),
            "--aero",
            "strip",
            "--out",
            out_dir.to_str().unwrap(),
        ],
    );
    let st = coord.wait_exit(Duration::from_secs(120));
    let log = coord.stderr();
    assert!(st.success(), "task 0: {st}\n{log}");
    assert!(out_dir.join("boundary.json").is_file(), "{log}");
    for w in ["slurm-4343-1", "slurm-4343-2"] {
        assert!(
            log.contains(&format!(" by {w}: ")),
            "worker {w} finished no run:\n{log}"
        );
    }
    let cancelled = std::fs::read_to_string(&called).unwrap_or_default();
    assert_eq!(cancelled.trim(), "4343_[1-2]", "{log}");
    drop((w1, w2, router));
}

/// The shipped Zenoh configurations load as Zenoh reads them, and the router's admits a
/// farm: Zenoh's default `transport/unicast/max_sessions` is 1,000, and every worker
/// process, the coordinator and each monitor hold one (1,024 workers behind a default
/// router were refused: bench/coordinator.md).
#[test]
fn the_zenoh_configurations_load_and_the_router_admits_a_farm() {
    for f in [
        "deploy/router.json5",
        "deploy/client.json5",
        "deploy/peer-coordinator.json5",
    ] {
        zenoh::Config::from_file(repo().join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
    }
    let router = zenoh::Config::from_file(repo().join("deploy/router.json5")).unwrap();
    assert_eq!(router.get_json("mode").unwrap(), "\"router\"");
    let max: usize = router
        .get_json("transport/unicast/max_sessions")
        .unwrap()
        .parse()
        .unwrap();
    assert!(max >= 4096, "deploy/router.json5 admits {max} sessions");
}
