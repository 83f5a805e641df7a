//! `harness-net`: the two network pieces of the network-namespace test
//! (`tests/tests/netns.rs`) that are not flutter binaries.
//!
//! * `harness-net router EP`: a Zenoh router listening on EP (what `zenohd -c
//!   deploy/router.json5` is, without its plugins), until SIGTERM/SIGINT/SIGKILL.
//! * `harness-net relay LISTEN TARGET DELAY_MS`: a TCP relay that holds every chunk of
//!   bytes for DELAY_MS milliseconds in each direction before passing it on, in order
//!   (this kernel has no `sch_netem`, so a link's delay is made in user space). A
//!   connection whose other side cannot be reached, or closes, is closed.

use std::io::{Read, Write};
use std::net::{Shutdown, TcpListener, TcpStream};
use std::process::ExitCode;
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn usage() -> ExitCode {
    eprintln!("usage: harness-net router EP | harness-net relay LISTEN TARGET DELAY_MS");
    ExitCode::from(2)
}

fn router(endpoint: &str) -> Result<(), String> {
    use zenoh::Wait;
    let cfg = flutter_worker::NetOptions {
        mode: Some("router".into()),
        listen: vec![endpoint.to_string()],
        ..Default::default()
    }
    .config()
    .map_err(|e| e.to_string())?;
    // deploy/router.json5's session limit (Zenoh's default, 1,000, refuses a big farm's
    // sessions: the coordinator_load bench runs 1,024 workers through this router).
    let mut cfg = cfg;
    let deploy = concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/router.json5");
    let max_sessions = zenoh::Config::from_file(deploy)
        .and_then(|c| c.get_json("transport/unicast/max_sessions"))
        .map_err(|e| format!("{deploy}: {e}"))?;
    cfg.insert_json5("transport/unicast/max_sessions", &max_sessions)
        .map_err(|e| e.to_string())?;
    let _session = zenoh::open(cfg)
        .wait()
        .map_err(|e| format!("router on {endpoint}: {e}"))?;
    eprintln!("router listening on {endpoint}");
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| e.to_string())?;
    rt.block_on(flutter_worker::signal::stop_signal())
        .map_err(|e| e.to_string())?;
    eprintln!("router stopping");
    Ok(())
}

/// Copies `from` to `to`, each chunk held until `delay` after it was read.
fn delayed_copy(mut from: TcpStream, mut to: TcpStream, delay: Duration) {
    let (tx, rx) = mpsc::channel::<(Instant, Vec<u8>)>();
    let writer = std::thread::spawn(move || {
        for (due, bytes) in rx {
            let now = Instant::now();
            if due > now {
                std::thread::sleep(due - now);
            }
            if to.write_all(&bytes).is_err() {
                break;
            }
        }
        let _ = to.shutdown(Shutdown::Both);
    });
    let mut buf = vec![0u8; 64 * 1024];
    loop {
        match from.read(&mut buf) {
            Ok(0) | Err(_) => break,
            Ok(n) => {
                if tx
                    .send((Instant::now() + delay, buf[..n].to_vec()))
                    .is_err()
                {
                    break;
                }
            }
        }
    }
    drop(tx);
    let _ = writer.join();
    let _ = from.shutdown(Shutdown::Both);
}

fn relay(listen: &str, target: &str, delay: Duration) -> Result<(), String> {
    let l = TcpListener::bind(listen).map_err(|e| format!("relay on {listen}: {e}"))?;
    eprintln!(
        "relay {listen} -> {target}, {} ms each way",
        delay.as_millis()
    );
    for down in l.incoming() {
        let Ok(down) = down else { continue };
        let target = target.to_string();
        std::thread::spawn(move || {
            let up = match TcpStream::connect_timeout(
                &match target.parse() {
                    Ok(a) => a,
                    Err(_) => return,
                },
                Duration::from_secs(2),
            ) {
                Ok(s) => s,
                Err(_) => {
                    let _ = down.shutdown(Shutdown::Both);
                    return;
                }
            };
            let _ = (down.set_nodelay(true), up.set_nodelay(true));
            let (Ok(down2), Ok(up2)) = (down.try_clone(), up.try_clone()) else {
                return;
            };
            let a = std::thread::spawn(move || delayed_copy(down, up, delay));
            delayed_copy(up2, down2, delay);
            let _ = a.join();
        });
    }
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let r = match args.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        ["router", ep] => router(ep),
        ["relay", listen, target, ms] => match ms.parse::<u64>() {
            Ok(ms) => relay(listen, target, Duration::from_millis(ms)),
            Err(_) => Err(format!("DELAY_MS {ms:?}: not a whole number of ms")),
        },
        _ => return usage(),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("harness-net: {e}");
            ExitCode::from(1)
        }
    }
}
