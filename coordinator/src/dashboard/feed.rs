//! The dashboard's subscriptions on the bus, feeding a [`Hub`].
//!
//! Zenoh callbacks only decode and put into the hub (which never waits). One thread
//! fetches each running run's samples from step 0 from its coordinator every
//! [`HISTORY_INTERVAL`] and sends each job's latest surface frame at most every
//! [`SURFACE_INTERVAL`]. Nothing is published or answered on the bus.

use super::hub::{Hub, LinearPoint};
use crate::bus::monitor::{fetch_history, subscribe_surfaces};
use anyhow::anyhow;
use flutter_proto::codec;
use flutter_proto::keys;
use flutter_proto::wire::Message;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::{Session, Wait};

/// How often the samples of each running run are fetched.
pub const HISTORY_INTERVAL: Duration = Duration::from_millis(500);
/// Shortest interval between two surface frames of one job sent to browsers.
pub const SURFACE_INTERVAL: Duration = Duration::from_millis(250);
/// Timeout of one history query.
const HISTORY_TIMEOUT: Duration = Duration::from_secs(2);

/// Mach number -> linear flutter Q, Pa (None: none in range).
pub type LinearFn = Arc<dyn Fn(f64) -> Option<f64> + Send + Sync>;

type LinearSource = Arc<Mutex<Option<(String, LinearFn)>>>;

/// The running feed; dropping it undeclares the subscriptions and stops the thread.
pub struct Feed {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    linear: LinearSource,
    _subs: Vec<Box<dyn std::any::Any + Send>>,
}

impl std::fmt::Debug for Feed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Feed").finish_non_exhaustive()
    }
}

impl Feed {
    pub fn start(
        session: &Session,
        hub: Arc<Mutex<Hub>>,
        sweep: Option<String>,
    ) -> anyhow::Result<Feed> {
        let z = |e: zenoh::Error| anyhow!("zenoh: {e}");
        let (view_key, status_key, surface_key) = match &sweep {
            Some(s) => (keys::view(s), keys::status(s), keys::surface_all(s)),
            None => (keys::view_all(), keys::status_all(), keys::surfaces_all()),
        };
        let mut subs: Vec<Box<dyn std::any::Any + Send>> = Vec::new();
        let h = hub.clone();
        subs.push(Box::new(
            session
                .declare_subscriber(view_key)
                .callback(move |s| match codec::decode(&s.payload().to_bytes()) {
                    Ok(Message::MonitorView(v)) => h.lock().unwrap().on_view(v),
                    Ok(m) => tracing::debug!("unexpected {} on {}", m.kind_name(), s.key_expr()),
                    Err(e) => tracing::warn!("undecodable view on {}: {e}", s.key_expr()),
                })
                .wait()
                .map_err(z)?,
        ));
        let h = hub.clone();
        subs.push(Box::new(
            session
                .declare_subscriber(status_key)
                .callback(move |s| match codec::decode(&s.payload().to_bytes()) {
                    Ok(Message::SweepStatus(st)) => h.lock().unwrap().on_status(st),
                    Ok(m) => tracing::debug!("unexpected {} on {}", m.kind_name(), s.key_expr()),
                    Err(e) => tracing::warn!("undecodable status on {}: {e}", s.key_expr()),
                })
                .wait()
                .map_err(z)?,
        ));
        let fresh: Arc<Mutex<BTreeMap<(String, u64), bool>>> = Arc::default();
        let (h, fr) = (hub.clone(), fresh.clone());
        subs.push(Box::new(subscribe_surfaces(
            session,
            surface_key,
            move |f| {
                let k = (f.sweep.clone(), f.job_id);
                if h.lock().unwrap().on_surface(*f) {
                    fr.lock().unwrap().insert(k, true);
                }
            },
        )?));
        let stop = Arc::new(AtomicBool::new(false));
        let linear: LinearSource = Arc::default();
        let (st, sess, lin) = (stop.clone(), session.clone(), linear.clone());
        let thread = std::thread::Builder::new()
            .name("dashboard-feed".into())
            .spawn(move || poll_loop(&sess, &hub, &fresh, &lin, &st))?;
        Ok(Feed {
            stop,
            thread: Some(thread),
            linear,
            _subs: subs,
        })
    }

    /// Computes the linear boundary of sweeps of case `case_name` with `pk`.
    pub fn set_linear_source(&self, case_name: String, pk: LinearFn) {
        *self.linear.lock().unwrap() = Some((case_name, pk));
    }
}

impl Drop for Feed {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A run to fetch: (sweep, job, attempt, mach, q_pa, total_steps).
type Running = (String, u64, u32, f64, f64, u64);

fn poll_loop(
    session: &Session,
    hub: &Mutex<Hub>,
    fresh: &Mutex<BTreeMap<(String, u64), bool>>,
    linear: &LinearSource,
    stop: &AtomicBool,
) {
    let mut last_history = Instant::now() - HISTORY_INTERVAL;
    let mut sent: BTreeMap<(String, u64), Instant> = BTreeMap::new();
    // The step of each run when its samples were last fetched.
    let mut fetched: BTreeMap<(String, u64, u32), u64> = BTreeMap::new();
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(50));
        // Surface frames due.
        let due: Vec<(String, u64)> = {
            let mut f = fresh.lock().unwrap();
            let keys: Vec<(String, u64)> = f
                .iter()
                .filter(|(k, &is_fresh)| {
                    is_fresh && sent.get(*k).is_none_or(|t| t.elapsed() >= SURFACE_INTERVAL)
                })
                .map(|(k, _)| k.clone())
                .collect();
            for k in &keys {
                f.insert(k.clone(), false);
            }
            keys
        };
        if !due.is_empty() {
            let h = hub.lock().unwrap();
            for k in due {
                h.send_surface(&k.0, k.1);
                sent.insert(k, Instant::now());
            }
        }
        // Linear boundaries of new sweeps of the given case.
        let source = linear.lock().unwrap().clone();
        if let Some((case_name, pk)) = source {
            let todo: Vec<(String, Vec<f64>)> = {
                let h = hub.lock().unwrap();
                h.sweeps
                    .iter()
                    .filter(|(_, s)| s.linear.is_none())
                    .filter_map(|(id, s)| {
                        let st = s.status.as_ref()?;
                        (st.case_name == case_name)
                            .then(|| (id.clone(), st.machs.iter().map(|m| m.mach).collect()))
                    })
                    .collect()
            };
            for (id, machs) in todo {
                let pts = machs
                    .iter()
                    .map(|&mach| LinearPoint {
                        mach,
                        q_flutter_pa: pk(mach),
                    })
                    .collect();
                hub.lock().unwrap().set_linear(&id, pts);
            }
        }
        if last_history.elapsed() < HISTORY_INTERVAL {
            continue;
        }
        last_history = Instant::now();
        let running: Vec<Running> = {
            let h = hub.lock().unwrap();
            h.sweeps
                .iter()
                .filter_map(|(id, s)| s.view.as_ref().map(|v| (id, v)))
                .flat_map(|(id, v)| {
                    v.runs.iter().map(move |r| {
                        (
                            id.clone(),
                            r.job_id,
                            r.attempt,
                            r.mach,
                            r.q_pa,
                            r.total_steps,
                        )
                    })
                })
                .collect()
        };
        let view_step = |sweep: &str, job: u64| -> u64 {
            let h = hub.lock().unwrap();
            h.sweeps
                .get(sweep)
                .and_then(|s| s.view.as_ref())
                .and_then(|v| v.runs.iter().find(|r| r.job_id == job))
                .map_or(0, |r| r.step)
        };
        for (sweep, job, attempt, mach, q_pa, total) in running {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            let step = view_step(&sweep, job);
            let k = (sweep.clone(), job, attempt);
            if fetched.get(&k).is_some_and(|&s| s >= step) {
                continue;
            }
            match fetch_history(session, &sweep, job, HISTORY_TIMEOUT) {
                Ok(batches) => {
                    fetched.insert(k, step);
                    hub.lock()
                        .unwrap()
                        .on_history(&sweep, job, attempt, mach, q_pa, total, &batches);
                }
                // The run may have finished in between: its trace keeps what came.
                Err(e) => tracing::debug!("history of job {job} of {sweep}: {e:#}"),
            }
        }
        if fetched.len() > 4096 {
            fetched.clear();
        }
    }
}
