//! Waiting for SIGINT or SIGTERM: the one signal wait of the binaries (`flutter-worker`,
//! the `flutter` command's sweep and dashboard hold, the test harness's router).
//!
//! [`stop_signal`] is the wait itself, for a caller already in a tokio runtime;
//! [`SignalWatch`] runs it on a thread of its own from the moment it is made, so that a
//! synchronous caller can ask at any time whether a signal came ([`SignalWatch::received`]),
//! block until one does ([`SignalWatch::wait`]), or hand a library a shutdown future
//! ([`SignalWatch::stopped`]). Nothing here ends the process: the caller decides.

use std::future::Future;
use std::pin::Pin;
use std::sync::{Arc, Condvar, Mutex};
use std::task::{Context, Poll, Waker};

/// The signal that asked the process to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopSignal {
    /// SIGINT (Ctrl-C at a terminal).
    Interrupt,
    /// SIGTERM (`kill`, service managers).
    Terminate,
}

impl StopSignal {
    /// The signal's name in messages: "SIGINT" or "SIGTERM" ("Ctrl-C" off unix).
    pub fn name(self) -> &'static str {
        match self {
            StopSignal::Interrupt if cfg!(unix) => "SIGINT",
            StopSignal::Interrupt => "Ctrl-C",
            StopSignal::Terminate => "SIGTERM",
        }
    }

    /// The exit status the shells give a process ended by this signal, 128 + its
    /// number: 130 for SIGINT, 143 for SIGTERM.
    pub fn exit_code(self) -> u8 {
        match self {
            StopSignal::Interrupt => 130,
            StopSignal::Terminate => 143,
        }
    }
}

/// Waits for SIGINT or SIGTERM (Ctrl-C only, off unix). Must run in a tokio runtime
/// with I/O enabled; the handlers are installed when it is first polled.
pub async fn stop_signal() -> std::io::Result<StopSignal> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        let mut int = signal(SignalKind::interrupt())?;
        let mut term = signal(SignalKind::terminate())?;
        Ok(tokio::select! {
            _ = int.recv() => StopSignal::Interrupt,
            _ = term.recv() => StopSignal::Terminate,
        })
    }
    #[cfg(not(unix))]
    {
        tokio::signal::ctrl_c().await?;
        Ok(StopSignal::Interrupt)
    }
}

/// What the watching thread shares: the signal received, if any, and the wakers of the
/// [`Stopped`] futures waiting for it.
#[derive(Debug, Default)]
struct Shared {
    state: Mutex<(Option<StopSignal>, Vec<Waker>)>,
    changed: Condvar,
}

impl Shared {
    fn set(&self, s: StopSignal) {
        let wakers = {
            let mut st = self.state.lock().unwrap_or_else(|e| e.into_inner());
            if st.0.is_none() {
                st.0 = Some(s);
            }
            std::mem::take(&mut st.1)
        };
        self.changed.notify_all();
        for w in wakers {
            w.wake();
        }
    }

    fn get(&self) -> Option<StopSignal> {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).0
    }
}

/// SIGINT and SIGTERM watched on a thread of their own (named "signals") from
/// [`SignalWatch::start`] on: once one has come, the process no longer ends by it;
/// the owner reads it and stops in its own time. The first signal received is kept.
#[derive(Debug, Clone)]
pub struct SignalWatch {
    shared: Arc<Shared>,
}

impl SignalWatch {
    /// Installs the handlers (before returning, so that no signal in between ends the
    /// process the default way) and starts the watching thread.
    pub fn start() -> std::io::Result<SignalWatch> {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_io()
            .build()?;
        let wait = {
            let _in_runtime = rt.enter();
            let mut wait = Box::pin(stop_signal());
            // The first poll installs the handlers; a signal cannot have come yet.
            let mut cx = Context::from_waker(Waker::noop());
            if let Poll::Ready(Err(e)) = wait.as_mut().poll(&mut cx) {
                return Err(e);
            }
            wait
        };
        let shared = Arc::new(Shared::default());
        let on_signal = shared.clone();
        std::thread::Builder::new()
            .name("signals".into())
            .spawn(move || match rt.block_on(wait) {
                Ok(s) => on_signal.set(s),
                Err(e) => tracing::warn!("no signal handler: {e}"),
            })?;
        Ok(SignalWatch { shared })
    }

    /// The signal received so far, if any.
    pub fn received(&self) -> Option<StopSignal> {
        self.shared.get()
    }

    /// Blocks until SIGINT or SIGTERM (at once if one has already come).
    pub fn wait(&self) -> StopSignal {
        let mut st = self.shared.state.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if let Some(s) = st.0 {
                return s;
            }
            st = self
                .shared
                .changed
                .wait(st)
                .unwrap_or_else(|e| e.into_inner());
        }
    }

    /// A future that completes once SIGINT or SIGTERM has come: the shutdown input of
    /// a library that stops cleanly when it completes.
    pub fn stopped(&self) -> Stopped {
        Stopped {
            shared: self.shared.clone(),
        }
    }
}

/// The future of [`SignalWatch::stopped`].
#[derive(Debug)]
pub struct Stopped {
    shared: Arc<Shared>,
}

impl Future for Stopped {
    type Output = ();

    fn poll(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<()> {
        let mut st = self.shared.state.lock().unwrap_or_else(|e| e.into_inner());
        if st.0.is_some() {
            return Poll::Ready(());
        }
        if !st.1.iter().any(|w| w.will_wake(cx.waker())) {
            st.1.push(cx.waker().clone());
        }
        Poll::Pending
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shells' statuses and the names the messages use.
    #[test]
    fn each_signal_has_its_status_and_name() {
        assert_eq!(StopSignal::Interrupt.exit_code(), 130);
        assert_eq!(StopSignal::Terminate.exit_code(), 143);
        assert_eq!(StopSignal::Terminate.name(), "SIGTERM");
    }

    /// A signal set on the shared state completes every waiting future, wakes it, and
    /// is what `received` and `wait` give; a second one does not replace the first.
    #[test]
    fn a_received_signal_completes_the_future_and_is_kept() {
        let w = SignalWatch {
            shared: Arc::default(),
        };
        let mut f = w.stopped();
        let woken = Arc::new(std::sync::atomic::AtomicBool::new(false));
        struct Flag(Arc<std::sync::atomic::AtomicBool>);
        impl std::task::Wake for Flag {
            fn wake(self: Arc<Self>) {
                self.0.store(true, std::sync::atomic::Ordering::SeqCst);
            }
        }
        let waker = Waker::from(Arc::new(Flag(woken.clone())));
        let mut cx = Context::from_waker(&waker);
        assert_eq!(Pin::new(&mut f).poll(&mut cx), Poll::Pending);
        assert_eq!(w.received(), None);
        w.shared.set(StopSignal::Terminate);
        w.shared.set(StopSignal::Interrupt);
        assert!(woken.load(std::sync::atomic::Ordering::SeqCst));
        assert_eq!(Pin::new(&mut f).poll(&mut cx), Poll::Ready(()));
        assert_eq!(w.received(), Some(StopSignal::Terminate));
        assert_eq!(w.wait(), StopSignal::Terminate);
    }
}
