//! The real-time path allocates nothing after start-up: plant, sensor, controller and
//! actuator steps are counted by a global allocator that records every allocation made
//! on the stepping thread (the test harness's own threads allocate when they like).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: the thread-local may be gone while a thread shuts down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn stepping_every_model_allocates_nothing() {
    // The counter itself works: an allocation on this thread is seen.
    let probe = allocations();
    drop(std::hint::black_box(vec![1u8; 64]));
    assert_eq!(allocations(), probe + 1);
    // Noise, actuator dynamics and delay on, networks on: every code path of a step, under
    // each law (the actuator-aware ones with their copy's delay line).
    for law in [
        scenario::Law::ShinKim,
        scenario::Law::CommandFiltered,
        scenario::Law::Indi,
    ] {
        let mut s = scenario::builtin("sensor_noise").unwrap();
        s.actuator.dynamics = true;
        s.actuator.delay_s = 0.02;
        s.controller.nn1.dead_zone = 1e-9;
        s.controller.law = law;
        if law != scenario::Law::ShinKim {
            s.controller.delay_compensation.enabled = true;
            s.controller.delay_compensation.delay_s = 0.02;
        }
        let trim = s.trim().unwrap();
        let mut plant = plant_proc::Plant::new(&s).unwrap();
        let mut sensor = sensor_proc::Sensor::new(&s);
        // As the real-time controller process steps it: rehearsed on a spare copy on the
        // frame before each controller frame, which then takes the law's place and reads
        // its instruments ahead.
        let mut controller = Box::new(controller_proc::Controller::with_trim(&s, &trim));
        let mut rehearsal = controller_proc::Rehearsal::new(&controller);
        let mut actuator = actuator_proc::Actuator::new(&s, &trim.control);
        let mut command = trim.control;
        let before = allocations();
        for k in 0..3000u64 {
            let y = sensor.measure(plant.state());
            if k % s.decimation() == 0 {
                command = controller.step(&y).command;
                rehearsal.stepped(&y);
            } else if (k + 1) % s.decimation() == 0 {
                assert!(rehearsal.rehearse(&mut controller));
                controller.prepare();
            }
            let u = actuator.step(&command);
            plant.step(&u).unwrap();
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{}: {} allocations in 3000 frames",
            law.name(),
            after - before
        );
    }
}
