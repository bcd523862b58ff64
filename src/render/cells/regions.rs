//! Visibility through the seed's convex regions and virtual interfaces: inside a convex region
//! every two boundary points see each other, and a segment passes to the next region only
//! through a portal, so walking region to region answers visibility without a shadow ray
//! through the whole scene's hierarchy.

use super::patches::Side;
use crate::geometry::{Intersector, Ray, Vec3};
use crate::scene::{Material, Scene};

/// The scene's primitives prepared once for the walk (each one's ray test), indexed as
/// `scene.primitives`; empty where the scene declares no regions. The walk tests every boundary
/// primitive of each region it passes, for every pair of sides a transfer links: preparing them
/// there repeated the same set-up for each pair and step.
pub struct RegionWalk {
    intersectors: Vec<Intersector>,
}

impl RegionWalk {
    pub fn new(scene: &Scene) -> RegionWalk {
        let intersectors = if scene.regions.is_empty() {
            Vec::new()
        } else {
            scene
                .primitives
                .iter()
                .map(|p| Intersector::new(&p.shape))
                .collect()
        };
        RegionWalk { intersectors }
    }
}

/// Whether the centres of two facing sides see each other, decided from the declared regions
/// (`walk`: the scene's primitives prepared for it); `None` when the regions cannot decide (a
/// side outside every region, or a walk that leaves the declared regions), and the caller casts
/// a ray instead.
pub fn visible(scene: &Scene, walk: &RegionWalk, a: &Side, b: &Side) -> Option<bool> {
    if scene.regions.is_empty() || walk.intersectors.len() != scene.primitives.len() {
        return None;
    }
    // The same end points as the ray cast it replaces, so both decide grazing cases alike.
    let from = a.center + a.normal * crate::geometry::surface_offset(a.center);
    let to = b.center + b.normal * crate::geometry::surface_offset(b.center);
    let segment = to - from;
    let length = segment.length();
    let direction = segment / length;
    // Start in the region of `a`'s primitive that lies on the side `a` faces.
    let mut region = entry_region(scene, a.primitive, a.normal, from)?;
    let mut came_through = a.primitive;
    for _ in 0..=scene.regions.len() {
        let members = &scene.regions[region as usize].primitives;
        if members.contains(&b.primitive) {
            // Convex: the segment stays inside until it reaches b's boundary.
            return Some(true);
        }
        // Leave the region through the boundary primitive the segment crosses first; a wall
        // crossed where it meets a portal (the same distance) blocks, as it does for a ray.
        let ray = Ray::new(from, direction);
        let is_virtual = |p: u32| {
            scene.materials[scene.primitives[p as usize].material as usize] == Material::Virtual
        };
        let (mut first_wall, mut portal) = (f64::INFINITY, None::<(f64, u32)>);
        for &p in members.iter().filter(|&&p| p != came_through) {
            // The BVH's own test (not the shape's), so both decide grazing cases alike.
            if let Some(t) =
                walk.intersectors[p as usize].distance(&ray, 0.0, length * (1.0 - 1e-9))
            {
                if !is_virtual(p) {
                    first_wall = first_wall.min(t);
                } else if portal.is_none_or(|(best, _)| t < best) {
                    portal = Some((t, p));
                }
            }
        }
        let crossed = match portal {
            // Two quads of one plane give the same crossing a few ulps apart: a near-tie is a tie.
            Some((t, p)) if t < first_wall - 1e-9 * length => p,
            _ if first_wall.is_finite() => return Some(false),
            // Neither: the segment ends inside this region short of b (numerically), or b is
            // not on its boundary after all; let a ray decide.
            _ => return None,
        };
        // Through the portal into the other region it bounds.
        region = *scene.primitive_regions[crossed as usize]
            .iter()
            .find(|&&r| r != region)?;
        came_through = crossed;
    }
    None
}

/// The region bounded by `primitive` on the side its patch normal `facing` points to.
fn entry_region(scene: &Scene, primitive: u32, facing: Vec3, point: Vec3) -> Option<u32> {
    scene.primitive_regions[primitive as usize]
        .iter()
        .copied()
        .find(|&r| {
            let members = &scene.regions[r as usize].primitives;
            // The region's interior is where the other boundary primitives' centres lie.
            members
                .iter()
                .filter(|&&p| p != primitive)
                .any(|&p| facing.dot(centre(&scene.primitives[p as usize].shape) - point) > 0.0)
        })
}

fn centre(shape: &crate::geometry::Shape) -> Vec3 {
    use crate::geometry::Shape;
    match *shape {
        Shape::Triangle { p0, e1, e2 } => p0 + (e1 + e2) / 3.0,
        Shape::Parallelogram { corner, u, v } => corner + 0.5 * (u + v),
        Shape::Sphere { center, .. } => center,
    }
}
