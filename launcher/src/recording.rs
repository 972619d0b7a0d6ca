//! Where a run is recorded, and what the recorder reported.

use crate::children::ChildExit;
use runtime::report::{Report, StageReport};

use std::path::PathBuf;

pub use runtime::rrd::RrdCompression as Compression;

/// Where the recorder sends the run (no recorder when all are off).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Recording {
    /// `.rrd` file to write.
    pub file: Option<PathBuf>,
    /// Start a local viewer and stream to it.
    pub spawn: bool,
    /// Stream to a running viewer at this URL.
    pub connect: Option<String>,
    /// How the file is compressed.
    pub compression: Compression,
}

impl Recording {
    /// Whether a recorder runs at all.
    pub fn enabled(&self) -> bool {
        self.file.is_some() || self.spawn || self.connect.is_some()
    }

    /// The recorder's arguments.
    pub fn args(&self) -> Vec<std::ffi::OsString> {
        let mut a = Vec::new();
        if let Some(f) = &self.file {
            a.push("--record".into());
            a.push(f.clone().into_os_string());
            a.push("--compression".into());
            a.push(self.compression.arg().into());
        }
        if self.spawn {
            a.push("--spawn".into());
        }
        if let Some(u) = &self.connect {
            a.push("--connect".into());
            a.push(u.into());
        }
        a
    }
}

pub use rundir::run::RecordingSummary;

/// The `recording` object of a summary, from the recorder's exit and report.
pub fn recording_summary(exit: &ChildExit, report: Option<&Report>) -> RecordingSummary {
    let r = match report.map(|r| &r.extra) {
        Some(StageReport::Recorder(r)) => r.clone(),
        _ => Default::default(),
    };
    RecordingSummary {
        file: r.file,
        timing_file: r.timing_file,
        samples_per_topic: r.samples_per_topic,
        dropped: r.dropped,
        rows: r.rows,
        complete: r.complete,
        status: report.map(|r| r.status),
        exit: exit.describe(),
    }
}
