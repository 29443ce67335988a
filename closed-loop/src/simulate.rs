//! The closed loop run in this process: a plant side and a controller of one world, sample by
//! sample, in the order the two processes keep.

use crate::exit::RunEnd;
use crate::paper::{ControllerSide, PaperWorld, RunReport};
use crate::plant_side::{PlantSide, Progress, SteppedOf};
use crate::sim_config::{SimConfig, SimConfigError};
use crate::world::{Answer, Control, Delivery, World};
use std::io;

/// Why an in-process simulation stopped with an error.
#[derive(Debug)]
pub enum SimulateError<E = SimConfigError> {
    /// The configuration was refused.
    Config(E),
    /// Writing the time series failed.
    Io(io::Error),
}

impl<E: core::fmt::Display> core::fmt::Display for SimulateError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SimulateError::Config(e) => e.fmt(f),
            SimulateError::Io(e) => write!(f, "writing the time series failed: {e}"),
        }
    }
}

impl<E: core::fmt::Debug + core::fmt::Display> std::error::Error for SimulateError<E> {}

/// The exit reason of a run the miss policy `abort` stopped.
pub fn aborted_reason(consecutive: u32, seq: u64) -> String {
    format!("aborted by the miss policy: {consecutive} consecutive torques missing or rejected at seq {seq}")
}

/// What [`simulate_world`] shows of every sample as it runs: the plant before the controller
/// sees its measurement, the controller's answer, and the plant's step. Each method does
/// nothing unless implemented.
pub trait Observer<W: World, C: Control<W>> {
    /// The plant at sample k, before the controller answers; `withheld`: the controller
    /// never sees this sample.
    fn measured(&mut self, _plant: &PlantSide<W>, _withheld: bool) {}
    /// The controller's answer to the measurement of sample k.
    fn answered(&mut self, _measurement: &W::Measurement, _answer: &Answer<C::Output, C::Refusal>) {}
    /// The `plant` stepped, given `fresh`.
    fn stepped(&mut self, _plant: &PlantSide<W>, _fresh: Option<W::Command>, _stepped: &SteppedOf<W>) {}
}

/// Observes nothing.
impl<W: World, C: Control<W>> Observer<W, C> for () {}

/// Runs the paper's closed loop in this process with our controller, handing every logged
/// sample to `on_sample`; a run the miss policy aborts is reported with the exit cause
/// [`RunEnd::Aborted`].
pub fn simulate(config: &SimConfig, on_sample: impl FnMut(&crate::metrics::Sample) -> io::Result<()>) -> Result<RunReport, SimulateError> {
    simulate_observed(config, on_sample, &mut ())
}

/// [`simulate`], showing every sample to `observer` as it runs.
pub fn simulate_observed(
    config: &SimConfig,
    on_sample: impl FnMut(&crate::metrics::Sample) -> io::Result<()>,
    observer: &mut impl Observer<PaperWorld, ControllerSide>,
) -> Result<RunReport, SimulateError> {
    let controller = |plant: &PlantSide<PaperWorld>| ControllerSide::new(&config.controller_config(), plant.period());
    let Simulated { mut summary, aborted } = simulate_world(config, controller, on_sample, observer)?;
    if let Some(reason) = aborted {
        summary.exit_cause = RunEnd::Aborted;
        summary.exit_reason = reason;
    }
    Ok(summary)
}

/// What [`simulate_world`] ran to.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulated<S> {
    /// The world's summary.
    pub summary: S,
    /// Why the miss policy aborted the run, if it did.
    pub aborted: Option<String>,
}

/// Runs world `W` in this process under the controller that `controller` makes for its plant
/// side, handing every logged sample to `on_sample` and showing each to `observer`. Returns
/// the world's summary and, when the miss policy aborted the run, why.
pub fn simulate_world<W: World, C: Control<W>>(
    config: &W::Config,
    controller: impl FnOnce(&PlantSide<W>) -> Result<C, W::Error>,
    mut on_sample: impl FnMut(&W::Sample) -> io::Result<()>,
    observer: &mut impl Observer<W, C>,
) -> Result<Simulated<W::Summary>, SimulateError<W::Error>> {
    let mut plant = PlantSide::<W>::new(config).map_err(SimulateError::Config)?;
    let mut controller = controller(&plant).map_err(SimulateError::Config)?;
    let mut written = Ok(());
    let mut sink = |sample: &W::Sample| {
        if written.is_ok() {
            written = on_sample(sample);
        }
    };
    let aborted = loop {
        let measurement = plant.measurement();
        observer.measured(&plant, plant.withheld());
        // A withheld state never reaches the controller: nothing answers it.
        let answer = (!plant.withheld()).then(|| controller.control(&measurement));
        if let Some(answer) = &answer {
            observer.answered(&measurement, answer);
        }
        let (delivery, reported) = match answer {
            Some(Answer::Command(output)) => {
                let (command, diagnostics) = C::command(&output);
                (Delivery::Command(command), Some((plant.index(), diagnostics)))
            }
            Some(Answer::Refused(_)) => (Delivery::Refused, None),
            None => (Delivery::Missing, None),
            Some(Answer::Diverged) => {
                plant.end_diverged();
                break None;
            }
        };
        let stepped = plant.step(delivery, reported.as_slice(), &mut sink);
        if let Ok(stepped) = &stepped {
            observer.stepped(&plant, delivery.command(), stepped);
        }
        match stepped {
            Ok(stepped) if stepped.progress == Progress::Continue => {}
            Ok(_) => break None,
            Err(aborted) => break Some(aborted_reason(aborted.consecutive, aborted.k)),
        }
    };
    plant.drain_all(&mut sink);
    written.map_err(SimulateError::Io)?;
    Ok(Simulated { summary: plant.report(config), aborted })
}
