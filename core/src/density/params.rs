//! Density: the terrain parameters, the analytic presets, and the CPU reference of
//! `shaders/density.wgsl`. Positive density is solid, negative is air, the surface is zero.

pub use super::bounds::ColumnBounds;
use super::noise::{Lattice3, fbm2, fbm3, perlin3};
pub use super::spec::parse_seed;
use crate::material::{Material, with_material};
use crate::world::chunk::{CHUNK_SAMPLES, ChunkBuild, SAMPLES_PER_CHUNK, on_seam_lattice, sample_index};
use crate::world::ring::MAX_COARSE_LEVELS;
use glam::{IVec3, Vec2, Vec3};

/// Which density function a [`DensityParams`] describes. The discriminants are shared with WGSL.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum DensityKind {
    Terrain = 0,
    Sphere = 1,
    Torus = 2,
    Gyroid = 3,
    Plane = 4,
}

impl DensityKind {
    pub const ALL: [DensityKind; 5] = [Self::Terrain, Self::Sphere, Self::Torus, Self::Gyroid, Self::Plane];

    pub fn name(self) -> &'static str {
        match self {
            Self::Terrain => "terrain",
            Self::Sphere => "sphere",
            Self::Torus => "torus",
            Self::Gyroid => "gyroid",
            Self::Plane => "plane",
        }
    }
}

/// Every parameter of the density function, laid out as the WGSL uniform `DensityParams`
/// (`tests/shaders.rs` checks the two agree). Preset shapes use `shape`/`center`.
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable, serde::Serialize, serde::Deserialize)]
#[repr(C)]
pub struct DensityParams {
    pub kind: u32,
    pub seed: u32,
    pub octaves: u32,
    pub height_octaves: u32,
    pub frequency: f32,
    pub lacunarity: f32,
    pub gain: f32,
    pub detail_amplitude: f32,
    pub surface_level: f32,
    pub height_amplitude: f32,
    pub height_frequency: f32,
    pub mountains: f32,
    pub cave_amount: f32,
    pub cave_frequency: f32,
    /// Preset size parameters: sphere radius; torus major, minor; gyroid period, thickness; plane height.
    pub shape: [f32; 2],
    pub center: [f32; 3],
    /// Derived by [`with_derived`](Self::with_derived): how far from the heightmap surface the
    /// detail noise can matter. Stored so that the CPU and the GPU use one value; derived again
    /// when read from a world file, never trusted from one.
    #[serde(skip)]
    pub detail_reach: f32,
    /// Derived by [`with_derived`](Self::with_derived): how many of the detail's octaves each
    /// level sums (see [`octaves_resolved_at`](Self::octaves_resolved_at)), by level from 0 to
    /// [`MAX_COARSE_LEVELS`] + 1 and padded to 16 (WGSL's `array<vec4<u32>, 4>`).
    #[serde(skip)]
    pub detail_octaves: [u32; 16],
}

// Every level, and the coarser one its seams take, has a count in `detail_octaves`.
const _: () = assert!(MAX_COARSE_LEVELS + 2 <= 16);

/// Why a density description was refused; each reads as one sentence for the person who typed it.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DensityError {
    #[error("unknown density preset `{0}` (expected one of terrain, sphere, torus, gyroid, plane)")]
    UnknownPreset(String),
    #[error("density preset `{preset}` has no parameter `{key}` (it takes {allowed})")]
    UnknownParameter { preset: &'static str, key: String, allowed: String },
    #[error("density parameter `{0}` needs a value, as in `{0}=1.5`")]
    MissingValue(String),
    #[error("density parameter `{key}` = `{value}` is not valid: {reason}")]
    BadValue { key: String, value: String, reason: &'static str },
}

impl DensityParams {
    /// The default terrain for a seed: rolling hills, mountains, overhangs and caves.
    pub fn terrain(seed: u32) -> Self {
        Self {
            kind: DensityKind::Terrain as u32,
            seed,
            octaves: 4,
            height_octaves: 6,
            frequency: 1.0 / 40.0,
            lacunarity: 2.0,
            gain: 0.5,
            detail_amplitude: 9.0,
            surface_level: 8.0,
            height_amplitude: 48.0,
            height_frequency: 1.0 / 360.0,
            mountains: 1.6,
            cave_amount: 1.0,
            cave_frequency: 1.0 / 56.0,
            shape: [0.0; 2],
            center: [0.0; 3],
            detail_reach: 0.0,
            detail_octaves: [0; 16],
        }
        .with_derived()
    }

    /// Recomputes the derived fields after the detail parameters changed:
    /// [`detail_reach`](Self::detail_reach), the most the detail noise can move the surface plus
    /// a margin, so that samples whose detail is skipped never take part in a surface vertex or
    /// its normal; and each level's [`detail_octaves`](Self::detail_octaves).
    pub fn with_derived(mut self) -> Self {
        let amplitudes: f32 = (0..self.octaves).map(|o| self.gain.powi(o as i32)).sum();
        self.detail_reach = self.detail_amplitude * amplitudes * NOISE_BOUND + DETAIL_MARGIN;
        self.detail_octaves = std::array::from_fn(|level| self.octaves_resolved_at(level as u32));
        self
    }

    /// How many of the detail's octaves a level's samples sum: the finest are left out while
    /// their wavelength is below the level's cells, where they alias rather than add detail, and
    /// while together they could change the density by at most half a cell
    /// ([`skipped_detail_bound`](Self::skipped_detail_bound)): the level's own tolerance.
    pub fn octaves_resolved_at(&self, level: u32) -> u32 {
        let cell = f64::from(1u32 << level.min(30));
        let mut kept = self.octaves;
        while kept > 0 {
            let o = kept - 1;
            let wavelength = 1.0 / (f64::from(self.frequency) * f64::from(self.lacunarity).powi(o as i32));
            if wavelength >= cell || self.skipped_detail_bound(o) > cell / 2.0 {
                break;
            }
            kept = o;
        }
        kept
    }

    /// The most the detail's octaves from `kept` on can add to the density: its amplitude times
    /// the noise's bound, each octave weighted by its gain.
    pub fn skipped_detail_bound(&self, kept: u32) -> f64 {
        let weights: f64 = (kept..self.octaves).map(|o| f64::from(self.gain).powi(o as i32)).sum();
        f64::from(self.detail_amplitude) * f64::from(NOISE_BOUND) * weights
    }

    pub(super) fn preset(kind: DensityKind) -> Self {
        let (shape, level) = match kind {
            DensityKind::Terrain => return Self::terrain(0),
            DensityKind::Sphere => ([20.0, 0.0], 0.0),
            DensityKind::Torus => ([24.0, 8.0], 0.0),
            DensityKind::Gyroid => ([24.0, 0.35], 0.0),
            DensityKind::Plane => ([0.0, 0.0], 0.0),
        };
        Self { kind: kind as u32, shape, surface_level: level, ..Self::terrain(0) }
    }

    pub fn kind(&self) -> DensityKind {
        DensityKind::ALL.get(self.kind as usize).copied().unwrap_or(DensityKind::Terrain)
    }

    /// Density at a world position.
    pub fn eval(&self, p: Vec3) -> f32 {
        self.eval_in_column(p, self.column_height(p.x, p.z))
    }

    /// The highest solid integer height in the column at `(x, z)`, searched within ±512 voxels.
    pub fn ground_level(&self, x: f32, z: f32) -> Option<i32> {
        (-512..=512).rev().find(|&y| self.eval(Vec3::new(x, y as f32, z)) > 0.0)
    }

    /// The heightmap surface of the column at `(x, z)` (terrain only; presets ignore it).
    pub fn column_height(&self, x: f32, z: f32) -> f32 {
        if self.kind() != DensityKind::Terrain {
            return 0.0;
        }
        let h = fbm2(Vec2::new(x, z), self.height_frequency, self.height_octaves, self.lacunarity, self.gain, self.seed ^ HEIGHT_SEED);
        let lift = h.max(0.0);
        self.surface_level + self.height_amplitude * (h + self.mountains * lift * lift)
    }

    /// Density at `p`, given its column's [`column_height`](Self::column_height): the column is
    /// computed once for all the samples above each other.
    pub fn eval_in_column(&self, p: Vec3, height: f32) -> f32 {
        self.sample_at_level(p, height, 0)
    }

    /// [`eval_in_column`](Self::eval_in_column) as level `level` samples it: levels from
    /// [`CAVE_LEVELS`] up carve no caves, and each sums its
    /// [`detail_octaves`](Self::detail_octaves).
    fn sample_at_level(&self, p: Vec3, height: f32, level: u32) -> f32 {
        let c = Vec3::from_array(self.center);
        match self.kind() {
            DensityKind::Terrain => self.terrain_density(p, height, level < CAVE_LEVELS, self.detail_octaves[level as usize]),
            DensityKind::Sphere => self.shape[0] - (p - c).length(),
            DensityKind::Torus => {
                let q = p - c;
                self.shape[1] - Vec2::new(Vec2::new(q.x, q.z).length() - self.shape[0], q.y).length()
            }
            DensityKind::Gyroid => {
                let s = std::f32::consts::TAU / self.shape[0];
                let q = p * s;
                let g = q.x.sin() * q.y.cos() + q.y.sin() * q.z.cos() + q.z.sin() * q.x.cos();
                (self.shape[1] - g.abs()) / s
            }
            DensityKind::Plane => self.shape[0] - p.y,
        }
    }

    fn terrain_density(&self, p: Vec3, height: f32, caves: bool, octaves: u32) -> f32 {
        let mut d = height - p.y;
        // Far above or below the surface the detail cannot change the sign: skip it.
        if d.abs() <= self.detail_reach {
            d += self.detail_amplitude * fbm3(p, self.frequency, octaves, self.lacunarity, self.gain, self.seed);
        }
        if caves && self.cave_amount > 0.0 {
            // Caves fade out towards the heightmap surface, so they only rarely break through.
            let roof = (p.y - height + CAVE_ROOF).max(0.0);
            let deepest = -0.07 * self.cave_amount / self.cave_frequency;
            // The tunnel term is never below `deepest`: where `d` is lower it cannot win the min.
            if d > deepest + roof {
                let q = Lattice3::of(p, self.cave_frequency);
                let a = perlin3(q, self.seed ^ CAVE_SEED_A);
                let b = perlin3(q, self.seed ^ CAVE_SEED_B);
                let tunnel = ((a * a + b * b).sqrt() - 0.07 * self.cave_amount) / self.cave_frequency;
                d = d.min(tunnel + roof);
            }
        }
        d
    }

    /// The chunk's samples in a new buffer (see [`fill_chunk`](Self::fill_chunk)).
    pub fn chunk_field(&self, chunk: impl Into<ChunkBuild>) -> Vec<f32> {
        let mut field = Vec::new();
        self.fill_chunk(chunk, &mut field);
        field
    }

    /// Fills `out` with the chunk's samples, apron included, at its level's spacing (the CPU
    /// reference of the density pass). Levels from [`CAVE_LEVELS`] up carve no caves, each level
    /// sums its [`detail_octaves`](Self::detail_octaves), and a sample shared with a coarser
    /// neighbour across a seam takes that level's density.
    pub fn fill_chunk(&self, chunk: impl Into<ChunkBuild>, out: &mut Vec<f32>) {
        let ChunkBuild { key, seams } = chunk.into();
        out.resize(SAMPLES_PER_CHUNK as usize, 0.0);
        for z in 0..CHUNK_SAMPLES {
            for x in 0..CHUNK_SAMPLES {
                let local = |y: u32| IVec3::new(x as i32, y as i32, z as i32) - IVec3::ONE;
                let column = key.world_point(local(0)).as_vec3();
                let height = self.column_height(column.x, column.z);
                for y in 0..CHUNK_SAMPLES {
                    let p = key.world_point(local(y)).as_vec3();
                    let level = key.level + u32::from(on_seam_lattice(seams, local(y)));
                    out[sample_index(x, y, z)] = with_material(self.sample_at_level(p, height, level), Material::Auto);
                }
            }
        }
    }
}

/// Levels below this carve caves: they are drawn within about twice the full-detail box, and
/// coarser levels (far away, where they would mostly be hidden underground) leave them out.
pub const CAVE_LEVELS: u32 = 2;

/// Extra distance from the surface (voxels) inside which the detail noise is always evaluated.
pub const DETAIL_MARGIN: f32 = 8.0;

/// The most one octave of the noise can add, times its weight (|perlin3| stays below it).
pub const NOISE_BOUND: f32 = 1.1;

/// Depth below the heightmap surface where caves start to close up.
pub const CAVE_ROOF: f32 = 12.0;

/// The most octaves a fractal sum may have.
pub const MAX_OCTAVES: u32 = 12;

/// Seeds mixed into the terrain seed for the heightmap and the two cave fields (shared with WGSL).
pub const HEIGHT_SEED: u32 = 0x6865_6967;
pub const CAVE_SEED_A: u32 = 0x6361_7665;
pub const CAVE_SEED_B: u32 = 0x7475_6e6c;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::chunk::{ChunkKey, WORLD_LIMIT};

    /// Chunks 1 to 12 rows under the surface of six columns, at both cave levels: (how many
    /// were left out, how many hold air); every one left out is checked solid.
    fn buried_and_carved(params: &DensityParams) -> ([usize; 2], usize) {
        let mut columns = ColumnBounds::default();
        let (mut buried, mut carved) = ([0; 2], 0);
        for level in 0..CAVE_LEVELS {
            for (x, z) in [(0, 0), (3, -2), (-5, 4), (40, 17), (-90, -60), (7, 300)] {
                let surface = params.ground_level(((x * 32) << level) as f32, ((z * 32) << level) as f32).unwrap_or(0) >> level;
                for y in 1..=12 {
                    let key = ChunkKey { level, coord: crate::world::chunk::ChunkCoord::new(x, surface.div_euclid(32) - y, z) };
                    let solid = params.chunk_field(key).iter().all(|&d| d > 0.0);
                    if params.buried(key, &mut columns) {
                        assert!(solid, "{key:?} was left out but has air in it");
                        buried[level as usize] += 1;
                    }
                    carved += usize::from(!solid);
                }
            }
        }
        (buried, carved)
    }

    #[test]
    fn chunks_left_out_as_buried_are_solid_through_caves_included() {
        // The default caves carve nearly every chunk under the ground; the few they leave
        // whole are proven so, and left out.
        let (buried, carved) = buried_and_carved(&DensityParams::terrain(7));
        assert!(carved > 100, "caves carve most of these chunks ({carved} of 144)");
        assert!(buried[0] >= 2, "the cave-free ones are found ({buried:?})");
        // Without caves the depth alone decides.
        let (buried, carved) = buried_and_carved(&DensityParams::parse("terrain:caves=0", 7).expect("valid"));
        assert!(carved < 10 && buried.iter().all(|&b| b > 50), "{buried:?}, {carved} with air");
    }

    #[test]
    fn coarse_levels_leave_out_only_octaves_below_their_cells_and_within_half_a_cell() {
        let t = DensityParams::terrain(7);
        // Wavelengths 40, 20, 10 and 5 voxels: levels 3 to 6 (cells of 8 to 64) drop them in turn.
        assert_eq!(t.detail_octaves[..8], [4, 4, 4, 3, 2, 1, 0, 0]);
        // Against the full sum, at samples of chunks the surface crosses: never further than the
        // bound, which is within half the level's cell; and the levels that skip do differ.
        let mut columns = ColumnBounds::default();
        for level in 0..=6u32 {
            let kept = t.detail_octaves[level as usize];
            let bound = t.skipped_detail_bound(kept);
            let cell = f64::from(1u32 << level);
            assert!(bound <= cell / 2.0, "level {level}: {bound} voxels");
            let mut largest = 0.0f64;
            for (x, z) in [(0, 0), (3, -2), (-5, 4)] {
                for y in -2..=2 {
                    let key = ChunkKey { level, coord: crate::world::chunk::ChunkCoord::new(x, y, z) };
                    if t.surely_empty(key, &mut columns) {
                        continue;
                    }
                    for i in (0..SAMPLES_PER_CHUNK).step_by(7) {
                        let (sx, sy, sz) = (i % CHUNK_SAMPLES, i / CHUNK_SAMPLES % CHUNK_SAMPLES, i / (CHUNK_SAMPLES * CHUNK_SAMPLES));
                        let p = key.world_point(IVec3::new(sx as i32, sy as i32, sz as i32) - IVec3::ONE).as_vec3();
                        let height = t.column_height(p.x, p.z);
                        let full = t.terrain_density(p, height, level < CAVE_LEVELS, t.octaves);
                        largest = largest.max(f64::from((t.sample_at_level(p, height, level) - full).abs()));
                    }
                }
            }
            assert!(largest <= bound, "level {level}: {largest} > {bound}");
            assert_eq!(largest > 0.0, kept < t.octaves, "level {level} differs from the full sum only where it skips ({largest})");
        }
        // Whatever the parameters, what a level leaves out stays within half its cell.
        for spec in ["terrain:frequency=1,gain=1,detail=256,octaves=12", "terrain:frequency=0.3,lacunarity=1,octaves=9", "terrain:gain=0.9"]
        {
            let p = DensityParams::parse(spec, 1).expect(spec);
            for level in 0..16u32 {
                let bound = p.skipped_detail_bound(p.detail_octaves[level as usize]);
                assert!(bound <= f64::from(1u32 << level) / 2.0, "{spec} level {level}: {bound}");
            }
        }
    }

    #[test]
    fn coordinates_stop_at_the_one_world_limit_and_say_so() {
        let at = |x: f64| DensityParams::parse(&format!("sphere:x={x}"), 0);
        assert!(at(WORLD_LIMIT).is_ok());
        let e = at(WORLD_LIMIT + 1.0).expect_err("beyond the limit").to_string();
        assert!(e.contains(&format!("±{WORLD_LIMIT}")), "the message names the limit: {e}");
    }

    #[test]
    fn a_spec_parses_back_to_the_same_parameters() {
        for spec in [
            "terrain",
            "terrain:caves=0,octaves=6,frequency=0.03",
            "sphere:radius=20.5",
            "torus:major=30,minor=5",
            "gyroid",
            "plane:height=12",
        ] {
            let p = DensityParams::parse(spec, 11).expect(spec);
            assert_eq!(DensityParams::parse(&p.spec(), 11).expect("its own spec parses"), p, "{spec} -> {}", p.spec());
        }
        assert_eq!(DensityParams::terrain(3).spec(), "terrain");
    }

    #[test]
    fn presets_parse_with_parameters() {
        let p = DensityParams::parse("sphere:radius=12.5,x=3", 0).unwrap();
        assert_eq!((p.kind(), p.shape[0], p.center[0]), (DensityKind::Sphere, 12.5, 3.0));
        assert!(p.eval(Vec3::new(3.0, 0.0, 0.0)) > 12.0);
        let t = DensityParams::parse("terrain:octaves=6,caves=0", 7).unwrap();
        assert_eq!((t.octaves, t.cave_amount, t.seed), (6, 0.0, 7));
    }

    #[test]
    fn bad_specs_name_what_is_wrong() {
        let err = |s| DensityParams::parse(s, 0).unwrap_err().to_string();
        assert!(err("cube").contains("unknown density preset `cube`"));
        assert!(err("sphere:radius=-1").contains("`radius` = `-1`"));
        assert!(err("sphere:radius=NaN").contains("`radius` = `NaN`"));
        assert!(err("terrain:octaves=0").contains("`octaves` = `0`"));
        assert!(err("terrain:octaves=100").contains("1 to 12"));
        assert!(err("sphere:colour=red").contains("no parameter `colour`"));
        assert!(err("sphere:radius").contains("needs a value"));
    }

    #[test]
    fn terrain_is_solid_below_and_air_above() {
        let t = DensityParams::terrain(3);
        assert!(t.eval(Vec3::new(10.0, -400.0, 10.0)) > 0.0 || t.cave_amount > 0.0);
        assert!(t.eval(Vec3::new(10.0, 400.0, 10.0)) < 0.0);
        let no_caves = DensityParams { cave_amount: 0.0, ..t };
        assert!(no_caves.eval(Vec3::new(10.0, -400.0, 10.0)) > 0.0);
    }
}
