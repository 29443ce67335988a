//! Why a process loop stopped with an error, and the exit cause each error ends it with.

use crate::exit::ExitCause;
use crate::settings::SettingsError;
use attitude_bridge::transport::TransportError;
use attitude_closed_loop::aborted_reason;
use std::io;

/// Why a process stopped with an error.
#[derive(Debug)]
pub enum ProcessError {
    /// The configuration was refused.
    Config(SettingsError),
    /// The transport failed.
    Transport(TransportError),
    /// The peer did not connect in time.
    NoPeer {
        /// Which peer.
        peer: &'static str,
        /// The prefix waited on.
        prefix: String,
        /// How long we waited [s].
        waited_s: f64,
    },
    /// The peer stopped answering.
    PeerSilent {
        /// Which peer.
        peer: &'static str,
        /// The last seq exchanged.
        last_seq: u64,
        /// How long it was silent [s].
        silent_s: f64,
    },
    /// The peer's node died.
    PeerLost {
        /// Which peer.
        peer: &'static str,
        /// The last seq exchanged.
        last_seq: u64,
        /// How long it had been silent [s].
        silent_s: f64,
    },
    /// The miss policy `abort` stopped the run.
    Aborted {
        /// Consecutive late torques that triggered it.
        consecutive: u32,
        /// The state seq at which it stopped.
        seq: u64,
    },
    /// Writing an output file failed.
    Io(io::Error),
}

impl core::fmt::Display for ProcessError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ProcessError::Config(e) => e.fmt(f),
            ProcessError::Transport(e) => e.fmt(f),
            ProcessError::NoPeer { peer, prefix, waited_s } => {
                write!(f, "no {peer} connected on prefix '{prefix}' within {waited_s} s")
            }
            ProcessError::PeerSilent { peer, last_seq, silent_s } => {
                write!(f, "the {peer} stopped answering after seq {last_seq} (silent for {silent_s} s)")
            }
            ProcessError::PeerLost { peer, last_seq, silent_s } => {
                write!(f, "the {peer} is gone (its process died after seq {last_seq}; noticed after {silent_s:.4} s of silence)")
            }
            ProcessError::Aborted { consecutive, seq } => f.write_str(&aborted_reason(*consecutive, *seq)),
            ProcessError::Io(e) => write!(f, "writing output failed: {e}"),
        }
    }
}

impl std::error::Error for ProcessError {}

/// The exit cause and reason of a process loop that `ended` with an error (`None`: as planned)
/// or was stopped by a signal; `None` when it completed.
pub(super) fn loop_exit(ended: Option<&ProcessError>, stopped_by_signal: bool) -> Option<(ExitCause, String)> {
    match ended {
        Some(e) => Some((e.cause(), e.to_string())),
        None if stopped_by_signal => Some((ExitCause::Stopped, "stopped by SIGINT or SIGTERM".into())),
        None => None,
    }
}

impl ProcessError {
    /// The exit cause of this error.
    pub fn cause(&self) -> ExitCause {
        match self {
            ProcessError::Config(_) => ExitCause::BadConfig,
            ProcessError::Transport(TransportError::RoleTaken { .. }) => ExitCause::RoleTaken,
            ProcessError::Transport(TransportError::IncompatibleLayout { .. }) => ExitCause::Incompatible,
            ProcessError::Transport(_) | ProcessError::Io(_) => ExitCause::Failed,
            ProcessError::NoPeer { .. } => ExitCause::NoPeer,
            ProcessError::PeerSilent { .. } => ExitCause::PeerSilent,
            ProcessError::PeerLost { .. } => ExitCause::PeerLost,
            ProcessError::Aborted { .. } => ExitCause::Aborted,
        }
    }
}

impl From<TransportError> for ProcessError {
    fn from(e: TransportError) -> Self {
        ProcessError::Transport(e)
    }
}
