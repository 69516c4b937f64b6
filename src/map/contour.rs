//! Marching squares: the lines where a sampled 2D field crosses a level, traced as joined
//! polylines with each crossing interpolated along its grid edge. The 2D stage of Marching
//! Cubes, with the same ambiguity, settled here by the cell's centre (see [`contours`]).

use glam::Vec2;

/// One traced contour. Points are in the field's units: `x` along a row, `y` across rows, so
/// sample `(column, row)` lies at `(column, row) * spacing`.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyline {
    /// For a closed loop the last point joins the first; it is not repeated.
    pub points: Vec<Vec2>,
    /// A closed loop; an open line starts and ends on the grid's border.
    pub closed: bool,
}

impl Polyline {
    /// The shoelace area, closing the line back to its start. Contours keep the field at or above
    /// their level on the left (in axes where `y` grows with the row), so a loop around high
    /// ground is positive and a loop around a pit or hole is negative.
    pub fn signed_area(&self) -> f32 {
        let next = self.points.iter().cycle().skip(1);
        self.points.iter().zip(next).map(|(a, b)| a.perp_dot(*b)).sum::<f32>() / 2.0
    }
}

/// The contours of `field` at `level`. `field` is row-major with `width` samples per row; a
/// trailing partial row is ignored. A sample at or above `level` is high; NaN is low.
///
/// Ambiguous (saddle) cells, where high and low corners alternate, are settled by the mean of
/// the four corners: at or above `level`, the two high corners join through the centre and the
/// lines cut off the low corners; below it, the lines cut off the high corners.
///
/// The result is deterministic: open lines first, then closed loops, each in order of the grid
/// edge it starts from.
pub fn contours(field: &[f32], width: usize, spacing: f32, level: f32) -> Vec<Polyline> {
    let Some(grid) = Grid::new(field, width, spacing) else { return Vec::new() };
    let links = grid.links(level);
    let mut next = links.next;
    let mut lines = Vec::new();
    // Open lines run from an edge nothing leads into (the border) to one that leads nowhere.
    for start in 0..next.len() {
        if next[start] != NONE && !links.entered[start] {
            lines.push(grid.trace(&mut next, start, level, false));
        }
    }
    // Whatever is left goes round in loops.
    for start in 0..next.len() {
        if next[start] != NONE {
            lines.push(grid.trace(&mut next, start, level, true));
        }
    }
    lines
}

/// No link from this edge.
const NONE: u32 = u32::MAX;

/// The field viewed as samples and the grid edges between them. Edge ids: first the edges
/// along rows (`row * (width - 1) + column`), then those across rows (`row * width + column`).
struct Grid<'a> {
    field: &'a [f32],
    width: usize,
    rows: usize,
    spacing: f32,
}

/// For each edge the line crosses: the edge it goes to next within the cell it enters.
struct Links {
    next: Vec<u32>,
    /// A line arrives at this edge from a neighbouring cell.
    entered: Vec<bool>,
}

impl<'a> Grid<'a> {
    /// `None` when there is not one cell.
    fn new(field: &'a [f32], width: usize, spacing: f32) -> Option<Self> {
        let rows = field.len().checked_div(width)?;
        (width >= 2 && rows >= 2).then_some(Self { field: &field[..width * rows], width, rows, spacing })
    }

    fn value(&self, column: usize, row: usize) -> f32 {
        self.field[row * self.width + column]
    }

    fn along(&self, column: usize, row: usize) -> usize {
        row * (self.width - 1) + column
    }

    fn across(&self, column: usize, row: usize) -> usize {
        self.rows * (self.width - 1) + row * self.width + column
    }

    fn links(&self, level: f32) -> Links {
        // One past the last edge across rows: the number of edges.
        let count = self.across(0, self.rows - 1);
        let mut links = Links { next: vec![NONE; count], entered: vec![false; count] };
        for row in 0..self.rows - 1 {
            for column in 0..self.width - 1 {
                // Corners and edges in counter-clockwise order (x along a row, y across rows):
                // edge k runs from corner k to corner k + 1.
                let values =
                    [self.value(column, row), self.value(column + 1, row), self.value(column + 1, row + 1), self.value(column, row + 1)];
                let high = values.map(|v| v >= level);
                if high == [high[0]; 4] {
                    continue;
                }
                let edges = [self.along(column, row), self.across(column + 1, row), self.along(column, row + 1), self.across(column, row)];
                let crossed: [bool; 4] = std::array::from_fn(|k| high[k] != high[(k + 1) % 4]);
                // Walking the border counter-clockwise, a line with high ground on its left
                // enters the cell where the border leaves high ground, and exits where the border
                // comes back to it.
                let saddle = crossed.iter().all(|&c| c);
                let joined = values.iter().sum::<f32>() / 4.0 >= level;
                for k in (0..4).filter(|&k| crossed[k] && high[k]) {
                    let exit = if saddle {
                        // The next exit round the border keeps the high corners together, the
                        // previous one keeps each on its own.
                        if joined { (k + 1) % 4 } else { (k + 3) % 4 }
                    } else {
                        (1..4).map(|step| (k + step) % 4).find(|&e| crossed[e]).unwrap_or(k)
                    };
                    links.next[edges[k]] = edges[exit] as u32;
                    links.entered[edges[exit]] = true;
                }
            }
        }
        links
    }

    /// Where the line crosses `edge`, interpolated between its two samples (and exactly on the
    /// edge: the coordinate the edge keeps is not rounded by the interpolation).
    fn crossing(&self, edge: usize, level: f32) -> Vec2 {
        let along_edges = self.rows * (self.width - 1);
        let (start, end, step) = if edge < along_edges {
            let (column, row) = (edge % (self.width - 1), edge / (self.width - 1));
            ((column, row), (column + 1, row), Vec2::X)
        } else {
            let (column, row) = ((edge - along_edges) % self.width, (edge - along_edges) / self.width);
            ((column, row), (column, row + 1), Vec2::Y)
        };
        let (a, b) = (self.value(start.0, start.1), self.value(end.0, end.1));
        let t = (level - a) / (b - a);
        // Only a NaN sample makes `t` NaN; its crossing goes half-way.
        let t = if t.is_nan() { 0.5 } else { t.clamp(0.0, 1.0) };
        (Vec2::new(start.0 as f32, start.1 as f32) + step * t) * self.spacing
    }

    /// Follows the links from `start`, removing them, until the line leaves the grid or returns.
    fn trace(&self, next: &mut [u32], start: usize, level: f32, closed: bool) -> Polyline {
        let mut points = vec![self.crossing(start, level)];
        let mut edge = start;
        while next[edge] != NONE {
            let to = std::mem::replace(&mut next[edge], NONE) as usize;
            if closed && to == start {
                break;
            }
            let p = self.crossing(to, level);
            // A sample exactly at the level puts the crossings of both its edges on it.
            if points.last() != Some(&p) {
                points.push(p);
            }
            edge = to;
        }
        if closed && points.len() > 1 && points.last() == points.first() {
            points.pop();
        }
        Polyline { points, closed }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    /// A `side`×`side` field sampled at unit spacing.
    fn field(side: usize, f: impl Fn(Vec2) -> f32) -> Vec<f32> {
        (0..side * side).map(|i| f(Vec2::new((i % side) as f32, (i / side) as f32))).collect()
    }

    fn on_border(p: Vec2, side: usize) -> bool {
        let max = (side - 1) as f32;
        p.x == 0.0 || p.y == 0.0 || p.x == max || p.y == max
    }

    /// Every step of a closed loop, the one back to its start included, stays within one cell.
    fn assert_joined(line: &Polyline) {
        let n = line.points.len();
        let steps = if line.closed { n } else { n - 1 };
        for i in 0..steps {
            let (a, b) = (line.points[i], line.points[(i + 1) % n]);
            assert!(a.distance(b) <= std::f32::consts::SQRT_2 + 1e-4, "step {i} of {n}: {a} -> {b}");
        }
    }

    #[test]
    fn a_circle_is_one_closed_loop_at_its_radius_and_area() {
        let (centre, radius) = (Vec2::new(32.3, 31.6), 20.0);
        let cone = field(65, |p| radius - p.distance(centre));
        let lines = contours(&cone, 65, 1.0, 0.0);
        assert_eq!(lines.len(), 1);
        let line = &lines[0];
        assert!(line.closed);
        assert!(line.points.len() > 100, "{} points", line.points.len());
        assert_joined(line);
        for p in &line.points {
            assert!((p.distance(centre) - radius).abs() < 0.02, "{p} is {} from the centre", p.distance(centre));
        }
        let area = line.signed_area();
        assert!((area / (PI * radius * radius) - 1.0).abs() < 0.01, "area {area}");
    }

    #[test]
    fn crossings_are_interpolated_and_scaled_by_the_spacing() {
        // A ramp rising along x: the line x = 10.3 runs down from the last row to the first, so
        // that the high side (+x) is on its left.
        let ramp = field(16, |p| p.x);
        let lines = contours(&ramp, 16, 2.0, 10.3);
        assert_eq!(lines.len(), 1);
        let line = &lines[0];
        assert!(!line.closed);
        assert_eq!(line.points.len(), 16);
        for (i, p) in line.points.iter().enumerate() {
            assert!((p.x - 20.6).abs() < 1e-4 && p.y == (15 - i) as f32 * 2.0, "point {i}: {p}");
        }
    }

    #[test]
    fn a_saddle_gives_the_hyperbola_branches_without_crossing_the_asymptotes() {
        // x·y with the saddle point at the centre of the middle cell, whose corners are ±0.25:
        // at ±0.1 it is ambiguous, and the mean (0) must keep the branches apart as the field
        // does. x·y = c is exact along every edge (one coordinate is fixed there), so every
        // crossing lies on the hyperbola.
        let saddle = field(16, |p| (p.x - 7.5) * (p.y - 7.5));
        for level in [2.0, 0.1, -0.1, -2.0] {
            let lines = contours(&saddle, 16, 1.0, level);
            assert_eq!(lines.len(), 2, "level {level}");
            let mut quadrants = Vec::new();
            for line in &lines {
                assert!(!line.closed);
                assert!(on_border(line.points[0], 16) && on_border(line.points[line.points.len() - 1], 16));
                assert_joined(line);
                let q = line.points.iter().map(|p| (p.x > 7.5, p.y > 7.5)).collect::<Vec<_>>();
                assert!(q.iter().all(|&s| s == q[0]), "level {level}: a branch crosses an asymptote");
                for p in &line.points {
                    assert!(((p.x - 7.5) * (p.y - 7.5) - level).abs() < 1e-4, "level {level}: {p}");
                }
                quadrants.push(q[0]);
            }
            quadrants.sort();
            let expected = if level > 0.0 { [(false, false), (true, true)] } else { [(false, true), (true, false)] };
            assert_eq!(quadrants, expected, "level {level}");
        }
    }

    #[test]
    fn the_cell_mean_decides_which_corners_a_saddle_joins() {
        // One cell, high corners at (0, 0) and (1, 1), low ones at 0; the mean is 0.475.
        let cell = [1.0, 0.0, 0.0, 0.9];
        let lines_near = |level| {
            let mut near: Vec<Vec2> = contours(&cell, 2, 1.0, level)
                .iter()
                .map(|l| {
                    assert_eq!(l.points.len(), 2);
                    // The corner a segment cuts off is the one nearest its midpoint.
                    ((l.points[0] + l.points[1]) / 2.0).round()
                })
                .collect();
            near.sort_by(|a, b| a.x.total_cmp(&b.x));
            near
        };
        // Mean above the level: the high corners join and the low ones are cut off ...
        assert_eq!(lines_near(0.45), [Vec2::new(0.0, 1.0), Vec2::new(1.0, 0.0)]);
        // ... below it, each high corner is cut off on its own.
        assert_eq!(lines_near(0.5), [Vec2::new(0.0, 0.0), Vec2::new(1.0, 1.0)]);
    }

    #[test]
    fn a_ring_gives_an_outer_loop_and_an_inner_hole_loop() {
        let (centre, inner, outer) = (Vec2::new(31.7, 32.2), 10.0, 24.0);
        let ring = field(65, |p| (p.distance(centre) - inner).min(outer - p.distance(centre)));
        let lines = contours(&ring, 65, 1.0, 0.0);
        assert_eq!(lines.len(), 2);
        let mut by_area: Vec<&Polyline> = lines.iter().collect();
        by_area.sort_by(|a, b| a.signed_area().total_cmp(&b.signed_area()));
        for (line, radius, sign) in [(by_area[0], inner, -1.0), (by_area[1], outer, 1.0)] {
            assert!(line.closed);
            assert_joined(line);
            for p in &line.points {
                assert!((p.distance(centre) - radius).abs() < 0.03, "{p} is {} from the centre, not {radius}", p.distance(centre));
            }
            // The hole's loop runs the other way round: high ground is outside it.
            let area = line.signed_area();
            assert!((area / (sign * PI * radius * radius) - 1.0).abs() < 0.01, "radius {radius}: area {area}");
        }
    }

    #[test]
    fn a_level_outside_the_field_has_no_contours() {
        let cone = field(33, |p| 10.0 - p.distance(Vec2::splat(16.0)));
        assert!(contours(&cone, 33, 1.0, 11.0).is_empty());
        assert!(contours(&cone, 33, 1.0, -100.0).is_empty());
        assert!(contours(&[1.0; 4], 4, 1.0, 0.5).is_empty(), "one row has no cells");
        assert!(contours(&[], 0, 1.0, 0.5).is_empty());
    }

    #[test]
    fn a_level_through_samples_repeats_no_point() {
        // A pyramid on integer samples: the level 3 runs through samples exactly.
        let pyramid = field(17, |p| 8.0 - (p.x - 8.0).abs().max((p.y - 8.0).abs()));
        let lines = contours(&pyramid, 17, 1.0, 3.0);
        assert_eq!(lines.len(), 1);
        let line = &lines[0];
        assert!(line.closed);
        let n = line.points.len();
        for i in 0..n {
            assert_ne!(line.points[i], line.points[(i + 1) % n], "point {i} repeated");
        }
        // The square of side 10 around (8, 8).
        assert!(line.points.iter().all(|p| (p.x - 8.0).abs().max((p.y - 8.0).abs()) == 5.0));
        assert!((line.signed_area() - 100.0).abs() < 1e-3, "area {}", line.signed_area());
    }
}
