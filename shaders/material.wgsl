// A density sample's painted material: its lowest MATERIAL_BITS mantissa bits (0: automatic).
// Mirrors material_of / with_material in core/src/material/mod.rs.

fn material_of(d: f32) -> u32 {
    return bitcast<u32>(d) & ((1u << MATERIAL_BITS) - 1u);
}

// d carrying material m; ±0 and subnormals carry none (a zero must stay on the air side).
fn with_material(d: f32, m: u32) -> f32 {
    let bits = bitcast<u32>(d);
    if (bits & 0x7f800000u) == 0u {
        return d;
    }
    return bitcast<f32>((bits & ~((1u << MATERIAL_BITS) - 1u)) | m);
}
