//! Ctrl-C for `fraglam sweep` on the Slurm executor: the first SIGINT (or SIGTERM, a plain
//! `kill`) asks the watcher to
//! cancel (`scancel` the array, every unfinished case ends as "cancelled", `sweep.json` is still
//! written), so an interrupted sweep leaves nothing queued on the cluster; a second SIGINT exits
//! at once with status 130, as an ordinary interrupt would.
//!
//! Why only Slurm: a local sweep's cases run in this process and die with it, while a Slurm
//! array outlives the command that submitted it and would keep a shared cluster busy for hours.
//!
//! The handler only stores into an atomic (async-signal-safe); the watcher polls it through
//! [`super::executor::Hooks::control`] between `squeue` reads.

use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    if REQUESTED.swap(true, Ordering::SeqCst) {
        // second Ctrl-C: leave now (only async-signal-safe calls here)
        unsafe { libc::_exit(130) };
    }
}

/// Install the SIGINT and SIGTERM handler; returns false if the system refused it (then Ctrl-C
/// kills the command as before and the array keeps running: the caller says so).
pub fn install() -> bool {
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler touches only an atomic and `_exit`, both async-signal-safe.
    [libc::SIGINT, libc::SIGTERM]
        .into_iter()
        .all(|sig| unsafe { libc::signal(sig, handler) != libc::SIG_ERR })
}

/// True once SIGINT or SIGTERM arrived after [`install`].
pub fn requested() -> bool {
    REQUESTED.load(Ordering::SeqCst)
}
