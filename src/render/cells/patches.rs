//! Tessellating the world's interfaces into patches, each with two sides (front and back), the
//! unit the deterministic solver stores flux histograms on.

use crate::geometry::{Shape, Vec3};
use crate::render::RenderError;
use crate::scene::{Light, Material, Scene};

/// One side of a planar patch: where flux arrives and leaves, facing `normal`.
#[derive(Debug, Clone)]
pub struct Side {
    pub center: Vec3,
    pub normal: Vec3,
    pub area: f64,
    pub polygon: [Vec3; 4],
    pub vertex_count: usize,
    /// Spanning edges of the patch, for the spread of delays across it.
    pub edge_a: Vec3,
    pub edge_b: Vec3,
    pub albedo: f64,
    /// Radiance emitted by this side (an area light's front), J m^-2 sr^-1 per pulse.
    pub emitted_radiance: f64,
    /// The primitive this patch was cut from.
    pub primitive: u32,
}

impl Side {
    pub fn polygon(&self) -> &[Vec3] {
        &self.polygon[..self.vertex_count]
    }

    /// Half the largest extent: every point of the patch is within this of the centre.
    pub fn radius(&self) -> f64 {
        self.polygon()
            .iter()
            .map(|p| (*p - self.center).length())
            .fold(0.0, f64::max)
    }
}

/// How one primitive was cut, to find the side an eye ray hits.
#[derive(Debug, Clone, Copy)]
enum Cut {
    /// `n_u x n_v` patches; patch (a, b) is patch number `first + a n_v + b`.
    Grid {
        first: usize,
        n_u: usize,
        n_v: usize,
    },
    /// `n^2` sub-triangles in the order `triangle_index` gives.
    Triangles { first: usize, n: usize },
    /// Not tessellated (virtual interfaces).
    None,
}

pub struct Tessellation {
    pub sides: Vec<Side>,
    cuts: Vec<Cut>,
    /// For each patch, the index of its front side (the back side follows), or `CULLED`.
    patch_sides: Vec<u32>,
    /// Patches left out because no path through them can arrive inside the window.
    pub culled_patches: usize,
}

const CULLED: u32 = u32::MAX;

/// What limits which patches matter: a path light -> ... -> x -> ... -> eye is at least
/// |light - x| + |x - eye| long, so a patch for which that lower bound exceeds the window's
/// budget can carry no light that arrives in time (the ellipsoid of the issue).
pub struct Reach {
    /// Light positions (or emitter centres) with the radius of what they cover.
    pub sources: Vec<(Vec3, f64)>,
    pub eye: Vec3,
    pub budget_m: f64,
}

impl Reach {
    fn admits(&self, center: Vec3, radius: f64) -> bool {
        let to_eye = ((center - self.eye).length() - radius).max(0.0);
        self.sources
            .iter()
            .any(|&(s, r)| ((center - s).length() - radius - r).max(0.0) + to_eye <= self.budget_m)
    }
}

/// Check the scene is one the cells method can solve, and say exactly what it cannot.
pub fn check_supported(scene: &Scene) -> Result<(), RenderError> {
    for (i, p) in scene.primitives.iter().enumerate() {
        let material = scene.materials[p.material as usize];
        if let Material::Mirror { .. } = material {
            return Err(RenderError::Unsupported(format!(
                "the cells method handles Lambertian, absorbing and virtual surfaces; material `{}` is a mirror (use --method path)",
                scene.material_names[p.material as usize]
            )));
        }
        if let Shape::Sphere { .. } = p.shape {
            return Err(RenderError::Unsupported(format!(
                "the cells method needs flat interfaces; primitive {i} is a sphere (tessellate it as a mesh, or use --method path)"
            )));
        }
    }
    for light in &scene.lights {
        match light.emission() {
            crate::scene::Emission::Impulse { .. } => {}
            _ => {
                return Err(RenderError::Unsupported(
                    "the cells method supports impulse emission (with a delay) only; use --method path for rect or gaussian pulses".to_string(),
                ));
            }
        }
    }
    let mut area_delays = scene
        .lights
        .iter()
        .filter(|l| matches!(l, Light::Area { .. }))
        .map(|l| l.emission().support_s().0);
    if let Some(first) = area_delays.next() {
        if area_delays.any(|d| d != first) {
            return Err(RenderError::Unsupported(
                "the cells method needs every area light to emit at the same time; use --method path for staggered area lights"
                    .to_string(),
            ));
        }
    }
    Ok(())
}

/// Cut every non-virtual primitive into patches no longer than `cell_size_m` along an edge.
pub fn tessellate(scene: &Scene, cell_size_m: f64, reach: &Reach) -> Tessellation {
    let mut t = Tessellation {
        sides: Vec::new(),
        cuts: Vec::with_capacity(scene.primitives.len()),
        patch_sides: Vec::new(),
        culled_patches: 0,
    };
    for (index, p) in scene.primitives.iter().enumerate() {
        let albedo = match scene.materials[p.material as usize] {
            Material::Lambertian { albedo } => albedo,
            Material::Absorber => 0.0,
            Material::Virtual => {
                t.cuts.push(Cut::None);
                continue;
            }
            Material::Mirror { .. } => 0.0,
        };
        let radiance = p
            .emitter
            .and_then(|l| match scene.lights[l as usize] {
                Light::Area {
                    radiance,
                    primitive,
                    ..
                } if primitive as usize == index => Some(radiance),
                _ => None,
            })
            .unwrap_or(0.0);
        match p.shape {
            Shape::Parallelogram { corner, u, v } => {
                let n_u = ((u.length() / cell_size_m).ceil() as usize).max(1);
                let n_v = ((v.length() / cell_size_m).ceil() as usize).max(1);
                t.cuts.push(Cut::Grid {
                    first: t.patch_sides.len(),
                    n_u,
                    n_v,
                });
                let (du, dv) = (u / n_u as f64, v / n_v as f64);
                let normal = u.cross(v).normalize();
                for a in 0..n_u {
                    for b in 0..n_v {
                        let c0 = corner + du * a as f64 + dv * b as f64;
                        let polygon = [c0, c0 + du, c0 + du + dv, c0 + dv];
                        t.add_patch(
                            reach,
                            polygon,
                            4,
                            du,
                            dv,
                            normal,
                            albedo,
                            radiance,
                            index as u32,
                        );
                    }
                }
            }
            Shape::Triangle { p0, e1, e2 } => {
                let longest = e1.length().max(e2.length()).max((e2 - e1).length());
                let n = ((longest / cell_size_m).ceil() as usize).max(1);
                t.cuts.push(Cut::Triangles {
                    first: t.patch_sides.len(),
                    n,
                });
                let (a, b) = (e1 / n as f64, e2 / n as f64);
                let normal = e1.cross(e2).normalize();
                for i in 0..n {
                    for j in 0..n - i {
                        let base = p0 + a * i as f64 + b * j as f64;
                        let lower = [base, base + a, base + b, Vec3::ZERO];
                        t.add_patch(
                            reach,
                            lower,
                            3,
                            a,
                            b,
                            normal,
                            albedo,
                            radiance,
                            index as u32,
                        );
                        if i + j + 1 < n {
                            let upper = [base + a, base + a + b, base + b, Vec3::ZERO];
                            t.add_patch(
                                reach,
                                upper,
                                3,
                                a,
                                b,
                                normal,
                                albedo,
                                radiance,
                                index as u32,
                            );
                        }
                    }
                }
            }
            Shape::Sphere { .. } => t.cuts.push(Cut::None),
        }
    }
    t
}

impl Tessellation {
    #[allow(clippy::too_many_arguments)]
    fn add_patch(
        &mut self,
        reach: &Reach,
        polygon: [Vec3; 4],
        count: usize,
        a: Vec3,
        b: Vec3,
        normal: Vec3,
        albedo: f64,
        radiance: f64,
        primitive: u32,
    ) {
        let center = polygon[..count].iter().copied().sum::<Vec3>() / count as f64;
        let area = if count == 4 {
            a.cross(b).length()
        } else {
            0.5 * a.cross(b).length()
        };
        let radius = polygon[..count]
            .iter()
            .map(|p| (*p - center).length())
            .fold(0.0, f64::max);
        // Emitters stay: their own light may reach the eye directly.
        if radiance <= 0.0 && !reach.admits(center, radius) {
            self.patch_sides.push(CULLED);
            self.culled_patches += 1;
            return;
        }
        self.patch_sides.push(self.sides.len() as u32);
        for (facing, emitted) in [(normal, radiance), (-normal, 0.0)] {
            self.sides.push(Side {
                center,
                normal: facing,
                area,
                polygon,
                vertex_count: count,
                edge_a: a,
                edge_b: b,
                albedo,
                emitted_radiance: emitted,
                primitive,
            });
        }
    }
}

impl Tessellation {
    /// The side of primitive `primitive` containing `point` and facing `towards` (a direction
    /// from the point back to the viewer).
    pub fn side_at(
        &self,
        scene: &Scene,
        primitive: u32,
        point: Vec3,
        towards: Vec3,
    ) -> Option<usize> {
        let shape = scene.primitives[primitive as usize].shape;
        let cut = self.cuts[primitive as usize];
        let patch_first: usize = match (cut, shape) {
            (Cut::Grid { first, n_u, n_v }, Shape::Parallelogram { corner, u, v }) => {
                let (s, t) = plane_coordinates(point - corner, u, v);
                let a = ((s * n_u as f64).floor().max(0.0) as usize).min(n_u - 1);
                let b = ((t * n_v as f64).floor().max(0.0) as usize).min(n_v - 1);
                first + a * n_v + b
            }
            (Cut::Triangles { first, n }, Shape::Triangle { p0, e1, e2 }) => {
                let (s, t) = plane_coordinates(point - p0, e1, e2);
                first + triangle_index(s * n as f64, t * n as f64, n)
            }
            _ => return None,
        };
        let side = *self.patch_sides.get(patch_first)?;
        if side == CULLED {
            return None;
        }
        let front = side as usize;
        Some(if self.sides[front].normal.dot(towards) >= 0.0 {
            front
        } else {
            front + 1
        })
    }
}

/// Coordinates (s, t) of `d` in the (possibly non-orthogonal) basis u, v of its plane.
fn plane_coordinates(d: Vec3, u: Vec3, v: Vec3) -> (f64, f64) {
    let (uu, uv, vv) = (u.dot(u), u.dot(v), v.dot(v));
    let (du, dv) = (d.dot(u), d.dot(v));
    let det = uu * vv - uv * uv;
    ((du * vv - dv * uv) / det, (dv * uu - du * uv) / det)
}

/// Index of the sub-triangle holding grid coordinates (x, y), x, y >= 0, x + y <= n, in the
/// order `tessellate` emits them: for each i, for each j < n - i, the lower triangle (i, j) and,
/// when i + j + 1 < n, the upper one.
fn triangle_index(x: f64, y: f64, n: usize) -> usize {
    let i = (x.floor().max(0.0) as usize).min(n - 1);
    let j = (y.floor().max(0.0) as usize).min(n - 1 - i);
    let upper = (x - i as f64) + (y - j as f64) > 1.0 && i + j + 1 < n;
    // Triangles before column i: sum over i' < i of (n - i') lower + (n - i' - 1) upper.
    let before: usize = (0..i).map(|k| 2 * (n - k) - 1).sum();
    before + 2 * j + upper as usize
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_indices_cover_every_sub_triangle_once() {
        let n = 5;
        let mut seen = vec![0; n * n];
        for i in 0..n {
            for j in 0..n - i {
                seen[triangle_index(i as f64 + 0.2, j as f64 + 0.2, n)] += 1;
                if i + j + 1 < n {
                    seen[triangle_index(i as f64 + 0.8, j as f64 + 0.7, n)] += 1;
                }
            }
        }
        assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
    }
}
