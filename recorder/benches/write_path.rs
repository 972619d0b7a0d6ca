//! What recording costs per frame, stage by stage, against the simulation it must keep up
//! with, measured in the same run: `hil sim` hands its frames to the recorder process, which
//! unpacks and rebuilds them (the monitor's code, as in a run), buffers them in columns and
//! sends them through rerun, whose file sink encodes (LZ4) and writes them on threads of
//! its own. Each stage runs the whole of case1 (15 000 frames); wall time and the process's
//! CPU time (all threads) are per frame, medians over the repetitions. No IPC is in it: the
//! batches are those `hil sim` sends, unpacked from memory.

use frame::{FrameRecord, Schedule};
use monitor::{Observer, Rebuilder, Rebuilt, SimPacker};
use recorder::FrameWriter;
use recorder::sink::{Compression, RrdFile, RrdFileClosed};
use rerun::external::re_log_encoding::{Encoder, EncodingOptions};
use runtime::report::cpu_time_of_self;
use std::time::{Duration, Instant};

const REPS: usize = 9;

/// Collects what the rebuilder hands on.
#[derive(Default)]
struct Frames(Vec<Rebuilt>);

impl Observer for Frames {
    fn frame(&mut self, f: &Rebuilt) {
        self.0.push(*f);
    }
}

/// Feeds the recorder's writer, flushing every `.1` frames (the recorder:
/// [`FrameWriter::FLUSH_ROWS`]).
struct ToWriter<'a>(&'a mut FrameWriter, usize);

impl Observer for ToWriter<'_> {
    fn frame(&mut self, f: &Rebuilt) {
        self.0.frame(f);
        if self.0.buffered() >= self.1 {
            self.0.flush().ok();
        }
    }
}

/// A writer into the recorder's own file sink.
fn file_writer(
    s: &scenario::Scenario,
    path: &std::path::Path,
    c: Compression,
) -> (FrameWriter, RrdFileClosed) {
    let (sink, closed) = RrdFile::create(path, c).expect("a file");
    let rec = rerun::RecordingStreamBuilder::new("bench")
        .buffered()
        .expect("a stream");
    rec.set_sink(Box::new(sink));
    (FrameWriter::new(rec, s).expect("a writer"), closed)
}

/// Flush, close the file and wait until it is written.
fn close(mut w: FrameWriter, closed: RrdFileClosed) {
    w.flush().ok();
    w.stream().flush_blocking().ok();
    drop(w);
    closed
        .wait(Duration::from_secs(30))
        .expect("the file closed");
}

struct Row {
    name: &'static str,
    wall_ns: f64,
    cpu_ns: f64,
}

/// Run `f` `REPS` times; median wall and CPU per frame.
fn measure(name: &'static str, frames: usize, mut f: impl FnMut()) -> Row {
    let mut wall = Vec::new();
    let mut cpu = Vec::new();
    for _ in 0..REPS {
        let c0 = cpu_time_of_self();
        let t0 = Instant::now();
        f();
        let dt = t0.elapsed().as_secs_f64();
        let c1 = cpu_time_of_self();
        wall.push(dt * 1e9 / frames as f64);
        cpu.push((c1.user + c1.system - c0.user - c0.system) * 1e9 / frames as f64);
    }
    Row {
        name,
        wall_ns: benchkit::median(&mut wall),
        cpu_ns: benchkit::median(&mut cpu),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let s = scenario::builtin("case1")?;
    let schedule = Schedule::of(&s);
    let trim = s.trim()?;
    let mut records: Vec<FrameRecord> = Vec::new();
    sim::simulate(&s, |r| {
        records.push(*r);
        Ok(())
    })?;
    let n = records.len();

    let mut rows = Vec::new();
    rows.push(measure("simulation (baseline)", n, || {
        sim::simulate(&s, |_| Ok(())).ok();
    }));

    // Beside the recorder, `hil sim` formats trajectory.csv on a thread of its own.
    rows.push(measure("trajectory.csv formatting", n, || {
        let mut w = rundir::trajectory::TrajectoryWriter::new(
            std::io::sink(),
            s.base_period_s(),
            trim.slow_state(),
        )
        .expect("a writer");
        for r in &records {
            w.push(r).ok();
        }
    }));

    // Its floats alone, the frame's 13 states formatted three times (about the CSV's 38
    // values a row), with the formatter it used before (ryu) and the one it uses (zmij).
    let mut line = String::with_capacity(1024);
    let mut floats = |push: &mut dyn FnMut(&mut String, f64)| {
        for r in &records {
            line.clear();
            for _ in 0..3 {
                for v in &r.state {
                    push(&mut line, *v);
                }
            }
            std::hint::black_box(&line);
        }
    };
    let mut ryu_buf = ryu::Buffer::new();
    rows.push(measure("  its floats, ryu (before)", n, || {
        floats(&mut |l, v| l.push_str(ryu_buf.format(v)))
    }));
    let mut zmij_buf = zmij::Buffer::new();
    rows.push(measure("  its floats, zmij (now)", n, || {
        floats(&mut |l, v| l.push_str(zmij_buf.format(v)))
    }));

    // The batches `hil sim` sends.
    let mut batches = Vec::new();
    let mut packer = SimPacker::new(1, schedule, s.base_period_s(), trim.control.as_array());
    rows.push(measure("pack batches (hil side)", n, || {
        batches.clear();
        for r in &records {
            if packer.push(r, 0) {
                batches.push(*packer.batch());
                packer.clear();
            }
        }
        if packer.batch().count > 0 {
            batches.push(*packer.batch());
            packer.clear();
        }
    }));

    let mut rebuilt = Frames::default();
    rows.push(measure("unpack + rebuild", n, || {
        let mut rb = Rebuilder::new(&schedule);
        rebuilt.0.clear();
        for b in &batches {
            rb.sim_frames(b, &mut rebuilt);
            rb.rebuild(&mut rebuilt);
        }
        rb.close();
        rb.rebuild(&mut rebuilt);
    }));
    // The last frame waits for the FINAL state, which this bench does not send.
    if rebuilt.0.len() + 1 < n {
        return Err(format!("rebuilt {} of {n} frames", rebuilt.0.len()).into());
    }

    let dir = std::env::temp_dir().join(format!("hil-bench-write-path-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let result = (|| -> Result<(), Box<dyn std::error::Error>> {
        // The recording into rerun's memory sink: no encoding, no file.
        let into_memory = || {
            let (rec, storage) = rerun::RecordingStreamBuilder::new("bench")
                .memory()
                .expect("a memory stream");
            let mut w = FrameWriter::new(rec, &s).expect("a writer");
            for f in &rebuilt.0 {
                ToWriter(&mut w, FrameWriter::FLUSH_ROWS).frame(f);
            }
            w.flush().ok();
            w.stream().flush_blocking().ok();
            storage
        };
        rows.push(measure("columns + rerun, memory sink", n, || {
            into_memory();
        }));
        // The messages the memory sink kept, encoded as the file sink does (LZ4) and
        // without compression, into memory.
        let msgs = into_memory().take();
        let version = rerun::build_info().version;
        let mut sizes = [0usize; 2];
        for (i, (name, opts)) in [
            (
                "encode, LZ4 (as the file sink)",
                EncodingOptions::PROTOBUF_COMPRESSED,
            ),
            (
                "encode, uncompressed",
                EncodingOptions::PROTOBUF_UNCOMPRESSED,
            ),
        ]
        .into_iter()
        .enumerate()
        {
            rows.push(measure(name, n, || {
                let mut e = Encoder::new_eager(version, opts, Vec::new()).expect("an encoder");
                for m in &msgs {
                    e.append(m).expect("encoded");
                }
                e.finish().expect("finished");
                sizes[i] = e.into_inner().map_or(0, |v| v.len());
            }));
        }
        println!(
            "encoded in memory: {:.1} MB with LZ4, {:.1} MB without",
            sizes[0] as f64 / 1e6,
            sizes[1] as f64 / 1e6
        );
        let path = dir.join("bench.rrd");
        for (name, c) in [
            ("columns + rerun, file, no compr.", Compression::Off),
            ("columns + rerun, file, LZ4", Compression::Lz4),
        ] {
            rows.push(measure(name, n, || {
                let (mut w, closed) = file_writer(&s, &path, c);
                for f in &rebuilt.0 {
                    ToWriter(&mut w, FrameWriter::FLUSH_ROWS).frame(f);
                }
                close(w, closed);
            }));
        }
        let size = std::fs::metadata(&path)?.len();
        // Smaller chunks cost more per frame but leave less to write after the last frame.
        for (name, every) in [
            ("  the same, flushed every 500", 500),
            ("  the same, flushed every 5000", 5000),
        ] {
            rows.push(measure(name, n, || {
                let (mut w, closed) = file_writer(&s, &path, Compression::Lz4);
                for f in &rebuilt.0 {
                    ToWriter(&mut w, every).frame(f);
                }
                close(w, closed);
            }));
        }
        rows.push(measure("all: unpack to file (default)", n, || {
            let (mut w, closed) = file_writer(&s, &path, Compression::default());
            let mut rb = Rebuilder::new(&schedule);
            for b in &batches {
                rb.sim_frames(b, &mut ToWriter(&mut w, FrameWriter::FLUSH_ROWS));
                rb.rebuild(&mut ToWriter(&mut w, FrameWriter::FLUSH_ROWS));
            }
            close(w, closed);
        }));
        println!(
            "recorder write path: case1, {n} frames, median of {REPS}; the LZ4 file is {:.1} MB ({:.0} B a frame)",
            size as f64 / 1e6,
            size as f64 / n as f64
        );
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&dir);
    result?;
    let base = &rows[0];
    println!(
        "{:<32} {:>14} {:>14} {:>12}",
        "", "wall/frame", "cpu/frame", "cpu x sim"
    );
    for r in &rows {
        println!(
            "{:<32} {:>11.0} ns {:>11.0} ns {:>12.2}",
            r.name,
            r.wall_ns,
            r.cpu_ns,
            r.cpu_ns / base.cpu_ns
        );
    }
    Ok(())
}
