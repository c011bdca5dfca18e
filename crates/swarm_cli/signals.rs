//! SIGINT and SIGTERM as a flag the run loop polls between steps.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result};
use signal_hook::consts::{SIGINT, SIGTERM};

/// Which signal arrived, if any; the run loop checks it after every step.
#[derive(Clone)]
pub struct StopSignal(Arc<AtomicUsize>);

impl StopSignal {
    /// Installs handlers for SIGINT and SIGTERM. A second signal of the same kind while the
    /// first is being handled is not special: the run still stops at the end of its step.
    pub fn install() -> Result<Self> {
        let flag = Arc::new(AtomicUsize::new(0));
        for signal in [SIGINT, SIGTERM] {
            signal_hook::flag::register_usize(signal, Arc::clone(&flag), signal as usize)
                .context("cannot install the signal handler")?;
        }
        Ok(StopSignal(flag))
    }

    /// The signal received so far, if any.
    pub fn received(&self) -> Option<i32> {
        match self.0.load(Ordering::Relaxed) {
            0 => None,
            n => Some(n as i32),
        }
    }

    /// The conventional exit code for a process stopped by `signal`: 128 + its number.
    pub fn exit_code(signal: i32) -> u8 {
        (128 + signal).clamp(0, 255) as u8
    }
}
