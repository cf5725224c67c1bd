//! Everything the command line prints goes through here, and so does every way it ends early.
//!
//! * stdout: [`print()`] (and the `outln!` macro) write and flush, and turn a failed write into
//!   one of two outcomes. A closed pipe (`greentime … | head -1`) ends the process quietly with
//!   status [`BROKEN_PIPE_STATUS`] = 141 = 128 + SIGPIPE, what a shell reports for a program
//!   killed by SIGPIPE (Rust ignores the signal, so the write fails with EPIPE instead);
//!   any other failure (a full disk: `> /dev/full`) is an error naming stdout, reported once.
//! * stderr: [`warn`] and [`error`] never fail (a closed stderr loses the message, nothing more).
//! * Signals: [`install_signal_handling`] makes SIGINT, SIGTERM and SIGHUP kill the live `sumo`
//!   children and remove the temporary folders, then exit with 128 + the signal's number
//!   (130, 143, 129).

use std::io::Write as _;

/// Exit status after stdout was closed by its reader.
pub const BROKEN_PIPE_STATUS: i32 = 128 + libc::SIGPIPE;

/// Exit status of a command that failed (bad input, a failed run).
pub const ERROR_STATUS: i32 = 2;

/// Writes `text` to stdout and flushes it.
pub fn print(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => exit(BROKEN_PIPE_STATUS),
        Err(e) => Err(anyhow::anyhow!("cannot write the output to stdout: {e}")),
    }
}

/// `println!` through [`print()`]: evaluates to `anyhow::Result<()>`.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::out::print(&format!("{}\n", format_args!($($arg)*)))
    };
}

/// A warning on stderr.
pub fn warn(message: &str) {
    let _ = writeln!(std::io::stderr(), "warning: {message}");
}

/// Set once a signal is being handled: the process is about to exit with its status.
static TERMINATING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The error that ends a command, on stderr. While a signal is being handled the error is a
/// consequence of it (Ctrl-C reaches `sumo` too, which then drops the connection): nothing is
/// printed and the signal's exit status wins.
pub fn error(e: &anyhow::Error) {
    if TERMINATING.load(std::sync::atomic::Ordering::SeqCst) {
        loop {
            std::thread::park();
        }
    }
    let _ = writeln!(std::io::stderr(), "error: {e:#}");
}

/// Ends the process now with `status`, after killing the `sumo` children and removing the
/// temporary folders (destructors do not run on this path).
pub fn exit(status: i32) -> ! {
    greentime_sumo::reaper::cleanup();
    std::process::exit(status)
}

static ON_TERMINATE: std::sync::OnceLock<Box<dyn Fn() + Send + Sync>> = std::sync::OnceLock::new();
static STOP_ASKED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// On the first SIGINT, SIGTERM or SIGHUP, call `stop` instead of exiting: the command then
/// finishes what it is doing and returns (exit status 0). A second signal exits as usual.
pub fn on_terminate(stop: impl Fn() + Send + Sync + 'static) {
    let _ = ON_TERMINATE.set(Box::new(stop));
}

/// Writes one log line to stderr.
pub fn log(line: &str) {
    let _ = writeln!(std::io::stderr(), "{line}");
}

/// From here on SIGINT, SIGTERM and SIGHUP are taken by a thread of their own, which cleans up
/// ([`greentime_sumo::reaper::cleanup`]) and exits with 128 + the signal. Call it before any
/// other thread starts: the signals are blocked in this thread and so in every thread started
/// later (child processes start with no signal blocked: the standard library resets the mask).
pub fn install_signal_handling() {
    // SAFETY: sigset operations on a local set; pthread_sigmask on the calling thread.
    let set = unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            libc::sigaddset(&mut set, sig);
        }
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        set
    };
    let spawned = std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            loop {
                let mut sig = 0;
                // SAFETY: waits for one of the blocked signals of `set`.
                if unsafe { libc::sigwait(&set, &mut sig) } == 0 {
                    // a command that stops gracefully (`serve`) is asked once; a second
                    // signal ends it at once
                    if let Some(stop) = ON_TERMINATE.get()
                        && !STOP_ASKED.swap(true, std::sync::atomic::Ordering::SeqCst)
                    {
                        stop();
                        continue;
                    }
                    TERMINATING.store(true, std::sync::atomic::Ordering::SeqCst);
                    greentime_sumo::reaper::cleanup();
                    // SAFETY: ends the process at once; nothing else needs to run.
                    unsafe { libc::_exit(128 + sig) };
                }
            }
        });
    if spawned.is_err() {
        // without the thread the signals must not stay blocked
        // SAFETY: as above.
        unsafe { libc::pthread_sigmask(libc::SIG_UNBLOCK, &set, std::ptr::null_mut()) };
    }
}
