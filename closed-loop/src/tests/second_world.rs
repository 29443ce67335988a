//! A second world through the seam: a test-only double integrator x'' = u, run by the same
//! plant side and `simulate_world` as the paper's airframe, with nothing outside this module
//! changed for it.

use crate::actuation::MissPolicy;
use crate::fault_judge::SampleTorque;
use crate::world::{Answer, Control, Logged, LoopEnd, Timing, World};
use crate::{simulate_world, DivergedBy, PlantSide};

/// A run of the double integrator: period, length, target and the largest |u| it accepts.
struct Config {
    dt: f64,
    intervals: u64,
    target: f64,
    limit: f64,
}

/// Position and velocity, stepped exactly under a held acceleration.
#[derive(Debug, Clone)]
struct DoubleIntegrator {
    x: [f64; 2],
    timing: Timing,
    target: f64,
    limit: f64,
    sum_sq_error: f64,
    samples: u64,
    reported: u64,
    rejected: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Measured {
    k: u64,
    t: f64,
    x: [f64; 2],
    target: f64,
}

#[derive(Debug, Clone, PartialEq)]
struct Row {
    k: u64,
    error: f64,
    u: f64,
    /// What the controller said its error was.
    reported: Option<f64>,
}

impl Logged for Row {
    type Diagnostics = f64;
    fn k(&self) -> u64 {
        self.k
    }
    fn is_reported(&self) -> bool {
        self.reported.is_some()
    }
    fn attach(&mut self, diagnostics: f64) {
        self.reported = Some(diagnostics);
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Summary {
    samples: u64,
    reported: u64,
    rejected: u64,
    replaced: u64,
    rmse: f64,
    final_x: [f64; 2],
    diverged: Option<(f64, DivergedBy)>,
}

impl World for DoubleIntegrator {
    type Config = Config;
    type Error = &'static str;
    type State = [f64; 2];
    type Measurement = Measured;
    type Command = f64;
    type Refusal = &'static str;
    type Diagnostics = f64;
    type Sample = Row;
    type Summary = Summary;

    fn new(config: &Config) -> Result<DoubleIntegrator, &'static str> {
        if config.dt.is_nan() || config.dt <= 0.0 {
            return Err("dt must be positive");
        }
        let timing =
            Timing { dt: config.dt, period_ns: (config.dt * 1e9) as u64, intervals: config.intervals, on_miss: MissPolicy::Safe, miss_limit: 1 };
        Ok(DoubleIntegrator {
            x: [0.0; 2],
            timing,
            target: config.target,
            limit: config.limit,
            sum_sq_error: 0.0,
            samples: 0,
            reported: 0,
            rejected: 0,
        })
    }
    fn timing(&self) -> Timing {
        self.timing
    }
    fn truth(&self) -> [f64; 2] {
        self.x
    }
    fn measure(&self, k: u64, t: f64, _applied: Option<f64>) -> Measured {
        Measured { k, t, x: self.x, target: self.target }
    }
    fn renumber(m: &Measured, k: u64, t: f64) -> Measured {
        Measured { k, t, ..*m }
    }
    fn prepare(&mut self, _k: u64) {}
    fn check(&self, u: &f64) -> Result<f64, &'static str> {
        if u.abs() <= self.limit {
            Ok(*u)
        } else {
            Err("over the limit")
        }
    }
    fn zero(&self) -> f64 {
        0.0
    }
    fn command_bounded(&self, u: &f64) -> bool {
        u.is_finite()
    }
    fn log(&self, k: u64, _t: f64, u: &f64, reported: Option<f64>) -> Row {
        Row { k, error: self.x[0] - self.target, u: *u, reported }
    }
    fn judge(&mut self, row: &Row, _applied: bool, fate: SampleTorque) {
        self.samples += 1;
        self.sum_sq_error += row.error * row.error;
        self.rejected += u64::from(fate.rejected);
    }
    fn judge_reported(&mut self, row: &Row) {
        self.reported += u64::from(row.reported.is_some());
    }
    fn step(&mut self, _k: u64, _t: f64, u: &f64) -> bool {
        let dt = self.timing.dt;
        self.x = [self.x[0] + self.x[1] * dt + 0.5 * u * dt * dt, self.x[1] + u * dt];
        self.x.iter().all(|v| v.abs() < 1e6)
    }
    fn ended(&mut self, _k: u64, _aborted: bool) {}
    fn summary(&self, _config: &Config, end: &LoopEnd) -> Summary {
        Summary {
            samples: self.samples,
            reported: self.reported,
            rejected: self.rejected,
            replaced: end.replaced,
            rmse: (self.sum_sq_error / self.samples as f64).sqrt(),
            final_x: self.x,
            diverged: end.diverged,
        }
    }
}

/// A PD law that refuses every `refuse_every`-th measurement (0: none) and reports its error.
struct Pd {
    kp: f64,
    kd: f64,
    refuse_every: u64,
}

impl Control<DoubleIntegrator> for Pd {
    type Output = (f64, f64);
    type Refusal = ();
    fn control(&mut self, m: &Measured) -> Answer<(f64, f64), ()> {
        if self.refuse_every > 0 && m.k % self.refuse_every == self.refuse_every - 1 {
            return Answer::Refused(());
        }
        let error = m.x[0] - m.target;
        Answer::Command((-self.kp * error - self.kd * m.x[1], error))
    }
    fn command(output: &(f64, f64)) -> (f64, f64) {
        *output
    }
}

fn run(config: &Config, pd: Pd) -> Summary {
    let mut rows = Vec::new();
    let crate::simulate::Simulated { summary, aborted } = simulate_world(
        config,
        |_: &PlantSide<DoubleIntegrator>| Ok(pd),
        |r: &Row| {
            rows.push(r.clone());
            Ok(())
        },
        &mut (),
    )
    .unwrap();
    assert_eq!(aborted, None);
    assert_eq!(rows.len() as u64, summary.samples, "every logged sample reaches the sink");
    assert!(rows.iter().enumerate().all(|(k, r)| r.k == k as u64), "in order");
    summary
}

#[test]
fn a_double_integrator_runs_through_the_same_plant_side_and_simulate() {
    let config = Config { dt: 0.01, intervals: 1000, target: 1.0, limit: 100.0 };
    let tracked = run(&config, Pd { kp: 16.0, kd: 8.0, refuse_every: 0 });
    assert_eq!((tracked.samples, tracked.reported, tracked.replaced, tracked.diverged), (1001, 1001, 0, None));
    // Critically damped at 4 rad/s: after 10 s the error is e^-40-small.
    assert!((tracked.final_x[0] - 1.0).abs() < 1e-9 && tracked.final_x[1].abs() < 1e-9, "{tracked:?}");
    // Refused answers reach the world's judge as rejected and are replaced by its zero; the
    // samples refused carry no diagnostics.
    let refusing = run(&config, Pd { kp: 16.0, kd: 8.0, refuse_every: 10 });
    assert_eq!((refusing.rejected, refusing.replaced, refusing.reported), (100, 100, 901));
    assert_ne!(refusing.final_x, tracked.final_x);
}

#[test]
fn the_plant_side_applies_the_worlds_limit_and_finds_its_divergence() {
    // A gain so high that u leaves the limit at once: each answer is refused by the world's
    // check, and the miss policy's zero is applied instead, so the state never moves.
    let limited = run(&Config { dt: 0.01, intervals: 50, target: 1.0, limit: 10.0 }, Pd { kp: 1e3, kd: 0.0, refuse_every: 0 });
    assert_eq!((limited.replaced, limited.rejected, limited.final_x), (51, 51, [0.0; 2]));
    // An unstable gain pair within the limit: the world's step reports the state out of bounds.
    let unstable = run(&Config { dt: 0.01, intervals: 100_000, target: 1.0, limit: f64::INFINITY }, Pd { kp: -50.0, kd: -10.0, refuse_every: 0 });
    let (t, by) = unstable.diverged.expect("diverged");
    assert_eq!(by, DivergedBy::Plant);
    assert!(t > 0.0 && unstable.samples < 100_001, "{unstable:?}");
    assert!(DoubleIntegrator::new(&Config { dt: 0.0, intervals: 1, target: 0.0, limit: 1.0 }).is_err());
}
