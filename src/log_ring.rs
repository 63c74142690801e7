//! A bounded single-producer single-consumer queue of [`TickRecord`]s from
//! the control loop to the log's writer thread: `rtrb`'s wait-free ring
//! buffer, with the waiting around it.
//!
//! A push is a copy of the record into the ring and one load of the
//! consumer's idle flag; a pop is the copy out. Waiting takes no lock: the
//! consumer, when it finds the queue empty, parks with a timeout (the
//! producer unparks it once a batch is waiting). A producer that finds the
//! queue full either drops the record ([`Producer::try_push`]: the control
//! loop never waits) or sleeps in short steps until the consumer has made
//! room ([`Producer::push`]). Neither happens in the steady state of a
//! logger that keeps up.
//! Closing is dropping the producer, failing is dropping the consumer: the
//! other side sees it as `rtrb`'s `is_abandoned`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::Thread;
use std::time::Duration;

use zfd_control::TickRecord;

/// How many waiting records make the producer wake an idle consumer.
const WAKE_BATCH: usize = 64;
/// How long an idle consumer sleeps before looking again.
const IDLE_PARK: Duration = Duration::from_millis(2);
/// How long a producer facing a full queue sleeps before looking again.
const FULL_SLEEP: Duration = Duration::from_micros(200);

/// The control loop's end of the queue.
pub(crate) struct Producer {
    tx: rtrb::Producer<TickRecord>,
    /// The consumer is parked, or about to park, on an empty queue.
    idle: Arc<AtomicBool>,
}

/// What [`Producer::try_push`] did with a record.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Pushed {
    /// In the queue.
    Queued,
    /// Dropped: the queue was full.
    Dropped,
    /// Dropped: the consumer has failed.
    Failed,
}

/// The writer thread's end of the queue.
pub(crate) struct Consumer {
    rx: rtrb::Consumer<TickRecord>,
    idle: Arc<AtomicBool>,
}

/// A queue of `cap` records (at least 2).
pub(crate) fn ring(cap: usize) -> (Producer, Consumer) {
    let (tx, rx) = rtrb::RingBuffer::new(cap.max(2));
    let idle = Arc::new(AtomicBool::new(false));
    (
        Producer {
            tx,
            idle: Arc::clone(&idle),
        },
        Consumer { rx, idle },
    )
}

impl Producer {
    /// Appends `rec`, waiting while the queue is full. Returns `false`
    /// (and drops `rec`) if the consumer has failed.
    pub(crate) fn push(&mut self, rec: &TickRecord, consumer: &Thread) -> bool {
        let cap = self.tx.buffer().capacity();
        if self.tx.is_full() {
            // Full: wait until a quarter is free, so that the wait (and its
            // two context switches) comes once per many records.
            let room = (cap / 4).max(1);
            while self.tx.slots() < room {
                if self.tx.is_abandoned() {
                    return false;
                }
                consumer.unpark();
                std::thread::sleep(FULL_SLEEP);
            }
        }
        if self.tx.push(*rec).is_err() || self.tx.is_abandoned() {
            return false;
        }
        self.wake_if_idle(consumer);
        true
    }

    /// Wakes an idle consumer once a batch is waiting.
    fn wake_if_idle(&mut self, consumer: &Thread) {
        let cap = self.tx.buffer().capacity();
        if self.idle.load(Ordering::Relaxed) && cap - self.tx.slots() >= WAKE_BATCH.min(cap) {
            self.idle.store(false, Ordering::Relaxed);
            consumer.unpark();
        }
    }

    /// Appends `rec` if there is room, else drops it, never waiting:
    /// [`Pushed::Dropped`] then. [`Pushed::Failed`] (and `rec` dropped) if
    /// the consumer has failed.
    pub(crate) fn try_push(&mut self, rec: &TickRecord, consumer: &Thread) -> Pushed {
        if self.tx.is_abandoned() {
            return Pushed::Failed;
        }
        if self.tx.push(*rec).is_err() {
            consumer.unpark();
            return Pushed::Dropped;
        }
        self.wake_if_idle(consumer);
        Pushed::Queued
    }

    /// Whether the consumer has failed (stopped taking records).
    pub(crate) fn failed(&self) -> bool {
        self.tx.is_abandoned()
    }

    /// No more pushes; wakes the consumer to drain the rest.
    pub(crate) fn close(self, consumer: &Thread) {
        drop(self.tx);
        consumer.unpark();
    }
}

impl Consumer {
    /// The next record into `rec`, waiting for one; `false` once the queue
    /// is closed and empty.
    pub(crate) fn pop(&mut self, rec: &mut TickRecord) -> bool {
        loop {
            if let Ok(r) = self.rx.pop() {
                *rec = r;
                return true;
            }
            if self.rx.is_abandoned() {
                // closed after the last push: look once more
                return match self.rx.pop() {
                    Ok(r) => {
                        *rec = r;
                        true
                    }
                    Err(_) => false,
                };
            }
            self.idle.store(true, Ordering::SeqCst);
            if self.rx.is_empty() && !self.rx.is_abandoned() {
                std::thread::park_timeout(IDLE_PARK);
            }
            self.idle.store(false, Ordering::Relaxed);
        }
    }

    /// Stops taking records (after an error): the producer's pushes fail
    /// instead of waiting for room that never comes.
    pub(crate) fn fail(self) {
        drop(self.rx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_record_arrives_in_order() {
        let (mut tx, mut rx) = ring(8);
        let consumer = std::thread::spawn(move || {
            let mut rec = TickRecord::default();
            let mut got = Vec::new();
            while rx.pop(&mut rec) {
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
            assert!(tx.push(&rec, &th));
            if k % 1000 == 0 {
                std::thread::sleep(Duration::from_millis(3)); // let it idle
            }
        }
        tx.close(&th);
        let got = consumer.join().unwrap();
        assert_eq!(got.len(), 10_000);
        for (k, (t, q)) in got.into_iter().enumerate() {
            assert_eq!(t, k as u64);
            assert_eq!(q, k as f64 * 0.5);
        }
    }

    #[test]
    fn try_push_drops_when_full() {
        let (mut tx, rx) = ring(4);
        let me = std::thread::current();
        let rec = TickRecord::default();
        for _ in 0..4 {
            assert_eq!(tx.try_push(&rec, &me), Pushed::Queued);
        }
        assert_eq!(tx.try_push(&rec, &me), Pushed::Dropped);
        rx.fail();
        assert_eq!(tx.try_push(&rec, &me), Pushed::Failed);
    }

    #[test]
    fn a_failed_consumer_does_not_block_the_producer() {
        let (mut tx, rx) = ring(2);
        let me = std::thread::current();
        let rec = TickRecord::default();
        assert!(tx.push(&rec, &me));
        assert!(tx.push(&rec, &me));
        rx.fail();
        assert!(tx.failed());
        assert!(!tx.push(&rec, &me));
    }
}
