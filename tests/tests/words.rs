//! Words for a person: bad arguments refused before any bus is opened, a router that
//! is not there said so (bounded by --connect-timeout), an endpoint of a transport
//! the binary lacks refused at start (a binary without TLS refusing tls/ and
//! user/password is checked in `flutter_worker::net`), no panic on a broken
//! pipe, SIGTERM during a sweep answered with a message and the journal kept.

use flutter_tests::*;
use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Runs `bin ARGS` to completion (bounded); returns (exit code, stderr).
fn run(name: &str, args: &[&str]) -> (Option<i32>, String) {
    let mut p = Proc::spawn(name, &bin_path(name), args, &[("RUST_LOG", "warn")]);
    let st = p.wait_exit(Duration::from_secs(30));
    (st.code(), p.stderr())
}

#[test]
fn bad_arguments_are_refused_before_the_bus_is_opened() {
    let goland = goland_path();
    let case = goland.to_str().unwrap();
    // An endpoint nobody listens on: a refusal that came after connecting would hang
    // or talk about the router instead.
    let ep = free_endpoint();
    for (args, want) in [
        (
            vec!["--connect", ep.as_str(), "--threads", "0"],
            "--threads 0",
        ),
        (vec!["--connect", ep.as_str(), "--id", "a/b"], "--id"),
        (
            vec!["--connect", "quic/127.0.0.1:1"],
            "endpoint quic/127.0.0.1:1: the quic transport is not compiled into this binary \
             (it speaks tcp/ and tls/)",
        ),
    ] {
        let (code, err) = run("flutter-worker", &args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected {want:?} in {err}");
        assert!(
            !err.contains("no router"),
            "{args:?} connected first: {err}"
        );
    }
    for (args, want) in [
        (
            vec!["sweep", case, "--mach", "1.3"],
            "--mach 1.3: must lie in [0, 1.2]",
        ),
        (
            vec!["sweep", case, "--mach", "-0.1"],
            "--mach -0.1: must lie in [0, 1.2]",
        ),
        (
            vec!["sweep", case, "--mach", "1.1"],
            "--mach 1.1 with --aero strip: must lie in [0, 1): strip theory",
        ),
        (
            vec!["sweep", case, "--mach", "0.5,0.5"],
            "--mach: 0.5 is given twice",
        ),
        (
            vec!["sweep", case, "--local", "--listen", ep.as_str()],
            "--local runs on local threads without the bus",
        ),
        (
            vec!["point", case, "--mach", "0.5", "--q", "1e300"],
            "--q 1e300",
        ),
        (
            vec![
                "point",
                case,
                "--mach",
                "0.5",
                "--q",
                "1000",
                "--solver-threads",
                "0",
            ],
            "--solver-threads 0: must be from 1 to 1024",
        ),
    ] {
        let (code, err) = run("flutter", &args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected {want:?} in {err}");
    }
}

#[test]
fn a_missing_router_is_said_and_the_wait_is_bounded() {
    let ep = free_endpoint();
    let t0 = Instant::now();
    let (code, err) = run(
        "flutter-worker",
        &["--connect", ep.as_str(), "--connect-timeout", "3"],
    );
    let waited = t0.elapsed();
    assert_eq!(code, Some(2), "{err}");
    let want = format!("no router at {ep}: connection refused; retrying every 2 s");
    assert!(err.contains(&want), "expected {want:?} in:\n{err}");
    assert!(err.contains("gave up after"), "{err}");
    assert!(waited < Duration::from_secs(10), "{waited:?}");
    eprintln!("worker gave up on {ep} after {:.1} s", waited.as_secs_f64());
}

#[test]
fn a_closed_pipe_is_not_a_panic() {
    let goland = goland_path();
    let mut child = Command::new(bin_path("flutter"))
        .args(["modes", goland.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("flutter modes");
    // `| head -c 1`: read one byte, close the pipe.
    let mut out = child.stdout.take().unwrap();
    let mut one = [0u8; 1];
    out.read_exact(&mut one).unwrap();
    drop(out);
    let st = child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert!(st.success(), "{st}: {err}");
}

#[cfg(unix)]
#[test]
fn sigterm_during_a_sweep_says_so_and_keeps_the_journal() {
    let _g = serial();
    let dir = TempDir::new("sigterm");
    let (case_path, _) = small_goland(dir.path(), 12.0, 32, &[0.0, 0.5]);
    let out = dir.path().join("out");
    let ep = free_endpoint();
    let mut coord = spawn_flutter(
        "coord-term",
        &[
            "sweep",
            case_path.to_str().unwrap(),
            "--listen",
            &ep,
            "--out",
            out.to_str().unwrap(),
        ],
    );
    let _w = spawn_worker(&ep, "term-w", 1);
    wait_until("a run journalled", Duration::from_secs(60), || {
        journal_entries(&out).is_ok_and(|e| !e.is_empty())
    });
    let kept = journal_entries(&out).unwrap().len();
    let st = Command::new("kill")
        .args(["-TERM", &coord.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let st = coord.wait_exit(Duration::from_secs(20));
    let err = coord.stderr();
    assert_eq!(st.code(), Some(143), "{err}");
    assert!(
        err.contains("flutter: SIGTERM: stopping the sweep; its finished runs are kept in"),
        "{err}"
    );
    assert!(journal_entries(&out).unwrap().len() >= kept);
}

/// A journal of another sweep in the same --out is refused, not overwritten; a
/// journal with a corrupt middle frame is repaired with a word and a copy kept.
#[test]
fn a_foreign_journal_is_refused_and_a_damaged_one_repaired() {
    let _g = serial();
    let dir = TempDir::new("foreign");
    let (case_path, _) = small_goland(dir.path(), 4.0, 24, &[0.5]);
    let out = dir.path().join("out");
    let case = case_path.to_str().unwrap();
    let o = out.to_str().unwrap();
    let (code, err) = run("flutter", &["sweep", case, "--local", "--out", o]);
    assert_eq!(code, Some(0), "{err}");
    let runs = journal_entries(&out).unwrap().len();
    assert!(runs >= 3, "{runs}");
    // Another Mach list is another sweep: refused, the journal untouched.
    let before = std::fs::read(out.join("journal.bin")).unwrap();
    let (code, err) = run(
        "flutter",
        &["sweep", case, "--local", "--mach", "0.3", "--out", o],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("holds the journal of another sweep"), "{err}");
    assert_eq!(std::fs::read(out.join("journal.bin")).unwrap(), before);
    // One flipped bit in the middle frame: the others resume, the lost one reruns.
    let entries = flutter_proto::record::scan_journal(&before).0;
    let mid = entries.len() / 2;
    let frames: Vec<Vec<u8>> = entries
        .iter()
        .map(|e| flutter_proto::record::encode_journal_frame(e).unwrap())
        .collect();
    let at: usize = frames[..mid].iter().map(Vec::len).sum::<usize>() + frames[mid].len() / 2;
    let mut bad = before.clone();
    bad[at] ^= 0x10;
    std::fs::write(out.join("journal.bin"), &bad).unwrap();
    let (code, err) = run("flutter", &["sweep", case, "--local", "--out", o]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("1 frame(s) lost"), "{err}");
    assert!(
        err.contains(&format!("resuming: {} finished runs", runs - 1)),
        "{err}"
    );
    let copies: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with("journal.bin.corrupt-")
        })
        .collect();
    assert_eq!(copies.len(), 1);
    assert_eq!(
        std::fs::read(copies[0].path()).unwrap(),
        bad,
        "the copy is the original"
    );
    assert_eq!(journal_entries(&out).unwrap().len(), runs);
}

/// Default on resume: a run that an earlier build journalled as failed because the
/// infrastructure lost it ("gave up after 3 lost attempts") is run again, not
/// replayed; the sweep ends as the clean one did.
#[test]
fn a_journalled_infrastructure_failure_is_rerun_on_resume() {
    let _g = serial();
    let dir = TempDir::new("rerun");
    let (case_path, _) = small_goland(dir.path(), 4.0, 24, &[0.5]);
    let out = dir.path().join("out");
    let (case, o) = (case_path.to_str().unwrap(), out.to_str().unwrap());
    let (code, err) = run("flutter", &["sweep", case, "--local", "--out", o]);
    assert_eq!(code, Some(0), "{err}");
    let clean = std::fs::read_to_string(out.join("boundary.json")).unwrap();
    let mut entries = journal_entries(&out).unwrap();
    let job = entries[1].record.job_id;
    entries[1].record.outcome = flutter_proto::RunOutcome::Failed {
        step: None,
        reason: "gave up after 3 lost attempts; last: attempt 3 on w: no message for 120s".into(),
    };
    entries[1].record.step.clear();
    let bytes: Vec<u8> = entries
        .iter()
        .flat_map(|e| flutter_proto::record::encode_journal_frame(e).unwrap())
        .collect();
    std::fs::write(out.join("journal.bin"), bytes).unwrap();
    let (code, err) = run("flutter", &["sweep", case, "--local", "--out", o]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("re-running 1 run(s) journalled as lost to the infrastructure"),
        "{err}"
    );
    let line = format!("job {job:>5}  Q");
    assert!(
        err.lines()
            .any(|l| l.contains(&line) && l.ends_with("submitted")),
        "job {job} was not run again:\n{err}"
    );
    let after = std::fs::read_to_string(out.join("boundary.json")).unwrap();
    assert_eq!(after, clean, "the boundary after the re-run differs");
}

/// `flutter steady` and `flutter static` show their status line (steps, residual
/// against its peak; static iterations) only on a terminal: with standard error piped
/// there is no carriage return and no escape sequence in it. So that this is not the
/// test of a command that never shows anything, the same commands on a terminal (the
/// pseudo-terminal of util-linux's script(1)) do draw the line,
/// and with `--json` stay quiet there too.
#[test]
fn steady_and_static_progress_only_on_a_terminal() {
    let dir = TempDir::new("progress");
    let (case, _) = coarse_goland_transonic(dir.path());
    let case = case.to_str().unwrap();
    let steady = ["steady", case, "--mach", "0.85", "--alpha", "1"];
    let statics = [
        "static", case, "--mach", "0.85", "--q", "5000", "--alpha", "1",
    ];
    let bin = bin_path("flutter");
    for args in [&steady[..], &statics[..]] {
        let mut p = Proc::spawn("flutter", &bin, args, &[("RUST_LOG", "warn")]);
        let st = p.wait_exit(Duration::from_secs(120));
        let err = p.stderr();
        assert!(st.success(), "{args:?}: {err}");
        assert!(
            !err.contains('\r') && !err.contains('\x1b'),
            "{args:?} drew a status line on a pipe: {err:?}"
        );
    }
    // script(1) is util-linux's (Debian's essential bsdutils): the test needs it and
    // fails without it, never skips.
    let script = std::path::Path::new("/usr/bin/script");
    assert!(
        script.is_file(),
        "no /usr/bin/script: install util-linux (Debian: bsdutils) for the terminal half"
    );
    let on_terminal = |args: &[&str]| -> String {
        let line = std::iter::once(bin.to_str().unwrap())
            .chain(args.iter().copied())
            .collect::<Vec<_>>()
            .join(" ");
        let out = Command::new(script)
            .args(["-qec", &line, "/dev/null"])
            .env("RUST_LOG", "warn")
            .stdin(Stdio::null())
            .output()
            .expect("running script(1)");
        let text = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(out.status.success(), "{line}: {text}");
        text
    };
    let t = on_terminal(&steady);
    assert!(
        t.contains("\r\x1b[2Ksteady flow: step ") && t.contains("of its peak"),
        "no steady status line on a terminal: {t:?}"
    );
    let t = on_terminal(&statics);
    assert!(
        t.contains("\r\x1b[2Kstatic rigid flow: step ")
            && t.contains("\r\x1b[2Kstatic aeroelastic (Eq. 32): iteration "),
        "no static status lines on a terminal: {t:?}"
    );
    let mut json = steady.to_vec();
    json.push("--json");
    let t = on_terminal(&json);
    assert!(!t.contains('\x1b'), "--json drew a status line: {t:?}");
}
