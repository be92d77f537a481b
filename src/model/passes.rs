//! Where the passes are: the drive's motion piece by piece (continuous passes, or a
//! reciprocating table's stroke), the time the previous pass ground the point under
//! the wheel (eq. 14's t − τ_p), and the phases of the wheel and the exciter.

use super::{Vec8, dof};

/// The phase of a rotation or oscillation, `phase0 + rate·(t − t0)`; kept continuous
/// when the rate changes during a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    t0_s: f64,
    phase0_rad: f64,
    rate_rad_per_s: f64,
}

impl Phase {
    pub fn new(rate_rad_per_s: f64) -> Self {
        Self {
            t0_s: 0.0,
            phase0_rad: 0.0,
            rate_rad_per_s,
        }
    }
    pub fn at(&self, t: f64) -> f64 {
        self.phase0_rad + self.rate_rad_per_s * (t - self.t0_s)
    }
    /// The same phase at `t`, turning at `rate` from then on.
    pub fn continued(&self, t: f64, rate_rad_per_s: f64) -> Self {
        Self {
            t0_s: t,
            phase0_rad: self.at(t),
            rate_rad_per_s,
        }
    }
}

/// The sine and cosine of two phases (the wheel's and the exciter's) at the stages of
/// the step being taken, so that a right-hand side needs no `sin_cos` of its own.
///
/// PERF: `sin` and `sin_cos` were a tenth of a run (three calls per evaluation). At
/// the step's start both phases are computed exactly, and each stage's value comes
/// from them by the rotation `sin(φ + δ) = sin φ·cos δ + cos φ·sin δ` through the
/// stage's offset `δ = rate·c·h`; the rotations are computed again only when the step
/// changes. Re-anchored at every step, rounding cannot drift: a stage's value differs
/// from a direct `sin_cos` by rounding only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StagePhases {
    /// The step and the nodes the rotations are for (NaN: none yet).
    h: f64,
    nodes: [f64; STAGE_NODES],
    rotations: [[(f64, f64); STAGE_NODES]; 2],
    /// The step's start and its stage times, and (sin, cos) of both phases there.
    times: [f64; STAGE_NODES + 1],
    values: [[(f64, f64); STAGE_NODES + 1]; 2],
}

/// Stage nodes remembered beyond the start (Dormand–Prince has five distinct ones).
const STAGE_NODES: usize = 8;

impl Default for StagePhases {
    fn default() -> Self {
        Self {
            h: f64::NAN,
            nodes: [f64::NAN; STAGE_NODES],
            rotations: [[(0.0, 1.0); STAGE_NODES]; 2],
            times: [f64::NAN; STAGE_NODES + 1],
            values: [[(0.0, 1.0); STAGE_NODES + 1]; 2],
        }
    }
}

impl StagePhases {
    /// A step of size `h` from `t` begins, with its stages at `t + c·h` for the
    /// `nodes` c (as the solver computes those times).
    pub fn step_begins(&mut self, phases: [&Phase; 2], t: f64, h: f64, nodes: &[f64]) {
        let nodes = &nodes[..nodes.len().min(STAGE_NODES)];
        if h != self.h || self.nodes[..nodes.len()] != *nodes {
            self.h = h;
            self.nodes = [f64::NAN; STAGE_NODES];
            self.nodes[..nodes.len()].copy_from_slice(nodes);
            for (rotations, phase) in self.rotations.iter_mut().zip(phases) {
                for (r, &c) in rotations.iter_mut().zip(nodes) {
                    let (sin, cos) = (phase.rate_rad_per_s * c * h).sin_cos();
                    *r = (sin, cos);
                }
            }
        }
        self.times = [f64::NAN; STAGE_NODES + 1];
        self.times[0] = t;
        for (time, &c) in self.times[1..].iter_mut().zip(nodes) {
            *time = t + c * h;
        }
        for ((values, rotations), phase) in self.values.iter_mut().zip(&self.rotations).zip(phases)
        {
            let (sin, cos) = phase.at(t).sin_cos();
            values[0] = (sin, cos);
            for (v, &(s_d, c_d)) in values[1..].iter_mut().zip(rotations) {
                *v = (sin * c_d + cos * s_d, cos * c_d - sin * s_d);
            }
        }
    }

    /// (sin, cos) of phase `k` (0 or 1, in the order given to
    /// [`StagePhases::step_begins`]) at `t`: from the stages when `t` is one of them,
    /// else computed.
    pub fn sin_cos(&self, k: usize, phase: &Phase, t: f64) -> (f64, f64) {
        match self.times.iter().position(|&s| s == t) {
            Some(i) => self.values[k][i],
            None => phase.at(t).sin_cos(),
        }
    }
}

/// Where the passes are: the current one started at `start_s` with `feed`; the one
/// before it, if any, at `previous`. With the feed constant within a pass, the point
/// under the wheel at `t` was under it in the previous pass at
/// `previous.start + (t − start)·feed / previous.feed` (eq. 14's t − τ_p). The drive
/// moves piece by piece ([`Segment`]): one piece per pass at the feed for continuous
/// passes, three for a reciprocating stroke ([`Stroke`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassClock {
    pub start_s: f64,
    pub feed_m_per_s: f64,
    /// The ground length L.
    pub length_m: f64,
    pub previous: Option<PreviousPass>,
    /// The stroke of a reciprocating table, `None` for continuous passes.
    pub stroke: Option<Stroke>,
    /// The piece of the drive's motion in force now.
    pub segment: Segment,
}

/// When the pass before the current one started, and at what feed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreviousPass {
    pub start_s: f64,
    pub feed_m_per_s: f64,
}

/// A piece of the drive's motion at constant acceleration, from `t0_s` to `end_s`.
/// The simulation steps onto its end and restarts there, as at a pass start: the
/// acceleration jumps, and with it the inertial load of the tables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub t0_s: f64,
    pub x0_m: f64,
    pub v0_m_per_s: f64,
    pub a_m_per_s2: f64,
    pub end_s: f64,
}

/// Where a reciprocating table is in its stroke (docs/model.md §9.5). The wheel's
/// nominal place on the workpiece runs from −o to L + o; the table cruises at the
/// feed over [−o/2, L + o/2], so that the wheel enters and leaves the work at
/// constant speed, and reverses over the outer halves of the overruns at
/// a = v0²/o.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stroke {
    /// +1: towards the workpiece's far end (the first pass), −1: back.
    pub direction: f64,
    pub overrun_m: f64,
    pub phase: StrokePhase,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StrokePhase {
    Accelerate,
    Cruise,
    Decelerate,
}

impl StrokePhase {
    /// How long the phase lasts at feed `v0` over a workpiece of length `l` with
    /// overrun `o`: half an overrun at `a = v0²/o` from or to rest takes `o/v0`; the
    /// cruise runs over the work and half of each overrun.
    fn duration_s(self, v0: f64, l: f64, o: f64) -> f64 {
        match self {
            StrokePhase::Accelerate | StrokePhase::Decelerate => o / v0,
            StrokePhase::Cruise => (l + o) / v0,
        }
    }
}

/// One way of a stroke: its three phases.
pub(super) fn one_way_s(v0: f64, l: f64, o: f64) -> f64 {
    [
        StrokePhase::Accelerate,
        StrokePhase::Cruise,
        StrokePhase::Decelerate,
    ]
    .map(|p| p.duration_s(v0, l, o))
    .iter()
    .sum()
}

impl Stroke {
    /// The piece of the motion of this phase, starting at `t` at feed `v0` over a
    /// workpiece of length `l`.
    fn segment(&self, t: f64, v0: f64, l: f64) -> Segment {
        let (d, o) = (self.direction, self.overrun_m);
        let turn = if d > 0.0 { -o } else { l + o };
        let a = v0 * v0 / o;
        let (x0, v, acc) = match self.phase {
            StrokePhase::Accelerate => (turn, 0.0, d * a),
            StrokePhase::Cruise => (turn + 0.5 * d * o, d * v0, 0.0),
            StrokePhase::Decelerate => (turn + d * (l + 1.5 * o), d * v0, -d * a),
        };
        let duration = self.phase.duration_s(v0, l, o);
        Segment {
            t0_s: t,
            x0_m: x0,
            v0_m_per_s: v,
            a_m_per_s2: acc,
            end_s: t + duration,
        }
    }
}

impl PassClock {
    /// The first pass at `feed`: from the workpiece's start on for continuous passes;
    /// for a reciprocating table of overrun `overrun_m`, cruising into the workpiece
    /// from half the overrun before it.
    pub fn first(feed_m_per_s: f64, length_m: f64, overrun_m: Option<f64>) -> Self {
        let stroke = overrun_m.map(|overrun_m| Stroke {
            direction: 1.0,
            overrun_m,
            phase: StrokePhase::Cruise,
        });
        let segment = match &stroke {
            Some(stroke) => stroke.segment(0.0, feed_m_per_s, length_m),
            None => Segment {
                t0_s: 0.0,
                x0_m: 0.0,
                v0_m_per_s: feed_m_per_s,
                a_m_per_s2: 0.0,
                end_s: length_m / feed_m_per_s,
            },
        };
        Self {
            start_s: 0.0,
            feed_m_per_s,
            length_m,
            previous: None,
            stroke,
            segment,
        }
    }
    /// The time at which the previous pass ground the point now under the wheel
    /// (continuous passes).
    pub fn previous_time(&self, t: f64) -> f64 {
        match self.previous {
            Some(p) => p.start_s + (t - self.start_s) * self.feed_m_per_s / p.feed_m_per_s,
            None => t - self.length_m / self.feed_m_per_s,
        }
    }
    /// The drive's position at `t`: the wheel's nominal place along the workpiece for
    /// a reciprocating table, the travel since the run's start for continuous passes.
    pub fn drive_position(&self, t: f64) -> f64 {
        let g = &self.segment;
        let dt = t - g.t0_s;
        g.x0_m + dt * (g.v0_m_per_s + 0.5 * g.a_m_per_s2 * dt)
    }
    /// The drive's speed at `t`.
    pub fn drive_velocity(&self, t: f64) -> f64 {
        self.segment.v0_m_per_s + self.segment.a_m_per_s2 * (t - self.segment.t0_s)
    }
    /// The drive's acceleration now.
    pub fn drive_acceleration(&self) -> f64 {
        self.segment.a_m_per_s2
    }
    /// The direction in which the wheel cuts in this pass: +1, or −1 on the return
    /// stroke of a reciprocating table.
    pub fn direction(&self) -> f64 {
        self.stroke.map_or(1.0, |s| s.direction)
    }
    /// The wheel's nominal place along the workpiece, from its start (beyond its ends
    /// in a reciprocating table's overruns).
    pub fn along_m(&self, t: f64) -> f64 {
        match self.stroke {
            Some(_) => self.drive_position(t),
            None => self.drive_position(t) - self.segment.x0_m,
        }
    }
    /// When the piece of motion in force ends.
    pub fn segment_end_s(&self) -> f64 {
        self.segment.end_s
    }
    /// Whether the piece of motion in force ends the pass.
    pub fn segment_ends_pass(&self) -> bool {
        self.stroke
            .is_none_or(|s| s.phase == StrokePhase::Decelerate)
    }
    /// The next piece of motion within the pass, from `t` on.
    pub fn next_segment(&self, t: f64) -> Self {
        let mut clock = *self;
        if let Some(stroke) = &mut clock.stroke {
            stroke.phase = match stroke.phase {
                StrokePhase::Accelerate => StrokePhase::Cruise,
                StrokePhase::Cruise | StrokePhase::Decelerate => StrokePhase::Decelerate,
            };
            clock.segment = stroke.segment(t, self.feed_m_per_s, self.length_m);
        }
        clock
    }
    /// The clock of the next pass, starting at `t` with `feed`: on at the feed, or
    /// the other way from the turning point.
    pub fn next(&self, t: f64, feed_m_per_s: f64) -> Self {
        let stroke = self.stroke.map(|s| Stroke {
            direction: -s.direction,
            phase: StrokePhase::Accelerate,
            ..s
        });
        let segment = match &stroke {
            Some(stroke) => stroke.segment(t, feed_m_per_s, self.length_m),
            None => Segment {
                t0_s: t,
                x0_m: self.drive_position(t),
                v0_m_per_s: feed_m_per_s,
                a_m_per_s2: 0.0,
                end_s: t + self.length_m / feed_m_per_s,
            },
        };
        Self {
            start_s: t,
            feed_m_per_s,
            length_m: self.length_m,
            previous: Some(PreviousPass {
                start_s: self.start_s,
                feed_m_per_s: self.feed_m_per_s,
            }),
            stroke,
            segment,
        }
    }
}

/// The generalised forces of the drive at `t`: the guideway friction −c_f·v_d on the
/// grinder table, and the inertial loads −m1·a_d and −m2·a_d that the drive's
/// acceleration puts on the tables in the deviation coordinates (zero for continuous
/// passes; docs/model.md §9.5).
pub(super) fn drive_load(
    friction_ns_per_m: f64,
    (m1, m2): (f64, f64),
    clock: &PassClock,
    t: f64,
) -> Vec8 {
    let a = clock.drive_acceleration();
    let mut load = Vec8::zeros();
    load[dof::U1] = -friction_ns_per_m * clock.drive_velocity(t) - m1 * a;
    load[dof::U2] = -m2 * a;
    load
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stages' sines and cosines agree with direct ones to rounding, for phases of
    /// hundreds of radians; another time is computed directly; a new step size gets
    /// rotations of its own.
    #[test]
    fn stage_phases_rotate_from_the_step_start_to_rounding() {
        let wheel = Phase::new(300.0).continued(0.2, 310.0);
        let exciter = Phase::new(2.0 * std::f64::consts::PI * 140.0);
        let nodes = [0.2, 0.3, 0.8, 8.0 / 9.0, 1.0];
        let mut stages = StagePhases::default();
        for (t, h) in [(0.7, 1e-4), (0.7001, 1e-4), (0.7002, 3.7e-5)] {
            stages.step_begins([&wheel, &exciter], t, h, &nodes);
            for (k, phase) in [&wheel, &exciter].into_iter().enumerate() {
                for time in std::iter::once(t).chain(nodes.iter().map(|&c| t + c * h)) {
                    let (sin, cos) = stages.sin_cos(k, phase, time);
                    let (want_sin, want_cos) = phase.at(time).sin_cos();
                    // The phase itself (~1e3 rad) is rounded to ~1e-13 rad.
                    assert!((sin - want_sin).abs() < 1e-12, "{t} {k} {time}");
                    assert!((cos - want_cos).abs() < 1e-12, "{t} {k} {time}");
                }
                let other = t + 0.5 * h;
                assert_eq!(stages.sin_cos(k, phase, other), phase.at(other).sin_cos());
            }
        }
    }

    const V0: f64 = 10.0 / 60.0;
    const L: f64 = 0.025;

    /// Continuous passes: each lasts L/v0, the drive moves on without a jump, and the
    /// point under the wheel was there one pass period back (eq. 14), also after a
    /// change of feed.
    #[test]
    fn continuous_passes_follow_each_other_at_the_feed() {
        let first = PassClock::first(V0, L, None);
        assert!((first.segment_end_s() - 0.15).abs() < 1e-15);
        assert!(first.segment_ends_pass());
        assert!((first.previous_time(0.1) - (0.1 - 0.15)).abs() < 1e-15);
        let second = first.next(0.15, 2.0 * V0);
        assert_eq!(second.drive_position(0.15), first.drive_position(0.15));
        assert!((second.segment_end_s() - 0.225).abs() < 1e-15);
        // Half-way through the second pass, the point was ground half-way through
        // the first.
        assert!((second.previous_time(0.1875) - 0.075).abs() < 1e-15);
        assert_eq!(second.direction(), 1.0);
        assert!((second.along_m(0.1875) - 0.5 * L).abs() < 1e-15);
    }

    /// A reciprocating stroke: the wheel cruises into the work from half the overrun
    /// before it, decelerates over the outer half of the overrun to rest at L + o,
    /// and the next pass runs back; position and speed are continuous at every piece.
    #[test]
    fn a_reciprocating_stroke_reverses_over_the_overrun() {
        let o = 0.010;
        let mut clock = PassClock::first(V0, L, Some(o));
        assert!((clock.along_m(0.0) + 0.5 * o).abs() < 1e-15);
        assert_eq!(clock.drive_velocity(0.0), V0);
        let mut at_rest = Vec::new();
        let mut directions = vec![clock.direction()];
        // Cruise and decelerate, then back: accelerate, cruise, decelerate.
        for _ in 0..5 {
            let t = clock.segment_end_s();
            let (x, v) = (clock.drive_position(t), clock.drive_velocity(t));
            clock = if clock.segment_ends_pass() {
                at_rest.push(x);
                clock.next(t, V0)
            } else {
                clock.next_segment(t)
            };
            assert!(
                (clock.drive_position(t) - x).abs() < 1e-15,
                "position jumps at {t}"
            );
            assert!(
                (clock.drive_velocity(t) - v).abs() < 1e-12,
                "speed jumps at {t}"
            );
            directions.push(clock.direction());
        }
        // The first stroke ends at rest beyond the far end, the second runs back to
        // rest beyond the near end, and the third sets off forwards again.
        assert!((at_rest[0] - (L + o)).abs() < 1e-15);
        assert!((at_rest[1] + o).abs() < 1e-15);
        assert_eq!(directions, [1.0, 1.0, -1.0, -1.0, -1.0, 1.0]);
        // Accelerating from rest: a = v0²/o, so after o/v0 the drive cruises at v0,
        // half an overrun before the work.
        let t = clock.segment_end_s();
        assert!((clock.drive_velocity(t) - V0).abs() < 1e-12);
        assert!((clock.drive_position(t) + 0.5 * o).abs() < 1e-15);
    }
}
