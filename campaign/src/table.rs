//! `runs.csv`: one row per run, in index order, written as runs finish (a reorder buffer
//! of at most a few rows), so an interrupted campaign's file is a prefix of its plan and
//! the rows are the same bytes whichever machine or shard made them.
//!
//! Written and read with the `csv` crate: a cell with a comma, a quote or a line break (a
//! multi-line `invalid: ...` status) is quoted and kept whole, so a row may span lines;
//! every reader here reads records, not lines.

use std::io::Write;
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

/// One record as `runs.csv` holds it (no line end): quoted where a cell needs it.
fn encode<I, T>(cells: I) -> String
where
    I: IntoIterator<Item = T>,
    T: AsRef<[u8]>,
{
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    // Writing to memory cannot fail; a record is never empty here (index, seed, ...).
    let _ = w.write_record(cells);
    let bytes = w.into_inner().unwrap_or_default();
    let mut text = String::from_utf8_lossy(&bytes).into_owned();
    if text.ends_with('\n') {
        text.pop();
    }
    text
}

/// The header of a campaign's `runs.csv`.
pub fn header(columns: &[String], metrics: &[String]) -> String {
    let mut h = vec!["index".to_string(), "seed".into()];
    h.extend(columns.iter().cloned());
    h.extend(["status", "pass", "digest"].map(String::from));
    h.extend(metrics.iter().cloned());
    encode(&h)
}

/// A TOML value as a CSV cell: strings bare, numbers in shortest round-trip form.
pub fn cell(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        toml::Value::Float(f) => format!("{f}"),
        v => v.to_string(),
    }
}

impl Row {
    /// The CSV record (no final line end; a quoted cell may hold line breaks).
    pub fn line(&self) -> String {
        let mut f = vec![self.index.to_string(), self.seed.to_string()];
        f.extend(self.params.iter().cloned());
        f.push(self.status.clone());
        f.push(self.pass.to_string());
        f.push(self.digest.clone());
        f.extend(
            self.metrics
                .iter()
                .map(|m| m.map_or(String::new(), |v| format!("{v}"))),
        );
        encode(&f)
    }
}

/// The cells of one CSV record (`"..."` quoting; a quoted cell may hold line breaks).
pub fn split(line: &str) -> Vec<String> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(line.as_bytes());
    r.records()
        .next()
        .and_then(Result::ok)
        .map(|rec| rec.iter().map(str::to_string).collect())
        .unwrap_or_else(|| vec![String::new()])
}

/// A `runs.csv` read back: its header and each row's index, pass flag and cells.
pub struct Reader {
    path: PathBuf,
    records: csv::StringRecordsIntoIter<std::io::BufReader<std::fs::File>>,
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
    /// The whole record as written (no final line end).
    pub line: String,
    /// Its cells.
    pub cells: Vec<String>,
}

fn reader_of(f: std::fs::File) -> csv::Reader<std::io::BufReader<std::fs::File>> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(std::io::BufReader::new(f))
}

impl Reader {
    /// Open `path`; a missing header is an error.
    pub fn open(path: &Path) -> Result<Self, TableError> {
        let io = |source| TableError::Io {
            path: path.into(),
            source,
        };
        let f = std::fs::File::open(path).map_err(io)?;
        let mut records = reader_of(f).into_records();
        let names: Vec<String> = match records.next() {
            Some(Ok(r)) => r.iter().map(str::to_string).collect(),
            _ => Vec::new(),
        };
        if names.first().map(String::as_str) != Some("index")
            || names.get(1).map(String::as_str) != Some("seed")
        {
            return Err(TableError::Format {
                path: path.into(),
                line: 1,
                what: "not a campaign's runs.csv (the header starts `index,seed,`)".into(),
            });
        }
        Ok(Self {
            path: path.into(),
            records,
            header: encode(&names),
            names,
        })
    }

    /// The next row; `Ok(None)` at the end. Bad rows are errors ([`drop_partial_row`]
    /// first cuts what a run killed mid-write left).
    pub fn next_row(&mut self) -> Result<Option<ReadRow>, TableError> {
        let Some(record) = self.records.next() else {
            return Ok(None);
        };
        let record = record.map_err(|e| TableError::Format {
            path: self.path.clone(),
            line: e.position().map_or(0, |p| p.line() as usize),
            what: e.to_string(),
        })?;
        let line_no = record.position().map_or(0, |p| p.line() as usize);
        let bad = |what: String| TableError::Format {
            path: self.path.clone(),
            line: line_no,
            what,
        };
        if record.len() != self.names.len() {
            return Err(bad(format!(
                "{} fields, the header has {}",
                record.len(),
                self.names.len()
            )));
        }
        let cells: Vec<String> = record.iter().map(str::to_string).collect();
        let index = cells[0]
            .parse()
            .map_err(|_| bad(format!("index `{}` is not a number", cells[0])))?;
        Ok(Some(ReadRow {
            index,
            line: encode(&cells),
            cells,
        }))
    }
}

/// Cut a partial last row off `path`, as a run killed mid-write leaves it: a last record
/// without its line end, or with fewer cells than the header (cut inside a quoted cell).
pub fn drop_partial_row(path: &Path) -> Result<(), TableError> {
    let io = |source| TableError::Io {
        path: path.into(),
        source,
    };
    let bytes = std::fs::read(path).map_err(io)?;
    if bytes.is_empty() {
        return Ok(());
    }
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(bytes.as_slice());
    let mut width = None;
    let mut last: Option<(u64, usize)> = None;
    for rec in r.records() {
        let Ok(rec) = rec else { break };
        let start = rec.position().map_or(0, csv::Position::byte);
        let w = *width.get_or_insert(rec.len());
        last = Some((start, if rec.len() == w { 0 } else { 1 }));
    }
    let Some((start, short)) = last else {
        return Ok(());
    };
    if short == 0 && bytes.ends_with(b"\n") {
        return Ok(());
    }
    if start == 0 {
        return Ok(()); // only a header: nothing to cut
    }
    let f = std::fs::OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(io)?;
    f.set_len(start).map_err(io)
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

    /// A status with line breaks (a TOML error of an invalid draw) is kept whole, the file
    /// reads back row by row, and a row cut mid-write is the one dropped on resume.
    #[test]
    fn a_multi_line_cell_survives_and_a_cut_row_is_dropped() {
        let dir = std::env::temp_dir().join(format!("hil-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("runs.csv");
        let names = ["index", "seed", "x", "status", "pass", "digest", "m"].map(String::from);
        let mut text = encode(&names) + "\n";
        let mut r = row(0);
        r.params = vec!["1".into()];
        r.metrics = vec![Some(1.5)];
        r.status = "invalid: line 1\n  | x = \"a\"\n  ^ expected a number".into();
        text += &(r.line() + "\n");
        let mut r1 = r.clone();
        r1.index = 1;
        r1.status = "completed".into();
        text += &(r1.line() + "\n");
        std::fs::write(&path, &text).unwrap();
        let mut rd = Reader::open(&path).unwrap();
        let got = rd.next_row().unwrap().unwrap();
        assert_eq!(got.cells[3], r.status);
        assert_eq!(got.line, r.line());
        assert_eq!(rd.next_row().unwrap().unwrap().index, 1);
        assert!(rd.next_row().unwrap().is_none());
        // Cut inside the quoted status of a third row, right after one of its line breaks.
        let mut r2 = r.clone();
        r2.index = 2;
        let third = r2.line();
        let cut = &third[..third.find('\n').unwrap() + 1];
        std::fs::write(&path, text.clone() + cut).unwrap();
        drop_partial_row(&path).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
        // Cut without a line end; and a whole file is left alone.
        std::fs::write(&path, text.clone() + "2,1,1,compl").unwrap();
        drop_partial_row(&path).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
        drop_partial_row(&path).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
