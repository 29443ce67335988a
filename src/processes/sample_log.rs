//! Where a world's logged samples go: nowhere, streamed to CSV, or kept in memory reserved
//! before the loop and written after it.

use super::process_error::ProcessError;
use super::world::SampleSink;
use crate::sample_csv::{CsvWriter, DiagnosticsColumns, FlightCsv};
use crate::settings::{invalid, Mode};
use attitude_closed_loop::metrics::Sample;
use attitude_closed_loop::quadrotor::QuadSample;
use std::io::{self, BufWriter};
use std::path::PathBuf;

/// Most samples a real-time run keeps in memory for its CSV (about 1 GB).
pub const MAX_KEPT_SAMPLES: u64 = 2_000_000;

/// A world's CSV writer on a file.
pub trait RowCsv<S>: Sized {
    /// Writes the header into `file`.
    fn create(file: BufWriter<std::fs::File>) -> io::Result<Self>;
    /// Writes one sample.
    fn row(&mut self, sample: &S) -> io::Result<()>;
    /// Flushes the file.
    fn done(self) -> io::Result<()>;
}

/// The paper world's columns, the diagnostics named as what the controller reported.
impl RowCsv<Sample> for CsvWriter<BufWriter<std::fs::File>> {
    fn create(file: BufWriter<std::fs::File>) -> io::Result<Self> {
        CsvWriter::with_columns(file, DiagnosticsColumns::Reported)
    }
    fn row(&mut self, sample: &Sample) -> io::Result<()> {
        self.write(sample)
    }
    fn done(self) -> io::Result<()> {
        self.finish().map(drop)
    }
}

/// The quadrotor's closed-loop columns.
impl RowCsv<QuadSample> for FlightCsv<BufWriter<std::fs::File>> {
    fn create(file: BufWriter<std::fs::File>) -> io::Result<Self> {
        FlightCsv::new(file)
    }
    fn row(&mut self, sample: &QuadSample) -> io::Result<()> {
        self.write(sample)
    }
    fn done(self) -> io::Result<()> {
        self.finish()
    }
}

/// The plant's sample log of samples `S` written by `C`.
pub enum SampleLog<S = Sample, C = CsvWriter<BufWriter<std::fs::File>>> {
    /// No CSV.
    Discard,
    /// Lockstep: straight to the file.
    Stream(C),
    /// Real time: into memory reserved up front, no I/O in the loop; written to the path after.
    Keep(Vec<S>, PathBuf),
}

impl<S: Copy, C: RowCsv<S>> SampleSink<S> for SampleLog<S, C> {
    fn open(csv: Option<&PathBuf>, mode: Mode, samples: u64) -> Result<SampleLog<S, C>, ProcessError> {
        let Some(path) = csv else { return Ok(SampleLog::Discard) };
        match mode {
            Mode::Lockstep => {
                let file = std::fs::File::create(path).map_err(ProcessError::Io)?;
                Ok(SampleLog::Stream(C::create(BufWriter::new(file)).map_err(ProcessError::Io)?))
            }
            Mode::Realtime if samples > MAX_KEPT_SAMPLES => Err(ProcessError::Config(invalid(
                "duration",
                "times rate_hz must stay below 2e6 samples for a real-time run with --csv (kept in memory)",
            ))),
            Mode::Realtime => Ok(SampleLog::Keep(Vec::with_capacity(samples as usize), path.clone())),
        }
    }

    fn record(&mut self, sample: &S) -> io::Result<()> {
        match self {
            SampleLog::Discard => Ok(()),
            SampleLog::Stream(csv) => csv.row(sample),
            SampleLog::Keep(samples, _) => {
                samples.push(*sample);
                Ok(())
            }
        }
    }

    fn finish(self) -> io::Result<()> {
        match self {
            SampleLog::Discard => Ok(()),
            SampleLog::Stream(csv) => csv.done(),
            SampleLog::Keep(samples, path) => {
                let mut csv = C::create(BufWriter::new(std::fs::File::create(path)?))?;
                for sample in &samples {
                    csv.row(sample)?;
                }
                csv.done()
            }
        }
    }
}
