//! The minimap's terrain: heightmap samples on a square around the camera, filled a few rows a
//! frame, then traced into contour lines and a water mask. It reads the generated heightmap
//! ([`DensityParams::column_height`]), so it shows neither sculpted edits nor caves.

pub mod contour;

use contour::Polyline;
use glam::{DVec2, Vec2};
use strata_core::density::params::{DensityKind, DensityParams};

/// Samples along each side of the grid; odd, so that one sample sits at the centre.
pub const SAMPLES: usize = 129;
/// Voxels between samples: the grid spans 512 voxels, a few of the heightmap's hills
/// (`height_frequency` 1/360), at a finer step than any contour interval needs.
pub const SPACING: f32 = 4.0;
/// Voxels from the centre sample to the grid's edge.
pub const HALF_EXTENT: f64 = ((SAMPLES - 1) / 2) as f64 * SPACING as f64;
/// How far the camera may stray from the grid's centre (along x or z) before a grid around it
/// is started: with the view reaching [`VIEW_RADIUS`] around the camera, the view stays on
/// the grid.
pub const RECENTRE_DISTANCE: f64 = HALF_EXTENT / 4.0;
/// How far around the camera a map shows, in voxels, along x and z.
pub const VIEW_RADIUS: f64 = HALF_EXTENT - RECENTRE_DISTANCE;
/// The finest height between contour lines, in voxels; steep ground gets a multiple of it.
pub const CONTOUR_INTERVAL: f32 = 16.0;
/// At most this many contour levels on a grid (the sea level aside): beyond it lines would
/// crowd into one another on the map, and tracing them would take more updates.
pub const MAX_LEVELS: usize = 32;
/// Every this many contour intervals, an index contour (drawn thicker).
pub const INDEX_EVERY: i32 = 4;
/// Tracing one contour level over the grid takes about as long as sampling this many rows
/// (measured in release builds: some 25 µs a row, 150 µs a level).
pub const TRACE_COST: usize = 6;

/// What a contour line marks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContourKind {
    /// A multiple of the grid's interval.
    Intermediate,
    /// A multiple of [`INDEX_EVERY`] intervals.
    Index,
    /// The sea level: the water's edge.
    Shoreline,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ContourLine {
    pub level: f32,
    pub kind: ContourKind,
    /// In voxels from the grid's centre: `x` east, `y` along +z (south).
    pub line: Polyline,
}

/// A complete grid: what the map shows.
#[derive(Clone, Debug)]
pub struct MapGrid {
    /// World x and z of the centre sample, a multiple of [`SPACING`] so that every grid samples
    /// the same lattice and contours do not shift when the map recentres.
    pub centre: DVec2,
    /// Row-major, rows along +z: the sample's height is below the sea level.
    pub water: Vec<bool>,
    /// Height between this grid's contour levels: [`CONTOUR_INTERVAL`] times a power of two.
    pub interval: f32,
    /// Ordered by level, the shoreline last so that it is drawn over the others.
    pub contours: Vec<ContourLine>,
    /// Counts the grids completed so far; what is derived from a grid (a texture) is rebuilt
    /// when it changes.
    pub generation: u64,
    params: DensityParams,
}

/// A grid being made: its rows sampled one at a time, then its levels traced one at a time.
struct PendingGrid {
    centre: DVec2,
    params: DensityParams,
    heights: Vec<f32>,
    /// Once every row is sampled: the interval and the levels still to trace, last first.
    untraced: Option<(f32, Vec<(f32, ContourKind)>)>,
    contours: Vec<ContourLine>,
    /// Budget given and not yet spent, less than the next step costs.
    credit: usize,
}

impl PendingGrid {
    fn new(centre: DVec2, params: DensityParams) -> Self {
        Self { centre, params, heights: Vec::with_capacity(SAMPLES * SAMPLES), untraced: None, contours: Vec::new(), credit: 0 }
    }

    /// What the next step costs, in rows sampled.
    fn next_cost(&self) -> usize {
        if self.untraced.is_some() { TRACE_COST } else { 1 }
    }

    fn is_done(&self) -> bool {
        self.untraced.as_ref().is_some_and(|(_, levels)| levels.is_empty())
    }

    /// One step of work: sampling a row, or tracing a level over the grid.
    fn step(&mut self, sea_level: f32) {
        match &mut self.untraced {
            None => {
                let z = self.centre.y + offset(self.heights.len() / SAMPLES);
                for column in 0..SAMPLES {
                    let x = self.centre.x + offset(column);
                    self.heights.push(self.params.column_height(x as f32, z as f32));
                }
                if self.heights.len() == SAMPLES * SAMPLES {
                    let (low, high) = self.heights.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &h| (lo.min(h), hi.max(h)));
                    self.untraced = Some(levels(low, high, sea_level));
                }
            }
            Some((_, untraced)) => {
                let Some((level, kind)) = untraced.pop() else { return };
                // The centre sample at the origin.
                let shift = Vec2::splat(HALF_EXTENT as f32);
                let lines = contour::contours(&self.heights, SAMPLES, SPACING, level).into_iter().map(|mut line| {
                    line.points.iter_mut().for_each(|p| *p -= shift);
                    ContourLine { level, kind, line }
                });
                self.contours.extend(lines);
            }
        }
    }

    fn complete(self, sea_level: f32, generation: u64) -> MapGrid {
        MapGrid {
            centre: self.centre,
            water: self.heights.iter().map(|&h| h < sea_level).collect(),
            interval: self.untraced.map_or(CONTOUR_INTERVAL, |(interval, _)| interval),
            contours: self.contours,
            generation,
            params: self.params,
        }
    }
}

/// Voxels from the centre sample to sample `i` along a side.
fn offset(i: usize) -> f64 {
    (i as f64 - ((SAMPLES - 1) / 2) as f64) * f64::from(SPACING)
}

/// The interval for heights from `low` to `high`, and the levels to trace, last first.
fn levels(low: f32, high: f32, sea_level: f32) -> (f32, Vec<(f32, ContourKind)>) {
    let mut interval = CONTOUR_INTERVAL;
    while (high - low) / interval >= MAX_LEVELS as f32 {
        interval *= 2.0;
    }
    let (first, last) = ((low / interval).ceil() as i32, (high / interval).floor() as i32);
    let mut levels = vec![(sea_level, ContourKind::Shoreline)];
    for k in (first..=last).rev() {
        let kind = if k.rem_euclid(INDEX_EVERY) == 0 { ContourKind::Index } else { ContourKind::Intermediate };
        let level = k as f32 * interval;
        if level != sea_level {
            levels.push((level, kind));
        }
    }
    (interval, levels)
}

/// The terrain around the camera, as the map shows it: the last complete grid, while the next
/// one is made.
pub struct Minimap {
    sea_level: f32,
    shown: Option<MapGrid>,
    pending: Option<PendingGrid>,
    generation: u64,
}

impl Minimap {
    /// An empty map; heights below `sea_level` are water.
    pub fn new(sea_level: f32) -> Self {
        Self { sea_level, shown: None, pending: None, generation: 0 }
    }

    pub fn sea_level(&self) -> f32 {
        self.sea_level
    }

    /// The grid to draw, if one is complete.
    pub fn grid(&self) -> Option<&MapGrid> {
        self.shown.as_ref()
    }

    /// How much of the next grid is sampled (0 to 1), while one is being made.
    pub fn filling(&self) -> Option<f32> {
        self.pending.as_ref().map(|p| p.heights.len() as f32 / (SAMPLES * SAMPLES) as f32)
    }

    /// Works on the next grid for `budget_rows` rows' worth of time, so that a frame never
    /// waits for a whole grid: sampling a row of [`SAMPLES`] heights costs 1, tracing a contour
    /// level [`TRACE_COST`] (budget too small for the next step carries over to the next call).
    /// A grid costs [`SAMPLES`] plus at most ([`MAX_LEVELS`] + 1) × [`TRACE_COST`], the
    /// shoreline included. A new grid starts when the camera strays [`RECENTRE_DISTANCE`] from
    /// the centre or the terrain changes; the grid shown until then stays. Presets without a
    /// heightmap have no map.
    pub fn update(&mut self, params: &DensityParams, camera_xz: DVec2, budget_rows: usize) {
        if params.kind() != DensityKind::Terrain {
            self.shown = None;
            self.pending = None;
            return;
        }
        let fits = |centre: DVec2, p: &DensityParams| p == params && (camera_xz - centre).abs().max_element() <= RECENTRE_DISTANCE;
        if !self.pending.as_ref().is_some_and(|p| fits(p.centre, &p.params)) {
            let shown_fits = self.shown.as_ref().is_some_and(|g| fits(g.centre, &g.params));
            let centre = (camera_xz / f64::from(SPACING)).round() * f64::from(SPACING);
            self.pending = (!shown_fits).then(|| PendingGrid::new(centre, *params));
        }
        let Some(pending) = &mut self.pending else { return };
        pending.credit += budget_rows;
        while !pending.is_done() && pending.credit >= pending.next_cost() {
            pending.credit -= pending.next_cost();
            pending.step(self.sea_level);
        }
        if pending.is_done()
            && let Some(done) = self.pending.take()
        {
            self.generation += 1;
            self.shown = Some(done.complete(self.sea_level, self.generation));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BUDGET: usize = 8;

    /// Updates with the camera still until a grid is shown; returns how many updates it took.
    fn fill(map: &mut Minimap, params: &DensityParams, camera: DVec2) -> usize {
        let generation = map.grid().map(|g| g.generation);
        (1..=SAMPLES)
            .find(|_| {
                map.update(params, camera, BUDGET);
                map.grid().map(|g| g.generation) != generation
            })
            .expect("a grid completes")
    }

    #[test]
    fn a_grid_fills_in_a_bounded_number_of_updates() {
        // A sea level the ground crosses, so that every level traced draws a line.
        let (params, mut map) = (DensityParams::terrain(5), Minimap::new(8.0));
        map.update(&params, DVec2::ZERO, BUDGET);
        assert_eq!(map.filling(), Some((BUDGET * SAMPLES) as f32 / (SAMPLES * SAMPLES) as f32), "one update, one budget of rows");
        assert!(map.grid().is_none());
        let updates = fill(&mut map, &params, DVec2::ZERO) + 1;
        let grid = map.grid().expect("complete");
        // Every row sampled and every level traced, within the budget and no later.
        let levels = grid.contours.iter().map(|c| c.level.to_bits()).collect::<std::collections::BTreeSet<_>>().len();
        assert!(levels >= 3, "{levels} levels");
        assert_eq!(updates, (SAMPLES + levels * TRACE_COST).div_ceil(BUDGET));
        assert!(levels <= MAX_LEVELS + 1);
        assert_eq!(map.filling(), None);
        assert_eq!((grid.centre, grid.water.len(), grid.interval), (DVec2::ZERO, SAMPLES * SAMPLES, CONTOUR_INTERVAL));
    }

    #[test]
    fn steep_ground_gets_a_wider_interval() {
        let (interval, levels) = levels(-700.0, 1300.0, 0.0);
        assert_eq!(interval, 64.0);
        assert!(levels.len() <= MAX_LEVELS + 1);
        assert_eq!(levels[0], (0.0, ContourKind::Shoreline), "the shoreline is traced last and not twice");
        assert_eq!(levels[1..].iter().filter(|(l, _)| *l == 0.0).count(), 0);
        assert_eq!(levels.last(), Some(&(-640.0, ContourKind::Intermediate)));
        assert!(levels.contains(&(1280.0, ContourKind::Index)) && levels.contains(&(1216.0, ContourKind::Intermediate)));
    }

    #[test]
    fn moving_far_recentres_while_the_old_grid_stays_shown() {
        let (params, mut map) = (DensityParams::terrain(5), Minimap::new(0.0));
        fill(&mut map, &params, DVec2::ZERO);
        // A small move keeps the grid and starts nothing.
        map.update(&params, DVec2::new(RECENTRE_DISTANCE - 1.0, -RECENTRE_DISTANCE + 1.0), BUDGET);
        assert_eq!((map.filling(), map.grid().map(|g| g.generation)), (None, Some(1)));
        let far = DVec2::new(1_000_001.3, -249.0);
        map.update(&params, far, BUDGET);
        assert!(map.filling().is_some());
        assert_eq!(map.grid().map(|g| g.centre), Some(DVec2::ZERO), "the old grid shows while the new one fills");
        fill(&mut map, &params, far);
        assert_eq!(map.grid().map(|g| (g.centre, g.generation)), Some((DVec2::new(1_000_000.0, -248.0), 2)));
        // New terrain under a still camera starts again too.
        map.update(&DensityParams::terrain(6), far, BUDGET);
        assert!(map.filling().is_some());
    }

    #[test]
    fn presets_without_a_heightmap_have_no_map() {
        let mut map = Minimap::new(0.0);
        fill(&mut map, &DensityParams::terrain(5), DVec2::ZERO);
        let sphere = DensityParams::parse("sphere", 0).expect("a preset");
        map.update(&sphere, DVec2::ZERO, BUDGET);
        assert!(map.grid().is_none() && map.filling().is_none());
    }

    #[test]
    fn contours_lie_at_their_level_on_the_terrain() {
        let (params, sea_level) = (DensityParams::terrain(3), 8.0);
        let mut map = Minimap::new(sea_level);
        let camera = DVec2::new(1500.0, -700.0);
        fill(&mut map, &params, camera);
        let grid = map.grid().expect("complete");
        let height = |p: Vec2| params.column_height((grid.centre.x + f64::from(p.x)) as f32, (grid.centre.y + f64::from(p.y)) as f32);
        let mut checked = 0;
        let mut kinds = Vec::new();
        for c in &grid.contours {
            let index = c.level % (grid.interval * INDEX_EVERY as f32) == 0.0 && c.level != sea_level;
            assert_eq!(index, c.kind == ContourKind::Index, "level {}", c.level);
            kinds.push(c.kind);
            for &p in c.line.points.iter().step_by(7) {
                assert!(p.abs().max_element() <= HALF_EXTENT as f32, "{p} is off the grid");
                // Each point is on a grid edge, where the two samples' heights cross the level
                // exactly as interpolated ...
                let q = (p + HALF_EXTENT as f32) / SPACING;
                let start = if q.x.fract() == 0.0 { Vec2::new(q.x, q.y.floor()) } else { Vec2::new(q.x.floor(), q.y) };
                assert!(start.fract() == Vec2::ZERO, "{p} is on no grid edge");
                let end = start + if q.x.fract() == 0.0 { Vec2::Y } else { Vec2::X };
                let sample = |s: Vec2| height(s * SPACING - HALF_EXTENT as f32);
                let (a, b, t) = (sample(start), sample(end), q.distance(start));
                assert!((a + (b - a) * t - c.level).abs() < 1e-3, "{p}: {a} .. {b} at {t} is not {}", c.level);
                // ... and the terrain itself is near the level there.
                assert!((height(p) - c.level).abs() < 1.5, "{p}: height {} for level {}", height(p), c.level);
                checked += 1;
            }
        }
        assert!(checked > 50, "{checked} points checked");
        assert!(kinds.contains(&ContourKind::Index) && kinds.contains(&ContourKind::Intermediate), "{kinds:?}");
        // Water where the samples are below the sea level.
        for i in (0..SAMPLES * SAMPLES).step_by(97) {
            let p = Vec2::new((i % SAMPLES) as f32, (i / SAMPLES) as f32) * SPACING - HALF_EXTENT as f32;
            assert_eq!(grid.water[i], height(p) < sea_level, "sample {i}");
        }
    }
}
