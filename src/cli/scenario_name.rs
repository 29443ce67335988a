//! A scenario by its name, of either world: `--scenario` takes the paper world's and the
//! quadrotor's, and the command refuses the other world's.

use attitude_closed_loop::quadrotor::Maneuver;
use attitude_closed_loop::sim_config::Scenario;
use clap::ValueEnum;

/// A scenario of either world.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScenarioName {
    /// The paper's 3-axis world's disturbance.
    Paper(Scenario),
    /// The quadrotor's flight.
    Flight(Maneuver),
}

/// A scenario of either world by its name.
pub fn parse_scenario(name: &str) -> Result<ScenarioName, String> {
    if let Ok(s) = Scenario::from_str(name, false) {
        return Ok(ScenarioName::Paper(s));
    }
    if let Ok(m) = Maneuver::from_str(name, false) {
        return Ok(ScenarioName::Flight(m));
    }
    let paper = Scenario::value_variants().iter().filter_map(ValueEnum::to_possible_value);
    let names: Vec<String> =
        paper.chain(Maneuver::value_variants().iter().filter_map(ValueEnum::to_possible_value)).map(|v| v.get_name().to_owned()).collect();
    Err(format!("unknown scenario '{name}'; one of: {}", names.join(", ")))
}
