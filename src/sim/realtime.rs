//! Pacing a run to the wall clock (absolute deadlines, sleep then spin) and
//! the jitter statistics it gathers on the way.

use std::time::{Duration, Instant};

use serde::Serialize;

/// Jitter statistics of a real-time run \[us\].
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct JitterStats {
    /// Per-tick compute time percentiles \[us\]: p50, p99, p99.9, max.
    pub compute_us: [f64; 4],
    /// Wake-up lateness against the absolute deadline \[us\]: p50, p99, p99.9, max.
    pub period_jitter_us: [f64; 4],
    /// Histogram of wake-up lateness: upper bin edges \[us\] and counts.
    pub jitter_histogram: Vec<(f64, u64)>,
    /// Whether SCHED_FIFO was granted.
    pub sched_fifo: bool,
    /// Whether memory locking succeeded.
    pub memory_locked: bool,
    /// Why SCHED_FIFO was refused (errno, limit) and how to grant it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sched_fifo_refused: Option<String>,
    /// Why memory locking was refused (errno, limit) and how to grant it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub memory_lock_refused: Option<String>,
}

/// Histogram with log-spaced bins from 0.1 us to 100 ms (no allocation per sample).
struct Histogram {
    counts: [u64; 64],
    max: f64,
}

impl Histogram {
    const LO: f64 = 0.1;
    const PER_DECADE: f64 = 10.0;

    fn new() -> Self {
        Self {
            counts: [0; 64],
            max: 0.0,
        }
    }

    fn bin(us: f64) -> usize {
        if us <= Self::LO {
            0
        } else {
            (((us / Self::LO).log10() * Self::PER_DECADE).ceil() as usize).min(63)
        }
    }

    fn edge(b: usize) -> f64 {
        Self::LO * 10f64.powf(b as f64 / Self::PER_DECADE)
    }

    fn add(&mut self, us: f64) {
        self.counts[Self::bin(us.max(0.0))] += 1;
        self.max = self.max.max(us);
    }

    fn quantile(&self, p: f64) -> f64 {
        let total: u64 = self.counts.iter().sum();
        let target = (p * total as f64).ceil() as u64;
        let mut acc = 0;
        for (b, &c) in self.counts.iter().enumerate() {
            acc += c;
            if acc >= target.max(1) {
                return Self::edge(b).min(self.max);
            }
        }
        self.max
    }

    fn stats(&self) -> [f64; 4] {
        [
            self.quantile(0.5),
            self.quantile(0.99),
            self.quantile(0.999),
            self.max,
        ]
    }
}

/// Pacing to the wall clock: absolute deadlines, sleep then spin.
pub(super) struct Realtime {
    start: Instant,
    compute: Histogram,
    jitter: Histogram,
    pub(super) misses: u64,
    fifo: crate::rt::Grant,
    locked: crate::rt::Grant,
}

impl Realtime {
    pub(super) fn start() -> Self {
        let (fifo, locked) = crate::rt::try_realtime();
        Self {
            start: Instant::now(),
            compute: Histogram::new(),
            jitter: Histogram::new(),
            misses: 0,
            fifo,
            locked,
        }
    }

    pub(super) fn wait(&mut self, k: u64, dt: f64) {
        let deadline = self.start + Duration::from_secs_f64(k as f64 * dt);
        let now = Instant::now();
        if deadline > now {
            let left = deadline - now;
            if left > Duration::from_micros(80) {
                std::thread::sleep(left - Duration::from_micros(60));
            }
            while Instant::now() < deadline {
                std::hint::spin_loop();
            }
        }
        let late = Instant::now().saturating_duration_since(deadline);
        self.jitter.add(late.as_secs_f64() * 1e6);
    }

    pub(super) fn done(&mut self, k: u64, dt: f64, t0: Instant) {
        let end = Instant::now();
        self.compute.add((end - t0).as_secs_f64() * 1e6);
        let next = self.start + Duration::from_secs_f64((k + 1) as f64 * dt);
        if end > next {
            self.misses += 1;
        }
    }

    pub(super) fn finish(self) -> JitterStats {
        let hist = self
            .jitter
            .counts
            .iter()
            .enumerate()
            .filter(|(_, &c)| c > 0)
            .map(|(b, &c)| (Histogram::edge(b), c))
            .collect();
        JitterStats {
            compute_us: self.compute.stats(),
            period_jitter_us: self.jitter.stats(),
            jitter_histogram: hist,
            sched_fifo: self.fifo.is_ok(),
            memory_locked: self.locked.is_ok(),
            sched_fifo_refused: self.fifo.err(),
            memory_lock_refused: self.locked.err(),
        }
    }
}
