//! What `flutter monitor` sees: the live state of the sweeps on the bus, handed to the
//! caller ([`run_monitor`]), and its text form ([`render`], [`render_surface`]); the
//! command prints it.
//!
//! The monitor subscribes only to the coordinators' `view` keys, through a small ring
//! buffer that drops the oldest view, and the coordinator publishes views with
//! CongestionControl::Drop; so a slow or stopped monitor never slows a sweep (it never
//! matches the workers' blocking sample streams). A run's samples from step 0 are
//! fetched from the coordinator on demand with [`fetch_history`].
//!
//! It also subscribes (zenoh-ext AdvancedSubscriber, history of one frame, late
//! publishers detected) to the workers' surface-pressure frames of TSD runs, published
//! with CongestionControl::Drop on `keys::surface`: a monitor joining mid-run gets the
//! latest frame at once. The text view shows each run's latest frame; with
//! [`MonitorOptions::surface_out`] every job's frame is also drawn to
//! `<job>-surface.svg` and `<job>-surface.csv` ([`write_surface_files`]).

use anyhow::{anyhow, Context};
use flutter_proto::codec;
use flutter_proto::keys;
use flutter_proto::wire::{Message, MonitorView, SampleBatch, SurfaceFrame};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::handlers::RingChannel;
use zenoh::query::ConsolidationMode;
use zenoh::{Session, Wait};
use zenoh_ext::{AdvancedSubscriberBuilderExt, HistoryConfig};

/// What [`run_monitor`] hands over for one sweep: its latest view, how long ago it came,
/// and the latest surface frame of each of its running jobs that has one (in the order
/// of `view.runs`).
#[derive(Debug, Clone)]
pub struct SweepSeen {
    pub view: MonitorView,
    /// Since the view was received (a coordinator silent for long is likely gone).
    pub age: Duration,
    pub surfaces: Vec<SurfaceFrame>,
}

/// Options of [`run_monitor`].
#[derive(Debug, Clone)]
pub struct MonitorOptions {
    /// Only this sweep (default: every sweep seen).
    pub sweep: Option<String>,
    /// Redraw interval.
    pub refresh: Duration,
    /// Stop after this long (default: until `stop`).
    pub duration: Option<Duration>,
    /// Draw every job's latest surface frame into this directory.
    pub surface_out: Option<PathBuf>,
    /// Shortest interval between two rewrites of one job's surface files.
    pub surface_interval: Duration,
}

impl Default for MonitorOptions {
    fn default() -> Self {
        MonitorOptions {
            sweep: None,
            refresh: Duration::from_millis(500),
            duration: None,
            surface_out: None,
            surface_interval: Duration::from_millis(500),
        }
    }
}

fn short(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().take(6).map(|x| format!("{x:+.3e}")).collect();
    let more = if v.len() > 6 { ", …" } else { "" };
    format!("[{}{more}]", items.join(", "))
}

/// Renders one coordinator view as text.
pub fn render(v: &MonitorView) -> String {
    let mut s = String::new();
    let alive = v.workers.iter().filter(|w| w.alive).count();
    let _ = writeln!(
        s,
        "sweep {}: {} queued, {} running, {} finished; {} of {} workers alive",
        v.sweep,
        v.queued,
        v.runs.len(),
        v.finished_total,
        alive,
        v.workers.len()
    );
    for w in &v.workers {
        let job: Vec<String> = v
            .runs
            .iter()
            .filter(|r| r.worker == w.worker)
            .map(|r| format!("job {}", r.job_id))
            .collect();
        let _ = writeln!(
            s,
            "  worker {:<28} {:>3} slot(s) {:<5} finished {:>4}  {}",
            w.worker,
            w.slots,
            if w.alive { "up" } else { "gone" },
            w.finished,
            if job.is_empty() {
                "idle".to_string()
            } else {
                job.join(", ")
            }
        );
    }
    for r in &v.runs {
        let pct = if r.total_steps > 0 {
            100.0 * r.step as f64 / r.total_steps as f64
        } else {
            0.0
        };
        let _ = writeln!(
            s,
            "  run job {:>5} attempt {} M {:.3} Q {:>10.1} Pa on {}: step {}/{} ({pct:.0} %), {:.1} s, q = {}",
            r.job_id,
            r.attempt,
            r.mach,
            r.q_pa,
            r.worker,
            r.step,
            r.total_steps,
            r.age_s,
            short(&r.latest_q)
        );
    }
    for f in &v.finished {
        let _ = writeln!(
            s,
            "  done job {:>5} M {:.3} Q {:>10.1} Pa: {} samples, {} ({})",
            f.job_id, f.mach, f.q_pa, f.samples, f.outcome, f.worker
        );
    }
    if let Some(st) = &v.status {
        let _ = writeln!(
            s,
            "  case {}{}",
            st.case_name,
            if st.finished { " (sweep finished)" } else { "" }
        );
        for m in &st.machs {
            let pts: Vec<String> = m
                .points
                .iter()
                .map(|p| {
                    format!(
                        "Q {:.0} Pa zeta {:+.4} f {:.2} Hz",
                        p.q_pa, p.damping_ratio, p.frequency_hz
                    )
                })
                .collect();
            let _ = write!(s, "  M {:.3}: {}", m.mach, pts.join("; "));
            if let Some((a, b)) = m.bracket_pa {
                let _ = write!(s, "; bracket [{a:.0}, {b:.0}] Pa");
            }
            if let Some(q) = m.flutter_q_pa {
                let _ = write!(s, "; FLUTTER Q = {q:.1} Pa");
                if let Some(f) = m.flutter_frequency_hz {
                    let _ = write!(s, " at {f:.2} Hz");
                }
            }
            if !m.note.is_empty() {
                let _ = write!(s, " ({})", m.note);
            }
            s.push('\n');
        }
    }
    s
}

/// The text line of a run's latest surface frame.
pub fn render_surface(f: &SurfaceFrame) -> String {
    format!(
        "  surface job {:>5} attempt {}: step {} t = {:.4} s, tip deflection {:+.4} m ({} points)",
        f.job_id,
        f.attempt,
        f.step,
        f.t_s,
        f.tip_deflection_m(),
        f.points()
    )
}

/// Writes `dir/<prefix><job>-surface.svg` (the chordwise -Cp upper and dCp panels of
/// [`crate::plots::surface_frame_figure`]) and `.csv` (one row per wing point), each
/// atomically (temporary file, then rename).
pub fn write_surface_files(dir: &Path, prefix: &str, f: &SurfaceFrame) -> anyhow::Result<()> {
    let name = format!("{prefix}{}-surface", f.job_id);
    crate::output::write_file(
        dir,
        &format!("{name}.svg"),
        &crate::plots::surface_frame_figure(f),
    )?;
    crate::output::write_file(
        dir,
        &format!("{name}.csv"),
        &crate::plots::surface_frame_csv(f),
    )
}

/// The latest surface frame of one job, as the monitor holds it.
#[derive(Debug)]
struct SurfaceSlot {
    frame: Box<SurfaceFrame>,
    /// Received since the files were last written.
    fresh: bool,
    written: Option<Instant>,
}

type Surfaces = Arc<Mutex<BTreeMap<(String, u64), SurfaceSlot>>>;

/// Rewrites the files of every job with a fresh frame not written within `interval`.
fn write_fresh_surfaces(
    surfaces: &Surfaces,
    dir: &Path,
    per_sweep_dirs: bool,
    interval: Duration,
) -> anyhow::Result<()> {
    let due: Vec<Box<SurfaceFrame>> = {
        let mut m = surfaces.lock().unwrap();
        m.values_mut()
            .filter(|s| s.fresh && s.written.is_none_or(|t| t.elapsed() >= interval))
            .map(|s| {
                s.fresh = false;
                s.written = Some(Instant::now());
                s.frame.clone()
            })
            .collect()
    };
    for f in due {
        let prefix = if per_sweep_dirs {
            format!("{}/", f.sweep)
        } else {
            String::new()
        };
        write_surface_files(dir, &prefix, &f)
            .with_context(|| format!("writing the surface files of job {}", f.job_id))?;
    }
    Ok(())
}

/// Watches the sweeps on `session` until `stop` is set or `opts.duration` has passed,
/// handing what it sees to `show` whenever a new view has come, at most every
/// `opts.refresh`: per sweep, its latest view with the latest surface frames of its
/// running jobs. Returns the number of times `show` was called; an error of `show`
/// ends the watch.
pub fn run_monitor(
    session: &Session,
    opts: &MonitorOptions,
    stop: &AtomicBool,
    show: &mut dyn FnMut(&[SweepSeen]) -> anyhow::Result<()>,
) -> anyhow::Result<u64> {
    let key = match &opts.sweep {
        Some(s) => {
            keys::check_sweep_id(s)?;
            keys::view(s)
        }
        None => keys::view_all(),
    };
    let sub = session
        .declare_subscriber(key)
        .with(RingChannel::new(8))
        .wait()
        .map_err(|e| anyhow!("zenoh: {e}"))?;
    let surface_key = match &opts.sweep {
        Some(s) => keys::surface_all(s),
        None => keys::surfaces_all(),
    };
    let surfaces: Surfaces = Arc::default();
    let slots = surfaces.clone();
    let _surface_sub = subscribe_surfaces(session, surface_key, move |f| {
        let mut m = slots.lock().unwrap();
        let k = (f.sweep.clone(), f.job_id);
        // Frames of one publisher arrive in order; keep the newest step of the newest
        // attempt (history replies may follow live frames).
        let newer = m
            .get(&k)
            .is_none_or(|o| (f.attempt, f.step) > (o.frame.attempt, o.frame.step));
        if newer {
            let written = m.get(&k).and_then(|o| o.written);
            m.insert(
                k,
                SurfaceSlot {
                    frame: f,
                    fresh: true,
                    written,
                },
            );
        }
    })?;
    let start = Instant::now();
    let mut latest: BTreeMap<String, (MonitorView, Instant)> = BTreeMap::new();
    let mut last_draw = Instant::now() - opts.refresh;
    let mut frames = 0;
    let mut dirty = false;
    while !stop.load(Ordering::Relaxed) && opts.duration.is_none_or(|d| start.elapsed() < d) {
        match sub.recv_timeout(Duration::from_millis(100)) {
            Ok(Some(s)) => match codec::decode(&s.payload().to_bytes()) {
                Ok(Message::MonitorView(v)) => {
                    latest.insert(v.sweep.clone(), (v, Instant::now()));
                    dirty = true;
                }
                Ok(m) => tracing::debug!("unexpected {} on {}", m.kind_name(), s.key_expr()),
                Err(e) => tracing::warn!("undecodable view on {}: {e}", s.key_expr()),
            },
            Ok(None) => {}
            Err(e) => return Err(anyhow!("monitor subscription closed: {e}")),
        }
        if let Some(dir) = &opts.surface_out {
            write_fresh_surfaces(&surfaces, dir, opts.sweep.is_none(), opts.surface_interval)?;
        }
        if dirty && last_draw.elapsed() >= opts.refresh {
            let seen: Vec<SweepSeen> = {
                let m = surfaces.lock().unwrap();
                latest
                    .values()
                    .map(|(v, at)| SweepSeen {
                        view: v.clone(),
                        age: at.elapsed(),
                        surfaces: v
                            .runs
                            .iter()
                            .filter_map(|r| m.get(&(v.sweep.clone(), r.job_id)))
                            .map(|s| (*s.frame).clone())
                            .collect(),
                    })
                    .collect()
            };
            show(&seen)?;
            frames += 1;
            last_draw = Instant::now();
            dirty = false;
        }
    }
    Ok(frames)
}

/// Subscribes to the surface frames on `key` (one run's, one sweep's or every sweep's)
/// with zenoh-ext's history of one frame per publisher, so that a monitor joining
/// mid-run gets each run's latest frame at once (publishers that appear later are
/// received live: they declare no detection token, see the worker's
/// `declare_surface`); each decoded frame goes to `on_frame`, an undecodable one is
/// logged. The one surface subscriber of the `flutter monitor` loop and of the
/// dashboard's feed.
pub fn subscribe_surfaces(
    session: &Session,
    key: String,
    on_frame: impl Fn(Box<SurfaceFrame>) + Send + Sync + 'static,
) -> anyhow::Result<zenoh_ext::AdvancedSubscriber<()>> {
    session
        .declare_subscriber(key)
        .history(HistoryConfig::default().max_samples(1))
        .callback(
            move |s| match codec::decode_surface_frame(&s.payload().to_bytes()) {
                Ok(f) => on_frame(f),
                Err(e) => tracing::warn!("undecodable surface frame on {}: {e}", s.key_expr()),
            },
        )
        .wait()
        .map_err(|e| anyhow!("zenoh: {e}"))
}

/// Fetches every sample of a running job so far, from step 0, from its coordinator.
/// The batches come back sorted by sequence number.
pub fn fetch_history(
    session: &Session,
    sweep: &str,
    job: u64,
    timeout: Duration,
) -> anyhow::Result<Vec<SampleBatch>> {
    keys::check_sweep_id(sweep)?;
    let replies = session
        .get(keys::history(sweep, job))
        .consolidation(ConsolidationMode::None)
        .timeout(timeout)
        .wait()
        .map_err(|e| anyhow!("zenoh: {e}"))?;
    let mut out = Vec::new();
    while let Ok(r) = replies.recv() {
        match r.result() {
            Ok(s) => out.push(codec::decode_sample_batch(&s.payload().to_bytes())?),
            Err(e) => match codec::decode(&e.payload().to_bytes()) {
                Ok(Message::Error(w)) => return Err(anyhow!("{:?}: {}", w.code, w.message)),
                _ => return Err(anyhow!("history of job {job}: error reply")),
            },
        }
    }
    out.sort_by_key(|b| b.seq);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plots::SurfaceGrid;

    /// A frame of `ny` rows of `nx` points on a 2 m chord, 6 m semispan wing with a
    /// made-up pressure field: Cp_upper = -(1 - xi) (1 + y), Cp_lower = (1 - xi) / 2.
    fn frame(nx: usize, ny: usize, step: u64) -> SurfaceFrame {
        let mut f = SurfaceFrame {
            sweep: "s-1".into(),
            job_id: 12,
            attempt: 1,
            mach: 0.8,
            q_pa: 9000.0,
            step,
            t_s: step as f64 * 1e-3,
            q: vec![0.02, 0.0],
            chordwise: nx as u32,
            ..SurfaceFrame::default()
        };
        for j in 0..ny {
            let y = 6.0 * (j as f32 + 0.5) / ny as f32;
            for i in 0..nx {
                let xi = (i as f32 + 0.5) / nx as f32;
                let (cu, cl) = (-(1.0 - xi) * (1.0 + y), 0.5 * (1.0 - xi));
                f.x_m.push(2.0 * xi);
                f.y_m.push(y);
                f.chord_fraction.push(xi);
                f.cp_upper.push(cu);
                f.cp_lower.push(cl);
                f.dcp.push(cl - cu);
                f.deflection_m.push(0.001 * y);
            }
        }
        f.validate().unwrap();
        f
    }

    #[test]
    fn surface_files_hold_the_frame() {
        let dir = std::env::temp_dir().join(format!("flutter-surface-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let f = frame(10, 8, 40);
        write_surface_files(&dir, "", &f).unwrap();
        // The CSV gives every point back exactly (f32 printed shortest round trip).
        let csv = std::fs::read_to_string(dir.join("12-surface.csv")).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next(),
            Some("step,t_s,x_m,y_m,chord_fraction,cp_upper,cp_lower,dcp,deflection_m")
        );
        let rows: Vec<Vec<f32>> = lines
            .map(|l| l.split(',').skip(2).map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 80);
        for (p, r) in rows.iter().enumerate() {
            let want = [
                f.x_m[p],
                f.y_m[p],
                f.chord_fraction[p],
                f.cp_upper[p],
                f.cp_lower[p],
                f.dcp[p],
                f.deflection_m[p],
            ];
            assert_eq!(r[..], want[..], "point {p}");
        }
        // The SVG: one -Cp upper and one dCp panel at each of the four stations,
        // titled with Mach, Q, step, time and the tip deflection (mean of the last
        // row: 0.001 x 5.625 m).
        let svg = std::fs::read_to_string(dir.join("12-surface.svg")).unwrap();
        assert!(
            svg.starts_with("<?xml") && svg.contains("<svg") && svg.trim_end().ends_with("</svg>")
        );
        assert_eq!(svg.matches("upper-surface -Cp, y = ").count(), 4, "{svg}");
        assert_eq!(svg.matches("ΔCp, y = ").count(), 4);
        // Rows 0, 3, 5 and 7 of 8 (the seed's 10, 40, 70 and 95 % of the rows).
        for j in [0, 3, 5, 7] {
            let row_y = format!("{:.2}", f.y_m[10 * j] as f64);
            assert!(svg.contains(&format!("ΔCp, y = {row_y} m")), "{row_y}");
        }
        assert!(svg.contains("Mach 0.8 Q 9.00 kPa, step 40 t = 0.0400 s"));
        assert!(svg.contains("tip deflection +0.0056 m"), "{svg}");
        // What the panels draw: (xi, -Cp upper) along the row.
        let g = SurfaceGrid::from_frame(&f);
        assert_eq!((g.chordwise, g.rows()), (10, 8));
        assert_eq!(
            g.stations(&crate::plots::SURFACE_STATIONS),
            vec![0, 3, 5, 7]
        );
        let cpu: Vec<f64> = f.cp_upper.iter().map(|&x| x as f64).collect();
        let line = g.chordwise_line(3, &cpu, -1.0);
        assert_eq!(line.len(), 10);
        for (i, (x, v)) in line.iter().enumerate() {
            assert_eq!(*x, f.chord_fraction[30 + i] as f64);
            assert_eq!(*v, -(f.cp_upper[30 + i] as f64));
        }
        // No temporary file is left behind.
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn surface_files_are_rewritten_at_most_once_per_interval() {
        let dir = std::env::temp_dir().join(format!("flutter-surface-r-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let surfaces: Surfaces = Arc::default();
        let put = |step: u64| {
            let mut m = surfaces.lock().unwrap();
            let written = m.get(&("s-1".to_string(), 12)).and_then(|s| s.written);
            m.insert(
                ("s-1".into(), 12),
                SurfaceSlot {
                    frame: Box::new(frame(4, 4, step)),
                    fresh: true,
                    written,
                },
            );
        };
        let step_in_file = || {
            let csv = std::fs::read_to_string(dir.join("s-1/12-surface.csv")).unwrap();
            csv.lines()
                .nth(1)
                .unwrap()
                .split(',')
                .next()
                .unwrap()
                .to_string()
        };
        let interval = Duration::from_millis(300);
        put(20);
        write_fresh_surfaces(&surfaces, &dir, true, interval).unwrap();
        assert_eq!(step_in_file(), "20");
        // A newer frame within the interval waits...
        put(40);
        write_fresh_surfaces(&surfaces, &dir, true, interval).unwrap();
        assert_eq!(step_in_file(), "20");
        // ...and is written once the interval has passed.
        std::thread::sleep(interval);
        write_fresh_surfaces(&surfaces, &dir, true, interval).unwrap();
        assert_eq!(step_in_file(), "40");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
