//! The tick does no heap allocation in steady state: a counting global allocator over 10^4
//! ticks of a real run (model, kinematics, planners, both controllers over the pty loopback,
//! the logger queue). Its own test binary, because it installs a global allocator; it counts
//! only on the thread that runs the ticks.
#![allow(unsafe_code)] // A GlobalAlloc wrapper is unsafe by definition; it only forwards.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn counting() -> bool {
    COUNTING.try_with(Cell::get).unwrap_or(false)
}

// SAFETY: every call forwards to the system allocator unchanged; the counter is an atomic.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steady_state_ticks_do_not_allocate() {
    use daemon::config::Config;
    use daemon::log::{Logger, RunInfo};
    use daemon::options::StopFlags;
    use daemon::runner::{Peers, Runner, open_drivers};
    use daemon::setup::Setup;
    use daemon::sim::Simulation;
    use format::Phase;
    use format::axes::PerController;
    use stepper::clock::ManualClock;

    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let profile = plan::profile::Profile::load(&root.join("configs/storm.toml")).expect("profile");
    let config = Config::builtin();
    let plan = plan::run_plan::RunPlan::new(profile, config.platform.clone()).expect("plan");
    let setup = Setup::new(&config).expect("setup");
    let clock = ManualClock::new();
    let sim = Simulation::start(
        &setup.axes,
        PerController([None, None]),
        Some(Arc::new(clock.clone())),
    )
    .expect("virtual controllers");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("alloc_test");
    let _ = std::fs::remove_dir_all(&dir);
    let info = RunInfo {
        profile_name: "alloc".into(),
        profile_text: plan.profile.text.clone(),
        config_text: String::new(),
        seed: 7,
        plan_json: plan.to_json().to_string(),
        start_unix_ns: 0,
        tick_hz: config.tick_hz,
        mode: format::RunMode::SimulateFast,
    };
    // Room for every record of the test, so a slow logger cannot make the tick report a loss.
    let logger = Logger::start(&dir, info, 20_000, false).expect("logger");
    let drivers = open_drivers(
        &setup,
        &sim.paths,
        Peers::Virtual { fast: true },
        &(Arc::new(clock.clone()) as stepper::clock::SharedClock),
    )
    .expect("drivers");
    let mut runner = Runner::connect(
        plan,
        setup,
        drivers,
        clock,
        logger.sender().clone(),
        Arc::new(StopFlags::default()),
        None,
    )
    .map_err(|e| e.to_string())
    .expect("connect");
    // Warm up past the start move and the ramp-in (state changes log events, which allocate).
    while runner.phase() != Phase::Run {
        assert!(runner.step().expect("tick"), "still running");
    }
    for _ in 0..100 {
        runner.step().expect("tick");
    }
    COUNTING.with(|c| c.set(true));
    for _ in 0..10_000 {
        runner.step().expect("tick");
    }
    COUNTING.with(|c| c.set(false));
    assert_eq!(runner.phase(), Phase::Run);
    let n = ALLOCATIONS.load(Ordering::Relaxed);
    drop(runner);
    let _ = logger.finish();
    assert_eq!(n, 0, "{n} heap allocations in 10^4 steady-state ticks");
}
