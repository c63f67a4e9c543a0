//! Terrain: named materials (μ, f_r), presets with sources, and regions (patches) that override
//! the base material inside a rectangle or polygon of the ground plane.

use serde::Serialize;

/// A ground material.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Material {
    /// Name (a preset name or `custom`).
    pub name: String,
    /// μ: lateral Coulomb friction coefficient [-].
    pub mu: f64,
    /// f_r: rolling-resistance coefficient [-].
    pub f_r: f64,
}

/// Largest rolling-resistance coefficient f_r of a terrain, region or raster cell: a
/// resistance as large as the wheel's load. Real grounds are below about 0.3 (Wong's tables:
/// loose sand); a larger value is most likely a percentage or a μ.
pub const MAX_F_R: f64 = 1.0;

/// Terrain presets. μ is the Coulomb coefficient of a rubber wheel sliding sideways, f_r the
/// rolling-resistance coefficient of a small pneumatic/solid robot wheel. Representative values
/// inside the ranges tabulated by J. Y. Wong, *Theory of Ground Vehicles* (4th ed., Wiley 2008,
/// tables of peak/sliding road adhesion and rolling resistance) and T. D. Gillespie,
/// *Fundamentals of Vehicle Dynamics* (SAE 1992, ch. 10 rolling resistance), rounded; skid-steer
/// specific figures for μ on asphalt/grass/gravel agree with the lateral-friction measurements
/// reported by Kozłowski & Pazderski (2004) and Yi et al. (2009), cited by the paper.
pub const PRESETS: &[(&str, f64, f64)] = &[
    // name, mu, f_r
    ("asphalt", 0.8, 0.015),
    ("wet", 0.5, 0.015),
    ("gravel", 0.6, 0.04),
    ("grass", 0.45, 0.07),
    ("snow", 0.25, 0.05),
    ("ice", 0.08, 0.01),
];

impl Material {
    /// The preset of that name, if any (`asphalt`, `wet`, `gravel`, `grass`, `snow`, `ice`;
    /// `wet-asphalt` is accepted for `wet`).
    pub fn preset(name: &str) -> Option<Material> {
        let key = if name == "wet-asphalt" || name == "wet_asphalt" {
            "wet"
        } else {
            name
        };
        PRESETS
            .iter()
            .find(|(n, _, _)| *n == key)
            .map(|&(n, mu, f_r)| Material {
                name: n.to_string(),
                mu,
                f_r,
            })
    }

    /// Names of all presets.
    pub fn preset_names() -> Vec<&'static str> {
        PRESETS.iter().map(|(n, _, _)| *n).collect()
    }
}

/// Shape of a terrain region in the world ground plane [m].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum RegionShape {
    /// Axis-aligned rectangle.
    Rect {
        /// Lower x bound [m].
        x_min_m: f64,
        /// Upper x bound [m].
        x_max_m: f64,
        /// Lower y bound [m].
        y_min_m: f64,
        /// Upper y bound [m].
        y_max_m: f64,
    },
    /// Simple polygon, vertices in order (either orientation) [m].
    Polygon {
        /// Vertices (x, y) [m].
        vertices_m: Vec<[f64; 2]>,
    },
}

impl RegionShape {
    /// True if the ground point (x, y) lies inside the shape (boundary counts as inside for
    /// rectangles; even-odd rule for polygons).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        match self {
            RegionShape::Rect {
                x_min_m,
                x_max_m,
                y_min_m,
                y_max_m,
            } => x >= *x_min_m && x <= *x_max_m && y >= *y_min_m && y <= *y_max_m,
            RegionShape::Polygon { vertices_m } => {
                let n = vertices_m.len();
                let mut inside = false;
                let mut j = n.wrapping_sub(1);
                for i in 0..n {
                    let [xi, yi] = vertices_m[i];
                    let [xj, yj] = vertices_m[j];
                    if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
                        inside = !inside;
                    }
                    j = i;
                }
                inside
            }
        }
    }
}

/// A patch of ground with its own material.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Region {
    /// Where it is.
    pub shape: RegionShape,
    /// What it is made of.
    pub material: Material,
}

/// The ground: a base material and regions; a later region overrides an earlier one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TerrainMap {
    /// Material everywhere outside the regions.
    pub base: Material,
    /// Patches, in priority order (last wins).
    pub regions: Vec<Region>,
    /// The ground plane's slope (issue 17; [`crate::Slope::FLAT`]: level). The physics plant
    /// tilts gravity by it, in the plane's frame.
    pub slope: crate::Slope,
    /// The ground's shape in the plane's frame (issue 17; [`crate::Ground::Plane`]: the plane
    /// z = 0). Only the physics plant sees it.
    #[serde(skip_serializing_if = "crate::Ground::is_plane")]
    pub ground: crate::Ground,
    /// A raster of μ (and f_r) that replaces the base material where it lies (regions still
    /// override it); `None`: no raster.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction_raster: Option<crate::FrictionRaster>,
}

impl TerrainMap {
    /// A uniform terrain.
    pub fn uniform(base: Material) -> Self {
        Self {
            base,
            regions: Vec::new(),
            slope: crate::Slope::FLAT,
            ground: crate::Ground::Plane,
            friction_raster: None,
        }
    }

    /// (μ, f_r) under the ground point (x, y): the last region that contains it, else the
    /// friction raster where it lies, else the base material. Without a raster this is
    /// [`Self::material_at`]'s μ and f_r.
    pub fn friction_at(&self, x: f64, y: f64) -> (f64, f64) {
        if let Some(r) = self.regions.iter().rev().find(|r| r.shape.contains(x, y)) {
            return (r.material.mu, r.material.f_r);
        }
        if let Some(v) = self
            .friction_raster
            .as_ref()
            .and_then(|fr| fr.at(x, y, self.base.f_r))
        {
            return v;
        }
        (self.base.mu, self.base.f_r)
    }

    /// Material under the ground point (x, y) [m].
    pub fn material_at(&self, x: f64, y: f64) -> &Material {
        self.regions
            .iter()
            .rev()
            .find(|r| r.shape.contains(x, y))
            .map(|r| &r.material)
            .unwrap_or(&self.base)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_exist_and_regions_override() {
        for n in ["asphalt", "wet", "gravel", "grass", "snow", "ice"] {
            assert!(Material::preset(n).is_some(), "{n}");
        }
        let ice = Material::preset("ice").expect("ice");
        let map = TerrainMap {
            base: Material::preset("asphalt").expect("asphalt"),
            regions: vec![Region {
                shape: RegionShape::Rect {
                    x_min_m: 1.0,
                    x_max_m: 2.0,
                    y_min_m: -5.0,
                    y_max_m: 5.0,
                },
                material: ice.clone(),
            }],
            slope: crate::Slope::FLAT,
            ground: crate::Ground::Plane,
            friction_raster: None,
        };
        assert_eq!(map.material_at(1.5, 0.0).name, "ice");
        assert_eq!(map.material_at(0.5, 0.0).name, "asphalt");
        let tri = RegionShape::Polygon {
            vertices_m: vec![[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]],
        };
        assert!(tri.contains(0.5, 0.5));
        assert!(!tri.contains(1.5, 1.5));
    }
}
