//! Running SUMO and the thread that drives it on one core.
//!
//! The backend pipelines its step commands, so SUMO seldom waits for the client, yet every
//! reply still wakes the client. With the two on different cores each wake-up is a cross-core
//! interrupt and the pair keeps migrating; on one core a reply is a direct hand-over. The
//! client's own work is small, so one core suffices.
//!
//! On one core each reply would still wake the client and preempt SUMO, and each command wake
//! SUMO and preempt the client: two context switches a step. Both run under `SCHED_BATCH`
//! while they share the core, which turns off wake-up preemption: SUMO works through the
//! pipelined steps until it waits for a command, then the client reads the replies that have
//! piled up. The measurements are in `docs/engine.md`, "Speed".
//!
//! The pin is per thread: a run stays on the thread that launched it ([`SharedCore`] is not
//! `Send`), and a second run launched from a thread that is already pinned is not pinned (its
//! SUMO gets the thread's former CPUs back instead of the inherited single one).

use std::cell::Cell;
use std::marker::PhantomData;
use std::sync::Mutex;

use nix::sched::{CpuSet, sched_getaffinity, sched_getcpu, sched_setaffinity};
use nix::unistd::{Pid, gettid};

/// How many SUMO runs of this process share each CPU with their client now, so that parallel
/// runs spread out.
static PAIRS_ON_CPU: Mutex<Vec<u32>> = Mutex::new(Vec::new());

thread_local! {
    /// The thread's CPUs before its current pin, while it is pinned.
    static UNPINNED: Cell<Option<CpuSet>> = const { Cell::new(None) };
}

fn cpus(set: &CpuSet) -> Vec<usize> {
    (0..CpuSet::count())
        .filter(|&c| set.is_set(c).unwrap_or(false))
        .collect()
}

/// Sets the scheduling policy of thread or process `pid` (0: the calling thread), priority 0;
/// false if the OS refuses.
fn set_policy(pid: i32, policy: i32) -> bool {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: `param` is a valid sched_param for the duration of the call
    unsafe { libc::sched_setscheduler(pid, policy, &param) == 0 }
}

/// The scheduling policy of thread or process `pid` (0: the calling thread).
fn policy_of(pid: i32) -> i32 {
    // SAFETY: no pointers involved
    unsafe { libc::sched_getscheduler(pid) }
}

/// SUMO and the calling thread pinned to one CPU; dropping it gives the thread its former
/// CPUs and scheduling policy back.
#[derive(Debug)]
pub(crate) struct SharedCore {
    cpu: usize,
    previous: CpuSet,
    /// The thread's policy before, when it was switched to `SCHED_BATCH`.
    previous_policy: Option<i32>,
    /// Bound to the pinned thread.
    _not_send: PhantomData<*const ()>,
}

impl SharedCore {
    /// Pins the process `sumo_pid` and the calling thread to one allowed CPU: the one the
    /// fewest other runs of this process share, preferring the CPU the thread runs on now
    /// (which the scheduler chose, so other processes' runs spread too). `None` when only one
    /// CPU is allowed (nothing to gain), when the thread is already pinned by another run, or
    /// when the OS refuses; both then run where the scheduler puts them.
    pub(crate) fn pin(sumo_pid: u32) -> Option<SharedCore> {
        let sumo = Pid::from_raw(i32::try_from(sumo_pid).ok()?);
        if let Some(unpinned) = UNPINNED.with(Cell::get) {
            // SUMO inherited this thread's single CPU: give it the CPUs the thread had
            let _ = sched_setaffinity(sumo, &unpinned);
            return None;
        }
        let previous = sched_getaffinity(gettid()).ok()?;
        let allowed = cpus(&previous);
        if allowed.len() < 2 {
            return None;
        }
        let here = sched_getcpu().ok();
        let mut pairs = PAIRS_ON_CPU.lock().unwrap_or_else(|e| e.into_inner());
        let n = pairs.len().max(CpuSet::count());
        pairs.resize(n, 0);
        let cpu = *allowed
            .iter()
            .min_by_key(|&&c| (pairs[c], Some(c) != here, c))?;
        let mut one = CpuSet::new();
        one.set(cpu).ok()?;
        sched_setaffinity(sumo, &one).ok()?;
        if sched_setaffinity(gettid(), &one).is_err() {
            let _ = sched_setaffinity(sumo, &previous);
            return None;
        }
        pairs[cpu] += 1;
        UNPINNED.with(|u| u.set(Some(previous)));
        // only from the default policy: a real-time or idle thread keeps what it was given
        let before = policy_of(0);
        let previous_policy = (before == libc::SCHED_OTHER
            && set_policy(sumo.as_raw(), libc::SCHED_BATCH)
            && set_policy(0, libc::SCHED_BATCH))
        .then_some(before);
        Some(SharedCore {
            cpu,
            previous,
            previous_policy,
            _not_send: PhantomData,
        })
    }

    /// The CPU both run on.
    pub(crate) fn cpu(&self) -> usize {
        self.cpu
    }
}

impl Drop for SharedCore {
    fn drop(&mut self) {
        // not `Send`, so this runs on the pinned thread
        let _ = sched_setaffinity(gettid(), &self.previous);
        if let Some(policy) = self.previous_policy {
            set_policy(0, policy);
        }
        UNPINNED.with(|u| u.set(None));
        let mut pairs = PAIRS_ON_CPU.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(n) = pairs.get_mut(self.cpu) {
            *n = n.saturating_sub(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sleeper() -> std::process::Child {
        std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap()
    }

    fn affinity(pid: u32) -> Vec<usize> {
        cpus(&sched_getaffinity(Pid::from_raw(pid as i32)).unwrap())
    }

    #[test]
    fn pins_both_spreads_parallel_runs_and_restores_the_thread() {
        let before = cpus(&sched_getaffinity(gettid()).unwrap());
        // the second run's thread and process exist before the first pin (threads and
        // children inherit their creator's CPUs)
        let (go, wait) = std::sync::mpsc::channel::<()>();
        let (report, result) = std::sync::mpsc::channel();
        let mut other = sleeper();
        let other_pid = other.id();
        let second = std::thread::spawn(move || {
            wait.recv().unwrap();
            let pinned = SharedCore::pin(other_pid);
            report.send(pinned.as_ref().map(SharedCore::cpu)).unwrap();
            // hold the pin until the first run checked
            wait.recv().unwrap();
        });
        let mut child = sleeper();
        let pinned = SharedCore::pin(child.id());
        if before.len() < 2 {
            assert!(pinned.is_none());
        } else {
            let pinned = pinned.expect("two CPUs allowed: SUMO and its thread pinned");
            assert_eq!(affinity(child.id()), vec![pinned.cpu()]);
            assert_eq!(
                cpus(&sched_getaffinity(gettid()).unwrap()),
                vec![pinned.cpu()]
            );
            assert_eq!(policy_of(0), libc::SCHED_BATCH);
            assert_eq!(policy_of(child.id() as i32), libc::SCHED_BATCH);
            go.send(()).unwrap();
            let cpu2 = result
                .recv()
                .unwrap()
                .expect("the second run is pinned too");
            assert_ne!(cpu2, pinned.cpu(), "parallel runs on different CPUs");
            assert_eq!(affinity(other_pid), vec![cpu2]);
            // a run launched from an already pinned thread is not pinned, and its SUMO gets
            // the thread's former CPUs instead of the inherited one
            let mut nested = sleeper();
            assert_eq!(affinity(nested.id()), vec![pinned.cpu()], "inherited");
            assert!(SharedCore::pin(nested.id()).is_none());
            assert_eq!(affinity(nested.id()), before);
            let _ = nested.kill();
            let _ = nested.wait();
            drop(pinned);
            assert_eq!(cpus(&sched_getaffinity(gettid()).unwrap()), before);
            assert_eq!(policy_of(0), libc::SCHED_OTHER);
        }
        let _ = go.send(());
        let _ = go.send(());
        second.join().unwrap();
        for c in [&mut child, &mut other] {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}
