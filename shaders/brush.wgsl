// Brush pass: the new density of every sample in the dab's box, each neighbour read from the
// chunk that owns it. brush_store.wgsl then writes the box into every chunk holding each sample,
// so aprons stay equal to their neighbours' interiors. The CPU twin is apply_cpu in
// core/src/edit/brush.rs.

@group(0) @binding(2) var<storage, read> cache: array<f32>;
@group(0) @binding(3) var<storage, read_write> box_out: array<f32>;

fn sample_at(p: vec3<i32>) -> f32 {
    return cache[cache_index(floor_div(p, i32(CHUNK_CELLS)), p)];
}

// Paint's dither threshold of world sample p, in 0..1 (paint_threshold in core/src/edit/brush.rs).
fn paint_threshold(p: vec3<i32>) -> f32 {
    let q = vec3<u32>(p);
    var h = (q.x * 0x8da6b343u) ^ (q.y * 0xd8163841u) ^ (q.z * 0xcb1ab31fu);
    h ^= h >> 16u;
    h *= 0x7feb352du;
    h ^= h >> 15u;
    return f32(h >> 8u) / 16777216.0;
}

// 1 inside, a smoothstep down to 0 over the outer `falloff` of the radius (a hard edge at 0).
fn weight(q: vec3<f32>) -> f32 {
    var d = length(q);
    if dab.shape == BRUSH_CUBE {
        d = max(abs(q.x), max(abs(q.y), abs(q.z)));
    }
    let r = d / dab.centre.w;
    if dab.falloff <= 0.0 {
        return select(0.0, 1.0, r <= 1.0);
    }
    let s = clamp((r - (1.0 - dab.falloff)) / dab.falloff, 0.0, 1.0);
    return 1.0 - s * s * (3.0 - 2.0 * s);
}

@compute @workgroup_size(BRUSH_WORKGROUP)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= dab.box_size.w {
        return;
    }
    let local = box_local(i);
    let p = dab.box_lo.xyz + vec3<i32>(local);
    let old = sample_at(p);
    let rel = vec3<f32>(local);
    let w = weight(rel - dab.centre.xyz);
    if w <= 0.0 {
        box_out[i] = old;
        return;
    }
    let blend = 1.0 - exp(-dab.amount * w);
    var edited = old;
    switch dab.mode {
        case BRUSH_RAISE: {
            edited = old + dab.amount * w;
        }
        case BRUSH_DIG: {
            edited = old - dab.amount * w;
        }
        case BRUSH_SMOOTH: {
            var sum = old;
            sum += sample_at(p + vec3<i32>(1, 0, 0)) + sample_at(p - vec3<i32>(1, 0, 0));
            sum += sample_at(p + vec3<i32>(0, 1, 0)) + sample_at(p - vec3<i32>(0, 1, 0));
            sum += sample_at(p + vec3<i32>(0, 0, 1)) + sample_at(p - vec3<i32>(0, 0, 1));
            edited = old + (sum / 7.0 - old) * blend;
        }
        case BRUSH_FLATTEN: {
            edited = old + ((dab.plane.w - dot(dab.plane.xyz, rel)) - old) * blend;
        }
        default: {
            // Paint: the material where the coverage passes the sample's threshold; the density
            // stays.
            let covered = min(dab.amount * w, 1.0) > paint_threshold(p);
            box_out[i] = select(old, with_material(old, dab.material), covered);
            return;
        }
    }
    // Shaping keeps each sample's material.
    box_out[i] = with_material(clamp(edited, min(old, -dab.limit), max(old, dab.limit)), material_of(old));
}
