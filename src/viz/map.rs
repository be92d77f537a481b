//! A sweep's map in the viewer (`vibrogrind sweep plot`): the heat map as an image,
//! one block of pixels per cell, beside its title, axes and colour range.

use std::path::Path;

use rerun::blueprint::{Blueprint, Horizontal, Spatial2DView, TextDocumentView};
use rerun::{Image, LineStrips2D, RecordingStreamBuilder, TextDocument};

use super::{APP_ID, VizError, log_error};
use crate::report::svg::{HeatMap, cell_position};

/// Writes `map` to the .rrd `file`.
pub fn save_map(map: &HeatMap<'_>, file: &Path) -> Result<(), VizError> {
    let blueprint = Blueprint::new(
        Horizontal::new([
            Spatial2DView::new(map.title)
                .with_origin("/map/image")
                .into(),
            TextDocumentView::new("axes and scale")
                .with_origin("/map/info")
                .into(),
        ])
        .with_column_shares([3.0, 1.0]),
    );
    let rec = RecordingStreamBuilder::new(APP_ID)
        .with_blueprint(blueprint)
        .save(file)?;
    let (nx, ny) = (map.xs.len().max(1), map.ys.len().max(1));
    let scale = (400 / nx.max(ny)).max(1);
    let (w, h) = (nx * scale, ny * scale);
    let range = map.range();
    let mut rgb = Vec::with_capacity(3 * w * h);
    // Row 0 of the image is the top: the largest y.
    for py in 0..h {
        let row = ny - 1 - py / scale;
        for px in 0..w {
            let v = map
                .values
                .get(row)
                .and_then(|r| r.get(px / scale))
                .copied()
                .unwrap_or(f64::NAN);
            rgb.extend(map.cell_rgb(v, range).0);
        }
    }
    let span = |v: &[f64]| match (v.first(), v.last()) {
        (Some(a), Some(b)) => format!("{a} … {b} ({} values)", v.len()),
        _ => "none".into(),
    };
    let scale_text = match map.diverging {
        Some(d) => format!(
            "diverging at {}: blue below, white at, red above, full at ×{:.3} and ×{:.3}; grey: no value. The black line: {}",
            d.mid,
            d.value_at(1.0),
            d.value_at(-1.0),
            map.contour_label
        ),
        None => "dark blue (low) to yellow (high)".into(),
    };
    let info = format!(
        "# {}\n\n* **x** (left to right): {} = {}\n* **y** (bottom to top): {} = {}\n* **{}**: {:.6} … {:.6}, {scale_text}\n",
        map.title,
        map.x_label,
        span(&map.xs),
        map.y_label,
        span(&map.ys),
        map.value_label,
        range.0,
        range.1
    );
    // A cell is `scale` pixels; row 0 is the top.
    let pixel = |v: f64, axis: &[f64]| cell_position(v, axis) as f32 * scale as f32;
    let contour: Vec<Vec<[f32; 2]>> = map
        .contour
        .iter()
        .map(|s| {
            s.iter()
                .map(|p| [pixel(p.0, &map.xs), h as f32 - pixel(p.1, &map.ys)])
                .collect()
        })
        .collect();
    rec.log_static("map/image", &Image::from_rgb24(rgb, [w as u32, h as u32]))
        .and_then(|()| {
            rec.log_static(
                "map/image/contour",
                &LineStrips2D::new(contour)
                    .with_colors([[0, 0, 0]])
                    .with_radii([0.004 * w.max(h) as f32]),
            )
        })
        .and_then(|()| rec.log_static("map/info", &TextDocument::from_markdown(info)))
        .map_err(log_error)?;
    rec.flush_blocking().map_err(VizError::Flush)
}
