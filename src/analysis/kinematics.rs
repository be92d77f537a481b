//! One grit's path and chip (the paper's Fig. 5), from a run's samples: the path of
//! each cutting edge relative to the workpiece (a trochoid), the material it meets,
//! and the undeformed chip between them (docs/model.md §11).
//!
//! [`Grits`] follows a run sample by sample. The workpiece's surface is a ring of
//! nodes along its ground length, cut by the wheel at every sample; the last few
//! grits' paths are kept exactly, so that a chip is bounded by its predecessor's
//! path and not by a smoothed surface. [`at`] runs a scene to a time and reports the
//! chip there and its range over one exciter period.

use std::collections::{BTreeMap, VecDeque};

use serde::Serialize;
use thiserror::Error;

use crate::model::{GrindingLaw, Structure};
use crate::scene::{Mode, PassPattern, Scene};
use crate::sim::{Sample, SimError, Simulation};

/// The material's height where there is no workpiece: past a reciprocating table's
/// ends a grit cuts nothing.
const AIR_M: f64 = f64::NEG_INFINITY;

/// Node spacing of the workpiece's surface ring: the chip bounds are interpolated
/// between nodes, and the contact is 300–1000 nodes long at the shipped depths.
const NODE_M: f64 = 2e-6;

/// Sub-steps between two nodes where the chip's largest thickness is refined: its
/// peak is the kink where the previous grit's path meets the uncut surface.
const REFINE: usize = 64;

#[derive(Debug, Error)]
pub enum KinematicsError {
    #[error("grit kinematics: --t {t_s} s is outside the run (0 < t ≤ t_end_s = {t_end_s} s)")]
    OutsideRun { t_s: f64, t_end_s: f64 },
    #[error("grit kinematics: no grit passed the contact by t = {0} s")]
    NoGrit(f64),
    #[error(transparent)]
    Sim(#[from] SimError),
}

/// A path relative to the workpiece, to second order in the wheel's angle from its
/// lowest point (docs/model.md §11): `z(s) = bottom + tilt·d + d²/(2 r_eff)`,
/// `d = s − along`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GritPath {
    /// When the edge passes the wheel's lowest point (s).
    pub t_s: f64,
    /// Where along the workpiece (m, from the first pass's start, not wrapped).
    pub along_m: f64,
    /// The lowest point's height against the stock's top (m).
    pub bottom_m: f64,
    /// The wheel's vertical speed over the edge's speed.
    pub tilt: f64,
    /// 1/r_eff, `r_eff = R·(1 + v_ξ/v_s)²` (1/m).
    pub curvature_per_m: f64,
    /// The wheel's speed along the workpiece, v_ξ (m/s).
    pub speed_along_m_per_s: f64,
    pub wheel_speed_m_per_s: f64,
    /// The model's depth of cut at `t_s` (m).
    pub depth_m: f64,
}

impl GritPath {
    pub fn height_m(&self, s_m: f64) -> f64 {
        let d = s_m - self.along_m;
        self.bottom_m + d * (self.tilt + 0.5 * self.curvature_per_m * d)
    }

    fn slope(&self, s_m: f64) -> f64 {
        self.tilt + self.curvature_per_m * (s_m - self.along_m)
    }
}

/// One grit's undeformed chip: the material above its path.
#[derive(Debug, Clone, PartialEq)]
pub struct Chip {
    pub grit: GritPath,
    /// Length of the path through material (m).
    pub contact_length_m: f64,
    pub max_thickness_m: f64,
    /// Area over contact length (m).
    pub mean_thickness_m: f64,
    /// Cross-section per unit width (m²).
    pub area_m2: f64,
    /// Where the path enters and leaves the material (m along the workpiece).
    pub entry_m: f64,
    pub exit_m: f64,
    /// Where the chip is thickest.
    pub thickest_m: f64,
    /// At nodes over the scanned range: position, the material's height before this
    /// grit, and the grit's path (m): what the "one grit" view draws.
    pub nodes: Vec<[f64; 3]>,
}

impl Chip {
    pub fn exists(&self) -> bool {
        self.area_m2 > 0.0
    }

    /// The angle between the chip's profile line, the chord of the path from entry
    /// to exit, and the direction `n` (x, z) (degrees, 0–90). The path runs along −x
    /// in the machine's frame: the workpiece feeds along +x under the wheel.
    pub fn profile_angle_deg(&self, n: [f64; 2]) -> Option<f64> {
        if !self.exists() {
            return None;
        }
        let ds = self.exit_m - self.entry_m;
        let dz = self.grit.height_m(self.exit_m) - self.grit.height_m(self.entry_m);
        let (dx, dz) = (-ds, dz);
        let cos = (dx * n[0] + dz * n[1]).abs() / dx.hypot(dz);
        Some(cos.min(1.0).acos().to_degrees())
    }
}

/// The wheel at one sample, in the workpiece's frame.
#[derive(Debug, Clone, Copy)]
struct Point {
    t_s: f64,
    along_m: f64,
    bottom_m: f64,
    /// The wheel's turn so far, as periphery travelled (m).
    turned_m: f64,
    depth_m: f64,
}

/// The grit kinematics of one run, fed its samples in order.
#[derive(Debug, Clone)]
pub struct Grits {
    radius_m: f64,
    spacing_m: f64,
    /// The workpiece's surface at nodes `node_m` apart: a ring for continuous passes
    /// (each pass grinds on over the last), the workpiece from end to end for a
    /// reciprocating table (its strokes run both ways over the same nodes).
    ring: Vec<f64>,
    node_m: f64,
    wraps: bool,
    /// An upper bound of the ring's heights: its highest node at the pass's start.
    ring_max_m: f64,
    length_m: f64,
    /// The stock removed by the passes before the current one (m), and the current
    /// pass with its set depth.
    depth_before_m: f64,
    pass: Option<(u32, f64)>,
    last: Option<Point>,
    /// Paths of samples not yet cut into the ring: a sample's path may only be cut
    /// once every grit before it has had its chip (docs/model.md §11).
    pending: VecDeque<GritPath>,
    /// The grits since the ring's last cut, oldest first.
    recent: VecDeque<GritPath>,
    /// How many grits were added by the last [`Grits::push`].
    added: usize,
    ring_latest_s: f64,
}

impl Grits {
    pub fn new(scene: &Scene) -> Self {
        let wraps = scene.process.passes == PassPattern::Continuous;
        let length_m = scene.process.workpiece_length_mm * 1e-3;
        let nodes = ((length_m / NODE_M).round() as usize).max(16);
        // The ends' nodes both exist on a workpiece that does not wrap.
        let stored = if wraps { nodes } else { nodes + 1 };
        Self {
            radius_m: 0.5e-3 * scene.wheel.diameter_mm,
            spacing_m: scene.wheel.grit_spacing_mm * 1e-3,
            ring: vec![0.0; stored],
            node_m: length_m / nodes as f64,
            wraps,
            ring_max_m: 0.0,
            length_m,
            depth_before_m: 0.0,
            pass: None,
            last: None,
            pending: VecDeque::new(),
            recent: VecDeque::new(),
            added: 0,
            ring_latest_s: f64::NEG_INFINITY,
        }
    }

    fn node_m(&self) -> f64 {
        self.node_m
    }

    /// The ring's index of node `i`, if it is on the workpiece.
    fn index(&self, i: i64) -> Option<usize> {
        let n = self.ring.len() as i64;
        if self.wraps {
            Some(i.rem_euclid(n) as usize)
        } else {
            usize::try_from(i).ok().filter(|&i| i < self.ring.len())
        }
    }

    fn ring_at(&self, i: i64) -> f64 {
        self.index(i).map_or(AIR_M, |i| self.ring[i])
    }

    /// The wheel at a sample: along the workpiece `pass·L + along − x_rel` (its rate
    /// is eq. 13's v_w up to the contact's tangential compliance), the lowest point
    /// at the current pass's nominal level plus `z_rel + W` (§4: ζ = z_rel + W in
    /// contact).
    fn point(&mut self, s: &Sample) -> Point {
        match self.pass {
            Some((p, depth)) if p != s.pass => {
                self.depth_before_m += depth;
                self.pass = Some((s.pass, s.set_depth_m));
                self.ring_max_m = self.ring.iter().copied().fold(f64::MIN, f64::max);
            }
            None => self.pass = Some((s.pass, s.set_depth_m)),
            _ => {}
        }
        let level_m = -(self.depth_before_m + s.set_depth_m);
        // Continuous passes run on along the ring; a reciprocating table's wheel
        // runs back and forth between the workpiece's ends.
        let laps_m = if self.wraps {
            f64::from(s.pass) * self.length_m
        } else {
            0.0
        };
        Point {
            t_s: s.t_s,
            along_m: laps_m + s.along_m - s.x_rel_m,
            bottom_m: level_m + s.z_rel_m + s.wheel_wear_m,
            turned_m: s.wheel_angle_rad * self.radius_m,
            depth_m: s.depth_m,
        }
    }

    /// The path of an edge passing the lowest point at `t` in the interval `a → b`.
    fn path(&self, a: &Point, b: &Point, t: f64) -> GritPath {
        let dt = b.t_s - a.t_s;
        let w = (t - a.t_s) / dt;
        let lerp = |x: f64, y: f64| x + w * (y - x);
        let v_along = (b.along_m - a.along_m) / dt;
        let v_z = (b.bottom_m - a.bottom_m) / dt;
        let v_s = (b.turned_m - a.turned_m) / dt;
        // s − ξ = R(1 + v_ξ/v_s)·θ and z − B = (v_z/v_s)·Rθ + Rθ²/2 to second order.
        let stretch = 1.0 + v_along / v_s;
        GritPath {
            t_s: t,
            along_m: lerp(a.along_m, b.along_m),
            bottom_m: lerp(a.bottom_m, b.bottom_m),
            tilt: v_z / v_s / stretch,
            curvature_per_m: 1.0 / (self.radius_m * stretch * stretch),
            speed_along_m_per_s: v_along,
            wheel_speed_m_per_s: v_s,
            depth_m: lerp(a.depth_m, b.depth_m),
        }
    }

    /// Takes the next sample: adds the grits that passed the lowest point since the
    /// last one ([`Grits::added`]).
    pub fn push(&mut self, s: &Sample) {
        self.cut_pending();
        let b = self.point(s);
        self.added = 0;
        let Some(a) = self.last.replace(b) else {
            return;
        };
        // Both sides of a pass start share a time; a spindle at rest turns no grit by.
        if b.t_s <= a.t_s || b.turned_m <= a.turned_m {
            return;
        }
        let first = (a.turned_m / self.spacing_m).floor() as i64 + 1;
        let last = (b.turned_m / self.spacing_m).floor() as i64;
        for k in first..=last {
            let turned = k as f64 * self.spacing_m;
            let t = a.t_s + (b.t_s - a.t_s) * (turned - a.turned_m) / (b.turned_m - a.turned_m);
            let grit = self.path(&a, &b, t);
            self.recent.push_back(grit);
            self.added += 1;
        }
        let sample_path = self.path(&a, &b, b.t_s);
        self.pending.push_back(sample_path);
    }

    /// The grits the last [`Grits::push`] added, oldest first.
    pub fn added(&self) -> impl Iterator<Item = &GritPath> {
        self.recent.iter().skip(self.recent.len() - self.added)
    }

    /// The latest grit, if one has passed.
    pub fn latest(&self) -> Option<&GritPath> {
        self.recent.back()
    }

    /// The last `n` grits' paths, oldest first.
    pub fn last_paths(&self, n: usize) -> impl Iterator<Item = &GritPath> {
        self.recent.iter().skip(self.recent.len().saturating_sub(n))
    }

    /// Cuts into the ring the samples' paths that no future grit precedes: those up
    /// to the latest grit. Their predecessors stay exact in `recent` until then.
    fn cut_pending(&mut self) {
        let Some(latest_s) = self.recent.back().map(|g| g.t_s) else {
            return;
        };
        while let Some(p) = self.pending.front().copied() {
            if p.t_s > latest_s {
                break;
            }
            self.pending.pop_front();
            self.cut(&p);
            self.ring_latest_s = p.t_s;
        }
        // A grit older than the ring's last cut is in the ring (within the scallop
        // between two samples, far below a nanometre); keep one before it.
        while self.recent.len() > 2 && self.recent[1].t_s < self.ring_latest_s {
            self.recent.pop_front();
        }
    }

    /// The nodes where `path` can be below the material: those where it is below
    /// the ring's upper bound (docs/model.md §11).
    fn span(&self, path: &GritPath) -> std::ops::RangeInclusive<i64> {
        let rise = self.ring_max_m - path.bottom_m;
        if rise <= 0.0 {
            // Above every node: none.
            return std::ops::RangeInclusive::new(0, -1);
        }
        // d²/(2 r_eff) + tilt·d = rise, on either side of the lowest point.
        let r_eff = 1.0 / path.curvature_per_m;
        let root = (path.tilt * path.tilt + 2.0 * rise / r_eff).sqrt();
        let (back, ahead) = (r_eff * (root + path.tilt), r_eff * (root - path.tilt));
        let node = self.node_m();
        let half = self.ring.len() as i64 / 2;
        let bottom = (path.along_m / node).round() as i64;
        let lo = ((path.along_m - back) / node).floor() as i64;
        let hi = ((path.along_m + ahead) / node).ceil() as i64;
        lo.max(bottom - half)..=hi.min(bottom + half)
    }

    /// Lowers the ring's nodes under `path` to it.
    fn cut(&mut self, path: &GritPath) {
        let node = self.node_m();
        for i in self.span(path) {
            let h = path.height_m(i as f64 * node);
            if let Some(k) = self.index(i) {
                self.ring[k] = self.ring[k].min(h);
            }
        }
    }

    /// The material's height at `s` before `grit`: the ring, and the exact paths of
    /// the grits before it since the ring's last cut.
    fn material_m(&self, grit: &GritPath, s_m: f64, ring_m: f64) -> f64 {
        self.recent
            .iter()
            .take_while(|g| g.t_s < grit.t_s)
            .fold(ring_m, |m, g| m.min(g.height_m(s_m)))
    }

    fn ring_interpolated(&self, s_m: f64) -> f64 {
        let x = s_m / self.node_m();
        let i = x.floor();
        let w = x - i;
        let (a, b) = (self.ring_at(i as i64), self.ring_at(i as i64 + 1));
        if a == AIR_M || b == AIR_M {
            // At an end: no material to interpolate into.
            return AIR_M;
        }
        a * (1.0 - w) + b * w
    }

    /// The chip of `grit`, one of the grits since the ring's last cut (call it
    /// before the next [`Grits::push`]), with the nodes the "one grit" view draws.
    pub fn chip(&self, grit: &GritPath) -> Chip {
        self.chip_over(grit, self.span(grit), true)
    }

    /// The same chip's figures, without its nodes: only the nodes where `grit` runs
    /// below the grit before it are scanned (elsewhere the material, at most that
    /// path, leaves it nothing), which halves the work and gives the same sums in the
    /// same order, so the same figures to the bit.
    pub fn chip_figures(&self, grit: &GritPath) -> Chip {
        let span = self.span(grit);
        let before = self.recent.iter().take_while(|g| g.t_s < grit.t_s).last();
        let span = match before {
            Some(b) => self.below(span, grit, b),
            None => span,
        };
        self.chip_over(grit, span, false)
    }

    /// The nodes of `span` where `grit` can be below `before`, with a node either side
    /// for the crossing; all of `span` where that set is not one interval.
    fn below(
        &self,
        span: std::ops::RangeInclusive<i64>,
        grit: &GritPath,
        before: &GritPath,
    ) -> std::ops::RangeInclusive<i64> {
        let node = self.node_m();
        // before(s) − grit(s) = a·u² + b·u + c in u = s − grit.along.
        let u0 = before.along_m - grit.along_m;
        let (c0, c1) = (grit.curvature_per_m, before.curvature_per_m);
        let a = 0.5 * (c1 - c0);
        let b = before.tilt - grit.tilt - c1 * u0;
        let c = before.bottom_m - grit.bottom_m - before.tilt * u0 + 0.5 * c1 * u0 * u0;
        let (lo, hi) = (*span.start(), *span.end());
        let to_u = |i: i64| i as f64 * node - grit.along_m;
        let (u_lo, u_hi) = (to_u(lo), to_u(hi));
        let positive = |u: f64| (a * u + b) * u + c > 0.0;
        // The roots of the quadratic (or of the line, when the curvatures agree).
        let roots: Vec<f64> = if a.abs() * (u_hi - u_lo).abs() < 1e-9 * b.abs() {
            if b == 0.0 { vec![] } else { vec![-c / b] }
        } else {
            let disc = b * b - 4.0 * a * c;
            if disc < 0.0 {
                vec![]
            } else {
                let q = -0.5 * (b + b.signum() * disc.sqrt());
                let mut r = vec![q / a, if q != 0.0 { c / q } else { q / a }];
                r.sort_by(f64::total_cmp);
                r
            }
        };
        let inside: Vec<f64> = roots
            .into_iter()
            .filter(|r| *r > u_lo && *r < u_hi)
            .collect();
        let node_of = |u: f64| (u + grit.along_m) / node;
        let (from, to) = match (inside.as_slice(), positive(u_lo), positive(u_hi)) {
            ([], true, _) => return span,
            ([], false, _) => return std::ops::RangeInclusive::new(0, -1),
            ([r], true, false) => (u_lo, *r),
            ([r], false, true) => (*r, u_hi),
            ([r0, r1], false, false) => (*r0, *r1),
            // Positive on both ends around a negative middle, or a root on a node.
            _ => return span,
        };
        let first = (node_of(from).floor() as i64 - 1).max(lo);
        let last = (node_of(to).ceil() as i64 + 1).min(hi);
        first..=last
    }

    /// The chip of `grit` over the nodes of `span`, keeping them if asked.
    fn chip_over(
        &self,
        grit: &GritPath,
        span: std::ops::RangeInclusive<i64>,
        keep_nodes: bool,
    ) -> Chip {
        let node = self.node_m();
        let at = |i: i64| {
            let s = i as f64 * node;
            [
                s,
                self.material_m(grit, s, self.ring_at(i)),
                grit.height_m(s),
            ]
        };
        let mut chip = Chip {
            grit: *grit,
            contact_length_m: 0.0,
            max_thickness_m: 0.0,
            mean_thickness_m: 0.0,
            area_m2: 0.0,
            entry_m: f64::NAN,
            exit_m: f64::NAN,
            thickest_m: f64::NAN,
            nodes: Vec::new(),
        };
        let mut thickest = None;
        let mut previous: Option<[f64; 3]> = None;
        for i in span {
            let here = at(i);
            if keep_nodes {
                chip.nodes.push(here);
            }
            let Some([s0, m0, p0]) = previous.replace(here) else {
                continue;
            };
            let [s1, m1, p1] = here;
            let (h0, h1) = (m0 - p0, m1 - p1);
            if h0 <= 0.0 && h1 <= 0.0 {
                continue;
            }
            // The part of the interval in material, with the crossing interpolated.
            let (a, b) = match (h0 > 0.0, h1 > 0.0) {
                (true, true) => (s0, s1),
                (true, false) => (s0, s0 + (s1 - s0) * h0 / (h0 - h1)),
                _ => (s0 + (s1 - s0) * h0 / (h0 - h1), s1),
            };
            if chip.entry_m.is_nan() {
                chip.entry_m = a;
            }
            chip.exit_m = b;
            let slope = grit.slope(0.5 * (a + b));
            chip.contact_length_m += (b - a) * (1.0 + slope * slope).sqrt();
            chip.area_m2 += 0.5 * (b - a) * (h0.max(0.0) + h1.max(0.0));
            for (s, h) in [(s0, h0), (s1, h1)] {
                if h > chip.max_thickness_m {
                    chip.max_thickness_m = h;
                    thickest = Some(s);
                }
            }
        }
        if let Some(s) = thickest {
            // Refine the peak between the neighbouring nodes.
            let (from, to) = (s - node, s + node);
            for j in 0..=2 * REFINE {
                let x = from + (to - from) * j as f64 / (2 * REFINE) as f64;
                let h = self.material_m(grit, x, self.ring_interpolated(x)) - grit.height_m(x);
                if h > chip.max_thickness_m {
                    chip.max_thickness_m = h;
                    chip.thickest_m = x;
                }
            }
            if chip.thickest_m.is_nan() {
                chip.thickest_m = s;
            }
        }
        if chip.contact_length_m > 0.0 {
            chip.mean_thickness_m = chip.area_m2 / chip.contact_length_m;
        }
        chip
    }
}

/// The textbook's up-grinding approximations (Malkin & Guo, *Grinding Technology*,
/// 2nd ed., 2008, ch. 2 and 6): geometric contact length `√(a·d_s)` and largest
/// chip thickness `2L(v_w/v_s)√(a/d_s)`; the mean of a wedge is half the largest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Textbook {
    pub contact_length_mm: f64,
    pub max_chip_thickness_um: f64,
    pub mean_chip_thickness_um: f64,
}

impl Textbook {
    pub fn new(depth_m: f64, wheel_diameter_m: f64, spacing_m: f64, v_w: f64, v_s: f64) -> Self {
        let a = depth_m.max(0.0);
        let h = 2.0 * spacing_m * (v_w / v_s) * (a / wheel_diameter_m).sqrt();
        Self {
            contact_length_mm: (a * wheel_diameter_m).sqrt() * 1e3,
            max_chip_thickness_um: h * 1e6,
            mean_chip_thickness_um: 0.5 * h * 1e6,
        }
    }
}

/// A figure's least and largest value over an exciter period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Range {
    pub min: f64,
    pub max: f64,
}

/// The shares of one exciter period where the workpiece runs backwards under the
/// wheel (v_w < 0) and where the grits find no material.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Shares {
    pub running_backwards: f64,
    pub without_chip: f64,
}

/// What `vibrogrind kinematics` reports for one mode at one time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Kinematics {
    pub t_s: f64,
    pub mode: &'static str,
    pub depth_um: f64,
    pub wheel_speed_m_per_s: f64,
    pub wheel_diameter_mm: f64,
    pub grit_spacing_mm: f64,
    pub work_speed_m_per_min: f64,
    pub contact_length_mm: f64,
    pub max_chip_thickness_um: f64,
    pub mean_chip_thickness_um: f64,
    /// Against the main mode's direction n; none where the grit cuts nothing.
    pub profile_angle_deg: Option<f64>,
    /// n: the mode that dominates the contact's compliance, and its angle from the
    /// vertical (towards +x positive).
    pub main_mode_hz: f64,
    pub main_mode_angle_deg: f64,
    pub textbook: Textbook,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub over_exciter_period: Option<BTreeMap<&'static str, Range>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub share_of_exciter_period: Option<Shares>,
}

/// The figures of one grit's chip, by the keys of [`Kinematics`]: what every summary
/// of many chips is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChipRow {
    /// When the grit passed the wheel's lowest point (s).
    pub t_s: f64,
    pub exists: bool,
    pub figures: [(&'static str, Option<f64>); 6],
}

impl ChipRow {
    /// The row of `chip`, its profile line measured against `n`.
    pub fn of(chip: &Chip, n: [f64; 2]) -> Self {
        Self {
            t_s: chip.grit.t_s,
            exists: chip.exists(),
            figures: [
                ("depth_um", Some(chip.grit.depth_m * 1e6)),
                (
                    "work_speed_m_per_min",
                    Some(chip.grit.speed_along_m_per_s * 60.0),
                ),
                ("contact_length_mm", Some(chip.contact_length_m * 1e3)),
                ("max_chip_thickness_um", Some(chip.max_thickness_m * 1e6)),
                ("mean_chip_thickness_um", Some(chip.mean_thickness_m * 1e6)),
                ("profile_angle_deg", chip.profile_angle_deg(n)),
            ],
        }
    }
}

/// Many grits' chips summed up: each figure's least, mean and largest value, and how
/// many grits found no material. One accumulator for `kinematics`' exciter period,
/// a run's passes and the captions' periods, so that they cannot disagree.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChipStats {
    pub grits: usize,
    pub without_chip: usize,
    pub ranges: BTreeMap<&'static str, Range>,
    sums: BTreeMap<&'static str, (f64, usize)>,
}

impl ChipStats {
    pub fn add(&mut self, row: &ChipRow) {
        self.grits += 1;
        if !row.exists {
            self.without_chip += 1;
        }
        for (key, value) in row.figures {
            let Some(v) = value else { continue };
            let r = self.ranges.entry(key).or_insert(Range { min: v, max: v });
            r.min = r.min.min(v);
            r.max = r.max.max(v);
            let sum = self.sums.entry(key).or_insert((0.0, 0));
            sum.0 += v;
            sum.1 += 1;
        }
    }

    /// The share of the grits that found no material (none without grits).
    pub fn without_chip_share(&self) -> Option<f64> {
        (self.grits > 0).then(|| self.without_chip as f64 / self.grits as f64)
    }

    /// The largest value of a figure.
    pub fn max(&self, key: &str) -> Option<f64> {
        self.ranges.get(key).map(|r| r.max)
    }

    /// The mean of a figure over the grits that have it.
    pub fn mean(&self, key: &str) -> Option<f64> {
        self.sums
            .get(key)
            .filter(|s| s.1 > 0)
            .map(|s| s.0 / s.1 as f64)
    }
}

/// A [`ChipStats`] as a summary reports it: the count, the share without a chip, and
/// each figure's least, mean and largest value.
impl Serialize for ChipStats {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        #[derive(Serialize)]
        struct Figure {
            min: f64,
            mean: f64,
            max: f64,
        }
        let mut map = serializer.serialize_map(None)?;
        map.serialize_entry("grits", &self.grits)?;
        map.serialize_entry("without_chip_share", &self.without_chip_share())?;
        for (key, r) in &self.ranges {
            let mean = self.mean(key).unwrap_or(f64::NAN);
            map.serialize_entry(
                key,
                &Figure {
                    min: r.min,
                    mean,
                    max: r.max,
                },
            )?;
        }
        map.end()
    }
}

/// The main mode's direction n of `scene` in `mode` (docs/model.md §11).
pub fn main_mode(scene: &Scene, mode: Mode) -> (f64, [f64; 2]) {
    Structure::new(scene, mode).main_contact_mode()
}

/// The depth the first pass cuts once the machine has deflected under its force,
/// the static balance `a + δ(F) + C·F = a_set` with C the structure's static
/// compliance in depth under F_n and μ·F_n (§8.3) and F from eq. (13) at the feed:
/// the depth a drawing of the contact is scaled for (0.54 µm for the paper's
/// conventional scene, where the set depth is 5 µm).
pub fn first_pass_depth_m(scene: &Scene, mode: Mode) -> f64 {
    let structure = Structure::new(scene, mode);
    let law = GrindingLaw::new(scene);
    let load = (structure.wheel_z - structure.work_z)
        + scene.process.force_ratio * (structure.wheel_x - structure.work_x);
    let compliance =
        (structure.wheel_z - structure.work_z).dot(&structure.static_deflection(&load));
    let v0 = scene.process.feed_m_per_min / 60.0;
    let set = scene.process.depth_of_cut_mm * 1e-3;
    let excess = |a: f64| {
        let f = law.force(v0, a);
        a + law.contact_deflection_m(f) + compliance * f - set
    };
    // The excess rises from −a_set at a = 0 to at least 0 at a_set.
    let (mut lo, mut hi) = (0.0, set);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if excess(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Runs `scene` in `mode` to `t_s` (plus half an exciter period) and reports the
/// chip of the first grit at or after `t_s`, with its range over the exciter period
/// centred on it in vibratory mode.
pub fn at(scene: &Scene, mode: Mode, t_s: f64) -> Result<Kinematics, KinematicsError> {
    at_with_chips(scene, mode, t_s).map(|(k, _)| k)
}

/// [`at`], with the chips it took its figures from: every grit's over the exciter
/// period in vibratory mode, or the one at `t_s`.
pub fn at_with_chips(
    scene: &Scene,
    mode: Mode,
    t_s: f64,
) -> Result<(Kinematics, Vec<Chip>), KinematicsError> {
    if !(t_s > 0.0 && t_s <= scene.t_end_s) {
        return Err(KinematicsError::OutsideRun {
            t_s,
            t_end_s: scene.t_end_s,
        });
    }
    let vibrating = mode == Mode::Vibratory && scene.exciter.frequency_hz > 0.0;
    let half_period_s = if vibrating {
        0.5 / scene.exciter.frequency_hz
    } else {
        0.0
    };
    let mut run = scene.clone();
    run.t_end_s = scene.t_end_s.max(t_s + half_period_s + 1e-3);
    let mut sim = Simulation::new(&run, mode)?;
    let mut grits = Grits::new(&run);
    let (from_s, to_s) = (t_s - half_period_s, t_s + half_period_s);
    let (main_mode_hz, n) = main_mode(&run, mode);
    let mut chosen: Option<Chip> = None;
    let mut stats = ChipStats::default();
    let mut window: Vec<Chip> = Vec::new();
    let (mut backwards_s, mut previous): (f64, Option<Sample>) = (0.0, None);
    loop {
        let s = sim.sample();
        grits.push(&s);
        if let Some(p) = previous
            && s.t_s > from_s
            && p.t_s < to_s
        {
            // The time v_w < 0 in the window, linearly between samples.
            let (a, b) = (p.t_s.max(from_s), s.t_s.min(to_s));
            // The speed in the direction of cut (a reciprocating table's return
            // stroke cuts the other way).
            let cut = |x: &Sample| x.v_w_m_per_s * x.drive_m_per_s.signum();
            let (va, vb) = (cut(&p), cut(&s));
            let share = match (va < 0.0, vb < 0.0) {
                (true, true) => 1.0,
                (false, false) => 0.0,
                (true, false) => va / (va - vb),
                (false, true) => vb / (vb - va),
            };
            backwards_s += share * (b - a).max(0.0);
        }
        let added: Vec<GritPath> = grits.added().copied().collect();
        for grit in added {
            let in_window = grit.t_s >= from_s && grit.t_s <= to_s;
            let is_chosen = chosen.is_none() && grit.t_s >= t_s;
            if !(is_chosen || in_window && vibrating) {
                continue;
            }
            let chip = grits.chip(&grit);
            if in_window && vibrating {
                stats.add(&ChipRow::of(&chip, n));
            }
            if is_chosen {
                chosen = Some(chip.clone());
            }
            if in_window && vibrating {
                window.push(chip);
            }
        }
        previous = Some(s);
        if sim.done() || (chosen.is_some() && s.t_s > to_s) {
            break;
        }
        sim.advance()?;
    }
    let chip = chosen.ok_or(KinematicsError::NoGrit(t_s))?;
    if window.is_empty() {
        window.push(chip.clone());
    }
    let g = &chip.grit;
    let d_s = run.wheel.diameter_mm * 1e-3;
    let spacing = run.wheel.grit_spacing_mm * 1e-3;
    let kinematics = Kinematics {
        t_s: g.t_s,
        mode: mode.name(),
        depth_um: g.depth_m * 1e6,
        wheel_speed_m_per_s: g.wheel_speed_m_per_s,
        wheel_diameter_mm: run.wheel.diameter_mm,
        grit_spacing_mm: run.wheel.grit_spacing_mm,
        work_speed_m_per_min: g.speed_along_m_per_s * 60.0,
        contact_length_mm: chip.contact_length_m * 1e3,
        max_chip_thickness_um: chip.max_thickness_m * 1e6,
        mean_chip_thickness_um: chip.mean_thickness_m * 1e6,
        profile_angle_deg: chip.profile_angle_deg(n),
        main_mode_hz,
        main_mode_angle_deg: n[0].atan2(n[1]).to_degrees(),
        textbook: Textbook::new(
            g.depth_m,
            d_s,
            spacing,
            g.speed_along_m_per_s,
            g.wheel_speed_m_per_s,
        ),
        share_of_exciter_period: stats.without_chip_share().filter(|_| vibrating).map(
            |without_chip| Shares {
                running_backwards: backwards_s / (to_s - from_s),
                without_chip,
            },
        ),
        over_exciter_period: vibrating.then_some(stats.ranges),
    };
    Ok((kinematics, window))
}
