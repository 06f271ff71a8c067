//! What each method journals so that a restarted daemon resumes its run exactly (the text
//! form is `live::journal`'s): the paper its pairs (the calibration record) and the inputs
//! of its pairing (so that cells still waiting for a bearing at the restart are decided as
//! they would have been); the sine fit the inputs it took and where it refitted. Plain
//! data below both methods.

use serde::{Deserialize, Serialize};

use crate::base::fix::LocalFix;

/// One formed pair: the calibration record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pair {
    pub fix_time_ns: i64,
    pub bearing_time_ns: i64,
    /// k, update periods.
    pub lag_updates: i64,
    pub x_m: f64,
    pub y_m: f64,
    pub xi: f64,
    /// eps used in the reported surface: +1 right of n, -1 left.
    pub side: i8,
}

/// A pair as journaled: its frequency (config order) and lag (grid index).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JournaledPair {
    pub frequency_index: usize,
    pub lag_index: usize,
    pub pair: Pair,
}

/// A step of the paper's run: a pair formed (into the record and its surfaces), or an
/// input of the pairing (re-applied, it rebuilds the bearing buffer and the waiting fixes;
/// the pairs it forms again are those already journaled, and are not added twice).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PaperRecord {
    Pair(JournaledPair),
    /// A fix the order check took.
    Fix(LocalFix),
    /// A bearing of configured frequency `frequency_index` with a finite xi.
    Bearing {
        frequency_index: usize,
        t_ns: i64,
        xi: f64,
    },
}

/// A bearing the sine fit accepted, as it holds it: the peak taken (`xi`, MUSIC's
/// strongest or the one nearest the fit's prediction), the strongest (`strongest_xi`, what
/// the paper's pairing would take), the Cramer-Rao variance and the update's power.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SineBearing {
    pub frequency_index: usize,
    pub t_ns: i64,
    pub xi: f64,
    pub strongest_xi: f64,
    pub var: f64,
    pub power: f64,
}

/// One step of the sine fit's run. Re-applied in order they rebuild its state bit for bit:
/// a refit starts from the previous solution and keeps the memory shifts computed near
/// it, so the refits are part of the state and are journaled where they happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SineRecord {
    Bearing(SineBearing),
    /// A fix the order check took.
    Fix(LocalFix),
    Refit,
}

/// A ship's pass of the traffic estimate (`traffic`), ended: its solution, the
/// sufficient statistic of the pass (its bearings are not kept). Re-applied at a restart,
/// the ended passes are the estimate's memory of the traffic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassRecord {
    pub mmsi: u32,
    /// Its first and last bearing, acquisition-clock ns.
    pub first_ns: i64,
    pub last_ns: i64,
    pub orientation_deg: f64,
    pub sigma_deg: f64,
    pub lag_s: f64,
    pub sigma_lag_s: f64,
    pub slope_deg_per_s: f64,
}

/// One published traffic estimate: the history an operator reads back, not state (a
/// restart rebuilds the estimate from the passes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HistoryRecord {
    /// The newest input's UTC ns.
    pub t_ns: i64,
    pub orientation_deg: f64,
    pub ci95_deg: [f64; 2],
    pub lag_s: f64,
    pub ships_used: u32,
    pub passes: u32,
    /// The passes showed a turn of the array (the estimate is the array's since).
    pub change: bool,
}

/// What the traffic estimate journals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrafficRecord {
    Pass(PassRecord),
    History(HistoryRecord),
}

/// A journal record of any method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JournalRecord {
    Paper(PaperRecord),
    Sine(SineRecord),
    Traffic(TrafficRecord),
}
