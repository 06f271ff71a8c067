//! The driver with its sink: the order outputs leave in, and the refinement option.

use super::{Pipeline, PipelineOptions, Refine, Sink};
use crate::bearing::Bearing;
use crate::config::{Config, Method};
use crate::orientation::{Estimate, JournalRecord, PaperRecord, SineRecord};
use crate::simulate::Scenario;
use crate::sources::drive;
use crate::sources::generated::GeneratedSource;

/// Every output in order: 'b' bearing, 'j' journal records, 'e' estimate.
#[derive(Default)]
struct Log {
    order: String,
    /// Journaled inputs of the estimate: the paper's pairs, the sine fit's bearings.
    inputs: usize,
    sequences: Vec<u64>,
    last: Option<Estimate>,
}

impl Sink for Log {
    fn bearing(&mut self, _i: u32, _b: &Bearing) {
        self.order.push('b');
    }
    fn estimate(&mut self, e: &Estimate, _t: i64, sequence: u64) {
        self.order.push('e');
        self.sequences.push(sequence);
        self.last = Some(e.clone());
    }
    fn journal(&mut self, records: &[JournalRecord]) {
        self.order.push('j');
        self.inputs += records
            .iter()
            .filter(|r| {
                matches!(
                    r,
                    JournalRecord::Paper(PaperRecord::Pair(_))
                        | JournalRecord::Sine(SineRecord::Bearing(_))
                )
            })
            .count();
    }
}

/// 40 s of the default run (a ship passing the array), simulated once.
fn run(method: Method, options: PipelineOptions) -> (Log, Pipeline) {
    let mut config = Config::default();
    config.orientation.method = method;
    let scenario = Scenario {
        duration_s: 40.0,
        ..Scenario::default()
    };
    let mut source = GeneratedSource::new(&config, &scenario, 40.0, 40.0).unwrap();
    let mut pipeline = Pipeline::new(&config, options).unwrap();
    let mut log = Log::default();
    let Ok(_) = drive(&mut source, &mut pipeline, &mut log, &mut |_, _| {});
    (log, pipeline)
}

#[test]
fn journaled_inputs_precede_the_estimate_they_refine_and_bearings_come_first() {
    for method in [Method::Sine, Method::Paper] {
        journaled_inputs_precede_the_estimate(method);
    }
}

fn journaled_inputs_precede_the_estimate(method: Method) {
    let (log, pipeline) = run(
        method,
        PipelineOptions {
            journal: true,
            refine: Refine::AfterNewPairs,
        },
    );
    let c = pipeline.counts();
    // 40 s of 2 s updates, three frequencies: 20 x 3 bearings, all out.
    assert_eq!(c.bearings, 60);
    assert_eq!(log.order.matches('b').count(), 60);
    // Every input of the estimate went to the journal, each estimate just after the
    // inputs it refines (the first refinements, before two inputs a frequency, have no
    // estimate).
    assert_eq!(log.inputs as u64, c.pairs, "{method:?}");
    assert!(c.pairs > 0);
    assert!(
        !log.order.contains("be") && !log.order.contains("ee"),
        "{}",
        log.order
    );
    assert!(log.order.contains('e'));
    // A bearing leaves before any estimate (fixes may be journaled before both).
    assert!(log.order.find('b') < log.order.find('e'), "{}", log.order);
    // Estimates are numbered 1, 2, 3, ...
    let n = log.sequences.len() as u64;
    assert_eq!(log.sequences, (1..=n).collect::<Vec<_>>());
    // No frame or fix was refused on a clean run.
    assert_eq!((c.frames_rejected(), c.fixes_rejected()), (0, 0));
}

/// The paper's estimate is a function of the pairs alone, so refining once at the end
/// gives the daemon's last estimate to the bit. (The sine fit's refit starts from the
/// previous one: refined at the end it may differ slightly; on this run by 0.07 deg.)
#[test]
fn refining_at_the_end_gives_the_last_estimate_of_refining_after_new_pairs() {
    let (every, _) = run(Method::Paper, PipelineOptions::default());
    let (at_end, pipeline) = run(
        Method::Paper,
        PipelineOptions {
            refine: Refine::AtEnd,
            journal: false,
        },
    );
    assert!(every.sequences.len() > 1);
    assert_eq!(at_end.sequences, vec![1]);
    // Nothing journaled without the option.
    assert_eq!((at_end.inputs, at_end.order.contains('j')), (0, false));
    // The same state at the end, refined once or many times.
    assert_eq!(at_end.last, every.last);
    assert_eq!(pipeline.estimate(), at_end.last.as_ref());
}
