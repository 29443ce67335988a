//! `attitude-rt monitor`: the loops running on this host, from their processes' live
//! statistics (`P/stats`, [`attitude_wire::statistics`]), as a terminal UI (ratatui) or as one
//! plain line per loop and second.

use super::live_fault::list_faults;
use attitude_bridge::attribution::MISS_CLASSES;
use attitude_bridge::clock::monotonic_ns;
use attitude_bridge::stats::{loops, StatsSubscriber};
use attitude_bridge::transport::TransportError;
use attitude_wire::statistics::{
    HistogramStats, LatencyStats, StatsSample, TrackingStats, ROLE_PLANT, STATS_FLAG_FIFO, STATS_FLAG_MLOCKED, STATS_FLAG_PACED, STATS_FLAG_TRACKING,
};
use attitude_wire::tally::Cause;
use iceoryx2::prelude::ipc;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Bar, BarChart, BarGroup, Block, Cell, Chart, Dataset, GraphType, Paragraph, Row, Table, Tabs};
use ratatui::Frame;
use std::collections::VecDeque;

/// How long the monitor waits for a plant to list its faults (once a second).
const FAULTS_TIMEOUT: std::time::Duration = std::time::Duration::from_millis(100);

/// Tracking points kept per loop for the plots: a minute at ten snapshots a second.
const HISTORY: usize = 600;
/// A loop whose processes published nothing for this long, without saying that they ended,
/// is shown as silent [ns].
const SILENT_AFTER_NS: u64 = 2_000_000_000;

/// What the monitor knows of one loop: the latest snapshot of each process and the plant's
/// recent samples.
#[derive(Debug, Clone, Default)]
pub struct LoopState {
    /// The loop's service prefix.
    pub prefix: String,
    /// The plant's latest snapshot.
    pub plant: Option<StatsSample>,
    /// The controller's latest snapshot.
    pub controller: Option<StatsSample>,
    /// The plant's recent samples, oldest first.
    pub history: VecDeque<TrackingStats>,
    /// Times a process of the loop started over (a snapshot index that went back).
    pub restarts: u64,
    /// The faults the plant holds, as `attitude-rt fault --list` prints them, with whether
    /// each covers the plant's current sample; `None` until the plant answered.
    pub faults: Option<Vec<(bool, String)>>,
    /// When the last snapshot arrived [ns, CLOCK_MONOTONIC].
    pub heard_ns: u64,
}

/// Whether a loop runs, has ended, or went silent without saying so.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopStatus {
    /// No snapshot yet.
    Waiting,
    /// Snapshots arrive.
    Running,
    /// Its processes published their last snapshot.
    Ended,
    /// Nothing for [`SILENT_AFTER_NS`] and no last snapshot: killed or stalled.
    Silent,
}

impl LoopStatus {
    /// The word shown.
    pub fn name(self) -> &'static str {
        match self {
            LoopStatus::Waiting => "waiting",
            LoopStatus::Running => "running",
            LoopStatus::Ended => "ended",
            LoopStatus::Silent => "silent",
        }
    }
}

impl LoopState {
    /// A loop not heard from yet.
    pub fn new(prefix: &str) -> LoopState {
        LoopState { prefix: prefix.to_string(), ..LoopState::default() }
    }

    /// Takes one snapshot received at `now_ns`.
    pub fn take(&mut self, s: StatsSample, now_ns: u64) {
        let slot = if s.role == ROLE_PLANT { &mut self.plant } else { &mut self.controller };
        if slot.is_some_and(|old| s.seq < old.seq || (old.ended() && !s.ended())) {
            self.restarts += 1;
            if s.role == ROLE_PLANT {
                self.history.clear();
            }
        }
        *slot = Some(s);
        self.heard_ns = now_ns;
        if s.role == ROLE_PLANT && s.flags & STATS_FLAG_TRACKING != 0 && self.history.back().is_none_or(|t| t.t != s.tracking.t) {
            if self.history.len() == HISTORY {
                self.history.pop_front();
            }
            self.history.push_back(s.tracking);
        }
    }

    /// The loop's status at `now_ns`.
    pub fn status(&self, now_ns: u64) -> LoopStatus {
        let snapshots: Vec<&StatsSample> = self.plant.iter().chain(self.controller.iter()).collect();
        if snapshots.is_empty() {
            LoopStatus::Waiting
        } else if snapshots.iter().all(|s| s.ended()) {
            LoopStatus::Ended
        } else if now_ns.saturating_sub(self.heard_ns) > SILENT_AFTER_NS {
            LoopStatus::Silent
        } else {
            LoopStatus::Running
        }
    }

    /// The histogram `name` of either process.
    pub fn histogram(&self, name: &str) -> Option<&HistogramStats> {
        self.plant.iter().chain(self.controller.iter()).find_map(|s| s.histogram(name))
    }
}

/// The loops of one iceoryx2 domain and a subscription to each.
pub struct Monitor {
    domain: String,
    only: Option<String>,
    subscribers: Vec<StatsSubscriber<ipc::Service>>,
    /// The loops seen, in the order found.
    pub loops: Vec<LoopState>,
    /// The loop shown in detail.
    pub selected: usize,
}

impl Monitor {
    /// A monitor of the loops in `domain`, or of `only` that prefix.
    pub fn new(domain: &str, only: Option<&str>) -> Monitor {
        Monitor { domain: domain.to_string(), only: only.map(str::to_string), subscribers: Vec::new(), loops: Vec::new(), selected: 0 }
    }

    /// Subscribes to the loops that appeared since the last call; loops that are gone stay
    /// listed with their last snapshots.
    pub fn discover(&mut self) -> Result<(), TransportError> {
        let found = match &self.only {
            Some(prefix) => vec![prefix.clone()],
            None => loops::<ipc::Service>(&self.domain)?,
        };
        for prefix in found {
            if !self.loops.iter().any(|l| l.prefix == prefix) {
                self.subscribers.push(StatsSubscriber::open(&self.domain, &prefix)?);
                self.loops.push(LoopState::new(&prefix));
            }
        }
        Ok(())
    }

    /// Asks every running plant for the faults it holds (`P/faults`), waiting briefly: a plant
    /// that does not answer keeps what it answered last.
    pub fn refresh_faults(&mut self, now_ns: u64) {
        for state in self.loops.iter_mut().filter(|l| l.plant.is_some() && l.status(now_ns) == LoopStatus::Running) {
            if let Some(listed) = list_faults(&self.domain, &state.prefix, FAULTS_TIMEOUT) {
                state.faults = Some(listed);
            }
        }
    }

    /// Takes every snapshot waiting.
    pub fn poll(&mut self) -> Result<(), TransportError> {
        let now = monotonic_ns();
        for (subscriber, state) in self.subscribers.iter().zip(self.loops.iter_mut()) {
            while let Some(s) = subscriber.try_receive()? {
                state.take(s, now);
            }
        }
        Ok(())
    }

    /// Selects the next (`+1`) or previous (`-1`) loop.
    pub fn select(&mut self, step: isize) {
        let n = self.loops.len();
        if n > 0 {
            self.selected = (self.selected as isize + step).rem_euclid(n as isize) as usize;
        }
    }
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

/// One plain line about `l` at `t_s` seconds: `key=value` fields, latencies in µs.
pub fn plain_line(t_s: u64, l: &LoopState, now_ns: u64) -> String {
    let mut s = format!("t={t_s} prefix={} status={} restarts={}", l.prefix, l.status(now_ns).name(), l.restarts);
    if let Some(faults) = &l.faults {
        s.push_str(&format!(" faults_active={}", faults.iter().filter(|(active, _)| *active).count()));
        for (_, line) in faults.iter().filter(|(active, _)| *active) {
            s.push_str(&format!(" active_fault=\"{line}\""));
        }
    }
    for (who, snapshot) in [("plant", &l.plant), ("controller", &l.controller)] {
        let Some(x) = snapshot else { continue };
        s.push_str(&format!(" {who}_cycles={} {who}_cpu={:.1} {who}_outages={}", x.cycles, x.cpu_percent, x.outages));
        for h in x.histograms.iter().filter(|h| !h.name().is_empty()) {
            let (last, run) = (&h.last_second, &h.total);
            s.push_str(&format!(
                " {n}_last_n={} {n}_last_p50_us={:.2} {n}_last_p99_9_us={:.2} {n}_run_n={} {n}_run_p50_us={:.2} {n}_run_p99_9_us={:.2}",
                last.count,
                us(last.p50_ns),
                us(last.p99_9_ns),
                run.count,
                us(run.p50_ns),
                us(run.p99_9_ns),
                n = h.name()
            ));
        }
        for (class, n) in MISS_CLASSES.iter().zip(x.misses) {
            s.push_str(&format!(" {who}_{}={n}", class.name()));
        }
    }
    s
}

fn stats_cells(l: &LatencyStats) -> [String; 6] {
    [
        l.count.to_string(),
        format!("{:.1}", us(l.p50_ns)),
        format!("{:.1}", us(l.p99_ns)),
        format!("{:.1}", us(l.p99_9_ns)),
        format!("{:.1}", us(l.p99_99_ns)),
        format!("{:.1}", us(l.max_ns)),
    ]
}

fn latency_table(l: &LoopState) -> Table<'static> {
    let header = ["histogram", "window", "n", "p50 µs", "p99 µs", "p99.9 µs", "p99.99 µs", "max µs"];
    let mut rows = Vec::new();
    for h in l.plant.iter().chain(l.controller.iter()).flat_map(|s| s.histograms.iter()).filter(|h| !h.name().is_empty()) {
        for (window, stats) in [("last s", &h.last_second), ("run", &h.total)] {
            let mut cells = vec![Cell::from(h.name().to_string()), Cell::from(window)];
            cells.extend(stats_cells(stats).into_iter().map(Cell::from));
            rows.push(Row::new(cells));
        }
    }
    let widths = [
        Constraint::Length(14),
        Constraint::Length(7),
        Constraint::Length(8),
        Constraint::Length(9),
        Constraint::Length(9),
        Constraint::Length(9),
        Constraint::Length(10),
        Constraint::Length(9),
    ];
    Table::new(rows, widths).header(Row::new(header).style(Style::default().add_modifier(Modifier::BOLD))).block(Block::bordered().title("latency"))
}

fn settings_text(s: &StatsSample) -> String {
    let fifo = if s.flags & STATS_FLAG_FIFO != 0 { format!("FIFO {}", s.fifo_priority) } else { "SCHED_OTHER".into() };
    let cpu = if s.cpu >= 0 { format!("cpu {}", s.cpu) } else { "unpinned".into() };
    let locked = if s.flags & STATS_FLAG_MLOCKED != 0 { "mlocked" } else { "not locked" };
    format!("{fifo}, {cpu}, {locked}")
}

fn state_text(l: &LoopState, now_ns: u64) -> Vec<Line<'static>> {
    let mut lines = vec![Line::from(vec![
        Span::styled(format!("{} ", l.prefix), Style::default().add_modifier(Modifier::BOLD)),
        Span::raw(format!("{}  restarts {}", l.status(now_ns).name(), l.restarts)),
    ])];
    for (who, snapshot) in [("plant", &l.plant), ("controller", &l.controller)] {
        let Some(s) = snapshot else {
            lines.push(Line::from(format!("{who}: no snapshot")));
            continue;
        };
        let rate = if s.period_ns > 0 { 1e9 / s.period_ns as f64 } else { 0.0 };
        let paced = if s.role == ROLE_PLANT {
            if s.flags & STATS_FLAG_PACED != 0 {
                ", real time"
            } else {
                ", lockstep"
            }
        } else {
            ""
        };
        lines.push(Line::from(format!("{who}: {:.0} Hz{paced}, {} cycles, CPU {:.1} %, {}", rate, s.cycles, s.cpu_percent, settings_text(s))));
        let misses: Vec<String> = MISS_CLASSES.iter().zip(s.misses).map(|(c, v)| format!("{} {v}", c.name())).collect();
        let outages = if s.role == ROLE_PLANT { "outages" } else { "plants lost" };
        lines.push(Line::from(format!(
            "  misses: {}; {outages} {}{}",
            misses.join(", "),
            s.outages,
            if s.silent_cycles > 0 { format!(", silent for {} cycles", s.silent_cycles) } else { String::new() }
        )));
    }
    if l.plant.is_some() {
        lines.push(Line::from(faults_text(l)));
    }
    lines
}

/// The faults line of a loop: the active ones first.
fn faults_text(l: &LoopState) -> String {
    match &l.faults {
        None => "faults: not asked yet".to_string(),
        Some(f) if f.is_empty() => "faults: none".to_string(),
        Some(f) => {
            let listed: Vec<String> = f.iter().map(|(active, line)| format!("{}{line}", if *active { "ACTIVE " } else { "" })).collect();
            format!("faults: {}", listed.join("; "))
        }
    }
}

fn percentile_bars(h: Option<&HistogramStats>) -> BarChart<'static> {
    let bars: Vec<Bar> = match h {
        Some(h) => {
            let t = &h.total;
            [("p50", t.p50_ns), ("p90", t.p90_ns), ("p99", t.p99_ns), ("p99.9", t.p99_9_ns), ("p99.99", t.p99_99_ns), ("max", t.max_ns)]
                .into_iter()
                .map(|(label, ns)| Bar::default().label(Line::from(label)).value(ns / 1000).text_value(format!("{:.0}", us(ns))))
                .collect()
        }
        None => Vec::new(),
    };
    BarChart::default().block(Block::bordered().title("round trip over the run, µs")).bar_width(6).bar_gap(1).data(BarGroup::default().bars(&bars))
}

/// Bounds of `values` with a margin, never empty.
fn bounds(values: impl Iterator<Item = f64>) -> [f64; 2] {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return [-1.0, 1.0];
    }
    let pad = ((hi - lo) * 0.1).max(1e-3);
    [lo - pad, hi + pad]
}

/// One line of a chart: its name, its colour and its points.
type Series = (&'static str, Color, Vec<(f64, f64)>);

fn axis_chart<'a>(title: String, series: &'a [Series], x: [f64; 2], y: [f64; 2]) -> Chart<'a> {
    let datasets = series
        .iter()
        .map(|(name, color, points)| {
            Dataset::default().name(*name).marker(Marker::Braille).graph_type(GraphType::Line).style(Style::default().fg(*color)).data(points)
        })
        .collect();
    Chart::new(datasets)
        .block(Block::bordered().title(title))
        .x_axis(Axis::default().bounds(x).labels([format!("{:.1}", x[0]), format!("{:.1} s", x[1])]))
        .y_axis(Axis::default().bounds(y).labels([format!("{:.2}", y[0]), format!("{:.2}", y[1])]))
}

/// Draws the whole screen.
pub fn render(frame: &mut Frame, monitor: &Monitor, now_ns: u64) {
    let [tabs_area, top, middle, plots, help] =
        Layout::vertical([Constraint::Length(3), Constraint::Length(8), Constraint::Length(14), Constraint::Min(8), Constraint::Length(1)])
            .areas(frame.area());
    let names: Vec<String> = monitor.loops.iter().map(|l| format!("{} ({})", l.prefix, l.status(now_ns).name())).collect();
    let tabs = Tabs::new(names)
        .select(monitor.selected)
        .highlight_style(Style::default().add_modifier(Modifier::REVERSED))
        .block(Block::bordered().title("loops on this host"));
    frame.render_widget(tabs, tabs_area);
    frame.render_widget(Paragraph::new("←/→ select a loop   q quit"), help);
    let Some(l) = monitor.loops.get(monitor.selected) else {
        frame.render_widget(Paragraph::new("no loop publishes statistics yet").block(Block::bordered()), top);
        return;
    };
    frame.render_widget(Paragraph::new(state_text(l, now_ns)).block(Block::bordered().title("loop")), top);
    let [table_area, bars_area] = Layout::horizontal([Constraint::Min(80), Constraint::Length(44)]).areas(middle);
    frame.render_widget(latency_table(l), table_area);
    frame.render_widget(percentile_bars(l.histogram("round_trip")), bars_area);
    render_plots(frame, l, plots);
}

/// Per axis angle against set-point, reference and barrier, and the torques against the limit.
fn render_plots(frame: &mut Frame, l: &LoopState, area: Rect) {
    let Some(last) = l.history.back() else {
        frame.render_widget(Paragraph::new("no samples of the plant yet").block(Block::bordered().title("tracking")), area);
        return;
    };
    let x = [l.history.front().map_or(0.0, |t| t.t), last.t.max(l.history.front().map_or(0.0, |t| t.t) + 1e-3)];
    let areas = Layout::horizontal([Constraint::Ratio(1, 4); 4]).split(area);
    for (i, axis) in ["roll", "pitch", "yaw"].into_iter().enumerate() {
        let line = |f: &dyn Fn(&TrackingStats) -> f64| l.history.iter().map(|t| (t.t, f(t))).collect::<Vec<_>>();
        let limit = last.angle_limit[i];
        let series = vec![
            ("angle", Color::Cyan, line(&|t| t.angle[i])),
            ("set-point", Color::Yellow, line(&|t| t.setpoint[i])),
            ("reference", Color::Green, line(&|t| t.reference[i])),
            ("barrier", Color::Red, vec![(x[0], limit), (x[1], limit)]),
        ];
        let y = bounds(series.iter().flat_map(|(_, _, p)| p.iter().map(|(_, v)| *v)));
        frame.render_widget(axis_chart(format!("{axis} angle, rad (barrier {limit})"), &series, x, y), areas[i]);
    }
    let limit = last.torque_limit;
    let torque = |i: usize| l.history.iter().map(|t| (t.t, t.torque[i])).collect::<Vec<_>>();
    let series = vec![
        ("roll", Color::Cyan, torque(0)),
        ("pitch", Color::Yellow, torque(1)),
        ("yaw", Color::Green, torque(2)),
        ("limit", Color::Red, vec![(x[0], limit), (x[1], limit)]),
        ("-limit", Color::Red, vec![(x[0], -limit), (x[1], -limit)]),
    ];
    let y = bounds(series.iter().take(3).flat_map(|(_, _, p)| p.iter().map(|(_, v)| *v)));
    frame.render_widget(axis_chart(format!("torque, N·m (limit ±{limit})"), &series, x, y), areas[3]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use attitude_wire::statistics::{ROLE_CONTROLLER, STATS_FLAG_ENDED};
    use ratatui::backend::TestBackend;
    use ratatui::Terminal;

    fn snapshot(role: u32, seq: u64, names: &[&str]) -> StatsSample {
        let mut s = StatsSample::new(role);
        s.seq = seq;
        s.period_ns = 1_000_000;
        s.cycles = 2500;
        for (slot, name) in names.iter().enumerate() {
            s.histograms[slot].name[..name.len()].copy_from_slice(name.as_bytes());
            s.histograms[slot].total =
                LatencyStats { count: 2500, p50_ns: 7_125, p90_ns: 9_000, p99_ns: 12_250, p99_9_ns: 31_500, p99_99_ns: 812_000, max_ns: 903_000 };
            s.histograms[slot].last_second = LatencyStats { count: 1000, p50_ns: 6_875, p99_9_ns: 25_000, ..LatencyStats::default() };
        }
        s.misses = [0, 3, 17, 5];
        s
    }

    fn screen(monitor: &Monitor) -> String {
        let mut terminal = Terminal::new(TestBackend::new(160, 48)).unwrap();
        terminal.draw(|f| render(f, monitor, 0)).unwrap();
        let buffer = terminal.backend().buffer().clone();
        (0..buffer.area.height).map(|y| (0..buffer.area.width).map(|x| buffer[(x, y)].symbol().to_string()).collect::<String>() + "\n").collect()
    }

    #[test]
    fn the_screen_shows_the_snapshots_numbers() {
        let mut monitor = Monitor::new("", None);
        let mut l = LoopState::new("bench-a");
        let mut plant = snapshot(ROLE_PLANT, 4, &["round_trip", "wake_up_error"]);
        plant.flags |= STATS_FLAG_PACED | STATS_FLAG_TRACKING;
        for k in 0..20 {
            plant.tracking.t = k as f64 * 0.1;
            plant.tracking.angle = [0.3, 0.25, 0.2];
            plant.tracking.angle_limit = [0.5, 0.4, 0.3];
            plant.tracking.torque_limit = 5.0;
            l.take(plant, 0);
        }
        l.take(snapshot(ROLE_CONTROLLER, 4, &["compute"]), 0);
        monitor.loops.push(l);
        monitor.loops.push(LoopState::new("bench-b"));
        let text = screen(&monitor);
        for expected in ["bench-a (running)", "bench-b (waiting)", "round_trip", "compute", "7.1", "12.2", "31.5", "812.0", "903.0", "6.9", "25.0"] {
            assert!(text.contains(expected), "{expected} missing from\n{text}");
        }
        assert!(text.contains("preempted 3, machine_stall 17, peer_late 5"), "{text}");
        assert!(text.contains("1000 Hz, real time, 2500 cycles"), "{text}");
        assert!(text.contains("roll angle, rad (barrier 0.5)") && text.contains("torque, N·m (limit ±5)"), "{text}");
        // The arrow keys move the selection round the loops.
        monitor.select(1);
        assert!(screen(&monitor).contains("bench-b "), "{text}");
        monitor.select(1);
        assert_eq!(monitor.selected, 0);
    }

    #[test]
    fn a_loop_that_ends_restarts_or_goes_silent_says_so() {
        let mut l = LoopState::new("p");
        assert_eq!(l.status(0), LoopStatus::Waiting);
        l.take(snapshot(ROLE_PLANT, 10, &[]), 0);
        assert_eq!(l.status(SILENT_AFTER_NS), LoopStatus::Running);
        assert_eq!(l.status(SILENT_AFTER_NS + 1), LoopStatus::Silent);
        let mut last = snapshot(ROLE_PLANT, 11, &[]);
        last.flags |= STATS_FLAG_ENDED;
        l.take(last, 5);
        assert_eq!(l.status(u64::MAX), LoopStatus::Ended);
        // A new plant under the same prefix starts its snapshots at 0 again.
        l.take(snapshot(ROLE_PLANT, 0, &[]), 6);
        assert_eq!((l.status(6), l.restarts), (LoopStatus::Running, 1));
        let line = plain_line(3, &l, 6);
        assert!(line.starts_with("t=3 prefix=p status=running restarts=1 plant_cycles=2500"), "{line}");
        assert!(line.contains("plant_machine_stall=17") && line.contains("plant_peer_late=5"), "{line}");
    }
}
