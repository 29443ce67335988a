//! Where and how a run is recorded: the file and its chunk compression.

use super::ring_capacity;
use std::path::PathBuf;

/// The chunk compression of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Compression {
    /// Chunks as they are.
    None,
    /// zstd chunks: the smallest files, the slowest writer.
    Zstd,
    /// lz4 chunks: a writer five times faster than zstd's (docs/recording.md).
    #[default]
    Lz4,
}

impl Compression {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Compression::None => "none",
            Compression::Zstd => "zstd",
            Compression::Lz4 => "lz4",
        }
    }

    pub(super) fn mcap(self) -> Option<mcap::Compression> {
        match self {
            Compression::None => None,
            Compression::Zstd => Some(mcap::Compression::Zstd),
            Compression::Lz4 => Some(mcap::Compression::Lz4),
        }
    }
}

/// Where and how to record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordTarget {
    /// The MCAP file.
    pub path: PathBuf,
    /// Its chunk compression.
    pub compression: Compression,
    /// The ring's capacity in records instead of [`ring_capacity`]'s (a test setting).
    pub ring: Option<usize>,
}

impl RecordTarget {
    /// Recording to `path` with `compression` and the ring of the rate in force.
    pub fn new(path: PathBuf, compression: Compression) -> RecordTarget {
        RecordTarget { path, compression, ring: None }
    }

    /// The ring's capacity for a loop at `period_ns`.
    pub(super) fn capacity(&self, period_ns: u64) -> usize {
        self.ring.unwrap_or_else(|| ring_capacity(period_ns)).max(1)
    }
}
