//! Shaders and their prelude: the WGSL constants whose one source of truth is Rust.
//!
//! Each pass is one file in `shaders/`; helpers shared between passes (noise, the chunk job) are
//! their own files, prepended where used. A pass declares its [`Shader`] next to its Rust code,
//! with the groups of constants it shares with WGSL ([`Constants`]); every shader also gets
//! [`core_constants`], the constants of the data the GPU works on (chunk layout, density
//! presets, brush modes, materials, the mesh vertex), which live in `strata_core`.

use strata_core::density::noise::ANCHOR_BITS;
use strata_core::density::params::{CAVE_LEVELS, CAVE_ROOF, CAVE_SEED_A, CAVE_SEED_B, DensityKind, HEIGHT_SEED};
use strata_core::edit::brush::{BRUSH_WORKGROUP, BrushMode, BrushShape};
use strata_core::material::textures::TEXTURE_VOXELS;
use strata_core::material::{MATERIAL_BITS, Material};
use strata_core::mesh::{OCCLUSION_LEVELS, OCCLUSION_SCALE, VERTEX_STEPS};
use strata_core::world::chunk::{
    ALL_SEAMS, CHUNK_CELLS, CHUNK_POINTS, CHUNK_SAMPLES, COLUMNS_PER_CHUNK, POINTS_PER_CHUNK, SAMPLES_PER_CHUNK,
};

/// A shader: its name (the pass), the source files it is made of in order, and the groups of
/// constants its pass shares with it.
#[derive(Clone, Copy, Debug)]
pub struct Shader {
    pub name: &'static str,
    pub files: &'static [(&'static str, &'static str)],
    pub constants: &'static [Constants],
}

/// Writes a group of WGSL constants from their Rust definitions.
pub type Constants = fn(&mut Prelude);

/// `(name, "file contents")` of a file in `shaders/`, for [`Shader::files`].
macro_rules! shader_file {
    ($name:literal) => {
        ($name, include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/", $name)))
    };
}
pub(crate) use shader_file;

/// The generated WGSL that comes before a shader's files.
#[derive(Debug, Default)]
pub struct Prelude(String);

impl Prelude {
    pub fn u32(&mut self, name: &str, value: u32) {
        self.0.push_str(&format!("const {name}: u32 = {value}u;\n"));
    }

    pub fn f32(&mut self, name: &str, value: f32) {
        self.0.push_str(&format!("const {name}: f32 = {value:?};\n"));
    }

    /// One `u32` constant per value, named `PREFIX_NAME` (an enum's variants).
    pub fn values<T: Copy>(&mut self, prefix: &str, values: &[T], name: fn(T) -> &'static str, value: fn(T) -> u32) {
        for &v in values {
            self.u32(&format!("{prefix}_{}", name(v).to_uppercase()), value(v));
        }
    }

    /// A declaration written out whole.
    pub fn wgsl(&mut self, declaration: &str) {
        self.0.push_str(declaration);
        self.0.push('\n');
    }
}

/// The constants of the data every pass works on, defined in `strata_core`.
pub fn core_constants(p: &mut Prelude) {
    p.u32("CHUNK_CELLS", CHUNK_CELLS);
    p.u32("CHUNK_POINTS", CHUNK_POINTS);
    p.u32("CHUNK_SAMPLES", CHUNK_SAMPLES);
    p.u32("SAMPLES_PER_CHUNK", SAMPLES_PER_CHUNK);
    p.u32("POINTS_PER_CHUNK", POINTS_PER_CHUNK);
    p.u32("COLUMNS_PER_CHUNK", COLUMNS_PER_CHUNK);
    p.u32("ALL_SEAMS", ALL_SEAMS);
    p.u32("HEIGHT_SEED", HEIGHT_SEED);
    p.u32("CAVE_SEED_A", CAVE_SEED_A);
    p.u32("CAVE_SEED_B", CAVE_SEED_B);
    p.u32("ANCHOR_BITS", ANCHOR_BITS);
    p.u32("CAVE_LEVELS", CAVE_LEVELS);
    p.values("DENSITY", &DensityKind::ALL, DensityKind::name, |k| k as u32);
    p.u32("BRUSH_WORKGROUP", BRUSH_WORKGROUP);
    p.values("BRUSH", &BrushMode::ALL, BrushMode::name, |m| m as u32);
    p.values("BRUSH", &BrushShape::ALL, BrushShape::name, |s| s as u32);
    p.u32("MATERIAL_BITS", MATERIAL_BITS);
    p.values("MATERIAL", &Material::ALL, Material::name, |m| m as u32);
    p.u32("OCCLUSION_LEVELS", OCCLUSION_LEVELS);
    p.f32("TEXTURE_VOXELS", TEXTURE_VOXELS);
    p.f32("CAVE_ROOF", CAVE_ROOF);
    p.f32("OCCLUSION_SCALE", OCCLUSION_SCALE);
    p.f32("VERTEX_STEPS", VERTEX_STEPS);
}

impl Shader {
    /// The generated constants this shader is given: the core's, then its pass's.
    pub fn prelude(&self) -> String {
        let mut p = Prelude(format!("// Generated for `{}` from the Rust constants (src/gpu/shaders.rs).\n", self.name));
        core_constants(&mut p);
        for constants in self.constants {
            constants(&mut p);
        }
        p.0
    }

    /// The full WGSL source: prelude, then each file.
    pub fn source(&self) -> String {
        let mut s = self.prelude();
        for (name, text) in self.files {
            s.push_str(&format!("\n// ---- shaders/{name}\n"));
            s.push_str(text);
        }
        s
    }

    pub fn module(&self, device: &wgpu::Device) -> wgpu::ShaderModule {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(self.name),
            source: wgpu::ShaderSource::Wgsl(self.source().into()),
        })
    }
}
