//! The publishers of one compute slot: its sample stream and its surface publisher,
//! per sweep, declared at the slot's first run of that sweep and kept for the next
//! runs. A run then costs the bus no declaration: before, each run declared and
//! undeclared its own stream publisher and surface `AdvancedPublisher` (with its
//! cache queryable and liveliness token), and routing those declarations cost the
//! coordinator more than routing the run's samples (bench/coordinator.md). Which run a
//! message is of, its sealed body says (job and attempt), not the key.

use super::*;

/// A slot's publishers on one sweep.
pub(super) struct SweepPublishers {
    /// `keys::run_stream`: progress and sample batches (Block, reliable).
    pub(super) stream: zenoh::pubsub::Publisher<'static>,
    /// `keys::surface`: surface frames of TSD runs for monitors; declared at the
    /// slot's first run that publishes frames (none if that failed: tried again at the
    /// next such run).
    pub(super) surface: Option<AdvancedPublisher<'static>>,
}

/// The publishers of one compute slot, by sweep (a worker serves every live sweep).
pub(super) struct SlotPublishers {
    slot: usize,
    by_sweep: HashMap<String, SweepPublishers>,
}

impl SlotPublishers {
    pub(super) fn new(slot: usize) -> SlotPublishers {
        SlotPublishers {
            slot,
            by_sweep: HashMap::new(),
        }
    }

    /// Drops (undeclares) the publishers of sweeps whose coordinator is gone. Call it
    /// without holding the state's lock (an undeclaration waits on Zenoh).
    pub(super) fn retain_live(&mut self, live: &BTreeSet<String>) {
        self.by_sweep.retain(|sweep, _| live.contains(sweep));
    }

    /// The publishers of `job`'s sweep on this slot, declared if this is the slot's
    /// first run of the sweep (the surface publisher if the job publishes surface
    /// frames and it is not declared yet). An error says why the stream publisher
    /// could not be declared.
    pub(super) fn for_job(&mut self, sh: &Shared, job: &Job) -> Result<&SweepPublishers, String> {
        use std::collections::hash_map::Entry;
        let pubs = match self.by_sweep.entry(job.sweep.clone()) {
            Entry::Occupied(e) => e.into_mut(),
            Entry::Vacant(e) => {
                let stream = sh
                    .session
                    .declare_publisher(keys::run_stream(&job.sweep, &sh.id, self.slot))
                    .congestion_control(CongestionControl::Block)
                    .priority(Priority::Data)
                    .wait()
                    .map_err(|e| format!("cannot declare the stream publisher: {e}"))?;
                e.insert(SweepPublishers {
                    stream,
                    surface: None,
                })
            }
        };
        if pubs.surface.is_none() && publishes_surface(sh, job) {
            pubs.surface = declare_surface(sh, job, self.slot);
        }
        Ok(pubs)
    }
}

/// Whether `job` publishes surface frames (a TSD run, with `surface_every` > 0).
pub(super) fn publishes_surface(sh: &Shared, job: &Job) -> bool {
    job.spec.aero == AeroModel::Tsd && sh.opts.surface_every > 0
}

/// Declares the surface publisher of `slot` on `job`'s sweep (`None`, logged, if the
/// declaration fails: the run goes on without frames).
fn declare_surface(sh: &Shared, job: &Job, slot: usize) -> Option<AdvancedPublisher<'static>> {
    let replies = RepliesConfig::default()
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::DataLow);
    let declared = sh
        .session
        .declare_publisher(keys::surface(&job.sweep, &sh.id, slot))
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::DataLow)
        // Sequence numbers (not timestamps, which would need the session's
        // timestamping on); a monitor that misses frames just draws the next.
        .sample_miss_detection(MissDetectionConfig::default())
        // The last frame cached: a monitor subscribing mid-run gets it at once (its
        // history query). No publisher detection: its liveliness token, one a slot and
        // sweep, is propagated to every client (O(workers) each: bench/coordinator.md),
        // and a monitor that subscribed before the publisher appeared receives its
        // frames live anyway.
        .cache(
            CacheConfig::default()
                .max_samples(1)
                .replies_config(replies),
        )
        .wait();
    match declared {
        Ok(p) => Some(p),
        Err(e) => {
            tracing::warn!(
                "job {}: no surface frames (cannot declare the publisher: {e})",
                job.job_id
            );
            None
        }
    }
}
