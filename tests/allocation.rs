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
use vibrogrind::scene::{Mode, PassPattern, SurfaceIndex};
use vibrogrind::sim::Simulation;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

#[test]
fn steps_inside_a_pass_do_not_allocate() {
    for (mode, surface, passes) in [
        (
            Mode::Conventional,
            SurfaceIndex::Time,
            PassPattern::Continuous,
        ),
        (Mode::Vibratory, SurfaceIndex::Time, PassPattern::Continuous),
        (
            Mode::Vibratory,
            SurfaceIndex::Position,
            PassPattern::Continuous,
        ),
        (
            Mode::Vibratory,
            SurfaceIndex::Position,
            PassPattern::Reciprocating,
        ),
    ] {
        let mut scene = common::scene("paper-compare.toml");
        scene.process.surface = surface;
        scene.process.passes = passes;
        scene.process.overrun_mm = Some(10.0);
        scene.t_end_s = 2.0;
        let mut sim = Simulation::new(&scene, mode).unwrap();
        // Five passes first: the history then spans both delays, and its sample
        // buffers, which drop their dead front in bulk once it exceeds 4096 samples,
        // have been through that cycle and reached their largest size.
        while sim.pass() < 5 {
            sim.advance().unwrap();
        }
        // Up to the step that lands on the pass's end (through a reciprocating
        // table's reversals); the next call starts a pass with a new model, which may
        // allocate.
        let on_pass_end = |sim: &Simulation| {
            let clock = sim.model().passes();
            clock.segment_ends_pass() && sim.t() >= clock.segment_end_s()
        };
        let before = sim.stats();
        let region = Region::new(GLOBAL);
        while !on_pass_end(&sim) {
            sim.advance().unwrap();
        }
        let change = region.change();
        let steps = sim.stats().accepted_steps - before.accepted_steps;
        assert!(
            steps > 1000,
            "{mode:?}, {surface:?}, {passes:?}: only {steps} steps counted"
        );
        assert!(
            change.allocations == 0 && change.reallocations == 0,
            "{mode:?}, {surface:?}, {passes:?}: {} allocations and {} reallocations in {steps} steps of a pass",
            change.allocations,
            change.reallocations
        );
    }
}
