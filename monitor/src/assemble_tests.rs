//! Tests of the assembler and the miss attribution.
use super::*;

fn state(k: u64) -> PlantState {
    let mut s = PlantState::default();
    s.header.frame = k;
    s.applied_prev = [0.5, k as f64, 0.0, 0.0];
    s
}

/// A plant state and the sensor's measurement of it, as a run publishes them.
fn push_state(a: &mut Assembler, s: PlantState) {
    let mut m = Measurement::default();
    m.header.frame = s.header.frame;
    m.measured[1] = 0.01 * s.header.frame as f64;
    a.push_measurement(m);
    a.push_state(s);
}

fn command(k: u64) -> Command {
    let mut c = Command::default();
    c.header.frame = k;
    c.flags = if k.is_multiple_of(10) {
        flags::FRESH
    } else {
        0
    };
    c
}

#[test]
fn frames_come_out_in_order_with_the_next_frames_applied_positions() {
    let mut a = Assembler::default();
    a.push_command(command(0));
    push_state(&mut a, state(0));
    assert!(a.pop().is_none(), "needs state 1 first");
    push_state(&mut a, state(1));
    let (r, miss) = a.pop().unwrap();
    assert!(miss.is_none());
    assert_eq!((r.record.frame, r.record.surfaces.elevator_deg), (0, 1.0));
    assert!(r.record.controller.is_some());
    assert!(a.pop().is_none());
}

#[test]
fn misses_are_explained_by_wake_up_or_the_slowest_stage() {
    let budget = 900_000;
    let mut a = Assembler::with(budget, 1);
    let mut late_wake = state(0);
    late_wake.wake_late_ns = 2_000_000;
    push_state(&mut a, late_wake);
    a.push_command(command(0));
    let mut s1 = state(1);
    s1.flags = flags::PREV_MISSED;
    push_state(&mut a, s1);
    assert!(a.pop().is_none(), "waits for frame 0's late positions");
    let mut p0 = Surfaces::default();
    p0.header.frame = 0;
    p0.hop_in_ns = 15_000;
    a.push_surfaces(p0);
    let (_, miss) = a.pop().unwrap();
    let miss = miss.unwrap();
    assert_eq!(miss.cause, MissCause::PlantWokeLate, "{miss:?}");

    // Frame 1: the plant woke on time, the controller's compute took 1.2 ms.
    a.push_command(command(1));
    let mut m1 = Measurement::default();
    m1.header.frame = 1;
    m1.hop_in_ns = 20_000;
    a.push_measurement(m1);
    let mut c1 = command(1);
    c1.compute_ns = 1_200_000;
    a.push_command(c1);
    let mut s2 = state(2);
    s2.flags = flags::PREV_MISSED;
    push_state(&mut a, s2);
    let mut p1 = Surfaces::default();
    p1.header.frame = 1;
    p1.header.publish_ns = 1_250_000;
    a.push_surfaces(p1);
    let (r, miss) = a.pop().unwrap();
    assert_eq!(r.record.frame, 1);
    let miss = miss.unwrap();
    assert_eq!(miss.cause, MissCause::ComputeController, "{miss:?}");
    assert!(miss.explanation.contains("1200 us"), "{}", miss.explanation);
    assert_eq!(miss.published_before_deadline_ns, Some(-350_000));

    // Frame 2: every stage was quick and the actuator published 700 us before the
    // deadline, yet the positions came late: the actuator -> plant hop.
    a.push_command(command(2));
    let mut s3 = state(3);
    s3.flags = flags::PREV_MISSED;
    push_state(&mut a, s3);
    let mut p2 = Surfaces::default();
    p2.header.frame = 2;
    p2.header.publish_ns = 200_000;
    a.push_surfaces(p2);
    let miss = a.pop().unwrap().1.unwrap();
    assert_eq!(miss.cause, MissCause::HopActuatorPlant, "{miss:?}");
    assert!(miss.explanation.contains("700 us"), "{}", miss.explanation);
}

#[test]
fn with_commands_on_controller_frames_only_the_command_stays_in_force() {
    let mut a = Assembler::with(0, 10);
    for k in 0..=25 {
        push_state(&mut a, state(k));
    }
    let mut c0 = command(0);
    c0.command = [0.1, 1.0, 0.0, 0.0];
    a.push_command(c0);
    let out: Vec<_> = std::iter::from_fn(|| a.pop()).collect();
    // Frames 0..9 use command 0; frame 10 needs command 10, not here yet.
    assert_eq!(out.len(), 10);
    assert!(out[0].0.record.controller.is_some());
    assert!(out[1..].iter().all(|(r, _)| r.record.controller.is_none()));
    assert!(
        out.iter()
            .all(|(r, _)| r.record.command.elevator_deg == 1.0)
    );
    let mut c10 = command(10);
    c10.command = [0.1, 2.0, 0.0, 0.0];
    a.push_command(c10);
    a.push_command(command(20));
    let out: Vec<_> = std::iter::from_fn(|| a.pop())
        .map(|(r, _)| r.record)
        .collect();
    assert_eq!(out.len(), 15, "frames 10..24 (25 needs state 26)");
    assert_eq!(out[0].command.elevator_deg, 2.0);
    assert_eq!(out[9].command.elevator_deg, 2.0);
    assert!(
        out[10].controller.is_some(),
        "frame 20 is a controller frame"
    );
    assert_eq!(a.dropped(), 0);
}

#[test]
fn a_lost_sample_drops_its_frame_and_the_rest_goes_on() {
    let mut a = Assembler::default();
    for k in 0..6 {
        if k != 2 {
            push_state(&mut a, state(k));
        }
        a.push_command(command(k));
    }
    let frames: Vec<u64> = std::iter::from_fn(|| a.pop())
        .map(|(r, _)| r.record.frame)
        .collect();
    // State 2 is missing: frames 1 (needs state 2) and 2 (needs state 2) cannot be built.
    assert_eq!(frames, vec![0, 3, 4]);
    assert_eq!(a.take_unrecorded_misses().count(), 0, "no frame missed");
    assert_eq!(a.dropped(), 2);
}

#[test]
fn a_missed_frame_that_cannot_be_rebuilt_is_still_explained() {
    let mut a = Assembler::with(900_000, 1);
    let mut s0 = state(0);
    s0.wake_late_ns = 3_000_000;
    push_state(&mut a, s0);
    let mut s1 = state(1);
    s1.flags = flags::PREV_MISSED;
    push_state(&mut a, s1);
    push_state(&mut a, state(2));
    // Command 0 never came (the controller skipped the frame); command 1 did.
    a.push_command(command(1));
    assert_eq!(a.pop().map(|(r, _)| r.record.frame), Some(1));
    let misses: Vec<Miss> = a.take_unrecorded_misses().collect();
    assert_eq!(misses.len(), 1);
    assert_eq!(
        (misses[0].frame, misses[0].cause),
        (0, MissCause::PlantWokeLate)
    );
    assert_eq!(a.dropped(), 1);
}

#[test]
fn missed_frames_without_a_command_hold_the_last_one() {
    // The sensor stopped after frame 1: no commands from frame 2 on, the plant misses.
    let mut a = Assembler::with(900_000, 1);
    let mut c0 = command(0);
    c0.command = [0.1, 3.0, 0.0, 0.0];
    a.push_command(c0);
    a.push_command(command(1));
    for k in 0..=70 {
        let mut s = state(k);
        if k >= 3 {
            s.flags = flags::PREV_MISSED;
        }
        push_state(&mut a, s);
    }
    let out: Vec<_> = std::iter::from_fn(|| a.pop()).collect();
    // Frames 0..=1 as sent; 2.. are missed and held once 50 newer frames are here.
    assert_eq!(out.len(), 70 - LATE_WAIT_FRAMES as usize + 1);
    let missed: Vec<_> = out.iter().filter_map(|(_, m)| m.as_ref()).collect();
    assert_eq!(missed.len(), out.len() - 2);
    assert!(
        missed.iter().all(|m| m.cause == MissCause::NoPositions),
        "{missed:?}"
    );
    assert!(out[2..].iter().all(|(r, _)| r.record.controller.is_none()));
    // The rest comes out once the run is closed; the last state has no successor.
    a.close();
    let rest: Vec<_> = std::iter::from_fn(|| a.pop()).collect();
    assert_eq!(out.len() + rest.len(), 70);
    assert_eq!(a.dropped(), 0);
    assert!(a.pop().is_none());
}

#[test]
fn a_chain_that_stops_on_a_late_wake_up_misses_for_want_of_positions() {
    // The plant woke 3 ms late on frame 2, and the sensor stopped at that frame: frame 2's
    // miss is the wake-up's, the ones after it are the stopped chain's, not queued behind it.
    let mut a = Assembler::with(900_000, 1);
    for k in 0..2 {
        a.push_command(command(k));
        let mut p = Surfaces::default();
        p.header.frame = k;
        a.push_surfaces(p);
    }
    for k in 0..=70 {
        let mut s = state(k);
        if k == 2 {
            s.wake_late_ns = 3_000_000;
        }
        if k >= 3 {
            s.flags = flags::PREV_MISSED;
        }
        push_state(&mut a, s);
    }
    let missed: Vec<Miss> = std::iter::from_fn(|| a.pop())
        .filter_map(|(_, m)| m)
        .collect();
    assert!(missed.len() > 10, "{}", missed.len());
    assert_eq!(missed[0].cause, MissCause::PlantWokeLate, "{:?}", missed[0]);
    assert!(
        missed[1..]
            .iter()
            .all(|m| m.cause == MissCause::NoPositions),
        "{missed:?}"
    );
}

#[test]
fn across_the_link_a_slow_round_trip_is_the_links_and_the_next_frame_queued_behind_it() {
    let budget = 900_000;
    let mut a = Assembler {
        remote: true,
        ..Assembler::with(budget, 10)
    };
    // Frame 10: the command came back 1.2 ms after the measurement left.
    let mut c = command(10);
    c.hop_in_ns = 5_000;
    c.compute_ns = 1_200_000;
    a.push_command(c);
    for k in 10..13 {
        let mut s = state(k);
        if k > 10 {
            s.flags = flags::PREV_MISSED;
        }
        push_state(&mut a, s);
    }
    for k in 10..12 {
        let mut p = Surfaces::default();
        p.header.frame = k;
        p.header.publish_ns = 2_000_000;
        a.push_surfaces(p);
    }
    a.next = 10;
    let (_, m10) = a.pop().unwrap();
    let m10 = m10.unwrap();
    assert_eq!(m10.cause, MissCause::Link, "{m10:?}");
    assert!(m10.explanation.contains("round trip"), "{m10:?}");
    // Frame 11 ran no link of its own (not a controller frame): its command is not
    // blamed, and its positions came behind frame 10's.
    let (_, m11) = a.pop().unwrap();
    let m11 = m11.unwrap();
    assert_eq!(m11.hops_ns[1], None, "{m11:?}");
    assert_eq!(m11.cause, MissCause::Link, "{m11:?}");
    assert!(
        m11.explanation
            .starts_with("its positions queued behind frame 10's")
    );
}

/// The measurement comes on a topic of its own and can be drained after the frame's other
/// samples: the frame waits for it and records it, unless a newer one shows it was lost.
#[test]
fn a_frame_waits_for_its_measurement_and_records_it() {
    let mut a = Assembler::default();
    a.push_command(command(0));
    a.push_state(state(0));
    a.push_state(state(1));
    assert!(a.pop().is_none(), "waits for measurement 0");
    let mut m0 = Measurement::default();
    m0.header.frame = 0;
    m0.measured[1] = 0.25;
    a.push_measurement(m0);
    let (r, _) = a.pop().unwrap();
    assert_eq!(r.record.measured.unwrap()[1], 0.25);
    // Measurement 1 lost: measurement 2 came.
    a.push_command(command(1));
    a.push_state(state(2));
    let mut m2 = Measurement::default();
    m2.header.frame = 2;
    a.push_measurement(m2);
    let (r, _) = a.pop().unwrap();
    assert_eq!(r.record.frame, 1);
    assert!(r.record.measured.is_none());
}
