//! A bounded single-producer single-consumer queue of [`TickRecord`]s from
//! the control loop to the log's writer thread.
//!
//! The slots are plain atomics (each record as [`RECORD_WORDS`] words), so
//! the queue needs no `unsafe` and no lock: a push is a copy of the record,
//! one `Release` store of the head and one load of the consumer's idle flag;
//! a pop is the reverse. Waiting uses no lock either: the consumer, when it
//! finds the queue empty, parks with a timeout (the producer unparks it once
//! a batch is waiting); the producer, when it finds the queue full, sleeps
//! in short steps until the consumer has made room. Neither happens in the
//! steady state of a logger that keeps up.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::Thread;
use std::time::Duration;

use zfd_control::{TickRecord, RECORD_WORDS};

/// A value on its own cache lines (no false sharing between the producer's
/// and the consumer's counters).
#[repr(align(128))]
struct Padded<T>(T);

/// The queue. Exactly one thread pushes and one pops.
pub(crate) struct Ring {
    words: Box<[AtomicU64]>,
    /// Number of slots, a power of two.
    cap: u64,
    /// Records pushed so far (written by the producer).
    head: Padded<AtomicU64>,
    /// Records popped so far (written by the consumer).
    tail: Padded<AtomicU64>,
    /// The consumer is parked, or about to park, on an empty queue.
    idle: Padded<AtomicBool>,
    /// The producer will push no more.
    closed: AtomicBool,
    /// The consumer has stopped (an error); pushes would never drain.
    failed: AtomicBool,
}

/// How many waiting records make the producer wake an idle consumer.
const WAKE_BATCH: u64 = 64;
/// How long an idle consumer sleeps before looking again.
const IDLE_PARK: Duration = Duration::from_millis(2);
/// How long a producer facing a full queue sleeps before looking again.
const FULL_SLEEP: Duration = Duration::from_micros(200);

impl Ring {
    /// A queue of at least `cap` records (rounded up to a power of two).
    pub(crate) fn new(cap: usize) -> Self {
        let cap = cap.max(2).next_power_of_two();
        Self {
            words: (0..cap * RECORD_WORDS).map(|_| AtomicU64::new(0)).collect(),
            cap: cap as u64,
            head: Padded(AtomicU64::new(0)),
            tail: Padded(AtomicU64::new(0)),
            idle: Padded(AtomicBool::new(false)),
            closed: AtomicBool::new(false),
            failed: AtomicBool::new(false),
        }
    }

    fn slot(&self, index: u64) -> &[AtomicU64] {
        let i = (index & (self.cap - 1)) as usize * RECORD_WORDS;
        &self.words[i..i + RECORD_WORDS]
    }

    /// Producer: appends `rec`, waiting while the queue is full. Returns
    /// `false` (and drops `rec`) if the consumer has failed.
    pub(crate) fn push(&self, rec: &TickRecord, consumer: &Thread) -> bool {
        let head = self.head.0.load(Ordering::Relaxed);
        if head - self.tail.0.load(Ordering::Acquire) >= self.cap {
            // Full: wait until a quarter is free, so that the wait (and its
            // two context switches) comes once per many records.
            let resume = self.cap - (self.cap / 4).max(1);
            while head - self.tail.0.load(Ordering::Acquire) > resume {
                if self.failed.load(Ordering::Acquire) {
                    return false;
                }
                consumer.unpark();
                std::thread::sleep(FULL_SLEEP);
            }
        }
        let slot = self.slot(head);
        rec.store_words(|i, x| slot[i].store(x, Ordering::Relaxed));
        self.head.0.store(head + 1, Ordering::Release);
        if self.idle.0.load(Ordering::Relaxed)
            && head + 1 - self.tail.0.load(Ordering::Relaxed) >= WAKE_BATCH
        {
            self.idle.0.store(false, Ordering::Relaxed);
            consumer.unpark();
        }
        true
    }

    /// Producer: no more pushes; wakes the consumer to drain the rest.
    pub(crate) fn close(&self, consumer: &Thread) {
        self.closed.store(true, Ordering::Release);
        consumer.unpark();
    }

    /// Whether the consumer has failed.
    pub(crate) fn failed(&self) -> bool {
        self.failed.load(Ordering::Acquire)
    }

    /// Consumer: marks the queue as no longer drained (after an error).
    pub(crate) fn fail(&self) {
        self.failed.store(true, Ordering::Release);
    }

    /// Consumer: the next record into `rec`, waiting for one; `false` once
    /// the queue is closed and empty.
    pub(crate) fn pop(&self, rec: &mut TickRecord) -> bool {
        let tail = self.tail.0.load(Ordering::Relaxed);
        loop {
            if self.head.0.load(Ordering::Acquire) != tail {
                break;
            }
            if self.closed.load(Ordering::Acquire) {
                // `closed` is set after the last push: look once more.
                if self.head.0.load(Ordering::Acquire) != tail {
                    break;
                }
                return false;
            }
            self.idle.0.store(true, Ordering::SeqCst);
            if self.head.0.load(Ordering::SeqCst) == tail && !self.closed.load(Ordering::Acquire) {
                std::thread::park_timeout(IDLE_PARK);
            }
            self.idle.0.store(false, Ordering::Relaxed);
        }
        let slot = self.slot(tail);
        rec.load_words(|i| slot[i].load(Ordering::Relaxed));
        self.tail.0.store(tail + 1, Ordering::Release);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn every_record_arrives_in_order() {
        let ring = Arc::new(Ring::new(8));
        let r2 = Arc::clone(&ring);
        let consumer = std::thread::spawn(move || {
            let mut rec = TickRecord::default();
            let mut got = Vec::new();
            while r2.pop(&mut rec) {
                got.push((rec.tick, rec.q[3]));
            }
            got
        });
        let th = consumer.thread().clone();
        for k in 0..10_000u64 {
            let mut rec = TickRecord {
                tick: k,
                ..Default::default()
            };
            rec.q[3] = k as f64 * 0.5;
            assert!(ring.push(&rec, &th));
            if k % 1000 == 0 {
                std::thread::sleep(Duration::from_millis(3)); // let it idle
            }
        }
        ring.close(&th);
        let got = consumer.join().unwrap();
        assert_eq!(got.len(), 10_000);
        for (k, (t, q)) in got.into_iter().enumerate() {
            assert_eq!(t, k as u64);
            assert_eq!(q, k as f64 * 0.5);
        }
    }

    #[test]
    fn a_failed_consumer_does_not_block_the_producer() {
        let ring = Ring::new(2);
        let me = std::thread::current();
        let rec = TickRecord::default();
        assert!(ring.push(&rec, &me));
        assert!(ring.push(&rec, &me));
        ring.fail();
        assert!(!ring.push(&rec, &me));
    }
}
