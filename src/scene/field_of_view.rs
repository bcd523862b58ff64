//! The eye's field of view: a cone, a frustum, a grid of zones, listed zones or an image, turned
//! into the angular regions its pixels see and their layout.

use super::error::SceneError;
use super::file::*;
use super::model::{Region, Response};
use super::source::Source;
use crate::json_file::JsonPath;
use crate::tprf::PixelLayout;

/// The regions (one per pixel, row-major) and pixel layout of the field of view at `path`.
pub(super) fn field_of_view(
    src: &Source,
    path: &JsonPath,
    fov: &FieldOfViewFile,
    response: Response,
) -> Result<(Vec<Region>, PixelLayout), SceneError> {
    match fov {
        FieldOfViewFile::Cone { half_angle_deg } => cone(src, path, *half_angle_deg, response),
        FieldOfViewFile::Frustum {
            width_deg,
            height_deg,
        } => {
            let (hu, hv) = (tan_half(width_deg.0), tan_half(height_deg.0));
            let whole = Region::Rect {
                u0: -hu,
                u1: hu,
                v0: -hv,
                v1: hv,
            };
            Ok((vec![whole], layout(1, 1, "pixel")))
        }
        FieldOfViewFile::ZoneGrid {
            rows,
            columns,
            width_deg,
            height_deg,
        } => Ok((
            grid(
                columns.0,
                rows.0,
                tan_half(width_deg.0),
                tan_half(height_deg.0),
            ),
            layout(columns.0, rows.0, "zone"),
        )),
        FieldOfViewFile::Zones { columns, zones } => listed_zones(src, path, columns.0, zones),
        FieldOfViewFile::Image {
            width,
            height,
            fov_deg,
            fov_axis,
        } => Ok(image(width.0, height.0, fov_deg.0, *fov_axis)),
    }
}

/// Tangent of half of an angle in degrees: the half-extent of a field of view on the image plane.
fn tan_half(deg: f64) -> f64 {
    (0.5 * deg).to_radians().tan()
}

fn layout(width: usize, height: usize, kind: &'static str) -> PixelLayout {
    PixelLayout {
        width,
        height,
        kind,
    }
}

/// One pixel seeing a cone; a flat (cosine-weighted) eye cannot see behind itself.
fn cone(
    src: &Source,
    path: &JsonPath,
    half_angle_deg: f64,
    response: Response,
) -> Result<(Vec<Region>, PixelLayout), SceneError> {
    let a = half_angle_deg;
    if !(a > 0.0 && a <= 180.0) {
        return Err(src.error(
            &path.key("half_angle_deg"),
            format!("expected a cone half-angle in (0, 180] degrees, got {a}"),
        ));
    }
    if response == Response::Flat && a > 90.0 {
        return Err(src.error(&path.key("half_angle_deg"), format!("a flat (cosine-weighted) eye sees only its front hemisphere: the half-angle must be at most 90 degrees, got {a}")));
    }
    Ok((
        vec![Region::Cone {
            half_angle_rad: a.to_radians(),
        }],
        layout(1, 1, "pixel"),
    ))
}

/// Zones given one by one as angular rectangles, filling rows of `columns`.
fn listed_zones(
    src: &Source,
    path: &JsonPath,
    columns: usize,
    zones: &[ZoneFile],
) -> Result<(Vec<Region>, PixelLayout), SceneError> {
    if zones.is_empty() {
        return Err(src.error(
            &path.key("zones"),
            "the field of view is empty: list at least one zone",
        ));
    }
    if zones.len() % columns != 0 {
        return Err(src.error(
            &path.key("columns"),
            format!(
                "{} zones do not fill rows of {} columns",
                zones.len(),
                columns
            ),
        ));
    }
    let mut regions = Vec::new();
    for (k, z) in zones.iter().enumerate() {
        let zp = path.key("zones").index(k);
        for (name, [a, b]) in [("x_deg", z.x_deg), ("y_deg", z.y_deg)] {
            if !(a < b && a > -90.0 && b < 90.0) {
                return Err(src.error(&zp.key(name), format!("expected [low, high] with -90 < low < high < 90 degrees, got [{a}, {b}] (an empty or inverted zone)")));
            }
        }
        let t = |d: f64| d.to_radians().tan();
        regions.push(Region::Rect {
            u0: t(z.x_deg[0]),
            u1: t(z.x_deg[1]),
            v0: t(z.y_deg[0]),
            v1: t(z.y_deg[1]),
        });
    }
    let height = zones.len() / columns;
    Ok((regions, layout(columns, height, "zone")))
}

/// A `w x h` image whose field of view `fov_deg` spans the axis `fov_axis` picks.
fn image(w: usize, h: usize, fov_deg: f64, fov_axis: FovAxisFile) -> (Vec<Region>, PixelLayout) {
    let t = tan_half(fov_deg);
    let aspect = w as f64 / h as f64;
    let along_x = match fov_axis {
        FovAxisFile::X => true,
        FovAxisFile::Y => false,
        FovAxisFile::Smaller => w <= h,
        FovAxisFile::Larger => w >= h,
    };
    let (hu, hv) = if along_x {
        (t, t / aspect)
    } else {
        (t * aspect, t)
    };
    (grid(w, h, hu, hv), layout(w, h, "pixel"))
}

/// `columns x rows` equal rectangles over [-hu, hu] x [-hv, hv], row-major with row 0 at the top.
fn grid(columns: usize, rows: usize, hu: f64, hv: f64) -> Vec<Region> {
    let mut regions = Vec::with_capacity(columns * rows);
    for r in 0..rows {
        for c in 0..columns {
            let u0 = -hu + 2.0 * hu * c as f64 / columns as f64;
            let u1 = -hu + 2.0 * hu * (c + 1) as f64 / columns as f64;
            let v1 = hv - 2.0 * hv * r as f64 / rows as f64;
            let v0 = hv - 2.0 * hv * (r + 1) as f64 / rows as f64;
            regions.push(Region::Rect { u0, u1, v0, v1 });
        }
    }
    regions
}
