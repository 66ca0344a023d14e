//! The real-time loop's tick batches, reused instead of allocated.
//!
//! Each tick's messages go, as one `Arc<Vec<Out>>`, to the publisher and the recorder.
//! Allocating that `Vec` and `Arc` every tick (and the messages' own storage: the
//! wrench frame ids, the waveform arrays) put the allocator on the loop 1000 times a
//! second. Here a ring of batches is reused: a slot whose `Arc` is unique again (both
//! consumers have dropped their clones; the reference count is the return signal, so
//! no channel and no lock is needed) is handed back to the loop with last round's
//! messages still inside, for [`super::engine::Engine::recycle`] to take their storage.
//! A slot still held by a consumer that lags more than [`SLOTS`] ticks is replaced by a
//! new one (counted in [`BatchPool::allocated`]): under a backlog the loop allocates
//! rather than waits.

use std::sync::Arc;

use super::engine::Out;

/// Batches in the ring: 0.25 s at 1 kHz, far more than a healthy consumer lags.
pub const SLOTS: usize = 256;
/// Messages a batch holds without growing (a tick: 4 scalars, a waveform block or
/// two, a diagnostics array).
const CAPACITY: usize = 16;

/// A ring of [`SLOTS`] reusable message batches for the real-time loop (a batch's
/// storage is reused once no consumer holds it).
pub struct BatchPool {
    slots: Vec<Arc<Vec<Out>>>,
    next: usize,
    /// Slots replaced because a consumer still held them.
    pub allocated: u64,
}

impl Default for BatchPool {
    fn default() -> Self {
        BatchPool { slots: (0..SLOTS).map(|_| Arc::new(Vec::with_capacity(CAPACITY))).collect(), next: 0, allocated: 0 }
    }
}

impl BatchPool {
    /// The batch to fill this tick, holding whatever it carried last time round (for
    /// recycling; the caller empties it).
    pub fn current(&mut self) -> &mut Vec<Out> {
        let slot = &mut self.slots[self.next];
        if Arc::get_mut(slot).is_none() {
            *slot = Arc::new(Vec::with_capacity(CAPACITY));
            self.allocated += 1;
        }
        // Unique now (it was, or it was just made): make_mut clones nothing.
        Arc::make_mut(slot)
    }

    /// The filled batch, shared (a reference count, no allocation), and the ring moves
    /// on to the next slot.
    pub fn share(&mut self) -> Arc<Vec<Out>> {
        let b = self.slots[self.next].clone();
        self.next = (self.next + 1) % SLOTS;
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hypoid_messages::diagnostic_msgs::DiagnosticArray;

    #[test]
    fn slots_come_back_with_their_messages_once_consumers_let_go() {
        let mut p = BatchPool::default();
        p.current().push(Out::Diag(DiagnosticArray::default()));
        let held = p.share();
        for _ in 1..SLOTS {
            p.current().clear();
            drop(p.share());
        }
        // Back at slot 0 while a consumer still holds it: a new batch, counted.
        assert!(p.current().is_empty());
        assert_eq!(p.allocated, 1);
        assert_eq!(held.len(), 1);
        drop(p.share());
        for _ in 1..SLOTS {
            p.current().clear();
            drop(p.share());
        }
        // Slot 0 again, free this time: handed back as it was, not replaced.
        p.current().push(Out::Diag(DiagnosticArray::default()));
        drop(p.share());
        for _ in 1..SLOTS {
            drop(p.share());
        }
        assert_eq!(p.current().len(), 1);
        assert_eq!(p.allocated, 1);
    }
}
