//! Where the paper world's logged samples go: nowhere, streamed to CSV, or kept in memory reserved
//! before the loop and written after it.

use super::process_error::ProcessError;
use super::world::SampleSink;
use crate::sample_csv::{CsvWriter, DiagnosticsColumns};
use crate::settings::{invalid, Mode};
use attitude_closed_loop::metrics::Sample;
use std::io;
use std::path::PathBuf;

/// Most samples a real-time run keeps in memory for its CSV (about 1 GB).
pub const MAX_KEPT_SAMPLES: u64 = 2_000_000;

/// The plant's sample log.
pub enum SampleLog {
    /// No CSV.
    Discard,
    /// Lockstep: straight to the file.
    Stream(CsvWriter<io::BufWriter<std::fs::File>>),
    /// Real time: into memory reserved up front, no I/O in the loop; written to the path after.
    Keep(Vec<Sample>, PathBuf),
}

impl SampleSink<Sample> for SampleLog {
    fn open(csv: Option<&PathBuf>, mode: Mode, samples: u64) -> Result<SampleLog, ProcessError> {
        let Some(path) = csv else { return Ok(SampleLog::Discard) };
        match mode {
            Mode::Lockstep => {
                let file = std::fs::File::create(path).map_err(ProcessError::Io)?;
                Ok(SampleLog::Stream(CsvWriter::with_columns(io::BufWriter::new(file), DiagnosticsColumns::Reported).map_err(ProcessError::Io)?))
            }
            Mode::Realtime if samples > MAX_KEPT_SAMPLES => Err(ProcessError::Config(invalid(
                "duration",
                "times rate_hz must stay below 2e6 samples for a real-time run with --csv (kept in memory)",
            ))),
            Mode::Realtime => Ok(SampleLog::Keep(Vec::with_capacity(samples as usize), path.clone())),
        }
    }

    fn record(&mut self, sample: &Sample) -> io::Result<()> {
        match self {
            SampleLog::Discard => Ok(()),
            SampleLog::Stream(csv) => csv.write(sample),
            SampleLog::Keep(samples, _) => {
                samples.push(*sample);
                Ok(())
            }
        }
    }

    fn finish(self) -> io::Result<()> {
        match self {
            SampleLog::Discard => Ok(()),
            SampleLog::Stream(csv) => csv.finish().map(drop),
            SampleLog::Keep(samples, path) => {
                let mut csv = CsvWriter::with_columns(io::BufWriter::new(std::fs::File::create(path)?), DiagnosticsColumns::Reported)?;
                for sample in &samples {
                    csv.write(sample)?;
                }
                csv.finish().map(drop)
            }
        }
    }
}
