//! Real-time scheduling requests (Linux): SCHED_FIFO and memory locking.
#![allow(unsafe_code)]

/// Tries SCHED_FIFO (priority 80) for this thread and `mlockall`; says
/// which it got. Never fails: without privileges the run goes on in the
/// normal scheduler.
pub fn try_realtime() -> (bool, bool) {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: plain syscalls with valid arguments; failure is reported
        // through the return value only.
        let fifo = unsafe {
            let p = libc::sched_param { sched_priority: 80 };
            libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) == 0
        };
        // SAFETY: as above.
        let locked = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) == 0 };
        (fifo, locked)
    }
    #[cfg(not(target_os = "linux"))]
    {
        (false, false)
    }
}
