//! Tests of the whole reader: published sample sentences (`samples`), the encoder read
//! back (`round_trip`), and exact counts of what is skipped (`counting`, with the
//! property tests).

mod counting;
mod round_trip;
mod samples;

use super::write::tag_block;
use super::{parse_ais_log, AisLog};

/// 2026-06-01T12:00:00Z in UNIX seconds: 20605 days after 1970-01-01 (see the NMEA
/// writer's tests).
const NOON_S: i64 = 20_605 * 86_400 + 12 * 3600;
const S: i64 = 1_000_000_000;

/// Each sentence with a TAG block for `unix_s`.
fn tagged(unix_s: i64, sentences: &[&str]) -> String {
    let tag = tag_block(unix_s as f64);
    sentences.iter().map(|s| format!("{tag}{s}\n")).collect()
}

fn parse(text: &str) -> AisLog {
    let log = parse_ais_log(text);
    assert_eq!(log.stats.accounted(), log.stats.lines, "{}", log.stats);
    log
}
