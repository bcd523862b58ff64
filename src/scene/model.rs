//! The scene as the solvers see it: resolved materials, world-space primitives, lights and the eye.

use crate::geometry::{Bvh, Hit, Primitive, Ray, Vec3};
use crate::tprf::{PixelLayout, Quantity, TimeAxis};

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Material {
    Lambertian {
        albedo: f64,
    },
    Mirror {
        reflectance: f64,
    },
    Absorber,
    /// The seed's transparent virtual interface (K = delta): rays pass through unchanged.
    Virtual,
}

impl Material {
    /// Largest fraction of incident energy this material sends on.
    pub fn max_reflectance(&self) -> f64 {
        match *self {
            Material::Lambertian { albedo } => albedo,
            Material::Mirror { reflectance } => reflectance,
            Material::Absorber => 0.0,
            Material::Virtual => 1.0,
        }
    }
}

/// When the light emits, relative to t = 0; exact per-bin weights come from its distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Emission {
    Impulse { delay_s: f64 },
    Rect { start_s: f64, width_s: f64 },
    Gaussian { center_s: f64, fwhm_s: f64 },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    /// Radiant intensity in J/sr, the same in every direction.
    Point {
        position: Vec3,
        intensity_j_per_sr: f64,
        emission: Emission,
    },
    /// Intensity `intensity_j_per_sr` inside the cone `direction . w >= cos_divergence`, zero outside.
    Laser {
        position: Vec3,
        direction: Vec3,
        cos_divergence: f64,
        intensity_j_per_sr: f64,
        emission: Emission,
    },
    /// One-sided Lambertian emitter on the parallelogram `primitive` of the world.
    Area {
        primitive: u32,
        corner: Vec3,
        u: Vec3,
        v: Vec3,
        normal: Vec3,
        area_m2: f64,
        radiance: f64,
        emission: Emission,
    },
}

impl Light {
    pub fn emission(&self) -> Emission {
        match *self {
            Light::Point { emission, .. }
            | Light::Laser { emission, .. }
            | Light::Area { emission, .. } => emission,
        }
    }

    /// Total energy of the pulse, joules.
    pub fn energy_j(&self) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Light::Point {
                intensity_j_per_sr, ..
            } => 4.0 * PI * intensity_j_per_sr,
            Light::Laser {
                cos_divergence,
                intensity_j_per_sr,
                ..
            } => 2.0 * PI * (1.0 - cos_divergence) * intensity_j_per_sr,
            Light::Area {
                area_m2, radiance, ..
            } => PI * area_m2 * radiance,
        }
    }
}

/// A pixel or zone: a rectangle on the tangent plane one unit in front of the eye
/// (`u` to the right, `v` up), or a cone around the look direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Region {
    Rect { u0: f64, u1: f64, v0: f64, v1: f64 },
    Cone { half_angle_rad: f64 },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Response {
    /// Cosine-weighted irradiance on a surface facing the look direction.
    Flat,
    /// Irradiance on a small sphere: every direction counts equally.
    Isotropic,
    /// Mean radiance over the pixel: over film area for rectangles (as rendering pixels are
    /// defined), over solid angle for cones.
    Radiance,
}

impl Response {
    pub fn quantity(&self) -> Quantity {
        match self {
            Response::Flat => Quantity::RadiantExposure,
            Response::Isotropic => Quantity::Fluence,
            Response::Radiance => Quantity::Radiance,
        }
    }
}

/// The sensor point of the seed ("eye position E, direction n"): a pinhole with pixels or zones.
#[derive(Debug, Clone, PartialEq)]
pub struct Eye {
    pub position: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub regions: Vec<Region>,
    pub layout: PixelLayout,
    pub response: Response,
    pub axis: TimeAxis,
}

/// Defaults the scene file may set for a render; the command line overrides them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderDefaults {
    pub samples: u64,
    pub max_bounces: usize,
    pub seed: u64,
}

/// A convex region of empty space bounded by primitives (some of them virtual portals): any two
/// points on its boundary see each other unless a primitive of the same region is in between,
/// which convexity rules out.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexRegion {
    pub name: String,
    pub primitives: Vec<u32>,
}

/// A validated, resolved scene.
#[derive(Debug, Clone)]
pub struct Scene {
    pub description: String,
    pub materials: Vec<Material>,
    pub material_names: Vec<String>,
    pub primitives: Vec<Primitive>,
    pub lights: Vec<Light>,
    pub eye: Eye,
    pub defaults: RenderDefaults,
    /// SHA-256 of the scene file and every mesh it loads, hex, for provenance in outputs.
    pub sha256: String,
    /// Declared convex regions, and for each primitive the regions it bounds.
    pub regions: Vec<ConvexRegion>,
    pub primitive_regions: Vec<Vec<u32>>,
    /// Things the loader accepted but a user should know (skipped degenerate mesh triangles, ...).
    pub warnings: Vec<String>,
    /// Hierarchy over the primitives rays can hit (virtual interfaces are transparent and left out).
    pub bvh: Bvh,
}

impl Scene {
    pub fn closest_hit(&self, ray: &Ray, t_max: f64) -> Option<Hit> {
        self.bvh.closest(&self.primitives, ray, 0.0, t_max)
    }

    pub fn occluded(&self, ray: &Ray, t_max: f64) -> bool {
        self.bvh.occluded(ray, 0.0, t_max)
    }

    pub fn material_of(&self, primitive: u32) -> Material {
        self.materials[self.primitives[primitive as usize].material as usize]
    }

    /// Largest reflectance of any surface: bounds how fast bounce layers can shrink.
    pub fn max_reflectance(&self) -> f64 {
        self.primitives
            .iter()
            .map(|p| self.materials[p.material as usize])
            .filter(|m| *m != Material::Virtual)
            .map(|m| m.max_reflectance())
            .fold(0.0, f64::max)
    }

    /// Earliest moment any light emits, as optical path length (metres); 0 without lights.
    /// A path longer than the window's end minus this cannot arrive inside the window.
    pub fn earliest_emission_m(&self) -> f64 {
        let earliest_s = self
            .lights
            .iter()
            .map(|l| l.emission().support_s().0)
            .fold(f64::INFINITY, f64::min);
        if earliest_s.is_finite() {
            crate::units::path_m_from_s(earliest_s)
        } else {
            0.0
        }
    }

    pub fn total_emitted_j(&self) -> f64 {
        self.lights.iter().map(Light::energy_j).sum()
    }
}
