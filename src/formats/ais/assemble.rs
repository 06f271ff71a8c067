//! Multi-fragment messages put back together. A message of `count` fragments arrives as
//! sentences numbered 1..=count that share a sequential message id and a channel; the
//! group is keyed by (sequence id, channel, count). A group is dropped, and counted
//! incomplete, when a fragment is missing (the next one has another number), a new
//! group with the same key starts, it is older than [`MAX_GROUP_AGE_NS`] of receive time,
//! or [`MAX_PENDING_GROUPS`] others are pending and a new one starts (the oldest goes).
//! Memory is bounded whatever arrives: 64 groups of at most 9 fragments of at most one
//! line each.

use super::sentence::Fragment;

/// Groups pending at once. A receiver sees a few multi-fragment messages (type 5, one
/// per ship every 6 minutes) at a time; 64 covers several receivers interleaved.
pub const MAX_PENDING_GROUPS: usize = 64;
/// The fragments of one message are sent in one burst of slots (< 0.1 s); a group whose
/// next fragment has not come within this much receive time never will.
pub const MAX_GROUP_AGE_NS: i64 = 5_000_000_000;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Key {
    sequence_id: Option<u8>,
    channel: u8,
    count: u8,
}

#[derive(Debug)]
struct Group {
    key: Key,
    /// The number of the fragment expected next.
    next: u8,
    /// The first fragment's receive time (the message's), None when it had none.
    receive_ns: Option<i64>,
    payload: Vec<u8>,
}

/// A message put together from all its fragments.
#[derive(Debug, PartialEq, Eq)]
pub(super) struct Message {
    pub payload: Vec<u8>,
    /// The last fragment's fill bits (the others have none).
    pub fill_bits: u8,
    pub receive_ns: Option<i64>,
}

/// What one fragment did.
#[derive(Debug, PartialEq, Eq)]
pub(super) enum Assembled {
    /// Held until the rest of its message arrives (or dropped with its group since).
    Held,
    Complete(Message),
}

#[derive(Debug, Default)]
pub(super) struct Assembler {
    /// In order of their first fragments.
    groups: Vec<Group>,
}

impl Assembler {
    /// Drops the groups whose first fragment is more than [`MAX_GROUP_AGE_NS`] away
    /// from `now_ns` (either way: a receive clock that jumps back ends them too);
    /// returns how many.
    pub(super) fn expire(&mut self, now_ns: i64) -> u64 {
        let before = self.groups.len();
        self.groups.retain(|g| {
            g.receive_ns
                .is_none_or(|t| now_ns.abs_diff(t) <= MAX_GROUP_AGE_NS as u64)
        });
        (before - self.groups.len()) as u64
    }

    /// Drops every pending group (the end of a log); returns how many.
    pub(super) fn clear(&mut self) -> u64 {
        let n = self.groups.len() as u64;
        self.groups.clear();
        n
    }

    /// A fragment of a message of two or more; `dropped` counts the groups this ends
    /// unfinished.
    pub(super) fn push(
        &mut self,
        f: &Fragment<'_>,
        receive_ns: Option<i64>,
        dropped: &mut u64,
    ) -> Assembled {
        let key = Key {
            sequence_id: f.sequence_id,
            channel: f.channel,
            count: f.count,
        };
        let pending = self.groups.iter().position(|g| g.key == key);
        if f.number == 1 {
            if let Some(i) = pending {
                // The same key again before the last group finished: that one is lost.
                self.groups.remove(i);
                *dropped += 1;
            } else if self.groups.len() >= MAX_PENDING_GROUPS {
                self.groups.remove(0);
                *dropped += 1;
            }
            let mut payload = Vec::with_capacity(f.payload.len() * usize::from(f.count));
            payload.extend_from_slice(f.payload);
            self.groups.push(Group {
                key,
                next: 2,
                receive_ns,
                payload,
            });
            return Assembled::Held;
        }
        let Some(i) = pending.filter(|&i| self.groups[i].next == f.number) else {
            // A fragment missing before this one: the message is lost, this fragment
            // with it. With no group pending, its first fragment was skipped (and
            // counted) already, or its group dropped (and counted), or it came before
            // the log began: not counted again.
            if let Some(i) = pending {
                self.groups.remove(i);
                *dropped += 1;
            }
            return Assembled::Held;
        };
        let group = &mut self.groups[i];
        group.payload.extend_from_slice(f.payload);
        if f.number < f.count {
            group.next += 1;
            return Assembled::Held;
        }
        let group = self.groups.remove(i);
        Assembled::Complete(Message {
            payload: group.payload,
            fill_bits: f.fill_bits,
            receive_ns: group.receive_ns,
        })
    }

    #[cfg(test)]
    pub(super) fn pending(&self) -> usize {
        self.groups.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fragment(count: u8, number: u8, id: u8, channel: u8, payload: &[u8]) -> Fragment<'_> {
        Fragment {
            count,
            number,
            sequence_id: Some(id),
            channel,
            payload,
            fill_bits: if number == count { 2 } else { 0 },
        }
    }

    fn complete(a: Assembled) -> Vec<u8> {
        match a {
            Assembled::Complete(m) => m.payload,
            Assembled::Held => panic!("not complete"),
        }
    }

    #[test]
    fn interleaved_groups_on_two_channels_and_ids() {
        let mut a = Assembler::default();
        let mut dropped = 0;
        let t = Some(0);
        // As in gpsd's sample.aivdm "channel multiplexing": 6/B and 2/A interleaved.
        assert_eq!(
            a.push(&fragment(2, 1, 6, b'B', b"b1"), t, &mut dropped),
            Assembled::Held
        );
        assert_eq!(
            a.push(&fragment(2, 1, 2, b'A', b"a1"), t, &mut dropped),
            Assembled::Held
        );
        assert_eq!(
            complete(a.push(&fragment(2, 2, 2, b'A', b"a2"), t, &mut dropped)),
            b"a1a2"
        );
        assert_eq!(
            complete(a.push(&fragment(2, 2, 6, b'B', b"b2"), t, &mut dropped)),
            b"b1b2"
        );
        // Three fragments, the last one's fill bits and the first one's time.
        a.push(&fragment(3, 1, 0, b'A', b"x"), Some(7), &mut dropped);
        a.push(&fragment(3, 2, 0, b'A', b"y"), Some(8), &mut dropped);
        match a.push(&fragment(3, 3, 0, b'A', b"z"), Some(9), &mut dropped) {
            Assembled::Complete(m) => {
                assert_eq!(
                    m,
                    Message {
                        payload: b"xyz".to_vec(),
                        fill_bits: 2,
                        receive_ns: Some(7)
                    }
                )
            }
            other => panic!("{other:?}"),
        }
        assert_eq!((dropped, a.pending()), (0, 0));
    }

    #[test]
    fn a_missing_fragment_and_a_repeated_first_each_drop_one_group() {
        let mut a = Assembler::default();
        let mut dropped = 0;
        let t = Some(0);
        // 1 of 3, then 3 of 3: fragment 2 is missing.
        a.push(&fragment(3, 1, 1, b'A', b"x"), t, &mut dropped);
        assert_eq!(
            a.push(&fragment(3, 3, 1, b'A', b"z"), t, &mut dropped),
            Assembled::Held
        );
        assert_eq!((dropped, a.pending()), (1, 0));
        // The first fragment twice: the first copy's group is dropped, the second one
        // completes.
        a.push(&fragment(2, 1, 4, b'B', b"old"), t, &mut dropped);
        a.push(&fragment(2, 1, 4, b'B', b"new"), t, &mut dropped);
        assert_eq!(
            complete(a.push(&fragment(2, 2, 4, b'B', b"2"), t, &mut dropped)),
            b"new2"
        );
        assert_eq!(dropped, 2);
        // A second fragment whose first never came: held by nothing, no group dropped.
        assert_eq!(
            a.push(&fragment(2, 2, 5, b'B', b"2"), t, &mut dropped),
            Assembled::Held
        );
        assert_eq!((dropped, a.pending()), (2, 0));
    }

    #[test]
    fn groups_age_out_and_are_bounded() {
        let mut a = Assembler::default();
        let mut dropped = 0;
        a.push(&fragment(2, 1, 1, b'A', b"x"), Some(0), &mut dropped);
        assert_eq!(a.expire(MAX_GROUP_AGE_NS), 0);
        assert_eq!(a.expire(MAX_GROUP_AGE_NS + 1), 1);
        // A clock that jumps back ends it too.
        a.push(&fragment(2, 1, 1, b'A', b"x"), Some(0), &mut dropped);
        assert_eq!(a.expire(-MAX_GROUP_AGE_NS - 1), 1);
        // 64 pending at most: the 65th drops the oldest (id 0 on channel 0).
        for k in 0..=MAX_PENDING_GROUPS as u8 {
            a.push(&fragment(2, 1, k % 10, k / 10, b"x"), Some(0), &mut dropped);
        }
        assert_eq!((dropped, a.pending()), (1, MAX_PENDING_GROUPS));
        assert_eq!(
            a.push(&fragment(2, 2, 0, 0, b"y"), Some(0), &mut dropped),
            Assembled::Held
        );
        assert_eq!(dropped, 1);
        assert_eq!(
            complete(a.push(&fragment(2, 2, 1, 0, b"y"), Some(0), &mut dropped)),
            b"xy"
        );
        assert_eq!(a.clear(), MAX_PENDING_GROUPS as u64 - 1);
    }
}
