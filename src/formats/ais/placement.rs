//! A position report placed at its own UTC second (issue 15): the message's time stamp
//! field, 0..=59, is the second of the minute in which the position was taken; the
//! minute is the one of the receive time, choosing among the previous, the same and the
//! next minute the candidate nearest the receive time (a report stamped :59 received at
//! 12:01:02 belongs to 12:00:59). 60..=63 (not available, manual input, dead reckoning,
//! positioning system inoperative) and messages without the field (type 27) keep the
//! receive time. UNIX time: leap seconds are not counted.

use super::TimeFrom;

const SECOND_NS: i128 = 1_000_000_000;
const MINUTE_NS: i128 = 60 * SECOND_NS;

/// The time of a report received at `receive_ns` with time stamp field `second`.
pub(super) fn place(receive_ns: i64, second: Option<u8>) -> (i64, TimeFrom) {
    let Some(second) = second.filter(|s| *s < 60) else {
        return (receive_ns, TimeFrom::ReceiveTime);
    };
    let r = i128::from(receive_ns);
    let in_minute = r.div_euclid(MINUTE_NS) * MINUTE_NS + i128::from(second) * SECOND_NS;
    // Candidates 60 s apart: the nearest is at most 30 s away; on a tie (exactly 30 s
    // either way) the earlier one, as a report is sent before it is received.
    let best = [in_minute - MINUTE_NS, in_minute, in_minute + MINUTE_NS]
        .into_iter()
        .min_by_key(|c| (c - r).abs())
        .unwrap_or(in_minute);
    match i64::try_from(best) {
        Ok(t) => (t, TimeFrom::ReportSecond),
        // Within 30 s of the i64 range's ends: no such receive time comes from a TAG.
        Err(_) => (receive_ns, TimeFrom::ReceiveTime),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2026-06-01T12:00:00Z: 20605 days after 1970-01-01 (see nmea::write's tests).
    const NOON: i64 = (20_605 * 86_400 + 12 * 3600) * 1_000_000_000;
    const S: i64 = 1_000_000_000;

    #[test]
    fn the_nearest_minute_is_chosen() {
        // :59 received at 12:01:02 -> 12:00:59.
        assert_eq!(
            place(NOON + 62 * S, Some(59)),
            (NOON + 59 * S, TimeFrom::ReportSecond)
        );
        // :02 received at 12:00:58.5 -> 12:01:02 (a receive clock a few seconds slow).
        assert_eq!(
            place(NOON + 58 * S + S / 2, Some(2)),
            (NOON + 62 * S, TimeFrom::ReportSecond)
        );
        // :15 received at 12:00:16.25 -> 12:00:15.
        assert_eq!(
            place(NOON + 16 * S + S / 4, Some(15)),
            (NOON + 15 * S, TimeFrom::ReportSecond)
        );
        // :00 received at 12:00:00 exactly.
        assert_eq!(place(NOON, Some(0)), (NOON, TimeFrom::ReportSecond));
        // A tie, 30 s either way: :30 received at 12:01:00 -> 12:00:30.
        assert_eq!(
            place(NOON + 60 * S, Some(30)),
            (NOON + 30 * S, TimeFrom::ReportSecond)
        );
        // Before 1970 (negative times) the minute is still the floor.
        assert_eq!(place(-S, Some(58)), (-2 * S, TimeFrom::ReportSecond));
    }

    #[test]
    fn not_available_seconds_and_type_27_keep_the_receive_time() {
        for second in [Some(60), Some(61), Some(62), Some(63), None] {
            assert_eq!(place(NOON + 7, second), (NOON + 7, TimeFrom::ReceiveTime));
        }
        // i64::MAX is 16.85 s into its minute: :17 lies beyond it.
        assert_eq!(place(i64::MAX, Some(17)), (i64::MAX, TimeFrom::ReceiveTime));
        assert_eq!(place(i64::MAX, Some(16)).1, TimeFrom::ReportSecond);
    }
}
