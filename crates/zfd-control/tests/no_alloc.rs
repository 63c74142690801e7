//! The tick allocates nothing: a counting global allocator around
//! `Controller::step`, in drag (compensation) and in tracking (a
//! reference, the guiding button's hold), on the paper arm and on the stock
//! Panda, through a sensor fault's safe stop as well.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use zfd_control::{Controller, ControllerConfig, Reference, Sensors};
use zfd_core::{Mode, Robot};

struct Counting;

thread_local! {
    /// Allocations made on this thread (tests run on threads of their own).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

// SAFETY: forwards to the system allocator unchanged; only counts.
#[allow(unsafe_code)]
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

/// Runs `ticks` steps with encoder counts that move (so the estimator, the
/// compensator and the FOC all see changing input) and returns how many
/// allocations they made.
fn allocations_in_ticks(robot: &Robot, mode: Mode, reference: Option<&Reference>) -> usize {
    allocations_with(robot, ControllerConfig::for_mode(mode), reference)
}

fn allocations_with(robot: &Robot, cfg: ControllerConfig, reference: Option<&Reference>) -> usize {
    let counts_per_rev = 1 << 17;
    let at_start = allocations();
    let mut c = Controller::new(robot, counts_per_rev, cfg).unwrap();
    assert!(
        allocations() > at_start,
        "the counter sees the construction's allocations"
    );
    let mut s = Sensors::default();
    // warm-up tick (first-tick initialisation of the estimator)
    let _ = c.step(&s, reference);
    let before = allocations();
    for k in 0..2_000i64 {
        for j in 0..robot.dof() {
            s.encoder_counts[j] = (k * (j as i64 + 1) * 37) % 40_000;
        }
        // pressed and let go every 500 ticks: each release starts a hold
        s.guide_button = (k / 500) % 2 == 1;
        let cmd = c.step(&s, reference);
        std::hint::black_box(cmd);
    }
    // a sensor fault (NaN current): the safe stop's path allocates nothing either
    s.i_abc[0].a = f64::NAN;
    for _ in 0..10 {
        std::hint::black_box(c.step(&s, reference));
    }
    allocations() - before
}

#[test]
fn a_tick_allocates_nothing_on_the_paper_arm() {
    let robot = Robot::paper_arm();
    for mode in [Mode::GravityFriction, Mode::Full] {
        assert_eq!(allocations_in_ticks(&robot, mode, None), 0, "{mode:?}");
    }
    let reference = Reference::default();
    assert_eq!(
        allocations_in_ticks(&robot, Mode::Full, Some(&reference)),
        0
    );
}

#[test]
fn a_tick_allocates_nothing_on_a_panda() {
    // the stock Panda (example-robot-data, BSD; tests/data/panda.LICENSE),
    // fingers locked, drives sized by the auto rule: a 7-joint tree
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/panda.urdf");
    let locked = [("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)];
    let robot = Robot::from_urdf_file_locked(path, &locked).unwrap();
    let (robot, _) = robot.with_auto_drives().unwrap();
    assert_eq!(robot.dof(), 7);
    for mode in [Mode::GravityFriction, Mode::Full] {
        assert_eq!(allocations_in_ticks(&robot, mode, None), 0, "{mode:?}");
    }
    let reference = Reference::default();
    assert_eq!(
        allocations_in_ticks(&robot, Mode::Full, Some(&reference)),
        0
    );
}
