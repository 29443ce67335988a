//! The quadrotor world through the same plant side and `simulate_world`: the flight stack flies
//! every scenario with every law, the judge scores the truth and not what the controller says,
//! and a refused command is replaced by the world's safe one.

use crate::quadrotor::{simulate_quadrotor, FlightControl, Maneuver, QuadrotorRun, QuadrotorRunError, QuadrotorWorld};
use crate::simulate::simulate_world;
use crate::world::{Answer, Control};
use crate::PlantSide;
use attitude_controller::flight::stack::FlightOutput;
use attitude_controller::{Law, StepError};

#[test]
fn every_law_flies_every_scenario_within_its_verdict() {
    for maneuver in Maneuver::ALL {
        for law in Law::ALL {
            let run = QuadrotorRun { maneuver, law, ..QuadrotorRun::default() };
            let mut logged = 0;
            let s = simulate_quadrotor(&run, |_| {
                logged += 1;
                Ok(())
            })
            .unwrap()
            .summary;
            let at = format!("{} {}: {}", maneuver.name(), law.name(), s.tracking_verdict);
            assert!(s.tracking_pass, "{at}");
            assert_eq!((s.samples, logged, s.reported, s.replaced, s.diverged), (10_001, 10_001, 10_001, 0, None), "{at}");
            assert_eq!(s.attitude.is_some(), maneuver == Maneuver::Attitude, "{at}");
            // No rotor sat at a limit, and the mixer never gave way: the flight stack's U limit
            // keeps every scenario within the rotors' authority.
            assert_eq!((s.saturation.samples, s.reported_mixer), ([0; 4], [0; 3]), "{at}");
            // Where the reference is still at the end, the rotors are too: the observer is told
            // the lagging rotors' torque (paper-mapping O18). Told the commands' own, PBNTSMC
            // and BNTSMC swung the pitch pair by 102 rad/s here.
            if matches!(maneuver, Maneuver::PositionStep | Maneuver::Gust) {
                assert!(s.command_spread.iter().all(|w| *w < 1.0), "{at}: {:?}", s.command_spread);
            }
        }
    }
}

#[test]
fn the_scenarios_disturbances_reach_the_airframe() {
    let fly = |maneuver| simulate_quadrotor(&QuadrotorRun { maneuver, ..QuadrotorRun::default() }, |_| Ok(())).unwrap().summary;
    let hover = fly(Maneuver::Hover);
    let gust = fly(Maneuver::Gust);
    // Still air would hold the start exactly (hover is exact: plant/src/quadrotor/tests.rs).
    // The chirp on roll tilts the airframe, and 0.3 N of wind pushes it by more than the
    // flight stack's integral can take back at once.
    assert!(hover.max_tilt[0] > 1e-3 && hover.position.max > 1e-4, "{hover:?}");
    assert!(gust.position.max > 0.05 && gust.max_tilt[0] > 0.01 && gust.max_tilt[1] > 0.01, "{gust:?}");
}

/// The flight stack, but every `refuse_every`-th answer is a NaN command, and the reported λ1
/// is scaled by `scale`.
struct Lying {
    inner: FlightControl,
    refuse_every: u64,
    scale: f64,
}

impl Control<QuadrotorWorld> for Lying {
    type Output = FlightOutput;
    type Refusal = StepError;
    fn control(&mut self, m: &crate::quadrotor::QuadMeasurement) -> Answer<FlightOutput, StepError> {
        let mut answer = self.inner.control(m);
        if let Answer::Command(o) = &mut answer {
            o.inner.axes.iter_mut().for_each(|a| a.lambda1 *= self.scale);
            if self.refuse_every > 0 && m.k % self.refuse_every == 1 {
                o.rotors[2] = f64::NAN;
            }
        }
        answer
    }
    fn command(output: &FlightOutput) -> ([f64; 4], crate::quadrotor::FlightDiagnostics) {
        FlightControl::command(output)
    }
}

fn lying(run: &QuadrotorRun, refuse_every: u64, scale: f64) -> crate::quadrotor::QuadrotorSummary {
    let controller = |_: &PlantSide<QuadrotorWorld>| {
        let inner = FlightControl::of(run).map_err(QuadrotorRunError::Flight)?;
        Ok(Lying { inner, refuse_every, scale })
    };
    simulate_world(run, controller, |_| Ok(()), &mut ()).unwrap().summary
}

#[test]
fn the_judge_scores_the_truth_and_keeps_what_the_controller_reports_apart() {
    let run = QuadrotorRun { maneuver: Maneuver::Attitude, duration: 2.0, ..QuadrotorRun::default() };
    let honest = lying(&run, 0, 1.0);
    let boasting = lying(&run, 0, 0.0);
    assert_eq!(honest.attitude, boasting.attitude);
    assert_eq!((honest.position, honest.effort), (boasting.position, boasting.effort));
    assert!(honest.reported_max_lambda1[0] > 0.0 && boasting.reported_max_lambda1 == [0.0; 3], "{honest:?}");
}

#[test]
fn a_refused_rotor_command_is_replaced_by_level_hover_and_counted() {
    let run = QuadrotorRun { maneuver: Maneuver::Hover, duration: 1.0, ..QuadrotorRun::default() };
    let refused = lying(&run, 100, 1.0);
    // Samples 1, 101, ..., 901: ten NaN commands, each refused by the world's check and
    // replaced under `hold` by the command before it; none reaches the rotors.
    assert_eq!((refused.rejected, refused.replaced, refused.diverged), (10, 10, None), "{refused:?}");
    assert!(refused.tracking_pass, "{}", refused.tracking_verdict);
    let safe = QuadrotorRun { on_miss: crate::actuation::MissPolicy::Safe, ..run };
    let replaced = lying(&safe, 100, 1.0);
    assert_eq!((replaced.rejected, replaced.replaced), (10, 10));
    assert_ne!(replaced.final_position, refused.final_position, "hover speeds, not the last command");
}

#[test]
fn a_run_is_refused_before_it_starts_when_its_airframe_or_length_is_invalid() {
    let bad = QuadrotorRun { duration: 0.0, ..QuadrotorRun::default() };
    assert!(
        matches!(simulate_quadrotor(&bad, |_| Ok(())), Err(crate::SimulateError::Config(QuadrotorRunError::Airframe(e))) if e.field == "duration")
    );
    let mut airframe = QuadrotorRun::default().airframe;
    airframe.omega_max = 0.0;
    airframe.omega_min = 0.0;
    let unmixable = QuadrotorRun { airframe, ..QuadrotorRun::default() };
    assert!(matches!(simulate_quadrotor(&unmixable, |_| Ok(())), Err(crate::SimulateError::Config(QuadrotorRunError::Flight(_)))));
}

/// `run` with the faults `specs` scheduled.
fn with_faults(run: QuadrotorRun, specs: &[&str]) -> QuadrotorRun {
    let mut faults = crate::sim_config::FaultSchedule::default();
    for spec in specs {
        faults.push(crate::sim_config::parse_fault(spec).unwrap()).unwrap();
    }
    QuadrotorRun { faults, ..run }
}

#[test]
fn an_angle_fault_moves_the_published_euler_angles_and_their_quaternion_and_nothing_else() {
    use crate::World;
    let run =
        with_faults(QuadrotorRun { duration: 0.1, ..QuadrotorRun::default() }, &["target=angle,type=bias,value=0.1,axes=roll,start=0.05,duration=1"]);
    let world = QuadrotorWorld::new(&run).unwrap();
    let (before, during) = (world.measure(49, 0.049, None), world.measure(50, 0.05, None));
    // Level hover at the origin: the truth is roll = pitch = yaw = 0, quaternion (1, 0, 0, 0).
    assert_eq!((before.euler, before.quaternion), ([0.0; 3], [1.0, 0.0, 0.0, 0.0]));
    assert_eq!(during.euler, [0.1, 0.0, 0.0]);
    assert_eq!(during.quaternion, attitude_plant::quadrotor::quaternion_of_euler(&[0.1, 0.0, 0.0]));
    assert_eq!((during.position, during.velocity, during.rates), (before.position, before.velocity, before.rates));
    // The actuator is the paper's: refused before the run starts, by its place in the schedule.
    let actuator = with_faults(
        QuadrotorRun::default(),
        &["target=rate,type=bias,value=0.1,start=0,duration=1", "target=actuator,type=limit,value=0.1,start=0,duration=1"],
    );
    let refused = simulate_quadrotor(&actuator, |_| Ok(()));
    assert!(matches!(refused, Err(crate::SimulateError::Config(QuadrotorRunError::Fault(1, e))) if e.field == "target"), "{refused:?}");
}

#[test]
fn a_rotor_fault_drives_its_rotors_as_documented_and_a_rotor_off_ends_the_flight_as_a_crash() {
    // Instant motors: the truth's rotor speeds at sample k + 1 are what interval k drove them to.
    let mut run = QuadrotorRun { duration: 3.0, ..QuadrotorRun::default() };
    run.airframe.tau_m = 0.0;
    let (lo, hi) = (run.airframe.omega_min, run.airframe.omega_max);
    let clip = |c: f64| c.max(lo).min(hi);
    let specs = [
        "target=rotor,type=effectiveness,value=0.25,rotors=1,start=0.5,duration=0.1",
        "target=rotor,type=limit,value=600,rotors=2+4,start=0.5,duration=0.1",
        "target=rotor,type=stuck,rotors=3,start=0.5,duration=0.1",
        "target=rotor,type=off,rotors=1,start=1,duration=10",
    ];
    let mut samples = Vec::new();
    let flown = simulate_quadrotor(&with_faults(run, &specs), |s| {
        samples.push(*s);
        Ok(())
    })
    .unwrap();
    let held = samples[499].command.map(clip)[2];
    for k in 500..600 {
        let (driven, next) = (samples[k].command.map(clip), samples[k + 1].rotors);
        assert_eq!(next, [0.5 * driven[0], driven[1].min(600.0), held, driven[3].min(600.0)], "sample {k}");
    }
    assert_eq!(samples[601].rotors[0], samples[600].command.map(clip)[0], "the window ended");
    // One rotor off: four fixed rotors cannot hold the attitude; the run ends, named a crash.
    assert_eq!(samples[1001].rotors[0], 0.0);
    let crash = flown.summary.crashed.as_ref().expect("a crash");
    assert!(crash.t_s > 1.0 && crash.t_s < 3.0 && crash.cause.starts_with("turned over"), "{crash:?}");
    assert!(!flown.summary.tracking_pass && flown.summary.tracking_verdict.starts_with("crashed at"), "{}", flown.summary.tracking_verdict);
    assert!(flown.summary.faults[3].crashed_in_window && !flown.summary.faults[3].diverged_in_window);
    // The paper's airframe has no rotors: refused before it starts.
    let paper = crate::sim_config::SimConfig { faults: with_faults(run, &specs[3..]).faults, ..crate::sim_config::SimConfig::default() };
    assert!(matches!(
        crate::simulate(&paper, |_| Ok(())),
        Err(crate::SimulateError::Config(crate::sim_config::SimConfigError::Fault { index: 0, .. }))
    ));
}

/// What the quadrotor published as its IMU at every sample of `run`.
fn published_imu(run: &QuadrotorRun) -> Vec<attitude_plant::quadrotor::ImuSample> {
    struct Imu(Vec<attitude_plant::quadrotor::ImuSample>);
    impl crate::simulate::Observer<QuadrotorWorld, FlightControl> for Imu {
        fn measured(&mut self, plant: &PlantSide<QuadrotorWorld>, _withheld: bool) {
            self.0.push(plant.measurement().imu.expect("the IMU is on"));
        }
    }
    let mut imu = Imu(Vec::new());
    crate::quadrotor::simulate_quadrotor_observed(run, |_| Ok(()), &mut imu).unwrap();
    imu.0
}

#[test]
fn the_imu_faults_act_on_the_published_gyro_and_accelerometer() {
    let mut run = QuadrotorRun { duration: 0.5, ..QuadrotorRun::default() };
    run.airframe.imu = true;
    let clean = published_imu(&run);
    let specs = ["target=gyro,type=bias,value=0.05,axes=roll,start=0.2,duration=0.1", "target=accel,type=stuck,axes=yaw,start=0.3,duration=0.1"];
    let faulted = published_imu(&with_faults(run, &specs));
    for k in 0..clean.len() {
        let bias = if (200..300).contains(&k) { clean[k].gyro[0] + 0.05 } else { clean[k].gyro[0] };
        let az = if (300..400).contains(&k) { clean[299].accel[2] } else { clean[k].accel[2] };
        assert_eq!(faulted[k].gyro, [bias, clean[k].gyro[1], clean[k].gyro[2]], "gyro at {k}");
        assert_eq!(faulted[k].accel, [clean[k].accel[0], clean[k].accel[1], az], "accel at {k}");
    }
    // With the IMU off there is nothing to fault: refused before the run.
    let off = with_faults(QuadrotorRun { duration: 0.5, ..QuadrotorRun::default() }, &specs[..1]);
    assert!(matches!(simulate_quadrotor(&off, |_| Ok(())), Err(crate::SimulateError::Config(QuadrotorRunError::Fault(0, e))) if e.field == "target"));
}

#[test]
fn on_the_imu_every_law_holds_hover_and_steps_position_and_the_estimates_error_is_reported() {
    use attitude_controller::flight::estimator::AttitudeSource;
    for maneuver in [Maneuver::Hover, Maneuver::PositionStep] {
        for law in Law::ALL {
            let mut run = QuadrotorRun { maneuver, law, attitude_source: AttitudeSource::Imu, ..QuadrotorRun::default() };
            run.airframe.imu = true;
            let s = simulate_quadrotor(&run, |_| Ok(())).unwrap().summary;
            let at = format!("{} {}: {}", maneuver.name(), law.name(), s.tracking_verdict);
            assert!(s.tracking_pass, "{at}");
            assert_eq!((s.attitude_source, s.reported, s.replaced, s.rejected), (AttitudeSource::Imu, 10_001, 0, 0), "{at}");
            // The estimate is not the truth (noise, bias walk, the fix's lag), and it is near it.
            let e = s.reported_estimate_error;
            assert!(e.rmse.iter().all(|v| *v > 0.0) && e.max.iter().all(|v| *v < 0.05), "{at}: {e:?}");
        }
    }
    // On the pose, with no sensor fault, the law runs on the truth itself.
    let pose = simulate_quadrotor(&QuadrotorRun::default(), |_| Ok(())).unwrap().summary;
    assert_eq!((pose.attitude_source, pose.reported_estimate_error.max), (AttitudeSource::Pose, [0.0; 3]));
    // The IMU source with the IMU off is refused before the run.
    let blind = QuadrotorRun { attitude_source: AttitudeSource::Imu, ..QuadrotorRun::default() };
    assert!(matches!(simulate_quadrotor(&blind, |_| Ok(())), Err(crate::SimulateError::Config(QuadrotorRunError::NoImu))));
}

#[test]
fn the_pose_fix_is_published_at_its_rate_and_latency_and_its_faults_act_on_it() {
    use crate::quadrotor::PoseFixSettings;
    let run = QuadrotorRun { duration: 0.5, pose_fix: PoseFixSettings { rate_hz: 100.0, latency: 3 }, ..QuadrotorRun::default() };
    let specs = ["target=pose_fix,type=off,start=0.2,duration=0.05", "target=pose_fix,type=delay,value=25,start=0.3,duration=0.05"];
    struct Fixes(Vec<Option<u64>>);
    impl crate::simulate::Observer<QuadrotorWorld, FlightControl> for Fixes {
        fn measured(&mut self, plant: &PlantSide<QuadrotorWorld>, _withheld: bool) {
            self.0.push(plant.measurement().fix.map(|f| f.sample));
        }
    }
    let mut fixes = Fixes(Vec::new());
    crate::quadrotor::simulate_quadrotor_observed(&with_faults(run, &specs), |_| Ok(()), &mut fixes).unwrap();
    let published = fixes.0;
    // Every 10 samples, 3 samples late; none before the first.
    assert_eq!(&published[..4], [None, None, None, Some(0)]);
    assert_eq!((published[12], published[13], published[199]), (Some(0), Some(10), Some(190)));
    // The fixes measured at 200..250 are lost: the one of 190 is held until that of 250 at 253.
    assert_eq!((published[252], published[253]), (Some(190), Some(250)));
    // A 25-sample delay over 300..350: sample k publishes the fix of k − 28, when newer; after
    // it, k − 3 again, so the fixes of 330 and 340, due in the window's wake, never come.
    assert_eq!(
        (published[299], published[318], published[349], published[352], published[353]),
        (Some(290), Some(290), Some(320), Some(320), Some(350))
    );
    let paper = crate::sim_config::SimConfig { faults: with_faults(run, &specs[..1]).faults, ..crate::sim_config::SimConfig::default() };
    assert!(matches!(
        crate::simulate(&paper, |_| Ok(())),
        Err(crate::SimulateError::Config(crate::sim_config::SimConfigError::Fault { index: 0, .. }))
    ));
}
