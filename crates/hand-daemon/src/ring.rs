//! A lock-free, wait-free, fixed-capacity single-producer/single-consumer queue: the bottom
//! layer the run-time commands ([`crate::runtime`]), the state-record taps
//! ([`crate::state_record`]) and the recorder's taps ([`crate::recording`]) hand items over with.

use std::cell::UnsafeCell;
use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicUsize, Ordering};

/// A lock-free, wait-free, fixed-capacity single-producer/single-consumer queue. Neither side
/// allocates after [`Ring::new`]; items still queued are dropped with the ring.
pub struct Ring<T> {
    slots: Box<[UnsafeCell<MaybeUninit<T>>]>,
    /// Next slot to read (consumer-owned), counted without wrapping.
    head: AtomicUsize,
    /// Next slot to write (producer-owned), counted without wrapping.
    tail: AtomicUsize,
}

// SAFETY: slot `i % cap` is written only by the producer while `tail == i` and `i - head < cap`,
// and read only by the consumer while `head == i < tail`; the Release store of `tail` (`head`)
// publishes the write (the read) to the other side's Acquire load. One producer and one
// consumer at a time (the owners of the two ends) is the caller's contract.
unsafe impl<T: Send> Sync for Ring<T> {}
unsafe impl<T: Send> Send for Ring<T> {}

impl<T> Ring<T> {
    /// An empty ring holding up to `capacity` items.
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        Ring {
            slots: (0..capacity).map(|_| UnsafeCell::new(MaybeUninit::uninit())).collect(),
            head: AtomicUsize::new(0),
            tail: AtomicUsize::new(0),
        }
    }

    /// Queues `item` (producer side); gives it back when the ring is full.
    pub fn push(&self, item: T) -> Result<(), T> {
        let tail = self.tail.load(Ordering::Relaxed);
        let head = self.head.load(Ordering::Acquire);
        if tail - head == self.slots.len() {
            return Err(item);
        }
        // SAFETY: see the impl of Sync: this slot is free and only the producer writes it.
        unsafe { (*self.slots[tail % self.slots.len()].get()).write(item) };
        self.tail.store(tail + 1, Ordering::Release);
        Ok(())
    }

    /// The oldest item (consumer side).
    pub fn pop(&self) -> Option<T> {
        let head = self.head.load(Ordering::Relaxed);
        let tail = self.tail.load(Ordering::Acquire);
        if head == tail {
            return None;
        }
        // SAFETY: the slot was written before `tail` was published; only the consumer reads it.
        let item = unsafe { (*self.slots[head % self.slots.len()].get()).assume_init_read() };
        self.head.store(head + 1, Ordering::Release);
        Some(item)
    }

    /// Items queued now.
    pub fn len(&self) -> usize {
        self.tail.load(Ordering::Acquire) - self.head.load(Ordering::Acquire)
    }

    /// Whether nothing is queued.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl<T> Drop for Ring<T> {
    fn drop(&mut self) {
        while self.pop().is_some() {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn ring_is_fifo_and_bounded() {
        let r = Ring::new(3);
        assert!(r.pop().is_none());
        for i in 0..3 {
            r.push(i).unwrap();
        }
        assert_eq!(r.push(9), Err(9));
        assert_eq!(r.pop(), Some(0));
        r.push(3).unwrap();
        assert_eq!((r.pop(), r.pop(), r.pop(), r.pop()), (Some(1), Some(2), Some(3), None));
    }

    #[test]
    fn ring_across_threads() {
        let r = Arc::new(Ring::new(4));
        let w = {
            let r = r.clone();
            std::thread::spawn(move || {
                for i in 0..100_000u64 {
                    let mut item = Box::new(i);
                    loop {
                        match r.push(item) {
                            Ok(()) => break,
                            Err(back) => {
                                item = back;
                                std::hint::spin_loop();
                            }
                        }
                    }
                }
            })
        };
        let mut next = 0;
        while next < 100_000 {
            if let Some(v) = r.pop() {
                assert_eq!(*v, next);
                next += 1;
            }
        }
        w.join().unwrap();
    }
}
