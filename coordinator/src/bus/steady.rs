//! The coordinator's store of steady (static rigid) flowfields, one per (case hash,
//! Mach number bits): computed once per sweep by one worker, served to every other,
//! and persisted in the sweep directory so that a resumed sweep reuses it.
//!
//! A key is `Ready(flow)` or `Leased { worker, since }`. A request gets the flow
//! (`Ready`), the lease (`Compute`: nobody holds it, the lease expired, or the asker
//! already holds it) or `Wait` (someone else holds a live lease). A lease goes when
//! its worker's liveliness token goes ([`SteadyStore::worker_gone`]) or after the lease
//! timeout. An upload is idempotent: the first valid one is stored, later ones are
//! acknowledged as duplicates, an invalid one is refused with its reason (and frees
//! the lease).
//!
//! Files: `<dir>/<case hash, 16 hex digits>-M<mach>.bin`, each one codec frame of a
//! [`SteadyUpload`] (CRC-32 checked), written atomically (temporary file, fsync,
//! rename). A file that does not decode or validate is ignored with a warning (the
//! flow is then computed again); nothing here is fatal.

use flutter_proto::codec;
use flutter_proto::limits;
use flutter_proto::wire::{Message, SteadyFlowData, SteadyReply, SteadyUpload, SteadyVerdict};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Counters of the store, for the log and the tests.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SteadyStats {
    /// Requests answered with a ready flow.
    pub served: u64,
    /// Leases handed out (computations asked of a worker; a holder asking again is not
    /// counted twice).
    pub leased: u64,
    /// Requests answered with `Wait`.
    pub waits: u64,
    /// Leases taken from another worker after the lease timeout.
    pub expired: u64,
    /// Leases released because their worker went away.
    pub released: u64,
    /// Uploads stored.
    pub stored: u64,
    /// Uploads of a key already stored.
    pub duplicates: u64,
    /// Uploads or files refused as invalid.
    pub refused: u64,
    /// Flows read back from the sweep directory.
    pub loaded: u64,
}

impl std::fmt::Display for SteadyStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "steady flows: {} computed by workers, {} loaded from disk, {} served, \
             {} duplicate uploads, {} refused, {} leases expired, {} released",
            self.stored,
            self.loaded,
            self.served,
            self.duplicates,
            self.refused,
            self.expired,
            self.released
        )
    }
}

/// Checks a flow (grid fingerprint, state restore) before it is stored or served.
pub type Validate = Box<dyn Fn(&SteadyFlowData) -> Result<(), String> + Send>;

enum Slot {
    Ready(Box<SteadyFlowData>),
    Leased { worker: String, since: Instant },
}

/// See the module documentation.
pub struct SteadyStore {
    case_hash: u64,
    dir: Option<PathBuf>,
    lease_timeout: Duration,
    retry: Duration,
    validate: Validate,
    slots: HashMap<(u64, u64), Slot>,
    /// Counters so far.
    pub stats: SteadyStats,
}

impl std::fmt::Debug for SteadyStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SteadyStore")
            .field("case_hash", &self.case_hash)
            .field("dir", &self.dir)
            .field("keys", &self.slots.len())
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// The file name of the flow of case `case_hash` at `mach`.
pub fn file_name(case_hash: u64, mach: f64) -> String {
    format!("{case_hash:016x}-M{mach}.bin")
}

impl SteadyStore {
    /// A store for the case with content hash `case_hash`, persisting in `dir` (if
    /// any) and loading the valid flows of this case already there.
    pub fn open(
        case_hash: u64,
        dir: Option<PathBuf>,
        lease_timeout: Duration,
        retry: Duration,
        validate: Validate,
    ) -> SteadyStore {
        let mut s = SteadyStore {
            case_hash,
            dir,
            lease_timeout,
            retry: retry.clamp(
                Duration::from_millis(1),
                Duration::from_millis(limits::MAX_STEADY_RETRY_MS as u64),
            ),
            validate,
            slots: HashMap::new(),
            stats: SteadyStats::default(),
        };
        s.load();
        s
    }

    fn load(&mut self) {
        let Some(dir) = self.dir.clone() else { return };
        let entries = match std::fs::read_dir(&dir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return,
            Err(e) => {
                tracing::warn!("cannot list steady flows in {}: {e}", dir.display());
                return;
            }
        };
        let prefix = format!("{:016x}-M", self.case_hash);
        for e in entries.flatten() {
            let path = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if !(name.starts_with(&prefix) && name.ends_with(".bin")) {
                continue; // another case's flow, or a temporary file
            }
            match self.read_file(&path, &name) {
                Ok(flow) => {
                    tracing::info!(
                        "steady flow of M {} loaded from {}",
                        flow.mach,
                        path.display()
                    );
                    self.stats.loaded += 1;
                    self.slots.insert(
                        (flow.case_hash, flow.mach.to_bits()),
                        Slot::Ready(Box::new(flow)),
                    );
                }
                Err(why) => {
                    self.stats.refused += 1;
                    tracing::warn!(
                        "ignoring steady flow file {}: {why}; it will be computed again",
                        path.display()
                    );
                }
            }
        }
    }

    fn read_file(&self, path: &Path, name: &str) -> Result<SteadyFlowData, String> {
        let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
        let up = codec::decode_steady_upload(&bytes).map_err(|e| e.to_string())?;
        let flow = up.flow;
        if flow.case_hash != self.case_hash || file_name(flow.case_hash, flow.mach) != name {
            return Err(format!(
                "it holds case {:016x} at M {}, not what its name says",
                flow.case_hash, flow.mach
            ));
        }
        (self.validate)(&flow)?;
        Ok(flow)
    }

    fn persist(&self, up: &SteadyUpload) {
        let Some(dir) = &self.dir else { return };
        let write = || -> std::io::Result<PathBuf> {
            std::fs::create_dir_all(dir)?;
            let bytes = codec::encode(&Message::SteadyUpload(Box::new(up.clone())))
                .map_err(std::io::Error::other)?;
            let path = dir.join(file_name(up.flow.case_hash, up.flow.mach));
            crate::atomic::write_atomic(&path, &bytes)?;
            Ok(path)
        };
        match write() {
            Ok(p) => tracing::info!("steady flow of M {} saved to {}", up.flow.mach, p.display()),
            Err(e) => tracing::warn!(
                "cannot save the steady flow of M {} in {}: {e} (a resumed sweep will compute it again)",
                up.flow.mach,
                dir.display()
            ),
        }
    }

    /// Answers `worker`'s request for the flow of (`case_hash`, `mach`) at `now`.
    /// Err: the store does not serve that case.
    pub fn request(
        &mut self,
        worker: &str,
        case_hash: u64,
        mach: f64,
        now: Instant,
    ) -> Result<SteadyReply, String> {
        if case_hash != self.case_hash {
            return Err(format!(
                "steady_request.case_hash = {case_hash:016x}: this sweep's case is {:016x}",
                self.case_hash
            ));
        }
        let key = (case_hash, mach.to_bits());
        let lease = |s: &mut SteadyStats| {
            s.leased += 1;
            Slot::Leased {
                worker: worker.to_string(),
                since: now,
            }
        };
        match self.slots.get(&key) {
            Some(Slot::Ready(f)) => {
                self.stats.served += 1;
                Ok(SteadyReply::Ready(f.clone()))
            }
            Some(Slot::Leased { worker: w, .. }) if w == worker => {
                // The holder asks again (a sibling slot, or a retry): it keeps its lease,
                // which is not a new computation.
                Ok(SteadyReply::Compute)
            }
            Some(Slot::Leased { worker: w, since }) => {
                if now.saturating_duration_since(*since) < self.lease_timeout {
                    self.stats.waits += 1;
                    return Ok(SteadyReply::Wait {
                        retry_ms: self.retry.as_millis() as u32,
                    });
                }
                tracing::warn!(
                    "steady flow of M {mach}: the lease of {w} expired; leasing it to {worker}"
                );
                self.stats.expired += 1;
                let s = lease(&mut self.stats);
                self.slots.insert(key, s);
                Ok(SteadyReply::Compute)
            }
            _ => {
                tracing::info!("steady flow of M {mach}: leased to {worker}");
                let s = lease(&mut self.stats);
                self.slots.insert(key, s);
                Ok(SteadyReply::Compute)
            }
        }
    }

    /// Takes an upload: stores (and persists) the first valid flow of a key.
    pub fn upload(&mut self, up: &SteadyUpload) -> SteadyVerdict {
        let f = &up.flow;
        let key = (f.case_hash, f.mach.to_bits());
        if f.case_hash != self.case_hash {
            self.stats.refused += 1;
            return SteadyVerdict::Refused {
                reason: format!(
                    "steady_upload.flow.case_hash = {:016x}: this sweep's case is {:016x}",
                    f.case_hash, self.case_hash
                ),
            };
        }
        if let Some(Slot::Ready(_)) = self.slots.get(&key) {
            self.stats.duplicates += 1;
            return SteadyVerdict::Duplicate;
        }
        if let Err(reason) = (self.validate)(f) {
            self.stats.refused += 1;
            tracing::warn!(
                "refusing the steady flow of M {} from {}: {reason}",
                f.mach,
                up.worker
            );
            // Free the lease of the worker that sent it, so that the next asker computes.
            if matches!(self.slots.get(&key), Some(Slot::Leased { worker, .. }) if *worker == up.worker)
            {
                self.slots.remove(&key);
            }
            return SteadyVerdict::Refused { reason };
        }
        self.persist(up);
        self.stats.stored += 1;
        tracing::info!(
            "steady flow of M {} stored ({} bytes, {} steps, from {})",
            f.mach,
            f.state.len(),
            f.steps,
            up.worker
        );
        self.slots.insert(key, Slot::Ready(Box::new(f.clone())));
        SteadyVerdict::Stored
    }

    /// Releases the leases held by `worker` (its liveliness token went away).
    pub fn worker_gone(&mut self, worker: &str) {
        let before = self.slots.len();
        self.slots
            .retain(|_, s| !matches!(s, Slot::Leased { worker: w, .. } if w == worker));
        let n = (before - self.slots.len()) as u64;
        if n > 0 {
            tracing::warn!("{n} steady-flow lease(s) of {worker} released: it is gone");
        }
        self.stats.released += n;
    }

    /// Releases `worker`'s lease of (`case_hash`, `mach`), if it holds it: its run at
    /// that Mach number has ended, so it is not computing the flow any more (its
    /// steady solve failed, or its upload was lost); the next asker computes it.
    pub fn release(&mut self, worker: &str, case_hash: u64, mach: f64) {
        let key = (case_hash, mach.to_bits());
        if matches!(self.slots.get(&key), Some(Slot::Leased { worker: w, .. }) if w == worker) {
            self.slots.remove(&key);
            self.stats.released += 1;
            tracing::warn!("steady flow of M {mach}: the lease of {worker} ended with its run");
        }
    }

    /// Whether the flow of (`case_hash`, `mach`) is ready.
    pub fn is_ready(&self, case_hash: u64, mach: f64) -> bool {
        matches!(
            self.slots.get(&(case_hash, mach.to_bits())),
            Some(Slot::Ready(_))
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CASE: u64 = 0xabc;

    fn flow(mach: f64, byte: u8) -> SteadyFlowData {
        SteadyFlowData {
            case_hash: CASE,
            mach,
            grid_fingerprint: 42,
            state: vec![byte; 32],
            residuals: vec![1.0, 0.01],
            converged: true,
            steps: 2,
        }
    }

    fn up(worker: &str, f: SteadyFlowData) -> SteadyUpload {
        SteadyUpload {
            worker: worker.into(),
            job_id: 1,
            attempt: 1,
            flow: f,
        }
    }

    /// Accepts flows of grid fingerprint 42 only (stands in for the engine's check).
    fn store(dir: Option<PathBuf>) -> SteadyStore {
        SteadyStore::open(
            CASE,
            dir,
            Duration::from_secs(10),
            Duration::from_millis(300),
            Box::new(|f: &SteadyFlowData| {
                if f.grid_fingerprint == 42 {
                    Ok(())
                } else {
                    Err(format!(
                        "steady.grid_fingerprint = {}: another mesh",
                        f.grid_fingerprint
                    ))
                }
            }),
        )
    }

    /// First asker computes, the second waits (with the stated delay), the holder
    /// asking again keeps its lease; after the upload both get the flow; a second
    /// upload is a duplicate and does not replace the first.
    #[test]
    fn lease_then_ready_and_duplicates_are_acked() {
        let mut s = store(None);
        let t = Instant::now();
        assert_eq!(s.request("a", CASE, 0.8, t), Ok(SteadyReply::Compute));
        assert_eq!(
            s.request("b", CASE, 0.8, t),
            Ok(SteadyReply::Wait { retry_ms: 300 })
        );
        assert_eq!(s.request("a", CASE, 0.8, t), Ok(SteadyReply::Compute));
        // Another Mach number is another key.
        assert_eq!(s.request("b", CASE, 0.9, t), Ok(SteadyReply::Compute));
        assert_eq!(s.upload(&up("a", flow(0.8, 1))), SteadyVerdict::Stored);
        assert_eq!(s.upload(&up("b", flow(0.8, 2))), SteadyVerdict::Duplicate);
        for w in ["a", "b", "c"] {
            assert_eq!(
                s.request(w, CASE, 0.8, t),
                Ok(SteadyReply::Ready(Box::new(flow(0.8, 1))))
            );
        }
        assert!(s.request("a", CASE + 1, 0.8, t).is_err());
        assert_eq!(
            s.stats,
            SteadyStats {
                served: 3,
                leased: 2,
                waits: 1,
                stored: 1,
                duplicates: 1,
                ..SteadyStats::default()
            }
        );
    }

    /// A lease older than the timeout passes to the next asker; a lease of a worker
    /// that went away is released at once.
    #[test]
    fn leases_expire_and_go_with_their_worker() {
        let mut s = store(None);
        let t = Instant::now();
        assert_eq!(s.request("a", CASE, 0.8, t), Ok(SteadyReply::Compute));
        let t9 = t + Duration::from_secs(9);
        assert!(matches!(
            s.request("b", CASE, 0.8, t9),
            Ok(SteadyReply::Wait { .. })
        ));
        let t11 = t + Duration::from_secs(11);
        assert_eq!(s.request("b", CASE, 0.8, t11), Ok(SteadyReply::Compute));
        assert!(matches!(
            s.request("a", CASE, 0.8, t11),
            Ok(SteadyReply::Wait { .. })
        ));
        assert_eq!(s.stats.expired, 1);
        s.worker_gone("b");
        assert_eq!(s.stats.released, 1);
        assert_eq!(s.request("c", CASE, 0.8, t11), Ok(SteadyReply::Compute));
        // The late upload of the expired holder is still the first valid one: stored.
        assert_eq!(s.upload(&up("a", flow(0.8, 5))), SteadyVerdict::Stored);
        assert!(s.is_ready(CASE, 0.8));
        s.worker_gone("c"); // holds nothing any more
        assert_eq!(s.stats.released, 1);
        // A lease whose holder's run ended without an upload is released; releasing
        // a ready key or another worker's lease changes nothing.
        assert_eq!(s.request("d", CASE, 0.9, t11), Ok(SteadyReply::Compute));
        s.release("e", CASE, 0.9);
        s.release("d", CASE, 0.8);
        assert_eq!(s.stats.released, 1);
        s.release("d", CASE, 0.9);
        assert_eq!(s.stats.released, 2);
        assert_eq!(s.request("e", CASE, 0.9, t11), Ok(SteadyReply::Compute));
        assert!(s.is_ready(CASE, 0.8));
    }

    /// An invalid upload (another mesh, another case) is refused with the field named
    /// and frees its sender's lease; nothing is stored.
    #[test]
    fn invalid_uploads_are_refused_and_free_the_lease() {
        let mut s = store(None);
        let t = Instant::now();
        assert_eq!(s.request("a", CASE, 0.8, t), Ok(SteadyReply::Compute));
        let mut f = flow(0.8, 1);
        f.grid_fingerprint = 7;
        match s.upload(&up("a", f)) {
            SteadyVerdict::Refused { reason } => {
                assert!(reason.contains("grid_fingerprint"), "{reason}")
            }
            v => panic!("{v:?}"),
        }
        let mut g = flow(0.8, 1);
        g.case_hash = 1;
        assert!(
            matches!(s.upload(&up("a", g)), SteadyVerdict::Refused { reason } if reason.contains("case_hash"))
        );
        assert!(!s.is_ready(CASE, 0.8));
        assert_eq!(s.request("b", CASE, 0.8, t), Ok(SteadyReply::Compute));
        assert_eq!(s.stats.refused, 2);
    }

    /// Stored flows come back from the directory on reopening (no lease needed, the
    /// bytes equal); a corrupt file, a file of another case and a file whose content
    /// does not match its name are ignored, never fatal.
    #[test]
    fn flows_persist_and_corrupt_files_are_ignored() {
        let dir = std::env::temp_dir().join(format!("flutter-steady-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut s = store(Some(dir.clone()));
        assert_eq!(s.stats.loaded, 0);
        s.request("a", CASE, 0.8, Instant::now()).unwrap();
        assert_eq!(s.upload(&up("a", flow(0.8, 3))), SteadyVerdict::Stored);
        assert_eq!(s.upload(&up("a", flow(0.9, 4))), SteadyVerdict::Stored);
        // Corrupt the 0.9 file (one byte of its body).
        let p9 = dir.join(file_name(CASE, 0.9));
        let mut b = std::fs::read(&p9).unwrap();
        let n = b.len();
        b[n - 5] ^= 0x10;
        std::fs::write(&p9, b).unwrap();
        // A file of another case, and a file of 0.8 named as 0.7.
        std::fs::write(dir.join(file_name(CASE + 1, 0.8)), b"junk").unwrap();
        std::fs::copy(
            dir.join(file_name(CASE, 0.8)),
            dir.join(file_name(CASE, 0.7)),
        )
        .unwrap();
        let mut r = store(Some(dir.clone()));
        assert_eq!(r.stats.loaded, 1);
        assert_eq!(r.stats.refused, 2, "the corrupt and the misnamed file");
        let t = Instant::now();
        assert_eq!(
            r.request("z", CASE, 0.8, t),
            Ok(SteadyReply::Ready(Box::new(flow(0.8, 3))))
        );
        assert_eq!(r.request("z", CASE, 0.9, t), Ok(SteadyReply::Compute));
        assert_eq!(r.stats.leased, 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
