//! The plant recorder's outages take their wall clock from each step's own [`StepClock`], so
//! that they are the same whether a step's event comes before the next state's publish (real
//! time) or after it (lockstep settles a step once the next state is out).

use super::{PlantEvent, PlantRecorder, StepClock};
use crate::processes::report::{Outage, PlantTransportReport};
use crate::processes::world::{PlantWorld, SampleSink};
use crate::settings::{Budgets, Mode};
use attitude_closed_loop::actuation::MissAction;
use attitude_closed_loop::world::FaultEdges;
use attitude_closed_loop::{Actuated, PaperWorld, Progress, Stepped};
use attitude_wire::samples::StateSample;
use attitude_wire::statistics::TrackingStats;

const PERIOD_NS: u64 = 1_000_000;
const MISS_LIMIT: u32 = 2;

/// Samples 2 to 5 get no answer: an outage from sample 2, detected at 3, answered at 6.
fn silent(k: u64) -> bool {
    (2..=5).contains(&k)
}

/// The outages of a paced run of samples 0..10, state k published at (k + 1) ms and answered
/// 0.1 ms later unless silent; `after_next`: each step's event is recorded after the next
/// state's publish.
fn outages(after_next: bool) -> Vec<Outage> {
    let log = <PaperWorld as PlantWorld>::Log::open(None, Mode::Realtime, 10).unwrap();
    let counts = PlantTransportReport::new(Mode::Realtime, "test", 0, None);
    let mut recorder = PlantRecorder::<PaperWorld>::new(Budgets::for_period(PERIOD_NS), PERIOD_NS, MISS_LIMIT, counts, None, log, None);
    let published = |k: u64| (k + 1) * PERIOD_NS;
    let publish = |recorder: &mut PlantRecorder<PaperWorld>, k: u64| {
        let state = StateSample { seq: k, t_pub_ns: published(k), ..StateSample::blank() };
        recorder.record(PlantEvent::Published { state, deadline_ns: Some(published(k)) });
    };
    let mut consecutive = 0;
    publish(&mut recorder, 0);
    for k in 0..10 {
        let answered_ns = (!silent(k)).then(|| published(k) + PERIOD_NS / 10);
        consecutive = if silent(k) { consecutive + 1 } else { 0 };
        let action = if silent(k) { MissAction::HoldLast } else { MissAction::Fresh };
        let stepped = Stepped {
            k,
            t: k as f64 * 1e-3,
            refused: None,
            actuated: Actuated { command: [0.0; 3], action },
            reports_refused: 0,
            torque_dropped: false,
            fault_edges: FaultEdges::default(),
            progress: Progress::Continue,
        };
        let clock = StepClock { published_ns: Some(published(k)), answered_ns };
        let event = PlantEvent::Stepped {
            stepped,
            fresh: answered_ns.map(|_| [0.0; 3]),
            silent: silent(k),
            consecutive,
            alive: Some(true),
            tracking: TrackingStats::default(),
            clock,
        };
        if after_next {
            publish(&mut recorder, k + 1);
            recorder.record(event);
        } else {
            recorder.record(event);
            publish(&mut recorder, k + 1);
        }
    }
    recorder.finish(10, 11 * PERIOD_NS, &None, None).counts.outages
}

#[test]
fn an_outage_has_the_same_wall_clock_whichever_comes_first_the_step_or_the_next_publish() {
    let (before, after) = (outages(false), outages(true));
    assert_eq!(before.len(), 1, "{before:?}");
    let o = &before[0];
    // From the first silent state's publish (3 ms after the first state's, at 1 ms) to the
    // fresh torque answering sample 6 (7.1 ms after the first state).
    assert_eq!((o.from_t, o.detected_t, o.resumed_t), (0.002, 0.003, Some(0.006)));
    assert!((o.from_wall_s - 0.002).abs() < 1e-12, "{o:?}");
    assert!((o.wall_s.unwrap() - 0.0041).abs() < 1e-12, "{o:?}");
    assert_eq!(before, after);
}
