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
#[derive(Debug, Clone)]
enum Cut {
    /// A tensor grid of patches between the breaks (fractions of the edges, from 0 to 1) along
    /// u and along v; patch (a, b) is patch number `first + a n_v + b`, `n_u = breaks_u.len() - 1`.
    Grid {
        first: usize,
        breaks_u: Vec<f64>,
        breaks_v: Vec<f64>,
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
    /// The parallelograms graded toward contact lines, for `tprf check`.
    pub graded: Vec<Graded>,
}

/// How one parallelogram was cut where it meets other surfaces.
#[derive(Debug, Clone, PartialEq)]
pub struct Graded {
    pub primitive: usize,
    /// Lines where another surface's edge lies in its plane.
    pub contact_lines: usize,
    /// Patches of its graded grid, and of the uniform grid it replaced.
    pub patches: usize,
    pub uniform_patches: usize,
    /// Its narrowest strip, metres.
    pub finest_m: f64,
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
        graded: Vec::new(),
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
                let (contact_u, contact_v) = contact_lines(scene, index, corner, u, v);
                let (breaks_u, breaks_v) =
                    graded_grid(u.length(), v.length(), cell_size_m, &contact_u, &contact_v);
                if !contact_u.is_empty() || !contact_v.is_empty() {
                    let uniform = |l: f64| ((l / cell_size_m).ceil() as usize).max(1);
                    let finest = |breaks: &[f64], length: f64| {
                        breaks
                            .windows(2)
                            .map(|w| (w[1] - w[0]) * length)
                            .fold(f64::INFINITY, f64::min)
                    };
                    t.graded.push(Graded {
                        primitive: index,
                        contact_lines: contact_u.len() + contact_v.len(),
                        patches: (breaks_u.len() - 1) * (breaks_v.len() - 1),
                        uniform_patches: uniform(u.length()) * uniform(v.length()),
                        finest_m: finest(&breaks_u, u.length()).min(finest(&breaks_v, v.length())),
                    });
                }
                let normal = u.cross(v).normalize();
                let first = t.patch_sides.len();
                for a in 0..breaks_u.len() - 1 {
                    for b in 0..breaks_v.len() - 1 {
                        let du = u * (breaks_u[a + 1] - breaks_u[a]);
                        let dv = v * (breaks_v[b + 1] - breaks_v[b]);
                        let c0 = corner + u * breaks_u[a] + v * breaks_v[b];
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
                t.cuts.push(Cut::Grid {
                    first,
                    breaks_u,
                    breaks_v,
                });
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
        let cut = &self.cuts[primitive as usize];
        let patch_first: usize = match (cut, shape) {
            (
                Cut::Grid {
                    first,
                    breaks_u,
                    breaks_v,
                },
                Shape::Parallelogram { corner, u, v },
            ) => {
                let (s, t) = plane_coordinates(point - corner, u, v);
                first + interval_of(breaks_u, s) * (breaks_v.len() - 1) + interval_of(breaks_v, t)
            }
            (&Cut::Triangles { first, n }, Shape::Triangle { p0, e1, e2 }) => {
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

/// How much finer than the cell size patches get where another surface meets this one.
const CONTACT_REFINE: f64 = 8.0;
/// Graded patches of a primitive at most, as a multiple of its uniform grid's.
const GRADING_BUDGET: f64 = 2.0;
/// Beside a contact line a patch is at most this times its distance from the line (the strip
/// touching the line excepted): sizes double away from the line up to the cell size.
const CONTACT_GRADING: f64 = 1.0;

/// Breaks (fractions from 0 to 1) along an edge of `length` metres: steps of at most
/// `cell_size_m`, graded down toward each contact fraction in `contacts` to `cell_size_m /
/// refine`. Where two surfaces meet, light passes between points arbitrarily close to the
/// line in arbitrarily short paths, and a patch's single histogram dates all of them from its
/// centre: the first arrivals of every bounce through the corner come late by about the size of
/// the patches beside it, whatever the patches elsewhere. Grading there costs a few strips.
fn graded_breaks(length: f64, cell_size_m: f64, refine: f64, contacts: &[f64]) -> Vec<f64> {
    let uniform = ((length / cell_size_m).ceil() as usize).max(1);
    if contacts.is_empty() || !(length > 0.0) {
        return (0..=uniform).map(|i| i as f64 / uniform as f64).collect();
    }
    let finest = cell_size_m / refine;
    // Largest step allowed at fraction x, in metres.
    let size_at = |x: f64| {
        let d = contacts
            .iter()
            .map(|&c| (x - c).abs() * length)
            .fold(f64::INFINITY, f64::min);
        (CONTACT_GRADING * d).clamp(finest, cell_size_m)
    };
    let mut breaks = vec![0.0];
    let mut x = 0.0;
    while x < 1.0 {
        // The step must not exceed the allowed size anywhere along it; the allowed size falls
        // at most as fast as the distance to a contact, so it is enough that the step fits the
        // size allowed at its far end: the largest such step, by bisection.
        let (mut lo, mut hi) = (finest / length, size_at(x) / length);
        if hi * length > finest && hi > size_at((x + hi).min(1.0)) / length {
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if mid <= size_at((x + mid).min(1.0)) / length {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            hi = lo;
        }
        let mut step = hi;
        // Land on a contact exactly rather than straddle it.
        if let Some(&c) = contacts
            .iter()
            .find(|&&c| c > x + 1e-9 && c < x + step - 1e-9)
        {
            step = c - x;
        }
        x = if x + step > 1.0 - 0.25 * finest / length {
            1.0
        } else {
            x + step
        };
        breaks.push(x);
    }
    breaks
}

/// Breaks along u and v for a parallelogram with these edge lengths: graded toward its contact
/// lines as finely as `CONTACT_REFINE` allows while the patches stay within
/// `GRADING_BUDGET` times the uniform grid's count, coarser grading otherwise (a closed box at a
/// coarse cell size would otherwise grow several times over at its edges alone).
fn graded_grid(
    length_u: f64,
    length_v: f64,
    cell_size_m: f64,
    contact_u: &[f64],
    contact_v: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let uniform = |l: f64| ((l / cell_size_m).ceil() as usize).max(1);
    let budget = GRADING_BUDGET * (uniform(length_u) * uniform(length_v)) as f64;
    let mut refine = CONTACT_REFINE;
    loop {
        let u = graded_breaks(length_u, cell_size_m, refine, contact_u);
        let v = graded_breaks(length_v, cell_size_m, refine, contact_v);
        if refine <= 1.0 || ((u.len() - 1) * (v.len() - 1)) as f64 <= budget {
            return (u, v);
        }
        refine *= 0.5;
    }
}

/// Index of the interval of `breaks` holding `x` (clamped into the first and last).
fn interval_of(breaks: &[f64], x: f64) -> usize {
    let n = breaks.len() - 1;
    breaks[1..n].partition_point(|&b| b <= x).min(n - 1)
}

/// Lines of parallelogram `index` (corner, u, v) where an edge of another primitive lies in its
/// plane along one of its axes: fractions along u (lines of constant u) and along v.
fn contact_lines(
    scene: &Scene,
    index: usize,
    corner: Vec3,
    u: Vec3,
    v: Vec3,
) -> (Vec<f64>, Vec<f64>) {
    let normal = u.cross(v).normalize();
    let size = u.length().max(v.length());
    let tolerance = 1e-6 * size;
    let (mut along_u, mut along_v) = (Vec::new(), Vec::new());
    for (other, p) in scene.primitives.iter().enumerate() {
        if other == index {
            continue;
        }
        let edges: Vec<(Vec3, Vec3)> = match p.shape {
            Shape::Parallelogram {
                corner: c,
                u: a,
                v: b,
            } => {
                vec![
                    (c, c + a),
                    (c + a, c + a + b),
                    (c + a + b, c + b),
                    (c + b, c),
                ]
            }
            Shape::Triangle { p0, e1, e2 } => {
                vec![(p0, p0 + e1), (p0 + e1, p0 + e2), (p0 + e2, p0)]
            }
            Shape::Sphere { .. } => continue,
        };
        // A coplanar neighbour continues the surface: no corner there.
        let other_normal = match p.shape {
            Shape::Parallelogram { u: a, v: b, .. } => a.cross(b),
            Shape::Triangle { e1, e2, .. } => e1.cross(e2),
            Shape::Sphere { .. } => continue,
        };
        if other_normal.normalize().cross(normal).length() < 1e-6 {
            continue;
        }
        for (a, b) in edges {
            if normal.dot(a - corner).abs() > tolerance || normal.dot(b - corner).abs() > tolerance
            {
                continue;
            }
            let (sa, ta) = plane_coordinates(a - corner, u, v);
            let (sb, tb) = plane_coordinates(b - corner, u, v);
            // The edge must overlap the parallelogram, not just its plane.
            let overlaps = |lo: f64, hi: f64| lo.min(hi) < 1.0 && lo.max(hi) > 0.0;
            if (sa - sb).abs() * u.length() <= tolerance
                && (-1e-9..=1.0 + 1e-9).contains(&sa)
                && overlaps(ta, tb)
            {
                along_u.push(sa.clamp(0.0, 1.0));
            } else if (ta - tb).abs() * v.length() <= tolerance
                && (-1e-9..=1.0 + 1e-9).contains(&ta)
                && overlaps(sa, sb)
            {
                along_v.push(ta.clamp(0.0, 1.0));
            }
        }
    }
    for list in [&mut along_u, &mut along_v] {
        list.sort_by(f64::total_cmp);
        list.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    }
    (along_u, along_v)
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
    fn graded_breaks_refine_toward_a_contact_and_nowhere_else() {
        // A 2 m edge, 0.25 m cells, another surface meeting it at its far end.
        let breaks = graded_breaks(2.0, 0.25, CONTACT_REFINE, &[1.0]);
        assert_eq!((breaks[0], *breaks.last().unwrap()), (0.0, 1.0));
        let steps: Vec<f64> = breaks.windows(2).map(|w| (w[1] - w[0]) * 2.0).collect();
        assert!(
            steps.iter().all(|&s| s > 0.0 && s <= 0.25 + 1e-12),
            "{steps:?}"
        );
        // The strip at the contact is the finest allowed, and each step is at most its
        // distance from the contact (sizes double away from it).
        let last = *steps.last().unwrap();
        assert!((last - 0.25 / CONTACT_REFINE).abs() < 1e-12, "{steps:?}");
        for (k, w) in breaks.windows(2).enumerate() {
            let distance = (1.0 - w[1]) * 2.0;
            if distance > 0.0 {
                assert!(steps[k] <= CONTACT_GRADING * distance.max(0.25 / CONTACT_REFINE) + 1e-12);
            }
        }
        // Far from the contact the cells are the uniform size, and few strips were added.
        assert!((steps[0] - 0.25).abs() < 1e-12);
        assert!(steps.len() <= 8 + 4, "{}", steps.len());
        // Without a contact: the uniform grid.
        assert_eq!(graded_breaks(2.0, 0.25, CONTACT_REFINE, &[]).len(), 9);
        // A contact inside the edge lands on a break.
        let inner = graded_breaks(2.0, 0.25, CONTACT_REFINE, &[0.3]);
        assert!(inner.iter().any(|&b| (b - 0.3).abs() < 1e-12), "{inner:?}");
        assert!(inner.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn grading_stays_within_its_budget() {
        // A 2 m wall with contacts on all four edges at 0.5 m cells: full grading would be
        // 10 x 10 patches against 4 x 4; the budget keeps it within twice the uniform count.
        let (u, v) = graded_grid(2.0, 2.0, 0.5, &[0.0, 1.0], &[0.0, 1.0]);
        let count = (u.len() - 1) * (v.len() - 1);
        assert!(count as f64 <= GRADING_BUDGET * 16.0, "{count}");
        // One contact edge (a floor against a wall): the full grading fits, 7 x 4.
        let (u, v) = graded_grid(2.0, 2.0, 0.5, &[1.0], &[]);
        assert_eq!(((u.len() - 1), (v.len() - 1)), (7, 4), "{u:?}");
        // At a fine cell size the full grading fits.
        let (u, _) = graded_grid(2.0, 2.0, 0.125, &[0.0, 1.0], &[0.0, 1.0]);
        assert!((u[1] - 0.125 / CONTACT_REFINE / 2.0).abs() < 1e-12, "{u:?}");
    }

    #[test]
    fn interval_lookup_matches_the_breaks() {
        let breaks = [0.0, 0.1, 0.5, 1.0];
        assert_eq!(interval_of(&breaks, -0.1), 0);
        assert_eq!(interval_of(&breaks, 0.05), 0);
        assert_eq!(interval_of(&breaks, 0.1), 1);
        assert_eq!(interval_of(&breaks, 0.7), 2);
        assert_eq!(interval_of(&breaks, 1.2), 2);
    }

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
