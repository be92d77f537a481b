//! The past of a delay system: dense-output segments of the state and point samples
//! of its aux values, each kept only as far back as the largest delay.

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
    fn eval(&self, t: f64, i: usize) -> f64 {
        let n = self.coefficients.len() / 5;
        let c = &self.coefficients;
        let th = (t - self.t) / self.h;
        let th1 = 1.0 - th;
        c[i] + th * (c[n + i] + th1 * (c[2 * n + i] + th * (c[3 * n + i] + th1 * c[4 * n + i])))
    }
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
    /// Aux sample times and values (`m` per sample) from index `aux_start` on; the
    /// dead front is dropped in bulk, so lookups work on plain slices.
    aux_t: Vec<f64>,
    aux_v: Vec<f64>,
    aux_start: usize,
}

/// Aux samples kept beyond the largest delay so that the cubic stencil stays centred.
const AUX_STENCIL_MARGIN: usize = 3;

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
        }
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

    pub(super) fn record_aux(&mut self, t: f64, values: &[f64]) {
        if self.m == 0 {
            return;
        }
        // A restart at the same time replaces the sample there.
        if self.aux_t.last() == Some(&t) {
            self.aux_t.pop();
            self.aux_v.truncate(self.aux_v.len() - self.m);
        }
        self.aux_t.push(t);
        self.aux_v.extend_from_slice(values);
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
            self.aux_start = 0;
        }
    }

    /// Number of `f64` values held, to show that memory stays bounded.
    pub(super) fn stored_values(&self) -> usize {
        self.segments.len() * (5 * self.n + 2) + (self.aux_t.len() - self.aux_start) * (1 + self.m)
    }

    /// Index (into `ts`) of the first aux sample at or after `t`, clamped to `1..len`.
    /// The samples are close to evenly spaced, so an interpolated guess and a short
    /// walk find it; a binary search is the fallback.
    fn locate(ts: &[f64], t: f64) -> usize {
        let len = ts.len();
        let guess = (t - ts[0]) / (ts[len - 1] - ts[0]) * (len - 1) as f64 + 0.5;
        let mut i = if guess.is_finite() && guess >= 1.0 {
            (guess as usize).min(len - 1)
        } else {
            1
        };
        for _ in 0..8 {
            if ts[i] < t && i + 1 < len {
                i += 1;
            } else if ts[i - 1] >= t && i > 1 {
                i -= 1;
            } else {
                return i;
            }
        }
        ts.partition_point(|&s| s < t).clamp(1, len - 1)
    }

    fn aux(&self, t: f64, j: usize) -> Option<f64> {
        let ts = &self.aux_t[self.aux_start..];
        let vs = &self.aux_v[self.aux_start * self.m..];
        let len = ts.len();
        match len {
            0 => return None,
            1 => return Some(vs[j]),
            _ => {}
        }
        // Cubic Lagrange interpolation through the four samples around `t`.
        let right = Self::locate(ts, t);
        if len < 4 {
            let (t0, t1) = (ts[right - 1], ts[right]);
            let w = (t - t0) / (t1 - t0);
            let (v0, v1) = (vs[(right - 1) * self.m + j], vs[right * self.m + j]);
            return Some(v0 + w * (v1 - v0));
        }
        let first = right.saturating_sub(2).min(len - 4);
        let [t0, t1, t2, t3]: [f64; 4] = ts[first..first + 4].try_into().ok()?;
        let v = |k: usize| vs[(first + k) * self.m + j];
        let (d0, d1, d2, d3) = (t - t0, t - t1, t - t2, t - t3);
        let sum = v(0) * (d1 * d2 * d3) / ((t0 - t1) * (t0 - t2) * (t0 - t3))
            + v(1) * (d0 * d2 * d3) / ((t1 - t0) * (t1 - t2) * (t1 - t3))
            + v(2) * (d0 * d1 * d3) / ((t2 - t0) * (t2 - t1) * (t2 - t3))
            + v(3) * (d0 * d1 * d2) / ((t3 - t0) * (t3 - t1) * (t3 - t2));
        Some(sum)
    }
}

/// Read access to the past for a right-hand-side evaluation. Times at or before `t0`
/// read the system's initial function.
pub struct Past<'a, S: DelaySystem + ?Sized> {
    sys: &'a S,
    history: &'a History,
    provisional: Option<&'a Segment>,
}

impl<'a, S: DelaySystem + ?Sized> Past<'a, S> {
    pub(super) fn new(sys: &'a S, history: &'a History, provisional: Option<&'a Segment>) -> Self {
        Self {
            sys,
            history,
            provisional,
        }
    }

    /// Component `i` of the state at time `t`.
    ///
    /// Inside a step longer than the delay, `t` lies in the step being computed: the
    /// value then comes from the step's provisional dense output, or on the first
    /// iteration from extrapolating the last accepted step.
    pub fn state(&self, t: f64, i: usize) -> f64 {
        let h = self.history;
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

    /// Aux value `j` at time `t`.
    pub fn aux(&self, t: f64, j: usize) -> f64 {
        if t <= self.history.t0 {
            return self.sys.initial_aux(t, j);
        }
        self.history
            .aux(t, j)
            .unwrap_or_else(|| self.sys.initial_aux(t, j))
    }
}
