//! Across machines, for real: router, coordinator and two workers each in a Linux
//! network namespace of its own, joined to the router's by veth links
//! (10.199.k.1 router side, 10.199.k.2 node side; k = 1 coordinator, 2 and 3 the
//! workers), running a strip sweep of the Goland wing while the network misbehaves:
//!
//! * worker w1's link is rate-limited to 1 Mbit/s (`tc qdisc tbf`), so that its runs
//!   last about a second, and then cut mid-run (`ip link set down`) and restored;
//! * worker w2's link drops 5 % of the packets each way (nftables `numgen random`) and
//!   carries a 50 ms delay each way (a user-space relay, `harness-net relay`: this
//!   kernel has no `sch_netem`); w2 is frozen (SIGSTOP) at the same time as the cut,
//!   and later killed (SIGKILL) and started again;
//! * the router (`harness-net router`, a Zenoh router as `zenohd` is) is stopped and
//!   started again mid-sweep.
//!
//! The boundary (boundary.csv, every column) must equal the embedded run's of the same
//! case, byte for byte. It prints the times the coordinator took to see the cut link,
//! the frozen worker and the killed worker gone, the packets the impairments dropped,
//! and its wall time.
//!
//! It needs root, `ip` (iproute2), `tc` and `nft` (nftables), and FAILS without them.
//! It is ignored by a plain `cargo test` (a developer's machine may give no root);
//! `.ci/run` runs it: `cargo test --workspace --locked --test netns -- --ignored`.

use flutter_tests::*;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// Runs `prog args`, panicking with its output unless it succeeds; returns stdout.
fn run(prog: &str, args: &[&str]) -> String {
    let out = Command::new(prog)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{prog} {}: {e} (is it installed?)", args.join(" ")));
    assert!(
        out.status.success(),
        "{prog} {} failed: {}{}",
        args.join(" "),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The namespaces and links of one test; deleted (with their links) on drop.
struct Net {
    p: String,
    made: Vec<String>,
}

impl Net {
    const NODES: [&'static str; 3] = ["c", "w1", "w2"];

    fn ns(&self, node: &str) -> String {
        format!("{}-{node}", self.p)
    }

    /// The node-side interface of `node`'s link.
    fn dev(&self, node: &str) -> String {
        format!("{}n{}", self.p, Self::link(node))
    }

    fn link(node: &str) -> usize {
        1 + Self::NODES.iter().position(|n| *n == node).unwrap()
    }

    /// The router's address on `node`'s link.
    fn router_addr(node: &str) -> String {
        format!("10.199.{}.1", Self::link(node))
    }

    fn new() -> Net {
        let mut net = Net {
            p: format!("fn{}", std::process::id() % 100_000),
            made: Vec::new(),
        };
        for n in ["r", "c", "w1", "w2"] {
            let ns = net.ns(n);
            let _ = Command::new("ip").args(["netns", "del", &ns]).output();
            let out = Command::new("ip")
                .args(["netns", "add", &ns])
                .output()
                .expect("ip (iproute2) is needed");
            assert!(
                out.status.success(),
                "network namespaces are unavailable (ip netns add {ns}: {}); this test \
                 needs root on Linux",
                String::from_utf8_lossy(&out.stderr).trim()
            );
            net.made.push(ns.clone());
            run("ip", &["-n", &ns, "link", "set", "lo", "up"]);
        }
        let r = net.ns("r");
        for node in Self::NODES {
            let k = Self::link(node);
            let (rdev, ndev, nns) = (format!("{}r{k}", net.p), net.dev(node), net.ns(node));
            run(
                "ip",
                &[
                    "link", "add", &rdev, "netns", &r, "type", "veth", "peer", "name", &ndev,
                    "netns", &nns,
                ],
            );
            run(
                "ip",
                &[
                    "-n",
                    &r,
                    "addr",
                    "add",
                    &format!("10.199.{k}.1/24"),
                    "dev",
                    &rdev,
                ],
            );
            run("ip", &["-n", &r, "link", "set", &rdev, "up"]);
            run(
                "ip",
                &[
                    "-n",
                    &nns,
                    "addr",
                    "add",
                    &format!("10.199.{k}.2/24"),
                    "dev",
                    &ndev,
                ],
            );
            run("ip", &["-n", &nns, "link", "set", &ndev, "up"]);
        }
        net
    }

    fn link_state(&self, node: &str, up: bool) {
        let state = if up { "up" } else { "down" };
        run(
            "ip",
            &["-n", &self.ns(node), "link", "set", &self.dev(node), state],
        );
    }

    /// `prog args` inside `node`'s namespace, to completion.
    fn exec(&self, node: &str, prog: &str, args: &[&str]) -> String {
        let ns = self.ns(node);
        let mut a = vec!["netns", "exec", ns.as_str(), prog];
        a.extend_from_slice(args);
        run("ip", &a)
    }

    /// `bin args` started inside `node`'s namespace (`ip netns exec` execs it, so the
    /// guard's pid is the program's).
    fn spawn(&self, name: &str, node: &str, bin: &Path, args: &[&str], log: &str) -> Proc {
        let ns = self.ns(node);
        let bin = bin.to_str().unwrap();
        let mut a = vec!["netns", "exec", ns.as_str(), bin];
        a.extend_from_slice(args);
        Proc::spawn(name, Path::new("ip"), &a, &[("RUST_LOG", log)])
    }
}

impl Drop for Net {
    fn drop(&mut self) {
        for ns in &self.made {
            let _ = Command::new("ip").args(["netns", "del", ns]).output();
        }
    }
}

fn signal(p: &Proc, sig: &str) {
    run("kill", &[sig, &p.id().to_string()]);
}

/// Waits until `p`'s standard error holds `n` occurrences of `pattern`; returns the
/// seconds waited.
fn until_count(p: &Proc, pattern: &str, n: usize, timeout: Duration) -> f64 {
    let t0 = Instant::now();
    wait_until(
        &format!("{n} x {pattern:?} from {}", p.name),
        timeout,
        || p.stderr().matches(pattern).count() >= n,
    );
    t0.elapsed().as_secs_f64()
}

fn count(p: &Proc, pattern: &str) -> usize {
    p.stderr().matches(pattern).count()
}

/// Runs the coordinator has accepted ("job J by W: outcome").
fn finished(coord: &Proc) -> usize {
    coord
        .stderr()
        .lines()
        .filter(|l| l.contains("job ") && l.contains(" by w"))
        .count()
}

/// Waits until the coordinator has accepted `n` runs.
fn until_finished(coord: &Proc, n: usize, timeout: Duration) {
    wait_until(&format!("{n} runs accepted"), timeout, || {
        finished(coord) >= n
    });
}

/// The first number after `key` in `text`.
fn number_after(text: &str, key: &str) -> Option<u64> {
    let rest = &text[text.find(key)? + key.len()..];
    let digits: String = rest
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    digits.parse().ok()
}

#[test]
#[ignore = "needs root, ip, tc and nft (Linux network namespaces); .ci/run runs it"]
fn a_sweep_across_namespaces_survives_cut_slow_lossy_links_and_a_router_restart() {
    let _g = serial();
    let t_all = Instant::now();
    run("nft", &["--version"]);
    run("tc", &["-V"]);
    let dir = TempDir::new("netns");
    // Five Mach numbers (about 20 short strip runs): enough work left for every phase
    // below (the cut, the frozen and the killed worker, the router restart) however
    // fast the runs go; with three (12 runs) the sweep could end before the restart.
    let machs = [0.0, 0.3, 0.5, 0.6, 0.7];
    let (case, _) = small_goland(dir.path(), 4.0, 24, &machs);
    let case = case.to_str().unwrap().to_string();
    let (flutter, worker, net_bin) = (
        bin_path("flutter"),
        bin_path("flutter-worker"),
        bin_path("net"),
    );

    // The reference: the embedded run of the same case.
    let embedded = dir.path().join("embedded");
    let mut e = Proc::spawn(
        "embedded sweep",
        &flutter,
        &[
            "sweep",
            &case,
            "--aero",
            "strip",
            "--out",
            embedded.to_str().unwrap(),
        ],
        &[("RUST_LOG", "warn")],
    );
    assert!(
        e.wait_exit(Duration::from_secs(120)).success(),
        "{}",
        e.stderr()
    );
    let want = std::fs::read_to_string(embedded.join("boundary.csv")).unwrap();

    let net = Net::new();
    // w1: 1 Mbit/s out of its namespace (a queue of at most 200 ms, then drops).
    let w1dev = net.dev("w1");
    net.exec(
        "w1",
        "tc",
        &[
            "qdisc", "add", "dev", &w1dev, "root", "tbf", "rate", "1mbit", "burst", "32kbit",
            "latency", "200ms",
        ],
    );
    // w2: 5 % of packets dropped each way on its link (segments of at most one MTU,
    // not 64 kB offload super-packets, so that a packet is a wire packet) ...
    let w2dev = net.dev("w2");
    let w2router = format!("{}r{}", net.p, Net::link("w2"));
    for (ns, dev) in [(net.ns("w2"), &w2dev), (net.ns("r"), &w2router)] {
        run(
            "ip",
            &[
                "-n",
                &ns,
                "link",
                "set",
                dev,
                "gso_max_size",
                "1500",
                "gso_max_segs",
                "1",
            ],
        );
    }
    let rules = dir.path().join("impair.nft");
    std::fs::write(
        &rules,
        format!(
            "table inet impair {{\n\
             chain in {{\n type filter hook input priority 0; policy accept;\n\
               iifname \"{w2dev}\" numgen random mod 100 < 5 counter drop\n }}\n\
             chain out {{\n type filter hook output priority 0; policy accept;\n\
               oifname \"{w2dev}\" numgen random mod 100 < 5 counter drop\n }}\n\
             }}\n"
        ),
    )
    .unwrap();
    net.exec("w2", "nft", &["-f", rules.to_str().unwrap()]);
    // ... and 50 ms each way through the relay in its namespace.
    let r2 = format!("{}:7447", Net::router_addr("w2"));
    let _relay = net.spawn(
        "relay",
        "w2",
        &net_bin,
        &["relay", "127.0.0.1:7447", &r2, "50"],
        "warn",
    );

    let start_router = || {
        let r = net.spawn(
            "router",
            "r",
            &net_bin,
            &["router", "tcp/0.0.0.0:7447"],
            "warn",
        );
        r.wait_for_stderr("router listening", Duration::from_secs(20));
        r
    };
    let mut router = start_router();
    let wlog = "info,zenoh=warn";
    let ep1 = format!("tcp/{}:7447", Net::router_addr("w1"));
    let start_worker = |id: &str, node: &str, ep: &str| {
        net.spawn(
            id,
            node,
            &worker,
            &[
                "--connect",
                ep,
                "--id",
                id,
                "--threads",
                "1",
                "--claim-wait-ms",
                "2000",
            ],
            wlog,
        )
    };
    let w1 = start_worker("w1", "w1", &ep1);
    let mut w2 = start_worker("w2", "w2", "tcp/127.0.0.1:7447");
    let out = dir.path().join("netns");
    let epc = format!("tcp/{}:7447", Net::router_addr("c"));
    let mut coord = net.spawn(
        "coordinator",
        "c",
        &flutter,
        &[
            "sweep",
            &case,
            "--aero",
            "strip",
            "--connect",
            &epc,
            "--out",
            out.to_str().unwrap(),
        ],
        "warn,flutter_coordinator=info,zenoh=warn",
    );

    // Both workers on the bus and seeing the coordinator (w2's session opens over the
    // slow, lossy link), then a run just started on w1 (it logs "job J attempt A of
    // sweep S: ..." when it starts).
    for w in [&w1, &w2] {
        w.wait_for_stderr("is up", Duration::from_secs(60));
    }
    until_count(
        &w1,
        " attempt ",
        count(&w1, " attempt ") + 1,
        Duration::from_secs(60),
    );
    std::thread::sleep(Duration::from_millis(300));
    let runs_on_w1 = count(&w1, " attempt ");
    let finished_by_w1 = count(&coord, " by w1: ");
    net.link_state("w1", false);
    signal(&w2, "-STOP");
    let t_cut = Instant::now();
    until_count(&coord, "worker w1 is gone", 1, Duration::from_secs(40));
    let cut_s = t_cut.elapsed().as_secs_f64();
    until_count(&coord, "worker w2 is gone", 1, Duration::from_secs(40));
    let frozen_s = t_cut.elapsed().as_secs_f64();
    assert!(
        coord.stderr().contains("on w1: "),
        "no run of w1 was lost to the cut (cut between runs?):\n{}",
        coord.stderr()
    );
    eprintln!(
        "cut w1 in its run {runs_on_w1} ({finished_by_w1} finished before); seen gone after \
         {cut_s:.2} s; frozen w2 after {frozen_s:.2} s"
    );
    net.link_state("w1", true);
    signal(&w2, "-CONT");

    // Work goes on; then w2 is killed and started again.
    until_finished(&coord, finished(&coord) + 2, Duration::from_secs(90));
    let gone = count(&coord, "worker w2 is gone");
    let t_kill = Instant::now();
    w2.kill();
    until_count(
        &coord,
        "worker w2 is gone",
        gone + 1,
        Duration::from_secs(30),
    );
    let killed_s = t_kill.elapsed().as_secs_f64();
    w2 = start_worker("w2", "w2", "tcp/127.0.0.1:7447");

    // Then the router is stopped and started again.
    until_finished(&coord, finished(&coord) + 2, Duration::from_secs(90));
    let t_router = Instant::now();
    signal(&router, "-TERM");
    let _ = router.wait_exit(Duration::from_secs(20));
    std::thread::sleep(Duration::from_secs(1));
    router = start_router();
    until_finished(&coord, finished(&coord) + 1, Duration::from_secs(90));
    let resumed_s = t_router.elapsed().as_secs_f64();

    let st = coord.wait_exit(Duration::from_secs(180));
    assert!(st.success(), "the coordinator: {st}\n{}", coord.stderr());
    let got = std::fs::read_to_string(out.join("boundary.csv")).unwrap();
    let dropped = net.exec("w2", "nft", &["list", "table", "inet", "impair"]);
    let drops: Vec<u64> = dropped
        .match_indices("counter packets")
        .filter_map(|(i, _)| number_after(&dropped[i..], "counter packets"))
        .collect();
    let tbf = net.exec("w1", "tc", &["-s", "qdisc", "show", "dev", &w1dev]);
    let by_w: Vec<usize> = ["w1", "w2"]
        .iter()
        .map(|w| count(&coord, &format!(" by {w}: ")))
        .collect();
    eprintln!(
        "netns sweep: {} s wall; runs finished by w1 {}, by w2 {}; link cut seen after \
         {cut_s:.2} s, frozen worker {frozen_s:.2} s, killed worker {killed_s:.3} s; first \
         run after the router restart {resumed_s:.1} s; nft drops on w2 (in, out) {drops:?}; \
         tbf on w1: {}",
        t_all.elapsed().as_secs(),
        by_w[0],
        by_w[1],
        tbf.lines().nth(1).unwrap_or("").trim()
    );
    eprintln!("boundary.csv, embedded:\n{want}boundary.csv, across namespaces:\n{got}");
    assert_eq!(
        got, want,
        "the boundary across namespaces differs from the embedded one"
    );
    assert!(
        drops.len() == 2 && drops.iter().all(|&d| d > 0),
        "the 5 % loss dropped nothing: {dropped}"
    );
    assert!(
        by_w.iter().all(|&n| n > 0),
        "a worker finished no run: {by_w:?}"
    );
    assert!(
        cut_s < 25.0 && frozen_s < 25.0,
        "cut {cut_s} s, frozen {frozen_s} s"
    );
    assert!(killed_s < 3.0, "killed worker seen gone after {killed_s} s");
    drop((w1, w2, router));
}
