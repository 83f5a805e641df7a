//! The embedded default's private bus: Zenoh sessions on `tcp/127.0.0.1`, multicast
//! scouting off, so that only this process's sessions are on it.

use anyhow::anyhow;
use zenoh::{Config, Session, Wait};

/// Tries of [`open_loopback_peer`]: a port found free may be taken before the session
/// binds it.
const PEER_TRIES: usize = 5;

/// A configuration of `mode` with `endpoint` the one endpoint under `endpoints_key`
/// (`listen/endpoints` or `connect/endpoints`), multicast scouting off.
fn loopback_config(mode: &str, endpoints_key: &str, endpoint: &str) -> anyhow::Result<Config> {
    let mut c = Config::default();
    for (key, value) in [
        ("mode", format!("{mode:?}")),
        (endpoints_key, format!("[{endpoint:?}]")),
        ("scouting/multicast/enabled", "false".to_string()),
    ] {
        c.insert_json5(key, &value)
            .map_err(|e| anyhow!("bad Zenoh configuration value `{key}` = {value}: {e}"))?;
    }
    Ok(c)
}

/// Opens a peer session listening on `tcp/127.0.0.1:<free port>` with scouting off (the
/// embedded bus of `flutter sweep`, and the tests' private buses); returns it and the
/// endpoint to connect to.
pub fn open_loopback_peer() -> anyhow::Result<(Session, String)> {
    let loopback = |e: &dyn std::fmt::Display| {
        anyhow!("cannot open a loopback peer session on 127.0.0.1: {e}")
    };
    let mut last = String::new();
    for _ in 0..PEER_TRIES {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map_err(|e| loopback(&e))?
            .port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        match zenoh::open(loopback_config("peer", "listen/endpoints", &endpoint)?).wait() {
            Ok(s) => return Ok((s, endpoint)),
            Err(e) => last = e.to_string(), // the port was taken in between: retry
        }
    }
    Err(loopback(&last))
}

/// Opens a client session connected to `endpoint`, scouting off.
pub(super) fn open_loopback_client(endpoint: &str) -> anyhow::Result<Session> {
    zenoh::open(loopback_config("client", "connect/endpoints", endpoint)?)
        .wait()
        .map_err(|e| anyhow!("{e}"))
}
