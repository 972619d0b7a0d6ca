//! `runs.csv`: one row per run, in index order, written as runs finish (a reorder buffer
//! of at most a few rows), so an interrupted campaign's file is a prefix of its plan and
//! the rows are the same bytes whichever machine or shard made them.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

/// One finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// Its index in the campaign.
    pub index: u64,
    /// Its scenario seed.
    pub seed: u64,
    /// Axis values, formatted as TOML values (strings bare).
    pub params: Vec<String>,
    /// `completed`, `diverged`, or `invalid: ...` (the draw made no valid scenario).
    pub status: String,
    /// Whether the pass rule held.
    pub pass: bool,
    /// The trajectory digest (empty when the run could not start).
    pub digest: String,
    /// The metrics, in the campaign's order (`None`: the run has no such figure).
    pub metrics: Vec<Option<f64>>,
}

/// Why `runs.csv` could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The OS refused.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A line is not a row of this campaign.
    #[error("{path}: line {line}: {what}")]
    Format {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        what: String,
    },
}

/// The header of a campaign's `runs.csv`.
pub fn header(columns: &[String], metrics: &[String]) -> String {
    let mut h = vec!["index".to_string(), "seed".into()];
    h.extend(columns.iter().cloned());
    h.extend(["status", "pass", "digest"].map(String::from));
    h.extend(metrics.iter().cloned());
    h.join(",")
}

/// A TOML value as a CSV cell: strings bare, numbers in shortest round-trip form.
pub fn cell(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => format!("{f}"),
        v => v.to_string(),
    }
}

fn escape(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
    } else {
        s.to_string()
    }
}

impl Row {
    /// The CSV line (no newline).
    pub fn line(&self) -> String {
        let mut f = vec![self.index.to_string(), self.seed.to_string()];
        f.extend(self.params.iter().map(|p| escape(p)));
        f.push(escape(&self.status));
        f.push(self.pass.to_string());
        f.push(self.digest.clone());
        f.extend(
            self.metrics
                .iter()
                .map(|m| m.map_or(String::new(), |v| format!("{v}"))),
        );
        f.join(",")
    }
}

/// Split a CSV line with `"..."` quoting.
pub fn split(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// A `runs.csv` read back: its header and each row's index, pass flag and cells.
pub struct Reader {
    path: PathBuf,
    lines: std::io::Lines<std::io::BufReader<std::fs::File>>,
    line_no: usize,
    /// The header line.
    pub header: String,
    /// Column names.
    pub names: Vec<String>,
}

/// A row as read: its cells by column.
#[derive(Debug, Clone)]
pub struct ReadRow {
    /// The index.
    pub index: u64,
    /// The whole line as written.
    pub line: String,
    /// Its cells.
    pub cells: Vec<String>,
}

impl Reader {
    /// Open `path`; a missing header is an error.
    pub fn open(path: &Path) -> Result<Self, TableError> {
        let io = |source| TableError::Io {
            path: path.into(),
            source,
        };
        let f = std::fs::File::open(path).map_err(io)?;
        let mut lines = std::io::BufReader::new(f).lines();
        let header = lines.next().transpose().map_err(io)?.unwrap_or_default();
        if !header.starts_with("index,seed,") {
            return Err(TableError::Format {
                path: path.into(),
                line: 1,
                what: "not a campaign's runs.csv (the header starts `index,seed,`)".into(),
            });
        }
        let names = split(&header);
        Ok(Self {
            path: path.into(),
            lines,
            line_no: 1,
            header,
            names,
        })
    }

    /// The next row; `Ok(None)` at the end. A last line without its end is left out (a
    /// run killed mid-write); other bad lines are errors.
    pub fn next_row(&mut self) -> Result<Option<ReadRow>, TableError> {
        let Some(line) = self.lines.next() else {
            return Ok(None);
        };
        self.line_no += 1;
        let line = line.map_err(|source| TableError::Io {
            path: self.path.clone(),
            source,
        })?;
        let cells = split(&line);
        let bad = |what: String| TableError::Format {
            path: self.path.clone(),
            line: self.line_no,
            what,
        };
        if cells.len() != self.names.len() {
            return Err(bad(format!(
                "{} fields, the header has {}",
                cells.len(),
                self.names.len()
            )));
        }
        let index = cells[0]
            .parse()
            .map_err(|_| bad(format!("index `{}` is not a number", cells[0])))?;
        Ok(Some(ReadRow { index, line, cells }))
    }
}

/// Cut a partial last line (no newline) off `path`, as a run killed mid-write leaves it.
pub fn drop_partial_line(path: &Path) -> Result<(), TableError> {
    let io = |source| TableError::Io {
        path: path.into(),
        source,
    };
    let bytes = std::fs::read(path).map_err(io)?;
    if bytes.is_empty() || bytes.ends_with(b"\n") {
        return Ok(());
    }
    let keep = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(io)?;
    f.set_len(keep as u64).map_err(io)
}

/// Appends rows in index order, holding rows that finish early until their turn.
pub struct OrderedWriter<W: Write> {
    out: W,
    order: std::collections::VecDeque<u64>,
    held: std::collections::BTreeMap<u64, Row>,
    /// Rows written.
    pub written: u64,
}

impl<W: Write> OrderedWriter<W> {
    /// Write rows of `order` (the indices still to run, ascending) to `out`.
    pub fn new(out: W, order: impl IntoIterator<Item = u64>) -> Self {
        Self {
            out,
            order: order.into_iter().collect(),
            held: Default::default(),
            written: 0,
        }
    }

    /// Take a finished row; write every row now in turn. Each written line is flushed.
    pub fn push(&mut self, row: Row) -> std::io::Result<()> {
        self.held.insert(row.index, row);
        while let Some(next) = self.order.front().copied() {
            let Some(r) = self.held.remove(&next) else {
                break;
            };
            self.order.pop_front();
            writeln!(self.out, "{}", r.line())?;
            self.written += 1;
        }
        self.out.flush()
    }

    /// Rows finished but not yet in turn (their predecessors did not finish).
    pub fn pending(&self) -> usize {
        self.held.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(i: u64) -> Row {
        Row {
            index: i,
            seed: 1,
            params: vec!["0.5".into(), "on".into()],
            status: "invalid: a, b".into(),
            pass: false,
            digest: "ab".into(),
            metrics: vec![Some(0.25), None],
        }
    }

    #[test]
    fn rows_come_out_in_index_order_and_read_back() {
        let mut w = OrderedWriter::new(Vec::new(), [0, 1, 2, 3]);
        for i in [1, 0, 3] {
            w.push(row(i)).unwrap();
        }
        assert_eq!((w.written, w.pending()), (2, 1));
        w.push(row(2)).unwrap();
        let text = String::from_utf8(w.out).unwrap();
        let idx: Vec<String> = text.lines().map(|l| split(l)[0].clone()).collect();
        assert_eq!(idx, ["0", "1", "2", "3"]);
        let cells = split(text.lines().next().unwrap());
        assert_eq!(
            cells,
            [
                "0",
                "1",
                "0.5",
                "on",
                "invalid: a, b",
                "false",
                "ab",
                "0.25",
                ""
            ]
        );
    }
}
