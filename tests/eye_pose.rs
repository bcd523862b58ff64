//! An eye placed by a sensor-to-world pose sees along the pose's own columns: a zone at positive
//! x angles sees what lies towards the pose's x column. The targets are placed in the test from
//! the pose's columns by hand (not from the scene code), and which one the zone saw is told by
//! the time its light comes back: twice the target's distance.

mod common;

use tprf::geometry::Vec3;

/// Sensor at `P`, looking along world +x (the pose's z column), its x column world +y and its y
/// column world +z: right-handed, x x y = z.
const P: [f64; 3] = [0.3, -0.2, 0.5];
const X: [f64; 3] = [0.0, 1.0, 0.0];
const Y: [f64; 3] = [0.0, 0.0, 1.0];
const Z: [f64; 3] = [1.0, 0.0, 0.0];

/// The zone looks 20 to 30 degrees towards +x of the sensor frame, -5 to 5 degrees in y.
const ZONE_CENTRE_DEG: f64 = 25.0;
/// Target distances from the eye along each target's centre ray: one towards +x, one towards -x.
const D_PLUS_X: f64 = 1.0;
const D_MINUS_X: f64 = 1.5;

fn v(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

fn json(v: Vec3) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

/// A 0.6 m square facing the eye, centred on the ray `forward + tan(angle) x` at `distance`.
fn target(angle_deg: f64, distance: f64) -> String {
    let ray = (v(Z) + v(X) * angle_deg.to_radians().tan()).normalize();
    let centre = v(P) + ray * distance;
    // Two edges perpendicular to the ray: the sensor's y column, and ray x y.
    let (a, b) = (v(Y) * 0.6, ray.cross(v(Y)) * 0.6);
    let corner = centre - a * 0.5 - b * 0.5;
    format!(
        r#"{{ "type": "quad", "corner": {}, "edge_u": {}, "edge_v": {}, "material": "white" }}"#,
        json(corner),
        json(a),
        json(b)
    )
}

fn scene(placement: &str) -> String {
    format!(
        r#"{{
  "materials": {{ "white": {{ "type": "lambertian", "albedo": 0.8 }} }},
  "shapes": [ {}, {} ],
  "lights": [ {{ "type": "point", "position": {}, "energy_j": 1.0 }} ],
  "eye": {{
    {placement},
    "field_of_view": {{ "type": "zones", "columns": 1,
                        "zones": [ {{ "x_deg": [20, 30], "y_deg": [-5, 5] }} ] }},
    "response": "flat",
    "bins": {{ "start_m": 1.5, "width_m": 0.01, "count": 200 }}
  }}
}}"#,
        target(ZONE_CENTRE_DEG, D_PLUS_X),
        target(-ZONE_CENTRE_DEG, D_MINUS_X),
        json(v(P)),
    )
}

fn pose_placement() -> String {
    let rows: Vec<String> = (0..3)
        .map(|r| format!("[{}, {}, {}, {}]", X[r], Y[r], Z[r], P[r]))
        .collect();
    format!(r#""pose": [{}, [0, 0, 0, 1]]"#, rows.join(", "))
}

/// Light that scattered once (eye -> target -> light: it tells which target the zone saw)
/// arriving with optical path in [lo, hi) metres, and in the whole window. Light that went from
/// one target to the other does reach the window's end (from about 3.4 m), in the later layers.
fn energy_between(text: &str, lo: f64, hi: f64) -> (f64, f64) {
    let scene = common::parse(text);
    let t = common::render_with(&scene, 4096, 1, 1);
    let bins = t.axis.count;
    let total = &t.layers[1][..bins];
    let inside = (0..total.len())
        .filter(|&i| {
            let start = t.axis.start_m + i as f64 * t.axis.width_m;
            start >= lo && start < hi
        })
        .map(|i| total[i])
        .sum();
    (inside, total.iter().sum())
}

/// Returns from a target at distance `d`: every point of it the zone sees is between `d` and
/// `d / cos(8 deg)` away (the zone is 10 degrees wide around the target's centre ray), so the
/// light comes back with path in [2d, 2.02d).
fn returns_from(text: &str, d: f64) -> (f64, f64) {
    energy_between(text, 2.0 * d - 0.02, 2.0 * d + 0.05)
}

#[test]
fn a_posed_zone_at_positive_x_sees_towards_the_pose_x_column() {
    let text = scene(&pose_placement());
    let (plus, total) = returns_from(&text, D_PLUS_X);
    let (minus, _) = returns_from(&text, D_MINUS_X);
    assert!(plus > 0.0, "the zone saw nothing towards +x");
    assert_eq!(plus, total, "light arrived outside the +x target's window");
    assert_eq!(minus, 0.0, "the zone saw the target towards -x");
}

/// The same sensor described by `position`, `direction` = its z column and `up` = its y column:
/// `right` is then `forward x up`, which is the pose's -x column, so positive x angles look the
/// other way. This is why a right-handed sensor frame needs `pose` (or mirrored zone limits).
#[test]
fn look_direction_and_up_give_the_mirrored_frame() {
    let placement = format!(
        r#""position": {}, "direction": {}, "up": {}"#,
        json(v(P)),
        json(v(Z)),
        json(v(Y))
    );
    let text = scene(&placement);
    let (plus, _) = returns_from(&text, D_PLUS_X);
    let (minus, total) = returns_from(&text, D_MINUS_X);
    assert_eq!(
        plus, 0.0,
        "with look direction and up, the zone saw the +x target"
    );
    assert!(minus > 0.0 && minus == total);
}

#[test]
fn a_pose_and_a_position_together_are_refused() {
    let placement = format!(r#""position": {}, {}"#, json(v(P)), pose_placement());
    let err = tprf::scene::parse(std::path::Path::new("posed.json"), &scene(&placement))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("at `eye.position`") && err.contains("not both"),
        "{err}"
    );
}

#[test]
fn a_mirrored_pose_is_refused_at_the_pose() {
    // Negating the y column keeps every column unit and perpendicular: only the determinant
    // tells it is a mirror.
    let rows: Vec<String> = (0..3)
        .map(|r| format!("[{}, {}, {}, {}]", X[r], -Y[r], Z[r], P[r]))
        .collect();
    let mirrored = format!(r#""pose": [{}, [0, 0, 0, 1]]"#, rows.join(", "));
    let err = tprf::scene::parse(std::path::Path::new("posed.json"), &scene(&mirrored))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("at `eye.pose`") && err.contains("determinant -1"),
        "{err}"
    );
}
