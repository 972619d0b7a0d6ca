//! `controller.csv`: one row per step the controller computed, in the order its commands
//! arrived, whether or not the command reached the chain in time. In real time a command
//! that came after its frame was rebuilt shows in `trajectory.csv` only as the command in
//! force later (its frame has `controller_step = 0`); this file still has it, so the
//! controller's whole output sequence is on record and `hil replay` can feed the same
//! steps. Columns are [`Column`]s: read it back with [`Trajectory::parse`] and
//! [`columns`].
//!
//! [`Trajectory::parse`]: crate::Trajectory::parse

use crate::trajectory::{Column, Surface};

/// The file's name in a run directory.
pub const FILE: &str = "controller.csv";

/// Its columns, in order: time and frame of the step's measurement, then the command.
pub fn columns() -> [Column; 6] {
    [
        Column::TimeS,
        Column::Frame,
        Column::ThrottleCmd,
        Column::Command(Surface::Elevator),
        Column::Command(Surface::Aileron),
        Column::Command(Surface::Rudder),
    ]
}

/// Streams `controller.csv`.
pub struct ControllerLogWriter<W: std::io::Write> {
    out: W,
    dt_s: f64,
    line: String,
    dtoa: zmij::Buffer,
}

impl<W: std::io::Write> ControllerLogWriter<W> {
    /// Write the header; `dt_s` is the base period (a row's time is `frame * dt_s`).
    pub fn new(mut out: W, dt_s: f64) -> std::io::Result<Self> {
        let header: Vec<_> = columns().iter().map(|c| c.name()).collect();
        writeln!(out, "{}", header.join(","))?;
        Ok(Self {
            out,
            dt_s,
            line: String::with_capacity(128),
            dtoa: zmij::Buffer::new(),
        })
    }

    /// One step: the frame whose measurement it used and the command
    /// `[throttle, elevator_deg, aileron_deg, rudder_deg]` it produced.
    pub fn push(&mut self, frame: u64, command: [f64; 4]) -> std::io::Result<()> {
        use std::fmt::Write as _;
        self.line.clear();
        let _ = write!(self.line, "{},{}", frame as f64 * self.dt_s, frame);
        for v in command {
            self.line.push(',');
            self.line.push_str(self.dtoa.format(v));
        }
        self.line.push('\n');
        self.out.write_all(self.line.as_bytes())
    }

    /// Flush and return the writer.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Trajectory;

    #[test]
    fn steps_read_back_exactly_under_the_trajectory_columns() {
        let mut w = ControllerLogWriter::new(Vec::new(), 0.001).unwrap();
        w.push(0, [0.1, -1.0, 0.0, 2.5]).unwrap();
        w.push(620, [0.1, -0.7484363657964007, 1e-300, -25.0])
            .unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        assert!(text.starts_with(
            "t_s,frame,throttle_cmd,elevator_cmd_deg,aileron_cmd_deg,rudder_cmd_deg\n"
        ));
        let t = Trajectory::parse(&text, &columns()).unwrap();
        assert_eq!(t.rows(), 2);
        assert_eq!(t.get(Column::Frame).unwrap(), [0.0, 620.0]);
        assert_eq!(
            t.get(Column::Command(Surface::Elevator)).unwrap()[1],
            -0.7484363657964007
        );
        assert_eq!(t.get(Column::Command(Surface::Aileron)).unwrap()[1], 1e-300);
    }
}
