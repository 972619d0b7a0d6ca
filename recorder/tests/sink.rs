//! The recorder's `.rrd` file sink: both encodings read back with rerun's own decoder, and
//! a write that fails (a full disk) is reported.

use recorder::sink::{Compression, RrdFile};
use rerun::external::re_log_encoding::DecoderApp;
use rerun::{RecordingStream, Scalars, TimeColumn};
use std::time::Duration;

/// A stream into `sink` with `rows` scalars of one entity.
fn record(sink: RrdFile, rows: usize) -> RecordingStream {
    let rec = rerun::RecordingStreamBuilder::new("sink-test")
        .buffered()
        .unwrap();
    rec.set_sink(Box::new(sink));
    let t: Vec<f64> = (0..rows).map(|i| i as f64 * 1e-3).collect();
    let v: Vec<f64> = (0..rows).map(|i| (i as f64).sin()).collect();
    rec.send_columns(
        "x",
        [TimeColumn::new_duration_secs("sim_time", t)],
        Scalars::new(v).columns_of_unit_batches().unwrap(),
    )
    .unwrap();
    rec
}

fn decoded_rows(path: &std::path::Path) -> usize {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut rows = 0;
    for msg in DecoderApp::decode_eager(file).unwrap() {
        if let rerun::log::LogMsg::ArrowMsg(_, m) = msg.unwrap() {
            rows += m.batch.num_rows();
        }
    }
    rows
}

#[test]
fn both_encodings_read_back_and_lz4_is_smaller() {
    let dir = std::env::temp_dir().join(format!("hil-sink-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut sizes = Vec::new();
    for c in [Compression::Off, Compression::Lz4] {
        let path = dir.join(format!("{c:?}.rrd"));
        let (sink, closed) = RrdFile::create(&path, c).unwrap();
        let rec = record(sink, 20_000);
        rec.flush_blocking().unwrap();
        drop(rec);
        closed.wait(Duration::from_secs(30)).unwrap();
        assert!(decoded_rows(&path) >= 20_000, "{c:?}");
        sizes.push(std::fs::metadata(&path).unwrap().len());
    }
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        sizes[1] < sizes[0],
        "LZ4 {} B, off {} B",
        sizes[1],
        sizes[0]
    );
}

#[test]
fn a_full_disk_is_reported() {
    // The stream's header is written at once: on /dev/full (which opens, and whose writes
    // fail) the file cannot even start, and the error names it.
    let err = RrdFile::create(std::path::Path::new("/dev/full"), Compression::Off)
        .err()
        .expect("no space for the header");
    let text = err.to_string();
    assert!(
        text.contains("/dev/full") && text.contains("No space left"),
        "{text}"
    );
}
