//! A rigid pose: the 4x4 sensor-to-world matrix robot arms report (row-major `m[row][col]`,
//! rotation in the upper 3x3, translation in column 3, last row `0 0 0 1`), checked to be a
//! rotation plus a translation and nothing else.

use super::Vec3;

/// How far the pose's rotation may be from orthonormal (each entry of `R^T R - I`) and its
/// determinant from +1. Loose enough for a pose printed to six decimals (rounding error up to
/// about 3e-6 in `R^T R`), tight enough that a scale of 0.01 % or a shear of 0.001 degree is
/// refused.
pub const POSE_TOLERANCE: f64 = 1e-5;

/// A rigid sensor frame in world coordinates: the origin, and the x, y and z columns of the
/// rotation (orthonormal and right-handed to within [`POSE_TOLERANCE`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: Vec3,
    pub x: Vec3,
    pub y: Vec3,
    pub z: Vec3,
}

/// The pose of matrix `m`, or what makes it not a rigid motion.
pub fn rigid_pose(m: &[[f64; 4]; 4]) -> Result<Pose, String> {
    if m.iter()
        .flatten()
        .any(|v| !v.is_finite() || v.abs() > 1e150)
    {
        return Err(
            "the pose has a number beyond 1e150, which overflows the eye's geometry in f64".into(),
        );
    }
    let last = m[3];
    let expected = [0.0, 0.0, 0.0, 1.0];
    if last
        .iter()
        .zip(expected)
        .any(|(a, b)| (a - b).abs() > POSE_TOLERANCE)
    {
        return Err(format!(
            "the last row of a pose must be [0, 0, 0, 1] (a rigid motion, no projection), got {last:?}"
        ));
    }
    let column = |c: usize| Vec3::new(m[0][c], m[1][c], m[2][c]);
    let columns = [column(0), column(1), column(2)];
    let names = ["x", "y", "z"];
    for a in 0..3 {
        for b in a..3 {
            let dot = columns[a].dot(columns[b]);
            let want = if a == b { 1.0 } else { 0.0 };
            if (dot - want).abs() > POSE_TOLERANCE {
                let what = if a == b {
                    format!(
                        "its {} column has length {} (a scale)",
                        names[a],
                        dot.sqrt()
                    )
                } else {
                    format!(
                        "its {} and {} columns have dot product {dot} (they are not perpendicular)",
                        names[a], names[b]
                    )
                };
                return Err(format!(
                    "the pose's rotation is not orthonormal within {POSE_TOLERANCE}: {what}; a pose is a rotation and a translation only"
                ));
            }
        }
    }
    let det = columns[0].cross(columns[1]).dot(columns[2]);
    if (det - 1.0).abs() > POSE_TOLERANCE {
        return Err(format!(
            "the pose's rotation has determinant {det}, not +1: a left-handed (mirrored) frame is not a pose"
        ));
    }
    Ok(Pose {
        position: Vec3::new(m[0][3], m[1][3], m[2][3]),
        x: columns[0],
        y: columns[1],
        z: columns[2],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rotation by 30 degrees about z, then a translation.
    fn turned() -> [[f64; 4]; 4] {
        let (s, c) = 30f64.to_radians().sin_cos();
        [
            [c, -s, 0.0, 1.0],
            [s, c, 0.0, 2.0],
            [0.0, 0.0, 1.0, 3.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }

    #[test]
    fn a_rotation_and_translation_is_a_pose() {
        let p = rigid_pose(&turned()).unwrap();
        assert_eq!(p.position, Vec3::new(1.0, 2.0, 3.0));
        let (s, c) = 30f64.to_radians().sin_cos();
        assert_eq!(p.x, Vec3::new(c, s, 0.0));
        assert_eq!(p.y, Vec3::new(-s, c, 0.0));
        assert_eq!(p.z, Vec3::Z);
    }

    #[test]
    fn scales_shears_mirrors_and_projections_are_refused() {
        let mut scaled = turned();
        scaled[2][2] = 1.001;
        assert!(
            rigid_pose(&scaled)
                .unwrap_err()
                .contains("z column has length")
        );
        let mut sheared = turned();
        sheared[0][2] = 0.01;
        let err = rigid_pose(&sheared).unwrap_err();
        assert!(
            err.contains("not perpendicular") || err.contains("length"),
            "{err}"
        );
        let mut mirrored = turned();
        mirrored[2][2] = -1.0;
        assert!(
            rigid_pose(&mirrored)
                .unwrap_err()
                .contains("determinant -1")
        );
        let mut projective = turned();
        projective[3][2] = 0.5;
        assert!(rigid_pose(&projective).unwrap_err().contains("last row"));
    }

    #[test]
    fn rounding_to_six_decimals_is_still_a_pose() {
        let rounded = turned().map(|row| row.map(|v| (v * 1e6).round() / 1e6));
        assert!(rigid_pose(&rounded).is_ok());
    }
}
