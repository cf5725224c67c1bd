//! Running SUMO and the thread that drives it on one core.
//!
//! The backend pipelines its step commands, so SUMO seldom waits for the client, yet every
//! reply still wakes the client. With the two on different cores each wake-up is a cross-core
//! interrupt and the pair keeps migrating: measured on this 2-core VM, a 24-h day costs SUMO
//! ~3 s more user and system time than with both on one core, where a reply is a direct
//! hand-over (docs/engine.md, "Speed"). The client's own work is small, so one core suffices.

use std::sync::Mutex;

use nix::sched::{CpuSet, sched_getaffinity, sched_setaffinity};
use nix::unistd::{Pid, gettid};

/// How many SUMO runs share each CPU with their client now, so that parallel runs spread out.
static PAIRS_ON_CPU: Mutex<Vec<u32>> = Mutex::new(Vec::new());

/// SUMO and the calling thread pinned to one CPU; dropping it gives the thread its former
/// CPUs back.
#[derive(Debug)]
pub(crate) struct SharedCore {
    cpu: usize,
    thread: Pid,
    previous: CpuSet,
}

impl SharedCore {
    /// Pins the process `sumo_pid` and the calling thread to the allowed CPU that the fewest
    /// other runs share. `None` when only one CPU is allowed (nothing to gain) or the OS
    /// refuses; both then run where the scheduler puts them.
    pub(crate) fn pin(sumo_pid: u32) -> Option<SharedCore> {
        let thread = gettid();
        let previous = sched_getaffinity(thread).ok()?;
        let allowed: Vec<usize> = (0..CpuSet::count())
            .filter(|&c| previous.is_set(c).unwrap_or(false))
            .collect();
        if allowed.len() < 2 {
            return None;
        }
        let mut pairs = PAIRS_ON_CPU.lock().unwrap_or_else(|e| e.into_inner());
        let n = pairs.len().max(CpuSet::count());
        pairs.resize(n, 0);
        let cpu = *allowed.iter().min_by_key(|&&c| pairs[c])?;
        let mut one = CpuSet::new();
        one.set(cpu).ok()?;
        let sumo = Pid::from_raw(i32::try_from(sumo_pid).ok()?);
        sched_setaffinity(sumo, &one).ok()?;
        if sched_setaffinity(thread, &one).is_err() {
            let _ = sched_setaffinity(sumo, &previous);
            return None;
        }
        pairs[cpu] += 1;
        Some(SharedCore {
            cpu,
            thread,
            previous,
        })
    }

    /// The CPU both run on.
    pub(crate) fn cpu(&self) -> usize {
        self.cpu
    }
}

impl Drop for SharedCore {
    fn drop(&mut self) {
        let _ = sched_setaffinity(self.thread, &self.previous);
        let mut pairs = PAIRS_ON_CPU.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(n) = pairs.get_mut(self.cpu) {
            *n = n.saturating_sub(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pins_both_and_restores_the_thread() {
        let before = sched_getaffinity(gettid()).unwrap();
        let allowed = (0..CpuSet::count())
            .filter(|&c| before.is_set(c).unwrap())
            .count();
        let mut child = std::process::Command::new("sleep")
            .arg("5")
            .spawn()
            .unwrap();
        let pinned = SharedCore::pin(child.id());
        if allowed < 2 {
            assert!(pinned.is_none());
        } else {
            let pinned = pinned.unwrap();
            let only = |set: &CpuSet| {
                (0..CpuSet::count())
                    .filter(|&c| set.is_set(c).unwrap())
                    .collect::<Vec<_>>()
            };
            let sumo = Pid::from_raw(child.id() as i32);
            assert_eq!(only(&sched_getaffinity(sumo).unwrap()), vec![pinned.cpu()]);
            assert_eq!(
                only(&sched_getaffinity(gettid()).unwrap()),
                vec![pinned.cpu()]
            );
            // a second run goes to another CPU
            let mut other = std::process::Command::new("sleep")
                .arg("5")
                .spawn()
                .unwrap();
            let second = std::thread::scope(|s| {
                s.spawn(|| SharedCore::pin(other.id()).map(|p| p.cpu()))
                    .join()
                    .unwrap()
            });
            assert_ne!(second, Some(pinned.cpu()));
            let _ = other.kill();
            let _ = other.wait();
            drop(pinned);
            assert_eq!(only(&sched_getaffinity(gettid()).unwrap()), only(&before));
        }
        let _ = child.kill();
        let _ = child.wait();
    }
}
