//! `monitor`: polls the loops' live statistics ten times a second and shows them, in a
//! terminal UI or as plain lines.

use super::args::MonitorArgs;
use super::monitor_view::{plain_line, render, Monitor};
use super::Failure;
use attitude_bridge::clock::{monotonic_ns, process_cpu_ns};
use attitude_bridge::signal::stop_requested;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind};
use std::time::Duration;

/// How often the statistics are polled and the screen drawn.
const TICK: Duration = Duration::from_millis(100);
/// How often new loops are looked for [ns].
const DISCOVER_NS: u64 = 1_000_000_000;

fn failed(e: impl std::fmt::Display) -> Failure {
    Failure::Run(format!("monitor: {e}"))
}

/// `monitor`: until `--seconds`, `q`, SIGINT or SIGTERM.
pub fn monitor(args: &MonitorArgs) -> Result<(), Failure> {
    if args.seconds.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
        return Err(Failure::Usage("--seconds must be a number > 0".into()));
    }
    let mut monitor = Monitor::new(&args.domain, args.prefix.as_deref());
    let (started, cpu_started) = (monotonic_ns(), process_cpu_ns());
    let until = args.seconds.map(|s| started.saturating_add((s * 1e9) as u64));
    let result = if args.plain { plain(&mut monitor, started, until) } else { screen(&mut monitor, until) };
    let wall = monotonic_ns() - started;
    eprintln!(
        "monitor: CPU {:.1} % of one core over {:.1} s",
        100.0 * (process_cpu_ns() - cpu_started) as f64 / wall.max(1) as f64,
        wall as f64 / 1e9
    );
    result
}

fn done(until: Option<u64>) -> bool {
    stop_requested() || until.is_some_and(|u| monotonic_ns() >= u)
}

/// One line per loop and second.
fn plain(monitor: &mut Monitor, started: u64, until: Option<u64>) -> Result<(), Failure> {
    let mut next_line = started + 1_000_000_000;
    let mut next_discovery = started;
    loop {
        let now = monotonic_ns();
        if now >= next_discovery {
            monitor.discover().map_err(failed)?;
            monitor.refresh_faults(now);
            next_discovery = now + DISCOVER_NS;
        }
        monitor.poll().map_err(failed)?;
        if now >= next_line || done(until) {
            let t = (now - started + 500_000_000) / 1_000_000_000;
            for l in &monitor.loops {
                println!("{}", plain_line(t, l, now));
            }
            next_line += 1_000_000_000;
        }
        if done(until) {
            return Ok(());
        }
        std::thread::sleep(TICK);
    }
}

/// The terminal UI.
fn screen(monitor: &mut Monitor, until: Option<u64>) -> Result<(), Failure> {
    let mut terminal = ratatui::init();
    let result = (|| {
        let mut next_discovery = 0;
        while !done(until) {
            let now = monotonic_ns();
            if now >= next_discovery {
                monitor.discover().map_err(failed)?;
                monitor.refresh_faults(now);
                next_discovery = now + DISCOVER_NS;
            }
            monitor.poll().map_err(failed)?;
            terminal.draw(|frame| render(frame, monitor, now)).map_err(failed)?;
            if event::poll(TICK).map_err(failed)? {
                if let Event::Key(key) = event::read().map_err(failed)? {
                    if key.kind != KeyEventKind::Press {
                        continue;
                    }
                    match key.code {
                        KeyCode::Char('q') | KeyCode::Esc => return Ok(()),
                        KeyCode::Right | KeyCode::Down | KeyCode::Tab => monitor.select(1),
                        KeyCode::Left | KeyCode::Up | KeyCode::BackTab => monitor.select(-1),
                        _ => {}
                    }
                }
            }
        }
        Ok(())
    })();
    ratatui::restore();
    result
}
