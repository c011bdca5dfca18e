//! SIGINT and SIGTERM as a flag the run loop polls between steps.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result};
use signal_hook::consts::{SIGINT, SIGTERM};

/// Which signal arrived, if any; the run loop checks it after every step.
///
/// The handlers are removed when the last clone is dropped, so that a process which runs
/// commands as a library (the Python package) gets its own handling of the signals back; the
/// handlers chain to the ones they found, so that process also sees the signal.
#[derive(Clone)]
pub struct StopSignal(
    Arc<AtomicUsize>,
    #[expect(dead_code, reason = "held for its drop")] Arc<Handlers>,
);

/// The registered handlers, unregistered on drop.
struct Handlers(Vec<signal_hook::SigId>);

impl Drop for Handlers {
    fn drop(&mut self) {
        for id in self.0.drain(..) {
            signal_hook::low_level::unregister(id);
        }
    }
}

impl StopSignal {
    /// Installs handlers for SIGINT and SIGTERM. A second signal of the same kind while the
    /// first is being handled is not special: the run still stops at the end of its step.
    pub fn install() -> Result<Self> {
        let flag = Arc::new(AtomicUsize::new(0));
        let mut handlers = Handlers(Vec::new());
        for signal in [SIGINT, SIGTERM] {
            let id = signal_hook::flag::register_usize(signal, Arc::clone(&flag), signal as usize)
                .context("cannot install the signal handler")?;
            handlers.0.push(id);
        }
        Ok(StopSignal(flag, Arc::new(handlers)))
    }

    /// The signal received so far, if any.
    pub fn received(&self) -> Option<i32> {
        match self.0.load(Ordering::Relaxed) {
            0 => None,
            n => Some(n as i32),
        }
    }

    /// Fails with [`Stopped`] once a signal has arrived, for work that can stop part way.
    pub fn check(&self) -> Result<()> {
        match self.received() {
            Some(signal) => Err(Stopped(signal).into()),
            None => Ok(()),
        }
    }

    /// The conventional exit code for a process stopped by `signal`: 128 + its number.
    pub fn exit_code(signal: i32) -> u8 {
        (128 + signal).clamp(0, 255) as u8
    }
}

/// Sends `signal` to a child process (a sweep's run), which stops as if it had been sent to it.
pub fn pass_on(child: &std::process::Child, signal: i32) {
    let Some(pid) = rustix::process::Pid::from_raw(child.id() as i32) else {
        return;
    };
    let signal = match signal {
        SIGINT => rustix::process::Signal::INT,
        _ => rustix::process::Signal::TERM,
    };
    // A child that has already exited cannot be signalled, and needs nothing.
    let _ = rustix::process::kill_process(pid, signal);
}

/// The error of work stopped part way by a signal.
#[derive(Debug, Clone, Copy)]
pub struct Stopped(pub i32);

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "stopped by signal {}", self.0)
    }
}

impl std::error::Error for Stopped {}

impl Stopped {
    /// The signal that stopped `err`'s work, if a signal did.
    pub fn of(err: &anyhow::Error) -> Option<i32> {
        err.chain()
            .find_map(|c| c.downcast_ref::<Stopped>())
            .map(|s| s.0)
    }
}
