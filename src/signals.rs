//! The signals that end a run: SIGINT (Ctrl-C), SIGTERM (`kill`, `timeout`, job schedulers,
//! systemd) and SIGHUP (a closed terminal) all stop the run loop at the next step, so that the
//! run ends as an interrupted run (run.json's ending, the recording flushed, a final checkpoint
//! when checkpoints are on) and the program exits 128 + the signal's number (130, 143, 129).
//! A second signal of any of the three ends the program at once.

use std::sync::atomic::{AtomicI32, Ordering};

/// The number of the first terminating signal received; 0 while none has come.
pub static RECEIVED: AtomicI32 = AtomicI32::new(0);

/// The signal received so far, if any.
pub fn received() -> Option<i32> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The name of a signal number (`SIGINT`, `SIGTERM`, `SIGHUP`; others as `signal N`).
pub fn name(sig: i32) -> String {
    match sig {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        1 => "SIGHUP".into(),
        s => format!("signal {s}"),
    }
}

#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    // Only async-signal-safe calls here: an atomic swap, and for a second signal signal(2) and
    // raise(3) to take the default action (termination).
    if RECEIVED.swap(sig, Ordering::SeqCst) != 0 {
        unsafe {
            libc::signal(sig, libc::SIG_DFL);
            libc::raise(sig);
        }
    }
}

/// Install the handlers of SIGINT, SIGTERM and SIGHUP (idempotent).
pub fn install() {
    #[cfg(unix)]
    unsafe {
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = libc::SA_RESTART;
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// For commands that print to stdout (explain, inspect, bench, check): a closed stdout
/// (`| head`) ends the program quietly, as Unix tools do, instead of a panic in `println!`.
/// Not for `run` and `resume`, whose viewer connection must not kill the solver when the
/// viewer goes away.
pub fn quiet_on_closed_stdout() {
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
