//! What a host sets when it starts Strata — the page's URL parameters, an embedding page's
//! options and attributes — and the rule every value follows. The command line's flags use the
//! same rules, so every door says the same thing about the same mistake, in one sentence.

use crate::render::scale::RenderScale;
use crate::scene::{SceneOptions, start_camera};
use crate::ui::PanelChoice;
use crate::world::{GpuMemory, Quality};
use glam::DVec3;
use strata_core::camera::Camera;
use strata_core::density::params::DensityParams;
use strata_core::world::chunk::WORLD_LIMIT;
use strata_core::world::ring::{MAX_COARSE_LEVELS, RingLayout};

/// The view radius a host may ask for, in chunks.
pub const RADIUS_LIMIT: i32 = 16;

/// Parses `N` comma-separated finite numbers within ±`limit`.
pub fn numbers<const N: usize>(text: &str, limit: f64) -> Option<[f64; N]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let mut out = [0.0; N];
    if parts.len() != N {
        return None;
    }
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p.parse::<f64>().ok().filter(|v| v.is_finite() && v.abs() <= limit)?;
    }
    Some(out)
}

/// `x,y,z` in voxels, within the world limit.
pub fn position(text: &str) -> Result<DVec3, String> {
    numbers::<3>(text, WORLD_LIMIT).map(DVec3::from_array).ok_or_else(|| format!("expected three numbers `x,y,z` within ±{WORLD_LIMIT}"))
}

/// `yaw,pitch` in degrees (yaw 0 looks north, along -Z; pitch within ±89) into radians.
pub fn look(text: &str) -> Result<(f32, f32), String> {
    let [yaw, pitch] = numbers::<2>(text, 3600.0).ok_or("expected two angles in degrees `yaw,pitch`")?;
    if pitch.abs() > 89.0 {
        return Err("the pitch must be within ±89 degrees".into());
    }
    Ok(((yaw as f32).to_radians(), (pitch as f32).to_radians()))
}

/// The view radius in chunks.
pub fn radius(text: &str) -> Result<i32, String> {
    text.trim().parse::<i32>().map_err(|_| radius_rule()).and_then(view_radius)
}

/// A view radius within the limit.
pub fn view_radius(r: i32) -> Result<i32, String> {
    if (0..=RADIUS_LIMIT).contains(&r) { Ok(r) } else { Err(radius_rule()) }
}

fn radius_rule() -> String {
    format!("expected 0 to {RADIUS_LIMIT} chunks")
}

/// Levels of detail around the full-detail box, each twice as coarse and twice as far.
pub fn levels(text: &str) -> Result<u32, String> {
    text.trim()
        .parse::<u32>()
        .ok()
        .filter(|l| *l <= MAX_COARSE_LEVELS)
        .ok_or_else(|| format!("expected 0 to {MAX_COARSE_LEVELS} coarse levels"))
}

pub fn seed(text: &str) -> Result<u32, String> {
    strata_core::density::params::parse_seed(text).map_err(String::from)
}

fn switch(text: &str) -> Result<bool, String> {
    match text.trim() {
        "true" | "on" | "1" | "" => Ok(true),
        "false" | "off" | "0" => Ok(false),
        _ => Err("expected true or false".into()),
    }
}

/// Where a hosted world is kept.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Keep {
    /// In the browser's storage, reopened on the next visit (Strata's own page).
    Browser,
    /// Only in memory; the host saves and loads it through the handle (embedded instances).
    Host,
}

/// Everything a host may set, with its defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct HostOptions {
    pub seed: u32,
    /// A density spec (see [`DensityParams::parse`]).
    pub density: String,
    /// Full-detail chunks around the camera; `None`: the quality's.
    pub radius: Option<i32>,
    /// Coarse levels of detail around the full-detail radius; `None`: the quality's.
    pub levels: Option<u32>,
    /// The layout preset; `None` (`auto`): the one for the adapter.
    pub quality: Option<Quality>,
    pub position: Option<DVec3>,
    /// Yaw and pitch in radians.
    pub look: Option<(f32, f32)>,
    pub keep: Keep,
    /// The side panel with stats, brush and world controls: `true` open, `false` hidden, left
    /// out chosen by the view's width.
    pub panel: PanelChoice,
    pub render_scale: RenderScale,
    /// The world's fixed GPU memory; `None` (`auto`): the quickest the device's limits fit.
    pub memory: Option<GpuMemory>,
    /// A world saved in this browser, by its id (a link's).
    pub world: Option<String>,
    /// A shared world on a server, by its edit or view link (`world="http://…#world=…&key=…"`).
    pub shared: Option<strata_core::share::link::ShareLink>,
    /// Run the meshing benchmark ([`crate::bench`]) instead of showing a world.
    pub bench: bool,
}

impl Default for HostOptions {
    fn default() -> Self {
        Self {
            seed: 7,
            density: "terrain".into(),
            radius: None,
            levels: None,
            quality: None,
            position: None,
            look: None,
            keep: Keep::Host,
            panel: PanelChoice::Auto,
            render_scale: RenderScale::Auto,
            memory: None,
            world: None,
            shared: None,
            bench: false,
        }
    }
}

impl HostOptions {
    /// Every key a host may give.
    pub const KEYS: [&str; 13] = [
        "seed",
        "density",
        "quality",
        "radius",
        "levels",
        "position",
        "look",
        "storage",
        "panel",
        "render-scale",
        "memory",
        "world",
        "bench",
    ];

    /// Sets `key` from text; `Err` says what the value should have been.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "seed" => self.seed = seed(value)?,
            "density" => {
                DensityParams::parse(value, self.seed).map_err(|e| e.to_string())?;
                self.density = value.trim().to_string();
            }
            "quality" => self.quality = Quality::parse(value)?,
            "radius" => self.radius = Some(radius(value)?),
            "levels" => self.levels = Some(levels(value)?),
            "position" => self.position = Some(position(value)?),
            "look" => self.look = Some(look(value)?),
            "storage" => {
                self.keep = match value.trim() {
                    "browser" => Keep::Browser,
                    "none" => Keep::Host,
                    _ => return Err("expected `browser` or `none`".into()),
                }
            }
            "panel" => self.panel = if switch(value)? { PanelChoice::Open } else { PanelChoice::Hidden },
            "render-scale" => self.render_scale = RenderScale::parse(value)?,
            "memory" => {
                self.memory = match value.trim() {
                    "auto" => None,
                    "normal" => Some(GpuMemory::Normal),
                    "small" => Some(GpuMemory::Small),
                    _ => {
                        return Err(
                            "expected `auto` (what the GPU fits), `normal` (about 100 MiB of GPU memory) or `small` (about 38 MiB)".into(),
                        );
                    }
                }
            }
            "world" if value.trim().starts_with("http://") || value.trim().starts_with("https://") => {
                let link = strata_core::share::link::ShareLink::parse(value)
                    .map_err(|e| format!("expected a shared world's whole link, and this link {e}"))?;
                self.shared = Some(link);
            }
            "world" => {
                let id = value.trim();
                let fine = (1..=64).contains(&id.len()) && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
                if !fine {
                    return Err("expected the id of a world saved in this browser (up to 64 letters, digits, - or _)".into());
                }
                self.world = Some(id.to_string());
            }
            "bench" => {
                self.bench = match value.trim() {
                    "mesh" => true,
                    _ => return Err("expected `mesh`, the meshing benchmark".into()),
                }
            }
            _ => return Err(format!("it is not an option (Strata takes {})", Self::KEYS.join(", "))),
        }
        Ok(())
    }

    /// Reads `(key, value)` pairs over the defaults; a failure names the pair as `subject`
    /// words it (e.g. "URL parameter `seed=x`") and says what was expected, in one sentence.
    pub fn parse<'a>(pairs: impl IntoIterator<Item = (&'a str, &'a str)>, subject: impl Fn(&str, &str) -> String) -> Result<Self, String> {
        let mut options = Self::default();
        let mut pairs: Vec<(&str, &str)> = pairs.into_iter().collect();
        // The seed first: a density spec is checked against it.
        pairs.sort_by_key(|(k, _)| *k != "seed");
        for (key, value) in pairs.iter().copied() {
            options.set(key, value).map_err(|why| format!("{} is not valid: {why}", subject(key, value)))?;
        }
        if let Some(Err(why)) = options.layout().map(|l| l.check()) {
            let given = |k: &str| pairs.iter().find(|(key, _)| *key == k).map(|&(k, v)| subject(k, v));
            let what = given("radius").or_else(|| given("levels")).unwrap_or_else(|| "the default view".into());
            return Err(format!("{what} is not valid: {why}"));
        }
        Ok(options)
    }

    /// The generation parameters these options give.
    pub fn params(&self) -> DensityParams {
        DensityParams::parse(&self.density, self.seed).unwrap_or_else(|_| DensityParams::terrain(self.seed))
    }

    /// The scene they describe.
    pub fn scene(&self) -> SceneOptions {
        let density = self.params();
        let camera = (self.position.is_some() || self.look.is_some()).then(|| self.camera(&density));
        SceneOptions { density, layout: self.layout(), camera, world: None, memory: self.memory }
    }

    /// The resident boxes these options ask for: the quality's, with the radius and levels
    /// given over it (the standard quality's where only they are given); `None` when none of
    /// the three is: the quality for the adapter.
    pub fn layout(&self) -> Option<RingLayout> {
        if self.radius.is_none() && self.levels.is_none() && self.quality.is_none() {
            return None;
        }
        let base = self.quality.unwrap_or(Quality::Standard).layout();
        Some(RingLayout { radius: self.radius.unwrap_or(base.radius), coarse_levels: self.levels.unwrap_or(base.coarse_levels), ..base })
    }

    fn camera(&self, density: &DensityParams) -> Camera {
        let mut camera = start_camera(density, 0.0, 0.0);
        if let Some(p) = self.position {
            camera.position = p;
        }
        if let Some((yaw, pitch)) = self.look {
            (camera.yaw, camera.pitch) = (yaw, pitch);
        }
        camera
    }
}

/// The query string (without `?`) that reproduces a view: its world's generation, the camera,
/// the view radius and levels where they are not a quality's and, for a world stored in this
/// browser, its id (the edits come with it there; elsewhere the link still shows the same
/// generation). Angles in tenths of degrees, positions in tenths of voxels.
pub fn view_query(params: &DensityParams, camera: &Camera, layout: RingLayout, world: Option<&str>) -> String {
    let p = camera.position;
    let spec = params.spec().replace('=', "%3D").replace(',', "%2C").replace(':', "%3A");
    let world = world.map(|id| format!("&world={id}")).unwrap_or_default();
    // A quality's layout is the device's to choose: the link leaves it to the one opening it.
    let preset = Quality::ALL.iter().any(|q| q.layout() == layout);
    let layout = if preset { String::new() } else { format!("&radius={}&levels={}", layout.radius, layout.coarse_levels) };
    format!(
        "seed={}&density={spec}&position={:.1}%2C{:.1}%2C{:.1}&look={:.1}%2C{:.1}{layout}{world}",
        params.seed,
        p.x,
        p.y,
        p.z,
        camera.yaw.to_degrees().rem_euclid(360.0),
        camera.pitch.to_degrees(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn url(query: &str) -> Result<HostOptions, String> {
        let pairs: Vec<(String, String)> = query
            .split('&')
            .filter_map(|kv| kv.split_once('='))
            .map(|(k, v)| (k.to_string(), v.replace("%3D", "=").replace("%2C", ",").replace("%3A", ":")))
            .collect();
        HostOptions::parse(pairs.iter().map(|(k, v)| (k.as_str(), v.as_str())), |k, v| format!("URL parameter `{k}={v}`"))
    }

    #[test]
    fn a_view_link_reproduces_the_view() {
        let params = DensityParams::parse("terrain:caves=0", 42).expect("valid");
        let camera = Camera { position: DVec3::new(120.25, 64.0, -3000.5), yaw: 1.2, pitch: -0.3, ..Camera::default() };
        let layout = RingLayout { radius: 5, coarse_levels: 3, ..RingLayout::default() };
        let options = url(&view_query(&params, &camera, layout, Some("w1765"))).expect("its own link parses");
        assert_eq!(options.world.as_deref(), Some("w1765"));
        assert_eq!(options.params(), params);
        assert_eq!(options.layout(), Some(layout));
        let scene = options.scene();
        let back = scene.camera.expect("a camera");
        assert!((back.position - camera.position).length() < 0.06, "within a tenth of a voxel: {:?}", back.position);
        assert!((back.yaw - 1.2).abs() < 0.002 && (back.pitch + 0.3).abs() < 0.002);
        // A quality's layout is left to the device that opens the link.
        for q in Quality::ALL {
            let options = url(&view_query(&params, &camera, q.layout(), None)).expect("its own link parses");
            assert_eq!(options.layout(), None, "{q:?}");
        }
    }

    #[test]
    fn a_bad_value_is_named_with_what_it_should_be() {
        let cases = [
            ("seed=-1", "URL parameter `seed=-1` is not valid: expected a whole number"),
            ("radius=40", "expected 0 to 16 chunks"),
            ("levels=13", "URL parameter `levels=13` is not valid: expected 0 to 12 coarse levels"),
            ("radius=2", "URL parameter `radius=2` is not valid: levels of detail need a radius of at least 3"),
            ("radius=2&levels=1", "URL parameter `radius=2` is not valid: levels of detail need a radius of at least 3"),
            ("position=1,2", "expected three numbers `x,y,z` within ±10000000"),
            ("position=0,0,1e9", "within ±10000000"),
            ("look=10,95", "the pitch must be within ±89 degrees"),
            ("density=blob", "unknown density preset"),
            ("storage=cloud", "expected `browser` or `none`"),
            ("panel=maybe", "expected true or false"),
            ("render-scale=3", "expected `auto` or a scale from 0.25 to 1"),
            ("memory=lots", "expected `auto` (what the GPU fits), `normal`"),
            ("quality=ultra", "URL parameter `quality=ultra` is not valid: expected `auto` (chosen for the GPU), `standard` or `fine`"),
            ("world=../x", "expected the id of a world saved in this browser"),
            ("bench=fast", "URL parameter `bench=fast` is not valid: expected `mesh`, the meshing benchmark"),
            ("colour=red", "URL parameter `colour=red` is not valid: it is not an option (Strata takes seed, density"),
        ];
        for (query, expected) in cases {
            let e = url(query).expect_err(query);
            assert!(e.contains(expected), "{query}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
        let ok = url("density=sphere:radius=20&seed=3&render-scale=0.5&panel=false&storage=browser&memory=small").expect("valid");
        assert_eq!((ok.seed, ok.render_scale, ok.panel, ok.keep), (3, RenderScale::Fixed(0.5), PanelChoice::Hidden, Keep::Browser));
        // The panel: forced open (an attribute without a value too), or left to the view's width.
        assert_eq!(
            [url("panel=true"), url("panel="), url("")].map(|o| o.map(|o| o.panel)),
            [Ok(PanelChoice::Open), Ok(PanelChoice::Open), Ok(PanelChoice::Auto)]
        );
        assert_eq!(ok.scene().memory, Some(GpuMemory::Small));
        assert!(url("bench=mesh").expect("valid").bench && !url("").expect("valid").bench);
        // A small full-detail box is fine without coarse levels.
        assert_eq!(url("radius=1&levels=0").map(|o| o.layout().map(|l| l.slot_count())), Ok(Some(3 * 3 * 7)));
    }

    #[test]
    fn the_quality_sets_the_layout_and_a_radius_or_levels_given_go_over_it() {
        let layout = |q: &str| url(q).expect("valid").layout();
        assert_eq!(layout(""), None, "auto: chosen for the adapter");
        assert_eq!(layout("quality=auto"), None);
        assert_eq!(layout("quality=fine"), Some(Quality::Fine.layout()));
        assert_eq!(layout("quality=standard"), Some(Quality::Standard.layout()));
        assert_eq!(layout("quality=fine&levels=3"), Some(RingLayout { coarse_levels: 3, ..Quality::Fine.layout() }));
        assert_eq!(layout("radius=6"), Some(RingLayout { radius: 6, ..Quality::Standard.layout() }));
        // The rule a layout follows is checked with the quality's values too.
        let e = url("quality=fine&radius=2").expect_err("radius 2 with levels");
        assert!(e.starts_with("URL parameter `radius=2` is not valid: levels of detail need a radius of at least 3"), "{e}");
    }
}
