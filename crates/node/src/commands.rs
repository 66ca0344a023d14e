//! The command queue between the receiver thread and the real-time loop. Each command
//! carries its arrival time, and is released to the first tick due after it arrived:
//! the loop computes a batch of ticks per wake-up (`publish_batch_period`), and a
//! command that came in while the batch's earlier ticks were due must not change them.

use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::Instant;

use super::engine::Input;

/// The receiving end of the command channel, releasing each command to the first
/// tick due after its arrival.
pub struct CommandQueue {
    rx: Receiver<(Instant, Input)>,
    /// The first command not yet due (it arrived after the tick being computed).
    held: Option<(Instant, Input)>,
}

#[derive(Debug, PartialEq)]
/// What [`CommandQueue::next`] found.
pub enum Next {
    /// A command that had arrived by the deadline.
    Command(Input),
    /// Nothing (more) has arrived by the tick's deadline.
    NotYet,
    /// The receiver is gone and everything was taken.
    Closed,
}

impl CommandQueue {
    /// A queue over the channel of (arrival time, command) pairs.
    pub fn new(rx: Receiver<(Instant, Input)>) -> Self {
        CommandQueue { rx, held: None }
    }

    /// The next command that had arrived by `due` (any, if `None`), in arrival order.
    pub fn next(&mut self, due: Option<Instant>) -> Next {
        let next = match self.held.take() {
            Some(h) => h,
            None => match self.rx.try_recv() {
                Ok(h) => h,
                Err(TryRecvError::Empty) => return Next::NotYet,
                Err(TryRecvError::Disconnected) => return Next::Closed,
            },
        };
        if due.is_some_and(|d| next.0 > d) {
            self.held = Some(next);
            return Next::NotYet;
        }
        Next::Command(next.1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_command_goes_to_the_first_tick_due_after_it_arrived() {
        let (tx, rx) = std::sync::mpsc::sync_channel(8);
        let mut q = CommandQueue::new(rx);
        let t0 = Instant::now();
        let ms = |n: u64| t0 + Duration::from_millis(n);
        tx.send((ms(1), Input::Speed(1.0))).unwrap();
        tx.send((ms(2), Input::Torque(2.0))).unwrap();
        tx.send((ms(4), Input::Speed(3.0))).unwrap();
        // The tick due at 2 ms gets both that had arrived by then, in order.
        assert_eq!(q.next(Some(ms(2))), Next::Command(Input::Speed(1.0)));
        assert_eq!(q.next(Some(ms(2))), Next::Command(Input::Torque(2.0)));
        assert_eq!(q.next(Some(ms(2))), Next::NotYet);
        // The one that came at 4 ms waits through the tick due at 3 ms.
        assert_eq!(q.next(Some(ms(3))), Next::NotYet);
        assert_eq!(q.next(Some(ms(4))), Next::Command(Input::Speed(3.0)));
        assert_eq!(q.next(Some(ms(5))), Next::NotYet);
        // Without a deadline (sim time) everything is released; then the end is seen.
        tx.send((ms(9), Input::Clock(7.0))).unwrap();
        drop(tx);
        assert_eq!(q.next(None), Next::Command(Input::Clock(7.0)));
        assert_eq!(q.next(None), Next::Closed);
    }

    #[test]
    fn a_held_command_is_not_lost_when_the_sender_goes() {
        let (tx, rx) = std::sync::mpsc::sync_channel(8);
        let mut q = CommandQueue::new(rx);
        let t0 = Instant::now();
        tx.send((t0 + Duration::from_millis(5), Input::Torque(9.0))).unwrap();
        drop(tx);
        assert_eq!(q.next(Some(t0)), Next::NotYet);
        assert_eq!(q.next(Some(t0 + Duration::from_millis(5))), Next::Command(Input::Torque(9.0)));
        assert_eq!(q.next(Some(t0 + Duration::from_millis(6))), Next::Closed);
    }
}
