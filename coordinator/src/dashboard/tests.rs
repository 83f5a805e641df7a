use super::*;
use flutter_proto::codec::encode;
use flutter_proto::keys;
use flutter_proto::wire::{Message, MonitorView, WorkerView};
use std::io::{Read, Write};
use std::time::Instant;
use zenoh::Wait;

/// One HTTP/1.1 request to the dashboard; returns (status code, whole answer).
fn http(addr: SocketAddr, method: &str, path: &str, host: &str) -> (u16, String) {
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    let text = String::from_utf8_lossy(&out).into_owned();
    let code = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (code, text)
}

/// Reads an event stream until `want` and the end of its data line appear (or 10 s).
fn sse_until(addr: SocketAddr, want: &str) -> String {
    let mut s = std::net::TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    write!(
        s,
        "GET /api/events HTTP/1.1\r\nHost: localhost:{}\r\n\r\n",
        addr.port()
    )
    .unwrap();
    let t0 = Instant::now();
    let mut got = Vec::new();
    let mut buf = [0u8; 8192];
    while t0.elapsed() < Duration::from_secs(10) {
        if let Ok(n) = s.read(&mut buf) {
            got.extend_from_slice(&buf[..n]);
        }
        let text = String::from_utf8_lossy(&got);
        if let Some(i) = text.find(want) {
            // The event's data line has ended (an empty line closes an event).
            if text[i..].contains("\n\n") {
                break;
            }
        }
    }
    String::from_utf8_lossy(&got).into_owned()
}

fn view(sweep: &str, finished: u64) -> MonitorView {
    MonitorView {
        sweep: sweep.into(),
        queued: 3,
        workers: vec![WorkerView {
            worker: "w-1".into(),
            slots: 2,
            alive: true,
            finished,
        }],
        runs: Vec::new(),
        finished: Vec::new(),
        finished_total: finished,
        status: None,
    }
}

#[test]
fn addresses_default_to_loopback() {
    assert_eq!(
        parse_addr("8080").unwrap(),
        "127.0.0.1:8080".parse().unwrap()
    );
    assert!(parse_addr("[::1]:9").unwrap().ip().is_loopback());
    // The refusals name the address, and no option of a command line.
    let e = parse_addr("localhost:x").unwrap_err().to_string();
    assert!(e.starts_with("\"localhost:x\": not an address"), "{e}");
    assert!(!e.contains("--"), "{e}");
    check_bind("127.0.0.1:0".parse().unwrap(), false).unwrap();
    let e = check_bind("0.0.0.0:8080".parse().unwrap(), false)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("0.0.0.0:8080: not a loopback address") && !e.contains("--"),
        "{e}"
    );
    check_bind("0.0.0.0:8080".parse().unwrap(), true).unwrap();
    for h in [
        "localhost:8080",
        "127.0.0.1:1",
        "[::1]:80",
        "LOCALHOST",
        "127.3.4.5",
    ] {
        assert!(loopback_host(h), "{h}");
    }
    for h in ["evil.example:8080", "10.0.0.1:80", "", "[2001:db8::1]:80"] {
        assert!(!loopback_host(h), "{h}");
    }
}

/// The dashboard on a loopback bus: it serves its embedded page, picks up a
/// coordinator's view from the bus, sends it to a browser's event stream after the
/// `state` snapshot, refuses anything but reading, and refuses a foreign Host (DNS
/// rebinding) on loopback.
#[test]
fn serves_the_page_and_the_bus_read_only() {
    let (session, _ep) = crate::bus::open_loopback_peer().unwrap();
    let dash = Dashboard::start(
        &session,
        &DashboardOptions {
            addr: "127.0.0.1:0".parse().unwrap(),
            public: false,
            sweep: None,
        },
    )
    .unwrap();
    let addr = dash.local_addr();
    let host = format!("127.0.0.1:{}", addr.port());
    let (code, page) = http(addr, "GET", "/", &host);
    assert_eq!(code, 200, "{page}");
    assert!(page.contains("<script src=\"/app.js\"") && page.contains("positive is stable"));
    assert!(page.contains("default-src 'self'"), "CSP header: {page}");
    let (code, js) = http(addr, "GET", "/app.js", &host);
    assert_eq!(code, 200);
    assert!(js.contains("new EventSource(\"/api/events\")"));
    // The bus: a coordinator's view.
    let publisher = session.declare_publisher(keys::view("s-1")).wait().unwrap();
    let t0 = Instant::now();
    loop {
        publisher
            .put(encode(&Message::MonitorView(view("s-1", 4))).unwrap())
            .wait()
            .unwrap();
        let (_, state) = http(addr, "GET", "/api/state", &host);
        if state.contains("\"s-1\"") {
            assert!(state.contains("\"finished_total\":4"), "{state}");
            assert!(state.contains("positive is stable"));
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(10), "no view: {state}");
        std::thread::sleep(Duration::from_millis(50));
    }
    // A browser's stream: the snapshot, then live views.
    let s2 = session.clone();
    let feeder = std::thread::spawn(move || {
        for _ in 0..40 {
            s2.put(
                keys::view("s-1"),
                encode(&Message::MonitorView(view("s-1", 5))).unwrap(),
            )
            .wait()
            .unwrap();
            std::thread::sleep(Duration::from_millis(50));
        }
    });
    let events = sse_until(addr, "event: view");
    feeder.join().unwrap();
    let state_at = events.find("event: state").expect(&events);
    let view_at = events.find("event: view").expect(&events);
    assert!(state_at < view_at, "{events}");
    assert!(
        events[view_at..].contains("\"finished_total\":5"),
        "{events}"
    );
    // Read-only.
    for m in ["POST", "PUT", "DELETE"] {
        let (code, _) = http(addr, m, "/api/state", &host);
        assert_eq!(code, 405, "{m}");
    }
    assert_eq!(http(addr, "GET", "/api/nothing", &host).0, 404);
    // DNS rebinding: a page of another site resolving its name to 127.0.0.1.
    let (code, body) = http(addr, "GET", "/api/state", "evil.example");
    assert_eq!(code, 403, "{body}");
    dash.stop();
    assert!(std::net::TcpStream::connect(addr).is_err() || http(addr, "GET", "/", &host).0 == 0);
}
