//! `trajectory.csv`: one row per base frame, every column a number. The columns are
//! [`Column`]s in the order of [`Column::all`]; the writers write that header and each row
//! in that order, the reader finds columns by [`Column`], so neither side spells a name.
//!
//! Numbers are in shortest round-trip form: parsing one back gives the exact f64 the run
//! computed. References and the networks' telemetry hold between controller steps.

use f16_model::{N_STATES, STATE_NAMES};
use frame::FrameRecord;
pub use scenario::Channel;
use std::borrow::Cow;

/// A control surface of the tracking law (the throttle has columns of its own).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Surface {
    /// Elevator.
    Elevator,
    /// Aileron.
    Aileron,
    /// Rudder.
    Rudder,
}

impl Surface {
    /// Elevator, aileron, rudder: the order of the control vector after the throttle.
    pub const ALL: [Surface; 3] = [Surface::Elevator, Surface::Aileron, Surface::Rudder];

    /// `elevator`, `aileron`, `rudder`.
    pub fn name(self) -> &'static str {
        match self {
            Surface::Elevator => "elevator",
            Surface::Aileron => "aileron",
            Surface::Rudder => "rudder",
        }
    }
}

/// A weight matrix of the two networks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Weights {
    /// Network 1, output layer.
    W1,
    /// Network 1, hidden layer.
    V1,
    /// Network 2, output layer.
    W2,
    /// Network 2, hidden layer.
    V2,
}

impl Weights {
    /// In the order of the controller's telemetry (`nn_norms`).
    pub const ALL: [Weights; 4] = [Weights::W1, Weights::V1, Weights::W2, Weights::V2];

    /// `w1`, `v1`, `w2`, `v2`.
    pub fn name(self) -> &'static str {
        match self {
            Weights::W1 => "w1",
            Weights::V1 => "v1",
            Weights::W2 => "w2",
            Weights::V2 => "v2",
        }
    }
}

/// A body rate, as network 2 predicts them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BodyRate {
    /// Roll rate.
    P,
    /// Pitch rate.
    Q,
    /// Yaw rate.
    R,
}

impl BodyRate {
    /// p, q, r.
    pub const ALL: [BodyRate; 3] = [BodyRate::P, BodyRate::Q, BodyRate::R];

    /// `p`, `q`, `r`.
    pub fn name(self) -> &'static str {
        match self {
            BodyRate::P => "p",
            BodyRate::Q => "q",
            BodyRate::R => "r",
        }
    }
}

fn channel_name(c: Channel) -> &'static str {
    match c {
        Channel::Alpha => "alpha",
        Channel::Beta => "beta",
        Channel::Phi => "phi",
    }
}

const CHANNELS: [Channel; 3] = [Channel::Alpha, Channel::Beta, Channel::Phi];

/// A column of `trajectory.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// The frame's time, `frame * dt` [s] (`t_s`).
    TimeS,
    /// The frame number k (`frame`).
    Frame,
    /// Component `i` of the plant state x(t_k), named as [`f16_model::STATE_NAMES`]
    /// (`alpha_rad`, `q_rad_s`, ...).
    State(usize),
    /// The filtered reference x1d of a channel [rad] (`alpha_ref_rad`, ...).
    Reference(Channel),
    /// The throttle command (`throttle_cmd`).
    ThrottleCmd,
    /// A surface's command [deg] (`elevator_cmd_deg`, ...).
    Command(Surface),
    /// The throttle the plant applied (`throttle`).
    Throttle,
    /// A surface's position as the plant applied it [deg] (`elevator_deg`, ...).
    Position(Surface),
    /// The Frobenius norm of a network's weights (`w1_norm`, ...; 0 when none ran).
    Norm(Weights),
    /// Network 1's prediction error of the slow state [rad] (`eps1_alpha_rad`, ...).
    Eps1(Channel),
    /// Network 2's prediction error of the fast state [rad/s] (`eps2_p_rad_s`, ...).
    Eps2(BodyRate),
    /// 1 on a frame whose command the controller computed from this frame's measurement,
    /// 0 where the command in force was held (`controller_step`): the frames a replay feeds.
    ControllerStep,
    /// Component `i` of the sensor's output y(t_k), the controller's input, named
    /// `measured_` + [`f16_model::STATE_NAMES`] (`measured_alpha_rad`, ...); NaN where the
    /// run did not record it (a measurement lost on the way to the monitor).
    Measured(usize),
}

impl Column {
    /// The state column of a tracked channel's angle (`alpha_rad`, `beta_rad`, `phi_rad`).
    pub fn angle(c: Channel) -> Column {
        Column::State(match c {
            Channel::Alpha => f16_model::idx::ALPHA_RAD,
            Channel::Beta => f16_model::idx::BETA_RAD,
            Channel::Phi => f16_model::idx::PHI_RAD,
        })
    }

    /// Every column, in the file's order.
    pub fn all() -> impl Iterator<Item = Column> {
        [Column::TimeS, Column::Frame]
            .into_iter()
            .chain((0..N_STATES).map(Column::State))
            .chain(CHANNELS.map(Column::Reference))
            .chain([Column::ThrottleCmd])
            .chain(Surface::ALL.map(Column::Command))
            .chain([Column::Throttle])
            .chain(Surface::ALL.map(Column::Position))
            .chain(Weights::ALL.map(Column::Norm))
            .chain(CHANNELS.map(Column::Eps1))
            .chain(BodyRate::ALL.map(Column::Eps2))
            .chain([Column::ControllerStep])
            .chain((0..N_STATES).map(Column::Measured))
    }

    /// Its name in the header.
    pub fn name(self) -> Cow<'static, str> {
        match self {
            Column::TimeS => "t_s".into(),
            Column::Frame => "frame".into(),
            Column::State(i) => STATE_NAMES.get(i).copied().unwrap_or("?").into(),
            Column::Reference(c) => format!("{}_ref_rad", channel_name(c)).into(),
            Column::ThrottleCmd => "throttle_cmd".into(),
            Column::Command(s) => format!("{}_cmd_deg", s.name()).into(),
            Column::Throttle => "throttle".into(),
            Column::Position(s) => format!("{}_deg", s.name()).into(),
            Column::Norm(w) => format!("{}_norm", w.name()).into(),
            Column::Eps1(c) => format!("eps1_{}_rad", channel_name(c)).into(),
            Column::Eps2(r) => format!("eps2_{}_rad_s", r.name()).into(),
            Column::ControllerStep => "controller_step".into(),
            Column::Measured(i) => {
                format!("measured_{}", STATE_NAMES.get(i).copied().unwrap_or("?")).into()
            }
        }
    }
}

/// The header line (no newline).
pub fn header() -> String {
    Column::all()
        .map(Column::name)
        .collect::<Vec<_>>()
        .join(",")
}

/// Streams `trajectory.csv` in line (see [`BackgroundTrajectory`] for a thread of its own).
pub struct TrajectoryWriter<W: std::io::Write> {
    out: W,
    dt_s: f64,
    reference: [f64; 3],
    /// `[|W1|, |V1|, |W2|, |V2|, eps1 (3), eps2 (3)]` of the last controller step.
    nn: [f64; 10],
    line: String,
    dtoa: zmij::Buffer,
}

impl<W: std::io::Write> TrajectoryWriter<W> {
    /// Write the header; `initial_reference` is x1d before the first controller step.
    pub fn new(mut out: W, dt_s: f64, initial_reference: [f64; 3]) -> std::io::Result<Self> {
        writeln!(out, "{}", header())?;
        Ok(Self {
            out,
            dt_s,
            reference: initial_reference,
            nn: [0.0; 10],
            line: String::with_capacity(1024),
            dtoa: zmij::Buffer::new(),
        })
    }

    /// Append frame k: the values in the order of [`Column::all`].
    pub fn push(&mut self, r: &FrameRecord) -> std::io::Result<()> {
        use std::fmt::Write as _;
        if let Some(c) = &r.controller {
            self.reference = c.reference_rad;
            self.nn[..4].copy_from_slice(&c.nn_norms);
            self.nn[4..7].copy_from_slice(&c.eps1);
            self.nn[7..].copy_from_slice(&c.eps2);
        }
        self.line.clear();
        let _ = write!(self.line, "{},{}", r.frame as f64 * self.dt_s, r.frame);
        let (cmd, pos) = (r.command.as_array(), r.surfaces.as_array());
        let step = [f64::from(u8::from(r.controller.is_some()))];
        let measured = r.measured.unwrap_or([f64::NAN; N_STATES]);
        let values = r
            .state
            .iter()
            .chain(&self.reference)
            .chain(&cmd)
            .chain(&pos)
            .chain(&self.nn)
            .chain(&step)
            .chain(&measured);
        for v in values {
            self.line.push(',');
            // zmij: the shortest round-trip form, like `Display` (and ryu), faster than both.
            self.line.push_str(self.dtoa.format(*v));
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

/// A [`TrajectoryWriter`] on a thread of its own: the frames go over in batches, and the
/// formatting (shortest round-trip decimals, ~40 % of `hil sim`'s time on one core) runs
/// beside the simulation instead of inside it. Batches are recycled, so after the first
/// few nothing is allocated per frame. Nothing is dropped: a full queue makes `push` wait.
pub struct BackgroundTrajectory<W: std::io::Write + Send + 'static> {
    batch: Vec<FrameRecord>,
    full: Option<std::sync::mpsc::SyncSender<Vec<FrameRecord>>>,
    empty: std::sync::mpsc::Receiver<Vec<FrameRecord>>,
    thread: Option<std::thread::JoinHandle<std::io::Result<W>>>,
}

/// Frames per batch handed to the writer thread.
const BATCH_FRAMES: usize = 512;
/// Batches in circulation: the simulation runs at most this far ahead of the writer.
const BATCHES: usize = 4;

impl<W: std::io::Write + Send + 'static> BackgroundTrajectory<W> {
    /// Start the thread and write the header (as [`TrajectoryWriter::new`]).
    pub fn new(out: W, dt_s: f64, initial_reference: [f64; 3]) -> std::io::Result<Self> {
        let mut writer = TrajectoryWriter::new(out, dt_s, initial_reference)?;
        let (full_tx, full_rx) = std::sync::mpsc::sync_channel::<Vec<FrameRecord>>(BATCHES);
        let (empty_tx, empty_rx) = std::sync::mpsc::channel();
        for _ in 0..BATCHES {
            let _ = empty_tx.send(Vec::with_capacity(BATCH_FRAMES));
        }
        let thread = std::thread::Builder::new()
            .name("trajectory.csv".into())
            .spawn(move || {
                for mut batch in full_rx {
                    for r in &batch {
                        writer.push(r)?;
                    }
                    batch.clear();
                    // The other side may have finished: then the batch is just freed.
                    let _ = empty_tx.send(batch);
                }
                writer.finish()
            })?;
        let batch = empty_rx.recv().unwrap_or_default();
        Ok(Self {
            batch,
            full: Some(full_tx),
            empty: empty_rx,
            thread: Some(thread),
        })
    }

    /// Append frame k. An error is the writer thread's (a full disk): it stopped, and the
    /// error is its own.
    pub fn push(&mut self, r: &FrameRecord) -> std::io::Result<()> {
        self.batch.push(*r);
        if self.batch.len() >= BATCH_FRAMES {
            self.hand_over()?;
        }
        Ok(())
    }

    fn hand_over(&mut self) -> std::io::Result<()> {
        let batch = std::mem::take(&mut self.batch);
        let sent = self.full.as_ref().map(|tx| tx.send(batch));
        // The next batch is one the writer has emptied: waiting for it when the writer is
        // behind keeps the memory bounded, and a fresh 350 KB batch per 512 frames (page
        // faults, zeroing) cost more than the formatting it saved.
        match (sent, self.empty.recv()) {
            (Some(Ok(())), Ok(next)) => {
                self.batch = next;
                Ok(())
            }
            // The thread ended early: its result says why.
            _ => Err(self
                .join()
                .err()
                .unwrap_or_else(|| std::io::Error::other("the trajectory writer stopped"))),
        }
    }

    fn join(&mut self) -> std::io::Result<W> {
        self.full = None;
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(std::io::Error::other(
                "the trajectory writer thread panicked",
            )),
            None => Err(std::io::Error::other(
                "the trajectory writer already finished",
            )),
        }
    }

    /// Write what is left, flush, and return the writer.
    pub fn finish(mut self) -> std::io::Result<W> {
        if !self.batch.is_empty() {
            self.hand_over()?;
        }
        self.join()
    }
}

/// Why a `trajectory.csv` cannot be read. Each says its line (1: the header).
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// A column the reader needs is not in the header.
    #[error("line 1: no column `{column}` in the header")]
    MissingColumn {
        /// The column's name.
        column: String,
    },
    /// The file does not end with a line end: its last row was cut.
    #[error("line {line}: the last row has no line end: the file was cut short")]
    NoLineEnd {
        /// The cut row.
        line: u64,
    },
    /// A row with more or fewer fields than the header.
    #[error("line {line}: {fields} fields, the header has {expected}: the file was cut short")]
    Fields {
        /// The row.
        line: u64,
        /// Its fields.
        fields: u64,
        /// The header's.
        expected: u64,
    },
    /// A field that is not a number.
    #[error("line {line}: `{column}`: `{field}` is not a number")]
    NotANumber {
        /// The row.
        line: u64,
        /// The column's name.
        column: String,
        /// The field as written.
        field: String,
    },
    /// The CSV reader's own error (bad UTF-8, an I/O error).
    #[error("line {line}: {source}")]
    Csv {
        /// Where it stopped.
        line: u64,
        /// The reader's error.
        source: csv::Error,
    },
}

impl TrajectoryError {
    /// The line it names.
    pub fn line(&self) -> u64 {
        match self {
            TrajectoryError::MissingColumn { .. } => 1,
            TrajectoryError::NoLineEnd { line }
            | TrajectoryError::Fields { line, .. }
            | TrajectoryError::NotANumber { line, .. }
            | TrajectoryError::Csv { line, .. } => *line,
        }
    }
}

/// `trajectory.csv` read back, by column.
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Trajectory {
    /// Parse the text of a `trajectory.csv` that must have the `required` columns (older
    /// runs lack some, such as the networks').
    pub fn parse(text: &str, required: &[Column]) -> Result<Self, TrajectoryError> {
        Self::parse_keeping(text, required, false)
    }

    /// [`Trajectory::parse`] keeping only the `required` columns: the others are neither
    /// parsed nor kept (a replay reads 22 of the file's 86, in a quarter of the time).
    pub fn parse_only(text: &str, required: &[Column]) -> Result<Self, TrajectoryError> {
        Self::parse_keeping(text, required, true)
    }

    fn parse_keeping(text: &str, required: &[Column], only: bool) -> Result<Self, TrajectoryError> {
        if !text.is_empty() && !text.ends_with('\n') {
            return Err(TrajectoryError::NoLineEnd {
                line: text.lines().count() as u64,
            });
        }
        let mut reader = csv::ReaderBuilder::new().from_reader(text.as_bytes());
        let line_of = |p: Option<&csv::Position>| p.map_or(0, csv::Position::line);
        let names: Vec<String> = reader
            .headers()
            .map_err(|source| TrajectoryError::Csv { line: 1, source })?
            .iter()
            .map(str::to_string)
            .collect();
        for c in required {
            let name = c.name();
            if !names.iter().any(|n| *n == name) {
                return Err(TrajectoryError::MissingColumn {
                    column: name.into_owned(),
                });
            }
        }
        let wanted: Vec<String> = required.iter().map(|c| c.name().into_owned()).collect();
        let keep: Vec<bool> = names
            .iter()
            .map(|n| !only || wanted.iter().any(|w| w == n))
            .collect();
        let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
        for record in reader.records() {
            let record = record.map_err(|source| match source.kind() {
                csv::ErrorKind::UnequalLengths {
                    pos,
                    expected_len,
                    len,
                } => TrajectoryError::Fields {
                    line: line_of(pos.as_ref()),
                    fields: *len,
                    expected: *expected_len,
                },
                _ => TrajectoryError::Csv {
                    line: line_of(source.position()),
                    source,
                },
            })?;
            let line = line_of(record.position());
            let fields = record.iter().zip(&mut columns).zip(&names).zip(&keep);
            for (((field, col), name), _) in fields.filter(|(_, k)| **k) {
                let v: f64 = field.parse().map_err(|_| TrajectoryError::NotANumber {
                    line,
                    column: name.clone(),
                    field: field.into(),
                })?;
                col.push(v);
            }
        }
        let (names, columns) = names
            .into_iter()
            .zip(columns)
            .zip(keep)
            .filter(|(_, k)| *k)
            .map(|(nc, _)| nc)
            .unzip();
        Ok(Self { names, columns })
    }

    /// Rows read.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// A column, if the file has it.
    pub fn get(&self, c: Column) -> Option<&[f64]> {
        let name = c.name();
        let i = self.names.iter().position(|n| *n == name)?;
        Some(&self.columns[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(k: u64) -> FrameRecord {
        let mut r = FrameRecord {
            frame: k,
            state: [0.0; N_STATES],
            command: Default::default(),
            surfaces: Default::default(),
            controller: None,
            measured: None,
        };
        r.state[f16_model::idx::ALPHA_RAD] = 0.1 * k as f64;
        r.surfaces.elevator_deg = -1.5;
        r
    }

    /// What the writer writes, the reader reads under the same columns, every value
    /// exact; the header is the one the README and the Python tools name.
    #[test]
    fn the_writer_and_the_reader_agree_on_every_column() {
        let mut w = TrajectoryWriter::new(Vec::new(), 0.02, [0.01, 0.02, 0.03]).unwrap();
        for k in 0..3 {
            let mut r = record(k);
            // Frame 1 is a controller step, with the sensor's output on record.
            if k == 1 {
                r.controller = Some(Default::default());
                let mut y = r.state;
                y[f16_model::idx::ALPHA_RAD] += 1e-3;
                r.measured = Some(y);
            }
            w.push(&r).unwrap();
        }
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let first = text.lines().next().unwrap();
        assert!(first.starts_with("t_s,frame,vt_ft_s,alpha_rad,"), "{first}");
        assert!(
            first.contains(",eps2_p_rad_s,eps2_q_rad_s,eps2_r_rad_s,controller_step,"),
            "{first}"
        );
        assert!(
            first.ends_with(",measured_vt_ft_s,measured_alpha_rad,measured_beta_rad,measured_phi_rad,measured_theta_rad,measured_psi_rad,measured_p_rad_s,measured_q_rad_s,measured_r_rad_s,measured_north_ft,measured_east_ft,measured_altitude_ft,measured_power_pct"),
            "{first}"
        );
        let all: Vec<Column> = Column::all().collect();
        let t = Trajectory::parse(&text, &all).unwrap();
        assert_eq!(t.rows(), 3);
        assert_eq!(t.get(Column::TimeS).unwrap(), [0.0, 0.02, 0.04]);
        assert_eq!(t.get(Column::Frame).unwrap(), [0.0, 1.0, 2.0]);
        assert_eq!(t.get(Column::angle(Channel::Alpha)).unwrap()[2], 0.2);
        assert_eq!(t.get(Column::Reference(Channel::Phi)).unwrap()[0], 0.03);
        assert_eq!(t.get(Column::Position(Surface::Elevator)).unwrap()[1], -1.5);
        assert_eq!(t.get(Column::Norm(Weights::V2)).unwrap(), [0.0; 3]);
        assert_eq!(t.get(Column::ControllerStep).unwrap(), [0.0, 1.0, 0.0]);
        let measured = t.get(Column::Measured(f16_model::idx::ALPHA_RAD)).unwrap();
        assert_eq!(measured[1], 0.1 + 1e-3);
        assert!(measured[0].is_nan() && measured[2].is_nan(), "{measured:?}");
        // Each row has one value per column.
        for line in text.lines() {
            assert_eq!(line.split(',').count(), all.len(), "{line}");
        }
    }

    #[test]
    fn a_cut_or_foreign_file_is_refused_with_its_line() {
        let all: Vec<Column> = Column::all().collect();
        let mut w = TrajectoryWriter::new(Vec::new(), 0.02, [0.0; 3]).unwrap();
        for k in 0..3 {
            w.push(&record(k)).unwrap();
        }
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let e = Trajectory::parse(&text[..text.len() - 5], &all).unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 4: the last row has no line end: the file was cut short"
        );
        let short = text.lines().take(3).collect::<Vec<_>>().join("\n") + "\n1,2\n";
        let e = Trajectory::parse(&short, &all).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("line 4: 2 fields, the header has"),
            "{e}"
        );
        let bad = text.replacen(",-1.5,", ",x,", 1);
        let e = Trajectory::parse(&bad, &all).unwrap_err();
        assert_eq!(e.to_string(), "line 2: `elevator_deg`: `x` is not a number");
        let e = Trajectory::parse("a,b\n1,2\n", &[Column::TimeS]).unwrap_err();
        assert_eq!(e.to_string(), "line 1: no column `t_s` in the header");
        assert_eq!(e.line(), 1);
    }
}
