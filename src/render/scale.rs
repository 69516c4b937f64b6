//! The scene's resolution on slow GPUs: it is rendered at a fraction of the canvas's pixels
//! (egui stretches the image), lowered while frames are slow and raised again when they are
//! quick, so a software or integrated GPU keeps a usable frame rate.

/// How the scene's resolution follows the GPU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RenderScale {
    /// Lowered (to a quarter of the pixels at most) while frames take longer than the target,
    /// raised again when they are quick.
    Auto,
    /// This fraction of the canvas's pixels on each axis.
    Fixed(f32),
}

impl RenderScale {
    pub const RANGE: std::ops::RangeInclusive<f32> = 0.25..=1.0;

    pub fn parse(text: &str) -> Result<Self, String> {
        match text.trim() {
            "auto" => Ok(Self::Auto),
            t => t
                .parse::<f32>()
                .ok()
                .filter(|s| Self::RANGE.contains(s))
                .map(Self::Fixed)
                .ok_or_else(|| format!("expected `auto` or a scale from {} to {}", Self::RANGE.start(), Self::RANGE.end())),
        }
    }
}

/// Frames slower than this lower the resolution (ms).
const SLOW_MS: f32 = 45.0;
/// Frames quicker than this let it rise again (ms).
const QUICK_MS: f32 = 22.0;
/// The lowest automatic scale per axis: a quarter of the pixels.
const AUTO_FLOOR: f32 = 0.5;

/// Chooses each frame's scale from the frame times.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolutionGovernor {
    pub setting: RenderScale,
    scale: f32,
    /// Textured shading; dropped below the resolution's floor, when fewer pixels were not enough.
    textured: bool,
    /// Consecutive slow (negative: quick) frames.
    run: i32,
}

impl ResolutionGovernor {
    pub fn new(setting: RenderScale) -> Self {
        let scale = match setting {
            RenderScale::Auto => 1.0,
            RenderScale::Fixed(s) => s,
        };
        // Automatic starts without textures: a second of quick frames turns them on, so a slow
        // GPU's first frames (a software one takes over half a second) are never the dearest.
        Self { setting, scale, textured: setting != RenderScale::Auto, run: 0 }
    }

    /// The scale per axis for the next frame.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// Whether the terrain is drawn with its textures (else in its materials' plain colours).
    pub fn textured(&self) -> bool {
        self.textured
    }

    /// Follows the real duration of the last frame that drew the scene: ten slow frames in a row
    /// (two far too slow ones) lower the scale by 15 % (at the floor, they turn the textures
    /// off), sixty quick ones take the last step back.
    pub fn adapt(&mut self, frame_ms: f32) {
        let RenderScale::Auto = self.setting else {
            return;
        };
        self.run = match frame_ms {
            // Far too slow (a software GPU at full resolution): act after two such frames.
            t if t > 4.0 * SLOW_MS => self.run.max(0) + 5,
            t if t > SLOW_MS => self.run.max(0) + 1,
            t if t < QUICK_MS => self.run.min(0) - 1,
            _ => 0,
        };
        if self.run >= 10 {
            self.textured &= self.scale > AUTO_FLOOR;
            self.scale = (self.scale * 0.85).max(AUTO_FLOOR);
            self.run = 0;
        } else if self.run <= -60 {
            if self.textured {
                self.scale = (self.scale / 0.85).min(1.0);
            }
            self.textured = true;
            self.run = 0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slow_frames_lower_the_resolution_and_quick_ones_raise_it_again() {
        let mut g = ResolutionGovernor::new(RenderScale::Auto);
        assert!(!g.textured(), "it starts plain");
        for _ in 0..60 {
            g.adapt(10.0);
        }
        assert!(g.textured() && g.scale() == 1.0, "a second of quick frames turns the textures on");
        for _ in 0..200 {
            g.adapt(120.0);
        }
        assert_eq!(g.scale(), AUTO_FLOOR, "a slow GPU ends at the floor");
        assert!(!g.textured(), "and, still slow there, without textures");
        for _ in 0..9 {
            g.adapt(30.0);
        }
        assert_eq!(g.scale(), AUTO_FLOOR, "frames within the target hold the scale");
        for _ in 0..2000 {
            g.adapt(10.0);
        }
        assert_eq!(g.scale(), 1.0, "quick frames bring full resolution back");
        assert!(g.textured(), "and the textures first");
        let mut soft = ResolutionGovernor::new(RenderScale::Auto);
        for _ in 0..2 {
            soft.adapt(600.0);
        }
        assert!(soft.scale() < 1.0, "two frames of 0.6 s are enough to act on");
        let mut fixed = ResolutionGovernor::new(RenderScale::Fixed(0.5));
        fixed.adapt(500.0);
        assert_eq!(fixed.scale(), 0.5);
    }
}
