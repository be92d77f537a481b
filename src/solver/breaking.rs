//! The breaking points an integration must step onto: the images of aux jumps and
//! of located events one delay later (and again, for a few generations of kinks),
//! kept in time order with the closest merged, and the points of the graded mesh
//! around an event. At most [`MAX_PENDING`] are kept: beyond that the weakest is
//! dropped.

/// Classical breaking points of delayed states: `t0 + k·τ` up to this `k`. Each is
/// one order smoother than the last, so beyond the method's order they no longer
/// hurt accuracy (Bellen & Zennaro 2003, §3.1).
pub(super) const BREAKING_ORDER: u32 = 5;
/// Delays through which a kink is followed: that of a located event, and the
/// derivative jumps that a jump in a delayed read leaves. Each generation is one
/// order smoother in the state, so three take a jump in the first derivative to one
/// in the fourth, which a step may cross at an error of O(h⁵), the method's own.
pub const KINK_GENERATIONS: u8 = 3;
/// Weight of a kink's image against its source, for dropping the weakest.
pub(super) const KINK_WEIGHT_FACTOR: f64 = 0.1;
/// Weight of a located event: as strong as an aux jump 1e9 times the tolerance.
pub(super) const EVENT_WEIGHT: f64 = 1e9;
/// Halvings of the steps next to an event. The contact law makes the force behave
/// like `k3·g − K·g^(1/ε)` near a loss or regain of contact (g: the free depth,
/// ε = 0.8), a weak singularity that leaves the step next to it with a local error
/// of O(h^3.25) only. Steps that halve towards the event and double away from it
/// (a graded mesh) make that error negligible: 2^-8 of the step gives a factor 1.5e-8.
pub(super) const EVENT_GRADING: i32 = 8;
/// Where, as fractions of the step, the first step after a restart at which an aux
/// value jumps (a pass start's surface ζ) samples the aux values inside it too, from
/// its continuous extension. A read one delay later of the time just after the jump
/// interpolates the samples there with a stencil that cannot reach across the jump:
/// one-sided, its error constant is many times the centred one's, and the surface's
/// transient right after the jump is the fastest of the piece. With nodes four times
/// closer there, the error around the pass starts falls at the method's order from
/// the paper's step on; the steps and the output samples stay as they were.
pub(super) const AUX_JUMP_NODES: [f64; 2] = [0.25, 0.5];
/// A jump sampled so is at least this many times the system's tolerance (1 nm on the
/// model): the surface's at a pass start (µm) is, the wheel profile's wear coming
/// back each revolution (under 1 nm) is not, and those would cost 2 % more
/// evaluations on the paper runs for no gain in their error.
pub(super) const REFINED_JUMP_WEIGHT: f64 = 1e6;
/// Pending breaking points kept at most. Jumps of the wheel profile hardly decay
/// (each revolution removes a fraction λ·k of them), so in a long run their images
/// would crowd every step; beyond this count the weakest is dropped and counted in
/// [`super::Stats`].
pub const MAX_PENDING: usize = 128;

/// A time at which the right-hand side is not smooth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct BreakingPoint {
    pub(super) t: f64,
    /// Size of the aux jump whose image this is, over the system's tolerance; infinite
    /// for the classical breaking points of delayed states, which are never dropped.
    pub(super) weight: f64,
    /// Further delays through which a kink here propagates.
    pub(super) kink_generations: u8,
    /// The event function that changes sign here.
    pub(super) event: Option<usize>,
    /// An event or the first image of one: the weak singularity of the contact law is
    /// here too (a delayed read meets it), so the steps around it are graded.
    pub(super) singular: bool,
}

impl BreakingPoint {
    pub(super) fn merged(self, other: BreakingPoint) -> BreakingPoint {
        BreakingPoint {
            t: self.t,
            weight: self.weight.max(other.weight),
            kink_generations: self.kink_generations.max(other.kink_generations),
            event: self.event.or(other.event),
            singular: self.singular || other.singular,
        }
    }
}

/// The pending breaking points, in time order, with the closest merged, and the
/// points of the graded mesh around an event (smooth there, so landing on one needs
/// no restart; each lives one step, so they do not count against [`MAX_PENDING`]).
#[derive(Debug, Default)]
pub(super) struct BreakingPoints {
    pending: Vec<BreakingPoint>,
    mesh: Vec<f64>,
}

impl BreakingPoints {
    /// Adds `b`, merged with a pending point within `snap` of it; beyond
    /// [`MAX_PENDING`] the weakest pending point is dropped. Returns whether one was.
    pub(super) fn insert(&mut self, b: BreakingPoint, snap: f64) -> bool {
        let i = self.pending.partition_point(|p| p.t < b.t - snap);
        match self.pending.get_mut(i) {
            Some(p) if p.t <= b.t + snap => *p = p.merged(b),
            _ => self.pending.insert(i, b),
        }
        if self.pending.len() > MAX_PENDING {
            let weakest = self
                .pending
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.weight.total_cmp(&b.1.weight))
                .map(|(i, _)| i);
            if let Some(w) = weakest {
                self.pending.remove(w);
                return true;
            }
        }
        false
    }

    pub(super) fn insert_mesh(&mut self, t: f64) {
        let i = self.mesh.partition_point(|&m| m < t);
        self.mesh.insert(i, t);
    }

    /// The first place to land after `t`, and the event that changes sign there.
    pub(super) fn next_after(&self, t: f64) -> Option<(f64, Option<usize>)> {
        let b = self.pending.iter().find(|b| b.t > t);
        let m = self.mesh.iter().copied().find(|&m| m > t);
        match (b, m) {
            (Some(b), Some(m)) if m < b.t => Some((m, None)),
            (Some(b), _) => Some((b.t, b.event)),
            (None, m) => m.map(|m| (m, None)),
        }
    }

    /// Removes what lies up to `t` (within `snap`) and returns the breaking points
    /// among it merged into one at `t`.
    pub(super) fn take_up_to(&mut self, t: f64, snap: f64) -> Option<BreakingPoint> {
        let m = self.mesh.partition_point(|&m| m <= t + snap);
        self.mesh.drain(..m);
        let n = self.pending.partition_point(|b| b.t <= t + snap);
        let first = self.pending.drain(..n).reduce(BreakingPoint::merged);
        first.map(|b| BreakingPoint { t, ..b })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    fn point(t: f64, weight: f64) -> BreakingPoint {
        BreakingPoint {
            t,
            weight,
            kink_generations: 0,
            event: None,
            singular: false,
        }
    }

    /// Points within the snap are one: the stronger weight and the longer kink
    /// survive, and the event of either.
    #[test]
    fn close_points_merge_into_one() {
        let mut b = BreakingPoints::default();
        assert!(!b.insert(point(1.0, 2.0), 1e-6));
        let mut strong = point(1.0 + 5e-7, 7.0);
        strong.kink_generations = 3;
        strong.event = Some(1);
        assert!(!b.insert(strong, 1e-6));
        assert_eq!(b.pending.len(), 1);
        let p = b.pending[0];
        assert_eq!(
            (p.t, p.weight, p.kink_generations, p.event),
            (1.0, 7.0, 3, Some(1))
        );
    }

    /// The next place to land is the earlier of the next breaking point and the next
    /// mesh point; taking up to a time removes both kinds and merges the breaking
    /// points there into one at that time.
    #[test]
    fn the_next_landing_and_taking_what_lies_before_it() {
        let mut b = BreakingPoints::default();
        let mut e = point(2.0, 1.0);
        e.event = Some(0);
        b.insert(e, 1e-9);
        b.insert(point(3.0, 1.0), 1e-9);
        b.insert_mesh(1.5);
        b.insert_mesh(2.5);
        assert_eq!(b.next_after(1.0), Some((1.5, None)));
        assert_eq!(b.next_after(1.5), Some((2.0, Some(0))));
        assert_eq!(b.next_after(3.0), None);
        assert!(b.take_up_to(1.5, 1e-9).is_none());
        let landed = b.take_up_to(2.0 + 1e-10, 1e-9).unwrap();
        assert_eq!((landed.t, landed.event), (2.0 + 1e-10, Some(0)));
        assert_eq!(b.next_after(0.0), Some((2.5, None)));
        assert_eq!(b.pending.len(), 1);
    }

    proptest! {
        /// Whatever arrives, the pending points stay in time order and at most
        /// MAX_PENDING, and a point dropped to keep that bound is the weakest of
        /// all there were: never one stronger than a point kept.
        #[test]
        fn insert_keeps_order_and_drops_the_weakest(
            points in proptest::collection::vec((0.0f64..10.0, 0.0f64..1e6, any::<bool>()), 1..400)
        ) {
            let mut b = BreakingPoints::default();
            for (t, w, classical) in points {
                let weight = if classical { f64::INFINITY } else { w };
                let before = b.pending.clone();
                let dropped = b.insert(point(t, weight), 1e-12);
                prop_assert!(b.pending.windows(2).all(|p| p[0].t <= p[1].t));
                prop_assert!(b.pending.len() <= MAX_PENDING);
                if dropped {
                    let mut had: Vec<BreakingPoint> = before;
                    had.push(point(t, weight));
                    let gone: Vec<&BreakingPoint> = had
                        .iter()
                        .filter(|p| !b.pending.iter().any(|q| q.t == p.t && q.weight == p.weight))
                        .collect();
                    prop_assert_eq!(gone.len(), 1);
                    let kept_min = b.pending.iter().map(|p| p.weight).fold(f64::INFINITY, f64::min);
                    prop_assert!(gone[0].weight <= kept_min);
                }
            }
        }
    }
}
