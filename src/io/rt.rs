//! Real-time set-up: memory locking and CPU affinity, with clear errors when not permitted.
//! (The SCHED_FIFO policy is set by the binary: `sched_setscheduler` has no safe wrapper.)

use nix::sched::{sched_setaffinity, CpuSet};
use nix::sys::mman::{mlockall, MlockAllFlags};
use nix::unistd::Pid;

/// Locks all current and future pages in memory.
pub fn lock_memory() -> Result<(), String> {
    mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE).map_err(|e| {
        format!(
            "mlockall failed: {e}{}",
            if matches!(e, nix::errno::Errno::EPERM | nix::errno::Errno::ENOMEM) {
                " (needs root, CAP_IPC_LOCK or LimitMEMLOCK=infinity in the unit file)"
            } else {
                ""
            }
        )
    })
}

/// Pins the calling thread to `cpu`.
pub fn pin_to_cpu(cpu: usize) -> Result<(), String> {
    let mut set = CpuSet::new();
    set.set(cpu)
        .map_err(|e| format!("rt.cpu = {cpu} is not a valid CPU number: {e}"))?;
    sched_setaffinity(Pid::from_raw(0), &set).map_err(|e| {
        format!("sched_setaffinity(cpu {cpu}) failed: {e} (is the CPU online and allowed?)")
    })
}
