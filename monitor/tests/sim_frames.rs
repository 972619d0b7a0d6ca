//! `hil sim`'s batches are rebuilt into the same frames as the same samples arriving one by
//! one on the chain topics (what a run's recording gets), whichever path a frame takes.

use frame::{FrameRecord, Schedule};
use ipc::{PlantState, SimFrames, flags};
use monitor::{Observer, Rebuilder, Rebuilt, SimPacker};

#[derive(Default)]
struct Frames(Vec<Rebuilt>);

impl Observer for Frames {
    fn frame(&mut self, f: &Rebuilt) {
        self.0.push(*f);
    }
}

/// A short case1 (1 s, so 1000 frames and 100 controller frames), packed as `hil sim` does.
fn packed() -> (scenario::Scenario, Vec<FrameRecord>, Vec<SimFrames>) {
    let mut s = scenario::builtin("case1").unwrap();
    s.duration_s = 1.0;
    let trim = s.trim().unwrap();
    let mut records = Vec::new();
    sim::simulate(&s, |r| {
        records.push(*r);
        Ok(())
    })
    .unwrap();
    let mut p = SimPacker::new(
        7,
        Schedule::of(&s),
        s.base_period_s(),
        trim.control.as_array(),
    );
    let mut batches = Vec::new();
    for r in &records {
        if p.push(r, 0) {
            batches.push(*p.batch());
            p.clear();
        }
    }
    if p.batch().count > 0 {
        batches.push(*p.batch());
    }
    (s, records, batches)
}

/// The FINAL state after the last frame, as `hil sim` sends it (with the positions
/// applied over the last frame).
fn final_state(records: &[FrameRecord]) -> PlantState {
    let last = records.last().expect("frames");
    let mut x = PlantState {
        flags: flags::FINAL,
        applied_prev: last.surfaces.as_array(),
        ..PlantState::default()
    };
    x.header.frame = last.frame + 1;
    x
}

/// The end of a `hil sim`: the FINAL state, then nothing more; every frame rebuilt.
fn finish(rb: &mut Rebuilder, got: &mut Frames, records: &[FrameRecord]) {
    rb.state(final_state(records), got);
    rb.close();
    rb.rebuild(got);
    assert_eq!(rb.frames_dropped(), 0);
}

/// The first frame where `got` and `want` differ, for a short failure message.
fn same(got: &[Rebuilt], want: &[Rebuilt]) {
    assert_eq!(got.len(), want.len(), "frames rebuilt");
    if let Some((g, w)) = got.iter().zip(want).find(|(g, w)| g != w) {
        panic!("frame {} differs:\n{g:?}\n{w:?}", w.record.frame);
    }
}

/// The frames of `batches`, each frame's samples handed over one topic at a time.
fn one_by_one(s: &scenario::Scenario, batches: &[SimFrames], fin: PlantState) -> Vec<Rebuilt> {
    let mut rb = Rebuilder::new(&Schedule::of(s));
    let mut out = Frames::default();
    for b in batches {
        for i in 0..b.count as usize {
            rb.state(b.states[i], &mut out);
            rb.measurement(b.measurements[i], &mut out);
            if b.has_command[i] != 0 {
                rb.command(b.commands[i], &mut out);
            }
            rb.surfaces(b.surfaces[i], &mut out);
        }
        rb.rebuild(&mut out);
    }
    rb.state(fin, &mut out);
    rb.close();
    rb.rebuild(&mut out);
    assert_eq!(rb.frames_dropped(), 0);
    out.0
}

#[test]
fn batches_rebuild_the_frames_the_topics_do() {
    let (s, records, batches) = packed();
    let n = records.len() as u64;
    let expected = one_by_one(&s, &batches, final_state(&records));
    assert_eq!(expected.len(), records.len());

    let mut rb = Rebuilder::new(&Schedule::of(&s));
    let mut got = Frames::default();
    for b in &batches {
        rb.sim_frames(b, &mut got);
        rb.rebuild(&mut got);
    }
    finish(&mut rb, &mut got, &records);
    same(&got.0, &expected);
    for (f, r) in got.0.iter().zip(&records) {
        assert_eq!(f.record.frame, r.frame);
        assert_eq!(f.record.state, r.state);
        assert_eq!(f.record.command, r.command);
        assert_eq!(f.record.surfaces, r.surfaces);
        assert_eq!(f.record.controller.is_some(), r.controller.is_some());
    }
    let seen = rb.seen();
    assert_eq!(seen[0].count, n + 1, "every state and the FINAL one");
    assert_eq!(seen[2].count, n / 10, "a command per controller frame");
    assert!(seen.iter().all(|t| t.gaps == 0));
}

#[test]
fn a_sample_waiting_on_a_topic_sends_the_batches_through_the_assembler_unchanged() {
    let (s, records, batches) = packed();
    let expected = one_by_one(&s, &batches, final_state(&records));

    let mut rb = Rebuilder::new(&Schedule::of(&s));
    let mut got = Frames::default();
    let half = batches.len() / 2;
    for b in &batches[..half] {
        rb.sim_frames(b, &mut got);
    }
    // A measurement of a frame to come, as if it had arrived on its topic: from here the
    // frames are no longer rebuilt at once, mid controller period (frame 32 * half).
    let later = &batches[half + 1];
    rb.measurement(later.measurements[3], &mut got);
    for b in &batches[half..] {
        rb.sim_frames(b, &mut got);
        rb.rebuild(&mut got);
    }
    finish(&mut rb, &mut got, &records);
    same(&got.0, &expected);
}
