//! `check`: the platform check and its feasibility verdict; exits with `budget_missed` (3) when
//! the rate and budget cannot be met here.

use super::args::CheckArgs;
use super::checklist::{checklist, feasibility, format_check, wake_ups, CheckReport};
use super::commands::write_json;
use super::Failure;
use attitude_bridge::rt::RtRequest;
use attitude_bridge::transport::Role;
use attitude_rt::exit::ExitCause;

/// Runs the check and prints it.
pub fn check(args: &CheckArgs) -> Result<(), Failure> {
    let positive = |v: f64| v > 0.0 && v.is_finite();
    if !positive(args.rate) || !positive(args.seconds) {
        return Err(Failure::Usage("--rate and --seconds must be positive".into()));
    }
    let budget_us = args.budget_us.unwrap_or(5e5 / args.rate);
    let cpus: Vec<usize> = if args.cpu.is_empty() {
        let mut cpus: Vec<usize> = [Role::Plant, Role::Controller].iter().filter_map(|r| RtRequest::automatic(*r, false).cpu).collect();
        cpus.dedup();
        if cpus.is_empty() {
            cpus.push(0);
        }
        cpus
    } else {
        args.cpu.clone()
    };
    let items = checklist(&cpus);
    let measured = wake_ups(&cpus, args.rate, args.seconds);
    let verdict = feasibility(args.rate, budget_us, &measured);
    let report = CheckReport { rate_hz: args.rate, budget_us, items, wake_ups: measured, feasibility: verdict };
    write_json(args.json.as_ref(), &report)?;
    print!("{}", format_check(&report));
    if report.feasibility.feasible {
        Ok(())
    } else {
        Err(Failure::Ended(ExitCause::BudgetMissed, format!("not feasible: {}", report.feasibility.line)))
    }
}
