//! The one-line live status on the launcher's terminal, refreshed in place once a wall
//! second from the processes' stats (only when stdout is a terminal).

use std::io::IsTerminal as _;
use std::time::{Duration, Instant};

/// The status line of one run.
pub struct StatusLine {
    tty: bool,
    dt_s: f64,
    duration_s: f64,
    last: Option<Instant>,
    plant: Option<ipc::ProcessStats>,
    worst_hop_p99: [u64; 4],
    shown: bool,
}

impl StatusLine {
    /// For a run of `duration_s` at base period `dt_s`.
    pub fn new(dt_s: f64, duration_s: f64) -> Self {
        Self {
            tty: std::io::stdout().is_terminal(),
            dt_s,
            duration_s,
            last: None,
            plant: None,
            worst_hop_p99: [0; 4],
            shown: false,
        }
    }

    /// A process's stats arrived.
    pub fn update(&mut self, s: &ipc::ProcessStats) {
        if s.process == 0 {
            self.plant = Some(*s);
        }
        // Ids 0..4 are the four hops.
        for l in s.lines.iter().filter(|l| (l.measurement as usize) < 4) {
            self.worst_hop_p99[l.measurement as usize] = l.p99;
        }
    }

    /// Redraw, at most once a second.
    pub fn draw(&mut self, frame: u64, misses: u64) {
        if !self.tty
            || self
                .last
                .is_some_and(|t| t.elapsed() < Duration::from_secs(1))
        {
            return;
        }
        self.last = Some(Instant::now());
        let us = |v: u64| v as f64 / 1e3;
        let turn = self
            .plant
            .map(|p| {
                format!(
                    "turnaround p99 {:.0} us max {:.0} us",
                    us(p.lines[0].p99),
                    us(p.lines[0].max)
                )
            })
            .unwrap_or_else(|| "turnaround -".into());
        let hop = self.worst_hop_p99.iter().copied().max().unwrap_or(0);
        let line = format!(
            "t {:.1}/{:.1} s | frame {frame} | {turn} | worst hop p99 {:.0} us | misses {misses}",
            frame as f64 * self.dt_s,
            self.duration_s,
            us(hop)
        );
        runtime::say_inline!("\r{line}\x1b[K");
        self.shown = true;
    }

    /// Erase the line (before the report is printed).
    pub fn clear(&mut self) {
        if self.shown {
            runtime::say_inline!("\r\x1b[K");
        }
    }
}
