//! The human-readable per-axis summary printed on the terminal.

use attitude_bridge::attribution::{platform_misses, MissClass};
use attitude_bridge::clock::SpinCalibration;
use attitude_bridge::deadline::{MissKind, MissReport};
use attitude_bridge::latency::LatencySummary;
use attitude_bridge::rt::RtReport;
use attitude_closed_loop::RunReport;
use attitude_rt::exit::ExitCause;
use attitude_rt::processes::{ControllerReport, PlantReport, Verdict, MAX_LISTED_OUTAGES};
use attitude_rt::settings::Mode;
use attitude_wire::validate::{StateRejection, TorqueRejection};
use std::fmt::Write;

/// How a run ended early, if it did: a divergence (found by whom) or another exit cause.
fn ending_lines<C: Copy + Into<ExitCause>>(report: &RunReport<C>) -> String {
    let mut s = String::new();
    if let Some(t) = report.diverged_at {
        let by = match report.diverged_by {
            Some(attitude_closed_loop::DivergedBy::Controller) => "the controller's own state",
            _ => "the plant's state or the applied torque",
        };
        let _ = writeln!(s, "DIVERGED at t = {t:.4} s ({by}): metrics cover the samples before it");
    }
    let cause: ExitCause = report.exit_cause.into();
    if cause != ExitCause::Completed {
        let _ = writeln!(s, "ENDED EARLY ({}): {}; metrics cover the samples before it", cause.code(), report.exit_reason);
    }
    s
}

/// The header of the per-axis numbers the plant judges from its own truth.
fn judged_header() -> String {
    format!(
        "{:<6} {:>11} {:>11} {:>11} {:>8} {:>9} {:>8} {:>9} {:>11} {:>10} {:>10}",
        "axis", "RMSE(λ1)", "RMSE t>4.5", "max|λ1|", "j9", "max|x1|", "kc", "settle s", "∫U²dt", "TV", "TV2"
    )
}

/// One axis' judged numbers under [`judged_header`], '!' after a limit it violated.
fn judged_cells(name: &str, a: &attitude_closed_loop::metrics::AxisMetrics) -> String {
    let flag = |ok: bool| if ok { ' ' } else { '!' };
    format!(
        "{:<6} {:>11.4e} {:>11} {:>10.4e}{} {:>8.4} {:>8.5}{} {:>8.4} {:>9.4} {:>11.4e} {:>10.4} {:>10.4e}",
        name,
        a.rmse_lambda1,
        a.rmse_lambda1_after_4_5s.map_or("—".to_string(), |v| format!("{v:.4e}")),
        a.max_abs_lambda1,
        flag(!a.barrier_violated),
        a.barrier,
        a.max_abs_angle,
        flag(a.angle_within_limit),
        a.angle_limit,
        a.settling_time,
        a.effort,
        a.tv,
        a.tv2,
    )
}

/// Formats a run report as a short header and a per-axis table.
pub fn format_report<C: Copy + Into<ExitCause>>(report: &RunReport<C>) -> String {
    let mut s = String::new();
    let law = report
        .law_settings
        .map_or(String::new(), |l| format!("  adapt {:?}  barrier {:?}  projection {}", l.adapt, l.barrier, if l.projection { "on" } else { "off" }));
    let _ = writeln!(
        s,
        "controller {}  scenario {}  rate {} Hz  samples {}  uncertainty {}  inertia x{}{law}",
        report.controller,
        report.scenario,
        report.rate_hz,
        report.samples,
        if report.uncertainty { "on" } else { "off" },
        report.inertia_scale,
    );
    s.push_str(&ending_lines(report));
    let _ = writeln!(
        s,
        "judged by the plant from its own state and reference; DO RMSE and proj as reported by the controller ({} of {} samples)",
        report.reported_samples, report.samples
    );
    let _ = writeln!(s, "{} {:>10} {:>5}", judged_header(), "DO RMSE", "proj");
    for (name, a) in report.axes.iter() {
        let _ = writeln!(
            s,
            "{} {:>10} {:>5}",
            judged_cells(name, a),
            a.do_rmse.map_or("n/r".to_string(), |v| format!("{v:.4e}")),
            a.projection_hits.map_or("n/r".to_string(), |v| v.to_string()),
        );
    }
    let differences: Vec<String> =
        report.axes.iter().filter_map(|(n, a)| a.reported_lambda1_max_difference.map(|d| format!("{n} {d:.3e}"))).collect();
    if !differences.is_empty() {
        let _ = writeln!(s, "reported λ1 vs the plant's own, largest difference [rad]: {}", differences.join(", "));
    }
    s.push_str(&fault_lines(report));
    let _ = writeln!(s, "{}", tracking_line(report));
    s
}

/// One line per scheduled fault: what the plant judged during its window and after it.
pub fn fault_lines<C>(report: &RunReport<C>) -> String {
    let mut s = String::new();
    let list = |v: &[f64; 3]| v.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>().join(", ");
    for (i, j) in report.faults.iter().enumerate() {
        let back: Vec<String> = j.back_within_barrier_s.iter().map(|b| b.map_or("never".to_string(), |t| format!("{t:.3} s"))).collect();
        let _ = writeln!(
            s,
            "fault {i} ({}): during max|λ1| [{}] rad, {} barrier crossings, {} torques replaced, {} answers rejected; after max|λ1| [{}] rad; back within the barrier after [{}]{}{}",
            super::live_fault::spec_text(&j.fault),
            list(&j.during.max_abs_lambda1),
            j.during.barrier_crossings.iter().sum::<u64>(),
            j.during.torques_replaced,
            j.during.answers_rejected,
            list(&j.after.max_abs_lambda1),
            back.join(", "),
            if j.diverged_in_window { "; DIVERGED in the window" } else { "" },
            if j.aborted_in_window { "; ABORTED in the window" } else { "" },
        );
    }
    s
}

/// The tracking verdict of a run in one line: what the judge applied, and where it failed.
pub fn tracking_line<C>(report: &RunReport<C>) -> String {
    let list = |f: &dyn Fn(&attitude_closed_loop::metrics::AxisMetrics) -> f64| {
        report.axes.iter().map(|(_, a)| format!("{}", f(a))).collect::<Vec<_>>().join(", ")
    };
    let applied = format!(
        "|x1 − ψ1| < j9 [{}] rad and |x1| < kc [{}] rad at every sample, ψ1 the plant's reference (published in every state)",
        list(&|a| a.barrier),
        list(&|a| a.angle_limit)
    );
    let verdict = &report.tracking_verdict;
    if verdict.pass {
        format!("tracking verdict PASS: {applied}")
    } else {
        format!("tracking verdict FAIL ('!') on {}: {applied}", verdict.failed_axes.join(", "))
    }
}

/// Formats the plant's judgement of the controller under test: who it is, the numbers judged
/// from the plant's own truth, apart from those the controller reported, and the verdict.
pub fn format_judged(report: &PlantReport) -> String {
    let run = &report.run;
    let mut s = String::new();
    match &report.controller_identity {
        Some(id) => {
            let _ = writeln!(s, "controller under test: {} (law {}, version {}): {}", id.name, id.law, id.software, id.summary);
        }
        None => {
            let _ = writeln!(s, "controller under test: unknown (it published no identity)");
        }
    }
    let _ = writeln!(s, "scenario {}  rate {} Hz  samples {}", run.scenario, run.rate_hz, run.samples);
    s.push_str(&ending_lines(run));
    let _ = writeln!(s, "judged by the plant from its own state and reference:");
    let _ = writeln!(s, "{}", judged_header());
    for (name, a) in run.axes.iter() {
        let _ = writeln!(s, "{}", judged_cells(name, a));
    }
    if run.reported_samples == 0 {
        let _ = writeln!(s, "reported by the controller: nothing (no diagnostics), so nothing of it is cross-checked");
    } else {
        let _ = writeln!(s, "reported by the controller, not judged ({} of {} samples):", run.reported_samples, run.samples);
        for (name, a) in run.axes.iter() {
            let _ = writeln!(
                s,
                "{:<6} DO RMSE {}  projection hits {}  λ1 vs the plant's: largest difference {} rad, {} samples off by more than {:e} rad",
                name,
                a.do_rmse.map_or("n/r".to_string(), |v| format!("{v:.4e}")),
                a.projection_hits.map_or("n/r".to_string(), |v| v.to_string()),
                a.reported_lambda1_max_difference.map_or("n/r".to_string(), |v| format!("{v:.3e}")),
                a.reported_lambda1_disagreements.map_or("n/r".to_string(), |v| v.to_string()),
                attitude_closed_loop::metrics::LAMBDA1_TOLERANCE,
            );
        }
    }
    s.push_str(&fault_lines(run));
    let _ = writeln!(s, "{}", tracking_line(run));
    s
}

/// Formats the plant's sample counts, throughput, latency, misses and verdict.
pub fn format_plant<R>(report: &PlantReport<R>) -> String {
    let t = &report.transport;
    let mode = match t.mode {
        Mode::Lockstep => "lockstep",
        Mode::Realtime => "realtime",
    };
    let mut s = format!(
        "plant ({mode}, prefix {}): published {} (republished {}), received {}, answered {} ({} found past the budget), late {}, held {}, zeroed {} (longest run without a fresh torque {}), late answers discarded {}, duplicate answers {}, lost {}; {:.3} s wall, {:.0} steps/s, CPU {:.1} %\n",
        t.prefix,
        t.published,
        t.republished,
        t.received,
        t.answered,
        t.answered_past_budget,
        t.late,
        t.held,
        t.zeroed,
        t.worst_consecutive_misses,
        t.late_answers_discarded,
        t.duplicate_answers,
        t.lost,
        t.wall_time_s,
        t.steps_per_s,
        t.cpu_percent
    );
    let r = &t.rejected;
    let _ = writeln!(
        s,
        "plant rejected torques {}: wrong version {}, seq past {}, seq future {}, non-finite {}, over limit {}, echo mismatch {}, bad timestamp {}, refused by controller {}, controller diverged {}, unknown status {}",
        r.total(),
        r[TorqueRejection::WrongVersion],
        r[TorqueRejection::SeqPast],
        r[TorqueRejection::SeqFuture],
        r[TorqueRejection::NonFinite],
        r[TorqueRejection::OverLimit],
        r[TorqueRejection::EchoMismatch],
        r[TorqueRejection::BadTimestamp],
        r[TorqueRejection::ControllerRefused],
        r[TorqueRejection::ControllerDiverged],
        r[TorqueRejection::UnknownStatus]
    );
    /// Outages listed one by one; the rest are summed up.
    const LISTED: usize = 5;
    for o in t.outages.iter().take(LISTED) {
        let _ = writeln!(
            s,
            "controller outage: no torque from t = {:.3} s, detected at t = {:.3} s ({}), {} cycles without control, {}",
            o.from_t,
            o.detected_t,
            if o.peer_dead { "its process is dead" } else { "alive but silent" },
            o.cycles,
            o.resumed_t.map_or("never resumed".to_string(), |t| format!("resumed at t = {t:.3} s"))
        );
    }
    if t.outage_count > LISTED as u64 {
        let rest = &t.outages[LISTED.min(t.outages.len())..];
        let _ = writeln!(
            s,
            "controller outages: {} more; of the {} listed after these, {} with a dead controller, {} cycles without control (the JSON lists the first {})",
            t.outage_count - LISTED as u64,
            rest.len(),
            rest.iter().filter(|o| o.peer_dead).count(),
            rest.iter().map(|o| o.cycles).sum::<u64>(),
            MAX_LISTED_OUTAGES
        );
    }
    if t.stopped_by_signal {
        let _ = writeln!(s, "plant stopped by signal before the end of the run");
    }
    if t.mode == Mode::Realtime {
        s.push_str(&format_margin("plant spin margin", t.spin_margin_us, t.spin_calibration.as_ref(), "--spin-margin-us"));
    }
    s.push_str(&format_timing("plant", &report.realtime, &report.latency, &report.misses));
    s
}

/// Formats the controller's sample counts, latency, misses and verdict.
pub fn format_controller(c: &ControllerReport) -> String {
    let r = &c.counts.rejected;
    let mut s = format!(
        "controller (prefix {}): received {}, published {}, superseded {}, step refused {}, plant lost {}, restarts {}, answered again {}, saturated {}, joined again {}; {:.3} s wall, CPU {:.1} %\n\
         controller rejected states {}: wrong version {}, non-finite {}, angle out of range {}, bad period {}, stale {}, out of order {}\n",
        c.prefix,
        c.counts.received,
        c.counts.published,
        c.counts.superseded,
        c.counts.step_refused,
        c.counts.plant_losses,
        c.counts.restarts,
        c.counts.reanswered,
        c.counts.saturated,
        c.counts.rejoined,
        c.counts.wall_time_s,
        c.counts.cpu_percent,
        r.total(),
        r[StateRejection::WrongVersion],
        r[StateRejection::NonFinite],
        r[StateRejection::AngleOutOfRange],
        r[StateRejection::BadPeriod],
        r[StateRejection::Stale],
        r[StateRejection::OutOfOrder]
    );
    if c.counts.stopped_by_signal {
        s.push_str("controller stopped by signal before the end of the run\n");
    }
    if let Some(margin) = c.hybrid_margin_us {
        s.push_str(&format_margin("controller hybrid margin", margin, c.hybrid_calibration.as_ref(), "--hybrid-margin-us"));
    }
    s.push_str(&format_timing("controller", &c.realtime, &c.latency, &c.misses));
    s
}

/// One line on a margin in force: measured at start-up (`calibration`), or given by `option`.
fn format_margin(what: &str, margin_us: f64, calibration: Option<&SpinCalibration>, option: &str) -> String {
    match calibration {
        Some(c) => format!(
            "{what} {margin_us:.1} µs{}, chosen at start-up: {} sleeps woke late by p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs\n",
            if c.whole_periods { " (the whole period: no sleep)" } else { "" },
            c.sleeps,
            c.p50_ns as f64 / 1000.0,
            c.p99_ns as f64 / 1000.0,
            c.max_ns as f64 / 1000.0
        ),
        None => format!("{what} {margin_us:.1} µs ({option})\n"),
    }
}

fn format_timing(who: &str, realtime: &RtReport, latency: &[LatencySummary], misses: &MissReport) -> String {
    let mut s = format!("{who} {}\n{}\n", realtime.summary(), LatencySummary::header());
    for l in latency {
        let _ = writeln!(s, "{}", l.row());
    }
    let kinds: Vec<String> = misses
        .kinds
        .iter()
        .map(|(kind, c)| {
            let name = kind.name();
            if matches!(kind, MissKind::DeadlineSkipped | MissKind::StateMissing) {
                format!("{name} {} (worst {} at once)", c.count, c.worst)
            } else {
                format!("{name} {} (worst {:.1} µs)", c.count, c.worst as f64 / 1000.0)
            }
        })
        .collect();
    let _ = writeln!(s, "{who} misses {}: {}", misses.total, kinds.join(", "));
    s
}

/// The combined budget verdict line of both processes: the software's PASS/FAIL (its own
/// overruns) and what the platform took; each process prints its own line before it.
pub fn format_verdict(plant: &Verdict, controller: &Verdict) -> String {
    let round_trip = if plant.deadline {
        format!("round trip {} µs", plant.budgets.round_trip_ns / 1000)
    } else {
        "no round-trip deadline (lockstep)".to_string()
    };
    let software = if plant.software_pass && controller.software_pass { "PASS" } else { "FAIL" };
    let (p, c) = (&plant.classes, &controller.classes);
    format!(
        "budget {round_trip}, compute {} µs: software {software} ({} own overruns); platform: {} misses (preempted {}, machine stall {}); peer late {} (charged by the other side)\n",
        controller.budgets.compute_ns / 1000,
        p[MissClass::OwnOverrun] + c[MissClass::OwnOverrun],
        platform_misses(p) + platform_misses(c),
        p[MissClass::Preempted] + c[MissClass::Preempted],
        p[MissClass::MachineStall] + c[MissClass::MachineStall],
        p[MissClass::PeerLate] + c[MissClass::PeerLate]
    )
}
