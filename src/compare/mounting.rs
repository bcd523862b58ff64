//! The geometry a posed sweep fits once across its records: a small rigid correction of the
//! sensor's mounting on the arm (a rotation vector in milliradians and a translation in
//! millimetres, both in the sensor's own frame, applied after each record's pose: eye = pose x
//! correction) and lengths of the scene (millimetres from the template's value). Parameter
//! vectors here are in those units, so one unit of any of them moves a return by a comparable
//! path (a milliradian at 0.3 m is 0.3 mm).

/// Names and units of the mounting's six parameters, in vector order.
pub const MOUNTING_PARAMETERS: [(&str, &str); 6] = [
    ("mounting rotation about the sensor's x", "mrad"),
    ("mounting rotation about the sensor's y", "mrad"),
    ("mounting rotation about the sensor's z", "mrad"),
    ("mounting offset along the sensor's x", "mm"),
    ("mounting offset along the sensor's y", "mm"),
    ("mounting offset along the sensor's z", "mm"),
];

/// The rigid motion of rotation vector `rotation_mrad` (axis times angle, Rodrigues' formula)
/// and translation `translation_mm`, as a 4x4 matrix in metres.
pub fn correction_matrix(rotation_mrad: [f64; 3], translation_mm: [f64; 3]) -> [[f64; 4]; 4] {
    let w = rotation_mrad.map(|v| v * 1e-3);
    let angle = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    // sin(a)/a and (1 - cos a)/a^2, by their series where a is tiny.
    let (a, b) = if angle < 1e-6 {
        (1.0 - angle * angle / 6.0, 0.5 - angle * angle / 24.0)
    } else {
        (angle.sin() / angle, (1.0 - angle.cos()) / (angle * angle))
    };
    let k = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]];
    let mut m = [[0.0; 4]; 4];
    for i in 0..3 {
        for j in 0..3 {
            let k2: f64 = (0..3).map(|l| k[i][l] * k[l][j]).sum();
            m[i][j] = f64::from(u8::from(i == j)) + a * k[i][j] + b * k2;
        }
        m[i][3] = translation_mm[i] * 1e-3;
    }
    m[3][3] = 1.0;
    m
}

/// `first` then `second` applied in its frame: the matrix product first x second.
pub fn compose(first: &[[f64; 4]; 4], second: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, slot) in row.iter_mut().enumerate() {
            *slot = (0..4).map(|l| first[i][l] * second[l][j]).sum();
        }
    }
    m
}

/// The pose a record's eye takes under mounting parameters `p` (its first six entries).
pub fn corrected_pose(pose: &[[f64; 4]; 4], p: &[f64]) -> [[f64; 4]; 4] {
    compose(
        pose,
        &correction_matrix([p[0], p[1], p[2]], [p[3], p[4], p[5]]),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_correction_is_a_rotation_of_the_stated_angle_about_its_axis() {
        // 90 degrees about z takes x to y; translation untouched by the rotation.
        let quarter = std::f64::consts::FRAC_PI_2 * 1e3;
        let m = correction_matrix([0.0, 0.0, quarter], [1.0, 2.0, 3.0]);
        let x = [m[0][0], m[1][0], m[2][0]];
        assert!((x[0]).abs() < 1e-15 && (x[1] - 1.0).abs() < 1e-15, "{x:?}");
        assert_eq!([m[0][3], m[1][3], m[2][3]], [1e-3, 2e-3, 3e-3]);
        // Any rotation vector gives an orthonormal, right-handed matrix.
        let m = correction_matrix([30.0, -70.0, 12.0], [0.0; 3]);
        crate::geometry::rigid_pose(&m).unwrap();
        let angle = (30f64.powi(2) + 70f64.powi(2) + 12f64.powi(2)).sqrt() * 1e-3;
        let trace = m[0][0] + m[1][1] + m[2][2];
        assert!((trace - (1.0 + 2.0 * angle.cos())).abs() < 1e-14);
        // The tiny-angle series agrees with the closed form where both hold.
        let small = correction_matrix([1e-4, 2e-4, -1e-4], [0.0; 3]);
        assert!((small[0][1] - 1e-7).abs() < 1e-12, "{}", small[0][1]);
    }

    #[test]
    fn composing_with_the_identity_changes_nothing() {
        let pose = correction_matrix([5.0, 1.0, -2.0], [10.0, -4.0, 7.0]);
        let id = correction_matrix([0.0; 3], [0.0; 3]);
        assert_eq!(compose(&pose, &id), pose);
        assert_eq!(corrected_pose(&pose, &[0.0; 6]), pose);
    }
}
