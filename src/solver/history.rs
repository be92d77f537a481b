//! The past of a delay system: dense-output segments of the state and point samples
//! of its aux values, each kept only as far back as the largest delay.
//!
//! Aux values may jump (the surface height at a pass start, the wheel profile where
//! contact began). Where the solver restarts, it records both one-sided values at the
//! same time, and those pairs split the samples into smooth pieces: a delayed read
//! interpolates within the piece that holds its time and never across a jump, and a
//! read that lands exactly on a jump takes the side its [`Side`] names.

use std::cell::{Cell, RefCell};
use std::collections::VecDeque;

use super::DelaySystem;

/// One accepted step `[t, t + h]` and the coefficients of its continuous extension.
#[derive(Debug, Clone)]
pub(super) struct Segment {
    pub t: f64,
    pub h: f64,
    /// Five vectors of length `n`: `y(t + θh) = c0 + θ(c1 + (1-θ)(c2 + θ(c3 + (1-θ)c4)))`.
    pub coefficients: Vec<f64>,
}

impl Segment {
    pub(super) fn eval(&self, t: f64, i: usize) -> f64 {
        let n = self.coefficients.len() / 5;
        let c = &self.coefficients;
        let th = (t - self.t) / self.h;
        let th1 = 1.0 - th;
        c[i] + th * (c[n + i] + th1 * (c[2 * n + i] + th * (c[3 * n + i] + th1 * c[4 * n + i])))
    }
}

/// Which one-sided value a read at a discontinuity takes.
///
/// A right-hand side evaluated at the start of a step belongs to the interval that
/// follows, so it reads right-hand limits; one evaluated at the end of a step (the
/// last two stages, and the sample taken there) belongs to the interval before, so it
/// reads left-hand limits. Breaking points are stepped onto, so only these two ends of
/// a step can meet a jump one delay back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

/// Bounded memory of the state (as segments) and of the aux values (as samples).
#[derive(Debug)]
pub struct History {
    t0: f64,
    n: usize,
    m: usize,
    max_delay: f64,
    segments: VecDeque<Segment>,
    /// Segments trimmed off the front, reused to avoid allocating on every step.
    spare: Vec<Vec<f64>>,
    /// Aux sample times (non-decreasing; two equal times are the left and the right
    /// value of a jump) and values (`m` per sample) from index `aux_start` on; the dead
    /// front is dropped in bulk, so lookups work on plain slices.
    aux_t: Vec<f64>,
    aux_v: Vec<f64>,
    aux_start: usize,
    /// Aux samples dropped from the front so far: `dropped + index` names a sample
    /// for as long as it lives.
    dropped: u64,
    /// Recent interpolants. The stage reads of a step fall in the same interval of
    /// the past, whose samples no longer change, so each is built once.
    interpolants: RefCell<[Option<Interpolant>; INTERPOLANT_CACHE]>,
    /// The slot of the interpolant each component read last: the stage reads of a
    /// step, in increasing time, mostly fall strictly inside its interval, and are
    /// answered from it without locating a sample.
    last_slot: Vec<Cell<usize>>,
    /// `dropped + index` of the last sample located for each component.
    hints: Vec<Cell<u64>>,
    /// Delayed reads (state components and aux values) so far, for `bench`.
    reads: Cell<u64>,
    /// `(of, into)`: aux value `into` is kept as the running integral of aux value
    /// `of`, so that a mean over a window of any length is exact (a difference of two
    /// reads) for whatever the samples hold.
    integrals: Vec<(usize, usize)>,
}

/// The interpolating polynomial of one aux component over one interval of the past,
/// in Newton's form `c0 + (t − x0)(c1 + (t − x1)(c2 + …))` over its stencil.
#[derive(Debug, Clone, Copy)]
struct Interpolant {
    /// `dropped + index` of the interval's left sample.
    key: u64,
    component: usize,
    /// Reads strictly between these times lie inside the interval and on none of its
    /// samples (see [`HIT_TOLERANCE`]).
    inside: (f64, f64),
    /// The right-hand sample's time and value, when no jump pair sits there: a read
    /// on it (as `t + h − τ` lands on a sample when τ is a whole number of steps)
    /// takes its value.
    right_sample: Option<(f64, f64)>,
    count: usize,
    nodes: [f64; STENCIL],
    coefficients: [f64; STENCIL],
}

impl Interpolant {
    fn at(&self, t: f64) -> f64 {
        let n = self.count;
        let mut p = self.coefficients[n - 1];
        for a in (0..n - 1).rev() {
            p = self.coefficients[a] + (t - self.nodes[a]) * p;
        }
        p
    }
}

/// A read this close (relative) to a sample is taken as on it: a breaking point's
/// image `b + τ`, read back at `(b + τ) − τ`, misses `b` by rounding only.
const HIT_TOLERANCE: f64 = 1e-13;

/// Nodes of the interpolation stencil for aux values: quintic Lagrange, whose error
/// O(h⁶) stays below the method's own O(h⁵), so that the delayed reads do not lower
/// its order (a cubic stencil makes the whole run 4th order).
const STENCIL: usize = 6;

/// Interpolants remembered, one slot per `(key·m + component) % INTERPOLANT_CACHE`.
const INTERPOLANT_CACHE: usize = 8;

/// Samples a stencil may pass over on each side where they are too close together.
const STENCIL_SCAN: usize = 32;

/// Aux samples kept beyond the largest delay so that the stencil stays centred.
const AUX_STENCIL_MARGIN: usize = STENCIL + STENCIL_SCAN;

impl History {
    pub(super) fn new(t0: f64, n: usize, m: usize, max_delay: f64) -> Self {
        Self {
            t0,
            n,
            m,
            max_delay,
            segments: VecDeque::new(),
            spare: Vec::new(),
            aux_t: Vec::new(),
            aux_v: Vec::new(),
            aux_start: 0,
            dropped: 0,
            interpolants: Default::default(),
            last_slot: vec![Cell::new(0); m],
            hints: vec![Cell::new(0); m],
            reads: Cell::new(0),
            integrals: Vec::new(),
        }
    }

    /// Keeps aux value `into` as the running integral of aux value `of` from the first
    /// sample on (see [`super::DelaySystem::aux_integrals`]).
    pub(super) fn integrate(&mut self, of: usize, into: usize) {
        self.integrals.push((of, into));
    }

    /// Delayed reads so far.
    pub(super) fn reads(&self) -> u64 {
        self.reads.get()
    }

    pub(super) fn widen(&mut self, max_delay: f64) {
        self.max_delay = self.max_delay.max(max_delay);
    }

    pub(super) fn push_segment(&mut self, t: f64, h: f64, coefficients: &[f64]) {
        let mut buf = self.spare.pop().unwrap_or_default();
        buf.clear();
        buf.extend_from_slice(coefficients);
        self.segments.push_back(Segment {
            t,
            h,
            coefficients: buf,
        });
    }

    /// Records the aux values at the end of an accepted step: the left-hand value at
    /// `t` (and the only one, unless a restart there adds a right-hand value).
    pub(super) fn record_left(&mut self, t: f64, values: &[f64]) {
        if self.m == 0 {
            return;
        }
        self.aux_t.push(t);
        self.aux_v.extend_from_slice(values);
        self.update_integrals();
    }

    /// The running integrals at the newest samples. Each interval's integral is taken
    /// again as samples arrive after it, until its stencil is centred (three samples
    /// beyond it): a one-sided stencil, and at the start of a piece a short one, errs
    /// where the surface turns sharply (a pass start), and the error would stay in
    /// every later value. Delayed reads lie a pass back, long after that.
    fn update_integrals(&mut self) {
        let len = self.aux_t.len() - self.aux_start;
        let first = len.saturating_sub(3).max(1);
        for a in 0..self.integrals.len() {
            let (of, into) = self.integrals[a];
            if len == 1 {
                // The first sample holds the initial function's integral.
                continue;
            }
            for k in first..len {
                let ts = &self.aux_t[self.aux_start..];
                let vs = &self.aux_v[self.aux_start * self.m..];
                let value = vs[(k - 1) * self.m + into] + self.interval_integral(ts, vs, k - 1, of);
                self.aux_v[(self.aux_start + k) * self.m + into] = value;
            }
        }
    }

    /// The integral of aux value `j`'s interpolant over the interval from sample
    /// `left` to the next: 3-point Gauss–Legendre, exact for the quintic.
    fn interval_integral(&self, ts: &[f64], vs: &[f64], left: usize, j: usize) -> f64 {
        // Nodes and weights on [0, 1] (Abramowitz & Stegun 25.4.29, mapped).
        const NODES: [f64; 3] = [0.112_701_665_379_258_31, 0.5, 0.887_298_334_620_741_7];
        const WEIGHTS: [f64; 3] = [5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0];
        let h = ts[left + 1] - ts[left];
        if h <= 0.0 {
            return 0.0;
        }
        let p = self.build(ts, vs, left, left + 1, j);
        h * NODES
            .iter()
            .zip(WEIGHTS)
            .map(|(x, w)| w * p.at(ts[left] + x * h))
            .sum::<f64>()
    }

    /// Records the right-hand value at `t`, where the system may have changed. A second
    /// restart at the same time replaces it; the left-hand value stays. Returns the
    /// left-hand value, to measure the jump.
    pub(super) fn record_right(&mut self, t: f64, values: &[f64]) -> Option<&[f64]> {
        if self.m == 0 {
            return None;
        }
        let len = self.aux_t.len();
        let pair =
            len >= self.aux_start + 2 && self.aux_t[len - 2] == t && self.aux_t[len - 1] == t;
        if pair {
            let from = self.aux_v.len() - self.m;
            self.aux_v[from..].copy_from_slice(values);
        } else {
            self.aux_t.push(t);
            self.aux_v.extend_from_slice(values);
        }
        // An integral does not jump: over the pair's empty interval it adds nothing.
        self.update_integrals();
        let len = self.aux_t.len();
        (len >= self.aux_start + 2 && self.aux_t[len - 2] == t)
            .then(|| &self.aux_v[(len - 2) * self.m..(len - 1) * self.m])
    }

    /// Drops what no delay can reach any more from time `t` on.
    pub(super) fn trim(&mut self, t: f64) {
        let oldest = t - self.max_delay;
        while self.segments.front().is_some_and(|s| s.t + s.h < oldest) {
            if let Some(s) = self.segments.pop_front() {
                self.spare.push(s.coefficients);
            }
        }
        let live = &self.aux_t[self.aux_start..];
        let dead = live
            .partition_point(|&s| s < oldest)
            .saturating_sub(AUX_STENCIL_MARGIN);
        self.aux_start += dead;
        if self.aux_start > 4096 && self.aux_start > self.aux_t.len() / 2 {
            self.aux_t.drain(..self.aux_start);
            self.aux_v.drain(..self.aux_start * self.m);
            self.dropped += self.aux_start as u64;
            self.aux_start = 0;
        }
    }

    /// Number of `f64` values held, to show that memory stays bounded.
    pub(super) fn stored_values(&self) -> usize {
        self.segments.len() * (5 * self.n + 2) + (self.aux_t.len() - self.aux_start) * (1 + self.m)
    }

    /// Index (into `ts`) of the first aux sample at or after `t`, starting from `hint`
    /// (the reads of one component advance with the run, so the last answer is close)
    /// or else from an interpolated guess; a short walk finds it, a binary search is
    /// the fallback.
    fn locate(ts: &[f64], t: f64, hint: Option<usize>) -> usize {
        let len = ts.len();
        let guess = (t - ts[0]) / (ts[len - 1] - ts[0]) * (len - 1) as f64 + 0.5;
        let mut i = match hint {
            Some(h) if h < len => h,
            _ if guess.is_finite() && guess >= 0.0 => (guess as usize).min(len - 1),
            _ => 0,
        };
        for _ in 0..8 {
            if ts[i] < t {
                if i + 1 == len {
                    return len;
                }
                i += 1;
            } else if i > 0 && ts[i - 1] >= t {
                i -= 1;
            } else {
                return i;
            }
        }
        ts.partition_point(|&s| s < t)
    }

    /// Aux value `j` at `t`, or `None` before anything was recorded.
    fn aux(&self, t: f64, j: usize, side: Side) -> Option<f64> {
        if let Some(slot) = self.last_slot.get(j)
            && let Some(p) = &self.interpolants.borrow()[slot.get()]
            && p.component == j
        {
            if t > p.inside.0 && t < p.inside.1 {
                return Some(p.at(t));
            }
            if let Some((at, value)) = p.right_sample
                && (t - at).abs() <= HIT_TOLERANCE * t.abs().max(1.0)
            {
                return Some(value);
            }
        }
        let ts = &self.aux_t[self.aux_start..];
        let vs = &self.aux_v[self.aux_start * self.m..];
        let len = ts.len();
        if len == 0 {
            return None;
        }
        let value = |k: usize| vs[k * self.m + j];
        let jump_at = |k: usize| k + 1 < len && ts[k + 1] == ts[k];
        let base = self.dropped + self.aux_start as u64;
        let hint = self.hints.get(j).and_then(|h| h.get().checked_sub(base));
        let i = Self::locate(ts, t, hint.and_then(|h| usize::try_from(h).ok()));
        if let Some(h) = self.hints.get(j) {
            h.set(base + i as u64);
        }
        // On a sample (up to the rounding of `b + τ − τ`): a jump pair answers with the
        // side asked for.
        let near = HIT_TOLERANCE * t.abs().max(1.0);
        let hit = if i > 0 && t - ts[i - 1] <= near {
            Some(if i > 1 && ts[i - 2] == ts[i - 1] {
                i - 2
            } else {
                i - 1
            })
        } else if i < len && ts[i] - t <= near {
            Some(i)
        } else {
            None
        };
        if let Some(k) = hit {
            return Some(if jump_at(k) && side == Side::Right {
                value(k + 1)
            } else {
                value(k)
            });
        }
        // Strictly between samples `i − 1` and `i` (or past either end).
        let (left, right) = match i {
            0 => (0, 1.min(len - 1)),
            i if i == len => (len - 1, len - 1),
            i => (i - 1, i),
        };
        Some(self.interpolate(ts, vs, left, right, j, t))
    }

    /// Component `j` at `t` between samples `left` and `right` of the live slices,
    /// from the cached interpolant of that interval, built here if it is not cached.
    fn interpolate(
        &self,
        ts: &[f64],
        vs: &[f64],
        left: usize,
        right: usize,
        j: usize,
        t: f64,
    ) -> f64 {
        let key = self.dropped + (self.aux_start + left) as u64;
        let slot = (key as usize * self.m + j) % INTERPOLANT_CACHE;
        if let Some(p) = &self.interpolants.borrow()[slot]
            && p.key == key
            && p.component == j
        {
            self.last_slot[j].set(slot);
            return p.at(t);
        }
        let p = self.build(ts, vs, left, right, j);
        let value = p.at(t);
        // One near the newest samples may still change as samples are added.
        if right + 2 * STENCIL_SCAN < ts.len() {
            self.interpolants.borrow_mut()[slot] = Some(p);
            self.last_slot[j].set(slot);
        }
        value
    }

    /// The interpolant of component `j` over the interval between samples `left` and
    /// `right` of the live slices.
    fn build(&self, ts: &[f64], vs: &[f64], left: usize, right: usize, j: usize) -> Interpolant {
        let key = self.dropped + (self.aux_start + left) as u64;
        let (nodes, count) = Self::stencil(ts, left, right);
        // Twice the widest hit tolerance of a read between the two samples.
        let margin = 2.0 * HIT_TOLERANCE * ts[left].abs().max(ts[right].abs()).max(1.0);
        let mut p = Interpolant {
            key,
            component: j,
            inside: if right > left {
                (ts[left] + margin, ts[right] - margin)
            } else {
                (f64::INFINITY, f64::NEG_INFINITY)
            },
            right_sample: (right > left
                && ts[right - 1] != ts[right]
                && ts.get(right + 1).is_none_or(|&next| next != ts[right]))
            .then(|| (ts[right], vs[right * self.m + j])),
            count,
            nodes: [0.0; STENCIL],
            coefficients: [0.0; STENCIL],
        };
        for (a, &k) in nodes[..count].iter().enumerate() {
            p.nodes[a] = ts[k];
            p.coefficients[a] = vs[k * self.m + j];
        }
        // Divided differences, in place. PERF: the reciprocals first, independent of
        // each other, so that the divisions pipeline instead of forming a chain.
        let mut inverse = [[0.0; STENCIL]; STENCIL];
        for (k, row) in inverse.iter_mut().enumerate().take(count).skip(1) {
            for (a, r) in row.iter_mut().enumerate().take(count).skip(k) {
                *r = 1.0 / (p.nodes[a] - p.nodes[a - k]);
            }
        }
        for (k, row) in inverse.iter().enumerate().take(count).skip(1) {
            for a in (k..count).rev() {
                p.coefficients[a] = (p.coefficients[a] - p.coefficients[a - 1]) * row[a];
            }
        }
        p
    }

    /// The next sample beyond `from` in direction `step` (±1) that lies inside the
    /// same smooth piece (a jump pair has two equal times) and at least `spacing`
    /// from it, within the scan budget.
    fn next_node(
        ts: &[f64],
        from: usize,
        step: isize,
        spacing: f64,
        scanned: &mut usize,
    ) -> Option<usize> {
        let mut c = from;
        while *scanned < 2 * STENCIL_SCAN {
            let next = c.checked_add_signed(step).filter(|&n| n < ts.len())?;
            if ts[next] == ts[c] {
                return None;
            }
            c = next;
            *scanned += 1;
            if (ts[c] - ts[from]).abs() >= spacing {
                return Some(c);
            }
        }
        None
    }

    /// The interpolation nodes for a read between samples `left` and `right`: up to
    /// [`STENCIL`] samples, taken alternately on each side from the smooth piece that
    /// holds the interval (never across a jump pair), and at least half the interval
    /// apart, so that the clusters of short steps at breaking points and around events
    /// do not make the polynomial oscillate.
    fn stencil(ts: &[f64], left: usize, right: usize) -> ([usize; STENCIL], usize) {
        let interval = if right > left {
            ts[right] - ts[left]
        } else if left > 0 {
            ts[left] - ts[left - 1]
        } else {
            0.0
        };
        let spacing = 0.5 * interval;
        let mut nodes = [left; STENCIL];
        let mut count = 1;
        if right != left {
            nodes[1] = right;
            count = 2;
        }
        // The outermost node on each side and where its scan goes on from.
        let mut sides = [(left, true), (right, true)];
        let mut scanned = 0;
        while count < STENCIL && sides.iter().any(|s| s.1) {
            for (side, step) in [(0, -1isize), (1, 1)] {
                let (outermost, open) = sides[side];
                if count == STENCIL || !open {
                    continue;
                }
                match Self::next_node(ts, outermost, step, spacing, &mut scanned) {
                    Some(c) => {
                        nodes[count] = c;
                        count += 1;
                        sides[side] = (c, true);
                    }
                    None => sides[side].1 = false,
                }
            }
        }
        (nodes, count)
    }
}

/// Read access to the past for a right-hand-side evaluation.
#[derive(Debug)]
pub struct Past<'a, S: DelaySystem + ?Sized> {
    sys: &'a S,
    history: &'a History,
    provisional: Option<&'a Segment>,
    side: Side,
}

impl<'a, S: DelaySystem + ?Sized> Past<'a, S> {
    pub(super) fn new(
        sys: &'a S,
        history: &'a History,
        provisional: Option<&'a Segment>,
        side: Side,
    ) -> Self {
        Self {
            sys,
            history,
            provisional,
            side,
        }
    }

    /// Component `i` of the state at time `t`; the initial function at or before `t0`.
    ///
    /// Inside a step longer than the delay, `t` lies in the step being computed: the
    /// value then comes from the step's provisional dense output, or on the first
    /// iteration from extrapolating the last accepted step.
    pub fn state(&self, t: f64, i: usize) -> f64 {
        let h = self.history;
        h.reads.set(h.reads.get() + 1);
        if t <= h.t0 {
            return self.sys.initial_state(t, i);
        }
        if let Some(p) = self.provisional.filter(|p| t >= p.t) {
            return p.eval(t, i);
        }
        let idx = h.segments.partition_point(|s| s.t + s.h < t);
        match h.segments.get(idx).or(h.segments.back()) {
            Some(s) => s.eval(t, i),
            None => self.sys.initial_state(h.t0, i),
        }
    }

    /// Aux value `j` at time `t`. The initial function holds for `t < t0` only; at
    /// `t0` and at every other jump the read takes the side of this evaluation.
    pub fn aux(&self, t: f64, j: usize) -> f64 {
        let reads = &self.history.reads;
        reads.set(reads.get() + 1);
        if t < self.history.t0 {
            return self.sys.initial_aux(t, j);
        }
        self.history
            .aux(t, j, self.side)
            .unwrap_or_else(|| self.sys.initial_aux(t, j))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quintic on each side of a jump at t = 1.
    fn piecewise(t: f64, side: Side) -> f64 {
        let right = t > 1.0 || (t == 1.0 && side == Side::Right);
        if right {
            3.0 - 2.0 * t + 0.5 * t.powi(5)
        } else {
            1.0 + t - t.powi(3) + 0.25 * t.powi(5)
        }
    }

    /// Samples every `h`, a cluster of short steps (as around an event) and the jump
    /// pair at t = 1, as the solver records them.
    fn history() -> History {
        let mut h = History::new(0.0, 1, 1, 10.0);
        let mut times: Vec<f64> = (0..=40).map(|k| f64::from(k) * 0.05).collect();
        times.extend([0.6 + 1e-4, 0.6 + 2e-4, 0.6 + 4e-4, 1.3 - 1e-5]);
        times.sort_by(f64::total_cmp);
        for t in times {
            h.record_left(t, &[piecewise(t, Side::Left)]);
            if t == 1.0 {
                let left = h.record_right(t, &[piecewise(t, Side::Right)]);
                assert_eq!(left, Some(&[piecewise(1.0, Side::Left)][..]));
            }
        }
        h
    }

    #[test]
    fn reads_interpolate_within_a_piece_and_never_across_the_jump() {
        let h = history();
        for k in 0..400 {
            let t = 0.001 + f64::from(k) * 0.005;
            let got = h.aux(t, 0, Side::Right).unwrap();
            let want = piecewise(t, Side::Right);
            assert!((got - want).abs() < 1e-11, "t = {t}: {got} vs {want}");
        }
    }

    /// Reads in increasing time, as a step's stages make them, are answered from the
    /// last interpolant; each gives the same bits as the same read on a history that
    /// has answered nothing yet, on samples and between them.
    #[test]
    fn the_last_interpolant_answers_as_a_full_lookup_would() {
        let h = history();
        let mut times: Vec<f64> = (0..400).map(|k| 0.3 + f64::from(k) * 0.0031).collect();
        times.extend([0.55, 0.75, 1.5]);
        times.sort_by(f64::total_cmp);
        for t in times {
            for side in [Side::Left, Side::Right] {
                let answered = h.aux(t, 0, side).unwrap();
                let fresh = history().aux(t, 0, side).unwrap();
                assert_eq!(answered.to_bits(), fresh.to_bits(), "t = {t}, {side:?}");
            }
        }
    }

    #[test]
    fn a_read_on_the_jump_takes_the_side_of_its_evaluation() {
        let h = history();
        let left = h.aux(1.0, 0, Side::Left).unwrap();
        let right = h.aux(1.0, 0, Side::Right).unwrap();
        assert_eq!(left, piecewise(1.0, Side::Left));
        assert_eq!(right, piecewise(1.0, Side::Right));
        // b + τ − τ misses b by rounding only: still a hit.
        let rounded = (1.0 + 0.020943951023931952) - 0.020943951023931952;
        assert_eq!(h.aux(rounded, 0, Side::Right), Some(right));
    }

    #[test]
    fn a_second_restart_at_the_same_time_replaces_the_right_hand_value() {
        let mut h = History::new(0.0, 1, 1, 10.0);
        h.record_left(0.0, &[0.0]);
        h.record_right(0.0, &[1.0]);
        h.record_right(0.0, &[2.0]);
        assert_eq!(h.aux(0.0, 0, Side::Left), Some(0.0));
        assert_eq!(h.aux(0.0, 0, Side::Right), Some(2.0));
        assert_eq!(h.aux_t.len(), 2);
    }

    /// The largest read error of sin(5t) sampled every 0.05, with `extra` samples,
    /// each value off by ±1e-9 (as solver values are off by their error), over
    /// 0.5 … 0.7.
    fn smooth_read_error(extra: &[f64]) -> f64 {
        let f = |t: f64| (5.0 * t).sin();
        let mut h = History::new(0.0, 1, 1, 10.0);
        let mut times: Vec<f64> = (0..=40).map(|k| f64::from(k) * 0.05).collect();
        times.extend_from_slice(extra);
        times.sort_by(f64::total_cmp);
        for (k, t) in times.into_iter().enumerate() {
            let noise = if k % 2 == 0 { 1e-9 } else { -1e-9 };
            h.record_left(t, &[f(t) + noise]);
        }
        (0..2000)
            .map(|k| 0.5 + f64::from(k) * 0.0001)
            .map(|t| (h.aux(t, 0, Side::Right).unwrap_or(f64::NAN) - f(t)).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn clustered_samples_do_not_make_the_interpolant_oscillate() {
        // Graded steps towards and away from an event at 0.6 (2^-1 … 2^-8 of a step),
        // and steps split by breaking points just after grid points (2e-4 and 1e-6
        // of a step), which leave nearly coincident samples.
        let mut cluster: Vec<f64> = (1..=8)
            .flat_map(|k| {
                let d = 0.05 * 0.5f64.powi(k);
                [0.6 - d, 0.6 + d]
            })
            .collect();
        cluster.extend([0.55 + 0.05 * 2e-4, 0.65 + 0.05 * 1e-6]);
        let uniform = smooth_read_error(&[]);
        let clustered = smooth_read_error(&cluster);
        assert!(uniform < 1e-5, "uniform {uniform:e}");
        assert!(
            clustered < 2.0 * uniform,
            "clustered {clustered:e} vs uniform {uniform:e}"
        );
    }

    /// A running integral makes the mean over a window exact for any wave the samples
    /// hold (to the interpolation's error): a sine of unit amplitude sampled 30 times a period, averaged over windows of 3.2 periods
    /// (ωT ≈ 20, where 4 quadrature points over the window are far too few), and the
    /// integral does not jump where its integrand does.
    #[test]
    fn a_running_integral_gives_the_mean_over_any_window() {
        let omega = 2.0 * std::f64::consts::PI * 332.0;
        let h_s: f64 = 1.0 / (30.0 * 332.0);
        let mut h = History::new(0.0, 1, 2, 10.0);
        h.integrate(0, 1);
        let jump = (0.5 / h_s).round() * h_s;
        let wave = |t: f64| if t <= jump { (omega * t).sin() } else { 2.0 };
        h.record_left(0.0, &[wave(0.0), 0.0]);
        let n = (1.0 / h_s) as usize;
        for k in 1..=n {
            let t = k as f64 * h_s;
            h.record_left(t, &[wave(t), f64::NAN]);
            if t == jump {
                // A jump pair where the wave steps to 2.
                h.record_right(t, &[2.0, f64::NAN]);
            }
        }
        let window = 20.0 / omega;
        for a in [0.1, 0.123_456, 0.3] {
            let mean = (h.aux(a + window, 1, Side::Left).unwrap()
                - h.aux(a, 1, Side::Left).unwrap())
                / window;
            let exact = ((omega * a).cos() - (omega * (a + window)).cos()) / (omega * window);
            // The quintic's error at 30 samples a period, (2π/30)⁶/6! ≈ 1e-7.
            assert!(
                (mean - exact).abs() < 1e-6,
                "at {a}: {mean} against {exact}"
            );
        }
        // Across the jump: the sine's integral up to it, then 2 per second.
        let before = h.aux(jump, 1, Side::Left).unwrap();
        assert_eq!(before, h.aux(jump, 1, Side::Right).unwrap());
        let after = h.aux(jump + 0.1, 1, Side::Left).unwrap();
        assert!((after - before - 0.2).abs() < 1e-12, "{}", after - before);
    }
}
