//! The shipped security configuration, for real, on loopback: certificates made by
//! `deploy/tls/gen-certs.sh` (openssl), a router session built from
//! `deploy/tls/router-tls.json5` (mutual TLS, user/password, its access control as
//! shipped; only the listen port and the file paths changed) and clients built from
//! `deploy/tls/client-tls.json5` and `coordinator-tls.json5` (host, paths, user and
//! password changed).
//!
//! * A client without a certificate, with a certificate of another CA, with a wrong
//!   password or with no credentials at all is refused.
//! * A `flutter-worker` process (the harness build of the shipped binary) that logs in
//!   as `monitor`, a role the access control keeps from claiming, is on the bus (its
//!   liveliness token is seen) but gets no job; a worker that logs in as `worker`
//!   then runs the whole strip sweep over TLS, identical bit for bit to the in-process
//!   sweep.
//!
//! Nothing here is optional: without openssl, or in a binary without TLS, it fails.

use flutter_coordinator::bus::{BusOptions, ZenohExecutor};
use flutter_coordinator::driver::{run_sweep, SweepEnd, SweepEvent};
use flutter_tests::tls::{client_file, deploy, gen_certs};
use flutter_tests::*;
use flutter_worker::NetOptions;
use std::path::Path;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// The configuration of a client file, made to give up after 3 s instead of retrying
/// for ever (as the shipped one does), so that a refusal shows as an error.
fn bounded_client(file: &Path) -> zenoh::Config {
    let mut c = NetOptions {
        config_file: Some(file.to_path_buf()),
        ..Default::default()
    }
    .config()
    .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    c.insert_json5("connect/timeout_ms", "3000").unwrap();
    c.insert_json5("connect/exit_on_failure", "true").unwrap();
    c
}

fn open(c: zenoh::Config) -> Result<zenoh::Session, String> {
    ztimeout!(zenoh::open(c).wait(), Duration::from_secs(20)).map_err(|e| e.to_string())
}

#[test]
fn tls_router_refuses_strangers_and_its_access_control_keeps_jobs_from_non_workers() {
    let _g = serial();
    let dir = TempDir::new("tls");
    let certs = dir.path().join("certs");
    gen_certs(&certs);
    // A second CA and its client pair: a certificate that is not the site's.
    let other = dir.path().join("other");
    gen_certs(&other);
    let credentials = dir.path().join("credentials.txt");
    std::fs::write(
        &credentials,
        "worker:w-s3cret\ncoordinator:c-s3cret\nmonitor:m-s3cret\n",
    )
    .unwrap();

    // The router: the shipped file, on a free loopback port, with this test's files.
    let port = flutter_worker::net::free_local_port().unwrap();
    let ep = format!("tls/127.0.0.1:{port}");
    let mut router = NetOptions {
        config_file: Some(deploy("router-tls.json5")),
        listen: vec![ep.clone()],
        ..Default::default()
    }
    .config()
    .expect("deploy/tls/router-tls.json5 in this binary");
    let q = |p: &Path| format!("{:?}", p.display().to_string());
    for (k, v) in [
        (
            "transport/link/tls/listen_certificate",
            certs.join("router.pem"),
        ),
        (
            "transport/link/tls/listen_private_key",
            certs.join("router-key.pem"),
        ),
        (
            "transport/link/tls/root_ca_certificate",
            certs.join("ca.pem"),
        ),
        ("transport/auth/usrpwd/dictionary_file", credentials.clone()),
    ] {
        router.insert_json5(k, &q(&v)).unwrap();
    }
    assert_eq!(
        router.get_json("access_control/enabled").unwrap(),
        "true",
        "the shipped router has its access control on"
    );
    let _router = open(router).expect("the TLS router session");

    // Strangers.
    let d = dir.path();
    let good = client_file(
        d,
        "good",
        "client-tls.json5",
        &ep,
        &certs,
        "worker",
        "w-s3cret",
    );
    let mut no_cert = bounded_client(&good);
    no_cert
        .insert_json5("transport/link/tls/enable_mtls", "false")
        .unwrap();
    for k in ["connect_certificate", "connect_private_key"] {
        no_cert
            .insert_json5(&format!("transport/link/tls/{k}"), "null")
            .unwrap();
    }
    let mut foreign = bounded_client(&good);
    for (k, f) in [
        ("connect_certificate", "client.pem"),
        ("connect_private_key", "client-key.pem"),
    ] {
        foreign
            .insert_json5(&format!("transport/link/tls/{k}"), &q(&other.join(f)))
            .unwrap();
    }
    let wrong = bounded_client(&client_file(
        d,
        "wrong",
        "client-tls.json5",
        &ep,
        &certs,
        "worker",
        "guess",
    ));
    let mut anonymous = bounded_client(&good);
    anonymous
        .insert_json5("transport/auth/usrpwd", "{}")
        .unwrap();
    for (what, c) in [
        ("a client without a certificate", no_cert),
        ("a client with another CA's certificate", foreign),
        ("a client with a wrong password", wrong),
        ("a client without user and password", anonymous),
    ] {
        let t0 = Instant::now();
        let r = open(c);
        assert!(r.is_err(), "{what} got in");
        eprintln!(
            "{what}: refused in {:.2} s: {}",
            t0.elapsed().as_secs_f64(),
            r.err().unwrap()
        );
    }

    // The sweep: a coordinator session (user coordinator) in this process.
    let machs = [0.0, 0.5];
    let (_, case) = small_goland(d, 4.0, 24, &machs);
    let (setup, model) = strip_setup(&case, &machs);
    let reference = local_sweep(&setup, &model, 2);
    let coordinator = open(bounded_client(&client_file(
        d,
        "coordinator",
        "coordinator-tls.json5",
        &ep,
        &certs,
        "coordinator",
        "c-s3cret",
    )))
    .expect("the coordinator's TLS session");
    let mut ex = ZenohExecutor::start(coordinator, &case, BusOptions::new(setup.sweep_id()))
        .expect("the coordinator over TLS");

    let worker = |name: &str, file: &Path| {
        let file = file.to_str().unwrap();
        Proc::spawn(
            name,
            &bin_path("flutter-worker"),
            &[
                "--zenoh-config",
                file,
                "--id",
                name,
                "--threads",
                "1",
                "--claim-wait-ms",
                "500",
            ],
            &[("RUST_LOG", "info,zenoh=warn")],
        )
    };
    // Logged in, but as a monitor: the access control drops its claims.
    let as_monitor = client_file(
        d,
        "monitor",
        "client-tls.json5",
        &ep,
        &certs,
        "monitor",
        "m-s3cret",
    );
    let refused = worker("w-monitor-role", &as_monitor);
    assert_eq!(
        ex.wait_for_workers(1, Duration::from_secs(30)),
        1,
        "the monitor-role worker's liveliness token is not seen"
    );

    let (tx, rx) = mpsc::channel::<(u64, String)>();
    let sweep = std::thread::spawn(move || {
        let out = run_sweep(
            &setup,
            &model,
            &mut ex,
            None,
            Vec::new(),
            &mut |e| {
                if let SweepEvent::Finished { job_id, worker, .. } = e {
                    let _ = tx.send((job_id, worker.to_string()));
                }
            },
            std::future::pending(),
        )
        .and_then(SweepEnd::into_outcomes);
        ex.shutdown();
        out
    });
    // Several claim rounds of the refused worker (each waits 0.5 s + 2 s for a reply).
    let quiet = Duration::from_secs(6);
    if let Ok((job, by)) = rx.recv_timeout(quiet) {
        panic!("job {job} was run by {by} while only the monitor-role worker was up");
    }
    eprintln!("no job in {quiet:?} with only the monitor-role worker on the bus");

    let honest = worker("w-tls", &good);
    let out = bounded("the sweep over TLS", Duration::from_secs(120), move || {
        sweep.join().expect("the sweep thread")
    })
    .expect("the sweep over TLS");
    let by: Vec<(u64, String)> = rx.try_iter().collect();
    assert!(!by.is_empty());
    for (job, w) in &by {
        assert_eq!(w, "w-tls", "job {job} was run by {w}");
    }
    let n = assert_same_sweep(&reference, &out);
    eprintln!(
        "sweep over mutual TLS + user/password: {n} runs, all by w-tls, identical to the \
         in-process sweep"
    );
    // The worker logs every job it starts ("job J attempt A of sweep S: ...").
    let log = refused.stderr();
    assert!(
        log.contains("serving with 1 slot") && !log.contains(" attempt "),
        "the monitor-role worker:\n{log}"
    );
    assert!(honest.stderr().contains(" attempt "), "{}", honest.stderr());
}
