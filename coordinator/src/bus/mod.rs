//! Runs over Zenoh: the coordinator side of the work queue.
//!
//! [`ZenohExecutor`] implements [`Executor`]. It owns the queue and leases each job to
//! one worker at a time:
//!
//! * claims are long-polled queries on `keys::claim`: a claim is held until a job is
//!   queued or until just before the worker's own timeout, then answered;
//! * only a worker whose liveliness token is present gets a job (a claim naming a
//!   worker without one is held until the token comes or the claim's wait ends);
//! * a lease is (job, attempt, worker, secret); the secret travels only in the claim
//!   reply, and every message of the lease (samples, progress, result, steady
//!   requests and uploads, and the coordinator's cancel) is sealed with it
//!   (`codec::encode_sealed`). A message whose seal does not verify is dropped and
//!   counted ([`ZenohExecutor::refused`]) and changes nothing: a session that did not
//!   get the claim reply cannot feed, finish, fail, keep alive or cancel a run;
//! * samples arrive on `keys::run_stream(job, attempt)` with sequence numbers and are
//!   reassembled in order, duplicates and stale attempts dropped;
//! * a lease is revoked and the job re-queued (next attempt) when the worker's
//!   liveliness token goes away, no sealed message arrives for `stall_timeout`, or
//!   the worker reports the run lost to the infrastructure (`Ending::Lost`). Such
//!   losses are retried with exponential backoff ([`BusOptions::retry_backoff`]) and
//!   never end a run: only a failure of the run itself (divergence, a refused case)
//!   comes back as a finished run;
//! * final results are queries on `keys::done`, acknowledged idempotently;
//! * steady TSD flows are served, leased for computation and stored (and persisted
//!   in [`BusOptions::steady_dir`]) by [`steady::SteadyStore`] on `keys::steady` and
//!   `keys::steady_upload`, so each is computed once per sweep;
//! * the coordinator's own token `keys::coord_token` tells workers it is alive;
//! * a [`MonitorView`] is published a few times a second (CongestionControl::Drop) and
//!   each active run's samples so far are served on `keys::history`.
//!
//! All state lives in one core thread fed by a channel; Zenoh callbacks only decode
//! and forward.

pub mod monitor;
pub mod steady;
#[cfg(test)]
mod tests;

use crate::exec::{Executor, JobTicket, RunOutcome, RunRecord};
use anyhow::{anyhow, Context};
use flutter_proto::codec::{self, case_hash};
use flutter_proto::complaints::Complaints;
use flutter_proto::keys;
use flutter_proto::wire::{
    CaseData, Claim, ClaimReply, CoordinatorInfo, ErrorCode, FinishedView, Job, LeaseSecret,
    Message, MonitorView, ResultAck, RunResult, RunView, SampleBatch, SteadyAck, SteadyRequest,
    SteadyUpload, SweepStatus, Unrecorded, Verdict, WireError, WorkerView,
};
use flutter_proto::{AeroModel, Case};
use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use steady::{SteadyStats, SteadyStore};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::query::Query;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// Tunables of the coordinator side.
#[derive(Debug, Clone)]
pub struct BusOptions {
    /// Sweep id (a key chunk, not "coord" or "workers").
    pub sweep: String,
    /// Delay before the second retry of a job lost to the infrastructure (the first
    /// retry is immediate); it doubles with every further loss.
    pub retry_backoff: Duration,
    /// The longest delay between retries.
    pub retry_backoff_max: Duration,
    /// A lease with no message for this long is revoked.
    pub stall_timeout: Duration,
    /// A claim is answered this long before the worker's stated wait runs out.
    pub claim_margin: Duration,
    /// A result whose batches are still missing after this long revokes the lease.
    pub incomplete_grace: Duration,
    /// Interval of the monitor view.
    pub view_interval: Duration,
    /// Finished runs listed in the view.
    pub finished_in_view: usize,
    /// Fixed parallelism; `None` = the slots of the live workers.
    pub parallelism: Option<usize>,
    /// Directory of the persisted steady flows (the sweep's `steady/`); `None`: kept
    /// in memory only.
    pub steady_dir: Option<std::path::PathBuf>,
    /// A steady-flow lease older than this passes to the next worker that asks.
    pub steady_lease_timeout: Duration,
    /// The delay a waiting worker is told to leave between its steady requests.
    pub steady_retry: Duration,
    /// The host name this coordinator announces on `keys::coordinator` (the binary
    /// gives the machine's; default "unknown").
    pub host: String,
}

impl BusOptions {
    pub fn new(sweep: impl Into<String>) -> BusOptions {
        BusOptions {
            sweep: sweep.into(),
            retry_backoff: Duration::from_secs(1),
            retry_backoff_max: Duration::from_secs(30),
            stall_timeout: Duration::from_secs(120),
            claim_margin: Duration::from_millis(300),
            incomplete_grace: Duration::from_secs(5),
            view_interval: Duration::from_millis(250),
            finished_in_view: 20,
            parallelism: None,
            steady_dir: None,
            steady_lease_timeout: Duration::from_secs(600),
            steady_retry: Duration::from_millis(500),
            host: "unknown".into(),
        }
    }
}

enum Event {
    Submit(JobTicket),
    Claim(Query, Claim),
    /// Job, attempt, the message and its frame (to check the seal).
    Stream(u64, u32, Message, Vec<u8>),
    Result(Query, RunResult, Vec<u8>),
    History(Query, u64),
    Worker(String, bool),
    Slots(String, u32),
    Status(SweepStatus),
    SteadyRequest(Query, SteadyRequest, Vec<u8>),
    SteadyUpload(Query, Box<SteadyUpload>, Vec<u8>),
    Shutdown,
}

struct Lease {
    attempt: u32,
    worker: String,
    /// Seals every message of this lease.
    secret: LeaseSecret,
    since: Instant,
    last_heard: Instant,
    next_seq: u32,
    pending: BTreeMap<u32, SampleBatch>,
    record: RunRecord,
    step: u64,
    total_steps: u64,
    latest_q: Vec<f64>,
    /// First time a result arrived whose batches were not all in.
    incomplete_since: Option<Instant>,
}

enum JobState {
    Queued,
    /// Lost to the infrastructure; back in the queue at `at`.
    Backoff {
        at: Instant,
    },
    Leased(Box<Lease>),
    Done {
        attempt: u32,
        secret: LeaseSecret,
    },
}

struct JobEntry {
    ticket: JobTicket,
    /// Last attempt number handed out.
    attempt: u32,
    /// Attempts lost to the infrastructure (worker gone, stalled, samples lost).
    lost: u32,
    last_loss: String,
    state: JobState,
}

struct HeldClaim {
    query: Query,
    claim: Claim,
    reply_by: Instant,
}

#[derive(Default)]
struct WorkerInfo {
    alive: bool,
    slots: u32,
    finished: u64,
}

struct Core {
    opts: BusOptions,
    session: Session,
    case_hash: u64,
    rx: Receiver<Event>,
    tx: Sender<Event>,
    done_tx: Sender<RunRecord>,
    parallelism: Arc<AtomicUsize>,
    live_workers: Arc<AtomicUsize>,
    jobs: HashMap<u64, JobEntry>,
    queue: VecDeque<u64>,
    claims: VecDeque<HeldClaim>,
    workers: BTreeMap<String, WorkerInfo>,
    finished: VecDeque<FinishedView>,
    finished_total: u64,
    status: Option<SweepStatus>,
    view_pub: zenoh::pubsub::Publisher<'static>,
    status_pub: zenoh::pubsub::Publisher<'static>,
    cancel_pub: zenoh::pubsub::Publisher<'static>,
    last_view: Instant,
    steady: SteadyStore,
    steady_stats: Arc<Mutex<SteadyStats>>,
    /// Refused messages (undecodable, badly sealed, of no lease), rate-limited.
    complaints: Arc<Complaints>,
}

/// Which queued job to lease next: the first whose run will not wait for a steady flow
/// another worker is computing. `queued` holds, per queue position, the Mach number
/// bits of a TSD job (None: a job without a steady flow); `preparing` the Mach number
/// bits whose flow another worker computes (or soon will). Two workers starting
/// together thus compute two flows instead of one waiting for the other's. If every
/// queued job would wait, the first (its worker then waits as before); None if the
/// queue is empty. Results do not depend on the order jobs are leased in (the searches
/// are order-independent).
fn pick_queued(queued: &[Option<u64>], preparing: &HashSet<u64>) -> Option<usize> {
    if queued.is_empty() {
        return None;
    }
    Some(
        queued
            .iter()
            .position(|m| m.is_none_or(|m| !preparing.contains(&m)))
            .unwrap_or(0),
    )
}

/// Period of the rate-limited warnings about refused messages.
const COMPLAINT_PERIOD: Duration = Duration::from_secs(5);

fn encode(m: &Message) -> Vec<u8> {
    codec::encode(m).unwrap_or_else(|e| {
        tracing::error!("cannot encode {}: {e}", m.kind_name());
        Vec::new()
    })
}

fn reply(q: &Query, m: &Message) {
    if let Err(e) = q.reply(q.key_expr().clone(), encode(m)).wait() {
        tracing::debug!("reply on {}: {e}", q.key_expr());
    }
}

/// A queryable for requests of one message type: decodes each query's payload and
/// forwards it to the core thread, or answers BadRequest (and logs) if it does not decode.
fn request_queryable<T: Send + 'static>(
    session: &Session,
    key: String,
    what: &'static str,
    decode: fn(&[u8]) -> Result<T, codec::DecodeError>,
    event: fn(Query, T, Vec<u8>) -> Event,
    tx: Sender<Event>,
    complaints: Arc<Complaints>,
) -> zenoh::Result<zenoh::query::Queryable<()>> {
    session
        .declare_queryable(key)
        .complete(true)
        .callback(move |q| {
            let bytes = q
                .payload()
                .map(|p| p.to_bytes().into_owned())
                .unwrap_or_default();
            match decode(&bytes) {
                Ok(m) => {
                    let _ = tx.send(event(q, m, bytes));
                }
                Err(e) => {
                    complaints.warn("undecodable requests", || {
                        format!("refusing a {what} on {}: {e}", q.key_expr())
                    });
                    reply_error(&q, ErrorCode::BadRequest, e.to_string())
                }
            }
        })
        .wait()
}

fn reply_error(q: &Query, code: ErrorCode, message: String) {
    let bytes = encode(&Message::Error(WireError { code, message }));
    if let Err(e) = q.reply_err(bytes).wait() {
        tracing::debug!("error reply on {}: {e}", q.key_expr());
    }
}

impl Core {
    fn run(mut self) {
        let tick = Duration::from_millis(50);
        loop {
            match self.rx.recv_timeout(tick) {
                Ok(Event::Shutdown) | Err(RecvTimeoutError::Disconnected) => break,
                Ok(ev) => self.handle(ev),
                Err(RecvTimeoutError::Timeout) => {}
            }
            // Drain what is already there before the periodic work.
            while let Ok(ev) = self.rx.try_recv() {
                if matches!(ev, Event::Shutdown) {
                    return self.shutdown();
                }
                self.handle(ev);
            }
            self.periodic();
        }
        self.shutdown();
    }

    fn shutdown(mut self) {
        tracing::info!("sweep {}: {}", self.opts.sweep, self.steady.stats);
        for h in self.claims.drain(..) {
            reply(&h.query, &Message::ClaimReply(ClaimReply::NoJob));
        }
        for (id, j) in &self.jobs {
            if let JobState::Leased(l) = &j.state {
                self.cancel(
                    *id,
                    l.attempt,
                    &l.secret,
                    "the coordinator is shutting down",
                );
            }
        }
        // The last view, so that a monitor's final picture counts every run the sweep
        // finished (the periodic one may predate the last results by an interval).
        self.publish_view(Instant::now());
    }

    fn handle(&mut self, ev: Event) {
        match ev {
            Event::Submit(t) => self.submit(t),
            Event::Claim(q, c) => self.claim(q, c),
            Event::Stream(job, attempt, m, frame) => self.stream(job, attempt, m, &frame),
            Event::Result(q, r, frame) => self.result(q, r, &frame),
            Event::History(q, job) => self.history(q, job),
            Event::Worker(id, alive) => self.worker(id, alive),
            Event::Slots(id, slots) => {
                self.workers.entry(id).or_default().slots = slots;
                self.update_parallelism();
            }
            Event::Status(s) => {
                let _ = self
                    .status_pub
                    .put(encode(&Message::SweepStatus(s.clone())))
                    .wait();
                self.status = Some(s);
                // The view with it: the status reflects the results recorded so far,
                // and the view's counts should not lag behind it.
                self.publish_view(Instant::now());
            }
            Event::SteadyRequest(q, r, frame) => self.steady_request(q, r, &frame),
            Event::SteadyUpload(q, u, frame) => {
                if let Err(why) = self.check_lease(&u.worker, u.job_id, u.attempt, &frame) {
                    self.complaints.warn("unsealed steady uploads", || {
                        format!("refusing a steady upload of M {}: {why}", u.flow.mach)
                    });
                    return reply_error(&q, ErrorCode::BadRequest, why);
                }
                let verdict = self.steady.upload(&u);
                reply(
                    &q,
                    &Message::SteadyAck(SteadyAck {
                        case_hash: u.flow.case_hash,
                        mach: u.flow.mach,
                        verdict,
                    }),
                );
                self.publish_steady_stats();
            }
            Event::Shutdown => {}
        }
    }

    fn publish_steady_stats(&self) {
        if let Ok(mut s) = self.steady_stats.lock() {
            *s = self.steady.stats;
        }
    }

    /// Whether `frame` is sealed by the lease (job, attempt) held by `worker`; why not.
    fn check_lease(
        &self,
        worker: &str,
        job: u64,
        attempt: u32,
        frame: &[u8],
    ) -> Result<(), String> {
        let secret = match self.jobs.get(&job).map(|j| &j.state) {
            Some(JobState::Leased(l)) if l.attempt == attempt && l.worker == worker => &l.secret,
            _ => {
                return Err(format!(
                    "{worker} holds no lease of job {job} attempt {attempt}"
                ))
            }
        };
        if codec::verify_seal(frame, secret) {
            Ok(())
        } else {
            Err(format!(
                "not sealed by the holder of job {job} attempt {attempt}"
            ))
        }
    }

    fn steady_request(&mut self, q: Query, r: SteadyRequest, frame: &[u8]) {
        if let Err(why) = self.check_lease(&r.worker, r.job_id, r.attempt, frame) {
            self.complaints.warn("unsealed steady requests", || {
                format!("refusing a steady request of M {}: {why}", r.mach)
            });
            return reply_error(&q, ErrorCode::BadRequest, why);
        }
        // A worker asking (and waiting) for a steady flow is busy with its lease.
        let now = Instant::now();
        if let Some(l) = self.lease_mut(r.job_id, r.attempt) {
            l.last_heard = now;
        }
        match self.steady.request(&r.worker, r.case_hash, r.mach, now) {
            Ok(m) => reply(&q, &Message::SteadyReply(m)),
            Err(e) => reply_error(&q, ErrorCode::NotFound, e),
        }
        self.publish_steady_stats();
    }

    fn update_parallelism(&self) {
        let live = self.workers.values().filter(|w| w.alive).count();
        self.live_workers.store(live, Ordering::Relaxed);
        let n = match self.opts.parallelism {
            Some(n) => n,
            None => self
                .workers
                .values()
                .filter(|w| w.alive)
                .map(|w| w.slots.max(1) as usize)
                .sum(),
        };
        self.parallelism.store(n.max(1), Ordering::Relaxed);
    }

    fn submit(&mut self, t: JobTicket) {
        let id = t.job_id;
        if let Some(j) = self.jobs.get(&id) {
            if !matches!(j.state, JobState::Done { .. }) {
                tracing::warn!("job {id} submitted twice; ignoring the second");
                return;
            }
        }
        self.jobs.insert(
            id,
            JobEntry {
                ticket: t,
                attempt: 0,
                lost: 0,
                last_loss: String::new(),
                state: JobState::Queued,
            },
        );
        self.queue.push_back(id);
        self.dispatch();
    }

    fn claim(&mut self, q: Query, c: Claim) {
        // A claim of a worker whose token has not been seen is held, not served: the
        // token may arrive just after the first claim (zenoh #588); if it does not
        // within the claim's wait, the answer is NoJob.
        match self.workers.get_mut(&c.worker) {
            Some(w) if !w.alive => {
                reply(&q, &Message::ClaimReply(ClaimReply::NoJob));
                return;
            }
            Some(w) if w.slots != c.slots => {
                w.slots = c.slots;
                self.update_parallelism();
            }
            _ => {}
        }
        let wait = Duration::from_millis(c.wait_ms as u64).saturating_sub(self.opts.claim_margin);
        self.claims.push_back(HeldClaim {
            query: q,
            claim: c,
            reply_by: Instant::now() + wait,
        });
        self.dispatch();
    }

    /// The queue position of the job to lease to `worker` ([`pick_queued`]): the Mach
    /// numbers (bits) of TSD jobs leased to other workers whose steady flow is not
    /// ready yet are the ones being prepared elsewhere.
    fn pick_for(&self, worker: &str) -> Option<usize> {
        let tsd_mach = |spec: &flutter_proto::RunSpec| {
            (spec.aero == AeroModel::Tsd).then_some(spec.mach.to_bits())
        };
        let preparing: HashSet<u64> = self
            .jobs
            .values()
            .filter(|j| matches!(&j.state, JobState::Leased(l) if l.worker != worker))
            .filter_map(|j| tsd_mach(&j.ticket.spec))
            .filter(|&m| !self.steady.is_ready(self.case_hash, f64::from_bits(m)))
            .collect();
        let queued: Vec<Option<u64>> = self
            .queue
            .iter()
            .map(|id| self.jobs.get(id).and_then(|j| tsd_mach(&j.ticket.spec)))
            .collect();
        pick_queued(&queued, &preparing)
    }

    /// Leases queued jobs to held claims, oldest claim first.
    fn dispatch(&mut self) {
        while !self.queue.is_empty() {
            // The oldest claim of a worker whose token is present.
            let Some(h) = self
                .claims
                .iter()
                .position(|h| self.workers.get(&h.claim.worker).is_some_and(|w| w.alive))
                .and_then(|i| self.claims.remove(i))
            else {
                return;
            };
            let Some(id) = self
                .pick_for(&h.claim.worker)
                .and_then(|i| self.queue.remove(i))
            else {
                return;
            };
            let Some(j) = self.jobs.get_mut(&id) else {
                continue;
            };
            if !matches!(j.state, JobState::Queued) {
                continue;
            }
            let secret = match LeaseSecret::random() {
                Ok(s) => s,
                Err(e) => {
                    // Without a secret there is no lease; the claim gets no job.
                    tracing::error!("job {id}: {e}");
                    self.queue.push_front(id);
                    reply(&h.query, &Message::ClaimReply(ClaimReply::NoJob));
                    return;
                }
            };
            j.attempt += 1;
            let now = Instant::now();
            let job = Job {
                sweep: self.opts.sweep.clone(),
                job_id: id,
                attempt: j.attempt,
                case_hash: self.case_hash,
                spec: j.ticket.spec.clone(),
                lease: secret.clone(),
            };
            tracing::info!(
                "job {id} attempt {} leased to {}",
                j.attempt,
                h.claim.worker
            );
            j.state = JobState::Leased(Box::new(Lease {
                attempt: j.attempt,
                worker: h.claim.worker.clone(),
                secret,
                since: now,
                last_heard: now,
                next_seq: 0,
                pending: BTreeMap::new(),
                record: RunRecord::new(id, j.ticket.spec.clone(), h.claim.worker.clone()),
                step: 0,
                total_steps: j.ticket.spec.steps,
                latest_q: j.ticket.spec.initial_q.clone(),
                incomplete_since: None,
            }));
            reply(&h.query, &Message::ClaimReply(ClaimReply::Job(job)));
        }
    }

    fn lease_mut(&mut self, job: u64, attempt: u32) -> Option<&mut Lease> {
        match &mut self.jobs.get_mut(&job)?.state {
            JobState::Leased(l) if l.attempt == attempt => Some(l),
            _ => None,
        }
    }

    fn stream(&mut self, job: u64, attempt: u32, m: Message, frame: &[u8]) {
        let complaints = self.complaints.clone();
        let Some(l) = self.lease_mut(job, attempt) else {
            tracing::debug!(
                "dropping a {} of stale job {job} attempt {attempt}",
                m.kind_name()
            );
            return;
        };
        if !codec::verify_seal(frame, &l.secret) {
            complaints.warn("unsealed stream messages", || {
                format!(
                    "dropping a {} on the stream of job {job} attempt {attempt}: not sealed by its lease holder",
                    m.kind_name()
                )
            });
            return;
        }
        l.last_heard = Instant::now();
        match m {
            Message::Progress(p) => {
                l.step = l.step.max(p.step);
                l.total_steps = p.total_steps;
            }
            Message::SampleBatch(b) => {
                if b.job_id != job || b.attempt != attempt {
                    tracing::warn!(
                        "batch for {}/{} on the stream of {job}/{attempt}",
                        b.job_id,
                        b.attempt
                    );
                    return;
                }
                if b.seq < l.next_seq || l.pending.contains_key(&b.seq) {
                    tracing::debug!("duplicate batch {} of job {job}", b.seq);
                    return;
                }
                if b.modes as usize != l.record.spec.initial_q.len() {
                    tracing::warn!("batch of job {job} has {} modes", b.modes);
                    return;
                }
                l.pending.insert(b.seq, b);
                while let Some(b) = l.pending.remove(&l.next_seq) {
                    l.next_seq += 1;
                    append(&mut l.record, &b);
                    if let Some(&s) = b.step.last() {
                        l.step = l.step.max(s);
                        l.latest_q = b.modal(b.len() - 1).0.to_vec();
                    }
                }
            }
            other => tracing::warn!("unexpected {} on a run stream", other.kind_name()),
        }
    }

    fn result(&mut self, q: Query, r: RunResult, frame: &[u8]) {
        let ack = |verdict| {
            Message::ResultAck(ResultAck {
                job_id: r.job_id,
                attempt: r.attempt,
                verdict,
            })
        };
        let Some(j) = self.jobs.get_mut(&r.job_id) else {
            return reply(&q, &ack(Verdict::Stale));
        };
        let l = match &mut j.state {
            JobState::Done { attempt, secret } => {
                let v = if *attempt == r.attempt && codec::verify_seal(frame, secret) {
                    Verdict::Accepted
                } else {
                    Verdict::Stale
                };
                return reply(&q, &ack(v));
            }
            JobState::Leased(l) if l.attempt == r.attempt => l,
            _ => return reply(&q, &ack(Verdict::Stale)),
        };
        if !codec::verify_seal(frame, &l.secret) || r.worker != l.worker {
            let (job, attempt) = (r.job_id, r.attempt);
            self.complaints.warn("unsealed results", || {
                format!("refusing a result of job {job} attempt {attempt}: not sealed by its lease holder")
            });
            return reply_error(
                &q,
                ErrorCode::BadRequest,
                format!("job {job} attempt {attempt}: not sealed by the lease holder"),
            );
        }
        l.last_heard = Instant::now();
        if l.next_seq < r.batches {
            let since = *l.incomplete_since.get_or_insert_with(Instant::now);
            if since.elapsed() < self.opts.incomplete_grace {
                return reply(
                    &q,
                    &ack(Verdict::Incomplete {
                        received: l.next_seq,
                    }),
                );
            }
            let why = format!("{} of {} batches arrived", l.next_seq, r.batches);
            reply(&q, &ack(Verdict::Stale));
            return self.revoke(r.job_id, &why);
        }
        if l.next_seq > r.batches || l.record.len() as u64 != r.samples {
            let why = format!(
                "result claims {} samples in {} batches, {} in {} arrived",
                r.samples,
                r.batches,
                l.record.len(),
                l.next_seq
            );
            reply(&q, &ack(Verdict::Stale));
            return self.revoke(r.job_id, &why);
        }
        let outcome = match r.ending.into_outcome() {
            Ok(outcome) => outcome,
            Err(Unrecorded::Cancelled { step }) => {
                // We did not ask (a cancelled lease is revoked first): the worker stopped.
                reply(&q, &ack(Verdict::Stale));
                return self.revoke(r.job_id, &format!("the worker cancelled it at step {step}"));
            }
            Err(Unrecorded::Lost { step, reason }) => {
                reply(&q, &ack(Verdict::Stale));
                let at = step.map(|s| format!(" at step {s}")).unwrap_or_default();
                return self.revoke(r.job_id, &format!("lost on the worker{at}: {reason}"));
            }
        };
        reply(&q, &ack(Verdict::Accepted));
        let (worker, mach) = (r.worker.clone(), j.ticket.spec.mach);
        self.steady.release(&worker, self.case_hash, mach);
        self.publish_steady_stats();
        let Some(j) = self.jobs.get_mut(&r.job_id) else {
            return;
        };
        let JobState::Leased(l) = std::mem::replace(&mut j.state, JobState::Queued) else {
            return;
        };
        j.state = JobState::Done {
            attempt: r.attempt,
            secret: l.secret.clone(),
        };
        let mut record = l.record;
        record.outcome = outcome;
        self.finish(record);
    }

    fn finish(&mut self, record: RunRecord) {
        let outcome = match &record.outcome {
            RunOutcome::Completed => "completed".to_string(),
            RunOutcome::Diverged { step, reason } => format!("diverged at step {step}: {reason}"),
            RunOutcome::Failed {
                step: Some(s),
                reason,
            } => format!("failed at step {s}: {reason}"),
            RunOutcome::Failed { step: None, reason } => format!("failed: {reason}"),
            RunOutcome::FlowFailed { step, cause, .. } => {
                format!("flow solution failed at step {step} (numerical, not flutter): {cause}")
            }
        };
        tracing::info!("job {} by {}: {outcome}", record.job_id, record.worker);
        if let Some(w) = self.workers.get_mut(&record.worker) {
            w.finished += 1;
        }
        self.finished.push_back(FinishedView {
            job_id: record.job_id,
            worker: record.worker.clone(),
            mach: record.spec.mach,
            q_pa: record.spec.q_pa,
            samples: record.len() as u64,
            outcome: outcome.chars().take(500).collect(),
        });
        while self.finished.len() > self.opts.finished_in_view {
            self.finished.pop_front();
        }
        self.finished_total += 1;
        let _ = self.done_tx.send(record);
    }

    /// Tells the holder of lease (job, attempt) to stop, sealed with the lease's
    /// secret: no one else can make a cancel a worker obeys.
    fn cancel(&self, job: u64, attempt: u32, secret: &LeaseSecret, reason: &str) {
        let m = Message::Cancel(flutter_proto::wire::Cancel {
            job_id: job,
            attempt: Some(attempt),
            reason: reason.to_string(),
        });
        match codec::encode_sealed(&m, secret) {
            Ok(b) => {
                let _ = self.cancel_pub.put(b).wait();
            }
            Err(e) => tracing::error!("cannot encode the cancel of job {job}: {e}"),
        }
    }

    /// Takes the lease away (cancelling it) and re-queues the job: at once after its
    /// first loss, then after a delay that doubles with every further loss, up to
    /// `retry_backoff_max`. A loss never ends the run.
    fn revoke(&mut self, job: u64, why: &str) {
        let Some(j) = self.jobs.get_mut(&job) else {
            return;
        };
        let JobState::Leased(l) = std::mem::replace(&mut j.state, JobState::Queued) else {
            return;
        };
        j.lost += 1;
        j.last_loss = format!("attempt {} on {}: {why}", l.attempt, l.worker);
        let delay = retry_delay(j.lost, self.opts.retry_backoff, self.opts.retry_backoff_max);
        if delay.is_zero() {
            tracing::warn!("job {job}: {}; re-queued", j.last_loss);
            self.queue.push_front(job);
        } else {
            tracing::warn!(
                "job {job}: {}; lost {} times, retrying in {:.1} s",
                j.last_loss,
                j.lost,
                delay.as_secs_f64()
            );
            j.state = JobState::Backoff {
                at: Instant::now() + delay,
            };
        }
        self.cancel(job, l.attempt, &l.secret, why);
        self.dispatch();
    }

    fn worker(&mut self, id: String, alive: bool) {
        let w = self.workers.entry(id.clone()).or_default();
        w.alive = alive;
        if alive {
            // Claims it made before its token was seen can be served now.
            self.dispatch();
            // Ask it for its slot count, off the core thread.
            let (session, tx, id2) = (self.session.clone(), self.tx.clone(), id.clone());
            std::thread::spawn(move || {
                if let Ok(replies) = session
                    .get(keys::worker_status(&id2))
                    .timeout(Duration::from_secs(5))
                    .wait()
                {
                    while let Ok(r) = replies.recv() {
                        if let Ok(s) = r.result() {
                            if let Ok(st) = codec::decode_worker_status(&s.payload().to_bytes()) {
                                let _ = tx.send(Event::Slots(id2.clone(), st.slots));
                            }
                        }
                    }
                }
            });
        } else {
            tracing::warn!("worker {id} is gone");
            self.claims.retain(|h| h.claim.worker != id);
            self.steady.worker_gone(&id);
            self.publish_steady_stats();
            let lost: Vec<u64> = self
                .jobs
                .iter()
                .filter(|(_, j)| matches!(&j.state, JobState::Leased(l) if l.worker == id))
                .map(|(k, _)| *k)
                .collect();
            for job in lost {
                self.revoke(job, "its worker's liveliness token went away");
            }
        }
        self.update_parallelism();
    }

    fn history(&self, q: Query, job: u64) {
        let Some(JobState::Leased(l)) = self.jobs.get(&job).map(|j| &j.state) else {
            return reply_error(&q, ErrorCode::NotFound, format!("job {job} is not running"));
        };
        let r = &l.record;
        let modes = r.spec.initial_q.len();
        let chunk = flutter_proto::limits::MAX_BATCH_SAMPLES / 2;
        for (seq, start) in (0..r.len()).step_by(chunk).enumerate() {
            let mut b = SampleBatch::new(job, l.attempt, seq as u32, modes);
            for i in start..(start + chunk).min(r.len()) {
                b.push(
                    r.step[i],
                    r.t_s[i],
                    &r.q[i],
                    &r.qdot[i],
                    &r.force[i],
                    r.lift_n[i],
                    r.moment_n_m[i],
                );
            }
            reply(&q, &Message::SampleBatch(b));
        }
    }

    fn periodic(&mut self) {
        let now = Instant::now();
        // Answer claims whose wait is over.
        while self.claims.front().is_some_and(|h| h.reply_by <= now) {
            let h = self.claims.pop_front().unwrap();
            reply(&h.query, &Message::ClaimReply(ClaimReply::NoJob));
        }
        // Jobs whose backoff is over go back to the front of the queue.
        let due: Vec<u64> = self
            .jobs
            .iter()
            .filter(|(_, j)| matches!(j.state, JobState::Backoff { at } if at <= now))
            .map(|(k, _)| *k)
            .collect();
        if !due.is_empty() {
            for id in due {
                if let Some(j) = self.jobs.get_mut(&id) {
                    j.state = JobState::Queued;
                    self.queue.push_front(id);
                }
            }
            self.dispatch();
        }
        let stalled: Vec<u64> = self
            .jobs
            .iter()
            .filter(|(_, j)| {
                matches!(&j.state, JobState::Leased(l) if now.duration_since(l.last_heard) > self.opts.stall_timeout)
            })
            .map(|(k, _)| *k)
            .collect();
        for job in stalled {
            let why = format!("no message for {:?}", self.opts.stall_timeout);
            self.revoke(job, &why);
        }
        if now.duration_since(self.last_view) >= self.opts.view_interval {
            self.publish_view(now);
        }
    }

    /// Publishes the monitors' view of the queue now (CongestionControl::Drop, like
    /// every view: a monitor may miss one, the sweep never waits).
    fn publish_view(&mut self, now: Instant) {
        self.last_view = now;
        let v = self.view(now);
        let _ = self.view_pub.put(encode(&Message::MonitorView(v))).wait();
    }

    fn view(&self, now: Instant) -> MonitorView {
        let mut runs: Vec<RunView> = self
            .jobs
            .iter()
            .filter_map(|(id, j)| match &j.state {
                JobState::Leased(l) => Some(RunView {
                    job_id: *id,
                    attempt: l.attempt,
                    worker: l.worker.clone(),
                    mach: j.ticket.spec.mach,
                    q_pa: j.ticket.spec.q_pa,
                    step: l.step,
                    total_steps: l.total_steps,
                    latest_q: l.latest_q.clone(),
                    age_s: now.duration_since(l.since).as_secs_f64(),
                }),
                _ => None,
            })
            .collect();
        runs.sort_by_key(|r| r.job_id);
        MonitorView {
            sweep: self.opts.sweep.clone(),
            queued: self.queue.len() as u32,
            workers: self
                .workers
                .iter()
                .map(|(id, w)| WorkerView {
                    worker: id.clone(),
                    slots: w.slots,
                    alive: w.alive,
                    finished: w.finished,
                })
                .collect(),
            runs,
            finished: self.finished.iter().cloned().collect(),
            finished_total: self.finished_total,
            status: self.status.clone(),
        }
    }
}

/// The delay before re-queueing a job lost `lost` times: none after the first loss,
/// then `base`, 2 `base`, 4 `base`, ... up to `max`.
fn retry_delay(lost: u32, base: Duration, max: Duration) -> Duration {
    if lost <= 1 {
        return Duration::ZERO;
    }
    let doublings = (lost - 2).min(20);
    base.saturating_mul(1u32 << doublings).min(max)
}

fn append(r: &mut RunRecord, b: &SampleBatch) {
    for i in 0..b.len() {
        let (q, qdot, f) = b.modal(i);
        r.step.push(b.step[i]);
        r.t_s.push(b.t_s[i]);
        r.q.push(q.to_vec());
        r.qdot.push(qdot.to_vec());
        r.force.push(f.to_vec());
        r.lift_n.push(b.lift_n[i]);
        r.moment_n_m.push(b.moment_n_m[i]);
    }
}

/// Parses the (job, attempt) of a run stream key `flutter/<sweep>/run/<job>/<attempt>/q`.
fn job_attempt_of_stream(key: &str) -> Option<(u64, u32)> {
    let mut it = key.rsplit('/');
    let _q = it.next()?;
    let attempt = it.next()?.parse().ok()?;
    let job = it.next()?.parse().ok()?;
    Some((job, attempt))
}

/// What a sweep declares on the bus, held while it runs (dropping one undeclares it),
/// in the order of declaration; the coordinator's liveliness token comes after all.
// Held for their drop (it undeclares them), never read.
#[allow(dead_code)]
#[derive(Debug)]
struct Declarations {
    /// Every run's stream (`run/**`): progress and sample batches.
    streams: zenoh::pubsub::Subscriber<()>,
    /// Claims of jobs (long-polled queries).
    claims: zenoh::query::Queryable<()>,
    /// Requests for steady flows.
    steady_requests: zenoh::query::Queryable<()>,
    /// Uploads of steady flows computed under a lease.
    steady_uploads: zenoh::query::Queryable<()>,
    /// Final results (the reply is the acknowledgement).
    results: zenoh::query::Queryable<()>,
    /// The case, by content hash.
    case: zenoh::query::Queryable<()>,
    /// Who coordinates this sweep (refuses a second coordinator).
    coordinator_info: zenoh::query::Queryable<()>,
    /// Each active run's history, for monitors.
    history: zenoh::query::Queryable<()>,
    /// The workers' liveliness tokens.
    worker_tokens: zenoh::pubsub::Subscriber<()>,
}

/// The coordinator side of a sweep over Zenoh. See the module documentation.
#[derive(Debug)]
pub struct ZenohExecutor {
    session: Session,
    tx: Sender<Event>,
    done_rx: Receiver<RunRecord>,
    parallelism: Arc<AtomicUsize>,
    live_workers: Arc<AtomicUsize>,
    outstanding: usize,
    core: Option<JoinHandle<()>>,
    declarations: Option<Declarations>,
    token: Option<zenoh::liveliness::LivelinessToken>,
    local: Vec<Box<dyn LocalWorker>>,
    endpoint: Option<String>,
    steady_stats: Arc<Mutex<SteadyStats>>,
    complaints: Arc<Complaints>,
}

impl std::fmt::Debug for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Event")
    }
}

impl ZenohExecutor {
    /// Serves `case` as sweep `opts.sweep` on `session`: declares the queryables and
    /// subscribers, then the coordinator token. Refuses to start, naming where it
    /// runs, if another coordinator of the same sweep id is on the bus (coordinators
    /// of other sweeps share the bus and its workers).
    pub fn start(session: Session, case: &Case, opts: BusOptions) -> anyhow::Result<ZenohExecutor> {
        keys::check_sweep_id(&opts.sweep)?;
        refuse_second_coordinator(&session, &opts.sweep)?;
        ZenohExecutor::serve(session, case, opts)
    }

    fn serve(session: Session, case: &Case, opts: BusOptions) -> anyhow::Result<ZenohExecutor> {
        keys::check_sweep_id(&opts.sweep)?;
        let sweep = opts.sweep.clone();
        let hash = case_hash(case);
        let case_bytes = codec::encode(&Message::CaseData(Box::new(CaseData {
            hash,
            case: case.clone(),
        })))
        .context("encoding the case")?;
        let (tx, rx) = mpsc::channel::<Event>();
        let (done_tx, done_rx) = mpsc::channel();
        let complaints = Arc::new(Complaints::new(COMPLAINT_PERIOD));
        let z = |e: zenoh::Error| anyhow!("zenoh: {e}");

        let t = tx.clone();
        let c = complaints.clone();
        let streams = session
            .declare_subscriber(keys::run_streams_all(&sweep))
            .callback(move |s| {
                let key = s.key_expr().as_str();
                let Some((job, attempt)) = job_attempt_of_stream(key) else {
                    return;
                };
                let frame = s.payload().to_bytes().into_owned();
                match codec::decode(&frame) {
                    Ok(m) => {
                        let _ = t.send(Event::Stream(job, attempt, m, frame));
                    }
                    Err(e) => {
                        c.warn("undecodable messages", || {
                            format!("undecodable message on {key}: {e}")
                        });
                    }
                }
            })
            .wait()
            .map_err(z)?;

        let claims = request_queryable(
            &session,
            keys::claim(&sweep),
            "claim",
            codec::decode_claim,
            |q, c, _| Event::Claim(q, c),
            tx.clone(),
            complaints.clone(),
        )
        .map_err(z)?;
        let steady_requests = request_queryable(
            &session,
            keys::steady(&sweep),
            "steady request",
            codec::decode_steady_request,
            Event::SteadyRequest,
            tx.clone(),
            complaints.clone(),
        )
        .map_err(z)?;
        let steady_uploads = request_queryable(
            &session,
            keys::steady_upload(&sweep),
            "steady upload",
            codec::decode_steady_upload,
            Event::SteadyUpload,
            tx.clone(),
            complaints.clone(),
        )
        .map_err(z)?;
        let results = request_queryable(
            &session,
            keys::done(&sweep),
            "result",
            codec::decode_run_result,
            Event::Result,
            tx.clone(),
            complaints.clone(),
        )
        .map_err(z)?;

        let case_queryable = session
            .declare_queryable(keys::case_all(&sweep))
            .complete(true)
            .callback(move |q| {
                if q.key_expr().as_str() == keys::case(&sweep, hash) {
                    if let Err(e) = q.reply(q.key_expr().clone(), case_bytes.clone()).wait() {
                        tracing::debug!("case reply: {e}");
                    }
                } else {
                    reply_error(&q, ErrorCode::NotFound, format!("no case {}", q.key_expr()));
                }
            })
            .wait()
            .map_err(z)?;

        let info = codec::encode(&Message::CoordinatorInfo(CoordinatorInfo {
            sweep: opts.sweep.clone(),
            host: opts.host.clone(),
            pid: std::process::id(),
            zid: session.zid().to_string(),
            locators: session
                .info()
                .locators()
                .wait()
                .iter()
                .map(|l| l.to_string())
                .take(256)
                .collect(),
        }))
        .context("encoding the coordinator info")?;
        let coordinator_info = session
            .declare_queryable(keys::coordinator(&opts.sweep))
            .complete(true)
            .callback(move |q| {
                if let Err(e) = q.reply(q.key_expr().clone(), info.clone()).wait() {
                    tracing::debug!("coordinator info reply: {e}");
                }
            })
            .wait()
            .map_err(z)?;

        let t = tx.clone();
        let history = session
            .declare_queryable(keys::history_all(&opts.sweep))
            .complete(true)
            .callback(move |q| match keys::job_of_history(q.key_expr().as_str()) {
                Some(job) => {
                    let _ = t.send(Event::History(q, job));
                }
                None => reply_error(&q, ErrorCode::BadRequest, "no job id".into()),
            })
            .wait()
            .map_err(z)?;

        let t = tx.clone();
        let worker_tokens = session
            .liveliness()
            .declare_subscriber(keys::worker_tokens_all())
            .history(true)
            .callback(move |s| {
                if let Some(id) = keys::worker_of_token(s.key_expr().as_str()) {
                    let _ = t.send(Event::Worker(id.to_string(), s.kind() == SampleKind::Put));
                }
            })
            .wait()
            .map_err(z)?;
        let declarations = Declarations {
            streams,
            claims,
            steady_requests,
            steady_uploads,
            results,
            case: case_queryable,
            coordinator_info,
            history,
            worker_tokens,
        };

        let publisher = |key: String| {
            session
                .declare_publisher(key)
                .congestion_control(CongestionControl::Drop)
                .priority(Priority::DataLow)
                .wait()
                .map_err(z)
        };
        let view_pub = publisher(keys::view(&opts.sweep))?;
        let status_pub = publisher(keys::status(&opts.sweep))?;
        let cancel_pub = session
            .declare_publisher(keys::cancel(&opts.sweep))
            .congestion_control(CongestionControl::Block)
            .priority(Priority::InteractiveHigh)
            .wait()
            .map_err(z)?;

        let parallelism = Arc::new(AtomicUsize::new(opts.parallelism.unwrap_or(1).max(1)));
        let live_workers = Arc::new(AtomicUsize::new(0));
        let check_case = Arc::new(case.clone());
        let steady = SteadyStore::open(
            hash,
            opts.steady_dir.clone(),
            opts.steady_lease_timeout,
            opts.steady_retry,
            Box::new(move |f| {
                flutter_engine::aeroelastic::tsd::check_steady_flow(
                    &check_case,
                    f.mach,
                    &flutter_engine::aeroelastic::steady_wire::from_wire(f),
                )
                .map_err(|e| e.to_string())
            }),
        );
        if steady.stats.loaded > 0 {
            tracing::info!(
                "sweep {}: {} steady flows loaded from the sweep directory",
                opts.sweep,
                steady.stats.loaded
            );
        }
        let steady_stats = Arc::new(Mutex::new(steady.stats));
        let core = Core {
            complaints: complaints.clone(),
            steady,
            steady_stats: steady_stats.clone(),
            live_workers: live_workers.clone(),
            opts: opts.clone(),
            session: session.clone(),
            case_hash: hash,
            rx,
            tx: tx.clone(),
            done_tx,
            parallelism: parallelism.clone(),
            jobs: HashMap::new(),
            queue: VecDeque::new(),
            claims: VecDeque::new(),
            workers: BTreeMap::new(),
            finished: VecDeque::new(),
            finished_total: 0,
            status: None,
            view_pub,
            status_pub,
            cancel_pub,
            last_view: Instant::now(),
        };
        let core = std::thread::Builder::new()
            .name(format!("coord-{}", opts.sweep))
            .spawn(move || core.run())
            .context("starting the coordinator thread")?;
        let token = session
            .liveliness()
            .declare_token(keys::coord_token(&opts.sweep))
            .wait()
            .map_err(z)?;
        tracing::info!(
            "coordinator of sweep {} serving case {:016x}",
            opts.sweep,
            hash
        );
        Ok(ZenohExecutor {
            session,
            tx,
            done_rx,
            parallelism,
            live_workers,
            outstanding: 0,
            core: Some(core),
            declarations: Some(declarations),
            token: Some(token),
            local: Vec::new(),
            endpoint: None,
            steady_stats,
            complaints,
        })
    }

    /// Messages refused so far: undecodable, or not sealed by the holder of the lease
    /// they speak for (each kind is logged at most every few seconds, with a count).
    pub fn refused(&self) -> u64 {
        self.complaints.total()
    }

    /// The steady-flow counters so far (computed by workers, loaded, served, ...).
    pub fn steady_stats(&self) -> SteadyStats {
        self.steady_stats.lock().map(|s| *s).unwrap_or_default()
    }

    /// The embedded default: serves `case` on `session`, a fresh private peer session
    /// listening on the loopback `endpoint` (so no other coordinator can be on it),
    /// then starts `workers` local workers of `slots` each with `start_worker(endpoint,
    /// i)`, every one on its own session connected to it, all in this process. They
    /// are stopped with the executor.
    pub fn embedded(
        session: Session,
        endpoint: &str,
        case: &Case,
        mut opts: BusOptions,
        workers: usize,
        slots: usize,
        start_worker: &mut StartLocalWorker<'_>,
    ) -> anyhow::Result<ZenohExecutor> {
        opts.parallelism.get_or_insert(workers * slots);
        let mut ex = ZenohExecutor::serve(session, case, opts)?;
        ex.endpoint = Some(endpoint.to_string());
        for i in 0..workers {
            let w = start_worker(endpoint, i)
                .with_context(|| format!("starting local worker {i} on {endpoint}"))?;
            ex.local.push(w);
        }
        Ok(ex)
    }

    /// Workers whose liveliness token is present.
    pub fn live_workers(&self) -> usize {
        self.live_workers.load(Ordering::Relaxed)
    }

    /// Waits until at least `n` workers are alive and their slot counts known, or
    /// `timeout`; returns the live workers. Call it before reading
    /// [`Executor::parallelism`] at the start of a distributed sweep.
    pub fn wait_for_workers(&self, n: usize, timeout: Duration) -> usize {
        let t0 = Instant::now();
        loop {
            let live = self.live_workers();
            if (live >= n && self.parallelism() >= live) || t0.elapsed() >= timeout {
                return live;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The loopback endpoint of an embedded executor (a monitor can connect to it).
    pub fn endpoint(&self) -> Option<&str> {
        self.endpoint.as_deref()
    }

    /// The coordinator's session (e.g. to attach a monitor).
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// Publishes the driver's status (damping so far, flutter points) on
    /// `keys::status` and in the monitor view.
    pub fn publish_status(&self, status: SweepStatus) {
        let _ = self.tx.send(Event::Status(status));
    }

    /// Like [`Executor::next_done`] but gives up after `timeout` (`Ok(None)`).
    pub fn next_done_timeout(&mut self, timeout: Duration) -> anyhow::Result<Option<RunRecord>> {
        if self.outstanding == 0 {
            return Err(anyhow!("next_done called with no run outstanding"));
        }
        match self.done_rx.recv_timeout(timeout) {
            Ok(r) => {
                self.outstanding -= 1;
                Ok(Some(r))
            }
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => {
                Err(anyhow!("the coordinator thread has stopped"))
            }
        }
    }

    /// Stops serving: held claims are answered, leased runs cancelled, the token
    /// withdrawn, local workers stopped.
    pub fn shutdown(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        let _ = self.tx.send(Event::Shutdown);
        if let Some(c) = self.core.take() {
            let _ = c.join();
        }
        if let Some(t) = self.token.take() {
            let _ = t.undeclare().wait();
        }
        for w in self.local.drain(..) {
            w.stop();
        }
        self.declarations = None;
    }
}

impl Drop for ZenohExecutor {
    fn drop(&mut self) {
        self.stop();
    }
}

impl Executor for ZenohExecutor {
    fn submit(&mut self, job: JobTicket) -> anyhow::Result<()> {
        flutter_proto::wire::validate_spec("spec", &job.spec)
            .with_context(|| format!("job {} cannot be sent", job.job_id))?;
        self.tx
            .send(Event::Submit(job))
            .map_err(|_| anyhow!("the coordinator thread has stopped"))?;
        self.outstanding += 1;
        Ok(())
    }

    fn next_done(&mut self) -> anyhow::Result<RunRecord> {
        if self.outstanding == 0 {
            return Err(anyhow!("next_done called with no run outstanding"));
        }
        let r = self
            .done_rx
            .recv()
            .map_err(|_| anyhow!("the coordinator thread has stopped"))?;
        self.outstanding -= 1;
        Ok(r)
    }

    fn next_done_timeout(&mut self, timeout: Duration) -> anyhow::Result<Option<RunRecord>> {
        ZenohExecutor::next_done_timeout(self, timeout)
    }

    fn parallelism(&self) -> usize {
        self.parallelism.load(Ordering::Relaxed).max(1)
    }

    fn publish_status(&self, status: &SweepStatus) {
        ZenohExecutor::publish_status(self, status.clone());
    }
}

/// Fails, saying where it runs, if a coordinator of `sweep` is already on the bus.
fn refuse_second_coordinator(session: &Session, sweep: &str) -> anyhow::Result<()> {
    let wait = Duration::from_secs(2);
    let replies = session
        .liveliness()
        .get(keys::coord_token(sweep))
        .timeout(wait)
        .wait()
        .map_err(|e| anyhow!("zenoh: {e}"))?;
    let mut held = false;
    while let Ok(r) = replies.recv() {
        held |= r.result().is_ok();
    }
    if !held {
        return Ok(());
    }
    let mut who = "a session that does not say where it is".to_string();
    if let Ok(replies) = session.get(keys::coordinator(sweep)).timeout(wait).wait() {
        while let Ok(r) = replies.recv() {
            let Ok(s) = r.result() else { continue };
            if let Ok(i) = codec::decode_coordinator_info(&s.payload().to_bytes()) {
                let on = if i.locators.is_empty() {
                    "a client session".to_string()
                } else {
                    format!("listening on {}", i.locators.join(", "))
                };
                who = format!(
                    "process {} on host {} ({on}; zenoh id {})",
                    i.pid, i.host, i.zid
                );
                break;
            }
        }
    }
    Err(anyhow!(
        "sweep {sweep} already has a coordinator on this bus: {who}. Two coordinators of \
         one sweep would split its runs; stop that one first (its journal resumes here)"
    ))
}

/// A worker running in this process, owned by an embedded [`ZenohExecutor`] (the
/// binary starts them: this crate does not depend on the worker crate).
pub trait LocalWorker: Send + std::fmt::Debug {
    /// Stops it: its runs end and its liveliness token goes.
    fn stop(self: Box<Self>);
}

/// Starts local worker `i` on a session connected to the loopback endpoint (first
/// argument) of [`ZenohExecutor::embedded`].
pub type StartLocalWorker<'a> = dyn FnMut(&str, usize) -> anyhow::Result<Box<dyn LocalWorker>> + 'a;
