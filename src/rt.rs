//! Real-time scheduling requests (Linux): SCHED_FIFO and memory locking,
//! why they were refused and how to grant them; and the jitter histogram's
//! rows as the CLI prints them.
#![allow(unsafe_code)]

/// The SCHED_FIFO priority requested for the loop's thread (1..=99).
pub const FIFO_PRIORITY: i32 = 80;

/// What the real-time requests got: `Ok(())`, or why it was refused and how
/// to grant it (one line, for the user).
pub type Grant = Result<(), String>;

/// Tries SCHED_FIFO ([`FIFO_PRIORITY`]) for this thread and `mlockall`;
/// says which it got and, for a refusal, why (the errno and the limit
/// concerned) and how to grant it. Never fails: without privileges the run
/// goes on in the normal scheduler.
pub fn try_realtime() -> (Grant, Grant) {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: plain syscalls with valid arguments; failure is reported
        // through the return value and errno only.
        let fifo = unsafe {
            let p = libc::sched_param {
                sched_priority: FIFO_PRIORITY,
            };
            libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) == 0
        };
        let fifo = if fifo {
            Ok(())
        } else {
            let e = std::io::Error::last_os_error();
            Err(fifo_refusal(&e, rlimit(false), &exe()))
        };
        // SAFETY: as above.
        let locked = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) == 0 };
        let locked = if locked {
            Ok(())
        } else {
            let e = std::io::Error::last_os_error();
            Err(mlock_refusal(&e, rlimit(true), &exe()))
        };
        (fifo, locked)
    }
    #[cfg(not(target_os = "linux"))]
    {
        let no = || Err("not available: zfd requests real-time scheduling on Linux only".into());
        (no(), no())
    }
}

/// A resource limit: soft and hard, `None` for unlimited.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limit {
    /// Soft limit (the one enforced; a user may raise it up to the hard one).
    pub soft: Option<u64>,
    /// Hard limit.
    pub hard: Option<u64>,
}

/// `RLIMIT_MEMLOCK` (`memlock`) or `RLIMIT_RTPRIO`.
#[cfg(target_os = "linux")]
fn rlimit(memlock: bool) -> Option<Limit> {
    let resource = if memlock {
        libc::RLIMIT_MEMLOCK
    } else {
        libc::RLIMIT_RTPRIO
    };
    let mut r = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes the struct we own; the resource is valid.
    if unsafe { libc::getrlimit(resource, &mut r) } != 0 {
        return None;
    }
    let v = |x: libc::rlim_t| (x != libc::RLIM_INFINITY).then_some(x);
    Some(Limit {
        soft: v(r.rlim_cur),
        hard: v(r.rlim_max),
    })
}

/// This program's path, for the `setcap` hint.
#[cfg(target_os = "linux")]
fn exe() -> String {
    std::env::current_exe()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|_| "path/to/zfd".into())
}

fn show(limit: Option<u64>) -> String {
    limit.map_or_else(|| "unlimited".into(), |v| v.to_string())
}

fn limits(l: Option<Limit>) -> String {
    match l {
        Some(l) => format!("soft {}, hard {}", show(l.soft), show(l.hard)),
        None => "unknown".into(),
    }
}

fn errno_name(e: &std::io::Error) -> &'static str {
    match e.raw_os_error() {
        Some(libc::EPERM) => "EPERM",
        Some(libc::ENOMEM) => "ENOMEM",
        Some(libc::EAGAIN) => "EAGAIN",
        Some(libc::EINVAL) => "EINVAL",
        _ => "error",
    }
}

/// Why `sched_setscheduler(SCHED_FIFO, FIFO_PRIORITY)` failed with `e`,
/// given `RLIMIT_RTPRIO`, and how to grant it (`exe`: the program's path).
#[cfg_attr(not(target_os = "linux"), allow(dead_code))]
pub fn fifo_refusal(e: &std::io::Error, rtprio: Option<Limit>, exe: &str) -> String {
    let grant = format!(
        "grant it with `ulimit -r {FIFO_PRIORITY}` in the shell that runs zfd (up to the hard \
         limit; raise that with a line `<user> - rtprio {FIFO_PRIORITY}` in \
         /etc/security/limits.conf and a new login), or `sudo setcap cap_sys_nice+ep {exe}`"
    );
    let p = FIFO_PRIORITY as u64;
    match e.raw_os_error() {
        Some(libc::EPERM) if rtprio.and_then(|l| l.soft).is_some_and(|s| s < p) => format!(
            "EPERM: without CAP_SYS_NICE, priority {p} needs an RLIMIT_RTPRIO of at least \
             {p} (it is {}); {grant}",
            limits(rtprio)
        ),
        Some(libc::EPERM) => format!(
            "EPERM although RLIMIT_RTPRIO allows it ({}): a container or cgroup without a \
             real-time budget (cpu.rt_runtime_us) or a missing CAP_SYS_NICE refuses it; \
             run with CAP_SYS_NICE (e.g. `docker run --cap-add SYS_NICE`, \
             `sudo setcap cap_sys_nice+ep {exe}`)",
            limits(rtprio)
        ),
        _ => format!("{} ({e}); {grant}", errno_name(e)),
    }
}

/// Why `mlockall(MCL_CURRENT | MCL_FUTURE)` failed with `e`, given
/// `RLIMIT_MEMLOCK` \[bytes\], and how to grant it (`exe`: the program's path).
#[cfg_attr(not(target_os = "linux"), allow(dead_code))]
pub fn mlock_refusal(e: &std::io::Error, memlock: Option<Limit>, exe: &str) -> String {
    let grant = format!(
        "grant it with `ulimit -l unlimited` in the shell that runs zfd (up to the hard \
         limit; raise that with a line `<user> - memlock unlimited` in \
         /etc/security/limits.conf and a new login), or `sudo setcap cap_ipc_lock+ep {exe}`"
    );
    let why = match e.raw_os_error() {
        Some(libc::ENOMEM) | Some(libc::EAGAIN) => {
            "the process's memory is more than RLIMIT_MEMLOCK allows without CAP_IPC_LOCK"
        }
        Some(libc::EPERM) => "without CAP_IPC_LOCK, RLIMIT_MEMLOCK is 0",
        _ => "mlockall failed",
    };
    format!(
        "{} ({why}; RLIMIT_MEMLOCK {} bytes); {grant}",
        errno_name(e),
        limits(memlock)
    )
}

/// The upper edges of the printed histogram's bins: half decades from 0.1 us
/// (0.1, 0.316, 1, 3.16, 10, ... us), `k`-th edge `0.1 10^(k/2)`.
fn display_edge(k: usize) -> f64 {
    0.1 * 10f64.powf(k as f64 / 2.0)
}

/// An edge \[us\] as printed: three significant digits below 100 us, whole
/// microseconds above (0.1, 0.316, 1, 3.16, 31.6, 316, 3162).
fn format_us(us: f64) -> String {
    if us >= 100.0 {
        format!("{us:.0}")
    } else {
        let digits = (2 - us.log10().floor() as i32).max(0) as usize;
        let s = format!("{us:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

/// The jitter histogram as printed: `hist` (upper bin edges \[us\] and counts,
/// as [`crate::JitterStats::jitter_histogram`]; any log-spaced histogram
/// whose edges include the half decades from 0.1 us) merged into
/// half-decade bins, from the first to the last non-empty one, each with a
/// distinct label (`<= 0.1 us`, `0.1 .. 0.316 us`, ...). `max_us` is the
/// largest sample: a last bin that holds larger values than its edge (the
/// fine histogram's top bin takes everything above its range) reads
/// `> lower us`.
pub fn jitter_rows(hist: &[(f64, u64)], max_us: f64) -> Vec<(String, u64)> {
    let mut counts: Vec<u64> = Vec::new();
    for &(edge, c) in hist {
        // the smallest half-decade edge at or above this bin's (1e-9:
        // the fine edges are computed in floating point)
        let mut k = 0;
        while display_edge(k) < edge * (1.0 - 1e-9) {
            k += 1;
        }
        if counts.len() <= k {
            counts.resize(k + 1, 0);
        }
        counts[k] += c;
    }
    let Some(first) = counts.iter().position(|&c| c > 0) else {
        return Vec::new();
    };
    let last = counts.iter().rposition(|&c| c > 0).unwrap_or(first);
    (first..=last)
        .map(|k| {
            let hi = display_edge(k);
            let label = if k == 0 {
                format!("<= {} us", format_us(hi))
            } else if k == last && max_us > hi * (1.0 + 1e-9) {
                format!("> {} us", format_us(display_edge(k - 1)))
            } else {
                format!("{} .. {} us", format_us(display_edge(k - 1)), format_us(hi))
            };
            (label, counts[k])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fine histogram of the loop: 10 log bins a decade from 0.1 us.
    fn fine_edge(b: usize) -> f64 {
        0.1 * 10f64.powf(b as f64 / 10.0)
    }

    #[test]
    fn edges_print_distinct_and_short() {
        let labels: Vec<String> = (0..12).map(|k| format_us(display_edge(k))).collect();
        assert_eq!(
            labels,
            [
                "0.1", "0.316", "1", "3.16", "10", "31.6", "100", "316", "1000", "3162", "10000",
                "31623"
            ]
        );
    }

    #[test]
    fn fine_bins_merge_into_half_decades_with_distinct_labels() {
        // 36 fine bins from 0.1 us to ~400 us, 1 sample each, 5 in the first
        let mut hist: Vec<(f64, u64)> = (0..36).map(|b| (fine_edge(b), 1)).collect();
        hist[0].1 = 5;
        let rows = jitter_rows(&hist, fine_edge(35));
        let labels: Vec<&str> = rows.iter().map(|(l, _)| l.as_str()).collect();
        assert_eq!(
            labels,
            [
                "<= 0.1 us",
                "0.1 .. 0.316 us",
                "0.316 .. 1 us",
                "1 .. 3.16 us",
                "3.16 .. 10 us",
                "10 .. 31.6 us",
                "31.6 .. 100 us",
                "100 .. 316 us"
            ]
        );
        let counts: Vec<u64> = rows.iter().map(|r| r.1).collect();
        // bin b goes to half decade ceil(b / 5): 5 fine bins each
        assert_eq!(counts, [5; 8]);
        assert_eq!(
            counts.iter().sum::<u64>(),
            hist.iter().map(|h| h.1).sum::<u64>()
        );
        let mut distinct = labels.clone();
        distinct.dedup();
        assert_eq!(distinct.len(), labels.len());
    }

    #[test]
    fn empty_bins_inside_stay_and_the_overflow_bin_says_so() {
        // samples at 2 us and in the fine top bin (capped at ~0.2 s, max 0.5 s)
        let hist = [(fine_edge(13), 7), (fine_edge(63), 1)];
        let rows = jitter_rows(&hist, 5e5);
        assert_eq!(rows.first().unwrap(), &("1 .. 3.16 us".to_string(), 7));
        assert_eq!(rows.last().unwrap(), &("> 100000 us".to_string(), 1));
        assert_eq!(rows.len(), 11);
        assert!(rows[1..10].iter().all(|r| r.1 == 0));
        assert!(jitter_rows(&[], 0.0).is_empty());
    }

    #[test]
    fn refusals_say_why_and_how() {
        let eperm = std::io::Error::from_raw_os_error(libc::EPERM);
        let zero = Some(Limit {
            soft: Some(0),
            hard: Some(0),
        });
        let m = fifo_refusal(&eperm, zero, "/x/zfd");
        for part in [
            "EPERM",
            "RLIMIT_RTPRIO",
            "soft 0, hard 0",
            "ulimit -r 80",
            "limits.conf",
            "setcap cap_sys_nice+ep /x/zfd",
        ] {
            assert!(m.contains(part), "{part}: {m}");
        }
        let high = Some(Limit {
            soft: None,
            hard: None,
        });
        let m = fifo_refusal(&eperm, high, "/x/zfd");
        assert!(m.contains("unlimited") && m.contains("CAP_SYS_NICE"), "{m}");
        let enomem = std::io::Error::from_raw_os_error(libc::ENOMEM);
        let small = Some(Limit {
            soft: Some(8_388_608),
            hard: Some(8_388_608),
        });
        let m = mlock_refusal(&enomem, small, "/x/zfd");
        for part in [
            "ENOMEM",
            "RLIMIT_MEMLOCK soft 8388608, hard 8388608 bytes",
            "ulimit -l unlimited",
            "memlock",
            "setcap cap_ipc_lock+ep /x/zfd",
        ] {
            assert!(m.contains(part), "{part}: {m}");
        }
        assert!(mlock_refusal(&eperm, zero, "z").contains("EPERM (without CAP_IPC_LOCK"));
    }
}
