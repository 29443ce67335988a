//! Every option of a run as one TOML document: the closed loop's [`SimConfig`] plus the tables
//! `[transport]`, `[plant_process]` and `[controller_process]`. Command-line options override the
//! file; `run` writes the resolved document and both children read it, so each side runs with
//! exactly the options the user gave and nothing is rebuilt by hand.

use attitude_closed_loop::sim_config::{SimConfig, SimConfigError};
use crate::processes::{Budgets, ControllerOptions, LoopOptions, Mode, PlantLoss, PlantOptions};
use attitude_bridge::rt::RtRequest;
use attitude_bridge::transport::Role;
use attitude_wire::validate::PeerClock;
use attitude_bridge::wait::WaitStrategy;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// How the waiting side waits for the peer's next sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
#[serde(rename_all = "snake_case")]
pub enum Wait {
    /// Busy receive (lowest latency, a whole core).
    Poll,
    /// Block on the iceoryx2 listener.
    Event,
    /// Sleep until the sample is expected minus `hybrid_margin_us`, then poll.
    Hybrid,
}

/// Whether to try real-time settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
#[serde(rename_all = "snake_case")]
pub enum RtChoice {
    /// Pin plant and controller to different CPUs, lock memory, set a 1 ns timer slack and use
    /// SCHED_FIFO on a side that does not busy-poll without end.
    Auto,
    /// Change nothing.
    Off,
}

/// Options of the transport, the real-time setup and the budgets, shared by both processes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TransportSettings {
    /// Service prefix (`<prefix>/state`, `<prefix>/torque`, `<prefix>/diagnostics`); unset: the
    /// command's default.
    pub prefix: Option<String>,
    /// iceoryx2 domain: its own file prefix, so that loops of two domains never meet in shared
    /// memory, whatever their service prefix; unset: iceoryx2's default domain.
    pub domain: Option<String>,
    /// How the waiting side waits for the peer's sample (default `poll`).
    pub wait: Wait,
    /// With `wait = "hybrid"`: start polling this long before the sample is expected [µs];
    /// unset: measured by the controller at start-up, as the plant's spin margin, and reported.
    pub hybrid_margin_us: Option<u64>,
    /// Keep the cycle's working set in the cache while busy-waiting: the endpoint's next send,
    /// and on the controller the law stepped on a scratch copy (`docs/benchmarks.md`, "Warm
    /// path").
    pub warm_path: bool,
    /// How long to wait for the peer process to connect [s].
    pub connect_timeout: f64,
    /// How long the peer may stay silent before the run fails [s].
    pub peer_timeout: f64,
    /// Real-time settings to try.
    pub rt: RtChoice,
    /// SCHED_FIFO priority (1–99) instead of the automatic choice; 0 keeps SCHED_OTHER.
    pub fifo_priority: Option<u8>,
    /// Round-trip budget, state publish → torque receive [µs]; unset: half the period.
    pub budget_us: Option<u64>,
    /// Budget of one control step [µs]; unset: a tenth of the period.
    pub compute_budget_us: Option<u64>,
    /// Budget of the plant's wake-up, deadline → publish [µs]; unset: a tenth of the period.
    pub wake_budget_us: Option<u64>,
    /// Exit with code 3 when any cycle missed a budget.
    pub fail_on_miss: bool,
    /// Periods without the peer's sample after which the waiting side checks whether the peer's
    /// process is gone.
    pub silence_periods: u64,
    /// `other` when the peer runs on another host (behind a Zenoh gateway): its time stamps
    /// are on its own clock and are not compared with ours (default `same`).
    pub peer_clock: PeerClock,
}

impl Default for TransportSettings {
    fn default() -> Self {
        TransportSettings {
            prefix: None,
            domain: None,
            wait: Wait::Poll,
            hybrid_margin_us: None,
            warm_path: true,
            connect_timeout: 10.0,
            peer_timeout: 2.0,
            rt: RtChoice::Auto,
            fifo_priority: None,
            budget_us: None,
            compute_budget_us: None,
            wake_budget_us: None,
            fail_on_miss: false,
            silence_periods: 3,
            peer_clock: PeerClock::Same,
        }
    }
}

/// Options of the plant process only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantProcessSettings {
    /// Pin the plant's loop thread to this CPU instead of the automatic choice.
    pub cpu: Option<usize>,
    /// Lockstep or real-time pacing.
    pub mode: Mode,
    /// Real-time mode: sleep to each deadline minus this margin, then spin [µs]; unset: measured
    /// at start-up (`bridge::clock::calibrate_spin_margin`) and reported.
    pub spin_margin_us: Option<u64>,
}

impl Default for PlantProcessSettings {
    fn default() -> Self {
        PlantProcessSettings {
            cpu: None,
            mode: Mode::Lockstep,
            spin_margin_us: None,
        }
    }
}

/// Options of the controller process only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerProcessSettings {
    /// Pin the controller's loop thread to this CPU instead of the automatic choice.
    pub cpu: Option<usize>,
    /// What to do when the plant's process is gone: exit, or wait for a new plant.
    pub on_plant_loss: PlantLoss,
    /// Reject states published longer ago than this [µs]; unset: no age check.
    pub max_state_age_us: Option<u64>,
}

impl Default for ControllerProcessSettings {
    fn default() -> Self {
        ControllerProcessSettings {
            cpu: None,
            on_plant_loss: PlantLoss::Exit,
            max_state_age_us: None,
        }
    }
}

/// The process tables of the document, as serialized after the [`SimConfig`].
#[derive(Serialize)]
struct ProcessTables<'a> {
    transport: &'a TransportSettings,
    plant_process: &'a PlantProcessSettings,
    controller_process: &'a ControllerProcessSettings,
}

/// Every option of one run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Settings {
    /// The closed loop: scenario, rate, duration, set-points, controller and plant.
    pub config: SimConfig,
    /// Transport, real-time setup and budgets of both processes.
    pub transport: TransportSettings,
    /// The plant process's pacing and miss handling.
    pub plant_process: PlantProcessSettings,
    /// The controller process's own options.
    pub controller_process: ControllerProcessSettings,
}

fn table<T: serde::de::DeserializeOwned + Default>(root: &mut toml::Table, name: &str) -> Result<T, SimConfigError> {
    match root.remove(name) {
        None => Ok(T::default()),
        Some(value) => value
            .try_into()
            .map_err(|e: toml::de::Error| SimConfigError::Parse(format!("[{name}]: {e}"))),
    }
}

fn invalid(field: &'static str, requirement: &'static str) -> SimConfigError {
    SimConfigError::Run { field, requirement }
}

impl Settings {
    /// Parses the document; every table is optional and defaults as documented.
    pub fn from_toml(text: &str) -> Result<Settings, SimConfigError> {
        let mut root: toml::Table = toml::from_str(text).map_err(|e| SimConfigError::Parse(e.to_string()))?;
        let transport = table(&mut root, "transport")?;
        let plant_process = table(&mut root, "plant_process")?;
        let controller_process = table(&mut root, "controller_process")?;
        Ok(Settings {
            config: SimConfig::from_table(root)?,
            transport,
            plant_process,
            controller_process,
        })
    }

    /// The document as TOML text that [`Settings::from_toml`] reads back exactly.
    pub fn to_toml(&self) -> String {
        let tables = ProcessTables {
            transport: &self.transport,
            plant_process: &self.plant_process,
            controller_process: &self.controller_process,
        };
        let tables = toml::to_string(&tables).expect("the process tables always serialize to TOML");
        format!("{}\n{tables}", self.config.to_toml())
    }

    /// Checks the closed loop, then every process option.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        self.config.validate()?;
        let t = &self.transport;
        if !(t.connect_timeout.is_finite() && t.connect_timeout > 0.0) {
            return Err(invalid("transport.connect_timeout", "must be a number of seconds > 0"));
        }
        if !(t.peer_timeout.is_finite() && t.peer_timeout > 0.0) {
            return Err(invalid("transport.peer_timeout", "must be a number of seconds > 0"));
        }
        if t.fifo_priority.is_some_and(|p| p > 99) {
            return Err(invalid("transport.fifo_priority", "must be in 0..=99 (0 keeps SCHED_OTHER)"));
        }
        if t.silence_periods == 0 {
            return Err(invalid("transport.silence_periods", "must be at least 1"));
        }
        if t.peer_clock == PeerClock::Other && self.controller_process.max_state_age_us.is_some() {
            return Err(invalid("controller_process.max_state_age_us", "needs the plant's clock: not with transport.peer_clock = \"other\""));
        }
        if let Some(domain) = &t.domain {
            if domain.is_empty() || attitude_bridge::transport::iceoryx2_config(domain).is_err() {
                return Err(invalid("transport.domain", "must be 1 to 64 ASCII letters, digits, '-' or '_'"));
            }
        }
        Ok(())
    }

    /// The loop options of one side; `busy_polls` tells whether that side spins without end.
    pub fn loop_options(&self, default_prefix: &str, role: Role, busy_polls: bool, hdr_log: Option<PathBuf>, miss_log: Option<PathBuf>) -> LoopOptions {
        let t = &self.transport;
        let mut rt = match t.rt {
            RtChoice::Auto => RtRequest::automatic(role, busy_polls),
            RtChoice::Off => RtRequest::default(),
        };
        let cpu = match role {
            Role::Plant => self.plant_process.cpu,
            Role::Controller => self.controller_process.cpu,
        };
        if cpu.is_some() {
            rt.cpu = cpu;
        }
        if let Some(priority) = t.fifo_priority {
            rt.fifo_priority = (priority > 0).then_some(priority);
        }
        let defaults = Budgets::for_period(crate::processes::period_ns(&self.config));
        let us = |v: Option<u64>, default: u64| v.map_or(default, |us| us.saturating_mul(1000));
        LoopOptions {
            domain: t.domain.clone().unwrap_or_default(),
            prefix: t.prefix.clone().unwrap_or_else(|| default_prefix.to_string()),
            wait: match t.wait {
                Wait::Poll => WaitStrategy::Poll,
                Wait::Event => WaitStrategy::Event,
                Wait::Hybrid => WaitStrategy::Hybrid {
                    margin_ns: t.hybrid_margin_us.unwrap_or(0).saturating_mul(1000),
                },
            },
            calibrate_hybrid: t.wait == Wait::Hybrid && t.hybrid_margin_us.is_none(),
            warm_path: t.warm_path,
            connect_timeout_ns: crate::codec::nanos(t.connect_timeout),
            peer_timeout_ns: crate::codec::nanos(t.peer_timeout),
            rt,
            budgets: Budgets {
                round_trip_ns: us(t.budget_us, defaults.round_trip_ns),
                compute_ns: us(t.compute_budget_us, defaults.compute_ns),
                wake_ns: us(t.wake_budget_us, defaults.wake_ns),
            },
            hdr_log,
            miss_log,
            silence_periods: t.silence_periods,
            peer_clock: t.peer_clock,
        }
    }

    /// The plant's options, writing the time series to `csv` if given.
    pub fn plant_options(&self, csv: Option<PathBuf>) -> PlantOptions {
        let p = &self.plant_process;
        PlantOptions {
            mode: p.mode,
            spin_margin_ns: p.spin_margin_us.map(|us| us.saturating_mul(1000)),
            csv,
        }
    }

    /// The controller's own options.
    pub fn controller_options(&self) -> ControllerOptions {
        ControllerOptions {
            max_state_age_ns: self.controller_process.max_state_age_us.map(|us| us.saturating_mul(1000)),
            on_plant_loss: self.controller_process.on_plant_loss,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_document_without_process_tables_is_the_defaults() {
        let s = Settings::from_toml("rate_hz = 2000\n").unwrap();
        assert_eq!(s.config.rate_hz, 2000.0);
        assert_eq!((s.transport, s.plant_process, s.controller_process), Default::default());
    }

    #[test]
    fn round_trip_is_exact_with_every_table_set() {
        let s = Settings {
            config: SimConfig { rate_hz: 500.0, ..SimConfig::default() },
            transport: TransportSettings {
                prefix: Some("p/q".into()),
                wait: Wait::Hybrid,
                hybrid_margin_us: Some(7),
                warm_path: false,
                connect_timeout: 0.1 + 0.2,
                fifo_priority: Some(0),
                budget_us: Some(300),
                fail_on_miss: true,
                ..TransportSettings::default()
            },
            plant_process: PlantProcessSettings {
                cpu: Some(1),
                mode: Mode::Realtime,
                spin_margin_us: Some(40),
            },
            controller_process: ControllerProcessSettings {
                cpu: Some(0),
                on_plant_loss: PlantLoss::Wait,
                max_state_age_us: Some(900),
            },
        };
        assert_eq!(Settings::from_toml(&s.to_toml()).unwrap(), s);
    }

    #[test]
    fn unknown_keys_and_bad_values_name_their_table() {
        let err = Settings::from_toml("[transport]\nwiat = \"poll\"\n").unwrap_err().to_string();
        assert!(err.contains("[transport]") && err.contains("wiat"), "{err}");
        let err = Settings::from_toml("[plant_process]\nmode = \"fast\"\n").unwrap_err().to_string();
        assert!(err.contains("[plant_process]") && err.contains("fast"), "{err}");
        for (text, field) in [
            ("[transport]\nconnect_timeout = -1.0\n", "transport.connect_timeout"),
            ("[transport]\npeer_timeout = nan\n", "transport.peer_timeout"),
            ("[transport]\nfifo_priority = 100\n", "transport.fifo_priority"),
            ("[transport]\nsilence_periods = 0\n", "transport.silence_periods"),
            ("[transport]\npeer_clock = \"other\"\n[controller_process]\nmax_state_age_us = 900\n", "controller_process.max_state_age_us"),
            ("[actuation]\nmiss_limit = 0\n", "actuation.miss_limit"),
            ("[actuation]\ntorque_limit = inf\n", "actuation.torque_limit"),
        ] {
            let err = Settings::from_toml(text).unwrap().validate().unwrap_err().to_string();
            assert!(err.starts_with(field), "{text}: {err}");
        }
    }

    #[test]
    fn each_side_is_pinned_to_its_own_cpu() {
        let mut s = Settings::default();
        s.plant_process.cpu = Some(5);
        s.controller_process.cpu = Some(6);
        assert_eq!(s.loop_options("p", Role::Plant, false, None, None).rt.cpu, Some(5));
        assert_eq!(s.loop_options("p", Role::Controller, true, None, None).rt.cpu, Some(6));
        s.transport.rt = RtChoice::Off;
        s.transport.fifo_priority = Some(0);
        let off = s.loop_options("p", Role::Plant, false, None, None).rt;
        assert_eq!((off.cpu, off.fifo_priority, off.lock_memory), (Some(5), None, false));
    }

    fn same_names<T: clap::ValueEnum + Serialize>() {
        for v in T::value_variants() {
            let cli = v.to_possible_value().unwrap().get_name().to_string();
            assert_eq!(serde_json::to_value(v).unwrap(), serde_json::Value::String(cli));
        }
    }

    #[test]
    fn command_line_names_are_the_config_names() {
        same_names::<attitude_controller::Law>();
        same_names::<attitude_controller::Adaptation>();
        same_names::<attitude_controller::BarrierForm>();
        same_names::<attitude_plant::DisturbanceAxes>();
        same_names::<attitude_closed_loop::sim_config::Scenario>();
        same_names::<attitude_closed_loop::actuation::MissPolicy>();
        same_names::<Mode>();
        same_names::<PlantLoss>();
        same_names::<Wait>();
        same_names::<RtChoice>();
    }
}
