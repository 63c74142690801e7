//! The hot paths allocate nothing: a counting global allocator observes the
//! RK4 steps, the FOC step and the MTPA reference.
#![allow(unsafe_code)] // implementing GlobalAlloc is unsafe by definition

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use zfd_pmsm::{
    Abc, CurrentController, CurrentStrategy, Dq, EnergyLedger, FocConfig, MotorInput, MotorParams,
    MotorState, Pmsm, Rk4,
};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn hot_paths_do_not_allocate() {
    let p = MotorParams::preset_a();
    let m = Pmsm::new(p).unwrap();
    let rk4 = Rk4::new(1e-4, 4).unwrap();
    let mut c = CurrentController::new(&m, FocConfig::default_for(&p).unwrap()).unwrap();
    let mut x = MotorState::default();
    let mut led = EnergyLedger::default();
    let u = MotorInput {
        ud: 0.5,
        uq: 3.0,
        load_torque: 0.01,
    };

    let before = ALLOCS.load(Ordering::SeqCst);
    let mut acc = 0.0;
    for k in 0..1000 {
        m.step(&mut x, &u, &rk4);
        m.step_imposed_speed(&mut x, u.voltage(), 10.0, &rk4);
        m.step_with_energy(&mut x, &mut led, &u, &rk4);
        m.step_with_input_fn(&mut x, k as f64 * 1e-4, &rk4, |t| MotorInput { uq: t, ..u });
        let r = m.current_reference(0.3, CurrentStrategy::Mtpa).unwrap();
        let out = c.step(
            Abc {
                a: 1.0,
                b: -0.3,
                c: -0.7,
            },
            x.theta,
            x.w,
            r.current,
        );
        let out2 = c.step(
            Abc {
                a: f64::NAN,
                b: 0.0,
                c: 0.0,
            },
            0.0,
            0.0,
            Dq::default(),
        );
        acc +=
            out.voltage.q + out2.voltage.d + m.current_derivative(x.current(), 1.0, out.voltage).d;
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(
        after - before,
        0,
        "hot paths allocated {} times",
        after - before
    );
}
