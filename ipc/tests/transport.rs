//! The transport as the processes use it, inside one test process.

use ipc::{Delivery, Endpoint, Measurement, PlantState, RunDomain, RunId, Topic};
use std::path::PathBuf;
use std::time::Duration;

fn base(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("hil-ipc-test-{tag}-{}", std::process::id()))
}

fn domain(id: u64, tag: &str) -> RunDomain {
    RunDomain::new(RunId::new(id), &base(tag)).unwrap()
}

/// Also pins an iceoryx2 property the end of a run relies on: samples already sent stay
/// readable after their publisher is dropped, so the last frame is not lost when a
/// process leaves.
#[test]
fn header_is_stamped_and_samples_survive_their_publisher() {
    ipc::quiet_logging();
    let d = domain(0x1111, "stamp");
    let _lock = d.lock().unwrap();
    {
        let a = Endpoint::open(&d, "a", Delivery::Lossless, ipc::Wakeup::Event).unwrap();
        let b = Endpoint::open(&d, "b", Delivery::Lossless, ipc::Wakeup::Event).unwrap();
        let sub = b.subscriber::<PlantState>(Topic::State, 16).unwrap();
        {
            let publisher = a.publisher::<PlantState>(Topic::State).unwrap();
            let mut s = PlantState::default();
            s.state[0] = 600.0;
            let t = publisher.send(s, 7, 0.007).unwrap();
            assert!(t > 0);
            let got = sub.try_recv().unwrap().expect("sample");
            assert_eq!(got.header.run_id, 0x1111);
            assert_eq!(got.header.frame, 7);
            assert!((got.header.sim_time_s - 0.007).abs() < 1e-15);
            assert!(got.header.publish_ns >= t);
            assert_eq!(got.state[0], 600.0);
            publisher.send(s, 8, 0.008).unwrap();
        } // publisher dropped before frame 8 is read
        assert_eq!(sub.try_recv().unwrap().expect("frame 8").header.frame, 8);
        assert!(sub.try_recv().unwrap().is_none());
    }
    d.remove_all();
    let _ = std::fs::remove_dir_all(base("stamp"));
    assert!(d.leftovers().is_empty(), "{:?}", d.leftovers());
}

#[test]
fn wait_returns_on_notify_and_times_out_without() {
    ipc::quiet_logging();
    let d = domain(0x2222, "wait");
    let _lock = d.lock().unwrap();
    {
        let e = Endpoint::open(&d, "e", Delivery::DropOldest, ipc::Wakeup::Event).unwrap();
        let sub = e.subscriber::<Measurement>(Topic::Measurement, 4).unwrap();
        let publisher = e.publisher::<Measurement>(Topic::Measurement).unwrap();
        let t = std::time::Instant::now();
        sub.wait(Duration::from_millis(50)).unwrap();
        assert!(t.elapsed() >= Duration::from_millis(40));
        publisher.send(Measurement::default(), 1, 0.0).unwrap();
        let t = std::time::Instant::now();
        sub.wait(Duration::from_secs(2)).unwrap();
        assert!(t.elapsed() < Duration::from_millis(500));
        assert!(sub.try_recv().unwrap().is_some());
        // Safe overflow: a full queue keeps the newest samples.
        for k in 0..10 {
            publisher.send(Measurement::default(), k, 0.0).unwrap();
        }
        let frames: Vec<u64> = std::iter::from_fn(|| sub.try_recv().unwrap())
            .map(|m| m.header.frame)
            .collect();
        assert_eq!(frames, vec![6, 7, 8, 9]);
    }
    d.remove_all();
    let _ = std::fs::remove_dir_all(base("wait"));
}

#[test]
fn two_runs_do_not_see_each_other() {
    ipc::quiet_logging();
    let d1 = domain(0x3333, "iso");
    let d2 = domain(0x4444, "iso");
    let (_l1, _l2) = (d1.lock().unwrap(), d2.lock().unwrap());
    {
        let e1 = Endpoint::open(&d1, "p", Delivery::Lossless, ipc::Wakeup::Event).unwrap();
        let e2 = Endpoint::open(&d2, "p", Delivery::Lossless, ipc::Wakeup::Event).unwrap();
        let s1 = e1.subscriber::<PlantState>(Topic::State, 4).unwrap();
        let s2 = e2.subscriber::<PlantState>(Topic::State, 4).unwrap();
        let p1 = e1.publisher::<PlantState>(Topic::State).unwrap();
        p1.send(PlantState::default(), 1, 0.0).unwrap();
        assert!(s1.try_recv().unwrap().is_some());
        assert!(s2.try_recv().unwrap().is_none());
        assert_eq!(s2.connections(), (0, 1));
        assert_eq!(s1.connections(), (1, 1));
    }
    d1.remove_all();
    d2.remove_all();
    let _ = std::fs::remove_dir_all(base("iso"));
}

#[test]
fn a_dead_runs_files_are_found_and_removed() {
    ipc::quiet_logging();
    let b = base("stale");
    let live = RunDomain::new(RunId::new(0x5555), &b).unwrap();
    let dead = RunDomain::new(RunId::new(0x6666), &b).unwrap();
    let _guard = live.lock().unwrap();
    let e_live = Endpoint::open(&live, "x", Delivery::Lossless, ipc::Wakeup::Event).unwrap();
    let _p_live = e_live.publisher::<PlantState>(Topic::State).unwrap();
    {
        // A run whose launcher went away: lock taken and released, files left behind.
        let g = dead.lock().unwrap();
        let e = Endpoint::open(&dead, "x", Delivery::Lossless, ipc::Wakeup::Event).unwrap();
        let p = e.publisher::<PlantState>(Topic::State).unwrap();
        std::mem::forget(p); // keep its shared memory around, as a crash would
        std::mem::forget(e);
        drop(g);
    }
    assert!(!dead.leftovers().is_empty());
    let report = ipc::remove_stale_runs(&b);
    assert!(report.runs.contains(&RunId::new(0x6666)), "{report:?}");
    assert!(!report.runs.contains(&RunId::new(0x5555)), "{report:?}");
    assert!(dead.leftovers().is_empty(), "{:?}", dead.leftovers());
    assert!(
        !live.leftovers().is_empty(),
        "the live run must be left alone"
    );
    drop(_p_live);
    drop(e_live);
    live.remove_all();
    let _ = std::fs::remove_dir_all(&b);
}

/// A wait shorter than a microsecond returns at once. iceoryx2 0.10 passes the timeout to
/// `SO_RCVTIMEO` truncated to whole microseconds, and a zero timeval there means "never time
/// out": a real-time plant whose deadline was 0.5 us away would otherwise sleep until the
/// next notification, which never comes when the stage feeding it has stopped.
#[test]
fn a_sub_microsecond_wait_does_not_block_forever() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicU64, Ordering};
    extern "C" fn nothing(_: libc::c_int) {}
    ipc::quiet_logging();
    // A rescuer interrupts a wait that has lasted 3 s with a signal (a wait returns early
    // on one), so a wait that blocks is reported instead of hanging the test. No second
    // iceoryx2 node is involved. State: 0 idle, 1 armed, 2 rescued, 3 quit.
    // SAFETY: installing a no-op handler for SIGUSR1 (no SA_RESTART, so the wait sees EINTR).
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = nothing as extern "C" fn(libc::c_int) as usize;
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(libc::SIGUSR1, &sa, std::ptr::null_mut());
    }
    // SAFETY: the calling thread's own id.
    let me = unsafe { libc::pthread_self() };
    let state = Arc::new(AtomicU64::new(0));
    let rescuer = {
        let state = state.clone();
        std::thread::spawn(move || {
            let mut armed_at = None;
            loop {
                match state.load(Ordering::SeqCst) {
                    1 => {
                        let t = *armed_at.get_or_insert_with(std::time::Instant::now);
                        if t.elapsed() > Duration::from_secs(3) {
                            state.store(2, Ordering::SeqCst);
                            // SAFETY: `me` is the test thread, alive until it joins us.
                            unsafe { libc::pthread_kill(me, libc::SIGUSR1) };
                        }
                    }
                    3 => return,
                    _ => armed_at = None,
                }
                std::thread::sleep(Duration::from_millis(5));
            }
        })
    };
    let d = domain(0x5555, "short");
    let _lock = d.lock().unwrap();
    {
        let e = Endpoint::open(&d, "e", Delivery::DropOldest, ipc::Wakeup::Event).unwrap();
        let sub = e.subscriber::<Measurement>(Topic::Measurement, 4).unwrap();
        // A publisher exists, so the listener has a peer; it never notifies.
        let _quiet = e.publisher::<Measurement>(Topic::Measurement).unwrap();
        for ns in [0u64, 1, 500, 999, 1_000, 1_500] {
            state.store(1, Ordering::SeqCst);
            let t = std::time::Instant::now();
            sub.wait(Duration::from_nanos(ns)).unwrap();
            let took = t.elapsed();
            let rescued = state.swap(0, Ordering::SeqCst) == 2;
            assert!(
                !rescued && took < Duration::from_secs(1),
                "wait({ns} ns) blocked until interrupted ({took:?})"
            );
        }
    }
    state.store(3, Ordering::SeqCst);
    rescuer.join().unwrap();
    d.remove_all();
    let _ = std::fs::remove_dir_all(base("short"));
}
