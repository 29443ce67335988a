//! PNG figures in the style of the paper's Figs. 3–8, and the latency distribution of a
//! real-time run, drawn with plotters.

use attitude_bridge::latency::LatencySummary;
use attitude_closed_loop::metrics::Sample;
use plotters::prelude::*;
use std::path::Path;

/// One curve: a label, a colour and its points.
pub struct Curve<'a> {
    /// Legend text.
    pub label: &'a str,
    /// Line colour.
    pub color: RGBColor,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

/// A horizontal line drawn across a panel (barriers, limits, set-points).
pub struct Level<'a> {
    /// Legend text.
    pub label: &'a str,
    /// The y value.
    pub y: f64,
    /// Line colour.
    pub color: RGBColor,
}

/// One panel of a figure.
pub struct Panel<'a> {
    /// Title above the panel.
    pub title: String,
    /// y-axis label with unit.
    pub y_label: &'a str,
    /// The curves.
    pub curves: Vec<Curve<'a>>,
    /// Horizontal reference lines.
    pub levels: Vec<Level<'a>>,
    /// A stretch of x shaded behind the curves (a fault's window), with its legend text.
    pub shaded: Option<(f64, f64, &'a str)>,
}

/// The colours of the three controllers, in `Law::ALL` order.
pub const LAW_COLORS: [RGBColor; 3] = [RGBColor(0, 90, 181), RGBColor(220, 50, 32), RGBColor(40, 160, 40)];
/// The colour of barrier and limit lines (the paper's purple).
pub const BARRIER_COLOR: RGBColor = RGBColor(128, 0, 128);

fn range(panel: &Panel) -> (f64, f64, f64, f64) {
    let xs = panel.curves.iter().flat_map(|c| c.points.iter().map(|p| p.0));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let ys = panel.curves.iter().flat_map(|c| c.points.iter().map(|p| p.1)).chain(panel.levels.iter().map(|l| l.y)).filter(|y| y.is_finite());
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    let pad = ((y1 - y0) * 0.08).max(1e-12);
    (x0, x1.max(x0 + 1e-9), y0 - pad, y1 + pad)
}

/// Draws panels stacked vertically, sharing the x axis label, into a PNG.
pub fn draw(path: &Path, x_label: &str, panels: &[Panel]) -> Result<(), String> {
    let height = 380 * panels.len() as u32;
    let root = BitMapBackend::new(path, (1100, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let (x0, x1, y0, y1) = range(panel);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(panel.y_label)
            .label_style(("sans-serif", 15))
            .y_label_formatter(&|v| match v.abs() < (y1 - y0) * 1e-9 {
                true => "0".to_string(),
                false if y1.abs().max(y0.abs()) >= 0.01 => format!("{v:.3}"),
                false => format!("{v:.1e}"),
            })
            .draw()
            .map_err(|e| e.to_string())?;
        if let Some((from, to, label)) = panel.shaded {
            let shade = RGBColor(255, 200, 120).mix(0.45);
            chart
                .draw_series([Rectangle::new([(from.max(x0), y0), (to.min(x1), y1)], shade.filled())])
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], shade.filled()));
        }
        for level in &panel.levels {
            let color = level.color;
            chart
                .draw_series(LineSeries::new([(x0, level.y), (x1, level.y)], color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(level.label)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        for curve in &panel.curves {
            let color = curve.color;
            chart
                .draw_series(LineSeries::new(curve.points.iter().copied(), color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(curve.label)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// A curve of one per-sample quantity of a run.
pub fn curve<'a>(label: &'a str, color: RGBColor, samples: &[Sample], value: impl Fn(&Sample) -> f64) -> Curve<'a> {
    curve_within(label, color, samples, (f64::NEG_INFINITY, f64::INFINITY), value)
}

/// A curve of one per-sample quantity of a run, over the samples whose time is within `span`
/// [s].
pub fn curve_within<'a>(label: &'a str, color: RGBColor, samples: &[Sample], span: (f64, f64), value: impl Fn(&Sample) -> f64) -> Curve<'a> {
    let within: Vec<&Sample> = samples.iter().filter(|s| (span.0..=span.1).contains(&s.t)).collect();
    // Every sample up to 4000 points, then thinned evenly: enough for a 1100-pixel-wide plot.
    let step = (within.len() / 4000).max(1);
    Curve { label, color, points: within.iter().step_by(step).map(|s| (s.t, value(s))).collect() }
}

/// The percentile distribution of latency histograms: latency on a log axis at p50, p90, p99,
/// p99.9, p99.99 and the maximum, evenly spaced as the usual HdrHistogram plot spaces them.
pub fn draw_latency(path: &Path, title: &str, summaries: &[LatencySummary]) -> Result<(), String> {
    let root = BitMapBackend::new(path, (1100, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    // The percentiles at evenly spaced ticks, named as a reader looks them up.
    let points = |s: &LatencySummary| {
        [s.stats.p50_ns, s.stats.p90_ns, s.stats.p99_ns, s.stats.p99_9_ns, s.stats.p99_99_ns, s.stats.max_ns]
            .into_iter()
            .enumerate()
            .map(|(i, ns)| (i as i32, (ns as f64 / 1000.0).max(0.01)))
            .collect::<Vec<_>>()
    };
    let y_max = summaries.iter().flat_map(|s| points(s).into_iter().map(|p| p.1)).fold(1.0, f64::max) * 2.0;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d(-1i32..6i32, (0.01..y_max).log_scale())
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_labels(8)
        .x_label_formatter(&|i| PERCENTILE_NAMES.get(*i as usize).filter(|_| *i >= 0).map_or(String::new(), |n| n.to_string()))
        .x_desc("percentile")
        .y_desc("latency [µs]")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| e.to_string())?;
    let palette =
        [LAW_COLORS[0], LAW_COLORS[1], LAW_COLORS[2], BARRIER_COLOR, RGBColor(230, 140, 0), BLACK, RGBColor(0, 170, 170), RGBColor(150, 90, 40)];
    for (summary, color) in summaries.iter().zip(palette.iter().cycle()) {
        let color = *color;
        chart
            .draw_series(LineSeries::new(points(summary), color.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(format!("{} ({} samples)", summary.name, summary.stats.count))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
        chart.draw_series(points(summary).into_iter().map(|p| Circle::new(p, 4, color.filled()))).map_err(|e| e.to_string())?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present().map_err(|e| e.to_string())
}

/// The x ticks of the latency plot, in order.
const PERCENTILE_NAMES: [&str; 6] = ["p50", "p90", "p99", "p99.9", "p99.99", "max"];

/// Draws the chart's series labels at `position`, in the style of every figure.
fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(position)
        .draw()
        .map_err(|e| e.to_string())
}

/// One miss on the plot of misses over time.
#[derive(Debug, Clone, PartialEq)]
pub struct MissPoint {
    /// Time since the first cycle [s].
    pub t_s: f64,
    /// Lateness over the budget [µs] (counted misses: a period per state or deadline).
    pub excess_us: f64,
    /// The class it is charged to (`attribution::MissClass::name`).
    pub class: String,
    /// Whether the plant (else the controller) missed.
    pub plant: bool,
}

/// Misses over time, lateness on a log scale, one colour per class; the plant's as filled
/// circles, the controller's as open ones.
pub fn draw_misses(path: &Path, title: &str, misses: &[MissPoint], duration_s: f64) -> Result<(), String> {
    let root = BitMapBackend::new(path, (1100, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let y_max = misses.iter().map(|m| m.excess_us).fold(10.0, f64::max) * 2.0;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..duration_s.max(1e-3), (0.1..y_max).log_scale())
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("lateness over budget [µs]")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| e.to_string())?;
    let classes = [
        ("own_overrun", RGBColor(220, 50, 32)),
        ("preempted", RGBColor(230, 140, 0)),
        ("machine_stall", RGBColor(0, 90, 181)),
        ("peer_late", RGBColor(128, 128, 128)),
    ];
    for (class, color) in classes {
        let of_class: Vec<&MissPoint> = misses.iter().filter(|m| m.class == class).collect();
        let at = |m: &MissPoint| (m.t_s, m.excess_us.max(0.1));
        chart
            .draw_series(of_class.iter().map(|m| Circle::new(at(m), 4, if m.plant { color.filled() } else { color.stroke_width(1) })))
            .map_err(|e| e.to_string())?
            .label(format!("{class} ({})", of_class.len()))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    root.present().map_err(|e| e.to_string())
}
