//! Latency histograms sized before the loop, recorded without allocation, summarized after it.

use attitude_wire::statistics::LatencyStats;
use base64::Engine;
use hdrhistogram::serialization::interval_log::{IntervalLogIterator, IntervalLogWriterBuilder, LogEntry, Tag};
use hdrhistogram::serialization::{Deserializer, V2Serializer};
use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};
use std::io;
use std::time::{Duration, SystemTime};

/// Largest value a histogram resolves; larger ones are recorded as this [ns] (10 s).
pub const HIGHEST_NS: u64 = 10_000_000_000;

/// A latency histogram in nanoseconds, 3 significant digits, fixed size.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    name: &'static str,
    histogram: Histogram<u64>,
}

/// The percentiles of one named histogram, as the reports carry them (the numbers flattened
/// beside the name in JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// What was measured.
    pub name: String,
    /// Its percentiles [ns].
    #[serde(flatten)]
    pub stats: LatencyStats,
}

impl LatencyHistogram {
    /// An empty histogram covering 1 ns to [`HIGHEST_NS`], allocated now.
    pub fn new(name: &'static str) -> LatencyHistogram {
        let mut histogram = Histogram::new_with_bounds(1, HIGHEST_NS, 3).expect("constant bounds are valid");
        histogram.auto(false);
        LatencyHistogram { name, histogram }
    }

    /// Records one value [ns], clamped to the histogram's range; never allocates.
    #[inline]
    pub fn record(&mut self, ns: u64) {
        self.histogram.saturating_record(ns.max(1));
    }

    /// Forgets every value recorded; never allocates.
    pub fn reset(&mut self) {
        self.histogram.reset();
    }

    /// Adds every value of `other` (pooling runs: the percentiles of all their values).
    pub fn add(&mut self, other: &LatencyHistogram) {
        self.histogram.add(&other.histogram).expect("histograms of one range add");
    }

    /// The histogram tagged `name` in an interval log that [`write_interval_log`] wrote, all its
    /// intervals added.
    pub fn from_interval_log(log: &[u8], name: &'static str) -> io::Result<LatencyHistogram> {
        let mut pooled = LatencyHistogram::new(name);
        let mut found = false;
        for entry in IntervalLogIterator::new(log) {
            let entry = entry.map_err(|e| io::Error::other(format!("interval log: {e:?}")))?;
            let LogEntry::Interval(interval) = entry else { continue };
            if interval.tag().map(|t| t.as_str()) != Some(name) {
                continue;
            }
            let bytes = base64::engine::general_purpose::STANDARD
                .decode(interval.encoded_histogram())
                .map_err(|e| io::Error::other(format!("interval log, {name}: {e}")))?;
            let h: Histogram<u64> =
                Deserializer::new().deserialize(&mut bytes.as_slice()).map_err(|e| io::Error::other(format!("interval log, {name}: {e:?}")))?;
            pooled.histogram.add(&h).map_err(|e| io::Error::other(format!("interval log, {name}: {e:?}")))?;
            found = true;
        }
        if found {
            Ok(pooled)
        } else {
            Err(io::Error::other(format!("the interval log has no histogram tagged {name}")))
        }
    }

    /// The percentiles, never allocating.
    pub fn stats(&self) -> LatencyStats {
        let h = &self.histogram;
        let q = |quantile: f64| if h.is_empty() { 0 } else { h.value_at_quantile(quantile) };
        LatencyStats {
            count: h.len(),
            p50_ns: q(0.5),
            p90_ns: q(0.9),
            p99_ns: q(0.99),
            p99_9_ns: q(0.999),
            p99_99_ns: q(0.9999),
            max_ns: if h.is_empty() { 0 } else { h.max() },
        }
    }

    /// The percentiles under the histogram's name.
    pub fn summary(&self) -> LatencySummary {
        LatencySummary { name: self.name.to_string(), stats: self.stats() }
    }
}

impl LatencySummary {
    /// One aligned table row in microseconds.
    pub fn row(&self) -> String {
        let [p50, p90, p99, p99_9, p99_99, max] = self.stats.percentiles_us();
        format!("{:<26} {:>9} {p50:>9.2} {p90:>9.2} {p99:>9.2} {p99_9:>9.2} {p99_99:>9.2} {max:>10.2}", self.name, self.stats.count,)
    }

    /// The header matching [`LatencySummary::row`].
    pub fn header() -> String {
        format!("{:<26} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}", "latency [µs]", "count", "p50", "p90", "p99", "p99.9", "p99.99", "max")
    }
}

/// Writes the histograms as one HdrHistogram V2 interval log (values in ns, max in µs), one
/// tagged interval per histogram covering the run, readable by the standard HdrHistogram tools.
pub fn write_interval_log(out: &mut impl io::Write, started: SystemTime, duration: Duration, histograms: &[&LatencyHistogram]) -> io::Result<()> {
    let mut serializer = V2Serializer::new();
    let mut builder = IntervalLogWriterBuilder::new();
    builder
        .add_comment("attitude-rt latency histograms, values in nanoseconds")
        .with_start_time(started)
        .with_base_time(started)
        .with_max_value_divisor(1000.0);
    let mut log = builder.begin_log_with(out, &mut serializer)?;
    for h in histograms {
        let tag = Tag::new(h.name).ok_or_else(|| io::Error::other(format!("invalid tag {}", h.name)))?;
        log.write_histogram(&h.histogram, Duration::ZERO, duration, Some(tag)).map_err(|e| io::Error::other(format!("{e:?}")))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};

    #[test]
    fn percentiles_follow_the_recorded_values() {
        let mut h = LatencyHistogram::new("round_trip");
        for v in 1..=10_000u64 {
            h.record(v * 1000);
        }
        let s = h.stats();
        assert_eq!(s.count, 10_000);
        assert!((s.p50_ns as f64 - 5_000_000.0).abs() / 5e6 < 1e-3, "{}", s.p50_ns);
        assert!((s.p99_ns as f64 - 9_900_000.0).abs() / 9.9e6 < 1e-3);
        assert!((s.max_ns as f64 - 10_000_000.0).abs() / 1e7 < 1e-3);
    }

    #[test]
    fn out_of_range_values_saturate_instead_of_failing() {
        let mut h = LatencyHistogram::new("wake_up_error");
        h.record(0);
        h.record(u64::MAX);
        assert_eq!(h.stats().count, 2);
        assert!(h.stats().max_ns >= HIGHEST_NS / 2);
    }

    #[test]
    fn interval_log_reads_back_with_its_tags() {
        let mut a = LatencyHistogram::new("round_trip");
        let mut b = LatencyHistogram::new("compute");
        a.record(1500);
        b.record(300);
        b.record(400);
        let mut log = Vec::new();
        write_interval_log(&mut log, SystemTime::UNIX_EPOCH, Duration::from_secs(60), &[&a, &b]).unwrap();
        let text = String::from_utf8(log.clone()).unwrap();
        assert!(text.contains("#[StartTime:") && text.contains("Tag=round_trip"), "{text}");
        let tags: Vec<String> = IntervalLogIterator::new(&log)
            .filter_map(|e| match e.unwrap() {
                LogEntry::Interval(h) => h.tag().map(|t| t.as_str().to_string()),
                _ => None,
            })
            .collect();
        assert_eq!(tags, ["round_trip", "compute"]);
        let read = LatencyHistogram::from_interval_log(&log, "compute").unwrap();
        assert_eq!(read.stats(), b.stats());
        let mut pooled = read.clone();
        pooled.add(&LatencyHistogram::from_interval_log(&log, "round_trip").unwrap());
        assert_eq!(pooled.stats().count, 3);
        assert!(LatencyHistogram::from_interval_log(&log, "wake_up_error").is_err());
    }
}
