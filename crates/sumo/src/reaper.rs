//! SUMO never outlives greentime, and neither do its temporary folders.
//!
//! * Every `sumo` greentime starts is built by [`sumo_command`]. On Linux the child asks the
//!   kernel, between `fork` and `exec`, for `SIGKILL` when its parent dies
//!   (`prctl(PR_SET_PDEATHSIG)`), and checks that its parent is still the process that forked
//!   it (if greentime died in between, the child exits instead of running SUMO). Whatever ends
//!   greentime — a signal, a panic, `SIGKILL`, the OOM killer — ends its `sumo` children too.
//!   The kernel sends that signal when the *thread* that spawned the child ends: a
//!   [`crate::SumoSim`] is driven from the thread that launched it, and every thread greentime
//!   launches SUMO from outlives the run.
//! * Live children ([`SumoChild`]) and temporary folders ([`TempFolder`]) are registered here;
//!   [`cleanup`] kills the one (`SIGKILL` through a pidfd, so a recycled pid is never hit) and
//!   removes the other. The command line calls it on `SIGINT`/`SIGTERM`/`SIGHUP` and before it
//!   exits on a closed stdout; every other exit path (errors, panics, the normal end) kills and
//!   removes them when their owners are dropped. Only `SIGKILL` of greentime leaves a folder
//!   behind (its `sumo` still dies with it).
//! * Listening: SUMO 1.28 has no option to restrict its TraCI server to loopback
//!   (`sumo --help` lists only `--remote-port` and `--num-clients`; the server binds every
//!   interface). It listens only until its one client connects (`--num-clients 1`), i.e.
//!   during start-up, and the parent-death signal ends that window with greentime.

use std::collections::HashMap;
use std::io;
#[cfg(target_os = "linux")]
use std::os::fd::FromRawFd;
use std::os::fd::{AsRawFd, OwnedFd};
#[cfg(target_os = "linux")]
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

#[derive(Default)]
struct Registry {
    /// Live children by pid, with a pidfd when the kernel has them (Linux >= 5.3).
    children: HashMap<u32, Option<OwnedFd>>,
    /// Temporary folders not yet removed.
    dirs: Vec<PathBuf>,
    /// Set by [`cleanup`] (the process is about to exit): no new folder may be made.
    closed: bool,
}

static REGISTRY: Mutex<Option<Registry>> = Mutex::new(None);

fn registry() -> MutexGuard<'static, Option<Registry>> {
    // a panic elsewhere while holding the lock leaves the data usable
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

fn with_registry<T>(f: impl FnOnce(&mut Registry) -> T) -> T {
    let mut guard = registry();
    f(guard.get_or_insert_with(Registry::default))
}

/// The options that keep `sumo` quiet: no line per step, no duration report, no warnings (its
/// errors still go to stderr). Every `sumo` greentime runs gets them.
pub const QUIET_ARGS: [&str; 6] = [
    "--no-step-log",
    "true",
    "--duration-log.disable",
    "true",
    "--no-warnings",
    "true",
];

/// A command for the `sumo` binary `bin` that dies with greentime (see the module docs).
pub fn sumo_command(bin: &Path) -> Command {
    let mut cmd = Command::new(bin);
    die_with_parent(&mut cmd);
    cmd
}

/// Makes the process `cmd` starts receive `SIGKILL` when greentime dies (Linux; elsewhere a
/// no-op: the registry and [`cleanup`] still apply).
pub fn die_with_parent(cmd: &mut Command) {
    #[cfg(target_os = "linux")]
    {
        let parent = std::process::id() as libc::pid_t;
        // SAFETY: the closure runs in the forked child before exec and only makes
        // async-signal-safe system calls (prctl, getppid); it allocates nothing.
        unsafe {
            cmd.pre_exec(move || {
                if libc::prctl(
                    libc::PR_SET_PDEATHSIG,
                    libc::SIGKILL as libc::c_ulong,
                    0,
                    0,
                    0,
                ) != 0
                {
                    return Err(io::Error::last_os_error());
                }
                // greentime died between fork and prctl: the signal will never come
                if libc::getppid() != parent {
                    return Err(io::Error::from_raw_os_error(libc::ESRCH));
                }
                Ok(())
            })
        };
    }
    #[cfg(not(target_os = "linux"))]
    let _ = cmd;
}

#[cfg(target_os = "linux")]
fn pidfd_open(pid: u32) -> Option<OwnedFd> {
    // SAFETY: a plain system call; a non-negative result is a new descriptor we own.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
    (fd >= 0).then(|| unsafe { OwnedFd::from_raw_fd(fd as i32) })
}

#[cfg(not(target_os = "linux"))]
fn pidfd_open(_pid: u32) -> Option<OwnedFd> {
    None
}

/// SIGKILL to a registered child: through its pidfd (never a recycled pid), else by pid.
fn kill_registered(pid: u32, fd: Option<&OwnedFd>) {
    match fd {
        #[cfg(target_os = "linux")]
        Some(fd) => {
            // SAFETY: plain system call on a descriptor we own.
            unsafe {
                libc::syscall(
                    libc::SYS_pidfd_send_signal,
                    fd.as_raw_fd(),
                    libc::SIGKILL,
                    std::ptr::null::<libc::siginfo_t>(),
                    0,
                )
            };
        }
        _ => {
            // SAFETY: plain system call. Without a pidfd the pid is still ours: a registered
            // child is forgotten before it is reaped (see `SumoChild::wait`).
            unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
        }
    }
}

/// Waits until the process behind `fd` has exited (it stays a zombie for its owner to reap),
/// at most until `deadline`.
fn await_exit(fd: &OwnedFd, deadline: Instant) {
    let left = deadline.saturating_duration_since(Instant::now());
    let mut p = libc::pollfd {
        fd: fd.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd.
    unsafe { libc::poll(&mut p, 1, left.as_millis().min(i32::MAX as u128) as i32) };
}

/// A registered child process: killed when dropped unless it was waited for.
pub struct SumoChild {
    child: Child,
    waited: bool,
}

impl SumoChild {
    /// Spawns `cmd` and registers the child, atomically with respect to [`cleanup`].
    pub fn spawn(cmd: &mut Command) -> io::Result<SumoChild> {
        let mut guard = registry();
        let child = cmd.spawn()?;
        let pid = child.id();
        guard
            .get_or_insert_with(Registry::default)
            .children
            .insert(pid, pidfd_open(pid));
        Ok(SumoChild {
            child,
            waited: false,
        })
    }

    /// The child's process id.
    pub fn id(&self) -> u32 {
        self.child.id()
    }

    /// The child, for calls that poll it (`try_wait`).
    pub fn child_mut(&mut self) -> &mut Child {
        &mut self.child
    }

    /// The exit status, if the child has exited (it stays registered until waited for).
    pub fn try_wait(&mut self) -> io::Result<Option<ExitStatus>> {
        self.child.try_wait()
    }

    /// SIGKILL (no-op once it has exited).
    pub fn kill(&mut self) -> io::Result<()> {
        self.child.kill()
    }

    /// Waits for the child to exit and forgets it.
    pub fn wait(&mut self) -> io::Result<ExitStatus> {
        let status = self.child.wait();
        self.forget();
        status
    }

    /// Reads the child's piped stderr to its end, then waits for the child and forgets it
    /// (registered, so killed by [`cleanup`], until it has exited).
    pub fn wait_with_stderr(&mut self) -> io::Result<(ExitStatus, String)> {
        use std::io::Read as _;
        let mut text = Vec::new();
        if let Some(mut err) = self.child.stderr.take() {
            err.read_to_end(&mut text)?;
        }
        let status = self.wait()?;
        Ok((status, String::from_utf8_lossy(&text).into_owned()))
    }

    fn forget(&mut self) {
        self.waited = true;
        let pid = self.child.id();
        with_registry(|r| r.children.remove(&pid));
    }
}

impl Drop for SumoChild {
    fn drop(&mut self) {
        if !self.waited {
            if let Ok(None) = self.child.try_wait() {
                let _ = self.child.kill();
            }
            let _ = self.child.wait();
            self.forget();
        }
    }
}

/// A temporary folder, registered for [`cleanup`] and removed when dropped.
pub struct TempFolder {
    dir: Option<tempfile::TempDir>,
}

impl TempFolder {
    /// A new folder in the system's temporary directory (`TMPDIR`), named `greentime-...`.
    pub fn new() -> io::Result<TempFolder> {
        let mut guard = registry();
        if guard.as_ref().is_some_and(|r| r.closed) {
            // a folder made now would outlive the exit that cleaned up
            return Err(io::Error::other("greentime is exiting"));
        }
        let dir = tempfile::Builder::new().prefix("greentime-").tempdir()?;
        guard
            .get_or_insert_with(Registry::default)
            .dirs
            .push(dir.path().to_path_buf());
        Ok(TempFolder { dir: Some(dir) })
    }

    /// The folder's path.
    pub fn path(&self) -> &Path {
        self.dir.as_ref().expect("present until dropped").path()
    }
}

impl Drop for TempFolder {
    fn drop(&mut self) {
        let mut guard = registry();
        if let Some(dir) = self.dir.take() {
            if let Some(r) = guard.as_mut() {
                r.dirs.retain(|d| d != dir.path());
            }
            drop(dir);
        }
    }
}

/// Kills every registered child, waits (up to 2 s) until they are gone, and removes every
/// registered temporary folder. For the command line's exit paths that skip destructors
/// (signals, a closed stdout); safe to call from any thread, more than once.
pub fn cleanup() {
    let mut guard = registry();
    let r = guard.get_or_insert_with(Registry::default);
    r.closed = true;
    for (&pid, fd) in &r.children {
        kill_registered(pid, fd.as_ref());
    }
    let deadline = Instant::now() + Duration::from_secs(2);
    for fd in r.children.values().flatten() {
        await_exit(fd, deadline);
    }
    if r.children.values().any(Option::is_none) {
        // no pidfds: give SIGKILL a moment before removing the folders they write into
        std::thread::sleep(Duration::from_millis(50));
    }
    for d in r.dirs.drain(..) {
        // the process's other threads run on while this one cleans up: one of them may be
        // writing a file into the folder as it is removed (the removal then finds it not
        // empty), so try again for a moment
        for _ in 0..50 {
            if std::fs::remove_dir_all(&d).is_ok() || !d.exists() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
    // the children stay registered: their owners may still reap them
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_registered_child_dies_and_a_folder_goes_on_cleanup() {
        let dir = TempFolder::new().unwrap();
        let path = dir.path().to_path_buf();
        std::fs::write(path.join("f"), "x").unwrap();
        let mut child = SumoChild::spawn(Command::new("sleep").arg("30")).unwrap();
        cleanup();
        assert!(!path.exists());
        // the process is exiting: a folder made now would be left behind
        let late = TempFolder::new().err().map(|e| e.to_string());
        assert_eq!(late.as_deref(), Some("greentime is exiting"));
        with_registry(|r| r.closed = false);
        let status = child.wait().unwrap();
        assert!(!status.success(), "{status}");
        drop(dir);
        // dropping a folder already removed is fine
    }

    #[test]
    fn a_dropped_child_is_killed() {
        let child = SumoChild::spawn(Command::new("sleep").arg("30")).unwrap();
        let pid = child.id();
        drop(child);
        assert!(
            !Path::new(&format!("/proc/{pid}")).exists() || {
                // a recycled pid would not be a `sleep 30` of ours
                let cmd =
                    std::fs::read_to_string(format!("/proc/{pid}/cmdline")).unwrap_or_default();
                !cmd.contains("sleep")
            }
        );
        assert!(with_registry(|r| !r.children.contains_key(&pid)));
    }
}
