//! `strata bench mesh`: batches of default-terrain chunks that contain the surface, generated and
//! meshed by the GPU passes ([`MeshBench`], the benchmark the page's `?bench=mesh` runs too), by
//! the CPU reference (one thread and all threads), and by the peer crate fast-surface-nets on the
//! same CPU-sampled density; then the GPU's pass times and its meshing alone on uploaded density.

use super::median;
use crate::cli::{BenchArgs, CliError};
use fast_surface_nets::ndshape::ConstShape3u32;
use fast_surface_nets::{SurfaceNetsBuffer, surface_nets};
use rayon::prelude::*;
use std::time::Instant;
use strata::bench::MeshBench;
use strata::density::params::DensityParams;
use strata::gpu::Gpu;
use strata::mesh::pool::MeshPool;
use strata::mesh::{Vertex, cpu};
use strata::world::build::{ChunkBuilder, DensitySource, PASS_NAMES};
use strata::world::chunk::{CHUNK_CELLS, CHUNK_SAMPLES, ChunkCoord};

type SampleShape = ConstShape3u32<CHUNK_SAMPLES, CHUNK_SAMPLES, CHUNK_SAMPLES>;

fn time_ms(f: impl FnOnce()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64() * 1e3
}

fn cpu_chunk(density: &DensityParams, c: ChunkCoord, field: &mut Vec<f32>) -> strata::mesh::Mesh {
    density.fill_chunk(c, field);
    cpu::mesh_chunk(field)
}

fn peer_chunk(density: &DensityParams, c: ChunkCoord, field: &mut Vec<f32>, out: &mut SurfaceNetsBuffer) -> usize {
    density.fill_chunk(c, field);
    // fast-surface-nets wants negative inside; Strata's density is positive inside.
    field.iter_mut().for_each(|d| *d = -*d);
    let m = CHUNK_SAMPLES - 1;
    surface_nets(field, &SampleShape {}, [0; 3], [m; 3], out);
    out.indices.len() / 3
}

/// One GPU batch's milliseconds; the pool is emptied again afterwards.
fn gpu_batch(
    gpu: &Gpu,
    builder: &mut ChunkBuilder,
    pool: &mut MeshPool,
    coords: &[ChunkCoord],
    source: DensitySource,
) -> Result<f64, CliError> {
    let mut built = Ok(Vec::new());
    let ms = time_ms(|| built = builder.build_blocking(gpu, pool, coords, source));
    built?.into_iter().filter_map(|c| c.mesh).for_each(|a| pool.release(a));
    Ok(ms)
}

pub fn run(density: &DensityParams, args: &BenchArgs) -> Result<(), CliError> {
    let gpu = Gpu::headless(false)?;
    let start = Instant::now();
    let mut bench = MeshBench::new(&gpu, *density, args.batch, args.batches, Box::new(move || start.elapsed().as_secs_f64() * 1e3));
    let coords = bench.chunks().to_vec();
    let n = coords.len() as f64;
    println!(
        "bench mesh: {} chunks of {}³ cells per batch, {} batches, adapter {} ({:?})",
        coords.len(),
        CHUNK_CELLS,
        args.batches,
        gpu.info.name,
        gpu.info.backend
    );
    let report = bench.run(&gpu)?;
    drop(bench);

    // The passes one by one (timestamp queries), and meshing alone on uploaded density.
    let mut builder = ChunkBuilder::new(&gpu, coords.len());
    let mut pool = MeshPool::new(&gpu.device, 1 << 22, 1 << 24, coords.len() as u32);
    let mut fields = Vec::new();
    for &c in &coords {
        fields.extend(density.chunk_field(c));
    }
    let timed = builder.enable_pass_timing(&gpu);
    let generate = DensitySource::Generate(density);
    let upload = DensitySource::Samples(&fields);
    gpu_batch(&gpu, &mut builder, &mut pool, &coords, generate)?;
    let mut gpu_mc_ms = Vec::new();
    let mut pass_ms: Vec<Vec<f64>> = vec![Vec::new(); PASS_NAMES.len()];
    for _ in 0..args.batches {
        gpu_batch(&gpu, &mut builder, &mut pool, &coords, generate)?;
        if let Some(times) = builder.pass_times(&gpu) {
            for (i, (_, ms)) in times?.into_iter().enumerate() {
                pass_ms[i].push(ms / n);
            }
        }
        gpu_mc_ms.push(gpu_batch(&gpu, &mut builder, &mut pool, &coords, upload)? / n);
    }

    let mut field = Vec::new();
    let mut cpu1 = Vec::new();
    let mut cpu_triangles = 0;
    for _ in 0..args.batches {
        cpu1.push(
            time_ms(|| cpu_triangles = coords.iter().map(|&c| cpu_chunk(density, c, &mut field).triangle_count()).sum::<usize>()) / n,
        );
    }
    let threads = rayon::current_num_threads();
    let mut cpu_all = Vec::new();
    let mut peer = Vec::new();
    let mut peer_triangles = 0;
    for _ in 0..args.batches {
        cpu_all.push(
            time_ms(|| {
                coords.par_iter().for_each_init(Vec::new, |f, &c| {
                    std::hint::black_box(cpu_chunk(density, c, f));
                })
            }) / n,
        );
        peer.push(
            time_ms(|| {
                peer_triangles = coords
                    .par_iter()
                    .map_init(|| (Vec::new(), SurfaceNetsBuffer::default()), |(f, b), &c| peer_chunk(density, c, f, b))
                    .sum();
            }) / n,
        );
    }
    let triangles = (report.triangles_per_chunk * n).round() as u64;
    if cpu_triangles as u64 != triangles {
        log::warn!("GPU and CPU triangle counts differ ({triangles} vs {cpu_triangles}): density rounding at the surface");
    }

    let (g, c1, ca, p) = (report.ms_per_chunk, median(&cpu1), median(&cpu_all), median(&peer));
    let g_mc = median(&gpu_mc_ms);
    println!("pipeline creation       {:9.1} ms (first batch {:.1} ms)", report.pipeline_create_ms, report.first_batch_ms);
    println!("GPU density + MC        {g:9.3} ms/chunk  ({:.1} M cells/s)", report.cells_per_second / 1e6);
    println!("  MC alone (density uploaded)  {g_mc:9.3} ms/chunk");
    if timed {
        let passes: Vec<String> = PASS_NAMES.iter().zip(&pass_ms).map(|(name, ms)| format!("{name} {:.3}", median(ms))).collect();
        println!("  GPU timestamps, ms/chunk: {}", passes.join(", "));
    }
    println!("CPU reference, 1 thread {c1:9.3} ms/chunk  (GPU is {:.1}x faster)", c1 / g);
    println!("CPU reference, {threads} threads{} {ca:8.3} ms/chunk  (GPU is {:.1}x faster)", if threads < 10 { " " } else { "" }, ca / g);
    println!("fast-surface-nets peer  {p:9.3} ms/chunk  (density + surface nets, {threads} threads; GPU is {:.1}x faster)", p / g);
    println!(
        "mesh: {:.0} triangles/chunk, {:.3} vertices/triangle, {} bytes/vertex (peer: {:.0} triangles/chunk)",
        report.triangles_per_chunk,
        report.vertices_per_triangle,
        Vertex::SIZE,
        peer_triangles as f64 / n
    );
    if args.json {
        let json = serde_json::json!({
            "adapter": report.adapter,
            "backend": report.backend,
            "chunk_cells": CHUNK_CELLS,
            "batch": coords.len(),
            "batches": args.batches,
            "gpu_ms_per_chunk": g,
            "gpu_mc_only_ms_per_chunk": g_mc,
            "gpu_pass_ms_per_chunk": PASS_NAMES.iter().zip(&pass_ms).map(|(name, ms)| (name.to_string(), serde_json::json!(median(ms)))).collect::<serde_json::Map<_, _>>(),
            "cpu_ms_per_chunk": c1,
            "cpu_threads": threads,
            "cpu_threads_ms_per_chunk": ca,
            "peer_ms_per_chunk": p,
            "pipeline_create_ms": report.pipeline_create_ms,
            "first_batch_ms": report.first_batch_ms,
            "cells_per_second": report.cells_per_second,
            "triangles_per_chunk": report.triangles_per_chunk,
            "vertices_per_triangle": report.vertices_per_triangle,
            "bytes_per_vertex": Vertex::SIZE,
            "gpu_vs_cpu_threads": ca / g,
            "gpu_vs_peer": p / g,
        });
        println!("{json}");
    }
    Ok(())
}
