//! Per-publisher sequence continuity of the frame stream, and the throttle of repeated
//! warnings: shared by the pipeline (its counters) and the recorder (its chunking).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// A repeated warning is logged at most this often (with the count since the last one).
pub const WARN_EVERY: Duration = Duration::from_secs(10);

/// Logs the first occurrence, then at most every [`WARN_EVERY`] with the count since.
#[derive(Debug, Default, Clone)]
pub struct Throttle {
    last: Option<Instant>,
    since: u64,
}

impl Throttle {
    /// Some(occurrences since the last log, this one included) when it is time to log.
    pub fn hit(&mut self, now: Instant) -> Option<u64> {
        self.since += 1;
        if self
            .last
            .is_some_and(|l| now.duration_since(l) < WARN_EVERY)
        {
            return None;
        }
        self.last = Some(now);
        Some(std::mem::take(&mut self.since))
    }
}

/// What a frame's sequence number says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceEvent {
    InOrder,
    /// Frames lost between this and the publisher's previous frame.
    Gap(u64),
    /// A new publisher, or one whose sequence went back (restarted).
    Restart,
}

/// Per-publisher sequence continuity (publishers keyed by iceoryx2's unique id).
#[derive(Debug, Clone, Default)]
pub struct SequenceTracker {
    /// (publisher id, last sequence), the most recent publisher last; a few are kept.
    publishers: VecDeque<(u128, u64)>,
}

impl SequenceTracker {
    const KEPT: usize = 8;

    pub fn observe(&mut self, publisher: u128, sequence: u64) -> SequenceEvent {
        let known = self.publishers.iter().position(|&(p, _)| p == publisher);
        let current = self.publishers.back().map(|&(p, _)| p);
        let event = match known {
            None if current.is_none() => SequenceEvent::InOrder,
            None => SequenceEvent::Restart,
            Some(i) => {
                let last = self.publishers[i].1;
                if current != Some(publisher) || sequence <= last {
                    SequenceEvent::Restart
                } else if sequence - last > 1 {
                    SequenceEvent::Gap(sequence - last - 1)
                } else {
                    SequenceEvent::InOrder
                }
            }
        };
        if let Some(i) = known {
            self.publishers.remove(i);
        }
        self.publishers.push_back((publisher, sequence));
        if self.publishers.len() > Self::KEPT {
            self.publishers.pop_front();
        }
        event
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequences_count_gaps_and_restarts_per_publisher() {
        let mut t = SequenceTracker::default();
        assert_eq!(t.observe(7, 100), SequenceEvent::InOrder);
        assert_eq!(t.observe(7, 101), SequenceEvent::InOrder);
        assert_eq!(t.observe(7, 105), SequenceEvent::Gap(3));
        // Backwards or repeated: the publisher restarted.
        assert_eq!(t.observe(7, 105), SequenceEvent::Restart);
        assert_eq!(t.observe(7, 0), SequenceEvent::Restart);
        assert_eq!(t.observe(7, 1), SequenceEvent::InOrder);
        // A new publisher id, whatever its sequence.
        assert_eq!(t.observe(9, 2), SequenceEvent::Restart);
        assert_eq!(t.observe(9, 4), SequenceEvent::Gap(1));
        // Back to the first publisher: a switch of stream.
        assert_eq!(t.observe(7, 2), SequenceEvent::Restart);
    }

    #[test]
    fn throttle_logs_first_then_every_ten_seconds_with_counts() {
        let mut t = Throttle::default();
        let t0 = Instant::now();
        assert_eq!(t.hit(t0), Some(1));
        assert_eq!(t.hit(t0 + Duration::from_secs(1)), None);
        assert_eq!(t.hit(t0 + Duration::from_secs(9)), None);
        assert_eq!(t.hit(t0 + Duration::from_secs(10)), Some(3));
        assert_eq!(t.hit(t0 + Duration::from_secs(11)), None);
        assert_eq!(t.hit(t0 + Duration::from_secs(25)), Some(2));
    }
}
