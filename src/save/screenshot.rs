//! The screenshot key: the frame kept as a PNG, written beside the program natively and
//! downloaded in the browser.

/// The frame's RGBA8 rows as PNG bytes.
pub fn encode_png(width: u32, height: u32, rgba: &[u8]) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let fail = |e: png::EncodingError| format!("the screenshot could not be encoded ({e})");
    let mut writer = encoder.write_header().map_err(fail)?;
    writer.write_image_data(rgba).map_err(fail)?;
    writer.finish().map_err(fail)?;
    Ok(out)
}

/// Keeps a screenshot: a file `strata-<unix seconds>.png` in the working folder natively, a
/// download in the browser. Says where it went.
pub fn keep(width: u32, height: u32, rgba: &[u8]) -> Result<String, String> {
    let bytes = encode_png(width, height, rgba)?;
    #[cfg(not(target_arch = "wasm32"))]
    let seconds = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    #[cfg(target_arch = "wasm32")]
    let seconds = (js_sys::Date::now() / 1000.0) as u64;
    let name = format!("strata-{seconds}.png");
    #[cfg(not(target_arch = "wasm32"))]
    std::fs::write(&name, bytes).map_err(|e| format!("the screenshot could not be written to {name} ({e})"))?;
    #[cfg(target_arch = "wasm32")]
    super::browser::download(&name, &bytes)?;
    Ok(name)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_screenshot_is_a_png_of_exactly_the_frame() {
        let (w, h) = (7u32, 3u32);
        let rgba: Vec<u8> = (0..w * h * 4).map(|i| (i * 37 % 251) as u8).collect();
        let bytes = super::encode_png(w, h, &rgba).expect("encodes");
        let decoded = image::load_from_memory(&bytes).expect("a PNG").to_rgba8();
        assert_eq!(decoded.dimensions(), (w, h));
        assert_eq!(decoded.as_raw(), &rgba);
        assert!(super::encode_png(w, h, &rgba[..10]).is_err(), "too few pixels is an error, not a panic");
    }
}
