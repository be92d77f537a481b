//! The ground surface as a coloured relief on the workpiece's top face, and the
//! wheel's own regenerative surface W(θ) as a ring on its rim.
//!
//! The relief is a height field along the feed at [`SPACING_M`], across the grinding
//! width. Its heights come from the model's own surface: ζ under the wheel, mapped
//! onto the workpiece by the table's travel in the pass (the time form), replaced by
//! the model's profile after each pass when the scene keeps one (the position form).
//! Each column is drawn at its deviation from the mean level of the pass that left it,
//! times the relief's factor, and coloured by that deviation on one diverging scale
//! for every machine ([`ColorScale`], which widens as the waviness grows so that it
//! never saturates on most of the surface). It is cut into tiles along the feed, so that as the wheel
//! advances only the tile under it is sent again (its positions, normals and colours;
//! the triangles stay), and the whole relief at each pass end. Each tile's profile
//! along the operator's edge is a line too, which a view along the spindle sees.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use rerun::{LineStrips3D, Mesh3D, RecordingStream, RecordingStreamError};

use crate::scene::Scene;
use crate::sim::Sample;

/// Spacing of the relief's columns along the feed: 0.05 mm, a tenth of the
/// wavelength of 285 Hz chatter at the paper's 10 m/min.
pub const SPACING_M: f64 = 5e-5;
/// Columns per tile (the tiles share their edge columns): 0.4 mm, a little more
/// than the wheel's advance between two sends at the paper's feed, so that a send
/// is mostly one tile.
pub const COLUMNS_PER_TILE: usize = 8;
/// The colour scale's half range at the start of a run, its smallest: ±0.1 µm (a
/// 0.05 µm waviness spans half of it).
pub const MIN_COLOR_RANGE_M: f64 = 0.1e-6;
/// The largest deviation drawn at the scene's full height factor: once the colour
/// scale widens beyond ±0.5 µm the heights are lowered with it (×5000 draws its end
/// 2.5 mm high, a tenth of the paper's workpiece), so that micrometre waviness
/// does not stand in spikes over the view.
pub const FULL_HEIGHT_RANGE_M: f64 = 0.5e-6;
/// The share of the columns whose colour may saturate before the scale widens.
pub const SATURATED_SHARE: f64 = 0.02;
/// The tile under the wheel is made again after this much simulated time at most,
/// and sent with the next flush of the frame: the relief then ends at most 0.17 mm
/// (at 10 m/min) short of the wheel, a fiftieth of the close-up's width, and a
/// compare recording stays within its 10 MB per simulated second.
pub const LOG_EVERY_S: f64 = 0.001;
/// Tiles made before they are sent at the latest: 1 s of the run at [`LOG_EVERY_S`].
/// Each message costs a few kB of its own in a file: at 0.1 s the 3 s compare
/// lesson took 38.4 MB, at 1 s 27.0 MB.
const PENDING_ROWS: usize = 1000;
/// The profile line along the operator's edge: this far in front of the side face,
/// this thick, this colour.
const EDGE_OFFSET_M: f64 = 2e-5;
const EDGE_RADIUS_M: f32 = 2.5e-5;
const EDGE_COLOR: [u8; 3] = [35, 35, 40];
/// Angles at which the wheel's waviness is kept.
pub const RING_POINTS: usize = 180;
/// The ring is sent again after this much simulated time.
pub const RING_EVERY_S: f64 = 0.02;

/// The diverging scale, from below the mean level (purple) through white to above it
/// (green): apart from both modes' colours, and readable by colour-blind readers.
const LOW: [f32; 3] = [118.0, 42.0, 131.0];
const MID: [f32; 3] = [247.0, 247.0, 247.0];
const HIGH: [f32; 3] = [27.0, 120.0, 55.0];

/// The colour of a deviation from the mean level on a scale of half range `range_m`.
pub fn color(deviation_m: f64, range_m: f64) -> [u8; 4] {
    let t = (deviation_m / range_m).clamp(-1.0, 1.0) as f32;
    let (from, to, k) = if t < 0.0 {
        (MID, LOW, -t)
    } else {
        (MID, HIGH, t)
    };
    let c = |i: usize| (from[i] + (to[i] - from[i]) * k).round() as u8;
    [c(0), c(1), c(2), 255]
}

/// The half range that `deviations` call for: the smallest of 1, 2 and 5 times a
/// power of ten, and at least [`MIN_COLOR_RANGE_M`], that at most [`SATURATED_SHARE`]
/// of them exceed (a few spikes where contact is lost saturate; the waviness does not).
pub fn color_range_m(deviations: impl Iterator<Item = f64>) -> f64 {
    let mut magnitudes: Vec<f64> = deviations.map(f64::abs).filter(|m| m.is_finite()).collect();
    if magnitudes.is_empty() {
        return MIN_COLOR_RANGE_M;
    }
    magnitudes.sort_by(f64::total_cmp);
    let at = ((1.0 - SATURATED_SHARE) * (magnitudes.len() - 1) as f64).floor() as usize;
    let wanted = magnitudes[at];
    let mut range = MIN_COLOR_RANGE_M;
    for step in [2.0, 2.5, 2.0].iter().cycle() {
        if range >= wanted {
            break;
        }
        range *= step;
    }
    range
}

/// The colour scale all machines of a run share, so that their colours compare: its
/// half range only grows, each machine widening it to what its own relief calls for
/// (an atomic, as the machines may be drawn from other threads).
#[derive(Debug, Clone)]
pub struct ColorScale(Arc<AtomicU64>);

impl Default for ColorScale {
    fn default() -> Self {
        Self(Arc::new(AtomicU64::new(MIN_COLOR_RANGE_M.to_bits())))
    }
}

impl ColorScale {
    /// The half range now (m).
    pub fn range_m(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::Relaxed))
    }

    /// Widens the scale to `range_m` if it is narrower.
    fn widen_to(&self, range_m: f64) {
        let _ = self
            .0
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |bits| {
                (range_m > f64::from_bits(bits)).then_some(range_m.to_bits())
            });
    }
}

/// One workpiece's relief: the surface height at each column, which pass left it,
/// and each pass's mean level.
#[derive(Debug, Clone)]
pub struct Relief {
    length_m: f64,
    width_m: f64,
    /// The surface at each column (m, as the model gives it: ζ, or minus the cut).
    height_m: Vec<f64>,
    /// The pass that left each column (`None`: the stock).
    left_by: Vec<Option<u32>>,
    /// Sum and count of the heights each pass left, for its mean level.
    levels: BTreeMap<u32, (f64, usize)>,
    /// The last sample under the wheel in this pass: along, height, pass.
    last: Option<(f64, f64, u32)>,
    /// Tiles changed since they were last sent, and those sent once (with their
    /// triangles, which later updates leave as they are).
    dirty: Vec<bool>,
    started: Vec<bool>,
    next_log_s: f64,
    /// The tiles made since the last [`Relief::flush`], with their times: sent in
    /// columns, one message per tile and batch (a message per update costs more
    /// than the update's own bytes).
    pending: BTreeMap<usize, (Vec<f64>, Vec<Tile>)>,
    pending_rows: usize,
    /// The run's colour scale, and the half range the tiles sent so far use.
    scale: ColorScale,
    drawn_range_m: f64,
}

impl Relief {
    pub fn new(scene: &Scene, scale: ColorScale) -> Self {
        let length_m = scene.process.workpiece_length_mm * 1e-3;
        let columns = (length_m / SPACING_M).round().max(1.0) as usize + 1;
        let tiles = (columns - 1).div_ceil(COLUMNS_PER_TILE);
        Self {
            length_m,
            width_m: scene.wheel.width_mm * 1e-3,
            height_m: vec![0.0; columns],
            left_by: vec![None; columns],
            levels: BTreeMap::new(),
            last: None,
            dirty: vec![true; tiles],
            started: vec![false; tiles],
            next_log_s: 0.0,
            pending: BTreeMap::new(),
            pending_rows: 0,
            drawn_range_m: scale.range_m(),
            scale,
        }
    }

    /// The colour scale's half range the relief is drawn with.
    pub fn color_range_m(&self) -> f64 {
        self.drawn_range_m
    }

    /// The height factor the relief is drawn with, for the scene's `factor`: that,
    /// lowered in proportion once the colour scale is wider than
    /// [`FULL_HEIGHT_RANGE_M`] (the scale's 1–2–5 steps keep it a round number).
    pub fn height_factor(&self, factor: f64) -> f64 {
        factor * (FULL_HEIGHT_RANGE_M / self.drawn_range_m).min(1.0)
    }

    pub fn columns(&self) -> usize {
        self.height_m.len()
    }

    fn spacing_m(&self) -> f64 {
        self.length_m / (self.columns() - 1) as f64
    }

    /// Column `j` now holds `height_m`, left by `pass`.
    fn set(&mut self, j: usize, height_m: f64, pass: u32) {
        if let Some(p) = self.left_by[j]
            && let Some(level) = self.levels.get_mut(&p)
        {
            level.0 -= self.height_m[j];
            level.1 -= 1;
        }
        let level = self.levels.entry(pass).or_insert((0.0, 0));
        level.0 += height_m;
        level.1 += 1;
        self.height_m[j] = height_m;
        self.left_by[j] = Some(pass);
        // Tile k holds columns k·C ..= k·C + C: a column on an edge is in two.
        let k = j / COLUMNS_PER_TILE;
        if k < self.dirty.len() {
            self.dirty[k] = true;
        }
        if j.is_multiple_of(COLUMNS_PER_TILE) && j > 0 {
            self.dirty[k - 1] = true;
        }
        // Passes more than two back have no columns left to draw.
        self.levels.retain(|&p, l| l.1 > 0 || p + 2 >= pass);
    }

    /// The surface the wheel leaves at a sample: the columns passed since the last
    /// sample of the pass get the height interpolated between the two.
    pub fn sample(&mut self, s: &Sample) {
        let (along, height) = (s.along_m, s.surface_m);
        let from = match self.last {
            Some((a, h, p)) if p == s.pass => (a, h),
            _ => (along, height),
        };
        self.last = Some((along, height, s.pass));
        let spacing = self.spacing_m();
        let (lo, hi) = if from.0 <= along {
            (from.0, along)
        } else {
            (along, from.0)
        };
        let first = (lo / spacing).ceil().max(0.0) as usize;
        let last = ((hi / spacing).floor()).min((self.columns() - 1) as f64);
        if last < 0.0 {
            return;
        }
        for j in first..=last as usize {
            let x = j as f64 * spacing;
            let h = interpolate(from, (along, height), x);
            self.set(j, h, s.pass);
        }
    }

    /// The model's profile after `pass` (position form): `cut_m` below the stock at
    /// points `spacing_m` apart replaces the columns, whole.
    pub fn profile(&mut self, pass: u32, spacing_m: f64, cut_m: &[f32]) {
        if cut_m.len() < 2 {
            return;
        }
        for j in 0..self.columns() {
            let x = j as f64 * self.spacing_m() / spacing_m;
            let i = (x.floor() as usize).min(cut_m.len() - 2);
            let k = x - i as f64;
            let cut = f64::from(cut_m[i]) * (1.0 - k) + f64::from(cut_m[i + 1]) * k;
            self.set(j, -cut, pass);
        }
        self.dirty.fill(true);
    }

    /// A pass is over: the whole relief is sent with the next log.
    pub fn pass_ended(&mut self) {
        self.last = None;
        self.dirty.fill(true);
    }

    /// Column `j`'s deviation from the mean level of the pass that left it.
    pub fn deviation_m(&self, j: usize) -> f64 {
        match self.left_by[j].and_then(|p| self.levels.get(&p)) {
            Some(&(sum, n)) if n > 0 => self.height_m[j] - sum / n as f64,
            _ => 0.0,
        }
    }

    /// The mesh of tile `k` at relief factor `factor`, in the frame of the
    /// workpiece's top face (x from the wheel's entry end at +L/2 towards −L/2, as
    /// the table carries it; y across; z up).
    pub fn tile(&self, k: usize, factor: f64) -> Tile {
        let first = k * COLUMNS_PER_TILE;
        let last = (first + COLUMNS_PER_TILE).min(self.columns() - 1);
        let spacing = self.spacing_m();
        let half = 0.5 * self.width_m;
        let mut tile = Tile::default();
        for j in first..=last {
            let x = 0.5 * self.length_m - j as f64 * spacing;
            let z = factor * self.deviation_m(j);
            // The normal of the height field z(x) along the feed.
            let slope = {
                let a = j.saturating_sub(1);
                let b = (j + 1).min(self.columns() - 1);
                -factor * (self.deviation_m(b) - self.deviation_m(a)) / ((b - a) as f64 * spacing)
            };
            let n = {
                let len = (1.0 + slope * slope).sqrt();
                [(-slope / len) as f32, 0.0, (1.0 / len) as f32]
            };
            let c = color(self.deviation_m(j), self.drawn_range_m);
            for y in [-half, half] {
                tile.positions.push([x as f32, y as f32, z as f32]);
                tile.normals.push(n);
                tile.colors.push(c);
            }
        }
        for i in 0..(last - first) as u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
            // Counter-clockwise seen from above (x decreases with i).
            tile.triangles.push([a, c, b]);
            tile.triangles.push([b, c, d]);
        }
        tile
    }

    pub fn tiles(&self) -> usize {
        self.dirty.len()
    }

    /// Makes the tiles changed since they were last made (all of them the first time,
    /// after a pass and when the colour scale widens) under `path`, if `t_s` is due or
    /// `now`: a tile's first is sent at once, with its triangles, the later ones at
    /// the next [`Relief::flush`]. Says whether the scale widened since the last
    /// call that made tiles (its legend is then due).
    pub fn log(
        &mut self,
        rec: &RecordingStream,
        path: &str,
        t_s: f64,
        factor: f64,
        now: bool,
    ) -> Result<bool, RecordingStreamError> {
        if !now && t_s < self.next_log_s {
            return Ok(false);
        }
        self.next_log_s = t_s + LOG_EVERY_S;
        self.scale.widen_to(color_range_m(
            (0..self.columns()).map(|j| self.deviation_m(j)),
        ));
        let widened = self.scale.range_m() > self.drawn_range_m;
        if widened {
            self.drawn_range_m = self.scale.range_m();
            self.dirty.fill(true);
        }
        for k in 0..self.tiles() {
            if !std::mem::take(&mut self.dirty[k]) {
                continue;
            }
            let tile = self.tile(k, self.height_factor(factor));
            if std::mem::replace(&mut self.started[k], true) {
                let (times, tiles) = self.pending.entry(k).or_default();
                times.push(t_s);
                tiles.push(tile);
                self.pending_rows += 1;
                continue;
            }
            rec.log(
                format!("{path}/edge_{k:02}"),
                &LineStrips3D::new([self.edge(&tile)])
                    .with_radii([EDGE_RADIUS_M])
                    .with_colors([EDGE_COLOR]),
            )?;
            rec.log(
                format!("{path}/tile_{k:02}"),
                &Mesh3D::new(tile.positions)
                    .with_vertex_normals(tile.normals)
                    .with_vertex_colors(tile.colors)
                    .with_triangle_indices(tile.triangles),
            )?;
        }
        // A long batch would leave a file read in order without its relief until the
        // batch's end.
        if self.pending_rows >= PENDING_ROWS {
            self.flush(rec, path)?;
        }
        Ok(widened)
    }

    /// The profile along the operator's edge, drawn just in front of the block's
    /// side face: what the close-up sees edge-on, valleys included.
    fn edge(&self, tile: &Tile) -> Vec<[f32; 3]> {
        let y = (0.5 * self.width_m + EDGE_OFFSET_M) as f32;
        tile.positions
            .iter()
            .filter(|p| p[1] > 0.0)
            .map(|p| [p[0], y, p[2]])
            .collect()
    }

    /// Sends the tiles made since the last call under `path`, each tile's in one
    /// message.
    pub fn flush(&mut self, rec: &RecordingStream, path: &str) -> Result<(), RecordingStreamError> {
        self.pending_rows = 0;
        for (k, (times, tiles)) in std::mem::take(&mut self.pending) {
            let time = || {
                rerun::TimeColumn::new_duration_secs(super::paths::TIMELINE, times.iter().copied())
            };
            let edges: Vec<Vec<[f32; 3]>> = tiles.iter().map(|t| self.edge(t)).collect();
            let columns = LineStrips3D::update_fields()
                .with_strips(edges)
                .columns(vec![1; times.len()])?;
            rec.send_columns(format!("{path}/edge_{k:02}"), [time()], columns)?;
            let lengths: Vec<usize> = tiles.iter().map(|t| t.positions.len()).collect();
            let mut columns = Mesh3D::update_fields();
            columns = columns
                .with_vertex_positions(tiles.iter().flat_map(|t| t.positions.iter().copied()))
                .with_vertex_normals(tiles.iter().flat_map(|t| t.normals.iter().copied()))
                .with_vertex_colors(tiles.iter().flat_map(|t| t.colors.iter().copied()));
            rec.send_columns(
                format!("{path}/tile_{k:02}"),
                [time()],
                columns.columns(lengths)?,
            )?;
        }
        Ok(())
    }
}

fn interpolate(a: (f64, f64), b: (f64, f64), x: f64) -> f64 {
    if (b.0 - a.0).abs() < f64::EPSILON {
        b.1
    } else {
        a.1 + (x - a.0) / (b.0 - a.0) * (b.1 - a.1)
    }
}

/// One tile's mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tile {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub colors: Vec<[u8; 4]>,
    pub triangles: Vec<[u32; 3]>,
}

/// The wheel's regenerative surface W(θ): its radial wear at each angle on the
/// wheel, as the contact last met it.
#[derive(Debug, Clone)]
pub struct WheelRing {
    wear_m: Vec<Option<f64>>,
    next_log_s: f64,
}

impl Default for WheelRing {
    fn default() -> Self {
        Self {
            wear_m: vec![None; RING_POINTS],
            next_log_s: 0.0,
        }
    }
}

impl WheelRing {
    /// The wear at the angle now in contact. Angles on the wheel are measured as the
    /// parts are (0 up, π/2 along +x): the wheel turned by θ brings its angle π − θ
    /// to the contact, at π.
    pub fn sample(&mut self, s: &Sample) {
        let angle = (std::f64::consts::PI - s.wheel_angle_rad).rem_euclid(std::f64::consts::TAU);
        let bin = ((angle / std::f64::consts::TAU * RING_POINTS as f64) as usize) % RING_POINTS;
        self.wear_m[bin] = Some(s.wheel_wear_m);
    }

    /// The ring's points in the wheel's turning frame: radius `radius_m` less the
    /// wear's deviation from its mean times `factor`, on the plane `y_m`.
    pub fn points(&self, radius_m: f64, y_m: f64, factor: f64) -> Vec<[f32; 3]> {
        let known: Vec<f64> = self.wear_m.iter().flatten().copied().collect();
        let mean = known.iter().sum::<f64>() / known.len().max(1) as f64;
        (0..=RING_POINTS)
            .map(|i| {
                let k = i % RING_POINTS;
                let a = (k as f64 + 0.5) / RING_POINTS as f64 * std::f64::consts::TAU;
                let rho = radius_m - factor * (self.wear_m[k].unwrap_or(mean) - mean);
                [(rho * a.sin()) as f32, y_m as f32, (rho * a.cos()) as f32]
            })
            .collect()
    }

    /// Whether the ring is due to be sent again at `t_s`.
    pub fn due(&mut self, t_s: f64) -> bool {
        if t_s < self.next_log_s {
            return false;
        }
        self.next_log_s = t_s + RING_EVERY_S;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_colour_scale_is_white_at_the_mean_and_saturates_beyond_its_range() {
        let r = MIN_COLOR_RANGE_M;
        assert_eq!(color(0.0, r), [247, 247, 247, 255]);
        assert_eq!(color(r, r), [27, 120, 55, 255]);
        assert_eq!(color(-5.0 * r, r), [118, 42, 131, 255]);
        let half = color(0.5 * r, r);
        assert!(half[1] > 120 && half[1] < 247);
    }

    #[test]
    fn the_scale_widens_in_1_2_5_steps_to_what_most_columns_need() {
        let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
        // A waviness of ±0.3 µm and one spike of 10 µm: the spike saturates.
        let wavy = (0..100)
            .map(|i| if i % 2 == 0 { 0.3e-6 } else { -0.3e-6 })
            .chain([10e-6]);
        assert!(close(color_range_m(wavy), 0.5e-6));
        assert!(close(
            color_range_m([0.01e-6].into_iter()),
            MIN_COLOR_RANGE_M
        ));
        assert!(close(color_range_m([1.5e-6].into_iter()), 2e-6));
        assert!(close(color_range_m([2.1e-6].into_iter()), 5e-6));
        // Shared by the machines, and it never narrows.
        let scale = ColorScale::default();
        let other = scale.clone();
        scale.widen_to(0.5e-6);
        scale.widen_to(0.2e-6);
        assert!(close(other.range_m(), 0.5e-6));
        other.widen_to(1e-6);
        assert!(close(scale.range_m(), 1e-6));
    }

    /// The heights keep the scene's factor up to ±0.5 µm and come down with a wider
    /// scale, so that the scale's end is drawn at most 2.5 mm high at ×5000.
    #[test]
    fn the_heights_come_down_as_the_scale_widens() {
        let scene = crate::scene::Scene::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-compare.toml"),
        )
        .expect("the paper scene loads");
        let scale = ColorScale::default();
        let mut relief = Relief::new(&scene, scale.clone());
        assert_eq!(relief.height_factor(5000.0), 5000.0);
        for (range_m, factor) in [(0.5e-6, 5000.0), (1e-6, 2500.0), (5e-6, 500.0)] {
            scale.widen_to(range_m);
            relief.drawn_range_m = scale.range_m();
            assert!((relief.height_factor(5000.0) - factor).abs() < 1e-9);
            assert!(relief.height_factor(5000.0) * range_m <= 2.5e-3 * (1.0 + 1e-12));
        }
    }
}
