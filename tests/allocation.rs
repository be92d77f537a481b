//! The stepping loop allocates nothing: a run's steps, breaking points and contact
//! events inside a pass reuse what the first passes allocated (issue: speed, "no
//! allocation in the stepping loop"). A counting global allocator sees every heap
//! allocation of the process; this file holds one test, so that no other test's
//! thread allocates while it counts.

// Tests may unwrap: a failure is the test failing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::alloc::System;

use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};
use vibrogrind::scene::{Mode, SurfaceIndex};
use vibrogrind::sim::Simulation;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

#[test]
fn steps_inside_a_pass_do_not_allocate() {
    for (mode, surface) in [
        (Mode::Conventional, SurfaceIndex::Time),
        (Mode::Vibratory, SurfaceIndex::Time),
        (Mode::Vibratory, SurfaceIndex::Position),
    ] {
        let mut scene = common::scene("paper-compare.toml");
        scene.process.surface = surface;
        let mut sim = Simulation::new(&scene, mode).unwrap();
        // Five passes first: the history then spans both delays, and its sample
        // buffers, which drop their dead front in bulk once it exceeds 4096 samples,
        // have been through that cycle and reached their largest size.
        while sim.pass() < 5 {
            sim.advance().unwrap();
        }
        // Up to the step that lands on the pass's end; the next call starts a pass
        // with a new model, which may allocate.
        let model = sim.model();
        let end_s = model.passes().end_s(model.workpiece_length_m());
        let before = sim.stats();
        let region = Region::new(GLOBAL);
        while sim.t() < end_s {
            sim.advance().unwrap();
        }
        let change = region.change();
        let steps = sim.stats().accepted_steps - before.accepted_steps;
        assert!(
            steps > 1000,
            "{mode:?}, {surface:?}: only {steps} steps counted"
        );
        assert!(
            change.allocations == 0 && change.reallocations == 0,
            "{mode:?}, {surface:?}: {} allocations and {} reallocations in {steps} steps of a pass",
            change.allocations,
            change.reallocations
        );
    }
}
