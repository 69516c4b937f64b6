//! Strata without a window, as a test or a pipeline uses it: generate a world, dig a crater with
//! a scripted stroke, render a PNG from a chosen camera and export the crater's chunks as glTF.
//!
//! ```sh
//! cargo run --release --example headless -- target/example   # writes terrain.png, crater.glb
//! ```

use std::error::Error;
use std::path::PathBuf;
use strata::density::params::DensityParams;
use strata::edit::brush::{BrushMode, BrushShape};
use strata::edit::script::ScriptedStroke;
use strata::export::{ExportMesh, mesh_region};
use strata::gpu::Gpu;
use strata::material::Material;
use strata::render::Camera;
use strata::scene::{Scene, SceneOptions, start_camera};
use strata::world::chunk::ChunkCoord;
use strata::world::ring::RingLayout;

fn main() -> Result<(), Box<dyn Error>> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "target/example".into()));
    std::fs::create_dir_all(&out)?;
    // Any adapter will do; `Gpu::headless(true)` insists on a software one (lavapipe).
    let gpu = Gpu::headless(false)?;

    let density = DensityParams::terrain(42);
    let camera = Camera { pitch: -0.6, ..start_camera(&density, 0.0, 0.0) };
    let layout = RingLayout { radius: 3, ..RingLayout::default() };
    let mut scene = Scene::new(&gpu, &SceneOptions { density, layout: Some(layout), camera: Some(camera), ..SceneOptions::default() });

    // A crater on the ground, where the camera looks.
    let (sin, cos) = f64::from(camera.yaw).sin_cos();
    let ahead = camera.position + glam::DVec3::new(sin, 0.0, -cos) * 40.0;
    let ground = f64::from(density.ground_level(ahead.x as f32, ahead.z as f32).unwrap_or(0));
    let crater = ScriptedStroke {
        mode: BrushMode::Dig,
        shape: BrushShape::Sphere,
        centre: [ahead.x, ground, ahead.z],
        radius: 14.0,
        strength: 4.0,
        steps: 6,
        normal: None,
        material: Material::Auto,
        falloff: 0.5,
    };
    scene.world.apply_strokes(&gpu, std::slice::from_ref(&crater))?;

    let (width, height) = (960, 540);
    let rgba = scene.render_headless(&gpu, width, height)?;
    image::save_buffer(out.join("terrain.png"), &rgba, width, height, image::ColorType::Rgba8)?;

    // The crater's chunks, welded into one mesh.
    let centre = ChunkCoord::containing(glam::DVec3::from_array(crater.centre)).0;
    let coords: Vec<ChunkCoord> =
        (-1..=1).flat_map(|x| (-1..=1).flat_map(move |y| (-1..=1).map(move |z| ChunkCoord(centre + glam::IVec3::new(x, y, z))))).collect();
    let mesh = ExportMesh::weld(&mesh_region(&gpu, &density, &coords, &mut scene.world.edits)?);
    mesh.write(&out.join("crater.glb"))?;
    println!("wrote {} and {} ({} triangles)", out.join("terrain.png").display(), out.join("crater.glb").display(), mesh.indices.len() / 3);
    Ok(())
}
