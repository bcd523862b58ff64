//! The eye: where it is and which way it looks, how it weighs incoming light, what its pixels see
//! (see [`field_of_view`](super::field_of_view)) and the time bins it records into.

use super::error::SceneError;
use super::field_of_view::field_of_view;
use super::file::*;
use super::memory::memory_fits;
use super::model::{Eye, Response};
use super::source::{Source, unit, vec3};
use crate::geometry::{Vec3, rigid_pose};
use crate::json_file::JsonPath;
use crate::tprf::TimeAxis;
use crate::units::path_m_from_s;

/// The eye at `path`, refused before any per-pixel data is built if its result would not fit in
/// `memory_limit_bytes` with `max_bounces` layers.
pub(super) fn eye(
    src: &Source,
    path: &JsonPath,
    e: &EyeFile,
    max_bounces: usize,
    memory_limit_bytes: u64,
) -> Result<Eye, SceneError> {
    memory_fits(
        src.file,
        e.bins.count.0 as u128,
        pixel_count(&e.field_of_view),
        max_bounces,
        memory_limit_bytes,
    )?;
    let Orientation {
        position,
        forward,
        right,
        up,
    } = orientation(src, path, e)?;
    let response = match e.response {
        ResponseFile::Flat => Response::Flat,
        ResponseFile::Isotropic => Response::Isotropic,
        ResponseFile::Radiance => Response::Radiance,
    };
    let (regions, layout) =
        field_of_view(src, &path.key("field_of_view"), &e.field_of_view, response)?;
    let axis = time_axis(src, &path.key("bins"), &e.bins)?;
    Ok(Eye {
        position,
        forward,
        right,
        up,
        regions,
        layout,
        response,
        axis,
    })
}

/// Pixels the field of view will have, counted without building them.
fn pixel_count(fov: &FieldOfViewFile) -> u128 {
    match fov {
        FieldOfViewFile::Cone { .. } | FieldOfViewFile::Frustum { .. } => 1,
        FieldOfViewFile::ZoneGrid { rows, columns, .. } => rows.0 as u128 * columns.0 as u128,
        FieldOfViewFile::Zones { zones, .. } => zones.len() as u128,
        FieldOfViewFile::Image { width, height, .. } => width.0 as u128 * height.0 as u128,
    }
}

/// The eye's position and the frame its zone and pixel angles are measured in: it looks along
/// `forward`, a positive x angle turns towards `right` and a positive y angle towards `up`.
struct Orientation {
    position: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
}

/// The eye's placement: by `pose`, or by `position`, a look direction and `up`.
fn orientation(src: &Source, path: &JsonPath, e: &EyeFile) -> Result<Orientation, SceneError> {
    match (e.pose, e.position) {
        (Some(pose), None) => {
            if let Some(name) = [
                ("look_at", e.look_at.is_some()),
                ("direction", e.direction.is_some()),
                ("up", e.up.is_some()),
            ]
            .iter()
            .find_map(|&(name, given)| given.then_some(name))
            {
                return Err(src.error(&path.key(name), format!("`{name}` cannot be given with `pose`: the pose already says where the eye looks and which way is up")));
            }
            posed(src, path, &pose)
        }
        (Some(_), Some(_)) => Err(src.error(&path.key("position"), "give the eye's `pose` or its `position` (with `look_at` or `direction`, and `up`), not both")),
        (None, Some(position)) => aimed(src, path, e, position),
        (None, None) => Err(src.error(path, "place the eye: give `position` with `look_at` or `direction` and `up`, or a 4x4 `pose`")),
    }
}

/// The eye of a rigid sensor-to-world pose: the sensor frame as the robot reports it, so a
/// right-handed frame gives a right-handed (x, y, view) triple, unlike `up` with `look_at`.
fn posed(src: &Source, path: &JsonPath, pose: &PoseFile) -> Result<Orientation, SceneError> {
    let p = rigid_pose(pose).map_err(|message| src.error(&path.key("pose"), message))?;
    // Normalised again so the directions the renderer builds are unit to f64 precision even when
    // the reported columns are unit only to the pose tolerance.
    Ok(Orientation {
        position: p.position,
        forward: p.z.normalize(),
        right: p.x.normalize(),
        up: p.y.normalize(),
    })
}

/// The eye at `position` looking at `look_at` or along `direction`, with `right = forward x up`
/// and `up` made perpendicular: (right, up, forward) is then a left-handed triple (a camera that
/// looks along -z with x to the right and y up in a right-handed world).
fn aimed(
    src: &Source,
    path: &JsonPath,
    e: &EyeFile,
    position: Vec3File,
) -> Result<Orientation, SceneError> {
    for (name, v) in [
        ("position", Some(position)),
        ("look_at", e.look_at),
        ("direction", e.direction),
    ] {
        if let Some(v) = v {
            if v.iter().any(|x| x.abs() > 1e150) {
                return Err(src.error(&path.key(name), "coordinates beyond 1e150 m overflow the eye's geometry in f64: use smaller numbers"));
            }
        }
    }
    let position = vec3(position);
    let forward = match (e.look_at, e.direction) {
        (Some(target), None) => {
            let d = vec3(target) - position;
            if !(d.length() > 0.0) {
                return Err(src.error(
                    &path.key("look_at"),
                    "`look_at` equals the eye position, so there is no look direction",
                ));
            }
            d.normalize()
        }
        (None, Some(d)) => unit(src, &path.key("direction"), d)?,
        _ => {
            return Err(src.error(
                path,
                "give exactly one of `look_at` (a point) and `direction`",
            ));
        }
    };
    let Some(up_hint) = e.up.map(vec3) else {
        return Err(src.error(
            path,
            "missing `up`: the direction that is up in the eye's view (or place the eye by `pose`)",
        ));
    };
    let right = forward.cross(up_hint);
    if !(right.length() > 1e-9 * up_hint.length()) {
        return Err(src.error(
            &path.key("up"),
            "`up` is zero or parallel to the look direction",
        ));
    }
    let right = right.normalize();
    let up = right.cross(forward);
    Ok(Orientation {
        position,
        forward,
        right,
        up,
    })
}

/// The bins at `path`, given in seconds or in metres of optical path. The renderer bins optical
/// path, so seconds are converted to metres once, here.
fn time_axis(src: &Source, path: &JsonPath, b: &BinsFile) -> Result<TimeAxis, SceneError> {
    let count = b.count.0;
    let axis = match (b.start_s, b.start_m, b.width_s, b.width_m) {
        (None, start_m, None, Some(w)) => TimeAxis::from_path_m(start_m.unwrap_or(0.0), w.0, count),
        (start_s, None, Some(w), None) => TimeAxis::from_path_m(path_m_from_s(start_s.unwrap_or(0.0)), path_m_from_s(w.0), count),
        (Some(_), Some(_), _, _) => return Err(src.error(path, "give the start once: `start_s` or `start_m`, not both")),
        (_, _, Some(_), Some(_)) => return Err(src.error(path, "give the width once: `width_s` or `width_m`, not both")),
        (_, _, None, None) => return Err(src.error(path, "missing the bin width: give `width_s` (seconds) or `width_m` (optical path, metres)")),
        _ => return Err(src.error(path, "give start and width in the same unit: `start_s` with `width_s`, or `start_m` with `width_m`")),
    };
    if !axis.end_m().is_finite() || axis.width_m <= axis.start_m.abs() * 1e-15 {
        return Err(src.error(
            path,
            "the bins are too narrow for their start time to be told apart in f64",
        ));
    }
    Ok(axis)
}
