//! How a frame looks, apart from the geometry: the light, the sky, fog and the sea, the
//! materials' rules, and which view of the terrain the terrain pass shows.

use glam::Vec3;
use strata_core::material::MaterialRules;

/// What the terrain pass shows: the landscape, or one of its inputs for looking at the mesh.
/// The discriminants are shared with WGSL.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u32)]
pub enum TerrainView {
    #[default]
    Shaded = 0,
    /// The (texture-bent) normal as a colour.
    Normals = 1,
    /// The strongest material at each pixel, flat coloured.
    Materials = 2,
}

impl TerrainView {
    pub const ALL: [TerrainView; 3] = [Self::Shaded, Self::Normals, Self::Materials];

    pub fn name(self) -> &'static str {
        match self {
            Self::Shaded => "shaded",
            Self::Normals => "normals",
            Self::Materials => "materials",
        }
    }
}

/// How the frame looks: light, sky, fog, sea and the materials' rules.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    pub sun_dir: Vec3,
    pub sky_zenith: Vec3,
    pub sky_horizon: Vec3,
    pub fog_start: f32,
    pub fog_end: f32,
    /// Leave out chunks wholly beyond the fog's end: they would be drawn in the sky's colour.
    pub cull_fogged: bool,
    /// The sea's surface (world height); `None`: no sea.
    pub sea_level: Option<f32>,
    pub materials: MaterialRules,
    pub view: TerrainView,
    /// Textured shading; off, each material's plain colours (a slow GPU's last resort).
    pub textured: bool,
    pub chunk_borders: bool,
    /// Seconds the waves have moved (a host advances it; fixed for a still frame).
    pub time: f32,
}

/// The sea level of the default terrain: low ground becomes bays, lakes and beaches.
pub const SEA_LEVEL: f32 = 0.0;

impl Default for Look {
    fn default() -> Self {
        Self {
            sun_dir: Vec3::new(0.62, 0.42, -0.66).normalize(),
            sky_zenith: Vec3::new(0.16, 0.34, 0.72),
            sky_horizon: Vec3::new(0.66, 0.76, 0.88),
            fog_start: 120.0,
            fog_end: 260.0,
            cull_fogged: true,
            sea_level: Some(SEA_LEVEL),
            materials: MaterialRules::default(),
            view: TerrainView::Shaded,
            textured: true,
            chunk_borders: false,
            time: 0.0,
        }
    }
}

impl Look {
    /// The sun's direction from its compass bearing (degrees clockwise from north, −z) and its
    /// elevation above the horizon (degrees).
    pub fn sun_from(bearing: f32, elevation: f32) -> Vec3 {
        let (b, e) = (bearing.to_radians(), elevation.to_radians());
        Vec3::new(b.sin() * e.cos(), e.sin(), -b.cos() * e.cos())
    }

    /// The sun's bearing and elevation in degrees (the inverse of [`sun_from`](Self::sun_from)).
    pub fn sun_angles(&self) -> (f32, f32) {
        let d = self.sun_dir.normalize_or(Vec3::Y);
        (d.x.atan2(-d.z).to_degrees().rem_euclid(360.0), d.y.clamp(-1.0, 1.0).asin().to_degrees())
    }
}
